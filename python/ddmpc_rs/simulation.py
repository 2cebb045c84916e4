"""Closed-loop simulation of the paper's scheme: the controller on the simulated robot."""

from __future__ import annotations

import csv
import dataclasses
import os
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from .config import MpcConfig
from .params import RobotParams

if TYPE_CHECKING:
    import pandas as pd

    from .trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: CSV columns, in order. Rows are samples ``t[k] = k·T``.
CSV_COLUMNS = (
    "t",
    "iL",
    "iR",
    "wL",
    "wR",
    "x",
    "y",
    "alpha",
    "uL",
    "uR",
    "x_r",
    "y_r",
    "alpha_r",
    "uL_r",
    "uR_r",
    "v_r",
    "omega_r",
    "v",
    "omega",
    "solve_time_us",
    "iterations",
    "status",
    "path",
)


@dataclasses.dataclass(frozen=True)
class MeasurementNoise:
    """Gaussian measurement noise (standard deviations); speeds and currents relative."""

    position: float = 0.0
    """[m]"""
    angle: float = 0.0
    """[rad]"""
    relative_speed: float = 0.0
    relative_current: float = 0.0
    seed: int = 0


@dataclasses.dataclass(frozen=True, eq=False)
class SimulationResult:
    """A logged run. Row ``k`` of every array is the sample at ``t[k] = k·T``."""

    t: FloatArray
    """(n,) [s]"""
    state: FloatArray
    """(n, 7): ``[iL, iR, wL, wR, x, y, alpha]`` of the plant at ``t[k]``."""
    u: FloatArray
    """(n, 2): ``[uL, uR]`` applied over ``[t[k], t[k] + T)``."""
    reference: FloatArray
    """(n, 3): ``[x_r, y_r, alpha_r]`` at ``t[k]`` (``alpha_r`` unwrapped)."""
    u_reference: FloatArray
    """(n, 2): feed-forward ``u_D,r(k)``."""
    velocity_reference: FloatArray
    """(n, 2): ``[v_r, omega_r]`` at ``t[k]``."""
    velocity: FloatArray
    """(n, 2): the plant's ``[v_B, omega_B]`` at ``t[k]``."""
    solve_time_us: FloatArray
    """(n,) QP solve time per step [µs]."""
    step_time_us: FloatArray
    """(n,) whole control step per step [µs]."""
    iterations: NDArray[np.int64]
    """(n,) solver iterations per step."""
    status: tuple[str, ...]
    """Solver status per step (``"solved"``, ``"almost_solved"`` or ``"fallback:…"``)."""
    path: tuple[str, ...]
    """Solver per step: ``"unconstrained"`` (the fast path), ``"condensed"`` or ``"sparse"``."""
    rms_position_error: float
    """[m]"""
    max_position_error: float
    """[m]"""
    peak_current: float
    """Largest ``|iL|, |iR|`` at the samples [A] (the limit is ``config.max_current``)."""
    peak_current_between_samples: float
    """Largest ``|iL|, |iR|`` on the plant's sub-step grid [A]."""
    u_min: float
    u_max: float
    median_solve_time_us: float
    fallback_steps: int
    """Steps where the QP was not solved and the clamped feed-forward was applied."""
    params: RobotParams
    config: MpcConfig

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def position_error(self) -> FloatArray:
        """(n,) distance to the reference point [m]."""
        d = self.state[:, 4:6] - self.reference[:, :2]
        return np.asarray(np.hypot(d[:, 0], d[:, 1]))

    def metrics(self) -> dict[str, Any]:
        """Summary numbers, keys with units."""
        return {
            "rms_position_error_m": self.rms_position_error,
            "max_position_error_m": self.max_position_error,
            "u_min": self.u_min,
            "u_max": self.u_max,
            "peak_current_a": self.peak_current,
            "peak_current_between_samples_a": self.peak_current_between_samples,
            "median_solve_time_us": self.median_solve_time_us,
            "fallback_steps": self.fallback_steps,
            "steps": len(self),
            "N": self.config.N,
            "T": self.config.T,
            "model": self.config.model,
            "max_current": self.config.max_current,
        }

    def _columns(self) -> list[Any]:
        return [
            self.t,
            *self.state.T,
            *self.u.T,
            *self.reference.T,
            *self.u_reference.T,
            *self.velocity_reference.T,
            *self.velocity.T,
            self.solve_time_us,
            self.iterations,
            self.status,
            self.path,
        ]

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes one row per sample with the :data:`CSV_COLUMNS` header, floats round-trip."""
        cols = self._columns()
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for k in range(len(self)):
                w.writerow([_cell(c[k]) for c in cols])

    def to_pandas(self) -> pd.DataFrame:
        """The run as a DataFrame with the :data:`CSV_COLUMNS` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(dict(zip(CSV_COLUMNS, self._columns(), strict=True)))


def _cell(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, np.integer):
        return str(int(v))
    return repr(float(v))


def simulate(
    params: RobotParams,
    config: MpcConfig,
    trajectory: Trajectory,
    t_end: float | None = None,
    *,
    plant_params: RobotParams | None = None,
    plant_substep: float = 1e-4,
    initial_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    noise: MeasurementNoise | None = None,
    load_torque: tuple[float, float] = (0.0, 0.0),
) -> SimulationResult:
    """Runs the closed loop from the reference's initial state (plus ``initial_offset``).

    ``t_end`` defaults to the trajectory's duration. ``plant_params`` makes the simulated
    robot differ from the controller's model. The plant integrates the continuous model
    exactly on sub-steps of at most ``plant_substep`` seconds. ``load_torque`` is a constant
    external torque ``(τ_L, τ_R)`` [N·m] on the plant's wheel axles (positive drives forward;
    a slope is negative) that the controller does not know. The GIL is released while the
    simulation runs.
    """
    dx, dy, da = initial_offset
    raw = _core.simulate(
        params.native,
        config.native,
        trajectory,
        None if t_end is None else float(t_end),
        None if plant_params is None else plant_params.native,
        float(plant_substep),
        (float(dx), float(dy), float(da)),
        None if noise is None else dataclasses.asdict(noise),
        (float(load_torque[0]), float(load_torque[1])),
    )
    robot = params if plant_params is None else plant_params
    _, _, c = _core.dynamics_matrices(robot.native)
    state = raw["state"]
    # The measured velocities come from the wheel speeds through C_D of eq (10).
    velocity = state[:, :4] @ c.T
    return SimulationResult(
        t=raw["t"],
        state=state,
        u=raw["u"],
        reference=raw["reference"],
        u_reference=raw["u_reference"],
        velocity_reference=raw["velocity_reference"],
        velocity=velocity,
        solve_time_us=raw["solve_time_us"],
        step_time_us=raw["step_time_us"],
        iterations=raw["iterations"],
        status=tuple(raw["status"]),
        path=tuple(raw["path"]),
        rms_position_error=raw["rms_position_error"],
        max_position_error=raw["max_position_error"],
        peak_current=raw["peak_current"],
        peak_current_between_samples=raw["peak_current_between_samples"],
        u_min=raw["u_min"],
        u_max=raw["u_max"],
        median_solve_time_us=raw["median_solve_time_us"],
        fallback_steps=raw["fallback_steps"],
        params=params,
        config=config,
    )
