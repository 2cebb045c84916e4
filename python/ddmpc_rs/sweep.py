"""Parameter sweeps and Monte-Carlo robustness runs of the closed loop.

:func:`sweep` runs :func:`~ddmpc_rs.simulate` once for every combination of a trajectory, a
point of a grid over :class:`~ddmpc_rs.MpcConfig` fields and a random sample (a perturbed robot
and a noise seed), on threads (the default: the simulation releases the GIL), processes or a
Dask cluster (:mod:`ddmpc_rs.sweep_backends`), and returns one table row per run. See
``docs/sweep.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from . import _core
from . import sweep_backends as _backends
from . import trajectory as _traj
from .config import MpcConfig
from .params import RobotParams
from .simulation import MeasurementNoise, SimulationResult, _simulate

if TYPE_CHECKING:
    import pandas as pd

    from .trajectory import Trajectory

__all__ = [
    "BACKENDS",
    "CONNECT_TIMEOUT_S",
    "MAX_RUNS",
    "MAX_WORKERS",
    "METRICS",
    "TIMING_COLUMNS",
    "SweepPlan",
    "TrajectorySpec",
    "plan_sweep",
    "sweep",
]

BACKENDS = ("threads", "processes", "dask")

#: Most runs one sweep plans (trajectories x grid points x samples): the plan holds about
#: 3 kB a run (300 MB at the limit) and takes 0.2 ms a run to list, so a larger sweep is
#: refused before anything is listed.
MAX_RUNS = 100_000

#: Most threads or processes one sweep starts.
MAX_WORKERS = 1024

#: Seconds a sweep waits to connect to a Dask scheduler given by address.
CONNECT_TIMEOUT_S = 5.0

#: Metric columns of the table, in order.
METRICS = (
    "rms_position_error_m",
    "max_position_error_m",
    "peak_current_a",
    "peak_current_between_samples_a",
    "applied_u_min",
    "applied_u_max",
    "fallback_steps",
    "steps",
    "median_solve_time_us",
    "max_solve_time_us",
)
#: Wall-clock columns: the only ones that differ between two sweeps with the same seed.
TIMING_COLUMNS = ("median_solve_time_us", "max_solve_time_us")

TRAJECTORY_BUILDERS: dict[str, Callable[..., Trajectory]] = {
    "paper": _traj.paper_s_curve,
    "circle": _traj.circle,
    "figure-eight": _traj.figure_eight,
    "lemniscate": _traj.lemniscate,
    "waypoints": _traj.from_waypoints,
}


def _invalid(name: str, value: Any, why: str) -> _core.InvalidValueError:
    return _core.InvalidValueError(f"invalid `{name}` = {value!r}: {why}")


def _freeze(value: Any) -> Any:
    """Lists and arrays as tuples, so that a spec hashes and pickles."""
    if isinstance(value, np.ndarray):
        return tuple(value.tolist())
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


@dataclasses.dataclass(frozen=True, init=False)
class TrajectorySpec:
    """A trajectory by the name of its builder and the builder's keyword arguments.

    Native :class:`~ddmpc_rs.Trajectory` objects do not pickle, so the processes and Dask
    backends send this spec and every worker rebuilds the trajectory. Names: ``"paper"``,
    ``"circle"``, ``"figure-eight"``, ``"lemniscate"`` (the functions of
    :mod:`ddmpc_rs.trajectory`) and ``"waypoints"`` (``from_waypoints(t=..., x=..., y=...)``).
    """

    name: str
    kwargs: tuple[tuple[str, Any], ...]

    def __init__(self, name: str, /, **kwargs: Any) -> None:
        if name not in TRAJECTORY_BUILDERS:
            raise _invalid(
                "trajectory", name, f"unknown trajectory (known: {', '.join(TRAJECTORY_BUILDERS)})"
            )
        object.__setattr__(self, "name", name)
        object.__setattr__(
            self, "kwargs", tuple(sorted((k, _freeze(v)) for k, v in kwargs.items()))
        )

    @property
    def label(self) -> str:
        """The name with the given arguments (a long sequence as its length)."""
        if not self.kwargs:
            return self.name
        args = ", ".join(
            f"{k}=<{len(v)} values>" if isinstance(v, tuple) and len(v) > 3 else f"{k}={v!r}"
            for k, v in self.kwargs
        )
        return f"{self.name}({args})"

    def build(self) -> Trajectory:
        try:
            return TRAJECTORY_BUILDERS[self.name](**dict(self.kwargs))
        except TypeError as e:  # an unknown keyword
            raise _invalid("trajectory", self.label, str(e)) from None


@functools.lru_cache(maxsize=32)
def _built(spec: TrajectorySpec) -> Trajectory:
    # One build per worker process and spec: a waypoint spline costs a scipy fit.
    return spec.build()


@dataclasses.dataclass(frozen=True)
class _Run:
    """Everything one run needs, in plain picklable values."""

    run: int
    trajectory: TrajectorySpec | Trajectory  # native only on the threads backend
    params: RobotParams | dict[str, Any]
    plant: dict[str, Any]
    # one object for all runs of a grid point: checked once, not per run under the GIL
    config: MpcConfig
    noise: dict[str, Any] | None
    t_end: float | None
    plant_substep: float


def _simulate_run(r: _Run, cancel: threading.Event | None = None) -> SimulationResult:
    traj = _built(r.trajectory) if isinstance(r.trajectory, TrajectorySpec) else r.trajectory
    try:
        return _simulate(
            r.params if isinstance(r.params, RobotParams) else RobotParams(**r.params),
            r.config,
            traj,
            r.t_end,
            plant_params=RobotParams(**r.plant),
            plant_substep=r.plant_substep,
            noise=None if r.noise is None else MeasurementNoise(**r.noise),
            cancel=cancel,
        )
    except _core.InvalidValueError as e:
        raise _core.InvalidValueError(f"run {r.run}: {e}") from None
    except _core.DdmpcError as e:
        raise _core.DdmpcError(f"run {r.run}: {e}") from None


def _metrics(res: SimulationResult) -> dict[str, Any]:
    m = res.metrics()
    m["max_solve_time_us"] = float(np.max(res.solve_time_us))
    m["applied_u_min"], m["applied_u_max"] = m["u_min"], m["u_max"]  # u_min is a config field
    return {k: m[k] for k in METRICS}


def _run_chunk(
    chunk: Sequence[_Run], cancel: threading.Event | None = None
) -> list[tuple[int, dict[str, Any]]]:
    """The task a worker executes: a few runs, so that scheduling costs little per run.
    ``cancel`` (threads only) stops the runs when the sweep stops early (Ctrl-C)."""
    return [(r.run, _metrics(_simulate_run(r, cancel))) for r in chunk]


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """The runs of a sweep and their input columns, checked and listed before anything runs
    (made by :func:`plan_sweep`)."""

    runs: tuple[_Run, ...]
    inputs: tuple[dict[str, Any], ...]
    """Per run: ``run``, ``sample``, ``trajectory``, the plant's parameters, the config fields
    (sequences as ``name_0, name_1, ...``) and the noise."""
    backend: str
    config_columns: tuple[str, ...]
    """The columns of the config fields."""

    def __len__(self) -> int:
        return len(self.runs)

    def simulate(self, run: int) -> SimulationResult:
        """Runs one of the planned runs here and returns the whole result."""
        return _simulate_run(self.runs[run])

    def iter(
        self,
        *,
        workers: int | None = None,
        client: Any = None,
        chunk_size: int | None = None,
        progress: bool | None = None,
        connect_timeout: float = CONNECT_TIMEOUT_S,
    ) -> Iterator[dict[str, Any]]:
        """The table's rows as they finish, in no fixed order (``row["run"]`` says which).

        The arguments are checked now; the runs start when the iteration does.
        """
        if client is not None and self.backend != "dask":
            raise _invalid("client", client, f"needs backend='dask' (got {self.backend!r})")
        if workers is None:
            workers = _backends.default_workers()
        workers = _check_count("workers", workers, 1)
        if workers > MAX_WORKERS:
            raise _invalid("workers", workers, f"more than MAX_WORKERS = {MAX_WORKERS}")
        if chunk_size is not None:
            _check_count("chunk_size", chunk_size, 1)
        timeout = _seconds("connect_timeout", connect_timeout)
        chunks = _chunks(self.runs, workers, chunk_size)
        if self.backend == "threads":
            # runs on other threads do not see Ctrl-C: the sweep stops them through this
            cancel = threading.Event()
            run = functools.partial(_run_chunk, cancel=cancel)
            results = _backends.on_threads(run, chunks, workers, cancel)
        elif self.backend == "processes":
            results = _backends.on_processes(_run_chunk, chunks, workers)
        else:
            results = _backends.on_dask(_run_chunk, chunks, workers, client, timeout)
        shown = sys.stderr.isatty() if progress is None else progress
        return _stream(self.inputs, results, shown)

    def table(
        self,
        *,
        workers: int | None = None,
        client: Any = None,
        chunk_size: int | None = None,
        progress: bool | None = None,
        connect_timeout: float = CONNECT_TIMEOUT_S,
    ) -> pd.DataFrame:
        """Runs the sweep: one row a run, sorted by ``run`` (see :func:`sweep`)."""
        import pandas as pd

        rows = self.iter(
            workers=workers,
            client=client,
            chunk_size=chunk_size,
            progress=progress,
            connect_timeout=connect_timeout,
        )
        return pd.DataFrame(sorted(rows, key=lambda r: int(r["run"])))


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise _invalid(name, value, "expected an integer")
    if value < minimum:
        raise _invalid(name, value, f"must be >= {minimum}")
    return int(value)


def _seconds(name: str, value: Any) -> float:
    """A positive, finite number of seconds."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise _invalid(name, value, "expected a number of seconds")
    if not 0.0 < float(value) < math.inf:
        raise _invalid(name, value, "must be > 0 and finite")
    return float(value)


