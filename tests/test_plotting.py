"""Figures 6-9: what they draw, and that they never call show()."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

import ddmpc_rs as dd
from ddmpc_rs import plotting


@pytest.fixture(autouse=True)
def no_show(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*_: object, **__: object) -> None:
        raise AssertionError("show() called")

    monkeypatch.setattr(plt, "show", boom)


def lines(ax: "matplotlib.axes.Axes") -> dict[str, np.ndarray]:
    return {str(line.get_label()): np.asarray(line.get_xydata()) for line in ax.get_lines()}


def s_curve_reference(t: np.ndarray) -> dict[str, np.ndarray]:
    """The paper's S and its reference robot, eqs (14)-(16), by hand."""
    xd, yd = 2 * np.cos(2 * t), -5 * np.sin(t)
    xdd, ydd = -4 * np.sin(2 * t), -5 * np.cos(t)
    return {
        "x": np.sin(2 * t),
        "y": 5 * np.cos(t),
        "v": np.hypot(xd, yd),
        "omega": (xd * ydd - yd * xdd) / (xd**2 + yd**2),
        "alpha": np.unwrap(np.arctan2(yd, xd)),
    }


def test_fig6_trajectory(paper_run: dd.SimulationResult) -> None:
    fig, ax = plotting.plot_trajectory(paper_run)
    got = lines(ax)
    np.testing.assert_array_equal(got["simulated"], paper_run.state[:, 4:6])
    ref = got["reference"]
    # A smooth curve: many more points than samples, on the S (y = 5 cos t, x = sin 2t),
    # from its start to its end at t = pi.
    assert ref.shape[0] >= 20 * len(paper_run)
    t = np.arccos(np.clip(ref[:, 1] / 5, -1, 1))
    np.testing.assert_allclose(ref[:, 0], np.sin(2 * t), atol=1e-7)
    np.testing.assert_allclose(ref[[0, -1]], [[0, 5], [0, -5]], atol=1e-9)
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert "RMS error 12.3 mm" in ax.get_title()
    plt.close(fig)


def test_fig6_closes_the_circles_lap(params: dd.RobotParams) -> None:
    # One lap (4.19 s) sampled at 0.1 s ends at 4.1 s; the drawn reference still closes.
    res = dd.simulate(params, dd.MpcConfig(), dd.trajectory.circle(radius=1.5))
    fig, ax = plotting.plot_trajectory(res)
    ref = lines(ax)["reference"]
    np.testing.assert_allclose(ref[0], ref[-1], atol=1e-9)
    np.testing.assert_allclose(np.hypot(ref[:, 0], ref[:, 1]), 1.5, rtol=1e-12)
    # A perfect start leaves 1e-12 m of round-off: shown as "< 1 µm", not "0.0 mm" or "1e-12".
    assert res.rms_position_error < 1e-9
    assert "RMS error < 1 µm" in ax.get_title() and "e-" not in ax.get_title()
    plt.close(fig)


def test_fig7_inputs_and_velocities(paper_run: dd.SimulationResult) -> None:
    fig, axes = plotting.plot_inputs_velocities(paper_run)
    assert axes.shape == (3,)
    u = lines(axes[0])
    np.testing.assert_array_equal(u["$u_L$"][:, 1], paper_run.u[:, 0])
    np.testing.assert_array_equal(u["$u_{R,r}$ (feed-forward)"][:, 1], paper_run.u_reference[:, 1])
    styles = {
        str(line.get_label()): (line.get_linestyle(), line.get_color())
        for line in axes[0].get_lines()
    }
    drawn = [
        styles[k]
        for k in ("$u_L$", "$u_R$", "$u_{L,r}$ (feed-forward)", "$u_{R,r}$ (feed-forward)")
    ]
    assert len(set(drawn)) == 4  # four lines, four looks
    v = lines(axes[1])
    tv = v["$v_r$"][:, 0]
    assert tv.size >= 20 * len(paper_run)
    exact = s_curve_reference(tv)
    np.testing.assert_allclose(v["$v_r$"][:, 1], exact["v"], rtol=1e-9)
    np.testing.assert_array_equal(v["$v$ (samples)"][:, 1], paper_run.velocity[:, 0])
    w = lines(axes[2])
    np.testing.assert_allclose(w[r"$\omega_r$"][:, 1], exact["omega"], rtol=1e-8, atol=1e-9)
    plt.close(fig)


