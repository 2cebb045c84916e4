//! A dense Kalman filter on given matrices (the time-varying model is handed in each step):
//! [`run_kalman_filter`], and the reference the estimator's structured filter
//! ([`super::augmented`]) is tested against. Its buffers are allocated once, but its dense
//! products allocate work space inside nalgebra (4 allocations per estimator step when the
//! estimator ran on it), so the estimator does not use it.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::linalg::Cholesky;
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// Mean `x` and covariance `P` of the state, with the work buffers of one step.
#[derive(Debug, Clone)]
pub struct KalmanFilter {
    /// State estimate.
    pub x: DVector<f64>,
    /// Its covariance.
    pub p: DMatrix<f64>,
    x_next: DVector<f64>,
    ft: DMatrix<f64>,
    fp: DMatrix<f64>,
    ht: DMatrix<f64>,
    pht: DMatrix<f64>,
    hp: DMatrix<f64>,
    s: DMatrix<f64>,
    kt: DMatrix<f64>,
}

impl KalmanFilter {
    /// A filter of `n` states and `m` measurements, at zero with zero covariance.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            x: DVector::zeros(n),
            p: DMatrix::zeros(n, n),
            x_next: DVector::zeros(n),
            ft: DMatrix::zeros(n, n),
            fp: DMatrix::zeros(n, n),
            ht: DMatrix::zeros(n, m),
            pht: DMatrix::zeros(n, m),
            hp: DMatrix::zeros(m, n),
            s: DMatrix::zeros(m, m),
            kt: DMatrix::zeros(m, n),
        }
    }

    /// Time update `x ← F x + w`, `P ← F P Fᵀ + Q`.
    pub fn predict(&mut self, f: &DMatrix<f64>, w: &DVector<f64>, q: &DMatrix<f64>) {
        self.x_next.copy_from(w);
        self.x_next.gemv(1.0, f, &self.x, 1.0);
        std::mem::swap(&mut self.x, &mut self.x_next);
        f.transpose_to(&mut self.ft);
        self.fp.gemm(1.0, f, &self.p, 0.0);
        self.p.copy_from(q);
        self.p.gemm(1.0, &self.fp, &self.ft, 1.0);
        symmetrize(&mut self.p);
    }

    /// Measurement update with the innovation `e = y − H x` (the caller forms it, so an
    /// angle can be wrapped): `K = P Hᵀ (H P Hᵀ + R)⁻¹`, `x ← x + K e`, `P ← P − K H P`.
    /// On an innovation covariance that is not positive definite, nothing changes.
    pub fn update(
        &mut self,
        h: &DMatrix<f64>,
        r: &DMatrix<f64>,
        innovation: &DVector<f64>,
    ) -> Result<()> {
        h.transpose_to(&mut self.ht);
        self.pht.gemm(1.0, &self.p, &self.ht, 0.0);
        self.pht.transpose_to(&mut self.hp);
        self.s.copy_from(r);
        self.s.gemm(1.0, h, &self.pht, 1.0);
        symmetrize(&mut self.s);
        let m = self.s.nrows();
        let s = std::mem::replace(&mut self.s, DMatrix::zeros(0, 0));
        let Some(chol) = Cholesky::new(s) else {
            self.s = DMatrix::zeros(m, m);
            return Err(Error::invalid(
                "Kalman filter",
                "H P Hᵀ + R",
                "innovation covariance is not positive definite",
            ));
        };
        // Kᵀ = S⁻¹ H P
        self.kt.copy_from(&self.hp);
        chol.solve_mut(&mut self.kt);
        self.s = chol.unpack();
        self.x.gemv_tr(1.0, &self.kt, innovation, 1.0);
        self.p.gemm_tr(-1.0, &self.kt, &self.hp, 1.0);
        symmetrize(&mut self.p);
        Ok(())
    }
}

fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for c in 0..n {
        for r in 0..c {
            let v = 0.5 * (m[(r, c)] + m[(c, r)]);
            m[(r, c)] = v;
            m[(c, r)] = v;
        }
    }
}

/// Checks one matrix argument's shape and finiteness.
fn check(name: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(Error::shape(
            name,
            format!("({rows}, {cols})"),
            format!("({}, {})", m.nrows(), m.ncols()),
        ));
    }
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(Error::invalid(name, v, "must be finite"));
    }
    Ok(())
}

