"""What users meet first: the status enum, threads, hints in errors, the fine-grid current."""

import threading

import numpy as np
import pytest
import scipy.linalg

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()


def test_step_status_is_an_enum_equal_to_its_string(params: dd.RobotParams) -> None:
    out = dd.Controller(params, dd.MpcConfig(), S).step(
        0, dd.Controller(params, dd.MpcConfig(), S).initial_state()
    )
    assert isinstance(out.status, dd.StepStatus)
    assert out.status == "solved" and out.status is dd.StepStatus.SOLVED and out.solved
    assert dd.StepStatus("fallback:max_time") is dd.StepStatus.FALLBACK_MAX_TIME
    assert not dd.StepStatus.FALLBACK_MAX_TIME.solved and dd.StepStatus.ALMOST_SOLVED.solved
    assert f"{dd.StepStatus.FALLBACK_INFEASIBLE}" == "fallback:infeasible"


def test_simulation_statuses_are_enum_members(paper_run: dd.SimulationResult) -> None:
    assert all(isinstance(s, dd.StepStatus) for s in paper_run.status)
    assert set(paper_run.status) <= {"solved", "almost_solved"}


def test_the_native_controller_serialises_threads_itself(params: dd.RobotParams) -> None:
    # The native controller releases the GIL while it steps and takes turns by its own lock:
    # threads mixing steps with the other calls (each of which takes that lock, repr too)
    # neither fail nor wait for ever, and every step gives the single-thread answer.
    from ddmpc_rs import _core

    cfg = dd.MpcConfig(N=40, fast_path=False)
    inner = _core.Controller(params.native, cfg.native, S)
    x0 = dd.Controller(params, cfg, S).initial_state()
    want = _core.Controller(params.native, cfg.native, S).step(3, x0).u
    errors: list[BaseException] = []
    outs: list[np.ndarray] = []

    def hammer(j: int) -> None:
        try:
            for i in range(100):
                outs.append(inner.step(3, x0).u)
                if (i + j) % 4 == 0:
                    inner.reset()
                    assert inner.n_steps == 32 and "Controller(" in repr(inner)
                    assert inner.reference(0, 2)["pose"].shape == (2, 3)
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=hammer, args=(j,)) for j in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=120)
    assert not any(th.is_alive() for th in threads), "a thread never finished"
    assert not errors, errors
    assert len(outs) == 300
    for u in outs:
        np.testing.assert_array_equal(u, want)


def test_three_threads_share_one_controller(params: dd.RobotParams) -> None:
    # Each thread steps its own sample k (0, 5, 10: never consecutive, so no step carries
    # another's memory) from its own state, many times over: every output must be what a
    # controller used by one thread gives for that (k, state), and no call may fail.
    cfg = dd.MpcConfig(N=40, fast_path=False)
    shared = dd.Controller(params, cfg, S)
    ref = shared.reference()
    jobs = []
    for j, k in enumerate((0, 5, 10)):
        x = np.concatenate([ref["x_d"][k], ref["pose"][k]])
        x[4] += 0.01 * (j + 1)
        jobs.append((k, x))
    alone = dd.Controller(params, cfg, S)
    expected = [alone.step(k, x).u for k, x in jobs]
    assert len({tuple(u) for u in expected}) == 3
    got: list[list[np.ndarray]] = [[], [], []]
    errors: list[BaseException] = []

    def work(j: int) -> None:
        k, x = jobs[j]
        try:
            for _ in range(60):
                got[j].append(shared.step(k, x).u)
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=work, args=(j,)) for j in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    for j in range(3):
        assert len(got[j]) == 60
        for u in got[j]:
            np.testing.assert_array_equal(u, expected[j])


def test_negative_step_index_gives_the_real_range(params: dd.RobotParams) -> None:
    ctrl = dd.Controller(params, dd.MpcConfig(), S)
    with pytest.raises(dd.InvalidValueError, match=r"`k` = -1: must be a step in 0\.\.32"):
        ctrl.step(-1, ctrl.initial_state())


