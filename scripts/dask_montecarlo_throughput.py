"""Throughput of karman.dask.montecarlo's tasks on a LocalCluster of 2 one-thread workers,
on 1 and on 2 of them, and of the in-process karman.montecarlo (docs/scaling.md).

    .venv/bin/python scripts/dask_montecarlo_throughput.py [SAMPLES]
"""

import os
import pathlib
import sys
import time

os.environ["RAYON_NUM_THREADS"] = "1"  # one Rust thread per worker process

from distributed import Client, LocalCluster  # noqa: E402

import karman  # noqa: E402
import karman.dask  # noqa: E402

VEHICLE = pathlib.Path(__file__).resolve().parents[1] / "data/validation/rocketpy/montecarlo.toml"

if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1200
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
    )
    c = Client(cluster)
    (b,) = c.scatter([karman.dask.bundle(VEHICLE)], broadcast=True, hash=False)
    workers = list(c.scheduler_info()["workers"])
    c.gather([c.submit(karman.dask._samples, b, "apogee", 1, 0, 2, workers=[w], pure=False) for w in workers])
    for rep in range(3):
        for k in (1, 2):
            t = time.perf_counter()
            fs = [
                c.submit(karman.dask._samples, b, "apogee", 1, s, min(s + 100, n), workers=workers[:k], pure=False)
                for s in range(0, n, 100)
            ]
            c.gather(fs)
            print(f"{k} worker(s): {n / (time.perf_counter() - t):.0f} samples/s", flush=True)
    t = time.perf_counter()
    karman.dask.montecarlo(VEHICLE, n, 1, c, chunk=100)
    print(f"karman.dask.montecarlo, 2 workers: {n / (time.perf_counter() - t):.0f} samples/s")
    c.close()
    cluster.close()
    t = time.perf_counter()
    karman.montecarlo(VEHICLE, samples=n, seed=1)
    print(f"in process (karman.montecarlo, one thread): {n / (time.perf_counter() - t):.0f} samples/s")
