"""Long runs and random inputs from Python: memory stays flat, outputs stay finite, bounded and
deterministic, and a rejected call leaves the controller as it was."""

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()
PARAM_NAMES = [
    "R",
    "Rz",
    "L",
    "K",
    "J",
    "kr",
    "U0",
    "r",
    "pG",
    "lL",
    "lR",
    "lT",
    "m",
    "JT",
    "kv",
    "kw",
]


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _states(ctrl: dd.Controller) -> list[np.ndarray]:
    ref = ctrl.reference()
    out = []
    for k in range(ctrl.n_steps):
        x, pose = ref["x_d"][k], ref["pose"][k]
        out.append(
            np.concatenate(
                [x + np.array([0.1, 0.0, 0.0, -1.0]), pose + np.array([0.01, 0.0, -0.01])]
            )
        )
    return out


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="reads Linux's /proc")
def test_100k_steps_keep_resident_memory_flat() -> None:
    # u <= 0.8 binds at the S's bends, so both the fast path and the active set run
    ctrl = dd.Controller(dd.RobotParams(), dd.MpcConfig(u_max=0.8), S)
    states = _states(ctrl)
    n = ctrl.n_steps
    first = [ctrl.step(k, states[k]).u for k in range(n)]
    paths = {ctrl.step(k, states[k]).path for k in range(n)}
    assert paths == {"unconstrained", "active_set"}, paths
    for i in range(5_000):  # warm-up: allocator pools, numpy caches
        if i % n == 0:
            ctrl.reset()
        ctrl.step(i % n, states[i % n])
    before = _rss_bytes()
    for i in range(100_000):
        k = i % n
        if k == 0:
            ctrl.reset()
        out = ctrl.step(k, states[k])
        if i % 997 == 0:
            np.testing.assert_array_equal(out.u, first[k])
    grown = _rss_bytes() - before
    assert grown < 1_000_000, f"resident memory grew by {grown} B over 1e5 steps"


@settings(max_examples=25, deadline=None)
@given(
    scales=st.lists(st.floats(0.7, 1.4), min_size=16, max_size=16),
    n=st.integers(1, 20),
    qy=st.tuples(st.floats(0, 50), st.floats(0, 50), st.floats(0, 50)),
    rdu=st.tuples(st.floats(0.01, 50), st.floats(0.01, 50)),
    bounds=st.tuples(st.floats(0.0, 0.3), st.floats(0.7, 1.0)),
    i_max=st.one_of(st.none(), st.floats(2.0, 8.0)),
    model=st.sampled_from(["paper", "exact"]),
    offsets=st.lists(st.lists(st.floats(-1, 1), min_size=7, max_size=7), min_size=4, max_size=4),
)
def test_random_valid_inputs_give_finite_bounded_deterministic_inputs(
    scales: list[float],
    n: int,
    qy: tuple[float, float, float],
    rdu: tuple[float, float],
    bounds: tuple[float, float],
    i_max: float | None,
    model: str,
    offsets: list[list[float]],
) -> None:
    defaults = dd.RobotParams()
    p = dd.RobotParams(
        **{k: getattr(defaults, k) * f for k, f in zip(PARAM_NAMES, scales, strict=True)}
    )
    cfg = dd.MpcConfig(
        N=n, Qy=qy, Rdu=rdu, u_min=bounds[0], u_max=bounds[1], max_current=i_max, model=model
    )
    try:
        a = dd.Controller(p, cfg, S)
    except dd.InvalidValueError as e:
        # some random robots cannot follow the S exactly; that is an error, never a crash
        assert "zero dynamics" in str(e) or "v_r" in str(e) or "turn rate" in str(e), str(e)
        return
    b = dd.Controller(p, cfg, S)
    ref = a.reference()
    for k, off in enumerate(offsets):
        d = np.array(off)
        state = np.concatenate(
            [ref["x_d"][k] + d[:4] * [1, 1, 10, 10], ref["pose"][k] + 0.3 * d[4:]]
        )
        oa, ob = a.step(k, state), b.step(k, state)
        assert np.all(np.isfinite(oa.u))
        assert np.all((oa.u >= bounds[0]) & (oa.u <= bounds[1])), oa.u
        assert oa.u.tobytes() == ob.u.tobytes()
        assert oa.status == ob.status