@pytest.mark.parametrize(
    ("bad", "hint"),
    [
        ([[0.0, 0.0], [1.0, 1.0]], "from_waypoints"),
        (np.zeros((3, 2)), "from_waypoints"),
        (lambda t: (t, t), "from_waypoints"),
        ("paper", "paper_s_curve()"),
    ],
)
def test_a_wrong_trajectory_gets_a_hint(params: dd.RobotParams, bad: object, hint: str) -> None:
    for make in (dd.Controller, dd.simulate):
        with pytest.raises(dd.InvalidValueError) as e:
            make(params, dd.MpcConfig(), bad)  # type: ignore[arg-type]
        assert "`trajectory`" in str(e.value) and hint in str(e.value)


def test_currents_between_samples_against_scipy(params: dd.RobotParams) -> None:
    # An independent propagation: scipy's expm of the continuous model, sample by sample.
    cfg = dd.MpcConfig(max_current=4.0)
    res = dd.simulate(params, cfg, S)
    t, i = res.currents_between_samples(substep=1e-3)
    a, b, _ = dd.dynamics_matrices(params)
    per = 100
    assert t.shape == (1 + (len(res) - 1) * per,) and i.shape == (t.size, 2)
    for k in (0, 7, len(res) - 2):
        for j in (1, 5, per):
            tau = j * cfg.T / per
            x = scipy.linalg.expm(a * tau) @ res.state[k, :4]
            x += np.linalg.solve(a, (scipy.linalg.expm(a * tau) - np.eye(4)) @ b) @ res.u[k]
            row = 1 + k * per + (j - 1)
            assert t[row] == pytest.approx(res.t[k] + tau, abs=1e-12)
            np.testing.assert_allclose(i[row], x[:2], rtol=1e-9, atol=1e-9)
    # Each sample's end is the next logged state.
    np.testing.assert_allclose(i[per::per], res.state[1:, :2], rtol=1e-8, atol=1e-8)
    # On the plant's own reading grid the peak is the one the simulation reports, and the
    # samples alone miss it (the current peaks right after each voltage change).
    _, fine = res.currents_between_samples()
    assert np.abs(fine).max() == pytest.approx(res.peak_current_between_samples, rel=1e-9)
    assert res.peak_current_between_samples > res.peak_current + 0.3


def test_currents_between_samples_rejects_a_bad_grid(paper_run: dd.SimulationResult) -> None:
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(dd.InvalidValueError, match="`substep`"):
            paper_run.currents_between_samples(substep=bad)


def test_currents_between_samples_include_the_load_torque(params: dd.RobotParams) -> None:
    # The plant integrates the load torque itself; the rebuilt fine-grid current must find
    # the same peak on the plant's own read-out instants.
    res = dd.simulate(params, dd.MpcConfig(), S, load_torque=(-0.04, -0.04))
    _, i = res.currents_between_samples()
    assert np.abs(i).max() == pytest.approx(res.peak_current_between_samples, rel=1e-9)
    free = dd.simulate(params, dd.MpcConfig(), S)
    assert abs(res.peak_current_between_samples - free.peak_current_between_samples) > 0.05


