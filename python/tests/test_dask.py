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


DISPERSED = __import__("conftest").ROOT / "data" / "validation" / "rocketpy" / "montecarlo.toml"


def test_dask_montecarlo_equals_the_local_run_and_the_cli(client, karman_cli, tmp_path):
    import csv
    import json

    karman_cli(
        "montecarlo", DISPERSED, "--samples", "50", "--seed", "3", "--out", tmp_path, "--quiet"
    )
    local = karman.montecarlo(DISPERSED, samples=50, seed=3)
    remote = karman.dask.montecarlo(DISPERSED, 50, 3, client, chunk=7)
    assert remote.summary == local.summary == json.loads((tmp_path / "summary.json").read_text())
    assert remote.status == local.status
    for part in ("inputs", "responses"):
        a, b = getattr(remote, part), getattr(local, part)
        assert list(a) == list(b)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    rows = list(csv.DictReader(open(tmp_path / "samples.csv")))
    for name, column in remote.inputs.items():
        np.testing.assert_array_equal(column, [float(r[name]) for r in rows], err_msg=name)
    # the files shipped: the vehicle file, its thrust curve and its aerodynamic table
    b = karman.dask.bundle(DISPERSED)
    assert b["main"] == "montecarlo.toml"
    assert sorted(k for k in b if k.startswith("file:")) == [
        "file:aero.csv", "file:montecarlo.toml", "file:thrust_x1.csv"
    ]
    with pytest.raises(karman.InputError, match="no \\[dispersion\\]"):
        karman.dask.montecarlo(DISPERSED.parents[3] / "problems" / "validation" / "p1b-flight.toml", 4, 1, client)


def test_dask_montecarlo_throughput_of_one_and_two_workers(client):
    n = 600
    (b,) = client.scatter([karman.dask.bundle(DISPERSED)], broadcast=True, hash=False)
    workers = list(client.scheduler_info()["workers"])
    # each worker loads the vehicle once
    client.gather(
        [client.submit(karman.dask._samples, b, "apogee", 1, 0, 2, workers=[w], pure=False) for w in workers]
    )
    rates, runs = {}, {}
    for k in (1, 2):
        c0 = time.perf_counter()
        fs = [
            client.submit(karman.dask._samples, b, "apogee", 1, s, s + 50, workers=workers[:k], pure=False)
            for s in range(0, n, 50)
        ]
        runs[k] = client.gather(fs)
        rates[k] = n / (time.perf_counter() - c0)
    print(f"\ndask montecarlo throughput: 1 worker {rates[1]:.0f}/s, 2 workers {rates[2]:.0f}/s")
    # the same samples wherever they flew (the rates are the measurement: on this 2-core
    # machine shared with builds, two workers are not reliably faster than one)
    for one, two in zip(runs[1], runs[2]):
        assert one[0] == two[0] and one[2] == two[2]
        assert np.array_equal(one[1], two[1], equal_nan=True)
    assert sum(len(p[2]) for p in runs[1]) == n
