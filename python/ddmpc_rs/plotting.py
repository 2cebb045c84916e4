"""The paper's figures 6–9 from a :class:`~ddmpc_rs.SimulationResult`.

Each function returns the figure and its axes and never calls ``show()``; pass ``fig`` to
draw into an existing figure. :func:`save_figures` writes all four as PNG.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .simulation import SimulationResult

# The reference is drawn on top: with good tracking it would hide under the simulated line.
REF: dict[str, Any] = {"linestyle": "--", "color": "k", "linewidth": 1.2, "zorder": 3}
FILENAMES = (
    "fig6_trajectory.png",
    "fig7_inputs_velocities.png",
    "fig8_currents_wheel_speeds.png",
    "fig9_orientation.png",
)
SIZES = ((5.5, 6.0), (7.0, 7.5), (7.0, 5.5), (7.0, 3.8))


def _figure(fig: Figure | None, **kw: Any) -> Figure:
    if fig is not None:
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(**kw)


def _finish(ax: Axes, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def plot_trajectory(res: SimulationResult, fig: Figure | None = None) -> tuple[Figure, Axes]:
    """Figure 6: the simulated path against the reference path in the plane."""
    fig = _figure(fig, figsize=SIZES[0])
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(res.reference[:, 0], res.reference[:, 1], label="reference", **REF)
    ax.plot(res.state[:, 4], res.state[:, 5], color="C0", label="simulated")
    ax.plot(res.state[0, 4], res.state[0, 5], "o", color="C0", label="start")
    ax.set_xlabel("x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "y [m]")
    ax.set_title(f"Trajectory tracking (RMS error {res.rms_position_error * 1e3:.1f} mm)")
    fig.tight_layout()
    return fig, ax


def plot_inputs_velocities(
    res: SimulationResult, fig: Figure | None = None
) -> tuple[Figure, np.ndarray[Any, Any]]:
    """Figure 7: control inputs with the feed-forward, and the linear and angular velocity
    against ``v_r`` (eq 14) and ``ω_r`` (eq 16)."""
    fig = _figure(fig, figsize=SIZES[1])
    axes = np.asarray(fig.subplots(3, 1, sharex=True))
    t = res.t
    ax = axes[0]
    for i, (side, color) in enumerate((("L", "C0"), ("R", "C1"))):
        ax.step(t, res.u[:, i], where="post", color=color, label=f"$u_{side}$")
        ax.step(
            t,
            res.u_reference[:, i],
            where="post",
            color="k",
            linestyle=":",
            zorder=3,
            linewidth=1.0,
            label=f"$u_{{{side},r}}$ (feed-forward)",
        )
    lo, hi = res.config.u_min, res.config.u_max
    ax.axhline(lo, color="0.6", linewidth=0.8)
    ax.axhline(hi, color="0.6", linewidth=0.8)
    _finish(ax, "input [fraction of $U_0$]")
    ax.set_title("Control inputs, linear and angular velocity")
    axes[1].plot(t, res.velocity_reference[:, 0], label="$v_r$", **REF)
    axes[1].plot(t, res.velocity[:, 0], color="C2", label="$v$")
    _finish(axes[1], "v [m/s]")
    axes[2].plot(t, res.velocity_reference[:, 1], label=r"$\omega_r$", **REF)
    axes[2].plot(t, res.velocity[:, 1], color="C3", label=r"$\omega$")
    _finish(axes[2], r"$\omega$ [rad/s]")
    axes[2].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes


def plot_currents_wheel_speeds(
    res: SimulationResult, fig: Figure | None = None
) -> tuple[Figure, np.ndarray[Any, Any]]:
    """Figure 8: motor currents and motor (wheel) speeds at the samples."""
    fig = _figure(fig, figsize=SIZES[2])
    axes = np.asarray(fig.subplots(2, 1, sharex=True))
    t = res.t
    axes[0].plot(t, res.state[:, 0], color="C0", marker=".", label="$i_L$")
    axes[0].plot(t, res.state[:, 1], color="C1", marker=".", label="$i_R$")
    if res.config.max_current is not None:
        for s in (1, -1):
            axes[0].axhline(
                s * res.config.max_current,
                color="C3",
                linestyle="--",
                linewidth=0.9,
                label="limit" if s > 0 else None,
            )
    _finish(axes[0], "current [A]")
    axes[0].set_title("Currents and wheel speeds")
    axes[1].plot(t, res.state[:, 2], color="C0", marker=".", label=r"$\omega_L$")
    axes[1].plot(t, res.state[:, 3], color="C1", marker=".", label=r"$\omega_R$")
    _finish(axes[1], "motor speed [rad/s]")
    axes[1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes


def plot_orientation(res: SimulationResult, fig: Figure | None = None) -> tuple[Figure, Axes]:
    """Figure 9: the simulated orientation against ``α_r`` of eq (15) (unwrapped)."""
    fig = _figure(fig, figsize=SIZES[3])
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(res.t, res.reference[:, 2], label=r"$\alpha_r$ (reference)", **REF)
    ax.plot(res.t, res.state[:, 6], color="C0", label=r"$\alpha$ (simulated)")
    ax.set_xlabel("t [s]")
    _finish(ax, r"$\alpha$ [rad]")
    ax.set_title("Reference and simulated orientation")
    fig.tight_layout()
    return fig, ax


def plot_model_comparison(
    runs: Mapping[str, SimulationResult], fig: Figure | None = None
) -> tuple[Figure, Axes]:
    """Position error over time of several runs (e.g. the paper and the exact model), on a
    log scale so millimetres and centimetres show on one plot."""
    fig = _figure(fig, figsize=(7.0, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    for name, res in runs.items():
        label = f"{name} (RMS {res.rms_position_error * 1e3:.2f} mm)"
        # an error of exactly zero (the start on the reference) has no place on a log axis
        err = res.position_error
        ax.semilogy(res.t, np.where(err > 0, err, np.nan), label=label)
    ax.set_xlabel("t [s]")
    _finish(ax, "position error [m]")
    ax.set_title("Tracking error of the prediction models")
    fig.tight_layout()
    return fig, ax


def save_figures(
    res: SimulationResult, out_dir: str | os.PathLike[str], *, dpi: int = 110
) -> list[Path]:
    """Writes figures 6–9 as PNG into ``out_dir`` (created if needed); returns the paths."""
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = (plot_trajectory, plot_inputs_velocities, plot_currents_wheel_speeds, plot_orientation)
    paths = []
    for make, name, size in zip(makers, FILENAMES, SIZES, strict=True):
        # A bare Figure: no pyplot state, no GUI backend, nothing to close.
        fig, _ = make(res, Figure(figsize=size))
        path = out / name
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths
