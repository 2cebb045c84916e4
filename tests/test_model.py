"""The model against independent computations of the paper's equations."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import ddmpc_rs as dd


def numeric_model(p: dd.RobotParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A_D, B_D, C_D by solving eqs (1)-(8) at unit states and inputs (docs/model.md, eq (6)
    with r_G k_w)."""
    rg = p.r / p.pG
    jb = p.JT + p.m * p.lT**2
    ll = p.lL + p.lR
    c = np.array([[0, 0, p.lR * rg / ll, p.lL * rg / ll], [0, 0, -rg / ll, rg / ll]])

    def rates(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        il, ir, wl, wr = x
        di_l = (u[0] * p.U0 - p.K * wl - p.R * il - p.Rz * (il + ir)) / p.L  # eq (1)
        di_r = (u[1] * p.U0 - p.K * wr - p.R * ir - p.Rz * (il + ir)) / p.L  # eq (2)
        v_b, w_b = c @ x  # eqs (7), (8)
        # Unknowns [dwL, dwR, ML, MR]; dv_B and dw_B follow from eqs (7), (8).
        dv = rg / ll * np.array([p.lR, p.lL, 0, 0])
        dw = rg / ll * np.array([-1, 1, 0, 0])
        m = np.array(
            [
                [p.J, 0, 1, 0],  # eq (3)
                [0, p.J, 0, 1],  # eq (4)
                np.array([0, 0, 1, 1]) - rg * p.m * dv,  # eq (5)
                np.array([0, 0, -p.lL, p.lR]) - rg * jb * dw,  # eq (6)
            ]
        )
        rhs = np.array(
            [p.K * il - p.kr * wl, p.K * ir - p.kr * wr, rg * p.kv * v_b, rg * p.kw * w_b]
        )
        dwl, dwr, _, _ = np.linalg.solve(m, rhs)
        return np.array([di_l, di_r, dwl, dwr])

    a = np.column_stack([rates(e, np.zeros(2)) for e in np.eye(4)])
    b = np.column_stack([rates(np.zeros(4), e) for e in np.eye(2)])
    return a, b, c


def eq9_steady_state(p: dd.RobotParams, u_l: float, u_r: float) -> np.ndarray:
    rg = p.r / p.pG
    ll = p.lL + p.lR
    m = np.array(
        [
            [p.R + p.Rz, p.Rz, p.K, 0, 0, 0, 0, 0],
            [p.Rz, p.R + p.Rz, 0, p.K, 0, 0, 0, 0],
            [p.K, 0, -p.kr, 0, -1, 0, 0, 0],
            [0, p.K, 0, -p.kr, 0, -1, 0, 0],
            [0, 0, 0, 0, 1, 1, -rg * p.kv, 0],
            [0, 0, 0, 0, -p.lL, p.lR, 0, -rg * p.kw],  # row 6 corrected (docs/model.md)
            [0, 0, p.lR, p.lL, 0, 0, -ll / rg, 0],
            [0, 0, -1, 1, 0, 0, 0, -ll / rg],
        ]
    )
    return np.linalg.solve(m, [u_l * p.U0, u_r * p.U0, 0, 0, 0, 0, 0, 0])


positive = st.floats(min_value=0.2, max_value=5.0)
PARAM_FIELDS = dd.RobotParams.QUANTITIES


@st.composite
def random_params(draw: st.DrawFn) -> dd.RobotParams:
    base = dd.RobotParams()
    return base.replace(**{f: getattr(base, f) * draw(positive) for f in PARAM_FIELDS})


def test_defaults_are_the_spec_table() -> None:
    spec = dict(
        R=0.5,
        Rz=0.1,
        L=1e-3,
        K=0.012,
        J=2e-5,
        kr=1e-5,
        U0=10,
        r=0.05,
        pG=5,
        lL=0.15,
        lR=0.15,
        lT=0.05,
        m=2.0,
        JT=0.03,
        kv=0.5,
        kw=0.05,
        com_coupling=False,
    )
    assert dd.RobotParams().to_dict() == spec


def test_dynamics_shapes_and_electrical_poles(params: dd.RobotParams) -> None:
    a, b, c = dd.dynamics_matrices(params)
    assert (a.shape, b.shape, c.shape) == ((4, 4), (4, 2), (2, 4))
    poles = np.sort(np.linalg.eigvals(a).real)
    assert np.all(poles < 0)
    assert -800 < poles[0] < -600 and -600 < poles[1] < -400


@settings(max_examples=60, deadline=None)
@given(random_params())
def test_dynamics_matrices_match_numeric_solve_of_eqs_1_to_8(p: dd.RobotParams) -> None:
    a, b, c = dd.dynamics_matrices(p)
    a_n, b_n, c_n = numeric_model(p)
    for got, want in ((a, a_n), (b, b_n), (c, c_n)):
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12 * np.abs(want).max())