def _amplitude(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise _invalid(name, value, "expected a number")
    a = float(value)
    if not a >= 0.0:  # also NaN
        raise _invalid(name, value, "must be >= 0")
    if a >= 1.0:
        raise _invalid(name, value, "must be < 1 (a relative change; parameters stay positive)")
    return a


def _amplitudes(perturb: float | Mapping[str, float], names: Sequence[str]) -> np.ndarray:
    if isinstance(perturb, Mapping):
        for k in perturb:
            if k not in names:
                raise _invalid(
                    "perturb", k, f"unknown RobotParams field (known: {', '.join(names)})"
                )
        return np.array([_amplitude(f"perturb[{k!r}]", perturb.get(k, 0.0)) for k in names])
    return np.full(len(names), _amplitude("perturb", perturb))


def _grid_points(config: MpcConfig, grid: Mapping[str, Sequence[Any]] | None) -> list[MpcConfig]:
    if not grid:
        return [config]
    known = list(config.to_dict())
    for k, values in grid.items():
        if k not in known:
            raise _invalid("grid", k, f"unknown MpcConfig field (known: {', '.join(known)})")
        if isinstance(values, str | bytes) or not isinstance(values, Iterable):
            raise _invalid(f"grid[{k!r}]", values, "expected a list of values")
        if len(list(values)) == 0:
            raise _invalid(f"grid[{k!r}]", values, "needs at least one value")
    keys = list(grid)
    points = math.prod(len(list(grid[k])) for k in keys)
    if points > MAX_RUNS:
        raise _invalid("grid", f"<{points} points>", f"more than MAX_RUNS = {MAX_RUNS} runs")
    return [
        config.replace(**dict(zip(keys, combo, strict=True)))
        for combo in itertools.product(*(list(grid[k]) for k in keys))
    ]


def _trajectories(trajectory: Any, backend: str) -> list[tuple[str, TrajectorySpec | Trajectory]]:
    items = list(trajectory) if isinstance(trajectory, list | tuple) else [trajectory]
    if not items:
        raise _invalid("trajectory", trajectory, "needs at least one trajectory")
    out: list[tuple[str, TrajectorySpec | Trajectory]] = []
    for t in items:
        if isinstance(t, str):
            t = TrajectorySpec(t)
        if isinstance(t, TrajectorySpec):
            t.build()  # bad arguments fail here, not in a worker
            out.append((t.label, t))
        elif isinstance(t, _core.Trajectory):
            if t.kind == "paper_s_curve":  # has no arguments: can travel by name
                out.append(("paper", TrajectorySpec("paper")))
            elif backend != "threads":
                raise _invalid(
                    "trajectory",
                    t,
                    f"a native Trajectory cannot be sent to other processes ({backend!r} "
                    "backend); pass a name or a ddmpc_rs.sweep.TrajectorySpec",
                )
            else:
                out.append((t.kind, t))
        else:
            raise _invalid("trajectory", t, "expected a Trajectory, a name or a TrajectorySpec")
    return out


def _flat(prefix: str, d: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, tuple | list):
            out.update({f"{prefix}{k}_{i}": x for i, x in enumerate(v)})
        else:
            out[f"{prefix}{k}"] = v
    return out


def plan_sweep(
    params: RobotParams,
    config: MpcConfig,
    trajectory: Any,
    *,
    samples: int,
    perturb: float | Mapping[str, float],
    seed: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    noise: MeasurementNoise | None = None,
    perturbed: Literal["plant", "both"] = "plant",
    t_end: float | None = None,
    plant_substep: float = 1e-4,
    backend: str = "threads",
) -> SweepPlan:
    """Checks a sweep's spec and lists its runs (the arguments are those of :func:`sweep`)."""
    if backend not in BACKENDS:
        raise _invalid("backend", backend, f"must be one of {', '.join(map(repr, BACKENDS))}")
    samples = _check_count("samples", samples, 1)
    if samples > MAX_RUNS:
        raise _invalid("samples", samples, f"more than MAX_RUNS = {MAX_RUNS} runs")
    seed = _check_count("seed", seed, 0)
    if perturbed not in ("plant", "both"):
        raise _invalid("perturbed", perturbed, "must be 'plant' or 'both'")
    if noise is not None and not isinstance(noise, MeasurementNoise):
        raise _invalid("noise", noise, "expected a MeasurementNoise or None")
    for name, v in (("t_end", t_end), ("plant_substep", plant_substep)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float | np.number)):
            raise _invalid(name, v, "expected a number")
    nominal = params.to_dict()
    # the numeric parameters are perturbed; the switch stays as given
    names = list(RobotParams.QUANTITIES)
    amp = _amplitudes(perturb, names)
    configs = _grid_points(config, grid)
    cfg_names = list(_flat("", config.to_dict()))
    shared = (set(names) & set(cfg_names)) | (set(names + cfg_names) & set(METRICS))
    if shared:  # the table could not tell them apart
        raise _core.DdmpcError(f"sweep: columns {sorted(shared)} would appear twice")
    trajs = _trajectories(trajectory, backend)
    total = len(trajs) * len(configs) * samples
    if total > MAX_RUNS:
        raise _invalid(
            "samples",
            samples,
            f"{len(trajs)} trajectories x {len(configs)} grid points x {samples} samples = "
            f"{total} runs, more than MAX_RUNS = {MAX_RUNS}",
        )

    # Sample s is the s-th child of SeedSequence(seed): the same robot and noise seed for every
    # grid point and trajectory, whatever runs where.
    base = np.array([nominal[k] for k in names])
    plants: list[dict[str, Any]] = []
    noise_seeds: list[int] = []
    for s in range(samples):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(s,)))
        factors = 1.0 + amp * rng.uniform(-1.0, 1.0, size=len(names))
        plants.append({**nominal, **dict(zip(names, (base * factors).tolist(), strict=True))})
        noise_seeds.append(int(rng.integers(0, 2**63)))

    runs: list[_Run] = []
    inputs: list[dict[str, Any]] = []
    for (label, traj), cfg in itertools.product(trajs, configs):
        cfg_dict = cfg.to_dict()
        cfg_cols = _flat("", cfg_dict)
        for s in range(samples):
            plant = plants[s]
            noise_dict = (
                None
                if noise is None
                else dataclasses.asdict(dataclasses.replace(noise, seed=noise_seeds[s]))
            )
            run = len(runs)
            runs.append(
                _Run(
                    run=run,
                    trajectory=traj,
                    params=plant if perturbed == "both" else params,
                    plant=plant,
                    config=cfg,
                    noise=noise_dict,
                    t_end=None if t_end is None else float(t_end),
                    plant_substep=float(plant_substep),
                )
            )
            row: dict[str, Any] = {"run": run, "sample": s, "trajectory": label}
            row.update(plant)
            row.update(cfg_cols)
            if noise_dict is not None:
                row.update(_flat("noise_", noise_dict))
            inputs.append(row)
    return SweepPlan(tuple(runs), tuple(inputs), backend, tuple(cfg_names))


def _chunks(runs: Sequence[_Run], workers: int, chunk_size: int | None) -> list[list[_Run]]:
    # About 8 tasks a worker, at most 32 runs each: short tasks cost scheduling, few tasks
    # leave a worker idle at the end and stream results back coarsely.
    size = chunk_size or max(1, min(32, math.ceil(len(runs) / (8 * workers))))
    return [list(runs[i : i + size]) for i in range(0, len(runs), size)]


def _stream(
    inputs: Sequence[dict[str, Any]],
    results: Iterator[list[tuple[int, dict[str, Any]]]],
    progress: bool,
) -> Iterator[dict[str, Any]]:
    bar = _backends.Progress(len(inputs), progress)
    try:
        for batch in results:
            for run, metrics in batch:
                yield {**inputs[run], **metrics}
            bar.update(len(batch))
    finally:
        bar.close()


def sweep(
    params: RobotParams,
    config: MpcConfig,
    trajectory: Any,
    *,
    samples: int,
    perturb: float | Mapping[str, float],
    seed: int,
    grid: Mapping[str, Sequence[Any]] | None = None,
    backend: str = "threads",
    workers: int | None = None,
    client: Any = None,
    noise: MeasurementNoise | None = None,
    perturbed: Literal["plant", "both"] = "plant",
    t_end: float | None = None,
    plant_substep: float = 1e-4,
    chunk_size: int | None = None,
    progress: bool | None = None,
    connect_timeout: float = CONNECT_TIMEOUT_S,
) -> pd.DataFrame:
    """Runs the closed loop for every trajectory, grid point and sample; one row a run.

    Sample ``s`` is a robot whose every parameter is ``params``' value times
    ``1 + perturb·U(-1, 1)`` (``perturb`` a number for all parameters or ``{symbol: amplitude}``
    for some, each in ``[0, 1)``), drawn from the ``s``-th child of
    ``numpy.random.SeedSequence(seed)`` together with a noise seed for ``noise``. That robot is
    the simulated plant; the controller keeps ``params`` (``perturbed="both"`` gives it the
    perturbed robot too). Every grid point and trajectory sees the same samples. ``grid`` maps
    ``MpcConfig`` fields to the values to try (all combinations); ``trajectory`` is one or a
    list of trajectories, names (``"paper"``, ``"circle"``, ...) or :class:`TrajectorySpec`.

    ``backend``: ``"threads"`` (``workers`` threads, default one a core), ``"processes"``
    (``workers`` processes) or ``"dask"`` (``client``: a ``distributed.Client`` or a scheduler
    address, which must answer within ``connect_timeout`` seconds; without one a
    ``LocalCluster`` of ``workers`` processes). Runs go out in tasks of
    ``chunk_size`` runs (default: about 8 tasks a worker, at most 32 runs). ``progress`` shows a
    bar on stderr (default: when stderr is a terminal).

    Columns: ``run``, ``sample``, ``trajectory``, the plant's parameters by symbol, every config
    field (a sequence as ``Qy_0``, ``Qy_1``, ...), the noise (with ``noise``) and :data:`METRICS`.
    Rows are sorted by ``run``. The same arguments give the same table on every backend and
    number of workers, except the wall-clock :data:`TIMING_COLUMNS`.
    """
    plan = plan_sweep(
        params,
        config,
        trajectory,
        samples=samples,
        perturb=perturb,
        seed=seed,
        grid=grid,
        noise=noise,
        perturbed=perturbed,
        t_end=t_end,
        plant_substep=plant_substep,
        backend=backend,
    )
    return plan.table(
        workers=workers,
        client=client,
        chunk_size=chunk_size,
        progress=progress,
        connect_timeout=connect_timeout,
    )
