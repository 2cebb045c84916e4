"""`Controller.step_into`, the step that writes its input into the caller's arrays: the inputs
of `step` bit for bit over a closed loop, and arrays it cannot write refused by name before
the step, the controller and the arrays left as they were."""

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs import _core

S = dd.trajectory.paper_s_curve()


@pytest.mark.parametrize(
    "cfg",
    [
        dd.MpcConfig(),
        dd.MpcConfig(N=20, max_current=4.0),
        dd.MpcConfig(N=5, max_current=4.0, current_limit_between_samples=True),
        dd.MpcConfig(N=5, offset_free=True),
    ],
    ids=["paper", "4 A N=20", "between N=5", "offset_free"],
)
def test_step_into_gives_the_inputs_of_step_over_a_closed_loop(
    params: dd.RobotParams, cfg: dd.MpcConfig
) -> None:
    by_step = dd.Controller(params, cfg, S)
    by_into = dd.Controller(params, cfg, S)
    native = _core.Controller(params.native, cfg.native, S)
    plant = dd.Plant(params, cfg.T)
    x = by_step.initial_state()
    u = np.full(2, np.nan)
    u_native = np.full(2, np.nan)
    stats = np.full(3, np.nan)
    paths = []
    for k in range(by_step.n_steps or 0):
        out = by_step.step(k, x)
        status = by_into.step_into(k, x, u, stats)
        native_status = native.step_into(k, x, u_native)
        assert np.array_equal(u, out.u), k
        assert np.array_equal(u_native, out.u), k
        assert status is out.status, k  # the StepStatus member itself
        assert isinstance(status, dd.StepStatus)
        assert native_status == out.status and type(native_status) is str, k
        assert stats[2] == out.iterations, k
        assert stats[1] >= stats[0] >= 0.0, (k, stats)
        paths.append(out.path)
        x, _ = plant.advance(x, u)
    if cfg.max_current is not None:
        # the limit binds: the QP path gave some of the inputs
        assert sum(p != "unconstrained" for p in paths) >= 4


def _bad_outputs() -> list[tuple[str, object, str]]:
    """(id, u_out, text the message holds)."""
    ro = np.zeros(2)
    ro.setflags(write=False)
    return [
        ("shape (3,)", np.zeros(3), "shape"),
        ("shape (2, 1)", np.zeros((2, 1)), "shape"),
        ("shape (1, 2)", np.zeros((1, 2)), "shape"),
        ("float32", np.zeros(2, dtype=np.float32), "float32"),
        ("int64", np.zeros(2, dtype=np.int64), "int64"),
        ("list", [0.0, 0.0], "list"),
        ("None", None, "NoneType"),
        ("strided", np.zeros(4)[::2], "strided"),
        ("read-only", ro, "read-only"),
    ]


@pytest.mark.parametrize(("name", "bad", "text"), _bad_outputs(), ids=lambda v: str(v)[:12])
def test_step_into_refuses_an_array_it_cannot_write_and_leaves_the_controller(
    params: dd.RobotParams, name: str, bad: object, text: str
) -> None:
    cfg = dd.MpcConfig(N=5, max_current=4.0)
    run = dd.simulate(params, cfg, S, t_end=0.5)
    xs = run.state
    ctrl, plain = dd.Controller(params, cfg, S), dd.Controller(params, cfg, S)
    u = np.empty(2)
    for k in range(2):
        ctrl.step_into(k, xs[k], u)
        plain.step(k, xs[k])
    with pytest.raises(dd.InvalidValueError) as e:
        ctrl.step_into(2, xs[2], bad)  # type: ignore[arg-type]
    msg = str(e.value)
    assert "`u_out`" in msg and text in msg, (name, msg)
    if isinstance(bad, np.ndarray) and bad.dtype == np.float64:
        assert not bad.any(), "the refused array was written"
    # had the refused call stepped k = 2, step 3 would start from its memory; `plain` skips 2
    ctrl.step_into(3, xs[3], u)
    assert np.array_equal(u, plain.step(3, xs[3]).u)


def test_step_into_refuses_bad_stats_and_a_shared_buffer_before_writing_u(
    params: dd.RobotParams,
) -> None:
    cfg = dd.MpcConfig(N=5)
    ctrl = dd.Controller(params, cfg, S)
    x0 = ctrl.initial_state()
    u = np.full(2, np.nan)
    for bad, text in [
        (np.zeros(2), "shape"),
        (np.zeros(3, dtype=np.float32), "float32"),
        (np.zeros(6)[::2], "strided"),
    ]:
        with pytest.raises(dd.InvalidValueError, match="`stats_out`") as e:
            ctrl.step_into(0, x0, u, bad)
        assert text in str(e.value)
        assert np.isnan(u).all(), "u_out was written by a refused call"
    buf = np.zeros(4)
    with pytest.raises(dd.InvalidValueError, match=r"`stats_out`.*shares memory"):
        ctrl.step_into(0, x0, buf[:2], buf[1:])
    assert not buf.any()
    # the state and k are checked as in `step`, by name
    with pytest.raises(dd.InvalidValueError, match="`state`"):
        ctrl.step_into(0, x0[:5], u)
    with pytest.raises(dd.InvalidValueError, match=r"`state\[6\]`"):
        ctrl.step_into(0, np.r_[x0[:6], np.nan], u)
    with pytest.raises(dd.InvalidValueError, match="`k`"):
        ctrl.step_into(99, x0, u)
    assert np.isnan(u).all()
    # keywords as the wrapper documents them; and it steps as a fresh controller does
    assert ctrl.step_into(k=0, state=x0, u_out=u) == "solved"
    assert np.array_equal(u, dd.Controller(params, cfg, S).step(0, x0).u)
