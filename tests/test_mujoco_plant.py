"""`dd.plants.MujocoPlant`: the robot in the MuJoCo physics engine, against the project's
plant in open loop, its contacts, and the controller on it in closed loop
(docs/physics-engine.md has every figure with its command)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs.plants import EngineSettings, MujocoPlant


def mujoco_usable() -> bool:
    try:
        import mujoco
    except ImportError:
        return False
    return hasattr(mujoco, "MjModel")


needs_mujoco = pytest.mark.skipif(
    not mujoco_usable(),
    reason="MuJoCo is not installed (pip install 'ddmpc_rs[mujoco]'; the test extra has it)",
)

COUPLED = dd.RobotParams(com_coupling=True)
T = 0.1
#: MuJoCo's own contact and step defaults, which the plant's replace.
MUJOCO_DEFAULTS = EngineSettings(
    timestep=0.002, timeconst=0.02, solimp=(0.9, 0.95, 0.001), impratio=1.0, noslip_iterations=0
)


def feedforward(
    traj: dd.Trajectory, n: int, p: dd.RobotParams = COUPLED
) -> tuple[np.ndarray, np.ndarray]:
    c = dd.Controller(p, dd.MpcConfig(), traj)
    return c.initial_state(), np.array([c.feedforward(k) for k in range(n)])


def open_loop_cases(
    n: int = 20, p: dd.RobotParams = COUPLED
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """2 s of inputs from rest, and of the trajectories' feed-forward from their start."""
    t = np.arange(n) * T
    rest = np.zeros(7)
    return {
        "straight": (rest, np.tile([0.5, 0.5], (n, 1))),
        "turn": (rest, np.tile([0.25, 0.3], (n, 1))),
        "varying": (rest, np.c_[0.3 + 0.15 * np.sin(2 * t), 0.3 + 0.15 * np.cos(3 * t)]),
        "s_curve": feedforward(dd.trajectory.paper_s_curve(), n, p),
        "circle": feedforward(dd.trajectory.circle(1.0, 0.5, duration=20.0), n, p),
        "eight": feedforward(dd.trajectory.figure_eight(), n, p),
    }


