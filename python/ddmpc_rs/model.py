"""The motor + chassis model (eqs 1–10), its steady state (eq 9) and its discretisation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import float_array
from .params import RobotParams

FloatArray = NDArray[np.float64]


def dynamics_matrices(params: RobotParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``A_D (4, 4)``, ``B_D (4, 2)``, ``C_D (2, 4)`` of eq (10).

    State ``[iL, iR, wL, wR]``, input ``[uL, uR]`` (fractions of ``U0``), output ``[vB, wB]``.
    """
    return _core.dynamics_matrices(params.native)


def steady_state(params: RobotParams, u_l: float, u_r: float) -> FloatArray:
    """Eq (9) for constant inputs: ``[iL, iR, wL, wR, ML, MR, vB, wB]`` (8,)."""
    return _core.steady_state(params.native, float(u_l), float(u_r))


def _matrix(name: str, m: ArrayLike) -> FloatArray:
    a = float_array(name, m)
    if a.ndim != 2:
        raise _core.InvalidValueError(f"`{name}` has shape {a.shape}, expected a 2-D array")
    return a


def discretize(A: ArrayLike, B: ArrayLike, T: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order hold over ``T`` seconds: ``(A_d, B_d)`` with ``A_d = e^{AT}``,
    ``B_d = ∫₀ᵀ e^{As} ds B``."""
    return _core.discretize(_matrix("A", A), _matrix("B", B), float(T))


class Plant:
    """The simulated robot: the continuous nonlinear model with the input held over a sample.

    ``advance(state, u)`` moves ``[iL, iR, wL, wR, x, y, alpha]`` by one sample of ``T``
    seconds and returns the new state and the largest ``|i|`` seen inside the sample.
    ``load_torque = (τ_L, τ_R)`` is a constant external torque on the wheel axles [N·m]
    (positive drives forward; a slope or a towed load is negative).
    """

    def __init__(
        self,
        params: RobotParams,
        T: float,
        substep: float = 1e-4,
        load_torque: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        tl, tr = load_torque
        self._inner = _core.Plant(params.native, float(T), float(substep), (float(tl), float(tr)))

    @property
    def load_torque(self) -> tuple[float, float]:
        """The external torque on the axles ``(τ_L, τ_R)`` [N·m]."""
        return self._inner.load_torque

    def advance(self, state: ArrayLike, u: ArrayLike) -> tuple[FloatArray, float]:
        return self._inner.advance(float_array("state", state), float_array("u", u))
