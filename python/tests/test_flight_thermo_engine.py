"""karman.fly, karman.thermo and karman.engine against `karman fly|thermo|engine --format json`."""

from __future__ import annotations

import numpy as np
import pytest

import karman
from conftest import ROOT, cli_json

P1B = ROOT / "problems" / "validation" / "p1b-flight.toml"


def test_fly_equals_the_cli(karman_cli, tmp_path):
    cli = cli_json(karman_cli, "fly", P1B, "--format", "json", "--out", tmp_path)
    t = karman.fly(P1B)
    cli.pop("trajectory", None)
    assert t.summary == cli
    assert t.apogee == cli["apogee"]["altitude"]
    assert t.outcome == "completed"
    assert set(t.events) >= {"rail_exit", "burnout", "apogee"}
    # the trajectory: the CLI's trajectory.csv columns, and the summary's extremes
    csv = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    assert len(t) == len(csv)
    for col, k in [("time", 0), ("east", 1), ("up", 3), ("v_up", 6), ("mach", 8), ("static_margin", 9)]:
        np.testing.assert_allclose(t.columns[col], csv[:, k], rtol=1e-9, atol=1e-9, err_msg=col)
    assert t.up.max() == pytest.approx(cli["apogee"]["altitude"], rel=1e-3)
    assert t.mach.max() <= cli["max_mach"]["value"] * (1 + 1e-12)
    q = t.dynamic_pressure
    assert q.max() <= cli["max_dynamic_pressure"]["value"] * (1 + 1e-12)
    assert q.max() == pytest.approx(cli["max_dynamic_pressure"]["value"], rel=0.02)
    assert t.phase[0] == "rail"


def test_fly_overrides_equal_the_cli_on_the_edited_file(karman_cli, tmp_path):
    text = P1B.read_text()
    edited = (
        text.replace('file = "p1b.toml"', f'file = "{(P1B.parent / "p1b.toml").as_posix()}"')
        .replace('problem = "../engines/p1b.toml"', f'problem = "{(ROOT / "problems" / "engines" / "p1b.toml").as_posix()}"')
        .replace("elevation_deg = 80.0", "elevation_deg = 86.0")
    )
    assert "86.0" in edited
    f = tmp_path / "p1b-86.toml"
    f.write_text(edited)
    cli = cli_json(karman_cli, "fly", f, "--format", "json", "--out", tmp_path / "out")
    t = karman.fly(P1B, overrides={"launch.elevation_deg": 86.0})
    assert t.apogee == cli["apogee"]["altitude"]
    assert t.apogee != karman.fly(P1B).apogee
    assert karman.fly(P1B, launch__elevation_deg=86.0).apogee == t.apogee


def test_fly_names_a_bad_key_path(tmp_path):
    with pytest.raises(karman.InputError, match="no key `no_such_key`"):
        karman.fly(P1B, overrides={"launch.no_such_key": 1.0})
    with pytest.raises(karman.InputError, match="p1b-flight.toml"):
        karman.fly(P1B, overrides={"launch[": 1.0})
    with pytest.raises(karman.InputError):
        karman.fly(tmp_path / "missing.toml")


def test_trajectory_to_pandas():
    pd = pytest.importorskip("pandas")
    t = karman.fly(P1B)
    df = t.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert len(df) == len(t) and "dynamic_pressure" in df and "phase" in df
    assert df["up"].to_numpy().tolist() == t.up.tolist()


@pytest.mark.parametrize("ox,fuel,pc,of,eps", [("N2O", "paraffin", "3MPa", 7.0, 40.0), ("LOX", "HTPB", "5MPa", 2.2, 10.0)])
def test_thermo_equals_the_cli(karman_cli, ox, fuel, pc, of, eps):
    cli = cli_json(
        karman_cli, "thermo", "--ox", ox, "--fuel", fuel, "--pc", pc, "--of", str(of), "--eps", str(eps), "--format", "json"
    )
    got = karman.thermo(ox, fuel, pc, of, eps)
    assert got == cli
    assert karman.thermo(ox, fuel, karman._karman.parse_pressure(pc), of, eps) == cli


def test_thermo_errors():
    with pytest.raises(karman.InputError, match="unknown"):
        karman.thermo("N2O", "unobtainium", 3e6, 7.0, 40.0)
    with pytest.raises(karman.InputError, match="pressure"):
        karman.thermo("N2O", "paraffin", "3", 7.0, 40.0)


def test_engine_equals_the_cli(karman_cli, tmp_path):
    f = ROOT / "problems" / "engines" / "p1b.toml"
    cli = cli_json(karman_cli, "engine", f, "--format", "json", "--out", tmp_path)
    e = karman.engine(f)
    assert e.summary == cli
    csv = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(e.history["thrust_n"], csv[:, 1], rtol=1e-9)
    assert e.history["thrust_n"].max() == pytest.approx(cli["peak_thrust_n"], rel=1e-2)
