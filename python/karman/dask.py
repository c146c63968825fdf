"""Campaigns larger than one machine on Dask (``dask.distributed``; docs/scaling.md).

:func:`evaluate_many` splits the designs into chunks and :func:`montecarlo` the sample indices
into ranges, ship the input file's text and every data file it names (the engine file of a
study problem; the thrust curve, aerodynamic tables, ... of a vehicle file: :func:`bundle`) to
the workers, and gather the results in input order: the same numbers as
``problem.evaluate_many(X)`` and ``karman.montecarlo(...)`` in process. Each worker loads a
shipped file once and keeps it (a model is built once per worker process, not once per task).

Needs ``dask[distributed]``.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import tempfile
from typing import Any

import numpy as np

from . import BatchResult, MonteCarlo, Problem, _karman

_LOADED: dict[tuple[str, str], Any] = {}


def bundle(path: str | os.PathLike[str] | Problem) -> dict[str, Any]:
    """The files a worker needs to rebuild an input file (a study problem or a vehicle file,
    or a :class:`~karman.Problem`): the file and every file it names, found by its string
    values (relative to the file, and so on through the TOML files it names), as bytes by
    their path relative to the folder that holds them all, so that the file's relative names
    still resolve on the worker. karman's own data (thermochemistry, propellants, materials)
    is not shipped: each worker's package has it."""
    if isinstance(path, Problem):
        path = path.path
    files = [pathlib.Path(os.path.abspath(p)) for p in _karman.referenced_files(os.fspath(path))]
    root = pathlib.Path(os.path.commonpath([os.fspath(f.parent) for f in files]))
    out: dict[str, Any] = {"main": files[0].relative_to(root).as_posix()}
    for f in files:
        out[f"file:{f.relative_to(root).as_posix()}"] = f.read_bytes()
    return out


def _materialise(b: dict[str, Any]) -> pathlib.Path:
    """Write a bundle into a temporary folder of this worker: the main file's path."""
    root = pathlib.Path(tempfile.mkdtemp(prefix="karman-dask-"))
    for k, data in b.items():
        if k.startswith("file:"):
            f = root / k[len("file:") :]
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(data if isinstance(data, bytes) else data.encode())
    return root / b["main"]


def _key(kind: str, b: dict[str, Any]) -> tuple[str, str]:
    return kind, hashlib.sha256(repr(sorted(b.items())).encode()).hexdigest()


def _problem(b: dict[str, Any]) -> Problem:
    key = _key("problem", b)
    p = _LOADED.get(key)
    if p is None:
        p = Problem.load(os.fspath(_materialise(b)))
        _LOADED[key] = p
    return p


def _chunk(b: dict[str, Any], X: np.ndarray) -> tuple[np.ndarray, list[tuple[int, str, str]]]:
    r = _problem(b).evaluate_many(X)
    return r.values, r.errors


def evaluate_many(problem: Problem, X: Any, client: Any, chunk: int = 64) -> BatchResult:
    """``problem.evaluate_many(X)`` on the Dask cluster of ``client``, ``chunk`` rows a task;
    rows in input order, failed rows NaN and listed in ``errors`` with their row in ``X``."""
    A = np.ascontiguousarray(np.asarray(X, dtype=np.float64))
    if A.ndim != 2:
        raise ValueError("evaluate_many: a 2-D array of designs")
    (b,) = client.scatter([bundle(problem)], broadcast=True, hash=False)
    starts = list(range(0, len(A), chunk))
    futures = [client.submit(_chunk, b, A[s : s + chunk], pure=False) for s in starts]
    parts = client.gather(futures)
    values = (
        np.vstack([v for v, _ in parts]) if parts else np.empty((0, len(problem.output_names)))
    )
    errors = [(s + row, kind, msg) for s, (_, e) in zip(starts, parts) for row, kind, msg in e]
    return BatchResult(values, list(problem.output_names), errors)


def _plan(b: dict[str, Any], to: str) -> Any:
    key = _key(f"montecarlo-{to}", b)
    p = _LOADED.get(key)
    if p is None:
        p = _karman.MonteCarloPlan.load(os.fspath(_materialise(b)), to)
        _LOADED[key] = p
    return p


def _samples(
    b: dict[str, Any], to: str, seed: int, start: int, end: int
) -> tuple[list[float], list[float], list[str]]:
    """Samples ``start..end`` of the run seeded by ``seed`` (a task of :func:`montecarlo`)."""
    return _plan(b, to).run_range(seed, start, end)


def montecarlo(
    vehicle_path: str | os.PathLike[str],
    samples: int,
    seed: int,
    client: Any,
    chunk: int = 100,
    to: str = "apogee",
) -> MonteCarlo:
    """``karman.montecarlo(vehicle_path, samples, seed, to)`` on the Dask cluster of
    ``client``: the sample indices are split into ranges of ``chunk`` samples, one task each;
    every sample draws its inputs from its own random stream of the seed, so the samples,
    gathered in index order, and the summary (computed here, with the nominal flight) are the
    in-process run's and ``karman montecarlo``'s (``samples.csv``, ``summary.json``) bit for
    bit. The vehicle file is checked here first (a bad file raises before any task)."""
    if samples < 1:
        raise _karman.InputError(f"invalid samples = {samples}: at least 1")
    if chunk < 1:
        raise _karman.InputError(f"invalid chunk = {chunk}: at least 1")
    plan = _karman.MonteCarloPlan.load(os.fspath(vehicle_path), to)
    (b,) = client.scatter([bundle(vehicle_path)], broadcast=True, hash=False)
    starts = list(range(0, samples, chunk))
    futures = [
        client.submit(_samples, b, to, seed, s, min(s + chunk, samples), pure=False)
        for s in starts
    ]
    parts = client.gather(futures)
    drawn = [v for p in parts for v in p[0]]
    values = [v for p in parts for v in p[1]]
    status = [v for p in parts for v in p[2]]
    summary = plan.summary(samples, seed, drawn, values, status)
    return MonteCarlo._of(summary, plan.input_names(), drawn, plan.response_names(), values, status)
