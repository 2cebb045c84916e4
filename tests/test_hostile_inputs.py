"""Nothing a user passes aborts the process: hostile sizes, Ctrl-C, settings files,
ranges, tuple lengths and types, streaming waypoints, the CLI's errors, copies, Dask."""

import copy
import json
import math
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs import cli

P, C = dd.RobotParams(), dd.MpcConfig()
S = dd.trajectory.paper_s_curve()
ENDLESS = dd.trajectory.circle(duration=math.inf)
BIG = 2**64 - 1


def _ctrl() -> dd.Controller:
    return dd.Controller(P, C, ENDLESS)


# (call, the argument the message must name, a word of the limit or rule it must give)
SIZES: list[tuple[str, Callable[[], Any], str, str]] = [
    ("simulate 1e12", lambda: dd.simulate(P, C, ENDLESS, t_end=1e12), "t_end", "MAX_SAMPLES"),
    ("simulate 1e18", lambda: dd.simulate(P, C, ENDLESS, t_end=1e18), "t_end", "MAX_SAMPLES"),
    ("simulate 1e300", lambda: dd.simulate(P, C, ENDLESS, t_end=1e300), "t_end", "MAX_SAMPLES"),
    ("simulate inf", lambda: dd.simulate(P, C, ENDLESS, t_end=math.inf), "t_end", "finite"),
    ("simulate 2**2000", lambda: dd.simulate(P, C, ENDLESS, t_end=2**2000), "t_end", "float"),
    (
        "simulate of a 1e300 s path",
        lambda: dd.simulate(P, C, dd.trajectory.circle(duration=1e300)),
        "t_end",
        "MAX_SAMPLES",
    ),
    ("reference 1e12", lambda: _ctrl().reference(0, 10**12), "stop", "MAX_SAMPLES"),
    ("reference 2**64", lambda: _ctrl().reference(0, 2**64), "stop", "64 bits"),
    ("step 2**64 - 1", lambda: _ctrl().step(BIG, np.zeros(7)), "k", "0.."),
    ("step 2**64", lambda: _ctrl().step(2**64, np.zeros(7)), "k", "64 bits"),
    ("feedforward 1e30", lambda: _ctrl().feedforward(10**30), "k", "64 bits"),
    ("prepare 2**64 - 1", lambda: _ctrl().prepare(BIG), "k", "0.."),
    ("reference_state", lambda: _ctrl().reference_state(BIG), "k", "past"),
    ("set_trajectory", lambda: _ctrl().set_trajectory(ENDLESS, BIG), "k_start", "after"),
    (
        "sweep samples 1e9",
        lambda: dd.sweep(P, C, "paper", samples=10**9, perturb=0.1, seed=0),
        "samples",
        "MAX_RUNS",
    ),
    (
        "sweep grid x samples",
        lambda: dd.sweep(
            P, C, "paper", samples=10**3, perturb=0.1, seed=0, grid={"N": list(range(1, 201))}
        ),
        "samples",
        "MAX_RUNS",
    ),
    (
        "sweep workers 1e9",
        lambda: dd.sweep(P, C, "paper", samples=1, perturb=0.0, seed=0, workers=10**9),
        "workers",
        "MAX_WORKERS",
    ),
    (
        "trajectory sample 2e7 times",
        lambda: S.sample(np.zeros(2 * 10**7)),
        "t",
        "MAX_SAMPLES",
    ),
    (
        "currents between samples",
        lambda: dd.simulate(P, C, S).currents_between_samples(1e-300),
        "substep",
        "MAX_SAMPLES",
    ),
]


@pytest.mark.parametrize(
    ("call", "name", "limit"), [c[1:] for c in SIZES], ids=[c[0] for c in SIZES]
)
def test_hostile_sizes_raise_a_value_error_naming_the_argument(
    call: Callable[[], Any], name: str, limit: str
) -> None:
    # a PanicException or MemoryError is a BaseException / not a ValueError: both fail here
    start = time.monotonic()
    with pytest.raises(ValueError, match=f"`{name}`") as e:
        call()
    assert limit in str(e.value)
    assert time.monotonic() - start < 30, "refused before the work, not after"


