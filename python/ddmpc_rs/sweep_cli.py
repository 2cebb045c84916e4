"""``ddmpc sweep``: a Monte-Carlo sweep from the command line, its table and its figures."""

from __future__ import annotations

import argparse
import importlib.util
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._cli_options import add_config_options, config_from_args, field_for
from .params import RobotParams
from .simulation import MeasurementNoise
from .sweep import BACKENDS, CONNECT_TIMEOUT_S, TRAJECTORY_BUILDERS, plan_sweep
from .sweep_backends import default_workers

#: Trajectories the command line knows by name (``waypoints`` needs arrays).
CLI_TRAJECTORIES = [n for n in TRAJECTORY_BUILDERS if n != "waypoints"]


def add_parser(sub: Any) -> None:
    """Adds ``sweep`` to the subcommands of ``ddmpc``."""
    s = sub.add_parser(
        "sweep",
        help="Monte-Carlo runs over perturbed robots and a config grid: table (CSV) and figures",
        description="Runs the closed loop for every trajectory, grid point and sample (the "
        "plant's parameters perturbed at random, the controller's model nominal) on threads, "
        "processes or a Dask cluster, writes the table as CSV (and Parquet where pyarrow is "
        "installed), ECDFs of the RMS error and the peak current and the worst run's "
        "trajectory as PNG, and prints a summary.",
    )
    s.add_argument("--samples", type=int, default=100, help="random robots (default: 100)")
    s.add_argument(
        "--perturb",
        default="0.2",
        metavar="A | SYMBOL=A,...",
        help="relative amplitude of every parameter's uniform perturbation, or amplitudes of "
        "some parameters, e.g. m=0.3,JT=0.2 (default: 0.2)",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the samples (default: 0)")
    s.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="FIELD=V1,V2,...",
        help="MpcConfig field (or its option: horizon, max-current) and the values to try; "
        "repeat for a product grid; it overrides that field's option. Values: numbers, none, "
        "true/false, words; a tuple as 1:10:10 (e.g. --grid N=5,10,20 "
        "--grid max-current=none,4 --grid Qy=1:10:10,10:100:100)",
    )
    s.add_argument(
        "--trajectory",
        action="append",
        choices=CLI_TRAJECTORIES,
        default=None,
        help="reference trajectory; repeat for several (default: paper)",
    )
    s.add_argument("--t-end", type=float, default=None, help="end time [s] of every run")
    s.add_argument("--noise-position", type=float, default=0.0, help="std of x, y [m]")
    s.add_argument("--noise-angle", type=float, default=0.0, help="std of alpha [rad]")
    s.add_argument("--noise-speed", type=float, default=0.0, help="relative std of speeds")
    s.add_argument("--noise-current", type=float, default=0.0, help="relative std of currents")
    s.add_argument(
        "--perturbed",
        choices=("plant", "both"),
        default="plant",
        help="who gets the perturbed robot: the plant only, or the controller's model too",
    )
    s.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="nominal robot parameters (paper symbols as keys); others keep defaults",
    )
    s.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="where the runs execute (default: threads, or dask with --scheduler)",
    )
    s.add_argument("--workers", type=int, default=None, help="workers (default: one a core)")
    s.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask scheduler's address"
    )
    s.add_argument(
        "--connect-timeout",
        type=float,
        default=CONNECT_TIMEOUT_S,
        metavar="SECONDS",
        help=f"how long to wait for --scheduler to answer (default: {CONNECT_TIMEOUT_S:g})",
    )
    s.add_argument(
        "--out", type=Path, default=Path("ddmpc-sweep"), help="output directory (./ddmpc-sweep)"
    )
    s.add_argument("--no-figures", action="store_true", help="write the table only")
    add_config_options(s)


def _value(text: str) -> Any:
    t = text.strip()
    if t.lower() == "none":
        return None
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    if ":" in t:
        return tuple(_value(x) for x in t.split(":"))
    for kind in (int, float):
        try:
            return kind(t)
        except ValueError:
            pass
    return t


def _pairs(option: str, text: str) -> tuple[str, str]:
    name, sep, rest = text.partition("=")
    if not sep or not name.strip() or not rest.strip():
        raise _core.InvalidValueError(f"invalid `{option}` = {text!r}: expected NAME=VALUE")
    return name.strip(), rest


