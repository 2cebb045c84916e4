"""RobotParams and MpcConfig: defaults, overrides, TOML."""

from pathlib import Path

import pytest

import ddmpc_rs as dd


def test_overrides_and_derived() -> None:
    p = dd.RobotParams(m=3.0, lT=0.1)
    assert p.m == 3.0 and p.R == 0.5
    assert p.r_G == pytest.approx(0.01)
    assert pytest.approx(0.03 + 3.0 * 0.01) == p.J_B
    assert p.replace(m=2.0) == dd.RobotParams(lT=0.1)
    with pytest.raises(TypeError):
        dd.RobotParams(mass=3.0)  # type: ignore[call-arg]


def test_params_change_the_model() -> None:
    a1, _, _ = dd.dynamics_matrices(dd.RobotParams())
    a2, _, _ = dd.dynamics_matrices(dd.RobotParams(L=2e-3))
    assert a2[0, 0] == pytest.approx(a1[0, 0] / 2)


def test_from_toml_both_layouts(tmp_path: Path) -> None:
    f = tmp_path / "a.toml"
    f.write_text("m = 2.5\nU0 = 12\n")
    assert dd.RobotParams.from_toml(f) == dd.RobotParams(m=2.5, U0=12.0)
    f.write_text("# my robot\n[robot]\nR = 0.4\nkw = 0.07\n")
    assert dd.RobotParams.from_toml(str(f)) == dd.RobotParams(R=0.4, kw=0.07)


def test_config_defaults_are_the_paper_scenario() -> None:
    c = dd.MpcConfig()
    assert (c.T, c.N, c.Qy, c.Rdu, c.u_min, c.u_max) == (0.1, 5, (1, 10, 10), (10, 10), 0, 1)
    assert c.max_current is None and c.model == "paper"
    c2 = dd.MpcConfig(Qy=[1, 2, 3], Rdu=(4, 5))
    assert c2.Qy == (1.0, 2.0, 3.0) and c2.Rdu == (4.0, 5.0)
    assert c2.replace(N=7).N == 7
