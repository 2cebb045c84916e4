"""The current-limited QP rebuilt in numpy (benches/compare.py: the currents as prediction
states, the intra-sample response from scipy's matrix exponential, soft rows with their
slacks) and solved by DAQP reaches ddmpc_rs's input on the steps where a row binds: an
independent check of the Rust constraint rows, soft penalty and active-set solve."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import ddmpc_rs as dd

daqp = pytest.importorskip("daqp")

COMPARE = Path(__file__).resolve().parent.parent / "benches" / "compare.py"


@pytest.fixture(scope="module")
def compare():
    spec = importlib.util.spec_from_file_location("compare", COMPARE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def solve_loop(compare, qp, xs, us, rows):
    """DAQP's input at every step on ddmpc_rs's plant states, the memory following
    ddmpc_rs's inputs, and the largest slack; `rows` selects the QP rows kept (all, or the
    input bounds only)."""
    qp.reset()
    got = []
    slack = 0.0
    for k, x in enumerate(xs):
        p, q, a, b = qp.build(k, x)
        keep = rows(a.shape[0])
        sol, _, flag, _ = daqp.solve(
            p, q, a[keep], b[keep], np.full(len(b[keep]), -1e30), np.zeros(len(b[keep]), np.int32)
        )
        assert flag >= 1, f"daqp exit flag {flag} at k = {k}"
        got.append(qp.apply(np.asarray(sol)[:2]))
        slack = max(slack, float(np.max(sol[compare.NU * qp.n :], initial=0.0)))
        qp.follow(us[k])
    return np.array(got), slack


# The 4 A limit can be met (every slack 0 at the optimum); 1 A with a weight of 1 cannot,
# so the slacks and their penalty shape the optimum.
@pytest.mark.parametrize(
    ("between", "n", "i_max", "weight"),
    [(False, 5, 4.0, 1e4), (True, 5, 4.0, 1e4), (False, 10, 4.0, 1e4), (True, 5, 1.0, 1.0)],
)
def test_numpy_qp_with_current_rows_matches_ddmpc(
    compare, params, between, n, i_max, weight
) -> None:
    traj = dd.trajectory.paper_s_curve()
    cfg = dd.MpcConfig(
        N=n,
        max_current=i_max,
        current_limit_between_samples=between,
        soft_constraint_weight=weight,
    )
    xs, us = compare.closed_loop_states(params, cfg, traj)
    qp = compare.PaperQp(dd.Controller(params, cfg, traj), cfg, params)
    bind = compare.binding_steps(qp, xs, us)
    assert bind.sum() >= 5, bind

    got, slack = solve_loop(compare, qp, xs, us, lambda m: slice(None))
    err = np.abs(got - us).max(axis=1)
    assert err[bind].max() < 1e-6, (np.flatnonzero(bind), err[bind])
    assert err.max() < 1e-6
    assert (slack > 0.1) == (i_max < 2.0), slack

    # The current rows decide those steps: without them the optimum moves.
    n_in = 2 * compare.NU * n
    inputs_only, _ = solve_loop(compare, qp, xs, us, lambda m: slice(0, n_in))
    assert np.abs(inputs_only - us)[bind].max() > 1e-3


def test_intra_sample_response_is_the_integral_of_the_exponential(compare, params) -> None:
    a, b, _ = dd.dynamics_matrices(params)
    taus = compare.intra_sample_instants(a, 0.1, 4)
    assert 0.0 < taus[0] < taus[-1] < 0.1
    # Γ(τ) from the exponential's block against a fine trapezoid sum of e^{As} B
    e, g = compare.intra_sample_response(a, b, taus[1:2])
    s = np.linspace(0.0, taus[1], 4001)
    vals = np.array([expm(a * si) @ b for si in s])
    assert np.allclose(e[0], expm(a * taus[1])[:2])
    assert np.allclose(g[0], np.trapezoid(vals, s, axis=0)[:2], rtol=1e-6, atol=1e-9)


def test_blocked_timing_keeps_each_peers_steps_and_rust_times_aligned(compare, params) -> None:
    # Passes in rounds over the peers: every timed call of the ddmpc_rs peer pairs with its
    # own Rust step time (inside the call, so shorter), none from a warm-up pass, and the
    # numpy peer's memory still follows the loop (its inputs match after the timing).
    traj = dd.trajectory.paper_s_curve()
    cfg = dd.MpcConfig(N=5, max_current=4.0)
    xs, us = compare.closed_loop_states(params, cfg, traj)
    ours = compare.peer_ddmpc(lambda: dd.Controller(params, cfg, traj))
    qp = compare.PaperQp(dd.Controller(params, cfg, traj), cfg, params)
    theirs = compare.peer_daqp(qp)
    timed = compare.time_peers([(ours, None), (theirs, qp)], xs, 4, 2)
    (t_ours, rust), (t_theirs, none) = timed
    assert t_ours.shape == t_theirs.shape == rust.shape == (4, len(xs))
    assert none is None
    assert (rust > 0).all() and (rust < t_ours).all()
    # 2 rounds of (1 warm-up + 2 timed) passes: 6 recorded calls per step
    assert len(ours.rust_us) == 6 * len(xs)
    qp.reset()
    assert np.abs(compare.run_loop(theirs, xs) - us).max() < 1e-6
    with pytest.raises(ValueError, match="multiple"):
        compare.time_peers([(ours, None)], xs, 3, 2)
