"""Regenerates the README's figures: ``python docs/make_figures.py`` (needs the package
installed). Writes docs/fig6_trajectory.png and docs/model_comparison.png."""

from pathlib import Path

from matplotlib.figure import Figure

import ddmpc_rs as dd

HERE = Path(__file__).resolve().parent


def main() -> None:
    p, traj = dd.RobotParams(), dd.trajectory.paper_s_curve()
    runs = {
        "paper model, N = 5": dd.simulate(p, dd.MpcConfig(), traj),
        "paper model, N = 20": dd.simulate(p, dd.MpcConfig(N=20), traj),
        "exact model, N = 5": dd.simulate(p, dd.MpcConfig(model="exact"), traj),
        "exact model, N = 20": dd.simulate(p, dd.MpcConfig(model="exact", N=20), traj),
    }
    fig, _ = dd.plotting.plot_trajectory(runs["paper model, N = 5"], Figure(figsize=(5.5, 6.0)))
    fig.savefig(HERE / "fig6_trajectory.png", dpi=90)
    fig, _ = dd.plotting.plot_model_comparison(runs, Figure(figsize=(7.0, 3.8)))
    fig.savefig(HERE / "model_comparison.png", dpi=90)
    for name, r in runs.items():
        print(f"{name}: RMS {r.rms_position_error:.6f} m, max {r.max_position_error:.6f} m")


if __name__ == "__main__":
    main()
