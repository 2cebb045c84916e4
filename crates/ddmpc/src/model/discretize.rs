//! Zero-order-hold discretisation through the matrix exponential (docs/model.md §1: forward Euler is
//! unstable at T = 0.1 s with electrical poles near −500 and −700 1/s).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, Matrix2x4, Matrix4, Matrix4x2};

use crate::error::{Error, Result};
use crate::model::dynamics::ContinuousModel;

/// `(A_d, B_d)` with `A_d = e^{A T}`, `B_d = ∫₀ᵀ e^{A s} ds B`, from the exponential of the
/// augmented `[[A, B], [0, 0]] T`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(Error::shape(
            "A",
            "(n, n), n > 0",
            format!("({}, {})", n, a.ncols()),
        ));
    }
    if b.nrows() != n {
        return Err(Error::shape(
            "B",
            format!("({n}, m)"),
            format!("({}, {})", b.nrows(), b.ncols()),
        ));
    }
    if !t.is_finite() || t <= 0.0 {
        return Err(Error::invalid("T", t, "sample time must be finite and > 0"));
    }
    if let Some(v) = a.iter().find(|v| !v.is_finite()) {
        return Err(Error::invalid("A", v, "entries must be finite"));
    }
    if let Some(v) = b.iter().find(|v| !v.is_finite()) {
        return Err(Error::invalid("B", v, "entries must be finite"));
    }
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * t));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * t));
    #[cfg(feature = "std")]
    let e = aug.exp();
    #[cfg(not(feature = "std"))]
    let e = expm(&aug)?;
    if e.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("A·T", t, "matrix exponential overflowed"));
    }
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// `e^M` by scaling and squaring with the degree-13 Padé approximant (Higham 2005): nalgebra
/// computes it only with `std`.
#[cfg_attr(feature = "std", allow(dead_code))]
pub(crate) fn expm(m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    const B: [f64; 14] = [
        64_764_752_532_480_000.0,
        32_382_376_266_240_000.0,
        7_771_770_303_897_600.0,
        1_187_353_796_428_800.0,
        129_060_195_264_000.0,
        10_559_470_521_600.0,
        670_442_572_800.0,
        33_522_128_640.0,
        1_323_241_920.0,
        40_840_800.0,
        960_960.0,
        16_380.0,
        182.0,
        1.0,
    ];
    // θ₁₃: the largest 1-norm the approximant meets to double precision
    const THETA_13: f64 = 5.371_920_351_148_152;
    let n = m.nrows();
    let norm1 = (0..n)
        .map(|c| m.column(c).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm1 > THETA_13 {
        (norm1 / THETA_13).log2().ceil() as i32
    } else {
        0
    };
    let a = m * 2f64.powi(-s);
    let eye = DMatrix::<f64>::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * B[13] + &a4 * B[11] + &a2 * B[9])
        + &a6 * B[7]
        + &a4 * B[5]
        + &a2 * B[3]
        + &eye * B[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * B[12] + &a4 * B[10] + &a2 * B[8])
        + &a6 * B[6]
        + &a4 * B[4]
        + &a2 * B[2]
        + &eye * B[0];
    let mut r = (&v - &u)
        .lu()
        .solve(&(&v + &u))
        .ok_or_else(|| Error::invalid("A·T", norm1, "matrix exponential is singular"))?;
    for _ in 0..s {
        r = &r * &r;
    }
    Ok(r)
}

/// The discrete dynamics `x_D(k+1) = A_d x_D(k) + B_d u(k)`, `y_D = C x_D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteModel {
    /// `A_Dd = e^{A_D T}`.
    pub a_d: Matrix4<f64>,
    /// `B_Dd = ∫₀ᵀ e^{A_D s} ds B_D`.
    pub b_d: Matrix4x2<f64>,
    /// `C_D`, unchanged by the discretisation.
    pub c_d: Matrix2x4<f64>,
    /// `T` (s).
    pub sample_time_s: f64,
}

impl DiscreteModel {
    /// ZOH of the continuous model over `t` seconds.
    pub fn new(model: &ContinuousModel, t: f64) -> Result<Self> {
        let a = DMatrix::from_column_slice(4, 4, model.a.as_slice());
        let b = DMatrix::from_column_slice(4, 2, model.b.as_slice());
        let (a_d, b_d) = zoh(&a, &b, t)?;
        Ok(Self {
            a_d: Matrix4::from_column_slice(a_d.as_slice()),
            b_d: Matrix4x2::from_column_slice(b_d.as_slice()),
            c_d: model.c,
            sample_time_s: t,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pade_exponential_matches_nalgebras() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for (n, scale) in [(1, 0.1), (4, 1.0), (6, 30.0), (9, 200.0), (10, 0.001)] {
            let m = DMatrix::from_fn(n, n, |_, _| uniform() * scale);
            let (ours, theirs) = (expm(&m).unwrap(), m.exp());
            let err = (&ours - &theirs).abs().max() / theirs.abs().max();
            assert!(err < 1e-12, "n = {n}, scale {scale}: {err:e}");
        }
        // the motor model over one sample, as the controller builds it
        let c = crate::model::dynamics::dynamics_matrices(&crate::RobotParams::default()).unwrap();
        let m = DMatrix::from_column_slice(4, 4, c.a.as_slice()) * 0.1;
        let err = (expm(&m).unwrap() - m.exp()).abs().max();
        assert!(err < 1e-13, "{err:e}");
    }

    #[test]
    fn scalar_zoh_matches_closed_form() {
        let a = DMatrix::from_element(1, 1, -3.0);
        let b = DMatrix::from_element(1, 1, 2.0);
        let (ad, bd) = zoh(&a, &b, 0.2).unwrap();
        let e = (-0.6f64).exp();
        assert!((ad[0] - e).abs() < 1e-14);
        assert!((bd[0] - 2.0 * (1.0 - e) / 3.0).abs() < 1e-14);
    }

    #[test]
    fn bad_sample_time_and_shapes_are_errors() {
        let a = DMatrix::from_element(2, 2, -1.0);
        let b = DMatrix::from_element(2, 1, 1.0);
        assert!(zoh(&a, &b, 0.0).is_err());
        assert!(zoh(&a, &b, f64::NAN).is_err());
        assert!(zoh(&a, &DMatrix::from_element(3, 1, 1.0), 0.1).is_err());
        assert!(zoh(&DMatrix::from_element(2, 3, 1.0), &b, 0.1).is_err());
    }
}
