"""karman.optimise and karman.refine against `karman optimise` and `karman refine`: the same
run folder files, byte for byte, and result arrays equal to the folder's CSV files."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import threading

import numpy as np
import pytest

import karman
from conftest import PARAFFIN

GA = dict(seed=5, population=12, generations=3)
RUN_FILES = [
    "manifest.json",
    "schema.json",
    "checkpoint.json",
    "history.json",
    "population.json",
    "population.csv",
    "front.json",
    "front.csv",
]


@pytest.fixture
def ctrl_c_raises():
    """Python's own SIGINT handler for the test: a runner started in the background of a shell
    without job control inherits SIGINT ignored, and Python then installs no handler."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _cli_optimise(karman_cli, out, seed, population, generations, *extra):
    karman_cli(
        "optimise", PARAFFIN, "--out", out, "--seed", seed, "--population", population,
        "--generations", generations, "--quiet", *extra,
    )


def _same_files(a, b, names):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def _csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_optimise_writes_the_cli_run_folder(karman_cli, tmp_path):
    _cli_optimise(karman_cli, tmp_path / "cli", **GA)
    seen = []
    r = karman.optimise(PARAFFIN, out=tmp_path / "py", progress=lambda *a: seen.append(a), **GA)
    _same_files(tmp_path / "cli", tmp_path / "py", RUN_FILES)
    assert r.status == "completed" and r.generations == 3 and r.run == str(tmp_path / "py")
    assert [g for g, *_ in seen] == [0, 1, 2, 3] and seen[-1][1] == 3
    assert r.evaluations == 12 * 4 == seen[-1][2] and r.failed == 0
    # the arrays are population.csv's numbers, with its names
    rows = _csv(tmp_path / "cli" / "population.csv")
    assert len(r.population) == len(rows) == 12
    for k, name in enumerate(r.population.variables):
        np.testing.assert_array_equal(r.population.x[:, k], [float(w[f"x_{name}"]) for w in rows])
    for k, name in enumerate(r.population.response_names):
        np.testing.assert_array_equal(
            r.population.responses[:, k], [float(w[name]) for w in rows], err_msg=name
        )
    assert r.population.objective_names == ["payload", "propellant_mass"]
    assert len(r.front) == len(_csv(tmp_path / "cli" / "front.csv"))
    assert [g["generation"] for g in r.history["generations"]] == [0, 1, 2, 3]
    # another seed is another run (the byte comparison can fail)
    other = karman.optimise(PARAFFIN, out=tmp_path / "other", **{**GA, "seed": 6})
    assert not np.array_equal(other.population.x, r.population.x)
    assert set(r.population.to_pandas().columns) >= {"x_payload_mass", "violation", "rank"}


def test_optimise_interrupted_leaves_a_whole_folder_that_resumes_to_the_cli_run(
    karman_cli, tmp_path, ctrl_c_raises
):
    _cli_optimise(karman_cli, tmp_path / "cli", **GA)

    def ctrl_c(generation, total, evaluations, feasible):
        if generation == 1:
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        karman.optimise(PARAFFIN, out=tmp_path / "py", progress=ctrl_c, **GA)
    py = tmp_path / "py"
    assert not list(py.glob("*.tmp")) and not (py / "karman.lock").exists()
    assert json.loads((py / "checkpoint.json").read_text())["generation"] == 1
    assert json.loads((py / "front.json").read_text())["generations"] == 1
    with pytest.raises(karman.InputError, match="did not finish"):
        karman.refine(py, payloads=[10.0], tolerance=1e-3)
    r = karman.optimise(PARAFFIN, out=py, resume=True)
    assert r.generations == 3
    _same_files(tmp_path / "cli", py, RUN_FILES)


def test_optimise_stops_at_a_signal_that_arrives_while_rust_runs(tmp_path, ctrl_c_raises):
    # SIGINT while the GIL is released: seen at the end of the generation (check_signals)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            karman.optimise(PARAFFIN, out=tmp_path, seed=2, population=12, generations=500)
    finally:
        timer.cancel()
    g = json.loads((tmp_path / "checkpoint.json").read_text())["generation"]
    assert 0 <= g < 500 and json.loads((tmp_path / "front.json").read_text())["generations"] == g
    assert json.loads((tmp_path / "history.json").read_text())["generations"][-1]["generation"] == g
    assert not list(tmp_path.glob("*.tmp")) and not (tmp_path / "karman.lock").exists()
    r = karman.optimise(PARAFFIN, out=tmp_path, resume=True, generations=g + 1)
    assert r.status == "completed" and r.generations == g + 1


def test_optimise_errors_are_named(tmp_path):
    karman.optimise(PARAFFIN, out=tmp_path, seed=1, population=4, generations=0)
    with pytest.raises(karman.InputError, match="another run's files"):
        karman.optimise(PARAFFIN, out=tmp_path, seed=1, population=4, generations=0)
    with pytest.raises(karman.InputError, match="--seed"):
        karman.optimise(PARAFFIN, out=tmp_path, seed=2, resume=True)
    with pytest.raises(karman.InputError, match="no such file|No such file"):
        karman.optimise(tmp_path / "missing.toml", out=tmp_path / "x")


def test_refine_writes_the_cli_refined_designs(karman_cli, tmp_path):
    _cli_optimise(karman_cli, tmp_path / "cli", **GA)
    shutil.copytree(tmp_path / "cli", tmp_path / "py")
    # one payload target at a loose tolerance: a certified point in about 3 s
    karman_cli(
        "refine", PARAFFIN, "--from", tmp_path / "cli", "--payloads", "10", "--tolerance", "1e-3"
    )
    r = karman.refine(tmp_path / "py", payloads=[10.0], tolerance=1e-3)
    _same_files(
        tmp_path / "cli",
        tmp_path / "py",
        ["refined.json", "refined.csv", "activity.json", "report.md", "schema.json"],
    )
    assert r.problem_file == str(PARAFFIN) and r.objective == "propellant_mass"
    (row,) = _csv(tmp_path / "cli" / "refined.csv")
    assert r.status == ["Refined"] and r.certified.tolist() == [True]
    np.testing.assert_array_equal(
        r.kkt[0], [float(row[k]) for k in ("stationarity", "feasibility", "complementarity")]
    )
    assert (r.kkt[0] <= 1e-3).all()
    np.testing.assert_array_equal(r.x[0], [float(row[f"x_{v}"]) for v in r.variables])
    d = r.designs[0]
    assert d.responses["propellant_mass"] == float(row["propellant_mass"]) == r.objectives[0, 1]
    assert r.objectives[0, 0] >= 10.0 and d.constraints
    # a second refinement needs force, as the CLI's
    with pytest.raises(karman.InputError, match="force"):
        karman.refine(tmp_path / "py", payloads=[10.0], tolerance=1e-3)


def test_refine_errors_are_named(karman_cli, tmp_path):
    _cli_optimise(karman_cli, tmp_path, 1, 4, 1)
    with pytest.raises(karman.InputError, match="tolerance"):
        karman.refine(tmp_path, payloads=[10.0], tolerance=0.0)
    with pytest.raises(karman.InputError, match="max-iterations"):
        karman.refine(tmp_path, payloads=[10.0], max_iterations=0)
    with pytest.raises(karman.InputError, match="payloads.*\\[0, 25\\]"):
        karman.refine(tmp_path, payloads=[30.0])
    with pytest.raises(karman.InputError, match="design index"):
        karman.refine(tmp_path, designs=[99])
    assert not (tmp_path / "refined.json").exists()
