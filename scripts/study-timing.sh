#!/usr/bin/env bash
# Wall time of a whole study (default the paraffin study: NSGA-II population 100 x 100
# generations, then 6 refined Pareto designs, report and figures) on this machine, release
# build, with the machine's load average before and after.
#   scripts/study-timing.sh [extra karman study flags]
#   PROBLEM=problems/paper/paraffin.toml scripts/study-timing.sh   (another problem file)
#   PROFILE=ci scripts/study-timing.sh                              (the test profile)
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${PROFILE:-release}
problem=${PROBLEM:-problems/sounding-100km-paraffin.toml}
cargo build --profile "$profile" --quiet
dir=${CARGO_TARGET_DIR:-target}/$([ "$profile" = dev ] && echo debug || echo "$profile")
out=${OUT:-runs/timing-$(basename "$problem" .toml)}
rm -rf "$out"
before=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo "?")
start=$(date +%s.%N)
"$dir/karman" study "$problem" --out "$out" --quiet "$@"
end=$(date +%s.%N)
after=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo "?")
echo "$problem: wall time $(echo "$end - $start" | bc) s ($(nproc) cores; load average $before before, $after after); report: $out/report.md"
