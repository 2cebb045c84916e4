"""`ddmpc simulate`: files, CSV rows equal to simulate's arrays, JSON, errors."""

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs import cli
from ddmpc_rs.plotting import FILENAMES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def ddmpc(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("ddmpc")
    cmd = [exe] if exe else [sys.executable, "-m", "ddmpc_rs.cli"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def column(header: list[str], rows: list[list[str]], *names: str) -> np.ndarray:
    idx = [header.index(n) for n in names]
    return np.array([[float(r[i]) for i in idx] for r in rows])


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    cwd = tmp_path_factory.mktemp("cli")
    p = ddmpc("simulate", cwd=cwd)
    assert p.returncode == 0, p.stderr
    return cwd / "ddmpc-out", p.stdout


def test_default_out_dir_has_four_pngs_and_csv(default_run: tuple[Path, str]) -> None:
    out, stdout = default_run
    for name in FILENAMES:
        data = (out / name).read_bytes()
        assert len(data) > 10_000 and data.startswith(PNG_MAGIC), name
        w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert w > 300 and h > 300
    assert (out / "run.csv").stat().st_size > 0
    assert "rms position error" in stdout and "ddmpc-out/fig6_trajectory.png" in stdout


def test_csv_rows_equal_simulate(
    default_run: tuple[Path, str], paper_run: dd.SimulationResult
) -> None:
    header, rows = read_csv(default_run[0] / "run.csv")
    assert header == list(dd.CSV_COLUMNS)
    assert len(rows) == len(paper_run)
    r = paper_run
    np.testing.assert_array_equal(column(header, rows, "t")[:, 0], r.t)
    np.testing.assert_array_equal(
        column(header, rows, "iL", "iR", "wL", "wR", "x", "y", "alpha"), r.state
    )
    np.testing.assert_array_equal(column(header, rows, "uL", "uR"), r.u)
    np.testing.assert_array_equal(column(header, rows, "x_r", "y_r", "alpha_r"), r.reference)
    np.testing.assert_array_equal(column(header, rows, "uL_r", "uR_r"), r.u_reference)
    np.testing.assert_array_equal(column(header, rows, "v_r", "omega_r"), r.velocity_reference)
    np.testing.assert_array_equal(column(header, rows, "v", "omega"), r.velocity)
    assert [row[header.index("status")] for row in rows] == list(r.status)
    assert np.all(column(header, rows, "solve_time_us") > 0)  # wall time: differs per run


def test_printed_metrics_match(
    default_run: tuple[Path, str], paper_run: dd.SimulationResult
) -> None:
    stdout = default_run[1]
    line = next(x for x in stdout.splitlines() if x.startswith("rms position error"))
    assert float(line.split()[-2]) == pytest.approx(paper_run.rms_position_error, abs=5e-5)
    saved = json.loads((default_run[0] / "metrics.json").read_text())
    assert saved["rms_position_error_m"] == paper_run.rms_position_error


def test_json_and_options(tmp_path: Path) -> None:
    out = tmp_path / "o"
    p = ddmpc(
        "simulate",
        "--json",
        "--out",
        str(out),
        "--max-current",
        "4",
        "--horizon",
        "8",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    for key in (
        "rms_position_error_m",
        "max_position_error_m",
        "u_min",
        "u_max",
        "median_solve_time_us",
    ):
        assert isinstance(m[key], float), key
    assert m["N"] == 8 and m["max_current"] == 4.0
    assert m["peak_current_a"] <= 4.04 and 0 <= m["u_min"] <= m["u_max"] <= 1
    want = dd.simulate(
        dd.RobotParams(), dd.MpcConfig(N=8, max_current=4.0), dd.trajectory.paper_s_curve()
    )
    assert m["rms_position_error_m"] == want.rms_position_error
    assert sorted(p.name for p in out.iterdir()) == sorted([*FILENAMES, "metrics.json", "run.csv"])


def test_params_file_and_t_end(tmp_path: Path) -> None:
    toml = tmp_path / "robot.toml"
    toml.write_text("[robot]\nm = 2.5\nkv = 0.6\n")
    p = ddmpc(
        "simulate",
        "--params",
        str(toml),
        "--t-end",
        "2.0",
        "--no-figures",
        "--json",
        "--model",
        "exact",
        "--out",
        "o",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    header, rows = read_csv(tmp_path / "o" / "run.csv")
    want = dd.simulate(
        dd.RobotParams(m=2.5, kv=0.6),
        dd.MpcConfig(model="exact"),
        dd.trajectory.paper_s_curve(),
        t_end=2.0,
    )
    assert len(rows) == 21
    np.testing.assert_array_equal(column(header, rows, "x", "y"), want.state[:, 4:6])
    assert not (tmp_path / "o" / FILENAMES[0]).exists()


@pytest.mark.parametrize("name", sorted(cli.TRAJECTORIES))
def test_every_trajectory_runs(name: str, tmp_path: Path) -> None:
    assert (
        cli.main(
            ["simulate", "--trajectory", name, "--no-figures", "--json", "--out", str(tmp_path)]
        )
        == 0
    )
    header, rows = read_csv(tmp_path / "run.csv")
    err = column(header, rows, "x", "y") - column(header, rows, "x_r", "y_r")
    assert math.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.02


def test_long_circle_with_between_samples(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(
        [
            "simulate",
            "--trajectory",
            "circle",
            "--t-end",
            "12",
            "--max-current",
            "1",
            "--current-limit-between-samples",
            "--max-du",
            "0.05",
            "--no-figures",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    m = json.loads(capsys.readouterr().out)
    assert m["steps"] == 121


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--horizon", "0"], "`N` = 0"),
        (["--t-end", "50"], "`t_end` = 50"),
        (["--max-current", "-1"], "`max_current` = -1"),
        (["--current-limit-between-samples"], "`current_limit_between_samples`"),
        (["--params", "missing.toml"], "missing.toml"),
        (["--dpi", "0"], "`dpi` = 0"),
        (["--animate", "run.avi"], "suffix must be .gif or .mp4"),
    ],
)
def test_bad_options_exit_2_with_message(args: list[str], text: str, tmp_path: Path) -> None:
    p = ddmpc("simulate", "--out", "o", *args, cwd=tmp_path)
    assert p.returncode == 2
    assert text in p.stderr and "Traceback" not in p.stderr


def test_long_run_shows_progress(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cli, "PROGRESS_AFTER_S", 0.0)  # every run counts as long
    # Long enough (3001 steps, N = 40) that the worker is still running when first checked.
    args = ["simulate", "--trajectory", "circle", "--t-end", "300", "--horizon", "40"]
    assert cli.main([*args, "--no-figures", "--json", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert "simulating 3001 steps" in captured.err
    assert "simulated 3001 steps" in captured.err
    assert json.loads(captured.out)["steps"] == 3001  # stdout stays one JSON object


def test_version(tmp_path: Path) -> None:
    p = ddmpc("--version", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.strip() == f"ddmpc {dd.__version__}"
    assert dd.__version__.count(".") == 2


def test_formats_dpi_and_animation(tmp_path: Path) -> None:
    from PIL import Image

    p = ddmpc(
        "simulate",
        *("--format", "svg", "--format", "pdf", "--format", "png", "--dpi", "60"),
        *("--animate", "--out", "o"),
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    out = tmp_path / "o"
    stems = [Path(f).stem for f in FILENAMES]
    want = {f"{s}.{ext}" for s in stems for ext in ("svg", "pdf", "png")}
    assert want | {"animation.gif", "run.csv", "metrics.json"} == {f.name for f in out.iterdir()}
    assert (out / "fig6_trajectory.pdf").read_bytes().startswith(b"%PDF")
    with Image.open(out / "fig6_trajectory.png") as im:
        assert im.size == (330, 360)  # 5.5 x 6 inches at 60 dpi
    with Image.open(out / "animation.gif") as im:
        assert im.n_frames == 32
    assert "wrote o/animation.gif" in p.stdout


def test_circle_runs_a_closed_lap(tmp_path: Path) -> None:
    code = cli.main(["simulate", "--trajectory", "circle", "--no-figures", "--out", str(tmp_path)])
    assert code == 0
    header, rows = read_csv(tmp_path / "run.csv")
    xy = column(header, rows, "x_r", "y_r")
    # The lap (2 pi / 1.5 s) ends between two samples: the run goes on to the next one, so
    # the last reference point is past the first (0.1 s before the end, it would stop short).
    lap = 2 * math.pi / 1.5
    assert float(rows[-1][header.index("t")]) == pytest.approx(math.ceil(lap / 0.1) * 0.1)
    angle = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    assert angle[-1] - angle[0] >= 2 * math.pi


def test_offset_free_without_currents_from_the_schema_options(tmp_path: Path) -> None:
    args = ("--offset-free", "--measured", "no_currents", "--model", "exact")
    p = ddmpc(
        "simulate", "--json", "--no-figures", "--out", str(tmp_path / "o"), *args, cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert (m["offset_free"], m["measured"], m["model"]) == (True, "no_currents", "exact")
    cfg = dd.MpcConfig(model="exact", offset_free=True, measured="no_currents")
    want = dd.simulate(dd.RobotParams(), cfg, dd.trajectory.paper_s_curve())
    assert m["rms_position_error_m"] == want.rms_position_error
    # the estimator changes the run: not the paper controller's answer
    plain = dd.simulate(
        dd.RobotParams(), dd.MpcConfig(model="exact"), dd.trajectory.paper_s_curve()
    )
    assert m["rms_position_error_m"] != plain.rms_position_error
    assert m["fallback_steps"] == 0 and 0 <= m["u_min"] <= m["u_max"] <= 1
    text = ddmpc("simulate", "--no-figures", "--out", str(tmp_path / "t"), *args, cwd=tmp_path)
    assert text.returncode == 0, text.stderr
    assert "offset-free True, measured no_currents" in text.stdout
    # the wrong choice is named with the choices the schema gives
    bad = ddmpc("simulate", "--measured", "currents", cwd=tmp_path)
    assert bad.returncode == 2 and "no_currents" in bad.stderr


def test_the_readmes_circle_example_shows_an_error(tmp_path: Path) -> None:
    # the README's example: the circle from 0.3 m and 0.3 rad off the reference
    args = ["simulate", "--trajectory", "circle", "--initial-offset", "0.3,0,0.3"]
    p = ddmpc(*args, "--json", "--no-figures", "--out", "o", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    lap = dd.trajectory.circle(duration=math.ceil(2 * math.pi / 1.5 / 0.1 - 1e-9) * 0.1)
    want = dd.simulate(dd.RobotParams(), dd.MpcConfig(), lap, initial_offset=(0.3, 0.0, 0.3))
    assert m["rms_position_error_m"] == want.rms_position_error
    assert m["max_position_error_m"] >= 0.3 - 1e-12  # visible: not round-off
    assert want.position_error[-1] < 0.15 * want.position_error[0]  # and closes in (31 mm)


def test_plant_params_file_perturbs_the_plant_only(tmp_path: Path) -> None:
    (tmp_path / "plant.toml").write_text("m = 2.4\n")
    args = ["simulate", "--plant-params", "plant.toml", "--t-end", "1", "--json", "--no-figures"]
    p = ddmpc(*args, "--out", "o", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    base = dd.RobotParams()
    want = dd.simulate(
        base,
        dd.MpcConfig(),
        dd.trajectory.paper_s_curve(),
        t_end=1.0,
        plant_params=base.replace(m=2.4),
    )
    assert json.loads(p.stdout)["rms_position_error_m"] == want.rms_position_error
    bad = ddmpc("simulate", "--initial-offset", "0.3,0", cwd=tmp_path)
    assert bad.returncode == 2 and "--initial-offset" in bad.stderr
