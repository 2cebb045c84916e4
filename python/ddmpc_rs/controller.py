"""The controller for users' own loops."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import float_array
from .config import MpcConfig
from .params import RobotParams
from .trajectory import Trajectory

StepOutput = _core.StepOutput


class Controller:
    """Constrained LTV-MPC of the paper for one robot, configuration and trajectory.

    Construction builds the solver once; the reference and the stage models are computed
    for the horizon of each step only (one new stage per step), so any duration works,
    trajectories without end included, and :meth:`set_trajectory` replaces the path while
    the loop runs. ``step(k, state)`` takes the
    measured ``[iL, iR, wL, wR, x, y, alpha]`` at ``t = k·T`` and returns the input to hold
    over the next sample. The GIL is released while the solver runs.
    """

    def __init__(self, params: RobotParams, config: MpcConfig, trajectory: Trajectory) -> None:
        self.params = params
        self.config = config
        self.trajectory = trajectory
        self._inner = _core.Controller(params.native, config.native, trajectory)

    def step(self, k: int, state: ArrayLike) -> StepOutput:
        """One control step; ``out.u`` (2,), ``out.status``, ``out.solve_time_us``."""
        return self._inner.step(_index(k), float_array("state", state))

    def set_trajectory(self, trajectory: Trajectory, k_start: int) -> None:
        """Follows ``trajectory`` from step ``k_start`` on (evaluated at ``t = k·T``), keeping
        the solver and the last input, so the next step's change obeys ``max_du``.
        ``k_start`` must come after the last step taken. On an error the old path stays."""
        if not isinstance(trajectory, _core.Trajectory):
            raise TypeError(
                f"`trajectory` must be a ddmpc_rs Trajectory, got {type(trajectory).__name__}"
            )
        self._inner.set_trajectory(trajectory, _index(k_start, "k_start"))
        self.trajectory = trajectory

    @property
    def n_steps(self) -> int | None:
        """Number of control steps ``k = 0 .. n_steps - 1``; None without end."""
        return self._inner.n_steps

    def feedforward(self, k: int) -> NDArray[np.float64]:
        """The reference input ``u_D,r(k)`` (2,)."""
        return self._inner.feedforward(_index(k))

    def reset(self) -> None:
        """Forgets the previous step (the next one assumes it followed the feed-forward)."""
        self._inner.reset()

    def reference(
        self, start: int | None = None, stop: int | None = None
    ) -> dict[str, NDArray[np.float64]]:
        """The reference at samples ``start .. stop - 1`` (default: every step plus one
        horizon; ``stop`` is needed without end): ``pose (n, 3)``, ``velocity (n, 2)`` =
        ``[v_r, ω_r]``, ``x_d (n, 4)`` and ``u_d (n-1, 2)``. Computed on demand, O(n)."""
        return self._inner.reference(
            None if start is None else _index(start, "start"),
            None if stop is None else _index(stop, "stop"),
        )

    def reference_state(self, k: int) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` of the reference robot at step ``k``."""
        return self._inner.reference_state(_index(k))

    def initial_state(self) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` of the reference robot at ``t = 0``."""
        return self.reference_state(0)

    def __repr__(self) -> str:
        return repr(self._inner)


def _index(k: int, name: str = "k") -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer):
        raise _core.InvalidValueError(f"invalid `{name}` = {k!r}: expected an integer step index")
    return int(k)
