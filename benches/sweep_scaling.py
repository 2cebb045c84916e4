"""Throughput of `dd.sweep` on 1 and 2 workers per backend, and a 1000-run Monte Carlo.

Every sweep runs the paper scenario (default config, the whole S) with the plant's parameters
perturbed by up to ±20 %. Throughput is runs per second of wall time over the whole sweep,
best of ``--repeats``; the processes figure includes starting the pool (a sweep starts its
own), the Dask figure does not (the cluster is up before the clock starts, as a user keeps a
client). Prints Markdown tables for benches/README.md.

    python benches/sweep_scaling.py --runs 1000 --repeats 3
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import ddmpc_rs as dd

P, C = dd.RobotParams(), dd.MpcConfig()


def timed(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs per sweep")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--backends", nargs="+", default=["threads", "processes", "dask"])
    args = ap.parse_args()
    kw = {"samples": args.runs, "perturb": 0.2, "seed": 1, "progress": False}

    def run(backend: str, workers: int, client: object = None) -> object:
        return dd.sweep(P, C, "paper", backend=backend, workers=workers, client=client, **kw)

    print(f"load average before: {os.getloadavg()[0]:.2f}")
    single = dd.simulate(P, C, dd.trajectory.paper_s_curve())
    per_run = timed(lambda: dd.simulate(P, C, dd.trajectory.paper_s_curve()), 50)
    print(f"one paper-scenario simulate: {per_run * 1e3:.2f} ms ({len(single)} steps)\n")
    print("| backend | 1 worker runs/s | 2 workers runs/s | speed-up | load (1 min) |")
    print("|---|---|---|---|---|")
    for backend in args.backends:
        rates = []
        for workers in (1, 2):
            if backend == "dask":
                import distributed

                with (
                    distributed.LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=":0",
                    ) as cluster,
                    distributed.Client(cluster) as client,
                ):
                    run(backend, workers, client)  # warm-up: imports on the workers
                    t = timed(lambda c=client, w=workers: run("dask", w, c), args.repeats)
            else:
                t = timed(lambda b=backend, w=workers: run(b, w), args.repeats)
            rates.append(args.runs / t)
        load = os.getloadavg()[0]
        print(
            f"| {backend} | {rates[0]:.0f} | {rates[1]:.0f} | {rates[1] / rates[0]:.2f}x "
            f"| {load:.2f} |"
        )

    start = time.perf_counter()
    table = dd.sweep(P, C, "paper", samples=1000, perturb=0.2, seed=1, progress=False)
    took = time.perf_counter() - start
    rms = table["rms_position_error_m"]
    print(
        f"\n1000-run Monte Carlo, threads, {os.cpu_count()} workers: {took:.2f} s "
        f"({1000 / took:.0f} runs/s); RMS error median {rms.median():.4f} m, "
        f"p90 {rms.quantile(0.9):.4f} m, max {rms.max():.4f} m; "
        f"load {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
