"""`RobotParams.com_coupling`: the chassis terms of a centre of mass ahead of the axle, against
scipy's LSODA (it switches to BDF where the motors' currents are stiff) on the Newton–Euler
equations, and in closed loop."""

from __future__ import annotations

import pickle
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import ddmpc_rs as dd


def newton_euler(p: dd.RobotParams, u: np.ndarray) -> Callable[[float, np.ndarray], np.ndarray]:
    """The robot's right-hand side written from the balances: the wheels' torques, then
    m (v' - lT w^2) = F - kv v and (JT + m lT^2) w' + m lT v w = tau - kw w about B."""
    rg, length = p.r / p.pG, p.lL + p.lR
    jb = p.JT + p.m * p.lT**2

    def f(_t: float, s: np.ndarray) -> np.ndarray:
        il, ir, wl, wr, _x, _y, a = s
        v = rg / length * (p.lR * wl + p.lL * wr)
        w = rg / length * (wr - wl)
        dil = (u[0] * p.U0 - (p.R + p.Rz) * il - p.Rz * ir - p.K * wl) / p.L
        dir_ = (u[1] * p.U0 - (p.R + p.Rz) * ir - p.Rz * il - p.K * wr) / p.L
        # unknowns [dwL, dwR, ML, MR]: motor torque balances, then the chassis' force and
        # moment, the wheels' torques ML, MR acting through rg
        m = np.array(
            [
                [p.J, 0.0, 1.0, 0.0],
                [0.0, p.J, 0.0, 1.0],
                [p.m * rg / length * p.lR, p.m * rg / length * p.lL, -1 / rg, -1 / rg],
                [-jb * rg / length, jb * rg / length, p.lL / rg, -p.lR / rg],
            ]
        )
        rhs = [
            p.K * il - p.kr * wl,
            p.K * ir - p.kr * wr,
            -p.kv * v + p.m * p.lT * w * w,
            -p.kw * w - p.m * p.lT * v * w,
        ]
        dwl, dwr, _, _ = np.linalg.solve(m, rhs)
        return np.array([dil, dir_, dwl, dwr, v * np.cos(a), v * np.sin(a), w])

    return f


def test_the_coupled_plant_matches_a_stiff_integration_of_the_balances() -> None:
    p = dd.RobotParams(com_coupling=True)
    plant = dd.Plant(p, 0.1)
    plain = dd.Plant(dd.RobotParams(), 0.1)
    s = np.array([0.3, -0.2, 30.0, 45.0, 0.5, -1.0, 2.9])
    s_ref, s_plain = s.copy(), s.copy()
    inputs = [(0.9, 0.1), (0.2, 0.8), (0.5, 0.5), (1.0, 0.0), (0.0, 1.0)] * 4
    for u in inputs:
        s, _ = plant.advance(s, np.array(u))
        s_plain, _ = plain.advance(s_plain, np.array(u))
        sol = solve_ivp(
            newton_euler(p, np.array(u)), (0.0, 0.1), s_ref, method="LSODA", rtol=1e-11, atol=1e-12
        )
        s_ref = sol.y[:, -1]
        scale = np.r_[1 + np.abs(s_ref[:4]), np.ones(3)]
        np.testing.assert_array_less(np.abs(s - s_ref) / scale, 1e-6)
    # the terms matter: 2 s of these inputs end the robots apart
    assert np.hypot(*(s[4:6] - s_plain[4:6])) > 0.05


def test_the_switch_round_trips_and_refuses_what_is_not_a_bool(tmp_path: Path) -> None:
    p = dd.RobotParams(com_coupling=True, m=3.0)
    assert p.to_dict()["com_coupling"] is True
    assert pickle.loads(pickle.dumps(p)) == p
    assert "com_coupling" not in dd.RobotParams.QUANTITIES
    f = tmp_path / "robot.toml"
    f.write_text("m = 3.0\ncom_coupling = true\n")
    assert dd.RobotParams.from_toml(f) == p
    for bad in (1, "yes", 1.0, None):
        with pytest.raises(dd.InvalidValueError, match="`com_coupling`"):
            dd.RobotParams(com_coupling=bad)  # type: ignore[arg-type]
    f.write_text("com_coupling = 1\n")
    with pytest.raises(dd.InvalidValueError, match="`com_coupling` = 1"):
        dd.RobotParams.from_toml(f)


@pytest.mark.parametrize("model", ["paper", "exact"])
@pytest.mark.parametrize("offset_free", [False, True])
@pytest.mark.parametrize("max_current", [None, 4.0])
def test_modelling_the_terms_tracks_the_coupled_robot_better(
    model: str, offset_free: bool, max_current: float | None
) -> None:
    plant = dd.RobotParams(com_coupling=True)
    cfg = dd.MpcConfig(model=model, offset_free=offset_free, max_current=max_current)
    s = dd.trajectory.paper_s_curve()
    with_terms = dd.simulate(plant, cfg, s, plant_params=plant)
    without = dd.simulate(dd.RobotParams(), cfg, s, plant_params=plant)
    for r in (with_terms, without):
        assert r.fallback_steps == 0
        assert r.u.min() >= 0.0 and r.u.max() <= 1.0
    if max_current is not None:
        # the coupled robot needs more current than 4 A on the S-curve: the model that knows
        # it keeps the limit at the samples, the one that does not overruns it (and, with
        # offset-free, tracks closer for it)
        peak = [np.abs(r.state[:, :2]).max() for r in (with_terms, without)]
        assert peak[0] <= max_current * 1.005 < max_current * 1.01 < peak[1]
    if max_current is None or not offset_free:
        assert with_terms.rms_position_error <= without.rms_position_error
    if model == "exact" and max_current is None:
        # the coupled exact model is the plant's: the nominal figure of the S-curve
        assert with_terms.rms_position_error < 2e-3 < 0.05 < without.rms_position_error


def test_a_sweep_keeps_the_switch_for_every_plant() -> None:
    p = dd.RobotParams(com_coupling=True)
    t = dd.sweep(p, dd.MpcConfig(), "paper", samples=2, perturb=0.1, seed=3, t_end=0.5)
    assert t["com_coupling"].tolist() == [True, True]
