"""Figures 6-9: what they draw, and that they never call show()."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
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


def test_fig6_trajectory(paper_run: dd.SimulationResult) -> None:
    fig, ax = plotting.plot_trajectory(paper_run)
    got = lines(ax)
    np.testing.assert_array_equal(got["simulated"], paper_run.state[:, 4:6])
    np.testing.assert_array_equal(got["reference"], paper_run.reference[:, :2])
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    plt.close(fig)


def test_fig7_inputs_and_velocities(paper_run: dd.SimulationResult) -> None:
    fig, axes = plotting.plot_inputs_velocities(paper_run)
    assert axes.shape == (3,)
    u = lines(axes[0])
    np.testing.assert_array_equal(u["$u_L$"][:, 1], paper_run.u[:, 0])
    np.testing.assert_array_equal(u["$u_{R,r}$ (feed-forward)"][:, 1], paper_run.u_reference[:, 1])
    v = lines(axes[1])
    np.testing.assert_array_equal(v["$v_r$"][:, 1], paper_run.velocity_reference[:, 0])
    np.testing.assert_array_equal(v["$v$"][:, 1], paper_run.velocity[:, 0])
    w = lines(axes[2])
    np.testing.assert_array_equal(w[r"$\omega_r$"][:, 1], paper_run.velocity_reference[:, 1])
    plt.close(fig)


def test_fig8_currents_and_wheel_speeds(params: dd.RobotParams) -> None:
    res = dd.simulate(params, dd.MpcConfig(max_current=4.0), dd.trajectory.paper_s_curve())
    fig, axes = plotting.plot_currents_wheel_speeds(res)
    cur, speed = lines(axes[0]), lines(axes[1])
    np.testing.assert_array_equal(cur["$i_R$"][:, 1], res.state[:, 1])
    np.testing.assert_array_equal(cur["limit"][:, 1], [4.0, 4.0])
    np.testing.assert_array_equal(speed[r"$\omega_L$"][:, 1], res.state[:, 2])
    plt.close(fig)


def test_fig9_orientation(paper_run: dd.SimulationResult) -> None:
    fig, ax = plotting.plot_orientation(paper_run)
    got = lines(ax)
    np.testing.assert_array_equal(got[r"$\alpha$ (simulated)"][:, 1], paper_run.state[:, 6])
    np.testing.assert_array_equal(got[r"$\alpha_r$ (reference)"][:, 1], paper_run.reference[:, 2])
    plt.close(fig)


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
