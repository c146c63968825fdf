"""karman.montecarlo against `karman montecarlo` (its summary.json and samples.csv)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import karman
from conftest import ROOT

DISPERSED = ROOT / "data" / "validation" / "rocketpy" / "montecarlo.toml"


def test_montecarlo_equals_the_cli(karman_cli, tmp_path):
    karman_cli(
        "montecarlo", DISPERSED, "--samples", "64", "--seed", "3", "--out", tmp_path, "--quiet"
    )
    mc = karman.montecarlo(DISPERSED, samples=64, seed=3)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert mc.summary == summary
    rows = list(csv.DictReader(open(tmp_path / "samples.csv")))
    assert len(rows) == 64 and mc.status == ["ok"] * 64
    for name, column in mc.inputs.items():
        np.testing.assert_array_equal(column, [float(r[name]) for r in rows], err_msg=name)
    np.testing.assert_array_equal(mc.responses["apogee_m"], [float(r["apogee_m"]) for r in rows])
    # another seed is another run (the comparison above can fail)
    other = karman.montecarlo(DISPERSED, samples=64, seed=4)
    assert other.summary["responses"]["apogee_m"] != summary["responses"]["apogee_m"]
    assert set(mc.to_pandas().columns) >= {"thrust_scale", "status", "apogee_m"}


def test_montecarlo_errors_are_named():
    with pytest.raises(karman.InputError, match="no \\[dispersion\\]"):
        karman.montecarlo(ROOT / "problems" / "validation" / "p1b-flight.toml", samples=4)
    with pytest.raises(karman.InputError, match="apogee"):
        karman.montecarlo(DISPERSED, samples=4, to="orbit")
    with pytest.raises(karman.InputError, match="samples"):
        karman.montecarlo(DISPERSED, samples=0)
    with pytest.raises(karman.InputError, match="recovery"):
        karman.montecarlo(DISPERSED, samples=4, to="landing")