def _interrupted_child(body: str, tmp_path: Path) -> dict[str, float]:
    """Runs ``body`` in a fresh interpreter, sends SIGINT once it says "go", and returns what
    it printed last: ``{"latency": s, ...}`` measured from the signal on the shared clock."""
    script = tmp_path / "child.py"
    script.write_text(
        textwrap.dedent(
            """
            import json, math, sys, time
            import ddmpc_rs as dd
            print("go", flush=True)
            try:
                BODY
            except KeyboardInterrupt:
                caught = time.monotonic()
                # everything stays usable: a short run after the interrupted one
                dd.simulate(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.paper_s_curve())
                print(json.dumps({"caught": caught}), flush=True)
            else:
                print(json.dumps({"finished": time.monotonic()}), flush=True)
            """
        ).replace("BODY", body)
    )
    p = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "go"
    time.sleep(1.0)  # well into the run
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    last = json.loads(out.strip().splitlines()[-1])
    assert "caught" in last, (out, err)
    assert "Traceback" not in err and "panic" not in err.lower(), err
    return {"latency": last["caught"] - sent}


def test_ctrl_c_stops_a_long_simulate_promptly(tmp_path: Path) -> None:
    # 10⁵ steps take about 10 s; the run looks for signals every 50 ms (target: 0.2 s, the
    # bound here is looser so a loaded machine does not fail it; before, 11 s)
    r = _interrupted_child(
        "dd.simulate(dd.RobotParams(), dd.MpcConfig(), "
        "dd.trajectory.circle(duration=math.inf), t_end=1e4)",
        tmp_path,
    )
    assert r["latency"] < 1.0, r


def test_ctrl_c_stops_a_threads_sweep_and_its_runs(tmp_path: Path) -> None:
    r = _interrupted_child(
        "dd.sweep(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.circle(duration=math.inf), "
        "samples=4, perturb=0.0, seed=0, t_end=1e4, workers=2, progress=False)",
        tmp_path,
    )
    assert r["latency"] < 2.0, r


def test_ctrl_c_in_the_cli_exits_130_without_traceback(tmp_path: Path) -> None:
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddmpc_rs.cli",
            "simulate",
            "--trajectory",
            "circle",
            "--t-end",
            "10000",
            "--no-figures",
            "--out",
            str(tmp_path / "out"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.0)  # past the import and into the run
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err, err


def test_toml_with_top_level_keys_and_a_table_is_refused(tmp_path: Path) -> None:
    both = tmp_path / "both.toml"
    both.write_text("N = 10\n[mpc]\nT = 0.05\n")
    with pytest.raises(dd.InvalidValueError, match=r"top-level keys N next to a \[mpc\] table"):
        dd.MpcConfig.from_toml(both)
    robot = tmp_path / "robot.toml"
    robot.write_text("m = 3.0\n[robot]\nkv = 0.6\n")
    with pytest.raises(dd.InvalidValueError, match=r"top-level keys m next to a \[robot\]"):
        dd.RobotParams.from_toml(robot)
    # one file with both tables serves both readers
    one = tmp_path / "one.toml"
    one.write_text("[mpc]\nN = 9\n[robot]\nm = 2.5\n")
    assert dd.MpcConfig.from_toml(one).N == 9
    assert dd.RobotParams.from_toml(one).m == 2.5