def drive(plant: dd.Plant | MujocoPlant, s0: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    s, rows = s0, [s0]
    for u in inputs:
        s, _ = plant.advance(s, u)
        rows.append(s)
    return np.array(rows)


def gap(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between the two runs' points B [m]."""
    return float(np.max(np.hypot(a[:, 4] - b[:, 4], a[:, 5] - b[:, 5])))


# --- the Python loop (no MuJoCo needed) ------------------------------------------------------


def test_the_python_loop_on_the_projects_plant_is_the_native_loop() -> None:
    cfg = dd.MpcConfig(model="exact", offset_free=True)
    traj = dd.trajectory.paper_s_curve()
    native = dd.simulate(COUPLED, cfg, traj, initial_offset=(0.05, -0.02, 0.1))
    python = dd.simulate(
        COUPLED, cfg, traj, initial_offset=(0.05, -0.02, 0.1), plant=dd.Plant(COUPLED, T)
    )
    assert len(python) == len(native) == 32
    for name in ("t", "state", "u", "reference", "u_reference", "velocity_reference", "velocity"):
        np.testing.assert_array_equal(getattr(python, name), getattr(native, name), err_msg=name)
    assert python.status == native.status and python.path == native.path
    assert python.rms_position_error == pytest.approx(native.rms_position_error, rel=1e-12)
    assert python.peak_current_between_samples == native.peak_current_between_samples
    assert python.fallback_steps == native.fallback_steps == 0


def test_the_python_loop_without_currents_and_with_noise() -> None:
    cfg = dd.MpcConfig(model="exact", measured="no_currents")
    traj = dd.trajectory.circle(1.0, 0.5, duration=5.0)
    native = dd.simulate(COUPLED, cfg, traj)
    python = dd.simulate(COUPLED, cfg, traj, plant=dd.Plant(COUPLED, T))
    np.testing.assert_array_equal(python.u, native.u)
    # numpy's noise is not the core's, but declared alike and as large
    noise = dd.MeasurementNoise(position=0.005, angle=0.005, seed=3)
    a = dd.simulate(COUPLED, cfg, traj, noise=noise)
    b = dd.simulate(COUPLED, cfg, traj, noise=noise, plant=dd.Plant(COUPLED, T))
    assert not np.array_equal(a.u, b.u)
    assert 0.3 < b.rms_position_error / a.rms_position_error < 3.0


def test_the_python_loop_refuses_what_belongs_to_the_plant() -> None:
    p, cfg, traj = dd.RobotParams(), dd.MpcConfig(), dd.trajectory.paper_s_curve()
    with pytest.raises(dd.InvalidValueError, match="plant_params"):
        dd.simulate(p, cfg, traj, plant=dd.Plant(p, T), plant_params=p)
    with pytest.raises(dd.InvalidValueError, match="load_torque"):
        dd.simulate(p, cfg, traj, plant=dd.Plant(p, T), load_torque=(0.1, 0.0))
    with pytest.raises(dd.InvalidValueError, match="advance"):
        dd.simulate(p, cfg, traj, plant=object())  # type: ignore[arg-type]
    with pytest.raises(dd.InvalidValueError, match="t_end"):
        dd.simulate(p, cfg, traj, t_end=10.0, plant=dd.Plant(p, T))


# --- open loop -------------------------------------------------------------------------------


@needs_mujoco
@pytest.mark.parametrize("case", list(open_loop_cases(1)))
def test_the_engine_and_the_coupled_plant_agree_within_a_millimetre_over_2_s(case: str) -> None:
    """The target is 1 cm; the engine's step (0.5 ms) leaves 0.07-0.9 mm."""
    s0, inputs = open_loop_cases()[case]
    ours = drive(dd.Plant(COUPLED, T), s0, inputs)
    engine = drive(MujocoPlant(COUPLED, T), s0, inputs)
    assert gap(ours, engine) < 2e-3
    # the heading and the wheel speeds as well
    assert np.max(np.abs(ours[:, 6] - engine[:, 6])) < 2e-3
    assert np.max(np.abs(ours[:, 2:4] - engine[:, 2:4])) < 0.01 * np.max(np.abs(ours[:, 2:4]))
    # the paper's plant, without the terms, is far off on every path that turns
    if case not in ("straight", "circle"):
        assert gap(drive(dd.Plant(dd.RobotParams(), T), s0, inputs), engine) > 0.02


@needs_mujoco
def test_the_engine_and_the_coupled_plant_agree_with_the_small_losses_off() -> None:
    lossless = COUPLED.replace(kr=1e-12, kv=1e-12, kw=1e-12)  # the least RobotParams takes
    for case, (s0, inputs) in open_loop_cases(p=lossless).items():
        ours = drive(dd.Plant(lossless, T), s0, inputs)
        engine = drive(MujocoPlant(lossless, T), s0, inputs)
        assert gap(ours, engine) < 2e-3, case  # 0.07-1.05 mm


@needs_mujoco
def test_cancelling_the_two_terms_in_the_engine_gives_the_papers_plant() -> None:
    paper = dd.RobotParams()
    c = dd.Controller(paper, dd.MpcConfig(), dd.trajectory.paper_s_curve())
    s0, inputs = c.initial_state(), np.array([c.feedforward(k) for k in range(20)])
    ours = drive(dd.Plant(paper, T), s0, inputs)
    engine = drive(MujocoPlant(paper, T, com_coupling=False), s0, inputs)
    assert gap(ours, engine) < 0.01  # 4.5 mm, halved by halving the engine's step
    assert gap(ours, drive(MujocoPlant(paper, T), s0, inputs)) > 0.5


@needs_mujoco
def test_mujocos_default_contacts_shorten_the_wheels_by_centimetres_over_2_s() -> None:
    s0, inputs = open_loop_cases()["s_curve"]
    ours = drive(dd.Plant(COUPLED, T), s0, inputs)
    assert gap(ours, drive(MujocoPlant(COUPLED, T, engine=MUJOCO_DEFAULTS), s0, inputs)) > 0.03


# --- contacts --------------------------------------------------------------------------------


def rolling_radius(plant: MujocoPlant) -> float:
    """Point B's path over the wheels' turn on a straight run at full speed [m]."""
    s = np.zeros(7)
    for _ in range(10):
        s, _ = plant.advance(s, [0.5, 0.5])
    x0, th0 = plant.data.qpos[0], plant.data.qpos[7:9].copy()
    for _ in range(10):
        s, _ = plant.advance(s, [0.5, 0.5])
    return float((plant.data.qpos[0] - x0) / np.mean(plant.data.qpos[7:9] - th0))


@needs_mujoco
def test_the_wheels_roll_on_their_radius() -> None:
    plant = MujocoPlant(COUPLED, T)
    # settled on the floor within a micrometre, and rolling on r within 1e-5
    assert 0 <= COUPLED.r - plant.data.qpos[2] < 1e-6
    assert rolling_radius(plant) == pytest.approx(COUPLED.r, rel=1e-5)
    # MuJoCo's defaults sink 0.36 mm and roll 0.4 % short
    soft = MujocoPlant(COUPLED, T, engine=MUJOCO_DEFAULTS)
    assert COUPLED.r - soft.data.qpos[2] > 2e-4
    assert rolling_radius(soft) < 0.998 * COUPLED.r
    # unequal wheels: each rolls on its own radius
    small = MujocoPlant(COUPLED, T, wheel_radii=(COUPLED.r, 0.8 * COUPLED.r))
    s = np.zeros(7)
    for _ in range(10):
        s, _ = small.advance(s, [0.3, 0.3])
    # equal voltages, the right wheel 20 % smaller: the robot turns right at the rate of
    # the two wheels' rolling speeds
    p = COUPLED
    assert s[6] < 0
    expected = (0.8 * p.r * s[3] - p.r * s[2]) / (p.pG * (p.lL + p.lR))
    assert small.data.qvel[5] == pytest.approx(expected, rel=0.01)


@needs_mujoco
def test_no_chattering_on_the_s_curves_feedforward() -> None:
    """At every engine step the normal forces move smoothly: they change fast only in the
    first 5 ms after each change of input (the currents' transient shifts the load), and
    their step-to-step change keeps its sign but at the response's extrema (chattering would
    flip it at nearly every step); the chassis hardly moves vertically."""
    c = dd.Controller(COUPLED, dd.MpcConfig(), dd.trajectory.paper_s_curve())
    plant = MujocoPlant(COUPLED, T, log_contacts=True)
    s = c.initial_state()
    for k in range(10):
        s, _ = plant.advance(s, c.feedforward(k))
    log = plant.contact_log
    assert log.shape == (10 * 200, 8)
    since_input = np.round(log[:, 0] / plant.model.opt.timestep).astype(int) % 200
    calm = since_input[1:] > 10  # more than 5 ms after an input change
    for col in (1, 2, 3):
        n = log[:, col]
        assert n.min() > 1.0  # every wheel and the caster keep touching
        d = np.diff(n)
        assert np.max(np.abs(d[calm])) < 0.01  # N per step, against 6-9 N
        flips = np.sum((np.sign(d[1:]) != np.sign(d[:-1])) & calm[1:] & calm[:-1])
        assert flips <= 3 * 10  # at most 3 per sample of 200 steps; measured under 1
    assert np.max(np.abs(log[:, 6])) < 1e-5  # m/s vertically
    assert np.max(np.abs(log[:, 7])) < 1e-4  # rad/s in pitch
    # and the grip holds: friction below the cone
    assert np.max(log[:, 4:6] / log[:, 1:3]) < 1.0


# --- the plant's interface -------------------------------------------------------------------


@needs_mujoco
def test_the_plant_continues_its_run_or_places_the_robot_afresh() -> None:
    plant = MujocoPlant(COUPLED, T)
    s0 = np.array([0.5, 0.5, 100.0, 120.0, 1.0, -2.0, 0.3])
    s1, peak = plant.advance(s0, [0.4, 0.5])
    assert peak >= max(abs(s0[0]), abs(s1[0]), abs(s1[1]))
    s2, _ = plant.advance(s1, [0.4, 0.5])
    again = MujocoPlant(COUPLED, T)
    t1, _ = again.advance(s0, [0.4, 0.5])
    np.testing.assert_array_equal(t1, s1)
    # placing at s1 afresh loses the engine's state (contacts, tilt) but little else
    fresh, _ = MujocoPlant(COUPLED, T).advance(s1, [0.4, 0.5])
    assert np.hypot(*(fresh[4:6] - s2[4:6])) < 1e-3
    # the heading is continuous over turns
    s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0])
    for _ in range(10):
        s, _ = plant.advance(s, [0.2, 0.45])
    assert s[6] > math.pi


