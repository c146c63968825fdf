#!/bin/sh
# Render a run folder's report.html in headless Chromium (issue 23 section 2): a screenshot
# RUN/report.png of the whole page, its size printed. Without Chromium it says so and exits 0
# (the test that calls it is #[ignore]d: `cargo test --profile ci report_html_renders -- --ignored`).
# Usage: scripts/render-report.sh RUN_FOLDER
set -eu
run=${1:?usage: scripts/render-report.sh RUN_FOLDER}
page="$run/report.html"
[ -f "$page" ] || { echo "no $page" >&2; exit 2; }
browser=""
for b in chromium chromium-browser google-chrome google-chrome-stable chrome; do
    if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done
if [ -z "$browser" ]; then
    echo "render-report: no headless Chromium installed (chromium, chromium-browser, google-chrome); skipped"
    exit 0
fi
abs=$(cd "$(dirname "$page")" && pwd)/report.html
shot="$run/report.png"
rm -f "$shot"
# no network: the page is self-contained; a page that asks for any would still render
"$browser" --headless=new --no-sandbox --disable-gpu --hide-scrollbars \
    --window-size=1200,8000 --screenshot="$shot" "file://$abs" >/dev/null 2>&1
[ -s "$shot" ] || { echo "render-report: $browser wrote no screenshot" >&2; exit 1; }
echo "render-report: $shot ($(wc -c <"$shot") bytes) from $browser"
