"""Throughput of `dd.sweep` on 1 and 2 workers per backend, and a 1000-run Monte Carlo.

Every sweep runs the paper scenario (default config, the whole S) with the plant's parameters
perturbed by up to ±20 %. Throughput is runs per second of wall time over the whole sweep,
best of ``--repeats`` (1 and 2 workers alternating); the processes figure includes starting
the pool (every sweep starts its own; the fork server is up after the warm-up), the Dask figure
does not (the clusters are up before the clock starts, as a user keeps a client). Prints
Markdown tables for benches/README.md.

    python benches/sweep_scaling.py --runs 1000 --repeats 3
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import ddmpc_rs as dd

P, C = dd.RobotParams(), dd.MpcConfig()


def seconds(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


@contextlib.contextmanager
def clients(backend: str) -> Iterator[dict[int, object]]:
    """A Dask client per worker count (the clusters are up before any clock starts)."""
    if backend != "dask":
        yield {1: None, 2: None}
        return
    import distributed

    with contextlib.ExitStack() as stack:
        out: dict[int, object] = {}
        for workers in (1, 2):
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
                )
            )
            out[workers] = stack.enter_context(distributed.Client(cluster))
        yield out


def native_args(r: Any, traj: object) -> tuple[object, ...]:
    """The arguments of the native `_core.simulate` for one planned run: what the sweep's
    wrapper hands it."""
    params = r.params
    if not isinstance(params, dd.RobotParams):
        params = dd.RobotParams(**params)
    return (
        params.native,
        r.config.native,
        traj,
        None,
        dd.RobotParams(**r.plant).native,
        r.plant_substep,
        (0.0, 0.0, 0.0),
        None,
        (0.0, 0.0),
    )


def wrapper_share(runs: int = 3, repeats: int = 200) -> None:
    """The part of a run that holds the GIL: the Python around the native simulation."""
    from ddmpc_rs import _core
    from ddmpc_rs.sweep import _run_chunk, plan_sweep

    plan = plan_sweep(P, C, "paper", samples=runs, perturb=0.2, seed=1)
    traj = dd.trajectory.paper_s_curve()
    for r in plan.runs:
        whole = min(seconds(lambda r=r: _run_chunk([r])) for _ in range(repeats))
        native = min(
            seconds(lambda r=r: _core.simulate(*native_args(r, traj))) for _ in range(repeats)
        )
        print(
            f"run {r.run}: whole {whole * 1e3:.3f} ms, native simulate {native * 1e3:.3f} ms, "
            f"wrapper {(whole - native) * 1e6:.0f} us ({(whole - native) / whole:.1%})"
        )


def native_ceiling(runs: int, repeats: int) -> tuple[float, float]:
    """Runs per second of the bare native `simulate` on 1 and 2 threads, nothing of the sweep
    around it: what the machine allows a threads backend at best (best of `repeats`, the two
    alternating)."""
    import threading

    from ddmpc_rs import _core
    from ddmpc_rs.sweep import plan_sweep

    plan = plan_sweep(P, C, "paper", samples=runs, perturb=0.2, seed=1)
    traj = dd.trajectory.paper_s_curve()
    calls = [native_args(r, traj) for r in plan.runs]

    def work(part: list[tuple[object, ...]]) -> None:
        for c in part:
            _core.simulate(*c)

    def threaded(n: int) -> None:
        threads = [threading.Thread(target=work, args=(calls[i::n],)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    best = {1: float("inf"), 2: float("inf")}
    for _ in range(repeats):
        for n in (1, 2):
            best[n] = min(best[n], seconds(lambda n=n: threaded(n)))
    return runs / best[1], runs / best[2]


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
    traj = dd.trajectory.paper_s_curve()
    per_run = min(seconds(lambda: dd.simulate(P, C, traj)) for _ in range(50))
    print(f"one paper-scenario simulate: {per_run * 1e3:.2f} ms ({len(single)} steps)")
    wrapper_share()
    print()
    print("| backend | 1 worker runs/s | 2 workers runs/s | speed-up | load (1 min) |")
    print("|---|---|---|---|---|")
    one, two = native_ceiling(args.runs, args.repeats)
    print(
        f"| bare native simulate on threads (ceiling) | {one:.0f} | {two:.0f} | {two / one:.2f}x "
        f"| {os.getloadavg()[0]:.2f} |"
    )
    for backend in args.backends:
        best = {1: float("inf"), 2: float("inf")}
        with clients(backend) as client:
            for w in (1, 2):
                run(backend, w, client[w])  # warm-up: imports, the workers' trajectory cache
            # 1 and 2 workers alternate, so that both see the same load from other processes
            for _ in range(args.repeats):
                for w in (1, 2):
                    t = seconds(lambda b=backend, w=w: run(b, w, client[w]))
                    best[w] = min(best[w], t)
        rates = [args.runs / best[1], args.runs / best[2]]
        load = os.getloadavg()[0]
        print(
            f"| {backend} | {rates[0]:.0f} | {rates[1]:.0f} | {rates[1] / rates[0]:.2f}x "
            f"| {load:.2f} |"
        )

    took = min(seconds(lambda: run("threads", os.cpu_count() or 1)) for _ in range(args.repeats))
    table = run("threads", os.cpu_count() or 1)
    rms = table["rms_position_error_m"]  # type: ignore[index]
    print(
        f"\n{args.runs}-run Monte Carlo, threads, {os.cpu_count()} workers: {took:.2f} s "
        f"({args.runs / took:.0f} runs/s, best of {args.repeats}); RMS error median "
        f"{rms.median():.4f} m, p90 {rms.quantile(0.9):.4f} m, max {rms.max():.4f} m; "
        f"load {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