def parse_grid(items: list[str]) -> dict[str, list[Any]]:
    """``["N=5,10", "max_current=none,4"]`` as ``{"N": [5, 10], "max_current": [None, 4]}``;
    a field may be named by its option too (``horizon=5,10``, ``max-current=none,4``)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        spelling, values = _pairs("--grid", item)
        name = field_for(spelling)
        if name in grid:
            raise _core.InvalidValueError(f"invalid `--grid` = {item!r}: {name} given twice")
        grid[name] = [_value(v) for v in values.split(",")]
    return grid


def parse_perturb(text: str) -> float | dict[str, float]:
    """``"0.2"`` as 0.2, ``"m=0.3,JT=0.2"`` as ``{"m": 0.3, "JT": 0.2}``."""
    if "=" not in text:
        value = _value(text)
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise _core.InvalidValueError(f"invalid `perturb` = {text!r}: expected a number")
        return float(value)
    out: dict[str, float] = {}
    for item in text.split(","):
        name, value = _pairs("--perturb", item)
        v = _value(value)
        if not isinstance(v, int | float) or isinstance(v, bool):
            raise _core.InvalidValueError(
                f"invalid `perturb[{name!r}]` = {value!r}: expected a number"
            )
        out[name] = float(v)
    return out


def _percentiles(values: Any) -> dict[str, float]:
    q = (50, 90, 99, 100)
    return {f"p{p}": float(v) for p, v in zip(q, np.percentile(values, q), strict=True)}


def _summary(
    table: Any, seconds: float, worst: int, backend: str, workers: int | None
) -> dict[str, Any]:
    return {
        "runs": len(table),
        "seconds": seconds,
        "runs_per_second": len(table) / seconds,
        "backend": backend,
        "workers": workers,
        "rms_position_error_m": _percentiles(table["rms_position_error_m"]),
        "peak_current_between_samples_a": _percentiles(table["peak_current_between_samples_a"]),
        "runs_with_fallbacks": int((table["fallback_steps"] > 0).sum()),
        "worst_run": worst,
    }


def sweep_command(args: argparse.Namespace) -> int:
    """Runs ``ddmpc sweep`` (arguments from :func:`add_parser`)."""
    backend = args.backend or ("dask" if args.scheduler else "threads")
    if args.scheduler and backend != "dask":
        raise _core.InvalidValueError(
            f"invalid `--backend` = {backend!r}: --scheduler needs the dask backend"
        )
    params = RobotParams.from_toml(args.params) if args.params else RobotParams()
    noise = None
    if args.noise_position or args.noise_angle or args.noise_speed or args.noise_current:
        noise = MeasurementNoise(
            position=args.noise_position,
            angle=args.noise_angle,
            relative_speed=args.noise_speed,
            relative_current=args.noise_current,
        )
    plan = plan_sweep(
        params,
        config_from_args(args),
        args.trajectory or ["paper"],
        samples=args.samples,
        perturb=parse_perturb(args.perturb),
        seed=args.seed,
        grid=parse_grid(args.grid),
        noise=noise,
        perturbed=args.perturbed,
        t_end=args.t_end,
        backend=backend,
    )
    from .cli import check_out_dir  # cli imports this module

    out: Path = args.out
    check_out_dir(out)  # before the runs, once their arguments are checked
    start = time.perf_counter()
    table = plan.table(
        workers=args.workers,
        client=args.scheduler,
        progress=True,
        connect_timeout=args.connect_timeout,
    )
    seconds = time.perf_counter() - start

    files = [out / "sweep.csv"]
    table.to_csv(files[0], index=False)
    if importlib.util.find_spec("pyarrow") is not None:
        files.append(out / "sweep.parquet")
        table.to_parquet(files[-1], index=False)
    worst = int(table["run"].iloc[int(np.argmax(table["rms_position_error_m"].to_numpy()))])
    local = backend != "dask" or not args.scheduler
    workers = args.workers or (default_workers() if local else None)
    summary = _summary(table, seconds, worst, backend, workers)
    if not args.no_figures:
        import matplotlib

        matplotlib.use("Agg")
        from .sweep_plots import save_sweep_figures

        row = table.iloc[worst]
        title = (
            f"Worst run {worst} of {len(table)} (sample {row['sample']}, {row['trajectory']}): "
            f"RMS error {row['rms_position_error_m']:.3f} m"
        )
        inputs = ["trajectory", *plan.config_columns]
        files += save_sweep_figures(table, inputs, plan.simulate(worst), title, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    files.append(out / "summary.json")

    rms, peak = summary["rms_position_error_m"], summary["peak_current_between_samples_a"]
    print(f"runs                       {len(table)} in {seconds:.1f} s ({backend})")
    print(
        f"rms position error [m]     median {rms['p50']:.4f}, p90 {rms['p90']:.4f}, "
        f"max {rms['p100']:.4f} (run {worst})"
    )
    print(f"peak current [A]           median {peak['p50']:.3f}, max {peak['p100']:.3f}")
    print(f"runs with fallback steps   {summary['runs_with_fallbacks']}")
    for f in files:
        print(f"wrote {f}")
    return 0
