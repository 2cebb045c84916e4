"""The controller for users' own loops."""

from __future__ import annotations

import dataclasses
import enum
import threading

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import float_array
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
    """QP solver iterations: active-set changes or interior-point iterations (0 on the fast
    path)."""
    solve_time_us: float
    """Wall time of the QP data update and solve [µs]."""
    step_time_us: float
    """Wall time of the whole step [µs]."""
    error: str | None = None
    """The solver's error behind a ``fallback:solver_error``, else None."""

    @property
    def solved(self) -> bool:
        """True when the solver's input was applied, False when the fallback was."""
        return self.status.solved


class Controller:
    """Constrained LTV-MPC of the paper for one robot, configuration and trajectory.

    Construction samples the reference for every step plus one horizon and builds the
    solver once; each :meth:`step` only updates its data. The GIL is released while the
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
        If ``trajectory`` is not a :class:`Trajectory`, or the reference cannot be followed
        (it stops, or turns more than π/2 per sample).
    DdmpcError
        If the reference's inversion is unstable for this robot and sample time.
    """

    def __init__(self, params: RobotParams, config: MpcConfig, trajectory: Trajectory) -> None:
        check_trajectory("trajectory", trajectory)
        self.params = params
        self.config = config
        self.trajectory = trajectory
        self._inner = _core.Controller(params.native, config.native, trajectory)
        self._n_steps = self._inner.n_steps
        # The native controller is borrowed mutably while the GIL is released; a second
        # thread would otherwise get PyO3's bare "Already borrowed".
        self._lock = threading.Lock()

    def step(self, k: int, state: ArrayLike) -> StepOutput:
        """One control step at ``t = k·T``.

        Parameters
        ----------
        k : int
            Step index, ``0 <= k < n_steps``.
        state : array_like, shape (7,)
            Measured ``[iL, iR, wL, wR, x, y, alpha]`` at ``t = k·T``.

        Returns
        -------
        StepOutput
            The input ``u`` to hold over the next sample, its status and timings.

        Raises
        ------
        InvalidValueError
            If ``k`` is out of range or ``state`` has the wrong shape or non-finite entries.
        """
        i = self._index(k)
        x = float_array("state", state)
        with self._lock:
            out = self._inner.step(i, x)
        return StepOutput(
            u=out.u,
            status=StepStatus(out.status),
            path=out.path,
            iterations=out.iterations,
            solve_time_us=out.solve_time_us,
            step_time_us=out.step_time_us,
            error=out.error,
        )

    @property
    def n_steps(self) -> int:
        """Number of control steps ``k = 0 .. n_steps - 1``."""
        return self._n_steps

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
        with self._lock:
            return self._inner.feedforward(i)

    def reset(self) -> None:
        """Forgets the previous step (the next one assumes it followed the feed-forward)."""
        with self._lock:
            self._inner.reset()

    def reference(self) -> dict[str, NDArray[np.float64]]:
        """The sampled reference.

        Returns
        -------
        dict of str to ndarray
            ``pose (n, 3)`` = ``[x_r, y_r, α_r]``, ``velocity (n, 2)`` = ``[v_r, ω_r]``,
            ``x_d (n, 4)`` and ``u_d (n-1, 2)`` (the reference robot's motor states and
            inputs, see ``docs/model.md``).
        """
        with self._lock:
            return self._inner.reference()

    def initial_state(self) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` (7,) of the reference robot at ``t = 0``."""
        ref = self.reference()
        return np.concatenate([ref["x_d"][0], ref["pose"][0]])

    def _index(self, k: int) -> int:
        if isinstance(k, bool) or not isinstance(k, int | np.integer):
            raise _core.InvalidValueError(f"invalid `k` = {k!r}: expected an integer step index")
        if k < 0:
            raise _core.InvalidValueError(
                f"invalid `k` = {int(k)}: must be a step in 0..{self.n_steps}"
            )
        return int(k)

    def __repr__(self) -> str:
        return repr(self._inner)