@needs_mujoco
def test_the_payload_and_the_friction_act() -> None:
    # 0.3 kg 10 cm to the left of B: the whole weight stands on the floor, and the wheels'
    # difference carries the payload's moment about the heading (the caster is on it)
    plant = MujocoPlant(
        COUPLED, T, payload_mass=0.3, payload_offset=(0.0, 0.1, 0.0), log_contacts=True
    )
    plant.advance(np.zeros(7), [0.0, 0.0])
    n_l, n_r, n_c = plant.contact_log[-1, 1:4]
    assert n_l + n_r + n_c == pytest.approx((COUPLED.m + 0.3) * 9.81, rel=1e-3)
    assert (n_l - n_r) * COUPLED.lL == pytest.approx(0.3 * 9.81 * 0.1, rel=1e-3)
    # on ice the S-curve's feed-forward slides off the coupled plant's path
    s0, inputs = open_loop_cases()["s_curve"]
    ours = drive(dd.Plant(COUPLED, T), s0, inputs)
    assert gap(ours, drive(MujocoPlant(COUPLED, T, friction=0.2), s0, inputs)) > 0.1


@needs_mujoco
def test_bad_values_are_refused_by_name() -> None:
    with pytest.raises(dd.InvalidValueError, match="friction"):
        MujocoPlant(COUPLED, T, friction=0.0)
    with pytest.raises(dd.InvalidValueError, match="wheel_radii"):
        MujocoPlant(COUPLED, T, wheel_radii=(0.05, -1.0))
    with pytest.raises(dd.InvalidValueError, match="`T`"):
        MujocoPlant(COUPLED, 0.10013)
    with pytest.raises(dd.InvalidValueError, match="params"):
        MujocoPlant(dd.RobotParams(m=0.05), T)
    plant = MujocoPlant(COUPLED, T)
    with pytest.raises(dd.InvalidValueError, match="state"):
        plant.advance(np.zeros(6), [0.5, 0.5])
    with pytest.raises(dd.InvalidValueError, match="`u`"):
        plant.advance(np.zeros(7), [0.5, math.nan])


