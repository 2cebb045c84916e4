"""dd.identify over seeded trials: every plant parameter perturbed at random by up to ±20 %,
30 s of dd.excitation on dd.Plant with the documented noise (1 cm, 0.01 rad, 2 % on speeds and
currents), the fitted parameters starting at the defaults and the rest measured. Prints, per
trial, the error of every fitted parameter (* where flagged not identifiable), the largest
error of an identifiable one, and the MPC's RMS error on the S-curve and the figure eight with
the fitted parameters over the MPC's with the true ones.

    python benches/identification.py                      # 20 trials, the default fit
    python benches/identification.py --fit all            # every parameter but U0
    python benches/identification.py --no-currents --fit K,kv,kw
    python benches/identification.py --com-coupling --fit R,Rz,K,J,JT,kv,kw,lT
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import ddmpc_rs as dd
from ddmpc_rs.identification import DEFAULT_FIT, DOCUMENTED_NOISE, perturbed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--fit", default=",".join(DEFAULT_FIT), help="names, or 'all' (but U0)")
    ap.add_argument("--no-currents", action="store_true", help="the log without currents")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--no-mpc", action="store_true", help="skip the closed loops")
    ap.add_argument(
        "--com-coupling", action="store_true", help="the robot and the fit with com_coupling"
    )
    args = ap.parse_args()
    nominal = dd.RobotParams()
    names = dd.RobotParams.QUANTITIES
    fit = tuple(n for n in names if n != "U0") if args.fit == "all" else tuple(args.fit.split(","))
    T = 0.1
    worst, ratios, z = 0.0, {"S": [], "8": []}, []
    flagged: dict[str, int] = dict.fromkeys(fit, 0)
    took = []
    print(
        f"fit {', '.join(fit)}; {'no currents' if args.no_currents else 'full state'}"
        f"{'; com_coupling' if args.com_coupling else ''}"
    )
    for seed in range(args.trials):
        true = perturbed(nominal, 0.2, seed).replace(com_coupling=args.com_coupling)
        noise = dd.MeasurementNoise(
            DOCUMENTED_NOISE.position,
            DOCUMENTED_NOISE.angle,
            DOCUMENTED_NOISE.relative_speed,
            DOCUMENTED_NOISE.relative_current,
            seed=seed,
        )
        log = dd.open_loop(true, dd.excitation(T, args.duration, seed), T, noise=noise)
        if args.no_currents:
            log = log.without_currents()
        start = true.replace(**{n: nominal.to_dict()[n] for n in fit})
        t0 = time.perf_counter()
        res = dd.identify(log, start, fit)
        took.append(time.perf_counter() - t0)
        got, want = res.params.to_dict(), true.to_dict()
        err = {n: got[n] / want[n] - 1 for n in fit}
        ok = [n for n in fit if res.identifiable[n]]
        trial_worst = max((abs(err[n]) for n in ok), default=math.nan)
        worst = max(worst, trial_worst) if ok else worst
        z += [err[n] * want[n] / res.standard_error[n] for n in ok]
        for n in fit:
            flagged[n] += not res.identifiable[n]
        cells = " ".join(
            f"{n} {100 * err[n]:+.2f}{'' if res.identifiable[n] else '*'}" for n in fit
        )
        line = f"seed {seed:2d}: worst {100 * trial_worst:.2f} %  {cells}"
        if not args.no_mpc:
            for key, traj in (
                ("S", dd.trajectory.paper_s_curve()),
                ("8", dd.trajectory.figure_eight()),
            ):
                cfg = dd.MpcConfig()
                ideal = dd.simulate(true, cfg, traj).rms_position_error
                fitted = dd.simulate(res.params, cfg, traj, plant_params=true).rms_position_error
                ratios[key].append(fitted / ideal)
                line += f"  {key} {fitted / ideal:.3f}"
        print(line)
    print(
        f"largest error of an identifiable parameter over {args.trials} trials: {100 * worst:.2f} %"
    )
    print("flagged not identifiable (trials): " + ", ".join(f"{n} {c}" for n, c in flagged.items()))
    if z:
        za = np.abs(np.array(z))
        print(
            f"error / standard error of the identifiable ones: within 1: {np.mean(za <= 1):.0%}, "
            f"within 2: {np.mean(za <= 2):.0%}, largest {za.max():.2f} ({len(za)} values)"
        )
    for key, r in ratios.items():
        if r:
            print(f"MPC fitted / true on {key}: median {np.median(r):.3f}, largest {max(r):.3f}")
    print(f"identify took {np.median(took):.2f} s median, {max(took):.2f} s at most")


if __name__ == "__main__":
    main()
