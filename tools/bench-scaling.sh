#!/usr/bin/env bash
# Survey time and peak memory against the length of the drive: synthesized
# days of 0.5, 1, 2, 4 and 8 hours (one seed, so one catalogue), each
# surveyed once, each stage's share from report.json's `timings_s`, and the
# exponent b of wall ≈ a·hours^b fitted by least squares in log–log.
#
#   tools/bench-scaling.sh [DIR] [MINUTES...]
#
# DIR (default /tmp/crossride-scaling) keeps the days between runs; the
# binaries are target/release/{crossride,crossride-synth} (cargo build --release).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-/tmp/crossride-scaling}
shift || true
minutes=("$@")
[ ${#minutes[@]} -gt 0 ] || minutes=(30 60 120 240 480)
bin=target/release
mkdir -p "$dir"
stages="read_and_passes bump_traces calibration crossing_models diagnosis assembly"
printf '| hours | passes | wall s | CPU s | peak MB |'
for s in $stages; do printf ' %s |' "$s"; done
printf '\n|---|---|---|---|---|'
for s in $stages; do printf -- '---|'; done
printf '\n'
rows=()
for m in "${minutes[@]}"; do
    day="$dir/d$m"
    [ -f "$day/fieldday.mcap" ] ||
        "$bin/crossride-synth" --seed 5 --minutes "$m" --format mcap --out "$day" >/dev/null
    out="$dir/survey-$m"
    rm -rf "$out"
    /usr/bin/time -f '%e %U %S %M' -o "$dir/time-$m" \
        "$bin/crossride" survey "$day/fieldday.mcap" \
        --catalog "$day/fieldday.catalog.geojson" --out "$out" >/dev/null 2>&1
    read -r wall user sys kb <"$dir/time-$m"
    passes=$(($(wc -l <"$out/passes.csv") - 1))
    printf '| %s | %s | %.1f | %.1f | %.0f |' \
        "$(awk -v m="$m" 'BEGIN{print m/60}')" "$passes" "$wall" \
        "$(awk -v u="$user" -v s="$sys" 'BEGIN{print u+s}')" \
        "$(awk -v k="$kb" 'BEGIN{print k/1024}')"
    for s in $stages; do
        t=$(sed -n '/"timings_s"/,/}/p' "$out/report.json" |
            grep -o "\"$s\": *[0-9.e+-]*" | sed 's/.*: *//')
        printf ' %s |' "$(awk -v t="${t:-0}" -v w="$wall" 'BEGIN{printf "%.1f s (%.0f %%)", t, 100*t/w}')"
    done
    printf '\n'
    rows+=("$m $wall")
done
printf '%s\n' "${rows[@]}" | awk '
    { x = log($1 / 60); y = log($2); n++; sx += x; sy += y; sxx += x * x; sxy += x * y }
    END {
        if (n < 2) exit
        b = (n * sxy - sx * sy) / (n * sxx - sx * sx)
        printf "\nfitted exponent of wall time in hours of drive: %.3f (%d days)\n", b, n
    }'