def test_a_rejected_step_leaves_the_controller_as_it_was() -> None:
    a = dd.Controller(dd.RobotParams(), dd.MpcConfig(max_du=0.2), S)
    b = dd.Controller(dd.RobotParams(), dd.MpcConfig(max_du=0.2), S)
    states = _states(a)
    for k in range(5):
        np.testing.assert_array_equal(a.step(k, states[k]).u, b.step(k, states[k]).u)
    bad_calls: list[tuple[int, object]] = [
        (5, states[5][:3]),
        (5, np.full(7, np.nan)),
        (5, np.where(np.arange(7) == 1, -np.inf, states[5])),
        (10_000, states[5]),
        (-2, states[5]),
        (5, "not a state"),
        (5, [[0.0] * 7, [0.0] * 3]),
    ]
    for k, state in bad_calls:
        with pytest.raises(dd.InvalidValueError):
            a.step(k, state)  # type: ignore[arg-type]
    # the next valid step gives what the untouched controller gives
    np.testing.assert_array_equal(a.step(5, states[5]).u, b.step(5, states[5]).u)


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (
            lambda: dd.trajectory.from_waypoints([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], [0.0, 0.0, 0.0]),
            "`t[2]`",
        ),
        (lambda: dd.trajectory.from_waypoints([0.0], [0.0], [0.0]), "at least 2 waypoints"),
        (
            lambda: dd.trajectory.from_waypoints(
                [0.0, 1.0, 2.0], [0.0, np.nan, 2.0], [0.0, 0.0, 0.0]
            ),
            "`x[1]`",
        ),
        (lambda: dd.trajectory.circle(radius=-1.0), "`radius` = -1"),
        (lambda: dd.trajectory.circle(angular_rate=0.0), "`angular_rate` = 0"),
    ],
)
def test_bad_trajectories_are_named(make, text: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(dd.InvalidValueError) as e:
        make()
    assert text in str(e.value)


def test_a_trajectory_that_stops_is_rejected_when_used() -> None:
    still = dd.trajectory.from_waypoints([0.0, 1.0, 2.0, 3.0], [1.0] * 4, [2.0] * 4)
    with pytest.raises(dd.InvalidValueError, match=r"v_r.*stops"):
        dd.Controller(dd.RobotParams(), dd.MpcConfig(), still)


def test_no_panic_reaches_python_on_extreme_states() -> None:
    ctrl = dd.Controller(dd.RobotParams(), dd.MpcConfig(max_current=4.0), S)
    for k, state in enumerate(
        [np.full(7, 1e300), np.full(7, -1e300), np.zeros(7), np.array([1e9, -1e9, 0, 0, 0, 0, 1e6])]
    ):
        out = ctrl.step(k, state)
        assert np.all(np.isfinite(out.u)) and np.all((out.u >= 0) & (out.u <= 1)), (state, out)


@pytest.mark.parametrize(
    ("cfg", "status"),
    [
        (
            dd.MpcConfig(max_iterations=1, fast_path=False, solver="clarabel"),
            "fallback:max_iterations",
        ),
        (
            dd.MpcConfig(time_limit=1e-12, N=20, fast_path=False, solver="clarabel"),
            "fallback:max_time",
        ),
        # the active set honours both limits as given (a bound binds at k = 0)
        (
            dd.MpcConfig(max_iterations=1, u_max=0.3, fast_path=False, solver="active_set"),
            "fallback:max_iterations",
        ),
        (
            dd.MpcConfig(time_limit=1e-12, u_max=0.3, fast_path=False, solver="active_set"),
            "fallback:max_time",
        ),
        (dd.MpcConfig(u_min=0.9, u_max=0.9, max_du=0.01), "fallback:infeasible"),
        (
            dd.MpcConfig(
                Qy=(1, 1, 1),
                Rdu=(1e-300, 1e-300),
                soft_constraint_weight=1e300,
                max_current=4.0,
                fast_path=False,
                solver="clarabel",
            ),
            "fallback:numerical_error",
        ),
    ],
)
def test_solver_trouble_gives_a_bounded_fallback(cfg: dd.MpcConfig, status: str) -> None:
    ctrl = dd.Controller(dd.RobotParams(), cfg, S)
    out = ctrl.step(0, ctrl.initial_state())
    assert out.status == status
    ff = np.clip(ctrl.feedforward(0), cfg.u_min, cfg.u_max)
    np.testing.assert_array_equal(out.u, ff)
