"""Replays the closed-loop states of `compare.py --scenario constrained` through
`Controller.step`, for counting instructions per step from Python (load-independent, unlike
wall time):

    valgrind --tool=callgrind --toggle-collect='*__pymethod_step_output__*' \\
        python benches/replay_step.py N REPS

on a module built with `strip = false` under `[tool.maturin]` (else the binding's symbols are
gone). Subtracting the count of `REPS = 1` from a larger `REPS` leaves the steps alone; each
pass starts from a reset, as `compare.py` does.
"""

import argparse
import sys
from pathlib import Path

import ddmpc_rs as dd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare import closed_loop_states


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("horizon", type=int)
    ap.add_argument("reps", type=int)
    ap.add_argument("--max-current", type=float, default=4.0)
    args = ap.parse_args()
    p = dd.RobotParams()
    cfg = dd.MpcConfig(N=args.horizon, max_current=args.max_current)
    traj = dd.trajectory.paper_s_curve()
    xs, _ = closed_loop_states(p, cfg, traj)
    ctrl = dd.Controller(p, cfg, traj)
    acc = 0.0
    for _ in range(args.reps):
        ctrl.reset()
        for k, x in enumerate(xs):
            acc += float(ctrl.step(k, x).u[0])
    # printed so that the loop's result is used
    print(f"{len(xs)} steps per pass, sum of u_L {acc:.6f}")


if __name__ == "__main__":
    main()