@pytest.mark.parametrize(
    ("content", "message"),
    [(b"N = \n", "TOML syntax error"), (b"\x89PNG\r\n\x1a\n\xff\xfe", "not UTF-8")],
)
def test_a_file_that_is_not_toml_is_named(tmp_path: Path, content: bytes, message: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_bytes(content)
    for reader in (dd.MpcConfig.from_toml, dd.RobotParams.from_toml):
        with pytest.raises(dd.InvalidValueError, match=message) as e:
            reader(f)
        assert "bad.toml" in str(e.value)


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: dd.MpcConfig(kf_state_noise=(1e160, 1, 1, 1)), r"kf_state_noise\[0\]` = 1e160"),
        (
            lambda: dd.MpcConfig(kf_disturbance_noise=(1, 1, 1e160, 1)),
            r"kf_disturbance_noise\[2\]` = 1e160",
        ),
        (
            lambda: dd.MpcConfig(kf_measurement_noise=(1, 1e160, 1, 1)),
            r"kf_measurement_noise\[1\]` = 1e160",
        ),
        (
            lambda: dd.MpcConfig(kf_measurement_noise=(1, 1e-300, 1, 1)),
            r"kf_measurement_noise\[1\]` = 1e-300",
        ),
        (lambda: dd.MpcConfig(measurement_noise=(1e160, 0, 0, 0)), r"measurement_noise\[0\]"),
        (lambda: dd.RobotParams(K=1e-300), r"`K` = 1e-300: must be in \[1e-12, 1e12\]"),
        (lambda: dd.RobotParams(m=1e200), r"`m` = 1e200"),
        (lambda: dd.MpcConfig(T=1e-300), r"`T` = 1e-300: sample time below 1 µs"),
    ],
)
def test_settings_out_of_their_finite_range_are_refused_by_name(
    make: Callable[[], Any], name: str
) -> None:
    with pytest.raises(dd.InvalidValueError, match=name):
        make()


def test_the_noise_limits_still_run() -> None:
    cfg = dd.MpcConfig(offset_free=True, kf_state_noise=(dd._core.MAX_NOISE,) * 4)
    res = dd.simulate(P, cfg, S)
    assert np.all(np.isfinite(res.state)) and res.fallback_steps == 0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: dd.simulate(P, C, S, load_torque=(0, 0, 0)), "`load_torque`.*expected 2"),
        (lambda: dd.simulate(P, C, S, initial_offset=(0, 0)), "`initial_offset`.*expected 3"),
        (lambda: dd.simulate(P, C, S, initial_offset=1.0), "`initial_offset`.*sequence of 3"),
        (lambda: dd.Plant(P, 0.1, load_torque=(0, 0, 0)), "`load_torque`.*expected 2"),
        (lambda: dd.MpcConfig(Qy=(1, 2)), r"`Qy` has shape \(2,\), expected \(3,\)"),
    ],
)
def test_tuples_of_the_wrong_length_are_refused_by_name(
    call: Callable[[], Any], message: str
) -> None:
    with pytest.raises(dd.InvalidValueError, match=message):
        call()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: dd.Controller({"m": 2.0}, C, S), "`params`.*expected a RobotParams, got dict"),
        (lambda: dd.Controller(P, {"N": 5}, S), "`config`.*expected an MpcConfig, got dict"),
        (lambda: dd.simulate(P, None, S), "`config` = None: expected an MpcConfig"),
        (lambda: dd.simulate(P, C, S, plant_params=C), "`plant_params`.*RobotParams"),
        (
            lambda: dd.simulate(P, C, S, noise={"position": 0.01}),
            "`noise`.*expected a MeasurementNoise or None, got dict",
        ),
        (lambda: dd.simulate(P, C, [(0, 0), (1, 1)]), "`trajectory`.*expected a Trajectory"),
        (lambda: dd.simulate(P, C, S, t_end="3"), "`t_end` = '3': expected a number"),
    ],
)
def test_wrong_types_raise_a_type_error_naming_the_argument(
    call: Callable[[], Any], message: str
) -> None:
    with pytest.raises(TypeError, match=message) as e:
        call()
    assert isinstance(e.value, dd.InvalidValueError)  # one except clause catches every bad input


def test_waypoint_and_spline_errors_name_the_argument() -> None:
    w = dd.trajectory.waypoints([0, 1], [0, 1], [0, 0])
    with pytest.raises(dd.InvalidValueError, match="`t` = '9': expected a number"):
        w.append("9", 1, 1)  # type: ignore[arg-type]
    with pytest.raises(dd.InvalidValueError, match="`t`, `x`"):
        dd.trajectory.from_waypoints([0, 1e-300, 2], [0, 1, 2], [0, 0, 0])


def test_step_past_an_endless_range_says_why() -> None:
    with pytest.raises(dd.InvalidValueError, match="the path has no end") as e:
        _ctrl().step(BIG, np.zeros(7))
    assert "must be >= 0" not in str(e.value)


