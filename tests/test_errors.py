"""Bad input: a clear error naming the field and the value, never a crash."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ddmpc_rs as dd

S = dd.trajectory.paper_s_curve()


def test_exception_hierarchy() -> None:
    assert issubclass(dd.InvalidValueError, ValueError)
    assert issubclass(dd.DdmpcError, RuntimeError)
    assert dd.InvalidValueError.__module__ == "ddmpc_rs"


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"m": -1.0}, "`m` = -1"),
        ({"R": math.nan}, "`R` = NaN"),
        ({"L": 0.0}, "`L` = 0"),
        ({"kv": -0.5}, "`kv` = -0.5"),
        ({"U0": math.inf}, "`U0` = inf"),
    ],
)
def test_bad_params(kwargs: dict[str, float], text: str) -> None:
    with pytest.raises(dd.InvalidValueError) as e:
        dd.RobotParams(**kwargs)
    assert text in str(e.value)


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"T": 0.0}, "`T` = 0"),
        ({"T": -0.1}, "`T` = -0.1"),
        ({"N": 0}, "`N` = 0"),
        ({"N": -3}, "`N` = -3: horizon must be in 1..=500"),  # the real range, not ">= 0"
        ({"N": 2.5}, "`N` = 2.5"),
        ({"Qy": (1.0, -1.0, 1.0)}, "`Qy[1]` = -1"),
        ({"Qy": (1.0, 2.0)}, "`Qy` has shape (2,)"),
        ({"Rdu": (math.nan, 1.0)}, "`Rdu[0]` = NaN"),
        ({"Rdu": (1.0, "x")}, "`Rdu[1]` = 'x'"),
        ({"u_min": 1.0, "u_max": 0.0}, "`u_min` = 1"),
        ({"max_current": -4.0}, "`max_current` = -4"),
        ({"max_du": 0.0}, "`max_du` = 0"),
        ({"max_wheel_speed": math.nan}, "`max_wheel_speed` = NaN"),
        ({"model": "fast"}, "`model` = fast"),
        ({"current_limit_between_samples": True}, "`current_limit_between_samples` = true"),
        ({"max_iterations": 0}, "`max_iterations` = 0"),
        ({"max_iterations": -2}, "`max_iterations` = -2: must be >= 1"),
        (
            {"intra_sample_points": -1, "max_current": 4.0, "current_limit_between_samples": True},
            "`intra_sample_points` = -1: must be in 1..=64",
        ),
        ({"soft_constraint_weight": -1.0}, "`soft_constraint_weight` = -1"),
        ({"time_limit": 0.0}, "`time_limit` = 0"),
        ({"formulation": "dense"}, "`formulation` = dense"),
        ({"solver": "qpoases"}, "`solver` = qpoases"),
    ],
)
def test_bad_config(kwargs: dict[str, object], text: str) -> None:
    with pytest.raises(dd.InvalidValueError) as e:
        dd.MpcConfig(**kwargs)  # type: ignore[arg-type]
    assert text in str(e.value)


def test_bad_controller_steps(params: dd.RobotParams) -> None:
    ctrl = dd.Controller(params, dd.MpcConfig(), S)
    x0 = ctrl.initial_state()
    cases = [
        (-1, x0, "`k` = -1"),
        (32, x0, "`k` = 32"),
        (10**30, x0, "`k`"),
        (0, x0[:6], "`state` has shape (6,), expected (7,)"),
        (0, np.zeros((7, 1)), "`state` has shape (7, 1)"),
        (0, np.where(np.arange(7) == 4, np.nan, x0), "`state[4]` = NaN"),
        (0, np.where(np.arange(7) == 6, np.inf, x0), "`state[6]` = inf"),
    ]
    for k, state, text in cases:
        with pytest.raises(dd.InvalidValueError) as e:
            ctrl.step(k, state)
        assert text in str(e.value), (text, str(e.value))
    with pytest.raises(dd.InvalidValueError, match=r"`k` = 1\.5"):
        ctrl.step(1.5, x0)  # type: ignore[arg-type]
    # After bad calls the controller still works.
    assert ctrl.step(0, x0).status == "solved"


def test_bad_simulate_options(params: dd.RobotParams) -> None:
    cfg = dd.MpcConfig()
    with pytest.raises(dd.InvalidValueError, match="`t_end` = 10"):
        dd.simulate(params, cfg, S, t_end=10.0)
    with pytest.raises(dd.InvalidValueError, match="`t_end` = -1"):
        dd.simulate(params, cfg, S, t_end=-1.0)
    with pytest.raises(dd.InvalidValueError, match="`plant_substep` = 0"):
        dd.simulate(params, cfg, S, plant_substep=0.0)
    with pytest.raises(dd.InvalidValueError, match=r"`initial_offset\[2\]` = NaN"):
        dd.simulate(params, cfg, S, initial_offset=(0.0, 0.0, math.nan))
    with pytest.raises(dd.InvalidValueError, match=r"`noise\.position` = -1"):
        dd.simulate(params, cfg, S, noise=dd.MeasurementNoise(position=-1.0))


def test_bad_matrices() -> None:
    a, b = -np.eye(2), np.ones((2, 1))
    with pytest.raises(dd.InvalidValueError, match="`A` has shape"):
        dd.discretize(np.ones(4), b, 0.1)
    with pytest.raises(dd.InvalidValueError, match="`B` has shape"):
        dd.discretize(a, np.ones((3, 1)), 0.1)
    with pytest.raises(dd.InvalidValueError, match="`A` has shape"):
        dd.discretize(np.ones((2, 3)), b, 0.1)
    with pytest.raises(dd.InvalidValueError, match="`T` = 0"):
        dd.discretize(a, b, 0.0)
    with pytest.raises(dd.InvalidValueError, match="`A` = NaN"):
        dd.discretize(np.array([[math.nan, 0], [0, 1]]), b, 0.1)
    with pytest.raises(dd.InvalidValueError, match="`A` has shape"):
        dd.discretize(np.zeros((0, 0)), np.zeros((0, 1)), 0.1)
    with pytest.raises(dd.InvalidValueError, match="`u_l` = NaN"):
        dd.steady_state(dd.RobotParams(), math.nan, 0.5)


def test_bad_plant_input(params: dd.RobotParams) -> None:
    plant = dd.Plant(params, 0.1)
    with pytest.raises(dd.InvalidValueError, match=r"`state` has shape \(3,\)"):
        plant.advance(np.zeros(3), [0.5, 0.5])
    with pytest.raises(dd.InvalidValueError, match=r"`u\[1\]` = NaN"):
        plant.advance(np.zeros(7), [0.5, math.nan])


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from(
        [
            "T",
            "N",
            "u_min",
            "u_max",
            "max_current",
            "max_du",
            "max_wheel_speed",
            "soft_constraint_weight",
            "max_iterations",
            "intra_sample_points",
        ]
    ),
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**20), 10**20)),
)
def test_any_config_value_is_accepted_or_rejected_cleanly(field: str, value: float) -> None:
    try:
        cfg = dd.MpcConfig(**{field: value})  # type: ignore[arg-type]
    except dd.InvalidValueError as e:
        assert f"`{field}`" in str(e) or "`u_min`" in str(e) or "`N`" in str(e)
        return
    # Accepted values must build a controller or fail with a clear error, not crash.
    if cfg.N > 60 or cfg.T < 0.01 or cfg.T > 1.0:
        return  # valid but slow or not trackable at this T; not what this test is about
    try:
        ctrl = dd.Controller(dd.RobotParams(), cfg, S)
        ctrl.step(0, ctrl.initial_state())
    except (dd.InvalidValueError, dd.DdmpcError):
        pass


def test_toml_errors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "bad.toml"
    p.write_text("m = 2.5\nmass = 3\n")
    with pytest.raises(dd.InvalidValueError, match="'mass'"):
        dd.RobotParams.from_toml(p)
    p.write_text('m = "heavy"\n')
    with pytest.raises(dd.InvalidValueError, match="`m` = 'heavy'"):
        dd.RobotParams.from_toml(p)
    p.write_text("m = -2\n")
    with pytest.raises(dd.InvalidValueError, match="`m` = -2"):
        dd.RobotParams.from_toml(p)


@settings(max_examples=150, deadline=None)
@given(
    st.sampled_from(dd.RobotParams.QUANTITIES),
    st.floats(allow_nan=True, allow_infinity=True),
)
def test_any_param_value_is_accepted_or_rejected_cleanly(field: str, value: float) -> None:
    try:
        p = dd.RobotParams(**{field: value})
    except dd.InvalidValueError as e:
        assert f"`{field}`" in str(e)
        return
    try:
        a, b, c = dd.dynamics_matrices(p)
        dd.steady_state(p, 0.5, 0.4)
    except dd.InvalidValueError:
        return  # e.g. a lossless robot has no steady state
    assert a.shape == (4, 4) and b.shape == (4, 2) and c.shape == (2, 4)
