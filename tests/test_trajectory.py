"""Trajectories: the reference robot against finite differences of the positions."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ddmpc_rs as dd

TRAJECTORIES = {
    "paper_s_curve": dd.trajectory.paper_s_curve(),
    "circle": dd.trajectory.circle(radius=1.5, angular_rate=1.5, center=(0.5, -1.0), phase=0.3),
    "circle_cw": dd.trajectory.circle(radius=2.0, angular_rate=-0.7, center=(0, 0), phase=1.0),
    "figure_eight": dd.trajectory.figure_eight(),
    "lemniscate": dd.trajectory.lemniscate(),
    "waypoints": dd.trajectory.from_waypoints(
        [0.0, 1.0, 2.0, 3.5, 5.0], [0.0, 1.0, 2.5, 3.0, 2.0], [0.0, 0.5, 0.4, 1.5, 3.0]
    ),
}


def positions(traj: dd.Trajectory, t: np.ndarray) -> np.ndarray:
    return np.array([traj.eval(float(ti))[:, 0] for ti in t])


def fd_reference(traj: dd.Trajectory, t: float, h: float = 1e-3) -> tuple[float, float, float]:
    """v_r, omega_r, alpha_r from central differences of the positions alone."""
    p = positions(traj, t + h * np.arange(-2, 3))
    d1 = (p[0] - 8 * p[1] + 8 * p[3] - p[4]) / (12 * h)
    d2 = (-p[0] + 16 * p[1] - 30 * p[2] + 16 * p[3] - p[4]) / (12 * h**2)
    v = math.hypot(*d1)
    omega = (d1[0] * d2[1] - d1[1] * d2[0]) / v**2
    return v, omega, math.atan2(d1[1], d1[0])


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_reference_velocities_match_finite_differences(name: str) -> None:
    traj = TRAJECTORIES[name]
    for t in np.linspace(0.05, traj.duration - 0.05, 23):
        rp = traj.reference_point(float(t))
        v, omega, alpha = fd_reference(traj, float(t))
        assert rp.v == pytest.approx(v, rel=1e-6, abs=1e-8), t
        assert rp.omega == pytest.approx(omega, rel=1e-4, abs=1e-6), t
        assert math.remainder(rp.alpha - alpha, 2 * math.pi) == pytest.approx(0, abs=1e-7)
        x, y = traj.eval(float(t))[:, 0]
        assert (rp.x, rp.y) == (x, y)


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_derivative_columns_match_finite_differences(name: str) -> None:
    traj = TRAJECTORIES[name]
    h = 1e-4
    for t in np.linspace(0.1, traj.duration - 0.1, 7):
        lo, hi = traj.eval(float(t) - h), traj.eval(float(t) + h)
        fd = (hi - lo) / (2 * h)  # derivative k+1 from derivative k
        mid = traj.eval(float(t))
        scale = np.abs(mid).max(axis=1, keepdims=True) + 1.0
        np.testing.assert_allclose(mid[:, 1:] / scale, fd[:, :4] / scale, atol=2e-5)


def test_reference_points_vectorised_and_sample() -> None:
    traj = TRAJECTORIES["paper_s_curve"]
    t = np.linspace(0, 3, 11)
    table = traj.reference_points(t)
    assert table.shape == (11, 7)
    rp = traj.reference_point(1.2)
    np.testing.assert_array_equal(
        table[4], [rp.x, rp.y, rp.alpha, rp.v, rp.omega, rp.dv, rp.domega]
    )
    s = traj.sample(t)
    assert s.shape == (11, 2, 5)
    np.testing.assert_array_equal(s[4], traj.eval(1.2))


def test_paper_s_curve_is_the_paper_formula() -> None:
    traj = dd.trajectory.paper_s_curve()
    assert traj.duration == pytest.approx(math.pi)
    for t in (0.0, 0.7, 2.9):
        x, y = traj.eval(t)[:, 0]
        assert x == pytest.approx(math.sin(2 * t), abs=1e-15)
        assert y == pytest.approx(5 * math.sin(t + math.pi / 2), abs=1e-14)


def test_circle_radius_direction_and_duration() -> None:
    c = dd.trajectory.circle(radius=1.5, angular_rate=1.5, center=(1.0, -2.0), phase=0.25)
    assert c.duration == pytest.approx(2 * math.pi / 1.5)
    for t in np.linspace(0, c.duration, 9):
        rp = c.reference_point(float(t))
        assert math.hypot(rp.x - 1.0, rp.y + 2.0) == pytest.approx(1.5)
        assert rp.v == pytest.approx(1.5 * 1.5)
        assert rp.omega == pytest.approx(1.5)  # counter-clockwise
    assert dd.trajectory.circle(duration=20.0).duration == 20.0


def test_heading_unwraps_across_pi_in_simulation() -> None:
    # A circle crosses alpha = ±pi each lap; the reference must stay continuous.
    res = dd.simulate(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.circle(duration=9.0))
    assert np.abs(np.diff(res.reference[:, 2])).max() < 0.5
    assert res.reference[-1, 2] - res.reference[0, 2] > 2 * math.pi
    assert res.rms_position_error < 1e-3


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(0.3, 2.0), min_size=1, max_size=8),
    st.integers(0, 2**31),
)
def test_from_waypoints_passes_through_waypoints(steps: list[float], seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    x, y = rng.normal(size=t.size) * 3, rng.normal(size=t.size) * 3
    traj = dd.trajectory.from_waypoints(t, x, y)
    assert traj.duration == pytest.approx(t[-1])
    for ti, xi, yi in zip(t, x, y, strict=True):
        got = traj.eval(float(ti))[:, 0]
        np.testing.assert_allclose(got, [xi, yi], atol=1e-9 * (1 + np.abs([xi, yi]).max()))


def test_from_waypoints_is_smooth_to_order_4_and_shifts_time() -> None:
    t = np.array([2.0, 3.0, 4.5, 5.0, 7.0])
    x, y = np.array([0.0, 1.0, 1.5, 2.5, 2.0]), np.array([0.0, 0.8, 0.2, 0.9, 2.0])
    traj = dd.trajectory.from_waypoints(t, x, y)
    np.testing.assert_allclose(traj.eval(0.0)[:, 0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(traj.eval(5.0)[:, 0], [2.0, 2.0], atol=1e-12)
    # Derivatives 0..4 are continuous at every interior knot.
    for knot in np.linspace(0.5, 4.5, 9):
        left, right = traj.eval(knot - 1e-9), traj.eval(knot + 1e-9)
        scale = 1 + np.abs(left).max()
        np.testing.assert_allclose(left[:, :4], right[:, :4], atol=1e-5 * scale)
    # End velocities are those of the end chords, end accelerations zero.
    np.testing.assert_allclose(traj.eval(0.0)[:, 1], [1.0, 0.8], atol=1e-9)
    np.testing.assert_allclose(traj.eval(0.0)[:, 2], [0.0, 0.0], atol=1e-8)
    np.testing.assert_allclose(traj.eval(5.0)[:, 1], [-0.25, 0.55], atol=1e-9)


def test_from_waypoints_is_trackable() -> None:
    t = np.linspace(0, 6, 7)
    traj = dd.trajectory.from_waypoints(t, 0.8 * t, np.sin(t))
    res = dd.simulate(dd.RobotParams(), dd.MpcConfig(), traj)
    assert res.rms_position_error < 0.01
    assert res.fallback_steps == 0


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: dd.trajectory.circle(radius=-1.0), "`radius` = -1"),
        (lambda: dd.trajectory.circle(angular_rate=0.0), "`angular_rate` = 0"),
        (lambda: dd.trajectory.circle(duration=-2.0), "`duration` = -2"),
        (lambda: dd.trajectory.circle(center=(math.nan, 0.0)), "`center[0]` = NaN"),
        (lambda: dd.trajectory.figure_eight(amplitude=0.0), "`amplitude` = 0"),
        (lambda: dd.trajectory.lemniscate(angular_rate=-1.0), "`angular_rate` = -1"),
        (lambda: dd.trajectory.from_waypoints([0, 1, 1], [0, 1, 2], [0, 0, 0]), "`t[2]` = 1"),
        (lambda: dd.trajectory.from_waypoints([0, 1], [0, math.nan], [0, 0]), "`x[1]` = nan"),
        (lambda: dd.trajectory.from_waypoints([0], [0], [0]), "`t`"),
        (lambda: dd.trajectory.from_waypoints([0, 1, 2], [0, 1], [0, 0, 1]), "`x`"),
        (lambda: dd.trajectory.from_waypoints([[0, 1]], [0, 1], [0, 0]), "`t` has shape"),
        (lambda: dd.trajectory.paper_s_curve().eval(math.inf), "`t` = inf"),
    ],
)
def test_bad_trajectory_input_names_field_and_value(call, field: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(dd.InvalidValueError, match=None) as e:
        call()
    assert field in str(e.value)


def test_stopping_trajectory_is_a_clear_error() -> None:
    # Waypoints that double back force the spline through v = 0: alpha_r is undefined there.
    stop = dd.trajectory.from_waypoints([0, 1, 2], [0, 1, 1], [0, 0, 0])
    with pytest.raises(dd.InvalidValueError, match="v_r"):
        for t in np.linspace(0, 2, 2001):
            stop.reference_point(float(t))
    pp_rows = np.zeros((1, 6))
    with pytest.raises(dd.InvalidValueError, match="stops"):
        dd.simulate(
            dd.RobotParams(),
            dd.MpcConfig(),
            dd.Trajectory.piecewise_polynomial(np.array([0.0, 1.0]), pp_rows, pp_rows),
        )
    with pytest.raises(dd.InvalidValueError, match=r"coeffs_x.*\(n, 6\)"):
        dd.Trajectory.piecewise_polynomial(np.array([0.0, 1.0]), np.zeros((1, 5)), pp_rows)