def test_appending_waypoints_never_copies_the_path() -> None:
    # a controller follows the path while it grows: every append hands it on
    t = [0.0, 0.1, 0.2]
    w = dd.trajectory.waypoints(t, [0.0, 0.05, 0.1], [0.0, 0.0, 0.0])
    ctrl = dd.Controller(P, C, w)
    for i in range(3, 20_000):
        w.append(0.1 * i, 0.05 * i, 0.2 * math.sin(0.01 * i))
        if i % 50 == 0:
            ctrl.set_trajectory(w, 0)
    assert w.copied_waypoints == 0
    assert w.duration == pytest.approx(0.1 * 19_999)
    # the counter counts: a copy that goes on differently takes the points over, once
    fork = copy.copy(w)
    w.append(2000.0, 1.0, 1.0)
    fork.append(2000.0, -1.0, 1.0)
    assert (w.copied_waypoints, fork.copied_waypoints) == (0, 20_000)


def test_controller_copies_are_refused_not_aliased() -> None:
    ctrl = dd.Controller(P, C, S)
    for make in (copy.copy, copy.deepcopy, lambda c: pickle.loads(pickle.dumps(c))):
        with pytest.raises(TypeError, match="Controller cannot be"):
            make(ctrl)


def _cli(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ddmpc_rs.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _one_line_error(p: subprocess.CompletedProcess[str]) -> str:
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ddmpc: error:"), p.stderr
    return lines[0]


@pytest.mark.parametrize(
    ("files", "args", "message"),
    [
        ({"c.toml": b"N = \n"}, ["--config", "c.toml"], "TOML syntax error"),
        ({"c.toml": b"\xff\xfe\x00"}, ["--config", "c.toml"], "not UTF-8"),
        ({"p.toml": b"m = [\n"}, ["--params", "p.toml"], "TOML syntax error"),
        ({"p.toml": b"\x89PNG\r\n\x1a\n\xff"}, ["--params", "p.toml"], "not UTF-8"),
        ({"c.toml": b"N = 10\n[mpc]\nT = 0.05\n"}, ["--config", "c.toml"], "next to a [mpc]"),
        ({}, ["--config", "missing.toml"], "missing.toml"),
        ({}, ["--trajectory", "circle", "--t-end", "1e12"], "MAX_SAMPLES"),
        ({}, ["--trajectory", "circle", "--t-end", "1e300"], "MAX_SAMPLES"),
        ({}, ["--t-end", "inf"], "t_end"),
        ({"out": b"a file"}, ["--out", "out"], "out"),
    ],
)
def test_cli_user_errors_are_one_line(
    tmp_path: Path, files: dict[str, bytes], args: list[str], message: str
) -> None:
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    line = _one_line_error(_cli("simulate", "--no-figures", *args, cwd=tmp_path))
    assert message in line, line


def test_cli_checks_out_before_the_run(tmp_path: Path) -> None:
    (tmp_path / "taken").write_text("a file where the directory should go")
    # 10⁶ steps would run for minutes: the error must come first
    for command in (
        ["simulate", "--trajectory", "circle", "--t-end", "1e5"],
        ["sweep", "--samples", "10000", "--t-end", "3"],
    ):
        p = _cli(*command, "--no-figures", "--out", "taken/sub", cwd=tmp_path, timeout=60)
        assert "taken" in _one_line_error(p)


def test_check_out_dir_refuses_an_unwritable_directory(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user who can write anywhere")
        with pytest.raises(OSError):
            cli.check_out_dir(ro)
    finally:
        ro.chmod(0o700)


def test_a_dask_scheduler_that_does_not_answer_fails_within_the_timeout() -> None:
    pytest.importorskip("distributed")
    start = time.monotonic()
    with pytest.raises(dd.DdmpcError, match=r"tcp://127.0.0.1:1.*within 1 s \(connect_timeout\)"):
        dd.sweep(
            P,
            C,
            "paper",
            samples=1,
            perturb=0.0,
            seed=0,
            backend="dask",
            client="tcp://127.0.0.1:1",
            connect_timeout=1.0,
        )
    # Dask's own default is 30 s
    assert time.monotonic() - start < 15
    with pytest.raises(dd.InvalidValueError, match="connect_timeout"):
        dd.sweep(P, C, "paper", samples=1, perturb=0.0, seed=0, connect_timeout=0)
