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

#: Names of ``StepOutput.disturbance``'s entries: voltage offsets (fraction of ``U0``), axle
#: torques [N·m], body-frame forward and lateral velocity [m/s], yaw rate [rad/s].
DISTURBANCE_NAMES: tuple[str, ...] = tuple(_core.DISTURBANCE_NAMES)


class Controller:
    """Constrained LTV-MPC of the paper for one robot, configuration and trajectory.

    Construction samples the reference for every step plus one horizon and builds the
    solver once; each :meth:`step` only updates its data. ``step(k, state)`` takes the
    measured ``[iL, iR, wL, wR, x, y, alpha]`` at ``t = k·T`` (``[wL, wR, x, y, alpha]`` with
    ``measured="no_currents"``) and returns the input to hold over the next sample; with an
    estimator (``offset_free`` or ``measured="no_currents"``) the output also carries
    ``estimated_state`` (7,) and ``disturbance`` (7,), named by ``DISTURBANCE_NAMES``. The GIL
    is released while the solver runs.
    """

    def __init__(self, params: RobotParams, config: MpcConfig, trajectory: Trajectory) -> None:
        self.params = params
        self.config = config
        self.trajectory = trajectory
        self._inner = _core.Controller(params.native, config.native, trajectory)

    def step(self, k: int, state: ArrayLike) -> StepOutput:
        """One control step; ``out.u`` (2,), ``out.status``, ``out.solve_time_us``."""
        return self._inner.step(_index(k), float_array("state", state))

    @property
    def measurement_len(self) -> int:
        """Length of the measurement :meth:`step` takes (7, or 5 without currents)."""
        return self._inner.measurement_len

    @property
    def n_steps(self) -> int:
        """Number of control steps ``k = 0 .. n_steps - 1``."""
        return self._inner.n_steps

    def feedforward(self, k: int) -> NDArray[np.float64]:
        """The reference input ``u_D,r(k)`` (2,)."""
        return self._inner.feedforward(_index(k))

    def reset(self) -> None:
        """Forgets the previous step (the next one assumes it followed the feed-forward)."""
        self._inner.reset()

    def reference(self) -> dict[str, NDArray[np.float64]]:
        """The sampled reference: ``pose (n, 3)``, ``velocity (n, 2)`` = ``[v_r, ω_r]``,
        ``x_d (n, 4)`` and ``u_d (n-1, 2)``."""
        return self._inner.reference()

    def initial_state(self) -> NDArray[np.float64]:
        """``[iL, iR, wL, wR, x, y, alpha]`` of the reference robot at ``t = 0``."""
        ref = self.reference()
        return np.concatenate([ref["x_d"][0], ref["pose"][0]])

    def __repr__(self) -> str:
        return repr(self._inner)


def _index(k: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer):
        raise _core.InvalidValueError(f"invalid `k` = {k!r}: expected an integer step index")
    return int(k)
