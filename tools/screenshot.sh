#!/usr/bin/env bash
# Write a PNG screenshot of a survey's report.html with headless chromium.
#
#   tools/screenshot.sh REPORT.html OUT.png [WIDTH [HEIGHT [SCALE]]]
#
# WIDTH x HEIGHT is the page's layout size in CSS pixels (default 1200 x
# 2400); SCALE (default 1) the device scale factor: the PNG is
# WIDTH*SCALE x HEIGHT*SCALE pixels.
# Needs Debian's `chromium` (apt-get install -y chromium). The page is
# self-contained, so no network is used; the profile is a throwaway folder.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: $0 REPORT.html OUT.png [WIDTH [HEIGHT]]" >&2
    exit 2
fi
html=$(realpath "$1")
out=$(realpath -m "$2")
width=${3:-1200}
height=${4:-2400}
scale=${5:-1}
browser=${CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}
if [ -z "$browser" ]; then
    echo "$0: chromium not found (apt-get install -y chromium, or set CHROMIUM)" >&2
    exit 1
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --hide-scrollbars --force-device-scale-factor="$scale" --user-data-dir="$profile" \
    --window-size="$width,$height" --screenshot="$out" "file://$html" 2>/dev/null
test -s "$out" || { echo "$0: no screenshot written to $out" >&2; exit 1; }
echo "$out"
