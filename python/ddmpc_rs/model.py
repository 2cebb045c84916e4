"""The motor + chassis model (eqs 1–10), its steady state (eq 9) and its discretisation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import expect_type, float_array, number, numbers
from .params import RobotParams

FloatArray = NDArray[np.float64]


def dynamics_matrices(params: RobotParams) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``A_D``, ``B_D``, ``C_D`` of eq (10) (``docs/model.md`` §1).

    State ``[iL, iR, wL, wR]``, input ``[uL, uR]`` (fractions of ``U0``), output ``[vB, wB]``.

    Parameters
    ----------
    params : RobotParams

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 2)
    C : ndarray, shape (2, 4)
    """
    return _core.dynamics_matrices(params.native)


def steady_state(params: RobotParams, u_l: float, u_r: float) -> FloatArray:
    """The steady state of eq (9) (row 6 with ``r_G k_ω``, ``docs/model.md`` §1).

    Parameters
    ----------
    params : RobotParams
    u_l, u_r : float
        Constant inputs, fractions of ``U0``.

    Returns
    -------
    ndarray, shape (8,)
        ``[iL, iR, wL, wR, ML, MR, vB, wB]``.

    Raises
    ------
    InvalidValueError
        If an input is not finite, or the robot has no losses (the system is singular).
    """
    return _core.steady_state(params.native, float(u_l), float(u_r))


def _matrix(name: str, m: ArrayLike) -> FloatArray:
    a = float_array(name, m)
    if a.ndim != 2:
        raise _core.InvalidValueError(f"`{name}` has shape {a.shape}, expected a 2-D array")
    return a


def discretize(A: ArrayLike, B: ArrayLike, T: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order hold over ``T`` seconds: ``A_d = e^{AT}``, ``B_d = ∫₀ᵀ e^{As} ds B``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    T : float
        Sample time [s], > 0.

    Returns
    -------
    A_d : ndarray, shape (n, n)
    B_d : ndarray, shape (n, m)

    Raises
    ------
    InvalidValueError
        If the shapes do not fit, an entry is not finite, ``T <= 0`` or the exponential
        overflows.
    """
    return _core.discretize(_matrix("A", A), _matrix("B", B), float(T))


class Plant:
    """The simulated robot: the continuous nonlinear model with the input held over a sample.

    ``advance(state, u)`` moves ``[iL, iR, wL, wR, x, y, alpha]`` by one sample of ``T``
    seconds and returns the new state and the largest ``|i|`` seen inside the sample.

    Parameters
    ----------
    params : RobotParams
        The simulated robot; with ``com_coupling`` it has the chassis terms of its centre of
        mass ahead of the axle.
    T : float
        Sample time [s].
    substep : float
        Longest sub-step [s]; the motors are integrated exactly (with ``com_coupling``, by a
        fourth-order exponential Runge–Kutta rule), the kinematics by RK4.
    load_torque : tuple of float
        Constant external torque on the wheel axles ``(τ_L, τ_R)`` [N·m] (positive drives
        forward; a slope or a towed load is negative).

    Raises
    ------
    InvalidValueError
        If ``T`` or ``substep`` is not positive, or a sample needs over 10⁶ sub-steps.
    """

    def __init__(
        self,
        params: RobotParams,
        T: float,
        substep: float = 1e-4,
        load_torque: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        expect_type("params", params, RobotParams, "a RobotParams")
        tl, tr = numbers("load_torque", load_torque, 2)
        self._inner = _core.Plant(
            params.native, number("T", T), number("substep", substep), (tl, tr)
        )

    @property
    def load_torque(self) -> tuple[float, float]:
        """The external torque on the axles ``(τ_L, τ_R)`` [N·m]."""
        return self._inner.load_torque

    def advance(self, state: ArrayLike, u: ArrayLike) -> tuple[FloatArray, float]:
        """One sample under the held input.

        Parameters
        ----------
        state : array_like, shape (7,)
            ``[iL, iR, wL, wR, x, y, alpha]``.
        u : array_like, shape (2,)
            ``[uL, uR]``, fractions of ``U0``.

        Returns
        -------
        state : ndarray, shape (7,)
            The state one sample later.
        peak_current : float
            The largest ``|iL|, |iR|`` inside the sample [A].

        Raises
        ------
        InvalidValueError
            If a shape is wrong or an entry is not finite.
        """
        return self._inner.advance(float_array("state", state), float_array("u", u))
