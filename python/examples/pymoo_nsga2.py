"""pymoo's NSGA-II on the paraffin study beside karman's own NSGA-II (`karman optimise`).

    python python/examples/pymoo_nsga2.py [--population 40] [--generations 25] [--karman PATH]

Both start from a population holding the file's named designs (karman seeds them itself) and
run the same number of evaluations; the hypervolume of each feasible front is computed by pymoo
with one reference point (payload 0 kg, propellant 400 kg, in the scaled minimisation form of
karman.pymoo) so the two figures are comparable. Prints one line per optimiser.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import tempfile

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize

import karman
from karman.pymoo import KarmanProblem

ROOT = pathlib.Path(__file__).resolve().parents[2]
STUDY = ROOT / "problems" / "sounding-100km-paraffin.toml"


def hypervolume(problem: KarmanProblem, F: np.ndarray) -> float:
    """pymoo's hypervolume of the scaled objectives F against payload 0, propellant 400 kg."""
    ref = problem.objectives_of(np.array([[0.0] * len(problem.karman.output_names)]))[0]
    for j, (name, _, _, scale) in enumerate(problem._obj):
        if name == "propellant_mass":
            ref[j] = 400.0 / scale
    return float(HV(ref_point=ref)(F)) if len(F) else 0.0


def run_pymoo(problem: KarmanProblem, population: int, generations: int, seed: int):
    named = np.array([problem.karman.named_design(n)[problem.free] for n in problem.karman.design_names])
    rng = np.random.default_rng(seed)
    rest = problem.xl + (problem.xu - problem.xl) * rng.uniform(size=(population - len(named), problem.n_var))
    algorithm = NSGA2(pop_size=population, sampling=np.vstack([named, rest]))
    res = minimize(problem, algorithm, ("n_gen", generations), seed=seed, verbose=False)
    opt = res.opt
    if opt is None or len(opt) == 0:
        return np.empty((0, problem.n_obj))
    feasible = opt.get("CV").ravel() <= 0.0
    return np.atleast_2d(opt.get("F"))[feasible]


def run_karman(problem: KarmanProblem, cli: str, population: int, generations: int, seed: int):
    with tempfile.TemporaryDirectory() as out:
        subprocess.run(
            [cli, "optimise", str(STUDY), "--population", str(population), "--generations", str(generations),
             "--seed", str(seed), "--out", out, "--quiet", "--force"],
            check=True, capture_output=True,
        )
        front = json.loads((pathlib.Path(out) / "front.json").read_text())["designs"]
    X = np.array([d["x"] for d in front]) if front else np.empty((0, len(problem.karman.variables)))
    v = problem.karman.evaluate_many(X).values if len(X) else np.empty((0, len(problem.karman.output_names)))
    return problem.objectives_of(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--population", type=int, default=40)
    ap.add_argument("--generations", type=int, default=25)
    ap.add_argument("--seed", type=int, default=1)
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    ap.add_argument("--karman", default=str(pathlib.Path(target) / "ci" / "karman"))
    a = ap.parse_args()
    problem = KarmanProblem(karman.Problem.load(STUDY))
    F = run_pymoo(problem, a.population, a.generations, a.seed)
    K = run_karman(problem, a.karman, a.population, a.generations, a.seed)
    print(f"pymoo NSGA-II:  {len(F)} feasible front designs, hypervolume {hypervolume(problem, F):.6f}")
    print(f"karman NSGA-II: {len(K)} feasible front designs, hypervolume {hypervolume(problem, K):.6f}")


if __name__ == "__main__":
    main()
