"""Closed-loop simulation of the paper's scheme: the controller on the simulated robot."""

from __future__ import annotations

import csv
import dataclasses
import os
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._arrays import expect_type, number, numbers
from .config import MpcConfig
from .controller import StepStatus
from .params import RobotParams
from .trajectory import check_trajectory

if TYPE_CHECKING:
    import pandas as pd

    from ._python_loop import PlantLike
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
    status: tuple[StepStatus, ...]
    """Solver status per step (``"solved"``, ``"almost_solved"`` or ``"fallback:…"``)."""
    path: tuple[str, ...]
    """Solver per step: ``"unconstrained"`` (the fast path), ``"active_set"``, ``"condensed"`` or
    ``"sparse"``."""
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
    plant_params: RobotParams | None = None
    """The simulated robot when it differs from ``params``."""
    plant_substep: float = 1e-4
    """Longest plant sub-step [s]: the grid of :attr:`peak_current_between_samples`."""
    trajectory: Trajectory | None = None
    """The reference trajectory (the figures draw it on a fine grid)."""
    load_torque: tuple[float, float] = (0.0, 0.0)
    """The external torque on the plant's axles ``(τ_L, τ_R)`` [N·m]."""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def position_error(self) -> FloatArray:
        """(n,) distance to the reference point [m]."""
        d = self.state[:, 4:6] - self.reference[:, :2]
        return np.asarray(np.hypot(d[:, 0], d[:, 1]))

    def currents_between_samples(
        self, substep: float | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """The plant's motor currents on a fine grid inside every sample.

        The motor and chassis dynamics (eq 10) are linear and do not depend on the pose, so
        from the logged state at ``t[k]`` and the input held over the sample the current at
        ``t[k] + τ`` is exactly ``e^{A_D τ} x_D(t[k]) + Γ(τ) u(k)`` (``docs/model.md``).

        Parameters
        ----------
        substep : float, optional
            Grid spacing [s]; defaults to half the plant's sub-step, the instants where
            the plant reads its current, so the largest ``|i|`` is
            :attr:`peak_current_between_samples`.

        Returns
        -------
        t : ndarray, shape (m,)
            Times [s] from ``t[0]`` to ``t[-1]``.
        current : ndarray, shape (m, 2)
            ``[i_L, i_R]`` [A] at those times.

        Raises
        ------
        InvalidValueError
            If ``substep`` is not a positive number, or the grid would hold more than
            ``MAX_SAMPLES`` points.
        """
        h = 0.5 * self.plant_substep if substep is None else float(substep)
        if not (h > 0 and np.isfinite(h)):
            raise _core.InvalidValueError(f"invalid `substep` = {substep!r}: must be > 0")
        T = self.config.T
        per = T / h
        if per * max(len(self) - 1, 1) > _core.MAX_SAMPLES:  # checked before numpy allocates
            raise _core.InvalidValueError(
                f"invalid `substep` = {substep!r}: {len(self) - 1} samples of {per:.3g} points "
                f"each, more than MAX_SAMPLES = {_core.MAX_SAMPLES} points"
            )
        per = max(1, int(np.ceil(per - 1e-9)))
        robot = self.params if self.plant_params is None else self.plant_params
        a, b, _ = _core.dynamics_matrices(robot.native)
        # the axle load torque enters like a third and fourth input (docs/model.md §8)
        b_load = np.zeros((4, 2))
        b_load[2:, :] = a[2:, :2] / (robot.K * robot.pG)
        b = np.hstack([b, b_load])
        e1, g1 = _core.discretize(a, b, T / per)
        # e^{A jh} and Γ(jh) for j = 1..per by the semigroup property.
        e = np.empty((per, 4, 4))
        g = np.empty((per, 4, 4))
        e[0], g[0] = e1, g1
        for j in range(1, per):
            e[j] = e1 @ e[j - 1]
            g[j] = e1 @ g[j - 1] + g1
        n = len(self) - 1
        x0 = self.state[:n, :4]
        inputs = np.hstack([self.u[:n], np.tile(np.asarray(self.load_torque, float), (n, 1))])
        inside = np.einsum("jab,kb->kja", e, x0) + np.einsum("jab,kb->kja", g, inputs)
        t = self.t[:n, None] + T * np.arange(1, per + 1)[None, :] / per
        times = np.concatenate([self.t[:1], t.ravel()])
        current = np.concatenate([self.state[:1, :2], inside[:, :, :2].reshape(-1, 2)])
        return times, current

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
            "offset_free": self.config.offset_free,
            "measured": self.config.measured,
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

    def to_rosbag(
        self,
        path: str | os.PathLike[str],
        storage: str = "mcap",
        *,
        start_time_ns: int = 0,
    ) -> Path:
        """Writes the run as a rosbag2 directory at ``path``, which must not exist.

        ``storage`` is ``"mcap"`` or ``"sqlite3"``. Standard messages, one per sample on each
        topic, stamped ``start_time_ns + t[k]``: ``/odom`` (``nav_msgs/Odometry``, point B in
        the ``odom`` frame, child ``base_link``), ``/tf``, ``/joint_states`` (the motor shaft
        speeds of ``left_motor``, ``right_motor``), ``/motor/input`` and ``/motor/current``
        (``std_msgs/Float64MultiArray``: ``[uL, uR]``, ``[iL, iR]``), ``/reference/pose``, and
        the reference as one ``nav_msgs/Path`` on ``/reference/path``
        (:data:`ddmpc_rs.rosbag.TOPICS`). ``dd.identify`` reads it back. Needs ``rosbags``
        (``pip install 'ddmpc_rs[ros]'``).

        Returns
        -------
        Path
            The bag's directory.

        Raises
        ------
        InvalidValueError
            If ``storage`` is neither.
        FileExistsError
            If ``path`` exists.
        """
        from .rosbag import write_rosbag

        return write_rosbag(self, path, storage=storage, start_time_ns=start_time_ns)

    def to_pandas(self) -> pd.DataFrame:
        """The run as a DataFrame with the :data:`CSV_COLUMNS` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError(
                "to_pandas() needs pandas: pip install 'ddmpc_rs[pandas]' (or pip install pandas)"
            ) from e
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
    plant: PlantLike | None = None,
) -> SimulationResult:
    """Runs the closed loop from the reference's initial state (plus ``initial_offset``).

    The plant integrates the continuous model exactly on sub-steps of at most
    ``plant_substep`` seconds (``docs/model.md``). The GIL is released while the
    simulation runs.

    Parameters
    ----------
    params : RobotParams
        The robot of the controller's model (and of the plant, unless ``plant_params``).
    config : MpcConfig
        The controller's settings.
    trajectory : Trajectory
        The reference, from :mod:`ddmpc_rs.trajectory`.
    t_end : float, optional
        End time [s]; defaults to the trajectory's duration.
    plant_params : RobotParams, optional
        The simulated robot, when it differs from the controller's model.
    plant_substep : float
        Longest plant sub-step [s].
    initial_offset : (float, float, float)
        ``(dx, dy, dα)`` [m, m, rad] added to the reference's initial pose.
    noise : MeasurementNoise, optional
        Gaussian noise on the state the controller measures.
    load_torque : (float, float)
        Constant external torque ``(τ_L, τ_R)`` [N·m] on the plant's wheel axles (positive
        drives forward; a slope is negative) that the controller does not know.
    plant : object with ``advance(state, u)``, optional
        A plant of one's own in place of the built-in one, e.g. a
        :class:`~ddmpc_rs.plants.MujocoPlant`: ``advance(state, u)`` returns the state one
        sample later and the largest ``|i|`` inside it, as :class:`~ddmpc_rs.Plant` does.
        The loop then runs in Python with the same steps and log; ``plant_params``,
        ``plant_substep`` and ``load_torque`` belong to the plant object and are refused
        here, and the noise (same fields) is drawn by numpy from ``noise.seed``. The result's
        ``plant_params`` is the plant's ``params`` attribute where it has one. The GIL is
        released only while the controller steps, and Ctrl-C stops the loop at once.

    Returns
    -------
    SimulationResult
        One row per sample ``t[k] = k·T``, with the run's metrics.

    Raises
    ------
    InvalidValueError
        If an argument is invalid (the message names it and its value); an argument of the
        wrong type raises its subclass ``InvalidTypeError``, also a ``TypeError``. A run of
        more than ``MAX_SAMPLES`` samples is refused before it starts.
    KeyboardInterrupt
        On Ctrl-C (the run looks for it every 50 ms).
    DdmpcError
        If the controller cannot be set up for this robot and trajectory.
    """
    if plant is not None:
        return _simulate_on(
            plant,
            params,
            config,
            trajectory,
            t_end,
            plant_params=plant_params,
            plant_substep=plant_substep,
            initial_offset=initial_offset,
            noise=noise,
            load_torque=load_torque,
        )
    return _simulate(
        params,
        config,
        trajectory,
        t_end,
        plant_params=plant_params,
        plant_substep=plant_substep,
        initial_offset=initial_offset,
        noise=noise,
        load_torque=load_torque,
    )


def _simulate_on(
    plant: PlantLike,
    params: RobotParams,
    config: MpcConfig,
    trajectory: Trajectory,
    t_end: float | None,
    *,
    plant_params: RobotParams | None,
    plant_substep: float,
    initial_offset: tuple[float, float, float],
    noise: MeasurementNoise | None,
    load_torque: tuple[float, float],
) -> SimulationResult:
    """:func:`simulate` on a plant object, in Python."""
    from . import _python_loop

    expect_type("params", params, RobotParams, "a RobotParams")
    expect_type("config", config, MpcConfig, "an MpcConfig")
    check_trajectory("trajectory", trajectory)
    if noise is not None:
        expect_type("noise", noise, MeasurementNoise, "a MeasurementNoise or None")
    for name, value, default in (
        ("plant_params", plant_params, None),
        ("plant_substep", plant_substep, 1e-4),
        ("load_torque", tuple(numbers("load_torque", load_torque, 2)), (0.0, 0.0)),
    ):
        if value != default:
            raise _core.InvalidValueError(
                f"invalid `{name}` = {value!r}: set it on the plant object, not with `plant`"
            )
    dx, dy, da = numbers("initial_offset", initial_offset, 3)
    return _python_loop.run(
        params,
        config,
        trajectory,
        plant,
        None if t_end is None else number("t_end", t_end),
        (dx, dy, da),
        noise,
    )


def _simulate(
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
    cancel: threading.Event | None = None,
) -> SimulationResult:
    """:func:`simulate`, stopped with ``KeyboardInterrupt`` once ``cancel`` is set (a sweep's
    runs on other threads, which Ctrl-C does not reach)."""
    expect_type("params", params, RobotParams, "a RobotParams")
    expect_type("config", config, MpcConfig, "an MpcConfig")
    check_trajectory("trajectory", trajectory)
    if plant_params is not None:
        expect_type("plant_params", plant_params, RobotParams, "a RobotParams or None")
    if noise is not None:
        expect_type("noise", noise, MeasurementNoise, "a MeasurementNoise or None")
    dx, dy, da = numbers("initial_offset", initial_offset, 3)
    torque = numbers("load_torque", load_torque, 2)
    raw = _core.simulate(
        params.native,
        config.native,
        trajectory,
        None if t_end is None else number("t_end", t_end),
        None if plant_params is None else plant_params.native,
        number("plant_substep", plant_substep),
        (dx, dy, da),
        None if noise is None else dataclasses.asdict(noise),
        (torque[0], torque[1]),
        cancel,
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
        status=tuple(StepStatus(s) for s in raw["status"]),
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
        plant_params=plant_params,
        plant_substep=float(plant_substep),
        trajectory=trajectory,
        load_torque=(torque[0], torque[1]),
    )
