"""`ddmpc` as command-line tools behave: field names in the help, one spelling per option, a
one-line argument error, a quiet closed pipe, the animation checked before the run, the same
settings in `sweep` as in `simulate`, and every spelling of a field in `--grid`."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs import _cli_options, cli
from ddmpc_rs.sweep_cli import parse_grid


def command() -> list[str]:
    exe = shutil.which("ddmpc")
    return [exe] if exe else [sys.executable, "-m", "ddmpc_rs.cli"]


def ddmpc(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*command(), *args], cwd=cwd, capture_output=True, text=True, timeout=300)


FIELDS = [name for name, *_ in dd._core.CONFIG_FIELDS]


@pytest.mark.parametrize("sub", ["simulate", "sweep"])
def test_help_names_the_fields_not_internal_names(sub: str, tmp_path: Path) -> None:
    p = ddmpc(sub, "--help", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "CFG_" not in p.stdout and "cfg_" not in p.stdout
    # every field has its option, with the field as the value's name where it takes one
    assert "-N N, --horizon N" in p.stdout
    assert "-T T, --sample-time T" in p.stdout
    assert "--u-min u_min" in p.stdout and "--max-current max_current" in p.stdout
    for name in FIELDS:
        assert _cli_options.long_option(name) in p.stdout, name


def test_each_switch_has_one_spelling_and_its_negation(tmp_path: Path) -> None:
    text = ddmpc("simulate", "--help", cwd=tmp_path).stdout
    flat = " ".join(text.split())
    assert "--current-limit-between-samples, --no-current-limit-between-samples" in flat
    assert "--between-samples" not in flat.replace("--current-limit-between-samples", "")
    # the old short spelling is an unknown option now
    p = ddmpc("simulate", "--between-samples", cwd=tmp_path)
    assert p.returncode == 2 and "unrecognized arguments: --between-samples" in p.stderr
    # N and T: a short and a long option, no `--N`
    assert ddmpc("simulate", "--N", "5", cwd=tmp_path).returncode == 2
    # no abbreviations either
    p = ddmpc("simulate", "--max-cur", "4", cwd=tmp_path)
    assert p.returncode == 2 and "unrecognized arguments: --max-cur" in p.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--horizon", "five"],
        ["simulate", "--bogus"],
        ["simulate", "--model", "linear"],
        ["sweep", "--samples"],
        ["frobnicate"],
        [],
    ],
)
def test_an_argument_error_is_one_line_and_a_pointer_to_help(
    args: list[str], tmp_path: Path
) -> None:
    p = ddmpc(*args, cwd=tmp_path)
    assert p.returncode == 2
    lines = p.stderr.splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("ddmpc") and ": error: " in lines[0]
    assert lines[0].endswith("--help)") and "usage:" not in p.stderr
    assert p.stdout == ""


@pytest.mark.parametrize("unbuffered", [True, False])
@pytest.mark.parametrize(
    "args", [["simulate", "--no-figures", "--out", "o", "--t-end", "1"], ["--help"]]
)
def test_a_closed_pipe_ends_quietly(args: list[str], unbuffered: bool, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    # stdout's reader is gone before the first line is written
    read, write = os.pipe()
    os.close(read)
    try:
        p = subprocess.run(
            [*command(), *args],
            cwd=tmp_path,
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            timeout=300,
        )
    finally:
        os.close(write)
    assert p.stderr == ""
    assert p.returncode in (0, 141)


@pytest.mark.parametrize(("head", "first"), [("head -1", "steps "), ("head -c 0", "")])
def test_piped_into_head(head: str, first: str, tmp_path: Path) -> None:
    # `head -c 0` leaves before the run ends, `head -1` after the first line
    exe = " ".join(command())
    p = subprocess.run(
        ["bash", "-c", f"set -o pipefail; {exe} simulate --no-figures --t-end 1 | {head}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.stderr == ""
    assert p.returncode in (0, 141)
    assert p.stdout.startswith(first)


def test_an_animation_without_its_writer_fails_before_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)

    def no_run(*_: object, **__: object) -> None:
        raise AssertionError("the run started")

    monkeypatch.setattr(cli, "simulate", no_run)
    out = tmp_path / "o"
    assert cli.main(["simulate", "--animate", "x.mp4", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "MP4 needs ffmpeg" in err
    assert list(out.iterdir()) == []
    # a suffix no writer takes fails as early
    assert cli.main(["simulate", "--animate", "x.avi", "--out", str(out)]) == 2
    assert "suffix must be .gif or .mp4" in capsys.readouterr().err


def test_sweep_takes_the_config_options_of_simulate(tmp_path: Path) -> None:
    for sub in ("simulate", "sweep"):
        args = cli._parser().parse_args([sub])
        assert {f"cfg_{n}" for n in FIELDS} | {"config"} <= set(vars(args)), sub
    toml = tmp_path / "mpc.toml"
    toml.write_text("[mpc]\nmax_du = 0.2\n")
    p = ddmpc(
        "sweep",
        *("--samples", "2", "--t-end", "0.5", "--no-figures", "--out", "o"),
        *("--horizon", "7", "--max-current", "4", "--config", str(toml)),
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    import pandas as pd

    table = pd.read_csv(tmp_path / "o" / "sweep.csv")
    want = dd.sweep(
        dd.RobotParams(),
        dd.MpcConfig(N=7, max_current=4.0, max_du=0.2),
        "paper",
        samples=2,
        perturb=0.2,
        seed=0,
        t_end=0.5,
    )
    assert list(table["N"]) == [7, 7] and list(table["max_du"]) == [0.2, 0.2]
    np.testing.assert_allclose(
        table["rms_position_error_m"], want["rms_position_error_m"], rtol=1e-12
    )


def test_grid_takes_every_spelling_of_a_field() -> None:
    assert parse_grid(["horizon=5,10"]) == parse_grid(["N=5,10"]) == {"N": [5, 10]}
    assert parse_grid(["sample-time=0.05"]) == parse_grid(["sample_time=0.05"]) == {"T": [0.05]}
    for spelling in ("max-current", "max_current"):
        assert parse_grid([f"{spelling}=none,4"]) == {"max_current": [None, 4]}
    with pytest.raises(dd.InvalidValueError, match="N given twice"):
        parse_grid(["N=5", "horizon=6"])
    # each field's option, without its dashes, names it
    for name in FIELDS:
        option = _cli_options.long_option(name).removeprefix("--")
        assert _cli_options.field_for(option) == name
