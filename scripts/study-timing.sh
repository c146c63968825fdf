#!/usr/bin/env bash
# Wall time of the whole paraffin study (NSGA-II population 100 x 100 generations, then 6
# refined Pareto designs, report and figures) on this machine, release build.
#   scripts/study-timing.sh [extra karman study flags]     (PROFILE=ci: the test profile)
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${PROFILE:-release}
cargo build --profile "$profile" --quiet
dir=${CARGO_TARGET_DIR:-target}/$([ "$profile" = dev ] && echo debug || echo "$profile")
out=${OUT:-runs/timing-sounding-100km-paraffin}
rm -rf "$out"
start=$(date +%s.%N)
"$dir/karman" study problems/sounding-100km-paraffin.toml --out "$out" --quiet "$@"
end=$(date +%s.%N)
echo "wall time: $(echo "$end - $start" | bc) s ($(nproc) cores); report: $out/report.md"
