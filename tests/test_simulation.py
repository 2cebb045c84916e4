"""Closed loop on the paper scenario: accuracy, limits, and the users' own loop."""

import math

import numpy as np
import pytest

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()


def test_arrays_follow_the_spec(paper_run: dd.SimulationResult) -> None:
    r = paper_run
    n = len(r)
    assert n == 32  # t = 0, 0.1, ..., 3.1 <= pi
    np.testing.assert_allclose(r.t, 0.1 * np.arange(n), atol=1e-12)
    assert r.state.shape == (n, 7) and r.u.shape == (n, 2) and r.reference.shape == (n, 3)
    assert r.solve_time_us.shape == (n,) and np.all(r.solve_time_us > 0)
    assert r.velocity.shape == (n, 2) and len(r.status) == n
    # Row 0 is the initial state: the robot starts on the reference.
    np.testing.assert_allclose(r.state[0, 4:], r.reference[0], atol=1e-12)
    np.testing.assert_allclose(r.reference[:, :2], [S.eval(t)[:, 0] for t in r.t], atol=1e-12)


def test_paper_scenario_n5(paper_run: dd.SimulationResult) -> None:
    r = paper_run
    err = np.hypot(*(r.state[:, 4:6] - r.reference[:, :2]).T)
    assert r.rms_position_error == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-12)
    assert r.max_position_error == pytest.approx(err.max(), rel=1e-12)
    assert r.rms_position_error <= 0.02
    assert r.max_position_error <= 0.03
    assert np.all((r.u >= 0) & (r.u <= 1))
    assert (r.u_min, r.u_max) == (r.u.min(), r.u.max())
    assert r.fallback_steps == 0 and set(r.status) <= {"solved", "almost_solved"}


def test_paper_scenario_n20(params: dd.RobotParams) -> None:
    r = dd.simulate(params, dd.MpcConfig(N=20), S, t_end=math.pi)
    assert r.rms_position_error <= 0.01
    assert np.all((r.u >= 0) & (r.u <= 1))


def test_current_limit_4a(params: dd.RobotParams, paper_run: dd.SimulationResult) -> None:
    assert np.abs(paper_run.state[:, :2]).max() > 4.3  # the limit binds
    r = dd.simulate(params, dd.MpcConfig(max_current=4.0), S, t_end=math.pi)
    assert np.abs(r.state[:, :2]).max() <= 4.04
    assert r.peak_current == pytest.approx(np.abs(r.state[:, :2]).max())
    assert r.rms_position_error <= 0.06
    assert np.all((r.u >= 0) & (r.u <= 1))


def test_current_limit_between_samples(params: dd.RobotParams) -> None:
    free = dd.simulate(params, dd.MpcConfig(max_current=4.0), S)
    cfg = dd.MpcConfig(max_current=4.0, current_limit_between_samples=True)
    r = dd.simulate(params, cfg, S)
    assert free.peak_current_between_samples > 4.3
    assert r.peak_current_between_samples < free.peak_current_between_samples
    assert r.peak_current_between_samples <= 4.2


def test_exact_model_tracks(params: dd.RobotParams, paper_run: dd.SimulationResult) -> None:
    r = dd.simulate(params, dd.MpcConfig(model="exact"), S)
    assert r.rms_position_error <= 0.02
    assert r.config.model == "exact"


def test_max_du_is_hard(params: dd.RobotParams) -> None:
    r = dd.simulate(params, dd.MpcConfig(max_du=0.03), S)
    assert np.abs(np.diff(r.u, axis=0)).max() <= 0.03 + 1e-9


def test_velocity_is_c_times_state(paper_run: dd.SimulationResult) -> None:
    rg, ll = 0.01, 0.3
    v = rg / ll * (0.15 * paper_run.state[:, 2] + 0.15 * paper_run.state[:, 3])
    w = rg / ll * (paper_run.state[:, 3] - paper_run.state[:, 2])
    np.testing.assert_allclose(paper_run.velocity, np.column_stack([v, w]), rtol=1e-12)
    np.testing.assert_allclose(paper_run.velocity, paper_run.velocity_reference, atol=0.05)


def test_initial_offset_is_recovered(params: dd.RobotParams) -> None:
    r = dd.simulate(params, dd.MpcConfig(N=10), S, initial_offset=(0.1, -0.1, 0.05))
    err = r.position_error
    assert err[0] == pytest.approx(math.hypot(0.1, 0.1))
    assert err[-5:].max() < 0.03


def test_model_mismatch_and_noise_still_track(params: dd.RobotParams) -> None:
    r = dd.simulate(
        params,
        dd.MpcConfig(),
        S,
        plant_params=params.replace(m=2.4, kv=0.6),
        noise=dd.MeasurementNoise(position=0.002, angle=0.002, seed=3),
    )
    assert r.rms_position_error < 0.05
    again = dd.simulate(
        params,
        dd.MpcConfig(),
        S,
        plant_params=params.replace(m=2.4, kv=0.6),
        noise=dd.MeasurementNoise(position=0.002, angle=0.002, seed=3),
    )
    np.testing.assert_array_equal(r.state, again.state)  # seeded


def test_users_loop_reproduces_simulate(
    params: dd.RobotParams, paper_run: dd.SimulationResult
) -> None:
    ctrl = dd.Controller(params, dd.MpcConfig(), S)
    plant = dd.Plant(params, 0.1, substep=1e-4)
    assert ctrl.n_steps == 32
    state = ctrl.initial_state()
    states, inputs = [], []
    for k in range(ctrl.n_steps):
        out = ctrl.step(k, state)
        assert out.u.shape == (2,) and out.status == "solved"
        # The unconstrained (Riccati) optimum needs no interior-point iterations.
        assert (out.iterations == 0) == (out.path == "unconstrained")
        states.append(state)
        inputs.append(out.u)
        state, _ = plant.advance(state, out.u)
    np.testing.assert_allclose(np.array(states), paper_run.state, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.array(inputs), paper_run.u, rtol=1e-12, atol=1e-12)


