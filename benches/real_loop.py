"""The step in a real loop: other work runs between two steps, as the plant, the sensors or a
sleep until the next deadline do in a controller's loop, so the step starts with caches that
work has filled. ddmpc_rs and the peers run the same loop with the same work between steps.

    pip install '.[bench]'
    python benches/real_loop.py                          # every mode, N = 5 and 20, both cases
    python benches/real_loop.py --between none expm --horizons 5 --cases free

Between two steps (`--between`, each mode a separate set of timed passes in the same run):
  none    nothing: steps back to back (the warm figure of `compare.py`)
  plant   the plant's `advance` (`dd.Plant`, the Rust plant) from the step's state and input
  expm    that plus a plant step in scipy: `expm` of the motor model's ZOH block and a few
          numpy products (a plant model or an estimator in Python)
  buffer  that plus a buffer of `--buffer-kb` written (a camera frame, a map update)
  sleep   that plus a sleep until the next deadline of a `--period-ms` loop

Cases: `free` is the paper scenario (input bounds, nothing binds); `4A` adds the 4 A current
limit at the samples, where the figures are over the binding steps (the numpy QP's
unconstrained optimum violates a row), as in `compare.py --scenario constrained`.

Every row replays the plant states of the ddmpc_rs closed loop (so every row solves the same
QPs) and first reaches ddmpc_rs's inputs to `--match-tol` on one untimed pass. Rows:
  ddmpc_rs Controller.step        the wrapper's step (its StepOutput, then `.u`)
  ddmpc_rs step_into              `Controller.step_into(k, state, u_out, stats_out)`
  ddmpc_rs _core.step             the native class, whose StepOutput makes `u` on access
  ddmpc_rs step + prepare         Controller.step; `prepare(k + 1)` at the start of the work
                                  between steps (untimed, as a real-time iteration does)
  numpy + daqp / proxqp / piqp    `compare.PaperQp` builds the dense QP in numpy; DAQP as in
                                  compare.py, ProxQP dense warm-started from the previous
                                  result, PIQP dense set up once and updated
The Rust step is `StepOutput.step_time_us` (or `stats_out[1]`) of the same calls.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.linalg import expm

import ddmpc_rs as dd
from ddmpc_rs import _core

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare import PaperQp, binding_steps, closed_loop_states, peer_daqp

MODES = ("none", "plant", "expm", "buffer", "sleep")
CASES = {"free": None, "4A": 4.0}  # max_current


class ScipyPlant:
    """A plant step in Python: the motor model's ZOH by `expm` at every call and the
    kinematics by Euler at the midpoint heading."""

    def __init__(self, p: dd.RobotParams, t: float) -> None:
        a, b, c = dd.dynamics_matrices(p)
        self.aug = np.zeros((6, 6))
        self.aug[:4, :4], self.aug[:4, 4:] = a * t, b * t
        self.c, self.t = c, t

    def advance(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        e = expm(self.aug)
        xd = e[:4, :4] @ x[:4] + e[:4, 4:] @ u
        v, w = self.c @ xd
        mid = x[6] + 0.5 * w * self.t
        pos = x[4:6] + v * self.t * np.array([math.cos(mid), math.sin(mid)])
        return np.concatenate([xd, pos, [x[6] + w * self.t]])


class Between:
    """The work between two steps of one mode; `start_pass` before each pass."""

    def __init__(self, mode: str, p: dd.RobotParams, t: float, args: argparse.Namespace) -> None:
        self.mode = mode
        self.plant = dd.Plant(p, t)
        self.scipy_plant = ScipyPlant(p, t)
        self.buf = np.zeros(max(1, args.buffer_kb * 1024 // 8))
        self.period_s = args.period_ms * 1e-3
        self.next_s = 0.0
        self.sink = 0.0

    def start_pass(self) -> None:
        self.next_s = time.perf_counter()

    def __call__(self, k: int, x: np.ndarray, u: np.ndarray) -> None:
        if self.mode == "none":
            return
        x_next, _ = self.plant.advance(x, u)
        self.sink += x_next[0]
        if self.mode == "expm":
            self.sink += self.scipy_plant.advance(x, u)[0]
        elif self.mode == "buffer":
            self.buf[:] = k
            self.sink += self.buf[-1]
        elif self.mode == "sleep":
            self.next_s += self.period_s
            wait = self.next_s - time.perf_counter()
            if wait > 0:
                time.sleep(wait)


class Row:
    """One controller in the loop: `step(k, x) -> u` is timed; `after(k)` (untimed) records
    the Rust step time and does the row's own work between steps."""

    rust_us: float | None = None

    def before_pass(self) -> None:
        pass

    def step(self, k: int, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def after(self, k: int) -> None:
        pass


class DdmpcRow(Row):
    def __init__(self, ctrl: dd.Controller, kind: str, n_steps: int) -> None:
        self.ctrl, self.kind, self.n_steps = ctrl, kind, n_steps
        self.native = _core.Controller(ctrl.params.native, ctrl.config.native, ctrl.trajectory)
        self.u = np.zeros(2)
        self.stats = np.zeros(3)
        self.out: object = None
        if kind == "step_into":
            into = ctrl.step_into
            u, stats = self.u, self.stats

            def step(k: int, x: np.ndarray) -> np.ndarray:
                into(k, x, u, stats)
                return u

        elif kind == "_core.step":
            native = self.native.step

            def step(k: int, x: np.ndarray) -> np.ndarray:
                self.out = out = native(k, x)
                return out.u

        else:
            wrapped = ctrl.step

            def step(k: int, x: np.ndarray) -> np.ndarray:
                self.out = out = wrapped(k, x)
                return out.u

        self.step = step  # type: ignore[method-assign]

    def before_pass(self) -> None:
        (self.native if self.kind == "_core.step" else self.ctrl).reset()

    def after(self, k: int) -> None:
        if self.kind == "step_into":
            self.rust_us = float(self.stats[1])
        else:
            self.rust_us = self.out.step_time_us  # type: ignore[attr-defined]
        if self.kind == "prepare" and k + 1 < self.n_steps:
            self.ctrl.prepare(k + 1)


class PeerRow(Row):
    def __init__(self, qp: PaperQp, step: Callable[[int, np.ndarray], np.ndarray]) -> None:
        self.qp = qp
        self.step = step  # type: ignore[method-assign]

    def before_pass(self) -> None:
        self.qp.reset()


def peer_proxqp(qp: PaperQp, eps: float) -> Callable[[int, np.ndarray], np.ndarray]:
    """ProxQP's dense backend, set up once, then updated and warm-started from the previous
    step's result."""
    from proxsuite import proxqp

    lo = np.full(qp.m, -1e20)
    state: dict = {"qp": None}

    def step(k: int, x: np.ndarray) -> np.ndarray:
        p, q, a, b = qp.build(k, x)
        s = state["qp"]
        if s is None:
            s = proxqp.dense.QP(qp.nv, 0, qp.m)
            s.settings.eps_abs, s.settings.eps_rel = eps, 0.0
            s.settings.verbose = False
            s.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            s.init(p, q, None, None, a, lo, b)
            state["qp"] = s
        else:
            s.update(p, q, None, None, a, lo, b)
        s.solve()
        return qp.apply(s.results.x[:2])

    return step


def peer_piqp(qp: PaperQp, eps: float) -> Callable[[int, np.ndarray], np.ndarray]:
    """PIQP's dense interior-point solver, set up once, then updated (its Python interface
    takes no starting point)."""
    import piqp

    state: dict = {"s": None}

    def step(k: int, x: np.ndarray) -> np.ndarray:
        p, q, a, b = qp.build(k, x)
        s = state["s"]
        pf, af = np.asfortranarray(p), np.asfortranarray(a)
        if s is None:
            s = piqp.DenseSolver()
            s.settings.eps_abs, s.settings.eps_rel = eps, 0.0
            s.settings.verbose = False
            s.setup(pf, q, None, None, af, None, b)
            state["s"] = s
        else:
            s.update(P=pf, c=q, G=af, h_u=b)
        status = s.solve()
        if status != piqp.PIQP_SOLVED:
            raise RuntimeError(f"piqp: {status} at k = {k}")
        return qp.apply(s.result.x[:2])

    return step


def make_rows(
    args: argparse.Namespace, p: dd.RobotParams, cfg: dd.MpcConfig, traj: dd.Trajectory, n: int
) -> list[tuple[str, Row]]:
    rows: list[tuple[str, Row]] = []
    for kind, label in [
        ("step", "ddmpc_rs Controller.step"),
        ("step_into", "ddmpc_rs step_into"),
        ("_core.step", "ddmpc_rs _core.step"),
        ("prepare", "ddmpc_rs step + prepare"),
    ]:
        if kind in args.ddmpc_rows:
            rows.append((label, DdmpcRow(dd.Controller(p, cfg, traj), kind, n)))
    makers = {
        "daqp": peer_daqp,
        "proxqp": lambda q: peer_proxqp(q, args.eps),
        "piqp": lambda q: peer_piqp(q, args.eps),
    }
    for name in args.peers:
        qp = PaperQp(dd.Controller(p, cfg, traj), cfg, p)
        rows.append((f"numpy + {name}", PeerRow(qp, makers[name](qp))))
    return rows


def one_pass(row: Row, xs: np.ndarray, between: Between) -> tuple[list[float], list[float]]:
    """One run of the loop: the wall time of each step [µs] and its Rust step time."""
    py, rust = [], []
    row.before_pass()
    between.start_pass()
    u = np.zeros(2)
    for k, x in enumerate(xs):
        if k > 0:
            between(k, xs[k - 1], u)
        t0 = time.perf_counter_ns()
        u = row.step(k, x)
        t1 = time.perf_counter_ns()
        row.after(k)
        py.append((t1 - t0) / 1e3)
        rust.append(row.rust_us if row.rust_us is not None else math.nan)
    return py, rust


def run_case(
    args: argparse.Namespace, p: dd.RobotParams, traj: dd.Trajectory, case: str, n: int
) -> list[dict]:
    cfg = dd.MpcConfig(N=n, max_current=CASES[case])
    xs, us = closed_loop_states(p, cfg, traj)
    if CASES[case] is None:
        sel = np.ones(len(xs), dtype=bool)
    else:
        sel = binding_steps(PaperQp(dd.Controller(p, cfg, traj), cfg, p), xs, us)
    rows = make_rows(args, p, cfg, traj, len(xs))
    errs = {}
    for label, row in rows:
        got = []
        row.before_pass()
        for k, x in enumerate(xs):
            got.append(np.array(row.step(k, x)))
            row.after(k)
        errs[label] = float(np.max(np.abs(np.array(got) - us)))
        if errs[label] > args.match_tol:
            print(f"{case} N = {n}: {label} does NOT match ({errs[label]:.1e})", file=sys.stderr)
    betweens = {m: Between(m, p, cfg.T, args) for m in args.between}
    py: dict[tuple[str, str], list[list[float]]] = {}
    rust: dict[tuple[str, str], list[list[float]]] = {}
    per_block = args.passes // args.blocks
    for block in range(args.blocks):
        for mode in args.between:
            order = rows[block % len(rows) :] + rows[: block % len(rows)]
            for label, row in order:
                one_pass(row, xs, betweens[mode])  # warm-up
                for _ in range(per_block):
                    t, r = one_pass(row, xs, betweens[mode])
                    py.setdefault((mode, label), []).append(t)
                    rust.setdefault((mode, label), []).append(r)
    out = []
    for mode in args.between:
        for label, _ in rows:
            t = np.array(py[(mode, label)])[:, sel]
            r = np.array(rust[(mode, label)])[:, sel]
            out.append(
                {
                    "case": case,
                    "N": n,
                    "mode": mode,
                    "row": label,
                    "steps": int(sel.sum()),
                    "p50": float(np.median(t)),
                    "p99": float(np.percentile(t, 99)),
                    "max": float(t.max()),
                    "worst": float(np.median(t, axis=0).max()),
                    "rust_p50": float(np.median(r)),
                    "rust_p99": float(np.percentile(r, 99)),
                    "rust_max": float(r.max()),
                    "err": errs[label],
                }
            )
    return out


def report(results: list[dict], args: argparse.Namespace) -> None:
    print(
        f"\n{args.passes} timed passes of the 32-step loop per row and mode ({args.blocks} "
        "rounds over the modes and rows); times [µs]; free: all steps, 4A: the binding steps. "
        "worst = the step with the largest median over the passes; xDAQP = numpy + daqp's "
        "figure over the row's; cold/warm = the row's p50 over its p50 with nothing between."
    )
    head = (
        "| case | N | between | row | p50 | p99 | max | worst | Rust p50 | Rust p99 | Rust max "
        "| xDAQP p50 | xDAQP worst | xDAQP max | cold/warm | max \\|Δu\\| |"
    )
    print(head)
    print("|" + "---|" * (head.count("|") - 1 - head.count("\\|")))
    idx = {(r["case"], r["N"], r["mode"], r["row"]): r for r in results}
    for r in results:
        ref = idx.get((r["case"], r["N"], r["mode"], "numpy + daqp"))
        warm = idx.get((r["case"], r["N"], "none", r["row"]))
        ratios = " | ".join(
            f"{ref[key] / r[key]:.1f}" if ref is not None else "—"
            for key in ("p50", "worst", "max")
        )
        rust = (
            f"{r['rust_p50']:.1f} | {r['rust_p99']:.1f} | {r['rust_max']:.1f}"
            if not math.isnan(r["rust_p50"])
            else "— | — | —"
        )
        cw = f"{r['p50'] / warm['p50']:.2f}" if warm is not None else "—"
        print(
            f"| {r['case']} | {r['N']} | {r['mode']} | {r['row']} | {r['p50']:.1f} | "
            f"{r['p99']:.1f} | {r['max']:.1f} | {r['worst']:.1f} | {rust} | {ratios} | {cw} | "
            f"{r['err']:.1e} |"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--horizons", type=int, nargs="+", default=[5, 20])
    ap.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    ap.add_argument("--between", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--passes", type=int, default=20, help="timed runs of the loop per mode")
    ap.add_argument("--blocks", type=int, default=4, help="rounds over the modes and rows")
    ap.add_argument("--buffer-kb", type=int, default=4096, help="buffer mode: KiB written")
    ap.add_argument("--period-ms", type=float, default=2.0, help="sleep mode: loop period")
    ap.add_argument(
        "--ddmpc-rows",
        nargs="+",
        choices=["step", "step_into", "_core.step", "prepare"],
        default=["step", "step_into", "_core.step", "prepare"],
    )
    ap.add_argument(
        "--peers", nargs="+", choices=["daqp", "proxqp", "piqp"], default=["daqp", "proxqp", "piqp"]
    )
    ap.add_argument("--eps", type=float, default=1e-9, help="ProxQP's and PIQP's eps_abs")
    ap.add_argument("--match-tol", type=float, default=1e-5, help="largest |Δu| to ddmpc_rs")
    args = ap.parse_args()
    if args.blocks < 1 or args.passes % args.blocks:
        ap.error(f"--passes {args.passes} must be a multiple of --blocks {args.blocks}")
    p = dd.RobotParams()
    traj = dd.trajectory.paper_s_curve()
    results = []
    for case in args.cases:
        for n in args.horizons:
            results += run_case(args, p, traj, case, n)
            print(f"{case} N = {n} done", file=sys.stderr)
    report(results, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
