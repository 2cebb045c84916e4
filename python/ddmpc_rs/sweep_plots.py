"""Figures of a sweep table (:func:`ddmpc_rs.sweep`): ECDFs of the RMS error and the peak
current, and the worst run's trajectory.

Each function returns the figure and its axes and never calls ``show()``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .simulation import SimulationResult

FILENAMES = ("sweep_rms_error.png", "sweep_peak_current.png", "sweep_worst_run.png")
#: Input columns that never define a group of runs (they vary from sample to sample).
_PER_SAMPLE = {"run", "sample", "noise_seed"}
#: Below this a length is round-off to a figure.
_ROUND_OFF = (1e-6, "1 µm")


def _figure(**kw: Any) -> Figure:
    """A pyplot figure laid out when drawn (titles set after this function stay whole)."""
    import matplotlib.pyplot as plt

    return plt.figure(layout="constrained", **kw)


def groups(table: pd.DataFrame, inputs: list[str]) -> dict[str, pd.DataFrame]:
    """The runs by the ``inputs`` columns that take more than one value (the grid and the
    trajectory), labelled like ``"N=5, trajectory=paper"``; one group if none varies."""
    varying = [c for c in inputs if c not in _PER_SAMPLE and table[c].nunique(dropna=False) > 1]
    if not varying:
        return {"all runs": table}
    out = {}
    for key, part in table.groupby(varying, dropna=False, sort=True):
        values = key if isinstance(key, tuple) else (key,)
        out[", ".join(f"{c}={v}" for c, v in zip(varying, values, strict=True))] = part
    return out


def _ecdf(ax: Axes, values: np.ndarray, **kw: Any) -> None:
    x = np.sort(values)
    ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", **kw)


def plot_ecdf(
    table: pd.DataFrame,
    column: str,
    xlabel: str,
    inputs: list[str],
    *,
    round_off: tuple[float, str] | None = None,
) -> tuple[Figure, Axes]:
    """Empirical CDF of ``column``, one curve per group of :func:`groups`. With
    ``round_off = (1e-6, "1 µm")``, a column whose every value is below 1e-6 has an axis
    from 0 to 1 µm that says so, not an axis of round-off."""
    fig = _figure(figsize=(6.5, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for label, part in groups(table, inputs).items():
        _ecdf(ax, part[column].to_numpy(dtype=float), label=f"{label} ({len(part)} runs)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    ax.ticklabel_format(axis="x", useOffset=False)  # no "1e-12+2.25" at round-off
    if round_off is not None and float(np.nanmax(np.abs(table[column]))) < round_off[0]:
        ax.set_xlim(0.0, round_off[0])
        ax.set_xticks([0.0, round_off[0]], labels=["0", round_off[1]])
        ax.text(0.5, 0.5, f"every run < {round_off[1]}", transform=ax.transAxes, ha="center")
    return fig, ax


def plot_peak_current(table: pd.DataFrame, inputs: list[str]) -> tuple[Figure, Axes]:
    """ECDFs of the largest motor current per run, at the samples (dashed) and between them."""
    fig, ax = plot_ecdf(table, "peak_current_between_samples_a", "peak |current| [A]", inputs)
    for line, (_, part) in zip(ax.get_lines(), groups(table, inputs).items(), strict=True):
        values = part["peak_current_a"].to_numpy(dtype=float)
        _ecdf(ax, values, color=line.get_color(), linestyle="--", linewidth=1.0)
    ax.set_title(
        "Peak current per run: between samples (solid), at samples (dashed)", fontsize="medium"
    )
    return fig, ax


def plot_worst_run(res: SimulationResult, title: str) -> tuple[Figure, tuple[Axes, Axes]]:
    """The worst run: its path against the reference, and its position error over time."""
    fig = _figure(figsize=(10.0, 4.5))
    path, err = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    path.plot(res.reference[:, 0], res.reference[:, 1], "k--", linewidth=1.2, label="reference")
    path.plot(res.state[:, 4], res.state[:, 5], color="C3", label="worst run")
    path.set_xlabel("x [m]")
    path.set_ylabel("y [m]")
    path.set_aspect("equal", adjustable="datalim")
    path.legend(loc="best", fontsize="small")
    err.plot(res.t, res.position_error * 1e3, color="C3")
    err.set_xlabel("t [s]")
    err.set_ylabel("position error [mm]")
    for ax in (path, err):
        ax.grid(True, alpha=0.3)
    err.ticklabel_format(axis="y", useOffset=False)
    if res.max_position_error < _ROUND_OFF[0]:
        err.set_ylim(0.0, 1.0)  # round-off only: an axis of 0-1 mm that says so
        err.text(
            0.5, 0.5, f"error < {_ROUND_OFF[1]} throughout", transform=err.transAxes, ha="center"
        )
    fig.suptitle(title, fontsize="medium")
    return fig, (path, err)


def save_sweep_figures(
    table: pd.DataFrame,
    inputs: list[str],
    worst: SimulationResult,
    worst_title: str,
    out: str | os.PathLike[str],
) -> list[Path]:
    """Writes the three figures of :data:`FILENAMES` as PNG into ``out``."""
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rms_fig, rms_ax = plot_ecdf(
        table, "rms_position_error_m", "RMS position error [m]", inputs, round_off=_ROUND_OFF
    )
    rms_ax.set_title(f"RMS position error of {len(table)} runs")
    figures = [rms_fig, plot_peak_current(table, inputs)[0], plot_worst_run(worst, worst_title)[0]]
    paths = []
    for fig, name in zip(figures, FILENAMES, strict=True):
        fig.savefig(out / name, dpi=120)
        plt.close(fig)
        paths.append(out / name)
    return paths