def test_controller_reference_and_feedforward(
    params: dd.RobotParams, paper_run: dd.SimulationResult
) -> None:
    ctrl = dd.Controller(params, dd.MpcConfig(), S)
    ref = ctrl.reference()
    n = ctrl.n_steps + 5 + 1  # every step plus one horizon
    assert ref["pose"].shape == (n, 3) and ref["x_d"].shape == (n, 4)
    assert ref["u_d"].shape == (n - 1, 2) and ref["velocity"].shape == (n, 2)
    np.testing.assert_array_equal(ref["pose"][:32], paper_run.reference)
    np.testing.assert_array_equal(ctrl.feedforward(3), paper_run.u_reference[3])
    # The reference obeys the discrete model: x(k+1) = Ad x(k) + Bd u(k), C x = [v_r, w_r].
    a, b, c = dd.dynamics_matrices(params)
    ad, bd = dd.discretize(a, b, 0.1)
    np.testing.assert_allclose(
        ref["x_d"][1:], ref["x_d"][:-1] @ ad.T + ref["u_d"] @ bd.T, rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(ref["x_d"] @ c.T, ref["velocity"], rtol=1e-9, atol=1e-9)


def test_repeated_step_gives_the_same_answer(params: dd.RobotParams) -> None:
    ctrl = dd.Controller(params, dd.MpcConfig(), S)
    x0 = ctrl.initial_state()
    a = ctrl.step(0, x0)
    b = ctrl.step(0, x0)
    np.testing.assert_array_equal(a.u, b.u)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.step(0, x0).u, a.u)


def test_to_pandas_matches_arrays(paper_run: dd.SimulationResult) -> None:
    pd = pytest.importorskip("pandas")
    df = paper_run.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(dd.CSV_COLUMNS)
    np.testing.assert_array_equal(df[["iL", "iR", "wL", "wR", "x", "y", "alpha"]], paper_run.state)
    np.testing.assert_array_equal(df[["uL", "uR"]], paper_run.u)
    assert list(df["status"]) == list(paper_run.status)


def test_simulation_releases_the_gil(params: dd.RobotParams) -> None:
    # A Python thread can only run inside the native call if the GIL is released there.
    import threading
    import time

    ticks: list[int] = []
    stop = threading.Event()

    def ticker() -> None:
        while not stop.is_set():
            ticks.append(time.monotonic_ns())
            time.sleep(0.001)

    th = threading.Thread(target=ticker)
    th.start()
    try:
        t0 = time.monotonic_ns()
        cfg = dd.MpcConfig(N=20, fast_path=False)  # every step solves a QP: a long call
        dd.simulate(params, cfg, dd.trajectory.circle(duration=60.0))
        t1 = time.monotonic_ns()
    finally:
        stop.set()
        th.join()
    lo, hi = t0 + (t1 - t0) // 4, t1 - (t1 - t0) // 4
    assert sum(lo < t < hi for t in ticks) >= 3


@pytest.mark.parametrize(
    ("cfg", "paths", "fast_paths"),
    [
        (dd.MpcConfig(fast_path=False), {"active_set"}, {"unconstrained"}),
        (dd.MpcConfig(fast_path=False, solver="clarabel"), {"condensed"}, {"unconstrained"}),
        (dd.MpcConfig(fast_path=False, solver="clarabel", formulation="sparse"), {"sparse"},
         {"unconstrained"}),
        # With the current limit active some steps need the QP even on the fast path.
        (dd.MpcConfig(max_current=4.0, fast_path=False), {"active_set"},
         {"unconstrained", "active_set"}),
        (dd.MpcConfig(max_current=4.0, fast_path=False, solver="clarabel"), {"condensed"},
         {"unconstrained", "condensed"}),
    ],
)  # fmt: skip
def test_solver_paths_agree(
    params: dd.RobotParams, cfg: dd.MpcConfig, paths: set[str], fast_paths: set[str]
) -> None:
    fast = dd.Controller(params, cfg.replace(fast_path=True), S)
    other = dd.Controller(params, cfg, S)
    seen, seen_fast = set(), set()
    state = fast.initial_state()
    plant = dd.Plant(params, 0.1)
    for k in range(fast.n_steps):
        a, b = fast.step(k, state), other.step(k, state)
        seen.add(b.path)
        seen_fast.add(a.path)
        # Both optimise the same QP; the interior point stops at its tolerance.
        np.testing.assert_allclose(a.u, b.u, atol=1e-5)
        state, _ = plant.advance(state, a.u)
    assert seen == paths
    assert seen_fast == fast_paths


def test_result_records_the_solver_path_of_every_step(params: dd.RobotParams) -> None:
    free = dd.simulate(params, dd.MpcConfig(), dd.trajectory.paper_s_curve())
    assert set(free.path) == {"unconstrained"}
    bound = dd.simulate(params, dd.MpcConfig(u_max=0.8), dd.trajectory.paper_s_curve())
    assert len(bound.path) == len(bound.t)
    assert set(bound.path) == {"unconstrained", "active_set"}
    # a fast-path step reports no iterations; an active-set step its additions and removals
    # (none when the warm start, last step's set one stage on, is already optimal)
    for p, it in zip(bound.path, bound.iterations, strict=True):
        assert p != "unconstrained" or it == 0
    assert any(it > 0 for p, it in zip(bound.path, bound.iterations, strict=True))
