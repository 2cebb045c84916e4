"""The closed loop in Python, for a plant object of the user's (``simulate(..., plant=...)``).

The same loop as the Rust core's ``simulate``: the controller steps on the measured plant
state at ``t[k] = k·T``, the plant moves under the held input, every sample is logged.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .config import MpcConfig
from .controller import Controller, StepStatus
from .params import RobotParams
from .simulation import MeasurementNoise, SimulationResult

if TYPE_CHECKING:
    from .trajectory import Trajectory

FloatArray = NDArray[np.float64]


class PlantLike(Protocol):
    """What ``simulate(..., plant=...)`` drives: :class:`~ddmpc_rs.Plant` and
    :class:`~ddmpc_rs.plants.MujocoPlant` are such plants."""

    def advance(self, state: ArrayLike, u: ArrayLike) -> tuple[FloatArray, float]:
        """``(state one sample later, the largest |i| inside the sample)``."""
        ...


def samples(trajectory: Trajectory, T: float, t_end: float | None, n_steps: int | None) -> int:
    """``floor(t_end / T) + 1`` rows, ``t_end`` defaulting to the trajectory's duration."""
    if t_end is None:
        duration = trajectory.duration
        if not math.isfinite(duration):
            raise _core.InvalidValueError(
                "invalid `t_end` = None: is needed for a trajectory without end"
            )
        t_end = duration
    elif not (t_end > 0 and math.isfinite(t_end)):
        raise _core.InvalidValueError(f"invalid `t_end` = {t_end!r}: must be > 0")
    steps = math.floor(t_end / T + 1e-9)
    if steps >= _core.MAX_SAMPLES:
        raise _core.InvalidValueError(
            f"invalid `t_end` = {t_end!r}: needs {steps} samples of T = {T} s, more than "
            f"the limit MAX_SAMPLES = {_core.MAX_SAMPLES}"
        )
    rows = steps + 1
    if n_steps is not None and rows > n_steps:
        raise _core.InvalidValueError(
            f"invalid `t_end` = {t_end!r}: beyond the trajectory's duration {trajectory.duration}"
        )
    return rows


def run(
    params: RobotParams,
    config: MpcConfig,
    trajectory: Trajectory,
    plant: PlantLike,
    t_end: float | None,
    initial_offset: tuple[float, float, float],
    noise: MeasurementNoise | None,
) -> SimulationResult:
    """The closed loop on ``plant``; see :func:`ddmpc_rs.simulate`."""
    if not callable(getattr(plant, "advance", None)):
        raise _core.InvalidValueError(
            f"invalid `plant` = {plant!r}: expected an object with advance(state, u)"
        )
    if noise is not None and all(v == 0.0 for v in config.measurement_noise):
        # as the core does: a controller that declares no sensor noise gets the simulated one
        config = config.replace(measurement_noise=noise)
    ctrl = Controller(params, config, trajectory)
    T = config.T
    n = samples(trajectory, T, t_end, ctrl.n_steps)
    ref = ctrl.reference(0, n + 1)
    state = np.asarray(ctrl.initial_state(), dtype=np.float64).copy()
    state[4:] += np.asarray(initial_offset, dtype=np.float64)
    rng = None if noise is None else np.random.default_rng(noise.seed)
    sd = (
        None
        if noise is None
        else np.array(
            [noise.relative_current] * 2
            + [noise.relative_speed] * 2
            + [noise.position] * 2
            + [noise.angle]
        )
    )
    relative = np.array([True] * 4 + [False] * 3)
    first = 7 - ctrl.measurement_len  # without currents the controller takes [wL, wR, x, y, α]
    states = np.empty((n, 7))
    inputs = np.empty((n, 2))
    solve = np.empty(n)
    step_time = np.empty(n)
    iterations = np.empty(n, dtype=np.int64)
    status: list[StepStatus] = []
    path: list[str] = []
    peak_between = max(abs(state[0]), abs(state[1]))
    for k in range(n):
        measured = state
        if rng is not None and sd is not None:
            scale = np.where(relative, np.abs(state), 1.0) * sd
            measured = state + scale * rng.standard_normal(7)
        out = ctrl.step(k, measured[first:])
        states[k] = state
        inputs[k] = out.u
        solve[k] = out.solve_time_us
        step_time[k] = out.step_time_us
        iterations[k] = out.iterations
        status.append(out.status)
        path.append(out.path)
        nxt, peak = plant.advance(state, out.u)
        state = np.asarray(nxt, dtype=np.float64)
        if k + 1 < n:
            peak_between = max(peak_between, float(peak))
        if not np.all(np.isfinite(state)):
            raise _core.DdmpcError(f"the plant diverged at step {k} (t = {(k + 1) * T} s)")
    pose = ref["pose"][:n]
    err = np.hypot(states[:, 4] - pose[:, 0], states[:, 5] - pose[:, 1])
    robot = getattr(plant, "params", None)
    robot = robot if isinstance(robot, RobotParams) else params
    _, _, c = _core.dynamics_matrices(robot.native)
    solved = sum(1 for s in status if s.solved)
    return SimulationResult(
        t=np.arange(n, dtype=np.float64) * T,
        state=states,
        u=inputs,
        reference=pose,
        u_reference=ref["u_d"][:n],
        velocity_reference=ref["velocity"][:n],
        velocity=states[:, :4] @ c.T,
        solve_time_us=solve,
        step_time_us=step_time,
        iterations=iterations,
        status=tuple(status),
        path=tuple(path),
        rms_position_error=float(np.sqrt(np.mean(err**2))),
        max_position_error=float(np.max(err)),
        peak_current=float(np.max(np.abs(states[:, :2]))),
        peak_current_between_samples=float(peak_between),
        u_min=float(np.min(inputs)),
        u_max=float(np.max(inputs)),
        median_solve_time_us=float(np.median(solve)),
        fallback_steps=n - solved,
        params=params,
        config=config,
        plant_params=None if robot is params else robot,
        trajectory=trajectory,
    )
