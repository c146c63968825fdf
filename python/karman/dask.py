"""Campaigns larger than one machine on Dask (``dask.distributed``; docs/scaling.md).

:func:`evaluate_many` splits the designs into chunks, ships the problem file's text and the
engine file it names (the rest of karman's data is bundled in the package) to the workers, and
gathers the results in input order: the same numbers as ``problem.evaluate_many(X)`` in
process. Each worker loads a shipped problem once and keeps it (a model is built once per
worker process, not once per task).

Needs ``dask[distributed]``.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import tempfile
import re
from typing import Any

import numpy as np

from . import BatchResult, Problem

_LOADED: dict[str, Problem] = {}


def bundle(problem: Problem) -> dict[str, str]:
    """The files a worker needs to rebuild ``problem``: the problem file's text and the engine
    file it names, by their path relative to the problem file."""
    path = pathlib.Path(problem.path)
    text = path.read_text()
    files = {path.name: text}
    m = re.search(r'^engine\s*=\s*"([^"]+)"', text, re.MULTILINE)
    if m:
        files[m.group(1)] = (path.parent / m.group(1)).read_text()
    return {"main": path.name, **{f"file:{k}": v for k, v in files.items()}}


def _problem(b: dict[str, str]) -> Problem:
    key = hashlib.sha256(repr(sorted(b.items())).encode()).hexdigest()
    p = _LOADED.get(key)
    if p is None:
        root = pathlib.Path(tempfile.mkdtemp(prefix="karman-dask-"))
        for k, text in b.items():
            if k.startswith("file:"):
                f = root / k[len("file:") :]
                f.parent.mkdir(parents=True, exist_ok=True)
                f.write_text(text)
        p = Problem.load(os.fspath(root / b["main"]))
        _LOADED[key] = p
    return p


def _chunk(b: dict[str, str], X: np.ndarray) -> tuple[np.ndarray, list[tuple[int, str, str]]]:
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
