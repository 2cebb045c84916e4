//! Random QP families for the active-set tests, the Clarabel reference solve and the KKT
//! residuals computed from the problem data alone.
#![allow(dead_code)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

pub use crate::common::Rng;

/// `min ½ zᵀPz + qᵀz, lower ≤ A z ≤ upper`; `p` column-major, `a` row-major.
#[derive(Debug, Clone)]
pub struct Qp {
    pub n: usize,
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub a: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl Qp {
    pub fn m(&self) -> usize {
        self.lower.len()
    }
    pub fn row(&self, i: usize) -> &[f64] {
        &self.a[i * self.n..(i + 1) * self.n]
    }
    pub fn row_dot(&self, i: usize, z: &[f64]) -> f64 {
        self.row(i).iter().zip(z).map(|(a, b)| a * b).sum()
    }
    /// The largest violation of a row with a nonzero entry, each side over `‖a_i‖ + |bound|`:
    /// the measure the solver's tolerance bounds when it reports an optimum.
    pub fn scaled_violation(&self, z: &[f64]) -> f64 {
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.m() {
            let norm = self.row(i).iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm == 0.0 {
                continue;
            }
            let s = self.row_dot(i, z);
            let (lo, up) = (self.lower[i], self.upper[i]);
            if lo.is_finite() {
                worst = worst.max((lo - s) / (norm + lo.abs()));
            }
            if up.is_finite() {
                worst = worst.max((s - up) / (norm + up.abs()));
            }
        }
        worst
    }
    pub fn objective(&self, z: &[f64]) -> f64 {
        let n = self.n;
        let mut f = 0.0;
        for c in 0..n {
            for r in 0..n {
                f += 0.5 * z[r] * self.p[r + c * n] * z[c];
            }
            f += self.q[c] * z[c];
        }
        f
    }
    pub fn push_row(&mut self, row: &[f64], lower: f64, upper: f64) {
        self.a.extend_from_slice(row);
        self.lower.push(lower);
        self.upper.push(upper);
    }
}

/// Random symmetric positive definite `n × n`, with its diagonal spread over `spread`
/// decades by a diagonal similarity.
pub fn random_hessian(rng: &mut Rng, n: usize, spread: f64) -> Vec<f64> {
    let b: Vec<f64> = (0..n * n).map(|_| rng.range(-1.0, 1.0)).collect();
    let d: Vec<f64> = (0..n)
        .map(|_| 10f64.powf(rng.range(-0.5, 0.5) * spread))
        .collect();
    let shift = rng.range(0.05, 2.0);
    let mut p = vec![0.0; n * n];
    for c in 0..n {
        for r in 0..n {
            let mut s: f64 = (0..n).map(|k| b[r + k * n] * b[c + k * n]).sum::<f64>() / n as f64;
            if r == c {
                s += shift;
            }
            p[r + c * n] = d[r] * s * d[c];
        }
    }
    p
}

/// A row of one of the kinds the controller produces.
fn random_row(rng: &mut Rng, n: usize) -> Vec<f64> {
    let mut row = vec![0.0; n];
    match rng.below(3) {
        0 => row.iter_mut().for_each(|v| *v = rng.range(-1.0, 1.0)),
        1 => {
            for v in row.iter_mut() {
                if rng.chance(0.25) {
                    *v = rng.range(-2.0, 2.0);
                }
            }
            row[rng.below(n)] = rng.range(0.5, 2.0);
        }
        _ => {
            row[rng.below(n)] = if rng.chance(0.5) {
                1.0
            } else {
                -rng.range(0.5, 3.0)
            }
        }
    }
    row
}

/// A feasible QP: every bound is set around a random point `z0`, in one of the shapes
/// two-sided, one-sided, equality (zero width) or free, with duplicated and scaled rows.
pub fn random_feasible(rng: &mut Rng, n: usize, m: usize) -> Qp {
    let p = random_hessian(rng, n, 2.0);
    let q_scale = 10f64.powf(rng.range(-1.0, 2.0));
    let q = (0..n).map(|_| rng.range(-1.0, 1.0) * q_scale).collect();
    let z0: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut qp = Qp {
        n,
        p,
        q,
        a: Vec::new(),
        lower: Vec::new(),
        upper: Vec::new(),
    };
    let mut equalities = 0;
    while qp.m() < m {
        if qp.m() > 0 && rng.chance(0.08) {
            // Duplicate an earlier row, exactly or scaled, with its own or the same bounds.
            let i = rng.below(qp.m());
            let c = if rng.chance(0.5) {
                1.0
            } else {
                rng.range(0.5, 3.0)
            };
            let row: Vec<f64> = qp.row(i).iter().map(|v| v * c).collect();
            let (lo, up) = (qp.lower[i] * c, qp.upper[i] * c);
            if rng.chance(0.5) {
                qp.push_row(&row, lo, up);
            } else {
                let v: f64 = row.iter().zip(&z0).map(|(a, b)| a * b).sum();
                qp.push_row(&row, v - rng.range(0.0, 1.0), up.max(v));
            }
            continue;
        }
        let row = random_row(rng, n);
        let v: f64 = row.iter().zip(&z0).map(|(a, b)| a * b).sum();
        let (lo, up) = match rng.below(10) {
            0..=2 => (v - rng.range(0.0, 1.0), v + rng.range(0.0, 1.0)),
            3 | 4 => (v - rng.range(0.0, 1.0), f64::INFINITY),
            5 | 6 => (f64::NEG_INFINITY, v + rng.range(0.0, 1.0)),
            7 if equalities < n / 2 => {
                equalities += 1;
                (v, v)
            }
            8 => (f64::NEG_INFINITY, f64::INFINITY),
            _ => (v - rng.range(0.0, 0.1), v + rng.range(0.0, 0.1)),
        };
        qp.push_row(&row, lo, up);
    }
    qp
}

/// A condensed-MPC-shaped QP: `2N` inputs with rate and magnitude bounds, dense
/// lower-triangular "state" rows that are soft (each side with its own slack, quadratic
/// weight 1e-6 and linear weight ~1e4), slack bounds `s ≥ 0`, and Hessian entries ~1e3.
pub fn random_slack_mpc(rng: &mut Rng, horizon: usize, slacks: usize) -> Qp {
    let nu = 2 * horizon;
    let n = nu + slacks;
    let pu = random_hessian(rng, nu, 1.0);
    let weight = 10f64.powf(rng.range(1.0, 3.0));
    let mut p = vec![0.0; n * n];
    for c in 0..nu {
        for r in 0..nu {
            p[r + c * n] = weight * pu[r + c * nu];
        }
    }
    for s in nu..n {
        p[s + s * n] = 2e-6;
    }
    let mut q: Vec<f64> = (0..nu)
        .map(|_| rng.range(-1.0, 1.0) * weight * 3.0)
        .collect();
    q.extend((0..slacks).map(|_| 1e4 * rng.range(0.5, 2.0)));
    let mut qp = Qp {
        n,
        p,
        q,
        a: Vec::new(),
        lower: Vec::new(),
        upper: Vec::new(),
    };
    let u_max = rng.range(0.2, 2.0);
    let du_max = rng.range(0.05, 1.0);
    for k in 0..nu {
        let mut row = vec![0.0; n];
        row[k] = 1.0;
        qp.push_row(&row, -u_max, u_max);
        if k >= 2 {
            row[k - 2] = -1.0;
            qp.push_row(&row, -du_max, du_max);
        }
    }
    for _ in 0..horizon.max(1) * 2 {
        let last = rng.below(nu) + 1;
        let mut row = vec![0.0; n];
        for v in row.iter_mut().take(last) {
            *v = rng.range(-1.0, 1.0);
        }
        // Soft: a u − s ≤ hi and a u + s ≥ lo, bounds tight enough to bind or conflict.
        let centre = rng.range(-0.5, 0.5);
        let half = rng.range(0.0, 0.5);
        let s_hi = nu + rng.below(slacks);
        let s_lo = nu + rng.below(slacks);
        let mut hi_row = row.clone();
        hi_row[s_hi] = -1.0;
        qp.push_row(&hi_row, f64::NEG_INFINITY, centre + half);
        let mut lo_row = row;
        lo_row[s_lo] = 1.0;
        qp.push_row(&lo_row, centre - half, f64::INFINITY);
    }
    for s in nu..n {
        let mut row = vec![0.0; n];
        row[s] = 1.0;
        qp.push_row(&row, 0.0, f64::INFINITY);
    }
    qp
}

/// Makes a feasible problem infeasible in one of four ways; returns the way.
pub fn make_infeasible(rng: &mut Rng, qp: &mut Qp) -> &'static str {
    let n = qp.n;
    let pick_finite = |rng: &mut Rng, qp: &Qp| -> Option<usize> {
        let finite: Vec<usize> = (0..qp.m())
            .filter(|&i| qp.lower[i].is_finite() || qp.upper[i].is_finite())
            .collect();
        (!finite.is_empty()).then(|| finite[rng.below(finite.len())])
    };
    match (rng.below(4), pick_finite(rng, qp)) {
        (0, Some(i)) => {
            let mid = if qp.lower[i].is_finite() {
                qp.lower[i]
            } else {
                qp.upper[i]
            };
            qp.lower[i] = mid + rng.range(1e-3, 1.0);
            qp.upper[i] = mid;
            "crossed bounds"
        }
        (1, Some(i)) => {
            // A scaled copy whose interval misses the row's own.
            let c = rng.range(0.5, 3.0);
            let row: Vec<f64> = qp.row(i).iter().map(|v| v * c).collect();
            if qp.upper[i].is_finite() {
                let lo = c * qp.upper[i] + rng.range(1e-3, 1.0);
                qp.push_row(&row, lo, f64::INFINITY);
            } else {
                let up = c * qp.lower[i] - rng.range(1e-3, 1.0);
                qp.push_row(&row, f64::NEG_INFINITY, up);
            }
            "contradictory copy"
        }
        (2, _) => {
            // An equality and a shifted copy of it.
            let row: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            let b = rng.range(-1.0, 1.0);
            qp.push_row(&row, b, b);
            let shift = rng.range(1e-3, 1.0);
            qp.push_row(&row, b + shift, b + shift);
            "inconsistent equalities"
        }
        _ => {
            // Two variables each ≥ 1 (with a third row scaled) but their sum ≤ 1.
            let (j, k) = (rng.below(n), rng.below(n));
            let k = if k == j { (j + 1) % n } else { k };
            let mut row = vec![0.0; n];
            row[j] = 1.0;
            qp.push_row(&row, 1.0, f64::INFINITY);
            row[j] = 0.0;
            row[k] = 2.0;
            qp.push_row(&row, 2.0, f64::INFINITY);
            row[j] = 1.0;
            row[k] = 1.0;
            qp.push_row(&row, f64::NEG_INFINITY, 2.0 - rng.range(1e-2, 1.0));
            "combination of bounds"
        }
    }
}

