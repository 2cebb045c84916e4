"""The rolling reference from Python: paths without end, replacing the path mid-run, and
streamed waypoints."""

import math

import numpy as np
import pytest

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()


def test_switching_paths_mid_run_respects_the_rate_limit() -> None:
    p = dd.RobotParams()
    cfg = dd.MpcConfig(max_du=0.08)
    ctrl = dd.Controller(p, cfg, S)
    plant = dd.Plant(p, cfg.T, 1e-4)
    state = ctrl.initial_state()
    # the same S, 0.3 m to the left, from step 10 on
    new = dd.trajectory.waypoints(
        np.linspace(-1.0, 5.0, 61),
        np.sin(2 * np.linspace(-1.0, 5.0, 61)),
        5 * np.sin(np.linspace(-1.0, 5.0, 61) + math.pi / 2) + 0.3,
    )
    prev = None
    steps = ctrl.n_steps
    assert steps is not None
    for k in range(steps):
        if k == 10:
            ctrl.set_trajectory(new, k_start=k)
            assert ctrl.trajectory is new
            ref = ctrl.reference_state(k)
            assert ref[5] == pytest.approx(new.reference_point(k * cfg.T).y, abs=1e-12)
        out = ctrl.step(k, state)
        assert out.solved, (k, out.status)
        if prev is not None:
            assert np.all(np.abs(out.u - prev) <= 0.08 + 1e-9), k
        prev = out.u
        state, _ = plant.advance(state, out.u)


def test_bad_replacements_are_errors_that_leave_the_old_path() -> None:
    p, cfg = dd.RobotParams(), dd.MpcConfig()
    a, b = dd.Controller(p, cfg, S), dd.Controller(p, cfg, S)
    for k in range(5):
        s = a.reference_state(k)
        np.testing.assert_array_equal(a.step(k, s).u, b.step(k, s).u)
    with pytest.raises(dd.InvalidValueError, match="trajectory"):
        b.set_trajectory("circle", k_start=5)  # type: ignore[arg-type]
    with pytest.raises(dd.InvalidValueError, match=r"`k_start` = 4.*back in time"):
        b.set_trajectory(S, k_start=4)
    with pytest.raises(dd.InvalidValueError, match=r"`k_start` = 99.*after the trajectory's end"):
        b.set_trajectory(S, k_start=99)
    still = dd.trajectory.waypoints([0.0, 10.0], [1.0, 1.0], [2.0, 2.0])
    with pytest.raises(dd.InvalidValueError, match=r"v_r.*stops"):
        b.set_trajectory(still, k_start=5)
    with pytest.raises(dd.InvalidValueError, match="`k_start`"):
        b.set_trajectory(S, k_start=-1)
    assert b.trajectory is S
    for k in range(5, a.n_steps or 0):
        s = a.reference_state(k)
        np.testing.assert_array_equal(a.step(k, s).u, b.step(k, s).u)


def test_periodic_paths_run_for_ever_and_any_step_works() -> None:
    assert dd.trajectory.circle().duration == pytest.approx(2 * math.pi / 1.5)
    for traj in (
        dd.trajectory.circle(duration=math.inf),
        dd.trajectory.figure_eight(duration=math.inf),
        dd.trajectory.lemniscate(duration=math.inf),
    ):
        assert traj.duration == math.inf
        cfg = dd.MpcConfig(T=0.01, N=10)
        ctrl = dd.Controller(dd.RobotParams(), cfg, traj)
        assert ctrl.n_steps is None
        k = 10**8
        ref = ctrl.reference(k, k + 3)
        assert ref["pose"].shape == (3, 3) and ref["u_d"].shape == (2, 2)
        direct = traj.reference_point(k * 0.01)
        assert ref["pose"][0, 0] == pytest.approx(direct.x, abs=1e-9)
        assert ref["pose"][0, 1] == pytest.approx(direct.y, abs=1e-9)
        assert ref["velocity"][0, 0] == pytest.approx(direct.v, abs=1e-9)
        out = ctrl.step(k, ctrl.reference_state(k))
        assert out.solved
        np.testing.assert_allclose(out.u, ref["u_d"][0], atol=1e-6)
        with pytest.raises(dd.InvalidValueError, match="stop"):
            ctrl.reference()
    for bad in (math.nan, -1.0, -math.inf):
        with pytest.raises(dd.InvalidValueError, match="duration"):
            dd.trajectory.circle(duration=bad)


def test_waypoints_append_only_changes_the_end() -> None:
    w = dd.trajectory.waypoints([0.0, 1.0, 2.0], [0.0, 0.5, 1.0], [0.0, 0.2, 0.0])
    before = w.eval(0.5)
    w.append(3.0, 1.5, -0.2)
    np.testing.assert_array_equal(w.eval(0.5), before)
    assert w.duration == 3.0
    assert w.eval(3.0)[0, 0] == pytest.approx(1.5, abs=1e-12)
    with pytest.raises(dd.InvalidValueError, match=r"`t\[4\]` = 2.5.*later"):
        w.append(2.5, 0.0, 0.0)
    assert w.duration == 3.0
    with pytest.raises(dd.InvalidValueError, match="append"):
        dd.trajectory.circle().append(1.0, 0.0, 0.0)
