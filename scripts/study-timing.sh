#!/usr/bin/env bash
# Wall time of a whole study (default the paraffin study: NSGA-II population 100 x 100
# generations, then 6 refined Pareto designs, report and figures) on this machine, release
# build, with its CPU time, the times of its NSGA-II and refinement phases and the machine's
# load average before and after.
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
# (wall, user and system seconds of the study: the CPU time is steadier than the wall time on a
# shared host, whose speed can drift by a third between otherwise identical runs)
TIMEFORMAT='%R %U %S'
# (the study's own summary lines, kept aside, give the phases' times; progress bars are not
# drawn off a terminal)
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! times=$( { time "$dir/karman" study "$problem" --out "$out" "$@" >"$log" 2>&1; } 2>&1 ); then
    cat "$log" >&2
    exit 1
fi
read -r wall user sys <<<"$times"
after=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo "?")
ga=$(sed -n 's/^NSGA-II: .* in \([0-9.]*\) s;.*/\1/p' "$log" | tail -1)
refine=$(sed -n 's/^refined .* in \([0-9.]*\) s$/\1/p' "$log" | tail -1)
echo "$problem: wall time $wall s, CPU $(echo "$user + $sys" | bc) s ($(nproc) cores; load average $before before, $after after; NSGA-II ${ga:-?} s, refinement with its constraint activity ${refine:-?} s); report: $out/report.md"
