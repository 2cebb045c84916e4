"""The paper's figures 6–9, a tracking-error figure and an animation of a
:class:`~ddmpc_rs.SimulationResult`.

Each plot function returns the figure and its axes and never calls ``show()``; pass ``fig``
to draw into an existing figure. :func:`save_figures` writes them all (PNG, SVG or PDF);
:func:`animate` writes the robot's motion as a GIF or MP4.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from . import _core

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .simulation import SimulationResult

# The reference is drawn on top: with good tracking it would hide under the simulated line.
REF: dict[str, Any] = {"linestyle": "--", "color": "k", "linewidth": 1.2, "zorder": 3}
#: File stems of the figures :func:`save_figures` writes, in order.
STEMS = (
    "fig6_trajectory",
    "fig7_inputs_velocities",
    "fig8_currents_wheel_speeds",
    "fig9_orientation",
    "tracking_error",
)
#: The files :func:`save_figures` writes by default (PNG).
FILENAMES = tuple(f"{s}.png" for s in STEMS)
SIZES = ((5.5, 6.0), (7.0, 7.5), (7.0, 5.5), (7.0, 3.8), (7.0, 4.5))
#: Formats :func:`save_figures` writes.
FORMATS = ("png", "svg", "pdf")
# Points of the smooth reference curves.
_FINE_POINTS = 2000
# The fine-grid current drawn in figure 8 stops at this many points (long runs get a
# coarser grid).
_MAX_CURRENT_POINTS = 200_000


def _figure(fig: Figure | None, **kw: Any) -> Figure:
    if fig is not None:
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(**kw)


def _finish(ax: Axes, ylabel: str, floor: float = 1e-6) -> None:
    _plain_axis(ax, floor)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


#: Lengths below this are round-off to a figure: shown as "< 1 µm" [m].
ROUND_OFF_M = 1e-6


def format_length(x_m: float) -> str:
    """A length with three significant digits in a unit that fits: ``12.3 mm``, ``830 µm``;
    below :data:`ROUND_OFF_M` (a perfect start leaves 1e-12 m of round-off) ``< 1 µm``, never
    ``0.0 mm`` nor ``1.3e-12 m``."""
    a = abs(x_m)
    if a == 0:
        return "0 m"
    if a < ROUND_OFF_M:
        return "< 1 µm"
    for scale, unit in ((1.0, "m"), (1e-3, "mm")):
        if a >= scale:
            return f"{x_m / scale:.3g} {unit}"
    return f"{x_m / 1e-6:.3g} µm"


def _plain_axis(ax: Axes, floor: float) -> None:
    """No offset on the y axis ("1e-12+2.25"), and a span of at least ``floor`` (at least
    1e-3 of the values' size): a constant at round-off reads as a constant."""
    from matplotlib.ticker import ScalarFormatter

    if ax.get_yscale() != "linear":
        return
    lo, hi = ax.get_ylim()
    least = max(floor, 1e-3 * max(abs(lo), abs(hi)))
    if hi - lo < least:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - 0.5 * least, mid + 0.5 * least)
    fmt = ScalarFormatter(useOffset=False)
    fmt.set_powerlimits((-4, 5))
    ax.yaxis.set_major_formatter(fmt)


def _fine_times(res: SimulationResult, *, to_end: bool = False) -> np.ndarray:
    """A fine grid over the run; with ``to_end`` it reaches on to the trajectory's end when
    that lies within the sample after the last one (a lap then closes)."""
    end = float(res.t[-1])
    if to_end and res.trajectory is not None:
        end = max(end, min(res.trajectory.duration, end + res.config.T))
    return np.linspace(res.t[0], end, max(_FINE_POINTS, 4 * len(res)))


def _reference_points(res: SimulationResult, t: np.ndarray) -> np.ndarray | None:
    """``x, y, alpha, v, omega`` of the reference robot at ``t`` (``alpha`` unwrapped and
    aligned with the logged ``alpha_r``), or None for a result without its trajectory."""
    if res.trajectory is None:
        return None
    pts = np.array(res.trajectory.reference_points(t))
    alpha = np.unwrap(pts[:, 2])
    pts[:, 2] = alpha + 2 * np.pi * np.round((res.reference[0, 2] - alpha[0]) / (2 * np.pi))
    return pts