/// Clarabel's answer with tight tolerances: status, objective, solution.
pub fn clarabel(qp: &Qp) -> (SolverStatus, f64, Vec<f64>) {
    let n = qp.n;
    let mut p_upper = vec![0.0; n * n];
    for c in 0..n {
        for r in 0..=c {
            p_upper[r + c * n] = 0.5 * (qp.p[r + c * n] + qp.p[c + r * n]);
        }
    }
    let p = dense_to_csc(n, n, |r, c| p_upper[r + c * n]);
    // Equalities as the zero cone first, then a z ≤ u and −a z ≤ −l.
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut zero = 0;
    for i in 0..qp.m() {
        if qp.lower[i] == qp.upper[i] {
            rows.push((qp.row(i).to_vec(), qp.upper[i]));
            zero += 1;
        }
    }
    for i in 0..qp.m() {
        if qp.lower[i] == qp.upper[i] {
            continue;
        }
        if qp.upper[i].is_finite() {
            rows.push((qp.row(i).to_vec(), qp.upper[i]));
        }
        if qp.lower[i].is_finite() {
            rows.push((qp.row(i).iter().map(|v| -v).collect(), -qp.lower[i]));
        }
    }
    let mc = rows.len();
    let a = dense_to_csc(mc, n, |r, c| rows[r].0[c]);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let mut cones = Vec::new();
    if zero > 0 {
        cones.push(SupportedConeT::ZeroConeT(zero));
    }
    if mc > zero {
        cones.push(SupportedConeT::NonnegativeConeT(mc - zero));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(400)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_ktratio(1e-10)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &qp.q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    let s = &solver.solution;
    (s.status, s.obj_val, s.x.clone())
}

fn dense_to_csc(m: usize, n: usize, at: impl Fn(usize, usize) -> f64) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..n {
        for r in 0..m {
            let v = at(r, c);
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Relative KKT residuals of `(z, y)` with `P z + q + Aᵀ y = 0`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kkt {
    pub stationarity: f64,
    pub primal: f64,
    pub complementarity: f64,
    pub dual_sign: f64,
}

impl Kkt {
    pub fn max(&self) -> f64 {
        self.stationarity
            .max(self.primal)
            .max(self.complementarity)
            .max(self.dual_sign)
    }
}

pub fn kkt(qp: &Qp, z: &[f64], y: &[f64]) -> Kkt {
    let n = qp.n;
    let inf_norm = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let mut pz = vec![0.0; n];
    for c in 0..n {
        for r in 0..n {
            pz[r] += qp.p[r + c * n] * z[c];
        }
    }
    let mut aty = vec![0.0; n];
    for i in 0..qp.m() {
        for (c, v) in qp.row(i).iter().enumerate() {
            aty[c] += v * y[i];
        }
    }
    let res: Vec<f64> = (0..n).map(|c| pz[c] + qp.q[c] + aty[c]).collect();
    let scale = 1f64
        .max(inf_norm(&pz))
        .max(inf_norm(&qp.q))
        .max(inf_norm(&aty));
    let mut k = Kkt {
        stationarity: inf_norm(&res) / scale,
        ..Default::default()
    };
    let y_scale = 1f64.max(inf_norm(y));
    for i in 0..qp.m() {
        let s = qp.row_dot(i, z);
        let size = 1f64.max(s.abs());
        let (lo, up) = (qp.lower[i], qp.upper[i]);
        k.primal = k.primal.max((lo - s) / size).max((s - up) / size);
        let yi = y[i];
        if yi > 0.0 {
            if up.is_finite() {
                let gap = (up - s).abs() / size;
                k.complementarity = k.complementarity.max(gap * yi / 1f64.max(yi));
            } else {
                k.dual_sign = k.dual_sign.max(yi / y_scale);
            }
        } else if yi < 0.0 {
            if lo.is_finite() {
                let gap = (s - lo).abs() / size;
                k.complementarity = k.complementarity.max(gap * -yi / 1f64.max(-yi));
            } else {
                k.dual_sign = k.dual_sign.max(-yi / y_scale);
            }
        }
    }
    k
}
