"""karman.pymoo: the adapter's F and G against Problem.evaluate, and the NSGA-II example."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pymoo")

import karman  # noqa: E402
from karman.pymoo import FAILED, KarmanProblem  # noqa: E402
from conftest import ROOT  # noqa: E402


def test_adapter_objectives_and_constraints_in_pymoo_form(paraffin):
    p = KarmanProblem(paraffin)
    assert p.n_var == len(paraffin.free_variables)
    assert p.n_obj == 2 and p.n_ieq_constr == len(paraffin.constraints)
    x = paraffin.named_design("table4_10kg")
    bad = x.copy()
    bad[6] = 61.0  # outside the physical domain of the body diameter
    X = np.vstack([x[p.free], bad[p.free]])
    out = p.evaluate(X, return_as_dictionary=True)
    r = paraffin.evaluate(x)
    # payload maximised (negated), propellant minimised, each over its scale
    assert out["F"][0, 0] == -r["payload"] / 25.0
    assert out["F"][0, 1] == r["propellant_mass"] / 250.0
    G = dict(zip([c[0] for c in paraffin.constraints], out["G"][0]))
    assert G["apogee_lower"] == pytest.approx((100e3 - r["apogee"]) / 100e3, abs=0, rel=1e-15)
    assert G["apogee_upper"] == pytest.approx((r["apogee"] - 110e3) / 100e3, abs=0, rel=1e-15)
    assert G["static_margin_max"] == pytest.approx(r["static_margin_max"] - 6.0, abs=0, rel=1e-15)
    assert (out["F"][1] == FAILED).all() and (out["G"][1] == FAILED).all()


def test_pymoo_nsga2_example_runs_with_a_small_population():
    env = dict(os.environ)
    r = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "pymoo_nsga2.py"), "--population", "16", "--generations", "6"],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].startswith("pymoo NSGA-II:") and lines[1].startswith("karman NSGA-II:")
    hv = [float(line.rsplit(" ", 1)[1]) for line in lines]
    assert all(h >= 0.0 for h in hv)
