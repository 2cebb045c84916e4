//! Zero-order-hold discretisation through the matrix exponential (docs/model.md §1: forward Euler is
//! unstable at T = 0.1 s with electrical poles near −500 and −700 1/s).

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
    let e = aug.exp();
    if e.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("A·T", t, "matrix exponential overflowed"));
    }
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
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
