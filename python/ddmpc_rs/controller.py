"""The controller for users' own loops."""

from __future__ import annotations

import dataclasses
import enum
import threading

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import expect_type
from .config import MpcConfig
from .params import RobotParams
from .trajectory import Trajectory, check_trajectory


class StepStatus(enum.StrEnum):
    """How a control step ended. Members are strings: ``StepStatus.SOLVED == "solved"``.

    ``SOLVED`` and ``ALMOST_SOLVED`` apply the QP's (or the fast path's) input; every
    ``FALLBACK_*`` applies the feed-forward clamped to the input bounds.
    """

    SOLVED = "solved"
    ALMOST_SOLVED = "almost_solved"
    FALLBACK_MAX_ITERATIONS = "fallback:max_iterations"
    FALLBACK_MAX_TIME = "fallback:max_time"
    FALLBACK_NUMERICAL_ERROR = "fallback:numerical_error"
    FALLBACK_INFEASIBLE = "fallback:infeasible"
    FALLBACK_INSUFFICIENT_PROGRESS = "fallback:insufficient_progress"
    FALLBACK_NON_FINITE_SOLUTION = "fallback:non_finite_solution"
    FALLBACK_SOLVER_ERROR = "fallback:solver_error"
    """The solver refused the step's data; :attr:`StepOutput.error` says why."""
    FALLBACK_UNSOLVED = "fallback:unsolved"
    FALLBACK_SOLVER_UNAVAILABLE = "fallback:solver_unavailable"
    """The step needed Clarabel, which a build of the core without ``std`` does not have."""

    @property
    def solved(self) -> bool:
        """True when the solver's input was applied, False for a fallback."""
        return self in (StepStatus.SOLVED, StepStatus.ALMOST_SOLVED)


@dataclasses.dataclass(frozen=True)
class StepOutput:
    """What one control step reports."""

    u: NDArray[np.float64]
    """(2,) applied ``[u_L, u_R]`` (fractions of ``U0``), always within the input bounds."""
    status: StepStatus
    """How the step ended; equal to its string, e.g. ``"solved"``."""
    path: str
    """``"unconstrained"`` (the fast path, no QP solve), ``"active_set"``, or ``"condensed"`` or
    ``"sparse"`` (Clarabel)."""
    iterations: int
    """QP solver iterations: active-set changes or interior-point iterations (0 when the Riccati
    recursion gave the input; the active set counts the warm-start rows it dropped)."""
    solve_time_us: float
    """Wall time of the QP data update and solve [µs]."""
    step_time_us: float
    """Wall time of the whole step [µs]."""
    error: str | None = None
    """The solver's error behind a ``fallback:solver_error``, else None."""
    estimated_state: NDArray[np.float64] | None = None
    """(7,) the estimator's ``[iL, iR, wL, wR, x, y, alpha]``, when the controller has one."""
    disturbance: NDArray[np.float64] | None = None
    """The estimated disturbances, named by ``DISTURBANCE_NAMES``, when there is an estimator."""
    rejected: NDArray[np.bool_] | None = None
    """(7,) which measured values of ``[iL, iR, wL, wR, x, y, alpha]`` the estimator's
    innovation gate rejected at this step (``MpcConfig.innovation_gate``), when there is an
    estimator."""

    @property
    def solved(self) -> bool:
        """True when the solver's input was applied, False when the fallback was."""
        return self.status.solved


# one member per status the core reports, in its order: the binding fills StepOutput itself
_STATUS_ORDER: list[StepStatus] = [StepStatus(s) for s in _core.STEP_STATUSES]

#: Names of ``StepOutput.disturbance``'s entries: voltage offsets (fraction of ``U0``), axle
#: torques [N·m], the relative speed gain on ``(v, omega)`` and side slip (lateral over forward
#: speed), yaw rate [rad/s].
DISTURBANCE_NAMES: tuple[str, ...] = tuple(_core.DISTURBANCE_NAMES)


