"""The paper scenario's closed loop, the same QP at every step, solved by ddmpc_rs and by the
tools a user would pick instead. Every peer first runs the whole loop on the plant states of the
ddmpc_rs run and must reach the same control (to its solver's tolerance); then each is timed
per step in this one process, so the ratios come from the same run.

    pip install -e .[bench]        # or: maturin develop --release; pip install clarabel osqp ...
    python benches/compare.py      # --horizons 5 20 50 --passes 30 --peers ... --u-max 0.8
    python benches/compare.py --scenario constrained   # --horizons 5 20 --cases at between

Unconstrained scenario (input bounds only): ddmpc_rs runs twice, its default (the
unconstrained Riccati optimum first, the QP solver only when that violates a row) and
`fast_path=False` (the QP solver at every step, as the peers). The peers only condense and call
their QP solver; none takes such a shortcut.

Constrained scenario: the 4 A current limit (`max_current`) at the samples, and with
`current_limit_between_samples`, default settings otherwise. ddmpc_rs runs with
`solver="active_set"`, `"clarabel"` and `"auto"` (timed only where it differs from the
active set); the peers build the same QP with the current rows as soft rows and their slacks
(`PaperQp.current_rows`, the intra-sample response from scipy's matrix exponential). Figures
are over the binding steps: those where the numpy QP's unconstrained optimum violates a row.

Each pass is one run of the loop from `k = 0`. Before it, outside the timed calls, the
ddmpc_rs controller is reset, as a loop resets (or constructs) its controller before the first
sample; a reset, like construction, builds `k = 0`'s prediction and Hessian, so the first
step costs what it costs in a fresh controller. The peers have no state to reset: they build
every step's QP from scratch.

Peers rebuild the QP in numpy from the paper's model (eq 20) with the controller's own
`A_d, B_d, C_D` and reference; that is an independent check of the Rust condensing too.
(a) ddmpc_rs.Controller.step        (b) numpy + Clarabel (Python, data updates)
(c) numpy + OSQP (warm start, data updates)   (d) numpy + DAQP (dense active set)
(e) cvxpy Parameters + Clarabel      (f) do-mpc on the same LTV model (IPOPT)
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.linalg import expm

import ddmpc_rs as dd
from ddmpc_rs import _core

NU = 2


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


# The core's quadratic weight on each slack of a soft row (`P` carries 2·1e-6), which keeps
# the QP strictly convex; the linear weight is `soft_constraint_weight`.
SLACK_QUADRATIC = 1e-6


def intra_sample_instants(a: np.ndarray, t: float, count: int) -> np.ndarray:
    """The instants inside a sample where the current is bounded (docs/model.md, section 7):
    geometric from half the fastest time constant to ten of the second fastest."""
    mags = np.sort(np.abs(np.linalg.eigvals(a)))[::-1]
    lo = min(0.5 / max(mags[0], 1e-12), 0.5 * t)
    hi = max(min(10.0 / max(mags[1], 1e-12), t), lo)
    if count == 1:
        return np.array([lo])
    return lo * (hi / lo) ** (np.arange(count) / (count - 1))


def intra_sample_response(
    a: np.ndarray, b: np.ndarray, taus: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Current rows of `e^{Aτ}` (m, 2, 4) and of `Γ(τ) = ∫₀^τ e^{As} ds B` (m, 2, 2), from
    the exponential of `[[A, B], [0, 0]] τ` (its upper right block is the integral)."""
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = a, b
    blocks = [expm(aug * tau) for tau in taus]
    return (
        np.array([blk[:2, :4] for blk in blocks]),
        np.array([blk[:2, 4:] for blk in blocks]),
    )


