"""Regenerates the README's figures: ``python docs/make_figures.py`` (needs the package
installed). Writes, next to this file, fig6_trajectory.png, fig8_currents.png,
model_comparison.png, offset_free_circle.png and s_curve.gif, and prints the numbers the
README quotes.

``--format svg`` (or pdf) writes the figures (not the GIF) as vector files instead of PNG.
"""

import argparse
from pathlib import Path

from matplotlib.figure import Figure

import ddmpc_rs as dd

HERE = Path(__file__).resolve().parent


def alternating(p: dd.RobotParams) -> dd.RobotParams:
    """Every other parameter +20 %, the rest -20 % (the robustness scenarios' order)."""
    return p.replace(
        **{n: getattr(p, n) * (1.2 if i % 2 == 0 else 0.8) for i, n in enumerate(p.QUANTITIES)}
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--format", choices=dd.plotting.FORMATS, default="png")
    ap.add_argument("--dpi", type=float, default=90.0)
    args = ap.parse_args()
    p, traj = dd.RobotParams(), dd.trajectory.paper_s_curve()
    runs = {
        "paper model, N = 5": dd.simulate(p, dd.MpcConfig(), traj),
        "paper model, N = 20": dd.simulate(p, dd.MpcConfig(N=20), traj),
        "exact model, N = 5": dd.simulate(p, dd.MpcConfig(model="exact"), traj),
        "exact model, N = 20": dd.simulate(p, dd.MpcConfig(model="exact", N=20), traj),
    }
    limited = dd.simulate(p, dd.MpcConfig(max_current=4.0), traj)
    paper = runs["paper model, N = 5"]
    figures = (
        (dd.plotting.plot_trajectory, paper, "fig6_trajectory", (5.5, 6.0)),
        (dd.plotting.plot_currents_wheel_speeds, limited, "fig8_currents", (7.0, 5.5)),
    )
    for make, res, stem, size in figures:
        fig, _ = make(res, Figure(figsize=size))
        fig.savefig(HERE / f"{stem}.{args.format}", dpi=args.dpi)
    fig, _ = dd.plotting.plot_model_comparison(runs, Figure(figsize=(7.0, 3.8)))
    fig.savefig(HERE / f"model_comparison.{args.format}", dpi=args.dpi)
    # the circle with an asymmetric plant (controller nominal): exact model, N = 5
    circle = dd.trajectory.circle(1.0, 0.5, duration=60.0)
    plant = alternating(p)
    without, offset_free = (
        dd.simulate(p, dd.MpcConfig(model="exact", offset_free=on), circle, plant_params=plant)
        for on in (False, True)
    )
    fig, _ = dd.plotting.plot_offset_free(
        without, offset_free, Figure(figsize=(7.0, 3.8)), rms_from=30.0
    )
    fig.savefig(HERE / f"offset_free_circle.{args.format}", dpi=args.dpi)
    dd.plotting.animate(paper, HERE / "s_curve.gif")  # 840 px high
    for name, r in runs.items():
        print(f"{name}: RMS {r.rms_position_error:.6f} m, max {r.max_position_error:.6f} m")
    print(
        f"4 A limit at the samples: peak {limited.peak_current_between_samples:.3f} A between "
        f"samples, {limited.peak_current:.3f} A at the samples"
    )
    for name, r in (("without offset-free", without), ("offset-free", offset_free)):
        late = r.position_error[r.t >= 30.0 - 1e-9]
        rms = float((late**2).mean() ** 0.5)
        print(f"circle, alternating ±20 % plant, {name}: RMS over t >= 30 s {rms:.6f} m")


if __name__ == "__main__":
    main()
