#!/usr/bin/env bash
# Screenshot an HTML report in headless Chromium at 1400 px width (the top HEIGHT px of the page).
#   bash scripts/screenshot_report.sh results/reports/synthdark-mini/pysot/report.html docs/images/report_html.png [1250]
# Needs chromium (Debian: apt-get install chromium). Reads nothing from the network.
set -euo pipefail
page=$(realpath "$1")
out=$2
height=${3:-1250}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
browser=$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)
if [ -z "$browser" ]; then
  echo "screenshot_report.sh: no chromium found (apt-get install chromium)" >&2
  exit 2
fi
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync --hide-scrollbars \
  --user-data-dir="$profile" --window-size=1400,"$height" --screenshot="$(realpath -m "$out")" \
  "file://$page" >/dev/null 2>&1
echo "wrote $out"
