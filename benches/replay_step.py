"""Replays the closed-loop states of `compare.py --scenario constrained` through
`Controller.step`, for counting instructions per step from Python (load-independent, unlike
wall time):

    valgrind --tool=callgrind --toggle-collect='*__pymethod_step_output__*' \\
        python benches/replay_step.py N REPS

on a module built with `strip = false` under `[tool.maturin]` (else the binding's symbols are
gone). Subtracting the count of `REPS = 1` from a larger `REPS` leaves the steps alone; each
pass starts from a reset, as `compare.py` does. `--into` steps with `Controller.step_into`
(toggle `'*__pymethod_step_into__*'`); `--expm` runs `real_loop.py`'s scipy plant step between
two steps, so that with `--cache-sim=yes` the misses are those of a step in that loop.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import ddmpc_rs as dd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare import closed_loop_states
from real_loop import ScipyPlant


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("horizon", type=int)
    ap.add_argument("reps", type=int)
    ap.add_argument("--max-current", type=float, default=4.0, help="[A], 0 for none")
    ap.add_argument("--into", action="store_true", help="Controller.step_into")
    ap.add_argument("--expm", action="store_true", help="a scipy plant step between steps")
    args = ap.parse_args()
    p = dd.RobotParams()
    cfg = dd.MpcConfig(N=args.horizon, max_current=args.max_current or None)
    traj = dd.trajectory.paper_s_curve()
    xs, _ = closed_loop_states(p, cfg, traj)
    ctrl = dd.Controller(p, cfg, traj)
    plant = ScipyPlant(p, cfg.T)
    u = np.zeros(2)
    acc = 0.0
    for _ in range(args.reps):
        ctrl.reset()
        for k, x in enumerate(xs):
            if args.expm:
                acc += float(plant.advance(x, u)[0]) * 0.0
            if args.into:
                ctrl.step_into(k, x, u)
            else:
                u = ctrl.step(k, x).u
            acc += float(u[0])
    # printed so that the loop's result is used
    print(f"{len(xs)} steps per pass, sum of u_L {acc:.6f}")


if __name__ == "__main__":
    main()