/// Runs the filter over given data: for each step `k`, predict with `F(k)`, `w(k)` (skipped at
/// `k = 0`, where `x0`, `P0` is the prior), then update with `y(k)`. Returns the filtered
/// `(x(k), P(k))`. For checks against other implementations.
#[allow(clippy::too_many_arguments)]
pub fn run_kalman_filter(
    f: &[DMatrix<f64>],
    w: &[DVector<f64>],
    q: &DMatrix<f64>,
    h: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x0: &DVector<f64>,
    p0: &DMatrix<f64>,
    y: &[DVector<f64>],
) -> Result<Vec<(DVector<f64>, DMatrix<f64>)>> {
    let n = x0.len();
    let m = h.nrows();
    if n == 0 || m == 0 || n > 1000 || m > 1000 {
        return Err(Error::shape(
            "x0/H",
            "1..=1000 states and measurements",
            format!("{n} states, {m} measurements"),
        ));
    }
    check("Q", q, n, n)?;
    check("H", h, m, n)?;
    check("R", r, m, m)?;
    check("P0", p0, n, n)?;
    check("x0", &DMatrix::from_column_slice(n, 1, x0.as_slice()), n, 1)?;
    if f.len() != y.len() || w.len() != y.len() {
        return Err(Error::shape(
            "F/w/y",
            format!("as many steps as y ({})", y.len()),
            format!("F: {}, w: {}", f.len(), w.len()),
        ));
    }
    let mut kf = KalmanFilter::new(n, m);
    kf.x.copy_from(x0);
    kf.p.copy_from(p0);
    let mut e = DVector::zeros(m);
    let mut out = Vec::with_capacity(y.len());
    for k in 0..y.len() {
        check(&format!("F[{k}]"), &f[k], n, n)?;
        check(
            &format!("w[{k}]"),
            &DMatrix::from_column_slice(w[k].len(), 1, w[k].as_slice()),
            n,
            1,
        )?;
        check(
            &format!("y[{k}]"),
            &DMatrix::from_column_slice(y[k].len(), 1, y[k].as_slice()),
            m,
            1,
        )?;
        if k > 0 {
            kf.predict(&f[k], &w[k], q);
        }
        e.copy_from(&y[k]);
        e.gemv(-1.0, h, &kf.x, 1.0);
        kf.update(h, r, &e)?;
        out.push((kf.x.clone(), kf.p.clone()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scalar_random_walk_matches_the_closed_form() {
        // x⁺ = x, y = x + v: P⁺ = P + q, K = P⁺/(P⁺ + r), by hand
        let (q, r) = (0.01, 0.25);
        let (mut x, mut p) = (0.0, 1.0);
        let ys = [1.0, 0.5, -0.2, 0.8];
        let one = DMatrix::from_element(1, 1, 1.0);
        let run = run_kalman_filter(
            &vec![one.clone(); 4],
            &vec![DVector::zeros(1); 4],
            &DMatrix::from_element(1, 1, q),
            &one,
            &DMatrix::from_element(1, 1, r),
            &DVector::zeros(1),
            &DMatrix::from_element(1, 1, 1.0),
            &ys.iter()
                .map(|&v| DVector::from_element(1, v))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        for (k, &yk) in ys.iter().enumerate() {
            if k > 0 {
                p += q;
            }
            let g = p / (p + r);
            x += g * (yk - x);
            p *= 1.0 - g;
            assert!((run[k].0[0] - x).abs() < 1e-14 && (run[k].1[(0, 0)] - p).abs() < 1e-14);
        }
    }

    #[test]
    fn a_singular_innovation_covariance_is_an_error_and_changes_nothing() {
        let mut kf = KalmanFilter::new(2, 1);
        kf.x[0] = 3.0;
        let before = kf.clone();
        let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let r = DMatrix::zeros(1, 1);
        let err = kf.update(&h, &r, &DVector::from_element(1, 1.0));
        assert!(err.unwrap_err().to_string().contains("positive definite"));
        assert_eq!(kf.x, before.x);
        assert_eq!(kf.p, before.p);
    }
}
