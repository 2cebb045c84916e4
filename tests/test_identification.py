"""dd.identify against robots whose parameters are known: perturbed plants, the documented
noise, the structural combinations checked on the plant itself, and the errors."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs.identification import DEFAULT_FIT, DOCUMENTED_NOISE, perturbed

NOMINAL = dd.RobotParams()
T = 0.1
# The full run of the target is 20 trials (benches/identification.py prints it); the default
# test runs the first few.
TRIALS = int(os.environ.get("DDMPC_IDENTIFY_TRIALS", "3"))


def noisy_log(true: dd.RobotParams, seed: int, duration: float = 30.0) -> dd.RunLog:
    u = dd.excitation(T, duration, seed)
    noise = dd.MeasurementNoise(
        position=DOCUMENTED_NOISE.position,
        angle=DOCUMENTED_NOISE.angle,
        relative_speed=DOCUMENTED_NOISE.relative_speed,
        relative_current=DOCUMENTED_NOISE.relative_current,
        seed=seed,
    )
    return dd.open_loop(true, u, T, noise=noise)


def measured_start(true: dd.RobotParams, fit: tuple[str, ...]) -> dd.RobotParams:
    """The robot as known before the fit: the fitted parameters at their defaults, the rest
    (geometry, supply, mass: a ruler, a voltmeter, a scale) measured."""
    return true.replace(**{n: NOMINAL.to_dict()[n] for n in fit})


def relative_errors(res: dd.IdentificationResult, true: dd.RobotParams) -> dict[str, float]:
    got, want = res.params.to_dict(), true.to_dict()
    return {n: got[n] / want[n] - 1 for n in res.fit}


def test_excitation_stays_in_bounds_and_drives_sum_and_difference_apart() -> None:
    u = dd.excitation(T, 30.0, 4)
    assert u.shape == (301, 2)
    assert u.min() >= 0.0 and u.max() <= 1.0
    s, d = (u[:, 0] + u[:, 1]) / 2 - 0.5, (u[:, 1] - u[:, 0]) / 2
    assert set(np.round(s, 12)) == {-0.3, 0.3} and set(np.round(d, 12)) == {-0.2, 0.2}
    assert abs(np.corrcoef(s, d)[0, 1]) < 0.3
    # holds between 0.1 s and 2 s: the level changes, and never stays 21 samples
    for sig in (s, d):
        runs = np.diff(np.flatnonzero(np.diff(sig) != 0))
        assert len(runs) > 10 and runs.max() <= 20
    assert np.array_equal(u, dd.excitation(T, 30.0, 4))
    assert not np.array_equal(u, dd.excitation(T, 30.0, 5))
    chirp = dd.excitation(T, 30.0, 0, kind="chirp", sum_amplitude=0.25, u_min=0.05, u_max=0.95)
    assert chirp.min() >= 0.05 and chirp.max() <= 0.95 and np.ptp(chirp) > 0.8


def test_open_loop_is_the_plant_with_the_documented_noise() -> None:
    true = perturbed(NOMINAL, 0.2, 3)
    u = dd.excitation(T, 30.0, 3)
    clean = dd.open_loop(true, u, T)
    plant, x = dd.Plant(true, T), np.zeros(7)
    for k in range(50):
        x, _ = plant.advance(x, u[k])
    np.testing.assert_array_equal(clean.state[50], x)
    noisy = noisy_log(true, 3)
    e = noisy.state - clean.state
    moving = np.abs(clean.state[:, :4]) > 1e-3
    rel = e[:, :4][moving] / np.abs(clean.state[:, :4][moving])
    assert np.std(rel) == pytest.approx(0.02, rel=0.1)
    assert np.std(e[:, 4:6]) == pytest.approx(0.01, rel=0.1)
    assert np.std(e[:, 6]) == pytest.approx(0.01, rel=0.15)


def test_a_noise_free_log_gives_the_robot_back() -> None:
    true = perturbed(NOMINAL, 0.2, 11)
    log = dd.open_loop(true, dd.excitation(T, 20.0, 11), T, substep=1e-3)
    res = dd.identify(log, measured_start(true, DEFAULT_FIT), DEFAULT_FIT, substep=1e-3)
    errors = relative_errors(res, true)
    assert max(abs(e) for e in errors.values()) < 1e-6, errors
    assert all(res.identifiable.values())
    assert max(res.rms_residual.values()) < 1e-5


@pytest.mark.parametrize("seed", range(TRIALS))
def test_identifiable_parameters_within_3_percent_and_the_mpc_within_1_2(seed: int) -> None:
    # every parameter of the plant perturbed by up to ±20 %, the documented noise, 30 s of
    # excitation; the fitted ones start at the defaults
    true = perturbed(NOMINAL, 0.2, seed)
    res = dd.identify(noisy_log(true, seed), measured_start(true, DEFAULT_FIT), DEFAULT_FIT)
    errors = relative_errors(res, true)
    for n in DEFAULT_FIT:
        if res.identifiable[n]:
            assert abs(errors[n]) <= 0.03, (n, errors[n], res.standard_error[n])
            assert res.standard_error[n] / true.to_dict()[n] <= 0.01
    # the electrical constants and both chassis losses are always pinned
    assert {"R", "K", "kv", "kw"} <= {n for n in DEFAULT_FIT if res.identifiable[n]}
    # the residuals are the noise: 1 cm, 0.01 rad and 2 % (the pose restarts every second)
    rms = res.rms_residual
    assert rms["x"] < 0.025 and rms["alpha"] < 0.02
    if seed == 0:
        for traj in (dd.trajectory.paper_s_curve(), dd.trajectory.figure_eight()):
            cfg = dd.MpcConfig()
            ideal = dd.simulate(true, cfg, traj).rms_position_error
            fitted = dd.simulate(res.params, cfg, traj, plant_params=true).rms_position_error
            guessed = dd.simulate(NOMINAL, cfg, traj, plant_params=true).rms_position_error
            assert fitted <= 1.2 * ideal, (traj.kind, fitted, ideal)
            assert guessed > 2 * fitted  # the defaults are far worse: the fit did the work


def test_the_projection_undoes_a_rigid_move_of_each_segment() -> None:
    # measured poses that are the plant's moved rigidly, segment by segment (a turn about the
    # segment's start and a shift): the fitted start poses take the move out exactly
    from ddmpc_rs.identification import _Problem

    log = dd.open_loop(NOMINAL, dd.excitation(T, 10.0, 0), T)
    problem = _Problem(log, NOMINAL, ("R",), DOCUMENTED_NOISE, 10, 1e-2)
    sim = log.state[:, 4:].copy()
    moved = problem.measured.copy()
    rng = np.random.default_rng(1)
    for k0 in range(0, len(log), 10):
        phi, shift = rng.uniform(-0.05, 0.05), rng.uniform(-0.03, 0.03, 2)
        s = sim[k0 : k0 + 10]
        d = s[:, :2] - s[0, :2]
        c, sn = math.cos(phi), math.sin(phi)
        turned = np.column_stack([c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1]])
        moved[k0 : k0 + 10, 4:6] = s[0, :2] + turned + shift
        moved[k0 : k0 + 10, 6] = s[:, 2] + phi
    problem.measured = moved
    assert np.abs(problem._pose_residuals(sim)).max() < 1e-9
    # and a move that is not rigid stays in the residuals
    moved[5, 4] += 0.02
    assert np.abs(problem._pose_residuals(sim)).max() > 0.01


def test_combinations_the_plant_cannot_see_are_flagged() -> None:
    # everything fitted but the supply voltage: r and pG act only as r/pG, JT and lT only as
    # JT + m lT²; the plant itself shows it
    true = perturbed(NOMINAL, 0.2, 1)
    u = dd.excitation(T, 5.0, 1)
    base = dd.open_loop(true, u, T).state
    same_ratio = true.replace(r=true.r * 1.3, pG=true.pG * 1.3)
    jb = true.JT + true.m * true.lT**2
    same_inertia = true.replace(lT=true.lT * 1.5, JT=jb - true.m * (true.lT * 1.5) ** 2)
    for twin in (same_ratio, same_inertia):
        np.testing.assert_allclose(dd.open_loop(twin, u, T).state, base, rtol=1e-9, atol=1e-9)

    fit = tuple(n for n in dd.RobotParams.QUANTITIES if n != "U0")
    res = dd.identify(noisy_log(true, 1), NOMINAL.replace(U0=true.U0), fit)
    assert {"r", "pG", "lT"} <= set(res.not_identifiable)
    assert math.isinf(res.standard_error["r"]) and math.isinf(res.standard_error["pG"])
    errors = relative_errors(res, true)
    for n in ("R", "Rz", "K"):
        assert res.identifiable[n] and abs(errors[n]) <= 0.03, (n, errors[n])
    # the combinations themselves are fitted
    assert abs(res.params.r_G / true.r_G - 1) <= 0.01
    assert abs(res.params.lL + res.params.lR - true.lL - true.lR) <= 0.01 * (true.lL + true.lR)
    for n in fit:
        if res.identifiable[n]:
            assert abs(errors[n]) <= 0.03, (n, errors[n])
    # the rest of the robot is fitted within a few times the noise
    assert res.rms_residual["x"] < 0.025


def test_with_the_coupling_terms_the_centre_of_mass_is_identified() -> None:
    # com_coupling: m lT acts on its own (the forward force m lT w², the yaw moment), so lT and
    # JT separate; the paper's model on the same log leaves residuals far above the noise
    true = perturbed(NOMINAL, 0.2, 2).replace(com_coupling=True)
    fit = (*DEFAULT_FIT, "lT")
    log = noisy_log(true, 2)
    res = dd.identify(log, measured_start(true, fit), fit)
    errors = relative_errors(res, true)
    assert res.identifiable["lT"] and res.identifiable["JT"]
    for n in fit:
        if res.identifiable[n]:
            assert abs(errors[n]) <= 0.03, (n, errors[n])
    assert res.rms_residual["alpha"] < 0.015
    paper = dd.identify(log, measured_start(true, DEFAULT_FIT).replace(com_coupling=False))
    assert paper.rms_residual["alpha"] > 5 * res.rms_residual["alpha"]


def test_without_currents_the_speeds_and_pose_alone_fit() -> None:
    true = perturbed(NOMINAL, 0.2, 0)
    fit = ("K", "kv", "kw")
    log = noisy_log(true, 0).without_currents()
    assert log.measured == "no_currents"
    res = dd.identify(log, measured_start(true, fit), fit)
    assert res.residual_names == ("wL", "wR", "x", "y", "alpha")
    errors = relative_errors(res, true)
    assert res.identifiable["K"]
    for n in fit:
        if res.identifiable[n]:
            assert abs(errors[n]) <= 0.03, (n, errors[n])


def test_a_simulation_result_and_its_csv_give_the_same_fit(tmp_path: Path) -> None:
    true = perturbed(NOMINAL, 0.2, 2)
    run = dd.simulate(NOMINAL, dd.MpcConfig(), dd.trajectory.paper_s_curve(), plant_params=true)
    run.to_csv(tmp_path / "run.csv")
    from_csv = dd.read_log(tmp_path / "run.csv")
    np.testing.assert_array_equal(from_csv.state, run.state)
    np.testing.assert_array_equal(from_csv.u, run.u)
    fit = ("R", "K", "kv", "kw")
    a = dd.identify(run, measured_start(true, fit), fit)
    b = dd.identify(tmp_path / "run.csv", measured_start(true, fit), fit)
    assert a.params == b.params
    # a closed-loop run without noise: the fit lands on the plant
    errors = relative_errors(a, true)
    assert max(abs(e) for e in errors.values()) < 1e-3, errors


def test_run_log_csv_round_trips_with_and_without_currents(tmp_path: Path) -> None:
    log = noisy_log(perturbed(NOMINAL, 0.2, 5), 5, duration=2.0)
    for lg, name in ((log, "full.csv"), (log.without_currents(), "partial.csv")):
        lg.to_csv(tmp_path / name)
        back = dd.read_log(tmp_path / name)
        np.testing.assert_array_equal(back.t, lg.t)
        np.testing.assert_array_equal(back.u, lg.u)
        np.testing.assert_array_equal(back.state, lg.state)  # NaN where not measured
        assert back.measured == lg.measured
    header = (tmp_path / "partial.csv").read_text().splitlines()[0]
    assert header == "t,uL,uR,wL,wR,x,y,alpha"


def test_the_fit_writes_a_params_file_that_reads_back(tmp_path: Path) -> None:
    true = perturbed(NOMINAL, 0.2, 6)
    fit = ("R", "K")
    res = dd.identify(noisy_log(true, 6, duration=10.0), measured_start(true, fit), fit)
    res.to_toml(tmp_path / "p.toml", comment="a test")
    back = dd.RobotParams.from_toml(tmp_path / "p.toml")
    assert back == res.params
    text = (tmp_path / "p.toml").read_text()
    assert text.startswith("# a test\n") and "R = " in text and "# fitted, ±" in text


def bad_log(**changes: object) -> dd.RunLog:
    t = T * np.arange(5)
    fields: dict[str, object] = {"t": t, "u": np.full((5, 2), 0.5), "state": np.zeros((5, 7))}
    fields.update(changes)
    return dd.RunLog(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: bad_log(t=np.array([0.0, 0.1, 0.2, 0.35, 0.4])), r"`log.t` = 0.35 at row 3"),
        (lambda: bad_log(u=np.full((4, 2), 0.5)), r"`log.u` with shape \(4, 2\)"),
        (lambda: bad_log(state=np.zeros((5, 5))), r"`log.state` with shape \(5, 5\)"),
        (
            lambda: bad_log(state=np.where(np.eye(5, 7, 4) > 0, np.inf, 0.0)),
            r"`log.state` column x = inf at row 0",
        ),
        (
            lambda: bad_log(state=np.column_stack([np.full(5, np.nan), np.zeros((5, 6))])),
            "one current measured and not the other",
        ),
        (lambda: dd.excitation(0.1, 10.0, 0, mean=0.9), r"`mean` = 0.9"),
        (lambda: dd.excitation(0.1, 10.0, 0, kind="noise"), r"`kind` = 'noise'"),
        (lambda: dd.excitation(-0.1, 10.0, 0), r"`T` = -0.1"),
        (lambda: dd.excitation(0.1, 10.0, -1), r"`seed` = -1"),
    ],
)
def test_bad_logs_and_excitations_name_the_field(make: object, match: str) -> None:
    with pytest.raises(dd.InvalidValueError, match=match):
        make()  # type: ignore[operator]


def test_bad_fits_name_the_field(tmp_path: Path) -> None:
    log = dd.open_loop(NOMINAL, dd.excitation(T, 3.0, 0), T)
    with pytest.raises(dd.InvalidValueError, match=r"`fit` entry 'Q': not a parameter"):
        dd.identify(log, fit=("R", "Q"))
    with pytest.raises(dd.InvalidValueError, match=r"'com_coupling': a switch, not a number"):
        dd.identify(log, fit=("R", "com_coupling"))
    with pytest.raises(dd.InvalidValueError, match=r"`fit`: R named twice"):
        dd.identify(log, fit=("R", "R"))
    with pytest.raises(dd.InvalidValueError, match=r"`segment` = 0.1: shorter than two"):
        dd.identify(log, fit=("R",), segment=0.1)
    with pytest.raises(dd.InvalidValueError, match=r"`noise.position` = 0.0: must be > 0"):
        dd.identify(log, fit=("R",), noise=dd.MeasurementNoise(0.0, 0.01, 0.02, 0.02))
    with pytest.raises(dd.InvalidValueError, match=r"`lT` = 0.0 in `initial`"):
        dd.identify(log, NOMINAL.replace(lT=0.0), fit=("lT",))
    with pytest.raises(dd.InvalidTypeError, match=r"`log` = 42: expected a RunLog"):
        dd.identify(42, fit=("R",))  # type: ignore[arg-type]
    with pytest.raises(dd.InvalidTypeError, match=r"`initial` = 'R=1'"):
        dd.identify(log, "R=1", fit=("R",))  # type: ignore[arg-type]
    assert dd.identify(log, fit="R, K").fit == ("R", "K")
    (tmp_path / "bad.csv").write_text("t,uL,uR,wL,wR,x,y\n0,0,0,0,0,0,0\n")
    with pytest.raises(dd.InvalidValueError, match=r"missing column\(s\) alpha"):
        dd.read_log(tmp_path / "bad.csv")
    (tmp_path / "cell.csv").write_text(
        "t,uL,uR,wL,wR,x,y,alpha\n0,0,0,0,0,0,0,0\n0.1,0,zero,0,0,0,0,0\n"
    )
    with pytest.raises(dd.InvalidValueError, match=r"`uR` = 'zero' in .* row 3"):
        dd.read_log(tmp_path / "cell.csv")
