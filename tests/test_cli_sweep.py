"""`ddmpc sweep`: its table equals dd.sweep's, its figures, the scheduler option, its errors."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import ddmpc_rs as dd
from ddmpc_rs.sweep import TIMING_COLUMNS
from ddmpc_rs.sweep_cli import parse_grid, parse_perturb
from ddmpc_rs.sweep_plots import FILENAMES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ARGS = ["--samples", "4", "--perturb", "0.1", "--seed", "3", "--grid", "N=5,8", "--t-end", "1"]
ARGS += ["--grid", "max_current=none,4.5", "--trajectory", "paper", "--trajectory", "circle"]


def ddmpc(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("ddmpc")
    cmd = [exe] if exe else [sys.executable, "-m", "ddmpc_rs.cli"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def read(path: Path) -> pd.DataFrame:
    # pandas 3 parses floats round-trip by default and deprecates the option
    exact = {"float_precision": "round_trip"} if pd.__version__.startswith("2.") else {}
    return pd.read_csv(path, **exact)


def expected() -> pd.DataFrame:
    grid = {"N": [5, 8], "max_current": [None, 4.5]}
    trajs = ["paper", "circle"]
    return dd.sweep(
        dd.RobotParams(), dd.MpcConfig(), trajs, samples=4, perturb=0.1, seed=3, grid=grid, t_end=1
    )


def same_inputs_and_metrics(written: pd.DataFrame, table: pd.DataFrame) -> None:
    # through a file a column of only None may read as NaN
    a = written.drop(columns=list(TIMING_COLUMNS))
    b = table.drop(columns=list(TIMING_COLUMNS))
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        if b[col].isna().all():
            assert a[col].isna().all(), col
        else:
            pd.testing.assert_series_equal(a[col], b[col], check_exact=True, check_dtype=False)


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    cwd = tmp_path_factory.mktemp("sweep")
    p = ddmpc("sweep", *ARGS, "--workers", "2", "--out", "out", cwd=cwd)
    assert p.returncode == 0, p.stderr
    return cwd / "out", p.stdout


def test_the_csv_table_equals_dd_sweep(sweep_run: tuple[Path, str]) -> None:
    out, stdout = sweep_run
    written = read(out / "sweep.csv")
    assert len(written) == 32
    same_inputs_and_metrics(written, expected())
    assert "runs                       32" in stdout and "wrote " in stdout


def test_parquet_holds_the_same_table(sweep_run: tuple[Path, str]) -> None:
    pytest.importorskip("pyarrow")
    out, _ = sweep_run
    same_inputs_and_metrics(pd.read_parquet(out / "sweep.parquet"), expected())


def test_figures_and_summary(sweep_run: tuple[Path, str]) -> None:
    out, _ = sweep_run
    for name in FILENAMES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, name
    summary = json.loads((out / "summary.json").read_text())
    table = read(out / "sweep.csv")
    worst = table.loc[table["rms_position_error_m"].idxmax()]
    assert summary["runs"] == 32 and summary["worst_run"] == worst["run"]
    assert summary["rms_position_error_m"]["p100"] == worst["rms_position_error_m"]
    assert summary["peak_current_between_samples_a"]["p100"] == (
        table["peak_current_between_samples_a"].max()
    )


def test_scheduler_address_runs_on_that_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        p = ddmpc(
            "sweep", *ARGS, "--scheduler", cluster.scheduler_address, "--out", "o", cwd=tmp_path
        )
        assert p.returncode == 0, p.stderr
        assert "(dask)" in p.stdout
    same_inputs_and_metrics(read(tmp_path / "o" / "sweep.csv"), expected())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--grid", "horizont=5"], "invalid `grid` = 'horizont': unknown MpcConfig field"),
        (["--grid", "N"], "invalid `--grid` = 'N': expected NAME=VALUE"),
        (["--grid", "N=five"], "invalid `N` = 'five'"),
        (["--perturb", "-0.1"], "invalid `perturb` = -0.1: must be >= 0"),
        (["--perturb", "mass=0.1"], "invalid `perturb` = 'mass': unknown RobotParams field"),
        (["--samples", "0"], "invalid `samples` = 0: must be >= 1"),
        (["--backend", "threads", "--scheduler", "tcp://x:1"], "--scheduler needs the dask"),
    ],
)
def test_bad_arguments_exit_2_with_the_field_and_value(
    tmp_path: Path, args: list[str], message: str
) -> None:
    p = ddmpc("sweep", "--samples", "2", *args, "--out", "o", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert message in p.stderr, p.stderr
    assert not (tmp_path / "o").exists()


def test_parsers() -> None:
    assert parse_grid(["N=5,10", "max_current=none,4", "Qy=1:10:10", "model=exact"]) == {
        "N": [5, 10],
        "max_current": [None, 4],
        "Qy": [(1, 10, 10)],
        "model": ["exact"],
    }
    assert parse_perturb("0.25") == 0.25
    assert parse_perturb("m=0.3,JT=0.2") == {"m": 0.3, "JT": 0.2}
    with pytest.raises(dd.InvalidValueError, match="invalid `perturb` = 'big'"):
        parse_perturb("big")
    with pytest.raises(dd.InvalidValueError, match="N given twice"):
        parse_grid(["N=5", "N=6"])
