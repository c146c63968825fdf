"""karman.dask on a LocalCluster of 2 workers (1 thread each): the in-process results, in order."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

from distributed import Client, LocalCluster  # noqa: E402

import karman.dask  # noqa: E402
from test_problem import _designs  # noqa: E402


@pytest.fixture(scope="module")
def client():
    # one Rust thread per worker process, so that 1 and 2 workers compare
    os.environ["RAYON_NUM_THREADS"] = "1"
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_dask_evaluate_many_equals_the_in_process_run(paraffin, client):
    X = _designs(paraffin, 40, 11)
    X[5, 6] = 61.0
    local = paraffin.evaluate_many(X)
    remote = karman.dask.evaluate_many(paraffin, X, client, chunk=7)
    assert np.array_equal(remote.values, local.values, equal_nan=True)
    assert remote.errors == local.errors and local.errors[0][0] == 5


def test_dask_throughput_of_one_and_two_workers(paraffin, client):
    X = np.tile(paraffin.named_design("table4_10kg"), (160, 1))
    X[:, 1] *= np.linspace(0.97, 1.03, len(X))
    karman.dask.evaluate_many(paraffin, X[:8], client, chunk=4)  # each worker loads the problem
    rates = {}
    workers = list(client.scheduler_info()["workers"])
    for n in (1, 2):
        c0 = time.perf_counter()
        with client.as_current():
            r = _run_on(client, paraffin, X, workers[:n])
        rates[n] = len(X) / (time.perf_counter() - c0)
        assert not r.errors
    print(f"\ndask throughput: 1 worker {rates[1]:.0f}/s, 2 workers {rates[2]:.0f}/s")
    # (2 cores: two one-thread workers are not slower than one; the figure is the measurement)
    assert rates[2] > 0.8 * rates[1]


def _run_on(client, problem, X, workers):
    (b,) = client.scatter([karman.dask.bundle(problem)], broadcast=True, hash=False)
    starts = list(range(0, len(X), 16))
    fs = [client.submit(karman.dask._chunk, b, X[s : s + 16], workers=workers, pure=False) for s in starts]
    parts = client.gather(fs)
    return karman.BatchResult(np.vstack([v for v, _ in parts]), [], [e for _, es in parts for e in es])