def test_fig8_draws_the_current_between_samples(params: dd.RobotParams) -> None:
    res = dd.simulate(params, dd.MpcConfig(max_current=4.0), dd.trajectory.paper_s_curve())
    fig, axes = plotting.plot_currents_wheel_speeds(res)
    cur, speed = lines(axes[0]), lines(axes[1])
    t_fine, i_fine = res.currents_between_samples()
    np.testing.assert_array_equal(cur["$i_R$"], np.column_stack([t_fine, i_fine[:, 1]]))
    # The drawn curve shows the peak the samples miss, above the limit.
    peak = max(np.abs(cur["$i_L$"][:, 1]).max(), np.abs(cur["$i_R$"][:, 1]).max())
    assert peak == pytest.approx(res.peak_current_between_samples, rel=1e-9)
    assert res.peak_current_between_samples > 4.3 > res.peak_current
    np.testing.assert_array_equal(cur["limit"][:, 1], [4.0, 4.0])
    np.testing.assert_array_equal(speed[r"$\omega_L$"][:, 1], res.state[:, 2])
    assert "between samples" in axes[0].get_title()
    plt.close(fig)


def test_fig9_orientation(paper_run: dd.SimulationResult) -> None:
    fig, ax = plotting.plot_orientation(paper_run)
    got = lines(ax)
    np.testing.assert_array_equal(got[r"$\alpha$ (simulated)"][:, 1], paper_run.state[:, 6])
    ref = got[r"$\alpha_r$ (reference)"]
    np.testing.assert_allclose(ref[:, 1], s_curve_reference(ref[:, 0])["alpha"], atol=1e-9)
    plt.close(fig)


def test_tracking_error_figure(paper_run: dd.SimulationResult) -> None:
    fig, axes = plotting.plot_tracking_error(paper_run)
    err = np.hypot(
        paper_run.state[:, 4] - paper_run.reference[:, 0],
        paper_run.state[:, 5] - paper_run.reference[:, 1],
    )
    got = lines(axes[0])
    np.testing.assert_allclose(got["position error"][:, 1], err * 1e3, rtol=1e-12)
    heading = lines(axes[1])[r"$\alpha-\alpha_r$"][:, 1]
    diff = paper_run.state[:, 6] - paper_run.reference[:, 2]
    np.testing.assert_allclose(heading, np.degrees(diff), atol=1e-9)  # small: no wrap
    plt.close(fig)


@pytest.mark.parametrize(
    ("x", "text"),
    [
        (0.0123, "12.3 mm"),
        (0.00083, "830 µm"),
        (1.347, "1.35 m"),
        (4.2e-6, "4.2 µm"),
        (4.8e-13, "< 1 µm"),
        (-3e-9, "< 1 µm"),
        (0.0, "0 m"),
    ],
)
def test_format_length(x: float, text: str) -> None:
    assert plotting.format_length(x) == text


def test_draw_into_given_figure_and_save(paper_run: dd.SimulationResult, tmp_path: Path) -> None:
    fig = plt.figure()
    same, _ = plotting.plot_orientation(paper_run, fig)
    assert same is fig
    plt.close(fig)
    before = plt.get_fignums()
    paths = plotting.save_figures(paper_run, tmp_path / "figs")
    assert [p.name for p in paths] == list(plotting.FILENAMES)
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert plt.get_fignums() == before  # the writer leaves no pyplot figures open


def test_save_figures_formats_and_dpi(paper_run: dd.SimulationResult, tmp_path: Path) -> None:
    from PIL import Image

    paths = plotting.save_figures(paper_run, tmp_path, dpi=50, formats=["svg", "png", "pdf"])
    assert [p.name for p in paths[:3]] == [
        "fig6_trajectory.svg",
        "fig6_trajectory.png",
        "fig6_trajectory.pdf",
    ]
    assert len(paths) == 3 * len(plotting.STEMS)
    heads = {p.suffix: p.read_bytes()[:400] for p in paths}
    assert heads[".png"].startswith(b"\x89PNG") and heads[".pdf"].startswith(b"%PDF")
    assert b"<svg" in heads[".svg"]
    # 5.5 x 6 inches at 50 dpi, at 200 dpi four times as many pixels each way
    with Image.open(tmp_path / "fig6_trajectory.png") as im:
        assert im.size == (275, 300)
    plotting.save_figures(paper_run, tmp_path / "hi", dpi=200, formats="png")
    with Image.open(tmp_path / "hi" / "fig6_trajectory.png") as im:
        assert im.size == (1100, 1200)
    for bad, field in (({"formats": "jpg"}, "`formats`"), ({"dpi": 0}, "`dpi`")):
        with pytest.raises(dd.InvalidValueError, match=field):
            plotting.save_figures(paper_run, tmp_path / "bad", **bad)  # type: ignore[arg-type]


