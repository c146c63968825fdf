"""karman.Problem against the CLI: `karman evaluate --format json` and `--batch --jacobian`."""

from __future__ import annotations

import json

import numpy as np
import pytest

import karman
from conftest import PARAFFIN, ROOT, cli_json


def test_version_is_the_crate_version():
    cargo = (ROOT / "python" / "Cargo.toml").read_text()
    assert f'version = "{karman.__version__}"' in cargo


def test_variables_and_responses_have_names_bounds_and_units(paraffin):
    names = [v.name for v in paraffin.variables]
    assert names[:3] == ["payload_mass", "thrust", "burn_time"]
    thrust = paraffin.variables[1]
    assert (thrust.lower, thrust.upper, thrust.unit) == (10.0e3, 50.0e3, "N")
    units = {r.name: r.unit for r in paraffin.responses}
    assert units["apogee"] == "m" and units["propellant_mass"] == "kg"
    assert paraffin.design_names == ["ga_19kg", "table4_10kg"]


@pytest.mark.parametrize("design", ["table4_10kg", "ga_19kg"])
def test_evaluate_equals_the_cli_json(paraffin, karman_cli, design):
    cli = cli_json(karman_cli, "evaluate", PARAFFIN, "--design", design, "--format", "json")
    got = paraffin.evaluate(design)
    # every response and expression, bit for bit
    for name, value in {**cli["responses"], **cli["expressions"]}.items():
        assert got[name] == value, name
    assert set(got) == set(cli["responses"]) | set(cli["expressions"])
    assert np.array_equal(paraffin.named_design(design), list(cli["variables"].values()))
    # the same design given as an array, as the free variables only, and by name
    x = paraffin.named_design(design)
    arr = paraffin.evaluate(x, as_array=True)
    assert np.array_equal(arr, [got[n] for n in paraffin.output_names])
    free = [xi for xi, v in zip(x, paraffin.variables) if not v.fixed]
    assert paraffin.evaluate(free) == got
    named = {v.name: xi for v, xi in zip(paraffin.variables, x)}
    assert paraffin.evaluate(named) == got


def _designs(paraffin, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([v.lower for v in paraffin.variables])
    hi = np.array([v.upper for v in paraffin.variables])
    base = paraffin.named_design("table4_10kg")
    # small moves about a feasible design (each still a rocket) and a few random designs
    X = base + (hi - lo) * rng.uniform(-0.03, 0.03, size=(n, len(lo)))
    X = np.clip(X, lo, hi)
    X[::5] = lo + (hi - lo) * rng.uniform(size=(len(X[::5]), len(lo)))
    return X


def test_evaluate_many_equals_evaluate_row_by_row_in_order(paraffin):
    X = _designs(paraffin, 16, 7)
    X[3, 6] = 61.0  # body diameter outside its physical domain: an evaluation error
    r = paraffin.evaluate_many(X)
    assert r.values.shape == (16, len(paraffin.output_names))
    failed = {row for row, _, _ in r.errors}
    assert 3 in failed
    for k, x in enumerate(X):
        if k in failed:
            assert np.isnan(r.values[k]).all()
            with pytest.raises(karman.EvaluationError):
                paraffin.evaluate(x)
        else:
            assert np.array_equal(r.values[k], paraffin.evaluate(x, as_array=True)), k
    # reversed input: reversed output (order kept under the parallel evaluation)
    back = paraffin.evaluate_many(X[::-1])
    assert np.array_equal(back.values[::-1], r.values, equal_nan=True)
    with pytest.raises(karman.EvaluationError, match="row 3"):
        paraffin.evaluate_many(X, raise_on_error=True)


def test_evaluate_many_takes_free_columns_and_names_a_bad_width(paraffin):
    X = _designs(paraffin, 3, 1)
    r = paraffin.evaluate_many(X[:, :5])
    assert len(r.errors) == 3 and r.errors[0][1] == "input"
    assert "5 values; the study has 19 variables" in r.errors[0][2]


def test_jacobian_equals_the_cli_batch_jacobian(paraffin, karman_cli):
    x = paraffin.named_design("table4_10kg")
    line = json.dumps(x.tolist())
    out = json.loads(
        karman_cli("evaluate", PARAFFIN, "--batch", "--jacobian", stdin=line + "\n").stdout
    )
    j = paraffin.jacobian(x)
    assert j.columns == out["jacobian"]["wrt"]
    assert j.rows == list(out["jacobian"]["rows"])
    for name, row in out["jacobian"]["rows"].items():
        assert np.array_equal(j.row(name), row), name
    assert np.array_equal(j.values, [out["responses"][n] for n in j.rows])


def test_a_design_that_is_not_one_of_the_study_is_an_input_error(paraffin):
    with pytest.raises(karman.InputError, match="unknown variable `thrustt`"):
        paraffin.evaluate({"thrustt": 1.0})
    with pytest.raises(karman.InputError, match="missing variables: thrust"):
        x = paraffin.named_design("table4_10kg")
        paraffin.evaluate({v.name: xi for v, xi in zip(paraffin.variables, x) if v.name != "thrust"})
    with pytest.raises(karman.InputError, match="unknown design"):
        paraffin.named_design("no_such_design")
    assert issubclass(karman.InputError, karman.KarmanError)
    assert issubclass(karman.EvaluationError, karman.KarmanError)


def test_load_errors_carry_the_cli_file_line_and_key_message(tmp_path, karman_cli):
    text = PARAFFIN.read_text()
    engine = (ROOT / "problems" / "engines" / "study-paraffin-n2o.toml").as_posix()
    text = text.replace('engine = "engines/study-paraffin-n2o.toml"', f'engine = "{engine}"')
    bad = text.replace("thrust = { lower = 10.0e3, upper = 50.0e3 }", "thrust = { lower = 10.0e3, upper = -5.0 }")
    assert bad != text
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with pytest.raises(karman.InputError) as e:
        karman.Problem.load(f)
    message = str(e.value)
    assert f"{f}:" in message and "thrust" in message
    cli = karman_cli("evaluate", f, "--design", "table4_10kg", check=False)
    assert cli.returncode == 2
    assert cli.stderr.strip() == f"error: {message}"
