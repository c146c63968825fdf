#!/usr/bin/env bash
# Run-to-run spread of NSGA-II on a study (population and generations from the file): for
# each seed, the front's payload range and the propellant of its designs nearest 10 and 25 kg
# (within 1 kg; "-" where the front has none). Needs jq.
#   scripts/ga-seed-spread.sh [FILE] [SEEDS...]   (default: the paraffin study, seeds 1-8)
set -euo pipefail
cd "$(dirname "$0")/.."
file=${1:-problems/sounding-100km-paraffin.toml}
shift || true
seeds=${*:-1 2 3 4 5 6 7 8}
cargo build --release --quiet
printf '%-5s %-14s %-18s %-18s\n' seed "front payload" "propellant 10 kg" "propellant 25 kg"
for s in $seeds; do
    out=runs/ga-seed-spread/seed-$s
    rm -rf "$out"
    ./target/release/karman optimise "$file" --seed "$s" --out "$out" --quiet > /dev/null
    jq -r --arg s "$s" '
        [.designs[] | select(.failure == null) | {p: .responses[0], m: .responses[1]}] as $f
        | def near(t): ([$f[] | select((.p - t) | fabs <= 1.0)] | min_by((.p - t) | fabs) | if . == null then "-" else "\(.m * 10 | round / 10) (\(.p * 10 | round / 10) kg)" end);
        if ($f | length) == 0 then "\($s)\tno feasible design\t-\t-"
        else "\($s)\t\([$f[].p] | min * 10 | round / 10)-\([$f[].p] | max * 10 | round / 10) kg\t\(near(10))\t\(near(25))" end' \
        "$out/front.json" | awk -F'\t' '{printf "%-5s %-14s %-18s %-18s\n", $1, $2, $3, $4}'
done