# --- closed loop -----------------------------------------------------------------------------


def closed(traj: dd.Trajectory, plant: MujocoPlant | dd.Plant, **cfg: object) -> float:
    config = dd.MpcConfig(model="exact", **cfg)  # type: ignore[arg-type]
    r = dd.simulate(COUPLED, config, traj, plant=plant)
    assert r.fallback_steps == 0
    return r.rms_position_error


@needs_mujoco
@pytest.mark.parametrize("offset_free", [False, True])
def test_closed_loop_s_curve_on_the_engine(offset_free: bool) -> None:
    # measured 1.5 / 1.4 mm; the target is 15 mm
    rms = closed(dd.trajectory.paper_s_curve(), MujocoPlant(COUPLED, T), offset_free=offset_free)
    assert rms < 3e-3


@needs_mujoco
def test_closed_loop_figure_eight_on_the_engine_is_the_projects_plants() -> None:
    """At N = 20 the target (10 mm) holds by a hair, as on the project's own coupled plant:
    the eight asks the coupled robot for inputs below 0 at its lobes (docs/model.md §11)."""
    eight = dd.trajectory.figure_eight()
    engine = closed(eight, MujocoPlant(COUPLED, T), N=20)
    ours = closed(eight, dd.Plant(COUPLED, T), N=20)
    assert engine < 0.0105
    assert engine == pytest.approx(ours, rel=0.05)


@needs_mujoco
def test_closed_loop_circle_on_the_engine_and_on_a_perturbed_robot() -> None:
    """The circle's last 30 s of 60: nominal 0.86 mm at N = 5; the perturbed robot (+20 %
    mass and inertias, the right wheel 20 % smaller, 0.3 kg 10 cm to the left) with
    offset-free 1.15 mm at N = 20 (4.5 mm at N = 5). The target is 5 mm."""
    circle = dd.trajectory.circle(1.0, 0.5, duration=60.0)

    def last_30_s(r: dd.SimulationResult) -> float:
        e = r.position_error[r.t >= 30.0 - 1e-9]
        return float(np.sqrt(np.mean(e**2)))

    cfg = dd.MpcConfig(model="exact")
    nominal = dd.simulate(COUPLED, cfg, circle, plant=MujocoPlant(COUPLED, T))
    assert last_30_s(nominal) < 1.5e-3
    heavy = COUPLED.replace(m=1.2 * COUPLED.m, JT=1.2 * COUPLED.JT, J=1.2 * COUPLED.J)
    perturbed = MujocoPlant(
        heavy,
        T,
        wheel_radii=(COUPLED.r, 0.8 * COUPLED.r),
        payload_mass=0.3,
        payload_offset=(0.0, 0.1, 0.0),
    )
    r = dd.simulate(COUPLED, cfg.replace(N=20, offset_free=True), circle, plant=perturbed)
    assert r.fallback_steps == 0
    assert last_30_s(r) < 3e-3
    assert r.plant_params == heavy
