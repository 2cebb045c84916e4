"""`Controller.prepare` (the preparation phase of a real-time loop) and `reset`, which prepares
the first step: the inputs are those of a loop that never prepares, and bad input is refused
with the field named, the controller left as it was."""

import math

import numpy as np
import pytest

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()


@pytest.mark.parametrize(
    "cfg",
    [
        dd.MpcConfig(N=20, max_current=4.0, solver="active_set"),
        dd.MpcConfig(N=5, max_current=4.0, current_limit_between_samples=True),
        dd.MpcConfig(N=8, max_current=4.0, solver="clarabel"),
    ],
    ids=["active_set N=20", "between N=5", "clarabel N=8"],
)
def test_a_prepared_loop_gives_the_inputs_of_a_plain_one(
    params: dd.RobotParams, cfg: dd.MpcConfig
) -> None:
    run = dd.simulate(params, cfg, S, t_end=math.pi)
    xs = run.state[:-1]
    plain, prepared = dd.Controller(params, cfg, S), dd.Controller(params, cfg, S)
    paths = []
    for _ in range(2):
        plain.reset()
        prepared.reset()
        for k, x in enumerate(xs):
            a, b = plain.step(k, x), prepared.step(k, x)
            assert np.array_equal(a.u, b.u), k
            assert (a.status, a.iterations, a.path) == (b.status, b.iterations, b.path), k
            paths.append(a.path)
            if k + 1 < len(xs):
                prepared.prepare(k + 1)
    # the 4 A limit binds: the prepared data went through the QP path too
    assert sum(p != "unconstrained" for p in paths) >= 4


def test_prepare_refuses_bad_steps_and_leaves_the_controller_as_it_was(
    params: dd.RobotParams,
) -> None:
    cfg = dd.MpcConfig(N=10, max_current=4.0)
    ctrl, plain = dd.Controller(params, cfg, S), dd.Controller(params, cfg, S)
    x0 = ctrl.initial_state()
    first = ctrl.step(0, x0)
    plain.step(0, x0)
    for k, text in [(-1, "`k` = -1"), (32, "`k` = 32"), (10**30, "`k`"), (1.5, "`k` = 1.5")]:
        with pytest.raises(dd.InvalidValueError) as e:
            ctrl.prepare(k)  # type: ignore[arg-type]
        assert text in str(e.value), (text, str(e.value))
    with pytest.raises(dd.InvalidValueError, match="`k`"):
        ctrl.prepare(True)  # type: ignore[arg-type]
    assert first.status == "solved"
    # the next step is the plain controller's
    x1 = ctrl.reference_state(1)
    assert np.array_equal(ctrl.step(1, x1).u, plain.step(1, x1).u)