class Controller:
    """Constrained LTV-MPC of the paper for one robot, configuration and trajectory.

    Construction builds the solver once; the reference and the stage models are computed
    for the horizon of each step only (one new stage per step), so any duration works,
    trajectories without end included, and :meth:`set_trajectory` replaces the path while
    the loop runs. ``step(k, state)`` takes the measured ``[iL, iR, wL, wR, x, y, alpha]`` at
    ``t = k·T`` (``[wL, wR, x, y, alpha]`` with ``measured="no_currents"``) and returns the
    input to hold over the next sample; with an estimator (``offset_free`` or
    ``measured="no_currents"``) the output also carries ``estimated_state`` (7,) and
    ``disturbance`` (7,), named by ``DISTURBANCE_NAMES``. The GIL is released while the
    solver runs. A controller keeps the previous step's input, so it belongs to one control
    loop; calls from several threads are serialised by a lock (each call sees a consistent
    controller), but their order is then the threads' order.

    Parameters
    ----------
    params : RobotParams
        The robot the controller's model describes.
    config : MpcConfig
        Horizon, weights, bounds and solver settings.
    trajectory : Trajectory
        The reference ``(x_r(t), y_r(t))``, from :mod:`ddmpc_rs.trajectory`.

    Raises
    ------
    InvalidValueError
        If the reference cannot be followed (it stops, or turns more than π/2 per sample);
        its subclass ``InvalidTypeError`` (also a ``TypeError``) if ``params``, ``config``
        or ``trajectory`` is not of its class.
    DdmpcError
        If the reference's inversion is unstable for this robot and sample time.

    A controller is not copied: ``copy.copy``, ``copy.deepcopy`` and ``pickle`` raise a
    ``TypeError`` (a copy sharing the native controller would step the original).
    """

    def __init__(self, params: RobotParams, config: MpcConfig, trajectory: Trajectory) -> None:
        expect_type("params", params, RobotParams, "a RobotParams")
        expect_type("config", config, MpcConfig, "an MpcConfig")
        check_trajectory("trajectory", trajectory)
        self.params = params
        self.config = config
        self.trajectory = trajectory
        self._inner = _core.Controller(params.native, config.native, trajectory)
        self._inner.set_output_type(StepOutput, _STATUS_ORDER)
        # `step` is the native method itself on each controller: a Python frame around it
        # costs more than a tenth of a short step. The method below, which calls it, stays for
        # the documentation and `Controller.step(c, ...)`.
        self.__dict__["step"] = self._inner.step_output
        self.__dict__["step_into"] = self._inner.step_into
        # The native controller serialises calls from several threads itself; this lock
        # keeps `trajectory` in step with the native path under concurrent replacements.
        self._lock = threading.Lock()

    def step(self, k: int, state: ArrayLike) -> StepOutput:
        """One control step at ``t = k·T``.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < n_steps``.
        state : array_like, shape (7,) or (5,)
            Measured ``[iL, iR, wL, wR, x, y, alpha]`` at ``t = k·T``; without the currents
            (``measured="no_currents"``) ``[wL, wR, x, y, alpha]``.

        Returns
        -------
        StepOutput
            The input ``u`` to hold over the next sample, its status and timings.

        Raises
        ------
        InvalidValueError
            If ``k`` is out of range or ``state`` has the wrong shape or non-finite entries.
        """
        # The binding checks `k` and `state` and writes the StepOutput itself (its frozen
        # __init__ costs more than a short step); the native controller takes its own lock.
        return self._inner.step_output(k, state)  # type: ignore[no-any-return]

    def step_into(
        self,
        k: int,
        state: ArrayLike,
        u_out: NDArray[np.float64],
        stats_out: NDArray[np.float64] | None = None,
    ) -> StepStatus:
        """One control step at ``t = k·T``, as :meth:`step`, that writes its input into the
        caller's array instead of returning a :class:`StepOutput`: the same input bit for bit,
        with no Python object made per call but the status.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < n_steps``.
        state : array_like, shape (7,) or (5,)
            The measured state, as for :meth:`step`.
        u_out : ndarray, float64, shape (2,)
            Receives the applied ``[u_L, u_R]``; C-contiguous and writeable.
        stats_out : ndarray, float64, shape (3,), optional
            Receives ``[solve_time_us, step_time_us, iterations]``.

        Returns
        -------
        StepStatus
            How the step ended (:attr:`StepOutput.status`).

        Raises
        ------
        InvalidValueError
            If ``k``, ``state``, ``u_out`` or ``stats_out`` is refused (the message names it);
            the controller and the arrays are then as they were.
        """
        return self._inner.step_into(k, state, u_out, stats_out)  # type: ignore[no-any-return]

    @property
    def measurement_len(self) -> int:
        """Length of the measurement :meth:`step` takes (7, or 5 without currents)."""
        return self._inner.measurement_len

    def set_trajectory(self, trajectory: Trajectory, k_start: int) -> None:
        """Follows ``trajectory`` from step ``k_start`` on (evaluated at ``t = k·T``), keeping
        the solver and the last input, so the next step's change obeys ``max_du``.
        ``k_start`` must come after the last step taken. On an error the old path stays."""
        check_trajectory("trajectory", trajectory)
        k0 = _index(k_start, "k_start")
        with self._lock:
            self._inner.set_trajectory(trajectory, k0)
            self.trajectory = trajectory

    @property
    def n_steps(self) -> int | None:
        """Number of control steps ``k = 0 .. n_steps - 1``; None without end."""
        return self._inner.n_steps

    def feedforward(self, k: int) -> NDArray[np.float64]:
        """The reference input ``u_D,r(k)``.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < n_steps``.

        Returns
        -------
        ndarray, shape (2,)

        Raises
        ------
        InvalidValueError
            If ``k`` is out of range.
        """
        i = self._index(k)
        return self._inner.feedforward(i)

    def reset(self) -> None:
        """Forgets the previous step (the next one assumes it followed the feed-forward) and,
        as the constructor does, prepares the first step (:meth:`prepare`)."""
        self._inner.reset()

    def prepare(self, k: int) -> None:
        """Builds ahead what step ``k`` computes without its measurement: the horizon's
        reference and stage models, and with a condensed form the prediction and the
        Hessian. Called for ``k + 1`` once step ``k`` has returned (while the input is
        applied), it leaves step ``k + 1`` the measured part alone; the step's result is
        the same, prepared or not. Preparing a step that is not taken next changes the next
        step's result by rounding at most.

        Raises
        ------
        InvalidValueError
            If ``k`` is out of range, or the path stops or turns too fast ahead.
        """
        self._inner.prepare(self._index(k))

    def reference(
        self, start: int | None = None, stop: int | None = None
    ) -> dict[str, NDArray[np.float64]]:
        """The reference at samples ``start .. stop - 1`` (default: every step plus one
        horizon; ``stop`` is needed without end): ``pose (n, 3)``, ``velocity (n, 2)`` =
        ``[v_r, ω_r]``, ``x_d (n, 4)`` and ``u_d (n-1, 2)``. Computed on demand, O(n)."""
        first = None if start is None else _index(start, "start")
        end = None if stop is None else _index(stop, "stop")
        return self._inner.reference(first, end)

    def reference_state(self, k: int) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` of the reference robot at step ``k``."""
        i = _index(k)
        return self._inner.reference_state(i)

    def initial_state(self) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` of the reference robot at ``t = 0``."""
        return self.reference_state(0)

    def _index(self, k: int) -> int:
        if isinstance(k, bool) or not isinstance(k, int | np.integer):
            raise _core.InvalidValueError(f"invalid `k` = {k!r}: expected an integer step index")
        if k < 0:
            raise _core.InvalidValueError(
                f"invalid `k` = {int(k)}: must be a step in 0..{self.n_steps}"
            )
        return int(k)

    def __copy__(self) -> Controller:
        # a shallow copy would share the native controller: stepping it would step this one
        raise TypeError(
            "a Controller cannot be copied (its solver and loop state are native); build "
            "another with Controller(ctrl.params, ctrl.config, ctrl.trajectory)"
        )

    def __deepcopy__(self, memo: dict[int, object]) -> Controller:
        return self.__copy__()

    def __reduce__(self) -> tuple[object, ...]:
        raise TypeError(
            "a Controller cannot be pickled (its solver and loop state are native); send "
            "its params, config and trajectory and build it where it runs"
        )

    def __repr__(self) -> str:
        return repr(self._inner)


def _index(k: int, name: str = "k") -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer):
        raise _core.InvalidValueError(f"invalid `{name}` = {k!r}: expected an integer step index")
    return int(k)