def test_animation_gif(
    paper_run: dd.SimulationResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from PIL import Image, ImageChops

    path = plotting.animate(paper_run, tmp_path / "run.gif", dpi=40, progress=True)
    assert "animating [" in capsys.readouterr().err
    with Image.open(path) as im:
        assert im.n_frames == len(paper_run)  # one frame per sample
        assert im.info["duration"] == 100  # real time: T = 0.1 s per frame
        im.seek(0)
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        last = im.convert("RGB")
    # The robot moved and left its trail: the frames differ over a large area.
    diff = np.asarray(ImageChops.difference(first, last).convert("L")) > 40
    assert diff.sum() > 300


def test_animation_thins_long_runs_and_checks_its_path(
    paper_run: dd.SimulationResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib import animation
    from PIL import Image

    monkeypatch.setattr(plotting, "MAX_FRAMES", 8)
    path = plotting.animate(paper_run, tmp_path / "short.gif", dpi=30, progress=False)
    with Image.open(path) as im:
        assert im.n_frames == 9  # every 4th of 32 samples, and the last one
    with pytest.raises(dd.InvalidValueError, match=r"suffix must be \.gif or \.mp4"):
        plotting.animate(paper_run, tmp_path / "run.avi")
    with pytest.raises(dd.InvalidValueError, match="`fps`"):
        plotting.animate(paper_run, tmp_path / "run.gif", fps=-1)
    if animation.writers.is_available("ffmpeg"):
        out = plotting.animate(paper_run, tmp_path / "run.mp4", dpi=40, progress=False)
        assert out.stat().st_size > 1000
    else:
        with pytest.raises(dd.InvalidValueError, match="needs ffmpeg"):
            plotting.animate(paper_run, tmp_path / "run.mp4")


def test_model_comparison_plots_each_runs_error(paper_run: dd.SimulationResult) -> None:
    s_curve = dd.trajectory.paper_s_curve()
    exact = dd.simulate(dd.RobotParams(), dd.MpcConfig(model="exact"), s_curve)
    fig, ax = plotting.plot_model_comparison({"paper": paper_run, "exact": exact})
    got = {k.split(" (")[0]: v for k, v in lines(ax).items()}
    assert set(got) == {"paper", "exact"}
    for name, run in (("paper", paper_run), ("exact", exact)):
        err = np.hypot(run.state[:, 4] - run.reference[:, 0], run.state[:, 5] - run.reference[:, 1])
        np.testing.assert_allclose(got[name][1:, 1], err[1:], rtol=1e-12)
    assert ax.get_yscale() == "log"
    # the exact model's error is well below the paper model's over the run
    assert np.median(got["exact"][1:, 1]) < 0.2 * np.median(got["paper"][1:, 1])
    plt.close(fig)


def test_offset_free_figure_plots_both_runs_errors() -> None:
    p = dd.RobotParams()
    # every other parameter +20 %, the rest -20 % (as the README's figure), 20 s of the circle
    names = p.QUANTITIES
    factors = np.resize([1.2, 0.8], len(names))
    plant = p.replace(**{n: getattr(p, n) * f for n, f in zip(names, factors, strict=True)})
    circle = dd.trajectory.circle(1.0, 0.5, duration=20.0)
    runs = {
        on: dd.simulate(p, dd.MpcConfig(model="exact", offset_free=on), circle, plant_params=plant)
        for on in (False, True)
    }
    fig, ax = plotting.plot_offset_free(runs[False], runs[True], rms_from=10.0)
    got = {k.split(" (")[0]: v for k, v in lines(ax).items() if not k.startswith("_")}
    assert set(got) == {"without offset-free", "offset-free"}
    for name, on in (("without offset-free", False), ("offset-free", True)):
        run = runs[on]
        err = np.hypot(run.state[:, 4] - run.reference[:, 0], run.state[:, 5] - run.reference[:, 1])
        np.testing.assert_allclose(got[name][:, 0], run.t)
        np.testing.assert_allclose(got[name][1:, 1], err[1:], rtol=1e-12)
        rms = np.sqrt(np.mean(err[run.t >= 10.0 - 1e-9] ** 2))
        # the legend carries the window's RMS, computed here by numpy
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert f"{name} (RMS {plotting.format_length(rms)})" in legend
    assert ax.get_yscale() == "log"
    # the estimate removes the standing error the plant's asymmetry leaves
    late = runs[True].t >= 10.0
    assert np.max(got["offset-free"][late, 1]) < 0.1 * np.min(got["without offset-free"][late, 1])
    plt.close(fig)


def test_axes_stay_plain_when_the_error_is_round_off(params: dd.RobotParams) -> None:
    from matplotlib.figure import Figure

    # the nominal circle: the error, the speeds and the currents are constant to 1e-12
    res = dd.simulate(params, dd.MpcConfig(), dd.trajectory.circle(radius=1.5))
    assert res.max_position_error < 1e-9
    for make, size in zip(plotting.MAKERS, plotting.SIZES, strict=True):
        fig, axes = make(res, Figure(figsize=size))
        fig.canvas.draw()
        for ax in np.atleast_1d(axes):
            for axis in (ax.xaxis, ax.yaxis):
                assert axis.get_offset_text().get_text() == "", (make.__name__, ax.get_ylabel())
            labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
            assert len(set(labels)) == len(labels) >= 2, (make.__name__, labels)
    fig, axes = plotting.plot_tracking_error(res, Figure())
    texts = [t.get_text() for t in axes[0].texts]
    assert "error < 1 µm throughout" in texts
    assert "< 1 µm" in axes[0].get_title()


def test_animation_is_800_px_and_its_axes_fill_the_frame(
    paper_run: dd.SimulationResult,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    from PIL import Image

    monkeypatch.setattr(plotting, "MAX_FRAMES", 2)
    path = plotting.animate(paper_run, tmp_path / "s.gif", progress=False)
    with Image.open(path) as im:
        assert max(im.size) >= 800, im.size
    assert not caplog.records  # no "Ignoring fixed y limits" from matplotlib
    # the S is five times as tall as wide: its axes still fill the frame's width
    fig, ax, parts, *_ = plotting.animation_figure(paper_run)
    fig.canvas.draw()
    box = ax.get_position()
    assert box.width > 0.8 and box.height > 0.75
    # the robot: at least 2 % of the frame's long side
    plotting._place_robot(parts, *paper_run.state[0, 4:7])
    body = parts["body"].get_window_extent()
    assert max(body.width, body.height) > 0.02 * max(fig.bbox.width, fig.bbox.height)


def sweep_table() -> pd.DataFrame:
    return dd.sweep(
        dd.RobotParams(),
        dd.MpcConfig(),
        "circle",
        samples=3,
        perturb=0.0,
        seed=0,
        t_end=1.0,
        grid={"N": [5, 8]},
    )


def test_sweep_figures_keep_their_titles_whole(paper_run: dd.SimulationResult) -> None:
    from ddmpc_rs import sweep_plots

    table = sweep_table()
    inputs = ["trajectory", "N"]
    rms_fig, rms_ax = sweep_plots.plot_ecdf(table, "rms_position_error_m", "RMS [m]", inputs)
    rms_ax.set_title("RMS position error of 6 runs")  # as save_sweep_figures does: after
    figures = [
        (rms_fig, rms_ax.title),
        (lambda f, a: (f, a.title))(*sweep_plots.plot_peak_current(table, inputs)),
    ]
    worst, _ = sweep_plots.plot_worst_run(paper_run, "Worst run 0 of 6: RMS error 12 mm")
    figures.append((worst, worst._suptitle))
    for fig, title in figures:
        fig.canvas.draw()
        box = title.get_window_extent()
        assert title.get_text()
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1, title.get_text()
        assert fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1, title.get_text()
        plt.close(fig)
    # errors at round-off (nominal robots on the circle): no offset on the axis
    assert table["rms_position_error_m"].max() < 1e-9
    fig, ax = sweep_plots.plot_ecdf(
        table, "rms_position_error_m", "RMS [m]", inputs, round_off=(1e-6, "1 µm")
    )
    fig.canvas.draw()
    assert ax.xaxis.get_offset_text().get_text() == ""
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "1 µm"]
    assert "every run < 1 µm" in [t.get_text() for t in ax.texts]
    circle = dd.simulate(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.circle(radius=1.5))
    fig, (_, err) = sweep_plots.plot_worst_run(circle, "a nominal run")
    fig.canvas.draw()
    assert err.yaxis.get_offset_text().get_text() == ""
    assert "error < 1 µm throughout" in [t.get_text() for t in err.texts]
    plt.close(fig)
    plt.close(fig)
