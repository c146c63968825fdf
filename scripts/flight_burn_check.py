#!/usr/bin/env python3
"""Where a recorded flight's apogee error arises: in the burn or in the coast.

For each training flight with telemetry (../shared/data/flights/rockets/, see its README for the
origin of every file), compare karman's simulated vertical speed and altitude at karman's own
burnout time, and 2 s later, with the recorded ones (a velocity column where the file has one,
else a local linear fit of the recorded altitude over +-0.3 s). Drag acts little during a burn,
so a burnout speed well above the recorded one points at the thrust curve or the mass, not at
the aerodynamics (docs/validation.md, "Where the remaining overshoots arise").

Run from the repository root after `karman fly problems/validation/flights/NAME.toml` for each
case (each writes runs/NAME/trajectory.csv):

    for f in problems/validation/flights/*.toml; do karman fly "$f" > /dev/null; done
    python3 scripts/flight_burn_check.py

Recorded timing is aligned only as the files give it (t = 0 at their own launch detection);
barometric altitudes lag at high speed, so treat differences of a few percent as noise.
"""
import csv
import os
import sys

DATA = os.path.join("..", "shared", "data", "flights", "rockets")
# case: (file, time column, altitude column, altitude scale to m, vertical-speed column or None)
CASES = {
    "andromeda": ("andromeda/flight_data.csv", 0, 3, 1.0, 4),
    "bella_lui": ("EPFL_Bella_Lui/bella_lui_flight_data_filtered.csv", 2, 3, 1.0, 4),
    "cavour": ("polito/altimeter_cavour.csv", 0, 1, 1.0, 2),
    "genesis": ("genesis/flight_data_faraday.csv", 0, 1, 1.0, None),
    "lince": ("lince/main_data.csv", 0, 1, 1.0, None),
    "ndrt_2020": ("NDRT_2020/ndrt_2020_flight_data.csv", 3, 4, 0.3048, None),
}


def recorded(path, ti, zi, scale, vi):
    t, z, v = [], [], []
    with open(path) as f:
        rows = csv.reader(f)
        next(rows)
        for r in rows:
            try:
                tt, zz = float(r[ti]), float(r[zi]) * scale
                vv = float(r[vi]) if vi is not None else None
            except (ValueError, IndexError):
                continue
            t.append(tt)
            z.append(zz)
            v.append(vv)
    return t, z, v


def interp(ts, ys, t0):
    for i in range(1, len(ts)):
        if ts[i] >= t0:
            f = (t0 - ts[i - 1]) / (ts[i] - ts[i - 1])
            return ys[i - 1] + f * (ys[i] - ys[i - 1])
    return float("nan")


def fit(ts, zs, t0, w=0.3):
    s = [(a, b) for a, b in zip(ts, zs) if t0 - w <= a <= t0 + w]
    if len(s) < 3:
        return float("nan"), float("nan")
    mt = sum(a for a, _ in s) / len(s)
    mz = sum(b for _, b in s) / len(s)
    slope = sum((a - mt) * (b - mz) for a, b in s) / sum((a - mt) ** 2 for a, _ in s)
    return mz + slope * (t0 - mt), slope


def main():
    if not os.path.isdir(DATA):
        sys.exit(f"{DATA} is absent: the recorded flights are not here")
    print(f"{'case':<10} {'t [s]':>6} {'z rec':>8} {'z karman':>9} {'vz rec':>7} {'vz karman':>10} {'vz err':>7}")
    for name, (rel, ti, zi, scale, vi) in CASES.items():
        traj = os.path.join("runs", name, "trajectory.csv")
        if not os.path.exists(traj):
            print(f"{name:<10} (no {traj}: run karman fly on its case first)")
            continue
        with open(traj) as f:
            k = list(csv.DictReader(f))
        kt = [float(r["time_s"]) for r in k]
        kz = [float(r["up_m"]) for r in k]
        kv = [float(r["v_up_mps"]) for r in k]
        tb = max(float(r["time_s"]) for r in k if float(r["thrust_N"]) > 1.0)
        t, z, v = recorded(os.path.join(DATA, rel), ti, zi, scale, vi)
        for t0 in (tb, tb + 2.0):
            zr, vr = fit(t, z, t0)
            if vi is not None:
                vr = interp(t, v, t0)
            vk = interp(kt, kv, t0)
            print(
                f"{name:<10} {t0:6.2f} {zr:8.1f} {interp(kt, kz, t0):9.1f} {vr:7.1f} {vk:10.1f} {100 * (vk / vr - 1):+6.1f}%"
            )


if __name__ == "__main__":
    main()
