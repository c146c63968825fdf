"""Shared fixtures: the repository root, the karman CLI (built by `cargo test --profile ci`)
and a runner that returns its standard output."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PARAFFIN = ROOT / "problems" / "sounding-100km-paraffin.toml"


def _cli() -> pathlib.Path:
    if os.environ.get("KARMAN_BIN"):
        return pathlib.Path(os.environ["KARMAN_BIN"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "ci" / "karman"
    if not exe.exists():
        subprocess.run(
            ["cargo", "build", "--profile", "ci", "--bin", "karman"], cwd=ROOT, check=True
        )
    return exe


@pytest.fixture(scope="session")
def karman_cli():
    exe = _cli()

    def run(*args: str, stdin: str | None = None, check: bool = True, cwd=None):
        r = subprocess.run(
            [str(exe), *map(str, args)],
            input=stdin,
            capture_output=True,
            text=True,
            cwd=cwd or ROOT,
        )
        if check and r.returncode != 0:
            raise AssertionError(f"karman {' '.join(map(str, args))}: {r.returncode}\n{r.stderr}")
        return r

    return run


@pytest.fixture(scope="session")
def paraffin():
    import karman

    return karman.Problem.load(PARAFFIN)


def cli_json(run, *args: str):
    return json.loads(run(*args).stdout)
