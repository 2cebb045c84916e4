"""The estimator against an independent numpy Kalman filter, and the offset-free settings."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs import _core


def numpy_kf(f, w, q, h, r, x0, p0, ys):  # type: ignore[no-untyped-def]
    x, p, out = x0.copy(), p0.copy(), []
    for k, y in enumerate(ys):
        if k > 0:
            x = f[k] @ x + w[k]
            p = f[k] @ p @ f[k].T + q
        s = h @ p @ h.T + r
        gain = np.linalg.solve(s, h @ p).T
        x = x + gain @ (y - h @ x)
        p = (np.eye(len(x)) - gain @ h) @ p
        out.append((x, p))
    return out


def test_native_filter_matches_numpy_on_random_data() -> None:
    rng = np.random.default_rng(3)
    n, m, steps = 6, 3, 12
    f = [np.eye(n) + 0.1 * rng.standard_normal((n, n)) for _ in range(steps)]
    w = [rng.standard_normal(n) for _ in range(steps)]
    a = rng.standard_normal((n, n))
    q = a @ a.T * 0.01
    h = rng.standard_normal((m, n))
    r = np.diag(rng.uniform(0.1, 1.0, m))
    p0 = np.eye(n)
    x0 = rng.standard_normal(n)
    ys = [rng.standard_normal(m) for _ in range(steps)]
    xs, ps = _core.kalman_filter(f, w, q, h, r, x0, p0, ys)
    for (xn, pn), x, p in zip(numpy_kf(f, w, q, h, r, x0, p0, ys), xs, ps, strict=True):
        np.testing.assert_allclose(x, xn, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(p, pn, rtol=1e-9, atol=1e-10)


NOISE = dd.MeasurementNoise(position=0.02, angle=0.015, relative_speed=0.03, relative_current=0.04)


@pytest.mark.parametrize("declared", [None, NOISE])
def test_the_controllers_filter_matches_numpy_on_its_own_model(
    declared: dd.MeasurementNoise | None,
) -> None:
    cfg = dd.MpcConfig(model="exact", offset_free=True, measurement_noise=declared or (0, 0, 0, 0))
    ctrl = dd.Controller(dd.RobotParams(), cfg, dd.trajectory.paper_s_curve())
    floor = np.array(cfg.kf_measurement_noise)
    inner = ctrl._inner
    ref = ctrl.reference()
    rng = np.random.default_rng(5)
    nx = 7
    x = p = None
    u_prev = None
    for k in range(6):
        truth = np.concatenate([ref["x_d"][k], ref["pose"][k]])
        noise = rng.standard_normal(7) * np.array([0.05, 0.05, 1.0, 1.0, 0.01, 0.01, 0.01])
        y = truth + noise
        out = ctrl.step(k, y)
        y_dev = y - truth
        if k == 0:
            mats = inner.estimator_matrices(0, (0.0, 0.0))
            assert mats is not None
            _, _, q, h, r, p0 = mats
            x = np.zeros(q.shape[0])
            x[:nx] = y_dev
            p = p0
        else:
            assert u_prev is not None and x is not None and p is not None
            du = u_prev - ref["u_d"][k - 1]
            mats = inner.estimator_matrices(k - 1, (float(du[0]), float(du[1])))
            assert mats is not None
            f, w, q, h, r, _ = mats
            # R(k): the floor plus the declared noise, absolute on the pose and relative to
            # the reference's currents and speeds at k
            var = np.concatenate([floor[[0, 0, 1, 1]], floor[[2, 2, 3]]]) ** 2
            if declared is not None:
                rel = np.array([declared.relative_current] * 2 + [declared.relative_speed] * 2)
                var[:4] += (rel * ref["x_d"][k]) ** 2
                var[4:] += np.array([declared.position] * 2 + [declared.angle]) ** 2
            np.testing.assert_allclose(np.diag(r), var, rtol=1e-12)
            np.testing.assert_array_equal(r, np.diag(np.diag(r)))
            x = f @ x + w[:, 0]
            p = f @ p @ f.T + q
            s = h @ p @ h.T + r
            gain = np.linalg.solve(s, h @ p).T
            x = x + gain @ (y_dev - h @ x)
            p = (np.eye(len(x)) - gain @ h) @ p
        assert out.estimated_state is not None and out.disturbance is not None
        np.testing.assert_allclose(out.estimated_state - truth, x[:nx], atol=1e-9)
        np.testing.assert_allclose(out.disturbance, x[nx:], atol=1e-9)
        # entries far below the largest (~100) lose digits to cancellation in both filters
        scale = float(np.abs(p).max())
        np.testing.assert_allclose(inner.estimator_covariance(), p, rtol=0, atol=1e-8 * scale)
        u_prev = out.u
    assert len(dd.DISTURBANCE_NAMES) == 7


def test_measurement_length_follows_the_setting() -> None:
    cfg = dd.MpcConfig(model="exact", offset_free=True, measured="no_currents")
    ctrl = dd.Controller(dd.RobotParams(), cfg, dd.trajectory.paper_s_curve())
    assert ctrl.measurement_len == 5
    x0 = ctrl.initial_state()
    with pytest.raises(dd.InvalidValueError, match=r"`state` has shape \(7,\), expected \(5,\)"):
        ctrl.step(0, x0)
    out = ctrl.step(0, x0[2:])
    assert out.estimated_state is not None
    np.testing.assert_allclose(out.estimated_state[2:], x0[2:], atol=1e-12)
    with pytest.raises(dd.InvalidValueError, match="measured"):
        dd.MpcConfig(measured="pose")  # type: ignore[arg-type]
    plain = dd.Controller(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.paper_s_curve())
    assert plain.step(0, x0).estimated_state is None


def test_a_load_torque_slows_the_plant_and_offset_free_removes_its_error() -> None:
    p = dd.RobotParams()
    flat, slope = dd.Plant(p, 0.1), dd.Plant(p, 0.1, load_torque=(-0.04, -0.04))
    assert slope.load_torque == (-0.04, -0.04)
    x0 = np.array([0.5, 0.5, 100.0, 100.0, 0.0, 0.0, 0.0])
    a, _ = flat.advance(x0, [0.5, 0.5])
    b, _ = slope.advance(x0, [0.5, 0.5])
    assert b[4] < a[4] and b[2] < a[2]
    traj = dd.trajectory.figure_eight()
    off = dd.simulate(p, dd.MpcConfig(model="exact"), traj, load_torque=(-0.04, -0.04))
    on = dd.simulate(
        p, dd.MpcConfig(model="exact", offset_free=True), traj, load_torque=(-0.04, -0.04)
    )
    assert on.rms_position_error < 0.25 * off.rms_position_error
    assert on.u.min() >= 0.0 and on.u.max() <= 1.0


def test_simulate_declares_its_noise_to_the_controller() -> None:
    noise = dd.MeasurementNoise(
        position=0.01, angle=0.01, relative_speed=0.02, relative_current=0.02, seed=3
    )
    p, s = dd.RobotParams(), dd.trajectory.paper_s_curve()
    undeclared = dd.simulate(p, dd.MpcConfig(offset_free=True), s, noise=noise)
    declared = dd.simulate(p, dd.MpcConfig(offset_free=True, measurement_noise=noise), s, noise=noise)
    other = dd.simulate(
        p, dd.MpcConfig(offset_free=True, measurement_noise=(0.05, 0.01, 0.02, 0.02)), s, noise=noise
    )
    np.testing.assert_array_equal(undeclared.u, declared.u)
    assert np.abs(other.u - declared.u).max() > 1e-6
    assert dd.MpcConfig(measurement_noise=noise).measurement_noise == (0.01, 0.01, 0.02, 0.02)


@pytest.mark.parametrize(
    ("value", "text"),
    [
        ((0.01, -0.1, 0, 0), "`measurement_noise[1]` = -0.1"),
        ((0.01, math.nan, 0, 0), "`measurement_noise[1]` = NaN"),
        ((0.01, 0.0, 0.0), "measurement_noise"),
    ],
)
def test_bad_measurement_noise_is_named(value: tuple[float, ...], text: str) -> None:
    with pytest.raises(dd.InvalidValueError, match=re.escape(text)):
        dd.MpcConfig(measurement_noise=value)


@pytest.mark.parametrize("bad", [1e300, 10.0])
def test_one_outlier_is_rejected_and_the_controller_keeps_tracking(bad: float) -> None:
    p = dd.RobotParams()
    circle = dd.trajectory.circle(radius=1.0, angular_rate=0.5, duration=30.0)
    runs = []
    for fault in (False, True):
        cfg = dd.MpcConfig(offset_free=True)
        ctrl = dd.Controller(p, cfg, circle)
        plant = dd.Plant(p, cfg.T)
        x = ctrl.initial_state()
        errors, outs = [], []
        assert ctrl.n_steps is not None
        for k in range(ctrl.n_steps):
            y = x.copy()
            if fault and k == 50:
                y[4] = bad if bad > 1e100 else y[4] + bad
            out = ctrl.step(k, y)
            r = ctrl.reference_state(k)
            errors.append(float(np.hypot(x[4] - r[4], x[5] - r[5])))
            outs.append(out)
            x, _ = plant.advance(x, out.u)
        runs.append((errors, outs))
    (clean, _), (errors, outs) = runs
    assert outs[50].rejected is not None
    assert outs[50].rejected.tolist() == [False] * 4 + [True, False, False]
    assert all(o.solved for o in outs[50:150])
    assert not any(o.rejected.any() for o in outs[51:])  # type: ignore[union-attr]
    # within 5 s back within 1.1× of the run without the fault
    assert all(e <= 1.1 * c + 1e-4 for e, c in zip(errors[100:], clean[100:], strict=True))


def test_the_innovation_gate_is_a_checked_setting() -> None:
    assert dd.MpcConfig().innovation_gate == 100.0
    assert dd.MpcConfig(innovation_gate=None).innovation_gate is None
    with pytest.raises(dd.InvalidValueError, match="`innovation_gate` = -1"):
        dd.MpcConfig(innovation_gate=-1.0)
