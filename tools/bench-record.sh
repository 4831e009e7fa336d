#!/usr/bin/env sh
# The recorder's speed: `crossride record` fed by `crossride replay` of a
# capture at RATE× real time, on loopback. Prints the recorder's summary
# (what it recorded and dropped) and its own CPU time and peak memory from
# /usr/bin/time; the replay's cost is not counted.
#   [SECONDS_LIMIT=S] tools/bench-record.sh RATE [CATALOG] [CAPTURE]
# e.g. tools/bench-record.sh 400 fixtures/fieldday.catalog.geojson
#      SECONDS_LIMIT=60 tools/bench-record.sh 1 fixtures/fieldday.catalog.geojson
set -eu
rate=${1:?RATE}
catalog=${2:-}
capture=${3:-fixtures/fieldday.mcap}
bin=${CROSSRIDE:-target/release/crossride}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
pa=${PORT_ACCEL:-7301}
pg=${PORT_GPS:-7302}
"$bin" replay "$capture" --accel-listen 127.0.0.1:$pa --gps-listen 127.0.0.1:$pg --rate "$rate" 2>/dev/null &
replay=$!
sleep 0.3
set -- --accel tcp://127.0.0.1:$pa --gps tcp://127.0.0.1:$pg --out "$dir/r.mcap" --stop-after-idle 1 --json
if [ -n "$catalog" ]; then set -- "$@" --catalog "$catalog"; fi
# SECONDS_LIMIT=60: stop the recorder with SIGINT after so long (for the
# CPU share at 1x), and the replay with it
lim=${SECONDS_LIMIT:-}
if [ -n "$lim" ]; then
    /usr/bin/time -f 'record: %U s user, %S s sys, %e s wall, %M kB peak' timeout -s INT "$lim" "$bin" record "$@" >"$dir/events.json" || true
    kill "$replay" 2>/dev/null || true
else
    /usr/bin/time -f 'record: %U s user, %S s sys, %e s wall, %M kB peak' "$bin" record "$@" >"$dir/events.json"
fi
wait
sum=$(grep '"event":"summary"' "$dir/events.json")
echo "$sum" | sed -e 's/"first_bad":\[[^]]*\],//' -e 's/"gaps":\[.*\],"samples/"samples/' -e 's/"file":"[^"]*",//'
echo "gaps: $(echo "$sum" | grep -o '"reason"' | wc -l)"
echo "passes told live: $(grep -c '"event":"pass"' "$dir/events.json" || true)"
