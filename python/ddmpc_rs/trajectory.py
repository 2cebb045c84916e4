"""Reference trajectories ``(x_r(t), y_r(t))``, evaluated in Rust with derivatives to order 4.

Every function returns a :class:`Trajectory`: ``traj.eval(t)`` gives the ``(2, 5)`` array of
``x_r, y_r`` and their derivatives, ``traj.reference_point(t)`` the reference robot of
eqs (14)–(16) (``v_r``, ``ω_r``, ``α_r``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import InvalidTypeError, float_array

Trajectory = _core.Trajectory

__all__ = [
    "Trajectory",
    "circle",
    "figure_eight",
    "from_waypoints",
    "lemniscate",
    "paper_s_curve",
    "waypoints",
]


def paper_s_curve() -> Trajectory:
    """The paper's S: ``x_r = sin 2t``, ``y_r = 5 sin(t + π/2)``, ``t ∈ [0, π]``.

    Returns
    -------
    Trajectory
    """
    return _core.Trajectory.paper_s_curve()


def circle(
    radius: float = 1.5,
    angular_rate: float = 1.5,
    center: tuple[float, float] = (0.0, 0.0),
    phase: float = 0.0,
    duration: float | None = None,
) -> Trajectory:
    """``center + radius·(cos(ωt+φ), sin(ωt+φ))``, counter-clockwise for ``angular_rate > 0``.

    Parameters
    ----------
    radius : float
        [m], > 0.
    angular_rate : float
        ``ω`` [rad/s], non-zero; negative runs clockwise.
    center : (float, float)
        [m].
    phase : float
        ``φ`` [rad], the start angle.
    duration : float, optional
        [s]; one lap ``2π/|ω|`` by default, ``math.inf`` for ever.

    Returns
    -------
    Trajectory
        Starting at angle ``φ``, for ``duration`` seconds.

    Raises
    ------
    InvalidValueError
        If ``radius`` is not positive, ``angular_rate`` is zero or a value is not finite.
    """
    cx, cy = center
    return _core.Trajectory.circle(
        float(radius), float(angular_rate), (float(cx), float(cy)), float(phase), duration
    )


def figure_eight(
    amplitude: float = 2.0, angular_rate: float = 0.8, duration: float | None = None
) -> Trajectory:
    """``x = a sin ωt``, ``y = (a/2) sin 2ωt`` over one period ``2π/ω`` unless ``duration``.

    Parameters
    ----------
    amplitude : float
        ``a`` [m], > 0.
    angular_rate : float
        ``ω`` [rad/s], > 0.
    duration : float, optional
        [s]; one period by default, ``math.inf`` for ever.

    Returns
    -------
    Trajectory
        Its ``duration`` is one period unless given.

    Raises
    ------
    InvalidValueError
        If ``amplitude`` or ``angular_rate`` is not a positive number.
    """
    return _core.Trajectory.figure_eight(float(amplitude), float(angular_rate), duration)


def lemniscate(
    half_width: float = 2.0, angular_rate: float = 0.8, duration: float | None = None
) -> Trajectory:
    """Lemniscate of Bernoulli of half-width ``a``, one period, starting at the crossing.

    Parameters
    ----------
    half_width : float
        ``a`` [m], > 0.
    angular_rate : float
        [rad/s], > 0.
    duration : float, optional
        [s]; one period by default, ``math.inf`` for ever.

    Returns
    -------
    Trajectory
        Starting at the origin, where the two loops cross.

    Raises
    ------
    InvalidValueError
        Unless ``half_width`` and ``angular_rate`` are positive numbers.
    """
    return _core.Trajectory.lemniscate(float(half_width), float(angular_rate), duration)


def waypoints(t: ArrayLike, x: ArrayLike, y: ArrayLike) -> Trajectory:
    """Timed waypoints for planners that stream them: the path is at ``(x[i], y[i])`` at the
    controller's time ``t[i]`` (``t = k·T``), joined by quintic Hermite pieces (continuous to
    the acceleration), straight beyond the ends. ``traj.append(t, x, y)`` adds a point and
    changes only the last two pieces; hand the extended path to a running controller with
    ``ctrl.set_trajectory(traj, k_start=k)``."""
    return _core.Trajectory.waypoints(_as_vector("t", t), _as_vector("x", x), _as_vector("y", y))


def check_trajectory(name: str, traj: object) -> None:
    """Raises an ``InvalidTypeError`` (an ``InvalidValueError`` and a ``TypeError``) naming
    ``name`` unless ``traj`` is a :class:`Trajectory`,
    with a hint for the usual mistakes (waypoint arrays, a callable)."""
    if isinstance(traj, Trajectory):
        return
    shown = repr(traj)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    if isinstance(traj, list | tuple | np.ndarray):
        hint = (
            "; for timed waypoints use dd.trajectory.from_waypoints(t, x, y), "
            "which fits a smooth spline through them"
        )
    elif callable(traj):
        hint = "; sample the function and pass the samples to dd.trajectory.from_waypoints(t, x, y)"
    else:
        hint = (
            "; build one with dd.trajectory.paper_s_curve(), circle(), figure_eight(), "
            "lemniscate() or from_waypoints(t, x, y)"
        )
    raise InvalidTypeError(
        f"invalid `{name}` = {shown}: expected a Trajectory, got {type(traj).__name__}{hint}"
    )


def _as_vector(name: str, v: ArrayLike) -> NDArray[np.float64]:
    a = float_array(name, v)
    if a.ndim != 1:
        raise _core.InvalidValueError(f"`{name}` has shape {a.shape}, expected (n,)")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        raise _core.InvalidValueError(f"invalid `{name}[{i}]` = {a[i]}: must be finite")
    return a


def from_waypoints(t: ArrayLike, x: ArrayLike, y: ArrayLike) -> Trajectory:
    """A smooth quintic spline through timed waypoints ``(t[i], x[i], y[i])``.

    ``t`` must be strictly increasing (at least 2 entries); time is counted from ``t[0]``,
    so the trajectory passes through ``(x[i], y[i])`` at ``t[i] - t[0]``. At both ends the
    velocity is that of the first and last chord and the acceleration is zero, so the spline
    has continuous derivatives to order 4 and never starts from rest. The spline is fitted
    here and evaluated in Rust as a piecewise polynomial.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times [s], strictly increasing, ``n >= 2``.
    x, y : array_like, shape (n,)
        Positions [m].

    Returns
    -------
    Trajectory
        Through every waypoint, over ``t[-1] - t[0]`` seconds.

    Raises
    ------
    InvalidValueError
        If the arrays are not 1-D of one length, an entry is not finite, ``t`` is not
        strictly increasing, or no finite spline goes through the points.
    """
    from scipy.interpolate import PPoly, make_interp_spline

    tt, xx, yy = _as_vector("t", t), _as_vector("x", x), _as_vector("y", y)
    if tt.size < 2:
        raise _core.InvalidValueError(f"invalid `t` = {tt.tolist()}: need at least 2 waypoints")
    if xx.shape != tt.shape or yy.shape != tt.shape:
        raise _core.InvalidValueError(
            f"`x`, `y` have shapes {xx.shape}, {yy.shape}, expected {tt.shape} like `t`"
        )
    steps = np.diff(tt)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise _core.InvalidValueError(
            f"invalid `t[{i}]` = {tt[i]}: must be strictly increasing (previous {tt[i - 1]})"
        )
    s = tt - tt[0]
    pieces = []
    for name, v in (("x", xx), ("y", yy)):
        with np.errstate(all="ignore"):  # overflow is checked below, by name
            slope0 = (v[1] - v[0]) / s[1]
            slope1 = (v[-1] - v[-2]) / (s[-1] - s[-2])
            try:
                spline = make_interp_spline(
                    s, v, k=5, bc_type=([(1, slope0), (2, 0.0)], [(1, slope1), (2, 0.0)])
                )
            except (ValueError, np.linalg.LinAlgError) as e:
                raise _core.InvalidValueError(
                    f"invalid `t`, `{name}`: no spline through these waypoints ({e}; times too "
                    "close together or values too large)"
                ) from None
            pp = PPoly.from_spline(spline)
        if not np.all(np.isfinite(pp.c)):
            raise _core.InvalidValueError(
                f"invalid `t`, `{name}`: the spline through these waypoints overflows (times "
                "too close together or values too large)"
            )
        pieces.append(pp)
    # Both splines share their knots; drop the zero-length pieces of the repeated end knots.
    breaks = pieces[0].x
    keep = np.flatnonzero(np.diff(breaks) > 0)
    coeffs = [pp.c[::-1, keep].T.copy() for pp in pieces]  # ascending local powers, (n, 6)
    edges = np.append(breaks[keep], breaks[keep[-1] + 1])
    return _core.Trajectory.piecewise_polynomial(edges, coeffs[0], coeffs[1])
