"""benches/real_loop.py and benches/replay_step.py, the real-loop benchmark and its callgrind
replay: every ddmpc_rs row steps with the inputs of the plain closed loop bit for bit whatever
runs between the steps (so the figures compare the same steps), and the scipy plant step
between them is a plant step."""

import importlib.util
import subprocess
import sys
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest

import ddmpc_rs as dd

BENCHES = Path(__file__).resolve().parent.parent / "benches"


@pytest.fixture(scope="module")
def real_loop():
    sys.path.insert(0, str(BENCHES))
    try:
        spec = importlib.util.spec_from_file_location("real_loop", BENCHES / "real_loop.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(BENCHES))


@pytest.mark.parametrize("max_current", [None, 4.0], ids=["free", "4A"])
@pytest.mark.parametrize("kind", ["step", "step_into", "_core.step", "prepare"])
def test_every_row_steps_as_the_closed_loop_with_work_between_steps(
    real_loop, params: dd.RobotParams, kind: str, max_current: float | None
) -> None:
    traj = dd.trajectory.paper_s_curve()
    cfg = dd.MpcConfig(N=5, max_current=max_current)
    xs, us = real_loop.closed_loop_states(params, cfg, traj)
    row = real_loop.DdmpcRow(dd.Controller(params, cfg, traj), kind, len(xs))
    args = Namespace(buffer_kb=16, period_ms=0.01)
    between = real_loop.Between("expm", params, cfg.T, args)
    for _ in range(2):  # a second pass from the reset, as the timed passes run
        row.before_pass()
        between.start_pass()
        got = np.empty_like(us)
        u = np.zeros(2)
        for k, x in enumerate(xs):
            if k > 0:
                between(k, xs[k - 1], u)
            u = row.step(k, x)
            got[k] = u
            row.after(k)
            assert row.rust_us is not None and row.rust_us > 0.0
        assert np.array_equal(got, us)


def test_the_scipy_plant_step_follows_the_plant(real_loop, params: dd.RobotParams) -> None:
    cfg = dd.MpcConfig(N=5)
    xs, us = real_loop.closed_loop_states(params, cfg, dd.trajectory.paper_s_curve())
    plant, scipy_plant = dd.Plant(params, cfg.T), real_loop.ScipyPlant(params, cfg.T)
    for x, u in zip(xs[:-1], us[:-1], strict=True):
        want, _ = plant.advance(x, u)
        got = scipy_plant.advance(x, u)
        # the motor model's ZOH is exact in both; the pose here is one step at the speeds
        # the sample ends with (within 2 cm and 13 mrad of the plant's on this loop)
        assert np.allclose(got[:4], want[:4], rtol=1e-9, atol=1e-9)
        assert np.allclose(got[4:], want[4:], rtol=0.0, atol=2.5e-2)


def replay(*flags: str) -> str:
    out = subprocess.run(
        [sys.executable, str(BENCHES / "replay_step.py"), "5", "2", *flags],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return out.strip().splitlines()[-1]


@pytest.mark.parametrize("max_current", ["0", "4"], ids=["free", "4A"])
def test_the_replay_steps_the_same_inputs_by_step_into_and_with_the_scipy_step(
    max_current: str,
) -> None:
    plain = replay("--max-current", max_current)
    assert plain.startswith("32 steps per pass, sum of u_L ")
    assert replay("--max-current", max_current, "--into", "--expm") == plain
    assert replay("--max-current", max_current, "--expm") == plain