_PLOT_PARAMETERS = """
    Parameters
    ----------
    res : SimulationResult
        The run to draw.
    fig : Figure, optional
        Draw into this figure instead of a new pyplot figure.
"""

_F = TypeVar("_F", bound=Callable[..., Any])


def _plot_doc(func: _F) -> _F:
    """Puts the shared Parameters section in front of the docstring's Returns section."""
    doc = func.__doc__ or ""
    head, sep, tail = doc.partition("\n    Returns\n")
    func.__doc__ = head.rstrip() + "\n" + _PLOT_PARAMETERS + sep + tail
    return func


@_plot_doc
def plot_trajectory(res: SimulationResult, fig: Figure | None = None) -> tuple[Figure, Axes]:
    """Figure 6: the simulated path against the reference path in the plane.

    The reference is the trajectory evaluated on a fine grid over the run (a circle's lap
    closes when the run lasts the lap); the simulated path joins the samples.

    Returns
    -------
    (Figure, Axes)
    """
    fig = _figure(fig, figsize=SIZES[0])
    ax = fig.add_subplot(1, 1, 1)
    ref = _reference_points(res, _fine_times(res, to_end=True))
    ref_xy = res.reference[:, :2] if ref is None else ref[:, :2]
    ax.plot(ref_xy[:, 0], ref_xy[:, 1], label="reference", **REF)
    ax.plot(res.state[:, 4], res.state[:, 5], color="C0", label="simulated")
    ax.plot(res.state[0, 4], res.state[0, 5], "o", color="C0", label="start")
    ax.set_xlabel("x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "y [m]")
    ax.set_title(f"Trajectory tracking (RMS error {format_length(res.rms_position_error)})")
    fig.tight_layout()
    return fig, ax


@_plot_doc
def plot_inputs_velocities(
    res: SimulationResult, fig: Figure | None = None
) -> tuple[Figure, np.ndarray[Any, Any]]:
    """Figure 7: control inputs with the feed-forward, and the linear and angular velocity
    against ``v_r`` (eq 14) and ``ω_r`` (eq 16).

    Returns
    -------
    (Figure, ndarray of Axes, shape (3,))
    """
    fig = _figure(fig, figsize=SIZES[1])
    axes = np.asarray(fig.subplots(3, 1, sharex=True))
    t = res.t
    ax = axes[0]
    # The feed-forward lines differ from each other as well as from the inputs.
    for i, (side, color, ff_style) in enumerate((("L", "C0", ":"), ("R", "C1", "-."))):
        ax.step(t, res.u[:, i], where="post", color=color, label=f"$u_{side}$")
        ax.step(
            t,
            res.u_reference[:, i],
            where="post",
            color="k" if side == "L" else "0.45",
            linestyle=ff_style,
            zorder=3,
            linewidth=1.2,
            label=f"$u_{{{side},r}}$ (feed-forward)",
        )
    lo, hi = res.config.u_min, res.config.u_max
    ax.axhline(lo, color="0.6", linewidth=0.8)
    ax.axhline(hi, color="0.6", linewidth=0.8)
    _finish(ax, "input [fraction of $U_0$]")
    ax.set_title("Control inputs, linear and angular velocity")
    tf = _fine_times(res)
    ref = _reference_points(res, tf)
    if ref is None:
        tf, v_r, w_r = t, res.velocity_reference[:, 0], res.velocity_reference[:, 1]
    else:
        v_r, w_r = ref[:, 3], ref[:, 4]
    axes[1].plot(tf, v_r, label="$v_r$", **REF)
    axes[1].plot(t, res.velocity[:, 0], color="C2", marker=".", label="$v$ (samples)")
    _finish(axes[1], "v [m/s]")
    axes[2].plot(tf, w_r, label=r"$\omega_r$", **REF)
    axes[2].plot(t, res.velocity[:, 1], color="C3", marker=".", label=r"$\omega$ (samples)")
    _finish(axes[2], r"$\omega$ [rad/s]")
    axes[2].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes


@_plot_doc
def plot_currents_wheel_speeds(
    res: SimulationResult, fig: Figure | None = None
) -> tuple[Figure, np.ndarray[Any, Any]]:
    """Figure 8: the plant's motor currents between the samples (fine grid, see
    :meth:`~ddmpc_rs.SimulationResult.currents_between_samples`) with the samples marked
    and the current limit, and the motor (wheel) speeds.

    Returns
    -------
    (Figure, ndarray of Axes, shape (2,))
    """
    fig = _figure(fig, figsize=SIZES[2])
    axes = np.asarray(fig.subplots(2, 1, sharex=True))
    t = res.t
    span = float(t[-1] - t[0])
    substep = max(0.5 * res.plant_substep, span / _MAX_CURRENT_POINTS)
    tf, cur = res.currents_between_samples(substep)
    ax = axes[0]
    for i, (side, color) in enumerate((("L", "C0"), ("R", "C1"))):
        ax.plot(tf, cur[:, i], color=color, linewidth=0.9, label=f"$i_{side}$")
        ax.plot(t, res.state[:, i], linestyle="none", marker=".", color=color, markeredgecolor="k")
    ax.plot([], [], linestyle="none", marker=".", color="0.5", label="at the samples")
    if res.config.max_current is not None:
        for s in (1, -1):
            ax.axhline(
                s * res.config.max_current,
                color="C3",
                linestyle="--",
                linewidth=0.9,
                label="limit" if s > 0 else None,
            )
    _finish(ax, "current [A]")
    ax.set_title(
        f"Currents (peak {res.peak_current_between_samples:.2f} A between samples, "
        f"{res.peak_current:.2f} A at samples) and wheel speeds",
        fontsize="medium",
    )
    axes[1].plot(t, res.state[:, 2], color="C0", marker=".", label=r"$\omega_L$")
    axes[1].plot(t, res.state[:, 3], color="C1", marker="x", linestyle="--", label=r"$\omega_R$")
    _finish(axes[1], "motor speed [rad/s]")
    axes[1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes


@_plot_doc
def plot_orientation(res: SimulationResult, fig: Figure | None = None) -> tuple[Figure, Axes]:
    """Figure 9: the simulated orientation against ``α_r`` of eq (15) (unwrapped).

    Returns
    -------
    (Figure, Axes)
    """
    fig = _figure(fig, figsize=SIZES[3])
    ax = fig.add_subplot(1, 1, 1)
    tf = _fine_times(res)
    ref = _reference_points(res, tf)
    if ref is None:
        tf, alpha_r = res.t, res.reference[:, 2]
    else:
        alpha_r = ref[:, 2]
    ax.plot(tf, alpha_r, label=r"$\alpha_r$ (reference)", **REF)
    ax.plot(res.t, res.state[:, 6], color="C0", marker=".", label=r"$\alpha$ (simulated)")
    ax.set_xlabel("t [s]")
    _finish(ax, r"$\alpha$ [rad]")
    ax.set_title("Reference and simulated orientation")
    fig.tight_layout()
    return fig, ax


@_plot_doc
def plot_tracking_error(
    res: SimulationResult, fig: Figure | None = None
) -> tuple[Figure, np.ndarray[Any, Any]]:
    """The tracking error over time: distance to the reference point [mm] and heading
    error ``α - α_r`` (wrapped) [deg], at the samples.

    Returns
    -------
    (Figure, ndarray of Axes, shape (2,))
    """
    fig = _figure(fig, figsize=SIZES[4])
    axes = np.asarray(fig.subplots(2, 1, sharex=True))
    err_mm = res.position_error * 1e3
    axes[0].plot(res.t, err_mm, color="C0", marker=".", label="position error")
    axes[0].axhline(
        res.rms_position_error * 1e3,
        color="k",
        linestyle="--",
        linewidth=0.9,
        label=f"RMS {format_length(res.rms_position_error)}",
    )
    if res.max_position_error < ROUND_OFF_M:
        axes[0].set_ylim(0.0, 1.0)  # round-off only: an axis of 0-1 mm
        axes[0].text(
            0.5,
            0.5,
            "error < 1 µm throughout",
            transform=axes[0].transAxes,
            ha="center",
            va="center",
        )
    _finish(axes[0], "error [mm]")
    axes[0].set_title(
        f"Tracking error (max {format_length(res.max_position_error)})", fontsize="medium"
    )
    heading = np.angle(np.exp(1j * (res.state[:, 6] - res.reference[:, 2])))
    axes[1].plot(res.t, np.degrees(heading), color="C3", marker=".", label=r"$\alpha-\alpha_r$")
    axes[1].axhline(0.0, color="0.6", linewidth=0.8)
    _finish(axes[1], "heading error [deg]", floor=0.1)
    axes[1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes


def _semilogy_errors(
    ax: Axes, runs: Mapping[str, SimulationResult], rms: Callable[[SimulationResult], float]
) -> None:
    """Each run's position error at the samples on a log axis, its RMS in the legend."""
    styles = ("-", "--", "-.", ":")
    for n, (name, res) in enumerate(runs.items()):
        label = f"{name} (RMS {format_length(rms(res))})"
        # an error of exactly zero (the start on the reference) has no place on a log axis
        err = res.position_error
        ax.semilogy(
            res.t, np.where(err > 0, err, np.nan), linestyle=styles[n % len(styles)], label=label
        )
    ax.set_xlabel("t [s]")
    _finish(ax, "position error [m]")


def plot_model_comparison(
    runs: Mapping[str, SimulationResult], fig: Figure | None = None
) -> tuple[Figure, Axes]:
    """Position error over time of several runs (e.g. the paper and the exact model), on a
    log scale so millimetres and centimetres show on one plot.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        Legend name to run.
    fig : Figure, optional
        Draw into this figure instead of a new pyplot figure.

    Returns
    -------
    (Figure, Axes)
    """
    fig = _figure(fig, figsize=(7.0, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    _semilogy_errors(ax, runs, lambda r: r.rms_position_error)
    ax.set_title("Tracking error of the prediction models")
    fig.tight_layout()
    return fig, ax


def plot_offset_free(
    without: SimulationResult,
    offset_free: SimulationResult,
    fig: Figure | None = None,
    *,
    rms_from: float = 0.0,
) -> tuple[Figure, Axes]:
    """Position error over time of the same run without and with offset-free tracking
    (``MpcConfig(offset_free=True)``), on a log scale; the legend gives each run's RMS over
    ``t >= rms_from``, marked by a vertical line when it is after the start.

    Parameters
    ----------
    without : SimulationResult
        The run with ``offset_free=False``.
    offset_free : SimulationResult
        The same run with ``offset_free=True``.
    fig : Figure, optional
        Draw into this figure instead of a new pyplot figure.
    rms_from : float
        Start [s] of the window the legend's RMS is taken over.

    Returns
    -------
    (Figure, Axes)
    """

    def rms(res: SimulationResult) -> float:
        err = res.position_error[res.t >= rms_from - 1e-9]
        return float(np.sqrt(np.mean(err**2))) if err.size else math.nan

    fig = _figure(fig, figsize=(7.0, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    runs = {"without offset-free": without, "offset-free": offset_free}
    _semilogy_errors(ax, runs, rms)
    if rms_from > without.t[0]:
        ax.axvline(rms_from, color="0.5", linewidth=0.8, linestyle=":")
    window = f", RMS over t ≥ {rms_from:g} s" if rms_from > without.t[0] else ""
    ax.set_title(f"Tracking error without and with offset-free tracking{window}")
    fig.tight_layout()
    return fig, ax


MAKERS: tuple[Callable[[SimulationResult, Figure | None], tuple[Figure, Any]], ...] = (
    plot_trajectory,
    plot_inputs_velocities,
    plot_currents_wheel_speeds,
    plot_orientation,
    plot_tracking_error,
)


def _formats(formats: str | Iterable[str]) -> list[str]:
    items = [formats] if isinstance(formats, str) else list(formats)
    out = []
    for f in items:
        name = str(f).lower().lstrip(".")
        if name not in FORMATS:
            raise _core.InvalidValueError(
                f"invalid `formats` = {f!r}: expected one of {', '.join(FORMATS)}"
            )
        if name not in out:
            out.append(name)
    if not out:
        raise _core.InvalidValueError("invalid `formats` = []: name at least one format")
    return out


def save_figures(
    res: SimulationResult,
    out_dir: str | os.PathLike[str],
    *,
    dpi: float = 110,
    formats: str | Iterable[str] = ("png",),
) -> list[Path]:
    """Writes figures 6–9 and the tracking-error figure into ``out_dir``.

    Parameters
    ----------
    res : SimulationResult
        The run to draw.
    out_dir : path
        Directory, created if needed.
    dpi : float
        Resolution of PNG files (SVG and PDF are vector files; it sets their raster parts).
    formats : str or iterable of str
        Any of ``"png"``, ``"svg"``, ``"pdf"``; every figure is written in each.

    Returns
    -------
    list of Path
        The files written, figure by figure, each in the order of ``formats``.

    Raises
    ------
    InvalidValueError
        If ``dpi`` is not a positive number or a format is unknown.
    """
    from matplotlib.figure import Figure

    if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not (0 < dpi <= 2400):
        raise _core.InvalidValueError(f"invalid `dpi` = {dpi!r}: must be in (0, 2400]")
    exts = _formats(formats)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for make, stem, size in zip(MAKERS, STEMS, SIZES, strict=True):
        # A bare Figure: no pyplot state, no GUI backend, nothing to close.
        fig, _ = make(res, Figure(figsize=size))
        for ext in exts:
            path = out / f"{stem}.{ext}"
            # No creation date in SVG and PDF, so a re-run writes the same file.
            meta = {"Date": None} if ext in ("svg", "pdf") else None
            fig.savefig(path, dpi=dpi, format=ext, metadata=meta)
            paths.append(path)
    return paths


# --- animation ---------------------------------------------------------------------------

#: Above this many frames an animation is thinned to it (every n-th sample).
MAX_FRAMES = 400


class _Progress:
    """A progress bar on stderr for runs that take longer than ``after_s``."""

    def __init__(self, total: int, enabled: bool | None, after_s: float = 1.0) -> None:
        self.total = total
        self.enabled = enabled
        self.after_s = after_s
        self.start = time.monotonic()
        self.tty = sys.stderr.isatty()
        self.shown = False
        self.last_line = -1.0

    def update(self, done: int) -> None:
        if self.enabled is False:
            return
        elapsed = time.monotonic() - self.start
        if self.enabled is None and elapsed < self.after_s:
            return
        if not self.tty and elapsed - self.last_line < 5.0 and done < self.total:
            return
        self.last_line = elapsed
        width = 30
        full = int(width * done / max(self.total, 1))
        bar = "#" * full + "." * (width - full)
        end = "" if self.tty else "\n"
        lead = "\r" if self.tty else ""
        print(
            f"{lead}animating [{bar}] {done}/{self.total} frames {elapsed:.0f} s",
            end=end,
            file=sys.stderr,
            flush=True,
        )
        self.shown = True

    def close(self) -> None:
        if self.shown and self.tty:
            print(file=sys.stderr)


def _robot_patches(ax: Axes, params: Any, scale: float) -> dict[str, Any]:
    from matplotlib.patches import FancyArrow, Polygon

    body = Polygon(np.zeros((4, 2)), closed=True, fc="C0", ec="k", alpha=0.55, zorder=5)
    wheels = [Polygon(np.zeros((4, 2)), closed=True, fc="0.15", ec="k", zorder=6) for _ in "LR"]
    ax.add_patch(body)
    for w in wheels:
        ax.add_patch(w)
    arrow = FancyArrow(0, 0, 1, 0, width=0.01, color="C3", zorder=7)
    ax.add_patch(arrow)
    return {"body": body, "wheels": wheels, "arrow": arrow, "scale": scale, "p": params}


def _rect(cx: float, cy: float, a: float, length: float, width: float) -> np.ndarray:
    """Corners of a rectangle centred at (cx, cy), ``length`` along heading ``a``."""
    c, s = math.cos(a), math.sin(a)
    pts = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * [length / 2, width / 2]
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(pts @ rot.T + [cx, cy])


def _place_robot(parts: dict[str, Any], x: float, y: float, a: float) -> None:
    p, k = parts["p"], parts["scale"]
    half_track = 0.5 * (p.lL + p.lR)
    # Point B lies on the axle, lL from the left wheel and lR from the right one; the body
    # reaches past the centre of gravity T (lT ahead of B).
    length = k * max(2.0 * (p.r + p.lT), 2.2 * p.r)
    width = k * 1.6 * half_track
    ahead = k * p.lT
    c, s = math.cos(a), math.sin(a)
    parts["body"].set_xy(_rect(x + ahead * c, y + ahead * s, a, length, width))
    # The left wheel is on the left of the heading: (-sin a, cos a) from B.
    for wheel, off in zip(parts["wheels"], (k * p.lL, -k * p.lR), strict=True):
        wx, wy = x - off * s, y + off * c
        wheel.set_xy(_rect(wx, wy, a, k * 2 * p.r, k * 0.35 * p.r))
    arrow_len = 0.9 * length
    parts["arrow"].set_data(
        x=x, y=y, dx=arrow_len * c, dy=arrow_len * s, width=0.08 * width, head_width=0.3 * width
    )


def check_animation_path(path: str | os.PathLike[str]) -> str:
    """The format of an animation written to ``path``, ``"gif"`` or ``"mp4"``, once its
    writer is known to be there (Pillow, ffmpeg on ``PATH``): the check :func:`animate`
    makes first, for a caller to make before the run it animates.

    Raises
    ------
    InvalidValueError
        If the suffix is not ``.gif`` or ``.mp4``, or ``.mp4`` is asked for without ffmpeg.
    """
    from matplotlib import animation

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix == ".gif":
        try:
            import PIL  # noqa: F401
        except ImportError as e:  # pragma: no cover - Pillow is a dependency
            raise _core.InvalidValueError(
                f"invalid `path` = {str(out)!r}: GIF needs Pillow (pip install pillow)"
            ) from e
        return "gif"
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise _core.InvalidValueError(
                f"invalid `path` = {str(out)!r}: MP4 needs ffmpeg on PATH; write a .gif instead"
            )
        return "mp4"
    raise _core.InvalidValueError(f"invalid `path` = {str(out)!r}: the suffix must be .gif or .mp4")


#: Height of an animation's frame [in]; at the default 100 dpi its long side is at least
#: 840 px.
ANIMATION_HEIGHT_IN = 8.4


def animation_figure(
    res: SimulationResult, robot_scale: float | None = None
) -> tuple[Figure, Axes, dict[str, Any], Any, Any, Any]:
    """The figure :func:`animate` draws its frames on: the path's axes fill the frame
    (the limits widen to the frame's shape), the robot drawn large enough to be seen.
    Returns the figure, the axes, the robot's patches, the trail, the target marker and
    the text above the axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ref = _reference_points(res, _fine_times(res, to_end=True))
    ref_xy = res.reference[:, :2] if ref is None else ref[:, :2]
    xy = np.vstack([ref_xy, res.state[:, 4:6]])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    extent = float(max(hi - lo))
    p = res.params if res.plant_params is None else res.plant_params
    width = 0.8 * (p.lL + p.lR)  # the body's width, see _place_robot
    scale = robot_scale if robot_scale is not None else max(1.0, 0.08 * extent / width)
    pad = 0.05 * extent + scale * width
    lo, hi = lo - pad, hi + pad
    # A frame shaped like the path, within bounds a title and legend fit in; the axes fill
    # it, their limits widened to its shape.
    ratio = float(np.clip((hi[0] - lo[0]) / (hi[1] - lo[1]), 0.75, 1.6))
    size = (ANIMATION_HEIGHT_IN * ratio * 0.92, ANIMATION_HEIGHT_IN)
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    left, right, bottom, top = 0.12, 0.97, 0.11, 0.88
    fig.subplots_adjust(left=left, right=right, top=top, bottom=bottom)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(ref_xy[:, 0], ref_xy[:, 1], label="reference", **{**REF, "zorder": 2})
    # the limits widened about the path's centre to the axes' shape, at equal scales
    box = size[0] * (right - left) / (size[1] * (top - bottom))
    span = np.maximum(hi - lo, [(hi[1] - lo[1]) * box, (hi[0] - lo[0]) / box])
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - 0.5 * span[0], mid[0] + 0.5 * span[0])
    ax.set_ylim(mid[1] - 0.5 * span[1], mid[1] + 0.5 * span[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    (trail,) = ax.plot([], [], color="C0", linewidth=1.6, label="robot's trail", zorder=3)
    (target,) = ax.plot(
        [], [], "x", color="C3", markersize=6, mew=1.5, label="reference point", zorder=4
    )
    parts = _robot_patches(ax, p, scale)
    fig.legend(loc="lower center", ncol=3, fontsize="small", frameon=False)
    shown = f", robot drawn {scale:.0f}x larger" if scale > 1.5 else ""
    fig.suptitle(f"{res.config.model} model, N = {res.config.N}{shown}", fontsize="medium")
    info = ax.set_title("", fontsize="small", family="monospace")
    return fig, ax, parts, trail, target, info


def animate(
    res: SimulationResult,
    path: str | os.PathLike[str],
    *,
    fps: float | None = None,
    dpi: float = 100,
    robot_scale: float | None = None,
    progress: bool | None = None,
) -> Path:
    """Writes the run as an animation: the robot's body, wheels and heading moving along the
    reference, with its trail and the reference point it tracks.

    Parameters
    ----------
    res : SimulationResult
        The run to animate; one frame per sample (long runs use every n-th sample, at most
        :data:`MAX_FRAMES` frames).
    path : path
        ``.gif`` (written with Pillow) or ``.mp4`` (needs ``ffmpeg`` on ``PATH``).
    fps : float, optional
        Frames per second (rounded to a whole number); by default the animation plays in
        real time (capped at 30 fps).
    dpi : float
        Resolution; the frame is :data:`ANIMATION_HEIGHT_IN` inches high (840 px at the
        default 100 dpi), its width follows the path's shape.
    robot_scale : float, optional
        How much larger than life the robot is drawn; by default enough to be seen at the
        path's scale (the title gives the factor).
    progress : bool, optional
        Show a progress bar on stderr; by default only when writing takes over a second.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InvalidValueError
        If the suffix is not ``.gif`` or ``.mp4``, ``.mp4`` is asked for without ffmpeg, or
        ``fps``, ``dpi`` or ``robot_scale`` is not a positive number.
    """
    from matplotlib import animation

    out = Path(path)
    for name, v in (("fps", fps), ("dpi", dpi), ("robot_scale", robot_scale)):
        if v is not None and (
            isinstance(v, bool) or not isinstance(v, int | float) or not (0 < v < 1e4)
        ):
            raise _core.InvalidValueError(f"invalid `{name}` = {v!r}: must be a positive number")
    step = max(1, math.ceil(len(res) / MAX_FRAMES))
    frames = list(range(0, len(res), step))
    if frames[-1] != len(res) - 1:
        frames.append(len(res) - 1)
    rate = max(1, round(fps if fps is not None else min(30.0, 1.0 / (res.config.T * step))))
    writer: animation.AbstractMovieWriter
    if check_animation_path(out) == "gif":
        writer = animation.PillowWriter(fps=rate)
    else:
        writer = animation.FFMpegWriter(fps=rate)

    fig, _, parts, trail, target, info = animation_figure(res, robot_scale)
    bar = _Progress(len(frames), progress)
    err = res.position_error
    out.parent.mkdir(parents=True, exist_ok=True)
    with writer.saving(fig, str(out), dpi):
        for n, k in enumerate(frames):
            trail.set_data(res.state[: k + 1, 4], res.state[: k + 1, 5])
            target.set_data([res.reference[k, 0]], [res.reference[k, 1]])
            _place_robot(parts, *res.state[k, 4:7])
            info.set_text(
                f"t = {res.t[k]:5.2f} s  error {format_length(float(err[k])):>8}\n"
                f"u = [{res.u[k, 0]:.2f}, {res.u[k, 1]:.2f}]"
            )
            writer.grab_frame()
            bar.update(n + 1)
    bar.close()
    return out