@settings(max_examples=40, deadline=None)
@given(random_params(), st.floats(-1, 1), st.floats(-1, 1))
def test_steady_state_matches_eq_9(p: dd.RobotParams, u_l: float, u_r: float) -> None:
    s = dd.steady_state(p, u_l, u_r)
    want = eq9_steady_state(p, u_l, u_r)
    assert s.shape == (8,)
    np.testing.assert_allclose(s, want, rtol=1e-9, atol=1e-12)
    a, b, _ = dd.dynamics_matrices(p)
    np.testing.assert_allclose(s[:4], -np.linalg.solve(a, b @ [u_l, u_r]), rtol=1e-8, atol=1e-12)


def test_steady_state_drives_forward_for_equal_inputs(params: dd.RobotParams) -> None:
    s = dd.steady_state(params, 0.5, 0.5)
    assert s[6] > 0 and abs(s[7]) < 1e-12 and s[0] == pytest.approx(s[1])


@pytest.mark.parametrize("t", [1e-3, 0.01, 0.1, 0.2])
def test_discretize_matches_expm(params: dd.RobotParams, t: float) -> None:
    a, b, _ = dd.dynamics_matrices(params)
    ad, bd = dd.discretize(a, b, t)
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = a, b
    e = scipy.linalg.expm(aug * t)
    np.testing.assert_allclose(ad, e[:4, :4], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bd, e[:4, 4:], rtol=1e-9, atol=1e-12)
    # Independently: B_d = A^-1 (A_d - I) B for invertible A.
    np.testing.assert_allclose(bd, np.linalg.solve(a, (ad - np.eye(4)) @ b), rtol=1e-7, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 3), st.floats(1e-3, 2.0), st.integers(0, 2**31))
def test_discretize_any_system(n: int, m: int, t: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    ad, bd = dd.discretize(a, b, t)
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    e = scipy.linalg.expm(aug * t)
    np.testing.assert_allclose(ad, e[:n, :n], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(bd, e[:n, n:], rtol=1e-8, atol=1e-10)


def test_discretized_model_is_stable_where_euler_is_not(params: dd.RobotParams) -> None:
    a, b, _ = dd.dynamics_matrices(params)
    ad, _ = dd.discretize(a, b, 0.1)
    assert np.abs(np.linalg.eigvals(ad)).max() < 1
    assert np.abs(np.linalg.eigvals(np.eye(4) + 0.1 * a)).max() > 1


def test_plant_holds_steady_state(params: dd.RobotParams) -> None:
    s = dd.steady_state(params, 0.6, 0.6)
    plant = dd.Plant(params, 0.1)
    state = np.array([*s[:4], 0.0, 0.0, 0.0])
    nxt, i_max = plant.advance(state, [0.6, 0.6])
    np.testing.assert_allclose(nxt[:4], s[:4], rtol=1e-9)
    assert nxt[4] == pytest.approx(0.1 * s[6], rel=1e-9)  # straight line at v_B
    assert nxt[5] == pytest.approx(0.0, abs=1e-12)
    assert i_max == pytest.approx(abs(s[0]), rel=1e-9)
