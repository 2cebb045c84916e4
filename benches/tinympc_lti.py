"""TinyMPC against ddmpc_rs on an LTI problem: a straight line at constant speed, where the
paper's error model (eq 20) is time-invariant, so TinyMPC (ADMM on cached Riccati factors,
LTI models, box constraints) can state it.

    pip install '.[bench]'
    python benches/tinympc_lti.py                       # N = 5 and 20, free and limited
    python benches/tinympc_lti.py --horizons 5 --between none expm --time-anyway

Both tools get the same problem data: TinyMPC's state is the controller's incremental state
(eq 23: `[x̄_D; ȳ_vel; pose error; ū(k-1)]`, 11 entries), its input the increment `Δu`, its
matrices `M` and `[B; I]` of the same eq, its weights `Qy` on the pose error and `Rdu` on
`Δu`, and its boxes the input bounds on `ū` (`u_min - u_r ≤ ū ≤ u_max - u_r`) and, with
`--limit`, the current bounds on the motor states (`-i_max - i_r ≤ ī ≤ i_max - i_r`); its
horizon is `N + 1` knot points (states 0..N, inputs 0..N-1). ddmpc_rs runs the closed loop on
the plant from a start `--offset` metres beside the line; TinyMPC then gets the same plant
states at every sample, builds the same incremental state in numpy and keeps the same memory.

Before any timing, TinyMPC's inputs must be ddmpc_rs's within `--match-tol` (default TinyMPC's
own tolerance, `abs_pri_tol`) at every step; a row that does not is reported and timed only
with `--time-anyway`, marked as a different problem. TinyMPC's fixed point is not the
finite-horizon problem ddmpc_rs solves: its cost-to-go at the last knot point is its cached
infinite-horizon Riccati matrix (`P_inf - rho I` once the ADMM penalty is taken off), where
ddmpc_rs weighs the last pose error with `Qy`; the script prints by how much the two first
inputs differ for that reason alone (unconstrained, same state: the gain difference).

TinyMPC 0.0.8 writes "Solver converged in ... iterations" to the C++ standard output on every
converged solve; the timed calls run with file descriptor 1 sent to /dev/null (the write is
still made), and this report goes to the original standard output.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

import ddmpc_rs as dd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare import PaperQp, wrap
from real_loop import MODES, Between

SPEED_M_S = 0.5


def line(t_end: float) -> dd.Trajectory:
    t = np.arange(0.0, t_end + 1e-9, 0.5)
    return dd.trajectory.from_waypoints(t, SPEED_M_S * t, 0.0 * t)


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """File descriptor 1 to /dev/null (TinyMPC's C++ prints), restored afterwards."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(null)
        os.close(saved)


class Lifted:
    """The incremental state `x_p(k)` of eq (23) from a measured state, and the memory of
    the previous step, as `compare.PaperQp.build` makes them (without the condensed QP)."""

    def __init__(self, qp: PaperQp) -> None:
        self.qp = qp
        self.reset()

    def reset(self) -> None:
        self.last: tuple[int, np.ndarray, np.ndarray] | None = None

    def state(self, k: int, x: np.ndarray) -> np.ndarray:
        qp = self.qp
        prev = self.last if self.last is not None and self.last[0] + 1 == k else None
        vel_now = qp.cd @ x[:4] - qp.vel[k]
        du_prev = prev[1] if prev is not None else np.zeros(2)
        xp = np.empty(11)
        xp[:4] = x[:4] - qp.xdr[k]
        xp[4:6] = prev[2] if prev is not None else vel_now
        xp[6:8] = x[4:6] - qp.pose[k, :2]
        xp[8] = wrap(x[6] - qp.pose[k, 2])
        xp[9:] = du_prev
        self.pending = (k, du_prev, vel_now)
        return xp

    def apply(self, du0: np.ndarray) -> np.ndarray:
        qp = self.qp
        k, du_prev, vel_now = self.pending
        u = np.clip(qp.udr[k] + du_prev + du0, qp.u_min, qp.u_max)
        self.last = (k, u - qp.udr[k], vel_now)
        return u


def tinympc_solver(qp: PaperQp, limit: float | None, args: argparse.Namespace):
    import tinympc

    m, pm = qp.stage(0)
    # the model is the same at every stage of a straight line at constant speed
    for k in (1, len(qp.udr) // 2):
        assert np.allclose(qp.stage(k)[0], m, atol=1e-12), "the reference is not a line"
    q = np.zeros(11)
    q[6:9] = qp.qy
    big = 1e17
    x_min, x_max = np.full(11, -big), np.full(11, big)
    u_r = qp.udr[0]
    assert np.allclose(qp.udr[: len(qp.udr) // 2], u_r), "u_r is not constant"
    x_min[9:11], x_max[9:11] = qp.u_min - u_r, qp.u_max - u_r
    if limit is not None:
        i_r = qp.xdr[0, :2]
        x_min[0:2], x_max[0:2] = -limit - i_r, limit - i_r
    solver = tinympc.TinyMPC()
    solver.setup(
        m,
        pm,
        np.diag(q),
        np.diag(qp.rdu),
        qp.n + 1,
        rho=args.rho,
        x_min=x_min,
        x_max=x_max,
        max_iter=args.max_iter,
        abs_pri_tol=args.tol,
        abs_dua_tol=args.tol,
    )
    return solver, m, pm, q


def terminal_gap(m: np.ndarray, pm: np.ndarray, q: np.ndarray, r: np.ndarray, n: int, rho: float):
    """Largest entry of the difference of the first feedback gains: the finite horizon with
    `Qy` at the last stage (ddmpc_rs) against TinyMPC's `P_inf - rho I` there."""
    qr, rr = np.diag(q) + rho * np.eye(len(q)), np.diag(r) + rho * np.eye(len(r))
    p = np.diag(q)
    for _ in range(100000):
        k = np.linalg.solve(rr + pm.T @ p @ pm, pm.T @ p @ m)
        p_next = qr + m.T @ p @ (m - pm @ k)
        if np.abs(p_next - p).max() < 1e-12 * max(1.0, np.abs(p).max()):
            break
        p = p_next

    def gain(terminal: np.ndarray) -> np.ndarray:
        pp = terminal
        for _ in range(n):
            kk = np.linalg.solve(np.diag(r) + pm.T @ pp @ pm, pm.T @ pp @ m)
            pp = np.diag(q) + m.T @ pp @ (m - pm @ kk)
        return kk

    return float(np.abs(gain(np.diag(q)) - gain(p - rho * np.eye(len(q)))).max())


def run(args: argparse.Namespace, p: dd.RobotParams, n: int, limited: bool) -> list[dict]:
    traj = line(args.t_end + 10.0)
    steps = round(args.t_end / 0.1)
    free_cfg = dd.MpcConfig(N=n)
    xs, us, peak = closed_loop(p, free_cfg, traj, steps, args.offset)
    limit = args.limit_fraction * peak if limited else None
    cfg = dd.MpcConfig(N=n, max_current=limit)
    if limited:
        xs, us, _ = closed_loop(p, cfg, traj, steps, args.offset)
    case = f"limit {limit:.3f} A" if limited else "free"
    qp = PaperQp(dd.Controller(p, cfg, traj), cfg, p)
    lifted = Lifted(qp)
    solver, m, pm, q = tinympc_solver(qp, limit, args)
    ctrl = dd.Controller(p, cfg, traj)
    u_buf, stats = np.zeros(2), np.zeros(3)

    def ddmpc_step(k: int, x: np.ndarray) -> np.ndarray:
        ctrl.step_into(k, x, u_buf, stats)
        return u_buf

    native = solver._solver  # the C++ solver; `solver.solve()` wraps it in a dict of copies

    def tiny_step(k: int, x: np.ndarray) -> np.ndarray:
        native.set_x0(lifted.state(k, x))
        native.solve()
        return lifted.apply(native.solution.u[:, 0])

    with quiet_stdout():
        got = []
        lifted.reset()
        iters = []
        for k, x in enumerate(xs):
            got.append(tiny_step(k, x).copy())
            iters.append(native.solution.iter)
        ctrl.reset()
        mine = [ddmpc_step(k, x).copy() for k, x in enumerate(xs)]
    err = float(np.max(np.abs(np.array(got) - us)))
    assert np.array_equal(np.array(mine), us), "step_into is not the closed loop's input"
    gap = terminal_gap(m, pm, q, qp.rdu, n, args.rho)
    ok = err <= args.match_tol
    print(
        f"N = {n}, {case}: TinyMPC max |Δu| {err:.2e} against ddmpc_rs (tolerance "
        f"{args.match_tol:g}); {'MATCH' if ok else 'NO MATCH'}; iterations {min(iters)}–"
        f"{max(iters)}; first-gain difference from the terminal cost alone {gap:.2e}",
        file=sys.stderr,
    )
    if not ok and not args.time_anyway:
        return [{"N": n, "case": case, "err": err, "gap": gap, "timed": False}]
    out = []
    betweens = {mode: Between(mode, p, cfg.T, args) for mode in args.between}
    rows = {"ddmpc_rs step_into": ddmpc_step, "TinyMPC": tiny_step}
    times: dict[tuple[str, str], list[float]] = {}
    inner: dict[tuple[str, str], list[float]] = {}
    with quiet_stdout():
        for _ in range(args.passes):
            for mode, between in betweens.items():
                for label, step in rows.items():
                    ctrl.reset()
                    lifted.reset()
                    between.start_pass()
                    u = np.zeros(2)
                    for k, x in enumerate(xs):
                        if k > 0:
                            between(k, xs[k - 1], u)
                        if label == "TinyMPC":
                            # the whole Python step, and the native solve inside it
                            t0 = time.perf_counter_ns()
                            xp = lifted.state(k, x)
                            t1 = time.perf_counter_ns()
                            native.set_x0(xp)
                            native.solve()
                            t2 = time.perf_counter_ns()
                            u = lifted.apply(native.solution.u[:, 0])
                            py = (time.perf_counter_ns() - t0) / 1e3
                            inn = (t2 - t1) / 1e3
                        else:
                            t0 = time.perf_counter_ns()
                            u = step(k, x)
                            py = (time.perf_counter_ns() - t0) / 1e3
                            inn = float(stats[1])
                        times.setdefault((mode, label), []).append(py)
                        inner.setdefault((mode, label), []).append(inn)
    for mode in args.between:
        for label in rows:
            t, r = np.array(times[(mode, label)]), np.array(inner[(mode, label)])
            out.append(
                {
                    "N": n,
                    "case": case,
                    "mode": mode,
                    "row": label,
                    "p50": float(np.median(t)),
                    "p99": float(np.percentile(t, 99)),
                    "max": float(t.max()),
                    "inner_p50": float(np.median(r)),
                    "inner_p99": float(np.percentile(r, 99)),
                    "err": err if label == "TinyMPC" else 0.0,
                    "gap": gap,
                    "timed": True,
                    "ok": ok,
                }
            )
    return out


def closed_loop(
    p: dd.RobotParams, cfg: dd.MpcConfig, traj: dd.Trajectory, steps: int, offset: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """ddmpc_rs's loop on the plant from `offset` metres beside the line: states, inputs and
    the largest motor current [A] at the samples."""
    ctrl = dd.Controller(p, cfg, traj)
    plant = dd.Plant(p, cfg.T)
    x = ctrl.initial_state()
    x[5] += offset
    xs, us, peak = [], [], 0.0
    for k in range(steps):
        out = ctrl.step(k, x)
        xs.append(x.copy())
        us.append(np.asarray(out.u))
        peak = max(peak, float(np.abs(x[:2]).max()))
        x, _ = plant.advance(x, out.u)
    return np.array(xs), np.array(us), peak


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--horizons", type=int, nargs="+", default=[5, 20])
    ap.add_argument("--between", nargs="+", choices=MODES, default=["none", "expm"])
    ap.add_argument("--passes", type=int, default=10)
    ap.add_argument("--t-end", type=float, default=6.0, help="[s] of the loop (T = 0.1 s)")
    ap.add_argument("--offset", type=float, default=0.3, help="[m] start beside the line")
    ap.add_argument(
        "--limit-fraction",
        type=float,
        default=0.8,
        help="the current limit as a fraction of the free loop's peak current (so it binds)",
    )
    ap.add_argument("--rho", type=float, default=1.0, help="TinyMPC's ADMM penalty")
    ap.add_argument("--tol", type=float, default=1e-3, help="TinyMPC's abs_pri/dua_tol")
    ap.add_argument("--max-iter", type=int, default=1000)
    ap.add_argument("--match-tol", type=float, default=None, help="default: --tol")
    ap.add_argument("--time-anyway", action="store_true", help="time rows that do not match")
    ap.add_argument("--buffer-kb", type=int, default=4096)
    ap.add_argument("--period-ms", type=float, default=2.0)
    args = ap.parse_args()
    if args.match_tol is None:
        args.match_tol = args.tol
    p = dd.RobotParams()
    results = []
    for n in args.horizons:
        for limited in (False, True):
            results += run(args, p, n, limited)
    print(
        "\ntimes [µs] over every step; inner = ddmpc_rs's Rust step (stats_out) or TinyMPC's "
        "native set_x0 + solve call; the Python step adds the numpy lifted state and the "
        "input (TinyMPC) or the call (ddmpc_rs)"
    )
    print(
        "| N | case | between | row | p50 | p99 | max | inner p50 | inner p99 | "
        "max \\|Δu\\| to ddmpc_rs | same problem |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        if not r["timed"]:
            print(
                f"| {r['N']} | {r['case']} | — | TinyMPC (not timed) | — | — | — | — | — | "
                f"{r['err']:.1e} | no (terminal-gain gap {r['gap']:.1e}) |"
            )
            continue
        same = "yes" if r["ok"] else f"no (terminal-gain gap {r['gap']:.1e})"
        print(
            f"| {r['N']} | {r['case']} | {r['mode']} | {r['row']} | {r['p50']:.1f} | "
            f"{r['p99']:.1f} | {r['max']:.1f} | {r['inner_p50']:.1f} | {r['inner_p99']:.1f} | "
            f"{r['err']:.1e} | {same if r['row'] == 'TinyMPC' else '—'} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