class PaperQp:
    """The condensed QP of the paper model at step k (`P = 2(GᵀQG + R)`, `q = 2GᵀQf`, input
    bounds as affine rows in `U`), built in numpy, and the controller's memory around it.

    With `max_current` the variables are `z = [U; s]`: the currents at the predicted samples
    (states of the prediction, stages 1..N) and, with `current_limit_between_samples`, the
    intra-sample response at stages 0..N-1 are soft rows `±i - s ≤ i_max`, one slack per
    bounded quantity shared over the horizon and both sides, penalised by
    `soft_constraint_weight · s + 1e-6 s²`, and `s ≥ 0`."""

    def __init__(self, ctrl: dd.Controller, cfg: dd.MpcConfig, p: dd.RobotParams) -> None:
        a, b, c = dd.dynamics_matrices(p)
        self.ad, self.bd = dd.discretize(a, b, cfg.T)
        self.cd = c
        ref = ctrl.reference()
        self.pose, self.vel, self.xdr, self.udr = (
            ref["pose"],
            ref["velocity"],
            ref["x_d"],
            ref["u_d"],
        )
        self.n, self.t = cfg.N, cfg.T
        self.qy = np.array(cfg.Qy, dtype=float)
        self.rdu = np.array(cfg.Rdu, dtype=float)
        self.u_min, self.u_max = cfg.u_min, cfg.u_max
        n = self.n
        nu = NU * n
        self.qbar = np.kron(np.eye(n), np.diag(self.qy))
        self.rbar = np.kron(np.eye(n), np.diag(self.rdu))
        lower = np.kron(np.tril(np.ones((n, n))), np.eye(NU))  # Σ_{s≤j} Δu(s)
        self.a_in = np.vstack([lower, -lower])
        # soft current rows: quantities (2 at the samples, 2 per intra-sample instant)
        self.i_max = cfg.max_current
        self.nq = 0
        self.e_rows = self.g_rows = None
        if self.i_max is not None:
            self.nq = 2
            if cfg.current_limit_between_samples:
                taus = intra_sample_instants(a, cfg.T, cfg.intra_sample_points)
                self.e_rows, self.g_rows = intra_sample_response(a, b, taus)
                self.nq += 2 * len(taus)
        nq = self.nq
        self.nv = nu + nq
        self.m = 2 * nu + 2 * nq * n + nq
        # sparsity patterns (fixed over the loop) for the solvers that take CSC data
        p_mask = np.zeros((self.nv, self.nv), dtype=bool)
        p_mask[:nu, :nu] = np.triu(np.ones((nu, nu), dtype=bool))
        a_mask = np.zeros((self.m, self.nv), dtype=bool)
        a_mask[: 2 * nu, :nu] = self.a_in != 0
        if nq:
            idx = np.arange(nq)
            p_mask[nu + idx, nu + idx] = True
            self.p_base = np.zeros((self.nv, self.nv))
            self.p_base[nu + idx, nu + idx] = 2.0 * SLACK_QUADRATIC
            self.q_slack = np.full(nq, cfg.soft_constraint_weight)
            # row r of quantity r // n at stage index r % n depends on Δu(0..r % n)
            r = np.arange(nq * n)
            deps = np.arange(nu)[None, :] < NU * (r % n + 1)[:, None]
            self.a_base = np.zeros((self.m, self.nv))
            self.a_base[: 2 * nu, :nu] = self.a_in
            for side in range(2):
                rows = 2 * nu + side * nq * n + r
                a_mask[rows, :nu] = deps
                a_mask[rows, nu + r // n] = True
                self.a_base[rows, nu + r // n] = -1.0
            a_mask[2 * nu + 2 * nq * n + idx, nu + idx] = True
            self.a_base[2 * nu + 2 * nq * n + idx, nu + idx] = -1.0
            self.dsel = np.zeros((n, NU, nu))  # x_p(j) ↦ Δu(j)
            for j in range(n):
                self.dsel[j, :, NU * j : NU * j + NU] = np.eye(NU)
        self.p_mask, self.a_mask = p_mask, a_mask
        self.a_const = nq == 0  # only the input rows: A never changes
        self.reset()

    def reset(self) -> None:
        self.last: tuple[int, np.ndarray, np.ndarray] | None = None  # k, ū(k), vel deviation

    def stage(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Eq (23) at stage k: M = [[A, B], [0, I]], P = [B; I] of the eq (20) model."""
        a = np.zeros((9, 9))
        a[:4, :4] = self.ad
        a[4:6, :4] = self.cd
        alpha, v, t = self.pose[k, 2], self.vel[k, 0], self.t
        s, c = math.sin(alpha), math.cos(alpha)
        a[6, 4], a[7, 4], a[8, 5] = c * t, s * t, t
        a[6:9, 6:9] = np.eye(3)
        a[6, 8], a[7, 8] = -v * s * t, v * c * t
        b = np.zeros((9, 2))
        b[:4] = self.bd
        m = np.zeros((11, 11))
        m[:9, :9], m[:9, 9:], m[9:, 9:] = a, b, np.eye(2)
        return m, np.vstack([b, np.eye(2)])

    def build(
        self, k: int, state: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(P, q, A, b) of `min ½zᵀPz + qᵀz s.t. Az ≤ b` at step k from the measured state."""
        n = self.n
        prev = self.last if self.last is not None and self.last[0] + 1 == k else None
        vel_now = self.cd @ state[:4] - self.vel[k]
        du_prev = prev[1] if prev is not None else np.zeros(2)
        xp = np.empty(11)
        xp[:4] = state[:4] - self.xdr[k]
        xp[4:6] = prev[2] if prev is not None else vel_now  # the paper's one-step delay
        xp[6:8] = state[4:6] - self.pose[k, :2]
        xp[8] = wrap(state[6] - self.pose[k, 2])
        xp[9:] = du_prev
        s = np.zeros((11, NU * n))
        f = xp
        g = np.zeros((3 * n, NU * n))
        fo = np.zeros(3 * n)
        s_all, f_all = [s], [f]  # x_p(j) = S_j U + F_j, j = 0..N
        for j in range(n):
            m, pm = self.stage(k + j)
            s = m @ s
            s[:, NU * j : NU * j + NU] = pm
            f = m @ f
            g[3 * j : 3 * j + 3] = s[6:9]
            fo[3 * j : 3 * j + 3] = f[6:9]
            s_all.append(s)
            f_all.append(f)
        gq = g.T @ self.qbar
        p = 2.0 * (gq @ g + self.rbar)
        q = 2.0 * gq @ fo
        ur = self.udr[k : k + n].reshape(-1)
        dp = np.tile(du_prev, n)
        b = np.concatenate([self.u_max - ur - dp, -self.u_min + ur + dp])
        self._pending = (k, du_prev, vel_now)
        self.last_xp, self.last_g_f = xp, (g, fo)  # for the peers that take the model
        if not self.nq:
            return p, q, self.a_in, b
        rows, fixed = self.current_rows(k, np.array(s_all), np.array(f_all))
        nu, nr = NU * n, self.nq * n
        pz = self.p_base.copy()
        pz[:nu, :nu] = p
        az = self.a_base.copy()
        az[2 * nu : 2 * nu + nr, :nu] = rows
        az[2 * nu + nr : 2 * nu + 2 * nr, :nu] = -rows
        bz = np.concatenate([b, self.i_max - fixed, self.i_max + fixed, np.zeros(self.nq)])
        return pz, np.concatenate([q, self.q_slack]), az, bz

    def current_rows(
        self, k: int, s_all: np.ndarray, f_all: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The bounded currents as `rows @ U + fixed` (quantity-major, nq·N rows): at the
        samples `i(k+j)`, j = 1..N, the motor states of `x_p(j)` plus the reference's; between
        them `E x_D(k+j) + Γ u(k+j)`, j = 0..N-1, with `u(k+j) = u_r(k+j) + ū(k+j-1) + Δu(j)`
        (docs/model.md, section 7)."""
        n = self.n
        rows = [s_all[1:, 0:2].transpose(1, 0, 2)]
        fixed = [(f_all[1:, 0:2] + self.xdr[k + 1 : k + n + 1, 0:2]).T]
        if self.e_rows is not None:
            e, g = self.e_rows, self.g_rows
            su = s_all[:n, 9:11] + self.dsel
            rb = np.einsum("mia,jab->mijb", e, s_all[:n, 0:4]) + np.einsum("mia,jab->mijb", g, su)
            xd = f_all[:n, 0:4] + self.xdr[k : k + n]
            ud = f_all[:n, 9:11] + self.udr[k : k + n]
            fb = np.einsum("mia,ja->mij", e, xd) + np.einsum("mia,ja->mij", g, ud)
            rows.append(rb.reshape(-1, n, NU * n))
            fixed.append(fb.reshape(-1, n))
        return np.concatenate(rows).reshape(-1, NU * n), np.concatenate(fixed).reshape(-1)

    def binds(self, p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the unconstrained optimum (`s = 0`) violates a row of the QP."""
        nu = NU * self.n
        u = -np.linalg.solve(p[:nu, :nu], q[:nu])
        return bool(np.max(a[:, :nu] @ u - b) > 1e-9)

    def apply(self, du0: np.ndarray) -> np.ndarray:
        """The input `u_r(k) + ū(k-1) + Δu*(k)`, clamped, and the memory for the next step."""
        k, du_prev, vel_now = self._pending
        u = np.clip(self.udr[k] + du_prev + du0, self.u_min, self.u_max)
        self.last = (k, u - self.udr[k], vel_now)
        return u

    def follow(self, u: np.ndarray) -> None:
        """Memory as if input `u` had been applied at the pending step."""
        k, du_prev, _ = self._pending
        self.apply(np.asarray(u) - self.udr[k] - du_prev)


def csc_order(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, colptr) of a fixed CSC pattern: `x[rows, cols]` are its values."""
    cols, rows = np.nonzero(mask.T)
    return rows, cols, np.concatenate([[0], np.cumsum(mask.sum(axis=0))])


# ---- peers: each makes a `step(k, state) -> u` -------------------------------------------


def peer_ddmpc(
    ctrl_factory: Callable[[], dd.Controller],
) -> Callable[[int, np.ndarray], np.ndarray]:
    """`Controller.step` as a peer. The Rust step time and path of each call are recorded by
    `step.record()`, which the harness calls after the timed region; `step.before_pass()`,
    called before each pass outside the timed region, resets the controller as a loop does
    before it starts (which, as construction, prepares `k = 0`)."""
    ctrl = ctrl_factory()
    last: list[dd.StepOutput] = []

    def step(k: int, x: np.ndarray) -> np.ndarray:
        out = ctrl.step(k, x)
        last.append(out)
        return out.u

    def record() -> None:
        out = last.pop()
        step.rust_us.append(out.step_time_us)  # type: ignore[attr-defined]
        step.paths.append(out.path)  # type: ignore[attr-defined]

    step.rust_us = []  # type: ignore[attr-defined]
    step.paths = []  # type: ignore[attr-defined]
    step.record = record  # type: ignore[attr-defined]
    step.before_pass = ctrl.reset  # type: ignore[attr-defined]
    return step


def before_pass(step: Callable) -> None:
    """The peer's untimed preparation of a pass, where it has one (ddmpc_rs: `reset`)."""
    hook = getattr(step, "before_pass", None)
    if hook is not None:
        hook()


def run_loop(step: Callable, xs: np.ndarray) -> np.ndarray:
    """One untimed pass of the loop: the controls, each step recorded where the peer records."""
    record = getattr(step, "record", None)
    before_pass(step)
    got = []
    for k, x in enumerate(xs):
        got.append(step(k, x))
        if record is not None:
            record()
    return np.array(got)


def check_pass(label: str, step: Callable, qp: PaperQp | None, xs: np.ndarray) -> np.ndarray | None:
    """The reproduction check: the peer's QP reset, one untimed pass of the loop; None (the
    failure printed under `label`) when the peer raises."""
    if qp is not None:
        qp.reset()
    try:
        return run_loop(step, xs)
    except Exception as e:
        print(f"{label} failed: {type(e).__name__}: {e}", file=sys.stderr)
        return None


def peer_clarabel(qp: PaperQp) -> Callable[[int, np.ndarray], np.ndarray]:
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    settings.input_sparse_dropzeros = False
    state = {"solver": None}
    cones = [clarabel.NonnegativeConeT(qp.m)]
    pr, pc, pptr = csc_order(qp.p_mask)
    ar, ac, aptr = csc_order(qp.a_mask)

    def step(k: int, x: np.ndarray) -> np.ndarray:
        p, q, a, b = qp.build(k, x)
        if state["solver"] is None:
            pu = sp.csc_matrix((p[pr, pc], pr, pptr), shape=p.shape)
            au = sp.csc_matrix((a[ar, ac], ar, aptr), shape=a.shape)
            state["solver"] = clarabel.DefaultSolver(pu, q, au, b, cones, settings)
        elif qp.a_const:
            state["solver"].update(P=p[pr, pc], q=q, b=b)
        else:
            state["solver"].update(P=p[pr, pc], q=q, A=a[ar, ac], b=b)
        sol = state["solver"].solve()
        return qp.apply(np.asarray(sol.x)[:2])

    return step


def peer_osqp(
    qp: PaperQp, eps: float = 1e-9, polish: bool = False
) -> Callable[[int, np.ndarray], np.ndarray]:
    """OSQP. On the QPs with soft current rows ADMM converges slowly; polishing (a solve on
    the identified active set) is what gets it close to the optimum there."""
    import osqp

    state: dict = {"solver": None}
    pr, pc, pptr = csc_order(qp.p_mask)
    ar, ac, aptr = csc_order(qp.a_mask)

    def step(k: int, x: np.ndarray) -> np.ndarray:
        p, q, a, b = qp.build(k, x)
        px = p[pr, pc]
        if state["solver"] is None:
            s = osqp.OSQP()
            s.setup(
                P=sp.csc_matrix((px, pr, pptr), shape=p.shape),
                q=q,
                A=sp.csc_matrix((a[ar, ac], ar, aptr), shape=a.shape),
                l=np.full(len(b), -np.inf),
                u=b,
                warm_starting=True,
                polishing=polish,
                polish_refine_iter=10,
                verbose=False,
                eps_abs=eps,
                eps_rel=eps,
                max_iter=20000,
            )
            state["solver"] = s
        elif qp.a_const:
            state["solver"].update(Px=px, q=q, u=b)
        else:
            state["solver"].update(Px=px, q=q, Ax=a[ar, ac], u=b)
        res = state["solver"].solve()
        return qp.apply(res.x[:2])

    return step


def peer_daqp(qp: PaperQp) -> Callable[[int, np.ndarray], np.ndarray]:
    import daqp

    lo = np.full(qp.m, -1e30)
    sense = np.zeros(qp.m, dtype=np.int32)

    def step(k: int, x: np.ndarray) -> np.ndarray:
        p, q, a, b = qp.build(k, x)
        sol, _, flag, _ = daqp.solve(p, q, a, b, lo, sense)
        if flag < 1:
            raise RuntimeError(f"daqp exit flag {flag} at k = {k}")
        return qp.apply(np.asarray(sol)[:2])

    return step


def peer_cvxpy(qp: PaperQp, solver: str) -> Callable[[int, np.ndarray], np.ndarray]:
    import cvxpy as cp

    n = qp.n
    u = cp.Variable(NU * n)
    g = cp.Parameter((3 * n, NU * n))
    f = cp.Parameter(3 * n)
    b = cp.Parameter(2 * NU * n)
    wq = np.sqrt(np.tile(qp.qy, n))
    wr = np.sqrt(np.tile(qp.rdu, n))
    # DPP: G is a parameter multiplying the variable; the weights are constants
    cost = cp.sum_squares(cp.multiply(wq, g @ u + f)) + cp.sum_squares(cp.multiply(wr, u))
    prob = cp.Problem(cp.Minimize(cost), [qp.a_in @ u <= b])
    assert prob.is_dpp()

    def step(k: int, x: np.ndarray) -> np.ndarray:
        _, _, _, bb = qp.build(k, x)
        gg, ff = qp.last_g_f
        g.value, f.value, b.value = gg, ff, bb
        prob.solve(solver=solver, warm_start=True)
        return qp.apply(u.value[:2])

    return step


def peer_do_mpc(qp: PaperQp) -> Callable[[int, np.ndarray], np.ndarray]:
    """do-mpc on the eq (20) model: states x̄ (9), input ū (2), the reference-dependent
    entries as time-varying parameters, Δu weighted by `rterm`, the time-varying input bounds
    as nonlinear (affine) constraints. IPOPT solves it."""
    import casadi as ca
    import do_mpc

    model = do_mpc.model.Model("discrete")
    xb = model.set_variable("_x", "xbar", shape=(9, 1))
    ub = model.set_variable("_u", "ubar", shape=(2, 1))
    ca_, sa, vs, vc = (model.set_variable("_tvp", nm) for nm in ("ct", "st", "vst", "vct"))
    ur = model.set_variable("_tvp", "urv", shape=(2, 1))
    a = ca.SX.zeros(9, 9)
    a[:4, :4] = qp.ad
    a[4:6, :4] = qp.cd
    a[6, 4], a[7, 4], a[8, 5] = ca_, sa, qp.t
    for i in range(6, 9):
        a[i, i] = 1.0
    a[6, 8], a[7, 8] = vs, vc
    bm = ca.SX.zeros(9, 2)
    bm[:4, :] = qp.bd
    model.set_rhs("xbar", a @ xb + bm @ ub)
    pose = xb[6:9]
    model.set_expression("cost", pose.T @ np.diag(qp.qy) @ pose)
    model.setup()

    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = qp.n
    mpc.settings.t_step = qp.t
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": 0,
        "ipopt.tol": 1e-10,
    }
    mpc.set_objective(lterm=model.aux["cost"], mterm=model.aux["cost"])
    mpc.set_rterm(ubar=np.array(qp.rdu))
    mpc.set_nl_cons("u_hi", ub - (qp.u_max - ur), ub=0.0)
    mpc.set_nl_cons("u_lo", (qp.u_min - ur) - ub, ub=0.0)
    template = mpc.get_tvp_template()

    def tvp(t_now: float) -> object:
        k = round(float(np.asarray(t_now).reshape(-1)[0]) / qp.t)
        for j in range(qp.n + 1):
            kk = k + j
            al, v = qp.pose[kk, 2], qp.vel[kk, 0]
            s, c = math.sin(al), math.cos(al)
            template["_tvp", j, "ct"] = c * qp.t
            template["_tvp", j, "st"] = s * qp.t
            template["_tvp", j, "vst"] = -v * s * qp.t
            template["_tvp", j, "vct"] = v * c * qp.t
            template["_tvp", j, "urv"] = qp.udr[min(kk, len(qp.udr) - 1)]
        return template

    mpc.set_tvp_fun(tvp)
    mpc.setup()

    def step(k: int, x: np.ndarray) -> np.ndarray:
        # the same measurement as the condensed peers; do-mpc keeps ū(k-1) as its u0
        qp.build(k, x)
        _, du_prev, _ = qp._pending
        xp = qp.last_xp
        mpc.u0 = du_prev.reshape(2, 1)
        mpc.t0 = k * qp.t
        if k == 0:
            mpc.x0 = xp[:9].reshape(9, 1)
            mpc.set_initial_guess()
        ubar = np.asarray(mpc.make_step(xp[:9].reshape(9, 1))).reshape(-1)
        return qp.apply(ubar - du_prev)

    return step


# ---- harness ---------------------------------------------------------------------------


def closed_loop_states(p: dd.RobotParams, cfg: dd.MpcConfig, traj: dd.Trajectory):
    """The ddmpc_rs closed loop on the plant: states and controls at every sample."""
    ctrl = dd.Controller(p, cfg, traj)
    plant = dd.Plant(p, cfg.T)
    x = ctrl.initial_state()
    xs, us = [], []
    for k in range(ctrl.n_steps):
        out = ctrl.step(k, x)
        if not out.solved:
            raise RuntimeError(f"ddmpc_rs: {out.status} at k = {k}")
        xs.append(x.copy())
        us.append(np.asarray(out.u))
        x, _ = plant.advance(x, out.u)
    return np.array(xs), np.array(us)


def time_peer(step: Callable, xs: np.ndarray, passes: int) -> np.ndarray:
    """Per-step wall times [µs] over `passes` runs of the loop (one warm-up pass first)."""
    return time_peers([(step, None)], xs, passes, 1)[0][0].ravel()


def time_peers(
    peers: list[tuple[Callable, PaperQp | None]], xs: np.ndarray, passes: int, blocks: int
) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Per-step wall times [µs], shape (passes, steps), of several peers, and for the ddmpc_rs
    peers their Rust step times. The passes run in `blocks` rounds; in each round every peer
    in turn runs one warm-up pass and its share of the timed passes. One block is each peer's
    passes in one go; more blocks spread every peer over the run, so a drift of the machine's
    speed moves them alike, while each timed pass still follows one of the same peer's."""
    if passes % blocks:
        raise ValueError(f"--passes {passes} is not a multiple of --blocks {blocks}")
    for _, qp in peers:
        if qp is not None:
            qp.reset()
    times: list[list[float]] = [[] for _ in peers]
    rust: list[list[float]] = [[] for _ in peers]
    for _ in range(blocks):
        for (step, _), out, rust_out in zip(peers, times, rust, strict=True):
            record = getattr(step, "record", None)
            for rep in range(passes // blocks + 1):
                before_pass(step)
                for k, x in enumerate(xs):
                    t0 = time.perf_counter_ns()
                    step(k, x)
                    dt = (time.perf_counter_ns() - t0) / 1e3
                    if record is not None:
                        record()
                    if rep > 0:
                        out.append(dt)
                        if record is not None:
                            rust_out.append(step.rust_us[-1])  # type: ignore[attr-defined]
    shape = (passes, len(xs))
    return [
        (np.array(t).reshape(shape), np.array(r).reshape(shape) if r else None)
        for t, r in zip(times, rust, strict=True)
    ]


def stats(t: np.ndarray) -> tuple[float, float, float]:
    """Median, mean (the cost of a loop that mixes paths) and p99 [µs]."""
    return float(np.median(t)), float(np.mean(t)), float(np.percentile(t, 99))


def check_and_time(
    label: str, step: Callable, qp: PaperQp | None, xs: np.ndarray, us: np.ndarray, passes: int
) -> tuple[float, np.ndarray, np.ndarray | None, list[str] | None] | None:
    """Runs the loop once on the plant states (the reproduction check), then `passes` timed
    runs: (max |Δu| against ddmpc_rs, times (passes, steps) [µs], and for ddmpc_rs rows the
    Rust-side step times and the paths of the check pass). None when the peer fails."""
    got = check_pass(label, step, qp, xs)
    if got is None:
        return None
    err = float(np.max(np.abs(got - us)))
    if qp is not None:
        qp.reset()
    t = time_peer(step, xs, passes).reshape(passes, len(xs))
    rust = getattr(step, "rust_us", None)
    if rust is None:
        return err, t, None, None
    # the check pass and the warm-up pass left out
    skip = 2 * len(xs)
    return err, t, np.array(rust[skip:]).reshape(passes, len(xs)), step.paths[: len(xs)]


def unconstrained(args: argparse.Namespace, p: dd.RobotParams, traj: dd.Trajectory) -> None:
    """The paper scenario with input bounds only; ratios to the Rust step."""
    rows = []
    shares: list[tuple[int, str, dict[str, float]]] = []
    for n in args.horizons:
        cfg = dd.MpcConfig(T=0.1, N=n, Qy=(1, 10, 10), Rdu=(10, 10), u_min=0.0, u_max=args.u_max)
        cfg_qp = cfg.replace(fast_path=False)
        xs, us = closed_loop_states(p, cfg, traj)
        make = {
            "clarabel": lambda q: peer_clarabel(q),
            "osqp": lambda q: peer_osqp(q),
            "daqp": lambda q: peer_daqp(q),
            "cvxpy": lambda q: peer_cvxpy(q, args.cvxpy_solver),
            "do-mpc": lambda q: peer_do_mpc(q),
        }
        core = _core.Controller(p.native, cfg.native, traj)

        def core_step(k: int, x: np.ndarray, c=core) -> np.ndarray:
            return c.step(k, x).u

        core_step.before_pass = core.reset  # type: ignore[attr-defined]

        peers: list[tuple[str, Callable, PaperQp | None]] = [
            ("ddmpc_rs Controller.step", peer_ddmpc(lambda c=cfg: dd.Controller(p, c, traj)), None),
            ("ddmpc_rs _core.step", core_step, None),
            (
                "ddmpc_rs Controller.step fast_path=False",
                peer_ddmpc(lambda c=cfg_qp: dd.Controller(p, c, traj)),
                None,
            ),
        ]
        for name in args.peers:
            qp = PaperQp(dd.Controller(p, cfg, traj), cfg, p)
            try:
                peers.append((name, make[name](qp), qp))
            except Exception as e:  # a peer that cannot be set up is reported, not fatal
                print(f"N = {n}: {name} not set up: {type(e).__name__}: {e}", file=sys.stderr)

        for name, step, qp in peers:
            passes = args.do_mpc_passes if name == "do-mpc" else args.passes
            got = check_and_time(f"N = {n}: {name}", step, qp, xs, us, passes)
            if got is None:
                continue
            err, t, rust, _ = got
            if rust is not None:
                # Rust-side step time of the same calls (StepOutput.step_time_us)
                label = "ddmpc_rs Rust step" + name.removeprefix("ddmpc_rs Controller.step")
                rows.append((n, label, *stats(rust), 0.0))
                timed = step.paths[2 * len(xs) :]
                keys = ("unconstrained", "active_set", "condensed", "sparse")
                shares.append((n, label, {k: timed.count(k) / len(timed) for k in keys}))
            rows.append((n, name, *stats(t), err))
    fast = {r[0]: r[2] for r in rows if r[1] == "ddmpc_rs Rust step"}
    slow = {r[0]: r[2] for r in rows if r[1] == "ddmpc_rs Rust step fast_path=False"}
    print(
        f"\nu_max = {args.u_max}; ratios: each median over the Rust step's median at that N, "
        "default (fast path) and fast_path=False"
    )
    print(
        f"{'N':>3}  {'solver':<42} {'median µs':>10} {'mean µs':>10} {'p99 µs':>10} "
        f"{'x Rust fast':>12} {'x Rust QP':>10} {'max |Δu| vs ddmpc':>18}"
    )
    for n, name, med, mean, p99, err in rows:
        print(
            f"{n:>3}  {name:<42} {med:>10.1f} {mean:>10.1f} {p99:>10.1f} {med / fast[n]:>12.2f} "
            f"{med / slow[n]:>10.2f} {err:>18.1e}"
        )
    print("\nshare of timed steps per solver path")
    for n, label, sh in shares:
        print(f"{n:>3}  {label:<42} " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in sh.items()))


CONSTRAINED_CASES = {"at": False, "between": True}  # current_limit_between_samples


def binding_steps(qp: PaperQp, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
    """Per step of the ddmpc_rs loop: whether the unconstrained optimum of the numpy QP
    violates a row (the memory follows ddmpc_rs's inputs)."""
    qp.reset()
    out = []
    for k, x in enumerate(xs):
        out.append(qp.binds(*qp.build(k, x)))
        qp.follow(us[k])
    return np.array(out)


def constrained(args: argparse.Namespace, p: dd.RobotParams, traj: dd.Trajectory) -> None:
    """The paper scenario with the current limit (default settings otherwise), at the samples
    and between them: ddmpc_rs with each solver against numpy-built QPs with their solvers,
    on the steps where a row binds."""
    make = {
        "daqp": peer_daqp,
        "clarabel": peer_clarabel,
        "osqp": lambda q: peer_osqp(q, eps=1e-6, polish=True),
    }
    table = []
    for case in args.cases:
        for n in args.horizons:
            cfg = dd.MpcConfig(
                N=n,
                max_current=args.max_current,
                current_limit_between_samples=CONSTRAINED_CASES[case],
            )
            xs, us = closed_loop_states(p, cfg, traj)
            bind = binding_steps(PaperQp(dd.Controller(p, cfg, traj), cfg, p), xs, us)
            where = f"{case} samples, N = {n}"
            print(f"{where}: {bind.sum()} of {len(xs)} steps bind", file=sys.stderr)
            entries: list[tuple[str, Callable, PaperQp | None]] = []
            for solver in ("active_set", "clarabel", "auto"):
                c = cfg.replace(solver=solver)
                entries.append(
                    (f"ddmpc_rs {solver}", peer_ddmpc(lambda c=c: dd.Controller(p, c, traj)), None)
                )
            for name in args.peers:
                qp = PaperQp(dd.Controller(p, cfg, traj), cfg, p)
                entries.append((f"numpy + {name}", make[name](qp), qp))
            results: dict[str, dict] = {}
            first_paths: dict[str, list[str]] = {}
            checked: list[tuple[str, Callable, PaperQp | None, float]] = []
            for label, step, qp in entries:
                got_u = check_pass(f"{where}: {label}", step, qp, xs)
                if got_u is None:
                    continue
                paths = getattr(step, "paths", None)
                if label == "ddmpc_rs auto" and (
                    np.array_equal(got_u, us) and paths == first_paths.get("ddmpc_rs active_set")
                ):
                    # `auto` picks a solver by the horizon: timed only if it does not run
                    # the active set's loop
                    print(f"{where}: auto = active_set at every step", file=sys.stderr)
                    continue
                if paths is not None:
                    first_paths[label] = list(paths)
                checked.append((label, step, qp, float(np.max(np.abs(got_u - us)))))
            timed = time_peers([(st, q) for _, st, q, _ in checked], xs, args.passes, args.blocks)
            for (label, _, _, err), (t, rust_t) in zip(checked, timed, strict=True):
                ok = err <= args.match_tol
                if not ok:
                    print(f"{where}: {label} does NOT match (max |Δu| {err:.1e})", file=sys.stderr)
                results[label] = {"err": err, "ok": ok, "t": t}
                if rust_t is not None:
                    paths = first_paths[label]
                    on_bind = [pa for pa, b in zip(paths, bind, strict=True) if b]
                    results[label]["qp"] = sum(pa != "unconstrained" for pa in on_bind)
                    results[label]["qp_all"] = sum(pa != "unconstrained" for pa in paths)
                    results[f"{label}, Rust step"] = {"err": None, "ok": True, "t": rust_t}
            if args.split:
                qp = PaperQp(dd.Controller(p, cfg, traj), cfg, p)
                split = daqp_split(qp, xs, us, bind, args.passes)
                print(f"{where}: numpy + daqp: {split}", file=sys.stderr)
            table.append((case, n, bind, results))
    report_constrained(table, args)


def daqp_split(qp: PaperQp, xs: np.ndarray, us: np.ndarray, bind: np.ndarray, passes: int) -> str:
    """Medians over the binding steps of numpy + DAQP's two parts: the numpy build of the QP
    and the `daqp.solve` call, and DAQP's iterations."""
    import daqp

    lo, sense = np.full(qp.m, -1e30), np.zeros(qp.m, dtype=np.int32)
    build, solve, iters = [], [], []
    for _ in range(passes):
        qp.reset()
        for k, x in enumerate(xs):
            t0 = time.perf_counter_ns()
            p, q, a, b = qp.build(k, x)
            t1 = time.perf_counter_ns()
            _, _, _, info = daqp.solve(p, q, a, b, lo, sense)
            t2 = time.perf_counter_ns()
            if bind[k]:
                build.append((t1 - t0) / 1e3)
                solve.append((t2 - t1) / 1e3)
                iters.append(info["iterations"])
            qp.follow(us[k])
    return (
        f"{qp.nv} variables, {qp.m} rows: build {np.median(build):.1f} µs, daqp.solve "
        f"{np.median(solve):.1f} µs, {min(iters)}–{max(iters)} iterations"
    )


def report_constrained(table: list, args: argparse.Namespace) -> None:
    print(
        f"\nmax_current = {args.max_current} A, default settings otherwise; times [µs] over "
        "the binding steps only (the numpy QP's unconstrained optimum violates a row), "
        f"{args.passes} timed passes of the loop. worst = the binding step with the largest "
        "median over the passes; max = the slowest single call; xDAQP = numpy + daqp's "
        "median (worst) over the row's. QP = binding steps on which ddmpc_rs solved a QP "
        "(all steps in brackets)."
    )
    print(
        f"{'case':<8} {'N':>3} {'bind':>5}  {'row':<30} {'median':>8} {'worst':>8} "
        f"{'max':>8} {'xDAQP med':>10} {'xDAQP worst':>12} {'max |Δu|':>18} {'QP':>8}"
    )
    for case, n, bind, results in table:
        ref = results.get("numpy + daqp")
        ref_med = ref_worst = float("nan")
        if ref is not None:
            ref_med = float(np.median(ref["t"][:, bind]))
            ref_worst = float(np.median(ref["t"][:, bind], axis=0).max())
        for label, r in results.items():
            t = r["t"][:, bind]
            med = float(np.median(t))
            worst = float(np.median(t, axis=0).max())
            err = "—" if r["err"] is None else f"{r['err']:.1e}"
            if not r["ok"]:
                err += " MISMATCH"
            qp = f"{r['qp']} ({r['qp_all']})" if "qp" in r else ""
            print(
                f"{case:<8} {n:>3} {f'{bind.sum()}/{len(bind)}':>5}  {label:<30} {med:>8.1f} "
                f"{worst:>8.1f} {float(t.max()):>8.1f} {ref_med / med:>10.1f} "
                f"{ref_worst / worst:>12.1f} {err:>18} {qp:>8}"
            )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", choices=["unconstrained", "constrained"], default="unconstrained")
    ap.add_argument("--horizons", type=int, nargs="+", help="default 5 20 50 (constrained: 5 20)")
    ap.add_argument("--passes", type=int, default=30, help="timed runs of the 32-step loop")
    ap.add_argument(
        "--blocks",
        type=int,
        default=1,
        help="constrained scenario: run the timed passes in this many rounds over the rows "
        "(each round: every row a warm-up pass and its share of the passes), so a drift of "
        "the machine's speed moves every row alike",
    )
    ap.add_argument(
        "--peers",
        nargs="+",
        help="default clarabel osqp daqp cvxpy do-mpc; constrained: daqp clarabel osqp",
    )
    ap.add_argument("--cvxpy-solver", default="CLARABEL")
    ap.add_argument("--do-mpc-passes", type=int, default=3)
    ap.add_argument(
        "--u-max",
        type=float,
        default=1.0,
        help="input bound; 0.8 binds on part of the loop (QP path); unconstrained scenario",
    )
    ap.add_argument("--max-current", type=float, default=4.0, help="[A], constrained scenario")
    ap.add_argument(
        "--cases",
        nargs="+",
        choices=list(CONSTRAINED_CASES),
        default=list(CONSTRAINED_CASES),
        help="the limit at the samples, and also between them; constrained scenario",
    )
    ap.add_argument(
        "--match-tol",
        type=float,
        default=1e-5,
        help="largest |Δu| (fraction of U0) against ddmpc_rs to count as the same QP's optimum",
    )
    ap.add_argument(
        "--split",
        action="store_true",
        help="constrained: also time numpy + daqp's build and solve apart",
    )
    args = ap.parse_args()
    if args.blocks < 1 or args.passes % args.blocks:
        ap.error(f"--passes {args.passes} must be a multiple of --blocks {args.blocks} (>= 1)")
    constrained_run = args.scenario == "constrained"
    if args.horizons is None:
        args.horizons = [5, 20] if constrained_run else [5, 20, 50]
    if args.peers is None:
        args.peers = ["daqp", "clarabel", "osqp"]
        if not constrained_run:
            args.peers = ["clarabel", "osqp", "daqp", "cvxpy", "do-mpc"]
    elif constrained_run and not set(args.peers) <= {"daqp", "clarabel", "osqp"}:
        ap.error("the constrained scenario's peers are daqp, clarabel and osqp")
    warnings.filterwarnings("ignore")

    p = dd.RobotParams()
    traj = dd.trajectory.paper_s_curve()
    if constrained_run:
        constrained(args, p, traj)
    else:
        unconstrained(args, p, traj)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