def test_step_output_is_the_dataclass_with_the_native_steps_values(params: dd.RobotParams) -> None:
    # Controller.step has the binding write its StepOutput; every field must be what the
    # native step reports for the same (k, state), whatever form the state comes in.
    import dataclasses

    from ddmpc_rs import _core

    cfg = dd.MpcConfig(max_current=4.0, offset_free=True)
    ctrl = dd.Controller(params, cfg, S)
    ref = _core.Controller(params.native, cfg.native, S)
    x = ctrl.initial_state()
    plant = dd.Plant(params, cfg.T)
    wide = np.zeros((7, 2))
    forms = [
        lambda v: v,
        list,
        lambda v: v.astype(np.float32).astype(np.float64),
        lambda v: (wide.__setitem__((slice(None), 0), v), wide[:, 0])[1],  # strided
    ]
    for k in range(12):
        form = forms[k % len(forms)]
        state = form(x)
        if k % len(forms) == 3:
            assert not state.flags["C_CONTIGUOUS"]
        out, want = ctrl.step(k, state), ref.step(k, np.asarray(state, dtype=np.float64))
        assert type(out) is dd.StepOutput
        assert out.status is dd.StepStatus(want.status) and out.solved == want.solved
        np.testing.assert_array_equal(out.u, want.u)
        np.testing.assert_array_equal(out.estimated_state, want.estimated_state)
        np.testing.assert_array_equal(out.disturbance, want.disturbance)
        assert (out.path, out.iterations, out.error) == (want.path, want.iterations, want.error)
        assert out.step_time_us > 0 and out.solve_time_us >= 0
        assert {f.name for f in dataclasses.fields(out)} == set(vars(out))
        with pytest.raises(dataclasses.FrozenInstanceError):
            out.u = out.u  # type: ignore[misc]
        x, _ = plant.advance(x, out.u)
    assert dataclasses.replace(out, path="x").path == "x"
    # float32 and integer arrays are converted, not refused
    assert ctrl.step(0, x.astype(np.float32)).solved
    with pytest.raises(dd.InvalidValueError, match="`state` has shape"):
        ctrl.step(0, x[:5])


def test_the_native_output_type_is_checked(params: dd.RobotParams) -> None:
    from ddmpc_rs import _core

    inner = _core.Controller(params.native, dd.MpcConfig().native, S)
    x0 = dd.Controller(params, dd.MpcConfig(), S).initial_state()
    with pytest.raises(RuntimeError, match="set_output_type"):
        inner.step_output(0, x0)
    with pytest.raises(dd.InvalidValueError, match="`statuses` = 1"):
        inner.set_output_type(dd.StepOutput, [dd.StepStatus.SOLVED])
    inner.set_output_type(dd.StepOutput, list(dd.StepStatus))
    # anything array-like goes through numpy.asarray, as `Controller.step` documents
    with pytest.raises(dd.InvalidValueError, match=r"`state` has shape \(1,\), expected \(7,\)"):
        inner.step_output(0, [1.0])
    with pytest.raises(dd.InvalidValueError, match=r"`state` = 'abc': expected an array of num"):
        inner.step_output(0, "abc")
    with pytest.raises(dd.InvalidValueError, match=r"`state` = \[\[0.0\], \[0.0, 1.0\]\]: exp"):
        inner.step_output(0, [[0.0], [0.0, 1.0]])
    with pytest.raises(dd.InvalidValueError, match=r"`k` = -1: must be a step in 0\.\.32"):
        inner.step_output(-1, x0)
    with pytest.raises(dd.InvalidValueError, match=r"`k` = True: expected an integer, not a bool"):
        inner.step_output(True, x0)
    as_list = inner.step_output(np.int64(0), x0.tolist())
    as_f32 = inner.step_output(0, x0.astype(np.float32))
    as_f64 = inner.step_output(0, x0)
    assert as_list.solved and as_f32.solved
    np.testing.assert_array_equal(as_list.u, as_f64.u)


def test_controller_step_is_the_native_method(params: dd.RobotParams) -> None:
    """Each controller's `step` is the binding's method (no Python frame in a step), and the
    class's documented method gives the same outputs."""
    ctrl = dd.Controller(params, dd.MpcConfig(max_current=4.0), S)
    other = dd.Controller(params, dd.MpcConfig(max_current=4.0), S)
    assert ctrl.step.__self__ is ctrl._inner  # type: ignore[attr-defined]
    x = ctrl.initial_state()
    plant = dd.Plant(params, 0.1)
    for k in range(12):
        a = ctrl.step(k, x)
        b = dd.Controller.step(other, k, x)
        assert isinstance(a, dd.StepOutput) and isinstance(b, dd.StepOutput)
        np.testing.assert_array_equal(a.u, b.u)
        assert (a.status, a.path, a.iterations) == (b.status, b.path, b.iterations)
        x, _ = plant.advance(x, a.u)
