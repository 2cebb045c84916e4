#![allow(clippy::expect_used)] // a bench whose set-up fails has nothing to measure
//! The active-set QP solver on condensed-MPC-shaped QPs, N ∈ {5, 20, 50}: a 4-state,
//! 2-input stable system tracking a reference it cannot follow within its limits, with input
//! and input-rate bounds and two soft state limits (one slack each, weight 1e-6 quadratic and
//! 1e4 linear). `n = 2N + 2`, `m = 8N + 2`.
//!
//! A closed loop of 64 steps is recorded once; each iteration solves the next step's QP,
//! cold or warm from the previous step's active set shifted one stage, with the constant
//! Hessian factored and the rows' pattern set once: each solve sets the step's gradient,
//! row values and bounds, and warm start, as the controller does. `factor/N` times that
//! factorisation.
//! Before the groups run, the per-step minimum over 50 solves is printed for each N.
//!
//! `cargo bench -p ddmpc-bench --bench active_set`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ddmpc::internals::{ActiveRow, ActiveSetQp, ActiveSetSettings};

#[path = "../crates/ddmpc/tests/common/whole_problem.rs"]
mod whole_problem;
use whole_problem::{nonzeros, WholeProblem};

const HORIZONS: [usize; 3] = [5, 20, 50];
const STEPS: usize = 64;
const NX: usize = 4;
const NU: usize = 2;
/// Rows per stage: 2 input bounds, 2 rate bounds, 2 soft limits × 2 sides.
const ROWS_PER_STAGE: usize = 8;

/// A stable, lightly coupled system (two motor currents driving a velocity and a rate).
fn system() -> ([[f64; NX]; NX], [[f64; NU]; NX]) {
    let a = [
        [0.6, 0.0, -0.2, -0.1],
        [0.0, 0.6, -0.2, 0.1],
        [0.15, 0.15, 0.97, 0.0],
        [0.1, -0.1, 0.0, 0.95],
    ];
    let b = [[0.8, 0.0], [0.0, 0.8], [0.0, 0.0], [0.0, 0.0]];
    (a, b)
}

/// One step's data: `q`, lower and upper bounds, and the previous step's active set shifted
/// one stage.
type Step = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<ActiveRow>);

/// The closed loop's QPs: the fixed Hessian and rows (the nonzeros of each row), and the
/// steps.
struct Loop {
    n: usize,
    m: usize,
    p: Vec<f64>,
    row_start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    steps: Vec<Step>,
}

impl Loop {
    /// A solver of the loop's size with its Hessian and row pattern set.
    fn solver(&self) -> ActiveSetQp {
        let mut solver =
            ActiveSetQp::new(self.n, self.m, ActiveSetSettings::default()).expect("sizes");
        solver.set_hessian(&self.p).expect("positive definite");
        solver
            .set_row_pattern(&self.row_start, &self.cols)
            .expect("pattern");
        solver
    }
}

fn record(horizon: usize) -> Loop {
    let (sa, sb) = system();
    let nu = NU * horizon;
    let n = nu + 2;
    let m = ROWS_PER_STAGE * horizon + 2;
    // Prediction x(j+1) = Φ_j x0 + Σ_{i≤j} Γ_{j,i} u(i): free response and step responses.
    let mul = |m: &[[f64; NX]; NX], v: &[f64; NX]| -> [f64; NX] {
        let mut r = [0.0; NX];
        for i in 0..NX {
            for k in 0..NX {
                r[i] += m[i][k] * v[k];
            }
        }
        r
    };
    // impulse[d][c] = A^d B e_c.
    let mut impulse = vec![[[0.0; NX]; NU]; horizon];
    for c in 0..NU {
        let mut v = [0.0; NX];
        for i in 0..NX {
            v[i] = sb[i][c];
        }
        for d in 0..horizon {
            impulse[d][c] = v;
            v = mul(&sa, &v);
        }
    }
    // gamma[(j, state)] row over the inputs.
    let gamma_row = |j: usize, s: usize| -> Vec<f64> {
        let mut row = vec![0.0; n];
        for i in 0..=j {
            for c in 0..NU {
                row[NU * i + c] = impulse[j - i][c][s];
            }
        }
        row
    };
    // Cost Σ ‖x(j+1) − r‖² + 0.05 ‖u‖² + slacks.
    let mut p = vec![0.0; n * n];
    for j in 0..horizon {
        for s in 0..NX {
            let g = gamma_row(j, s);
            for c in 0..nu {
                for r in 0..nu {
                    p[r + c * n] += 2.0 * g[r] * g[c];
                }
            }
        }
    }
    for k in 0..nu {
        p[k + k * n] += 0.1;
    }
    for s in nu..n {
        p[s + s * n] = 2e-6;
    }
    // Rows, stage by stage.
    let mut a = vec![0.0; m * n];
    let mut row = 0;
    for j in 0..horizon {
        for c in 0..NU {
            a[row * n + NU * j + c] = 1.0;
            row += 1;
        }
        for c in 0..NU {
            a[row * n + NU * j + c] = 1.0;
            if j > 0 {
                a[row * n + NU * (j - 1) + c] = -1.0;
            }
            row += 1;
        }
        for s in 0..2 {
            let g = gamma_row(j, s);
            for side in [-1.0, 1.0] {
                a[row * n..(row + 1) * n].copy_from_slice(&g);
                a[row * n + nu + s] = side;
                row += 1;
            }
        }
    }
    for s in 0..2 {
        a[row * n + nu + s] = 1.0;
        row += 1;
    }
    let (u_max, du_max, i_max) = (1.0, 0.25, 0.5);
    let (row_start, cols, vals) = nonzeros(&a, n);
    let lp = Loop {
        n,
        m,
        p,
        row_start,
        cols,
        vals,
        steps: Vec::new(),
    };
    let mut solver = lp.solver();
    let mut x = [0.0; NX];
    let mut u_prev = [0.0; NU];
    let mut previous: Vec<ActiveRow> = Vec::new();
    let mut steps = Vec::new();
    let (mut active_total, mut iter_total) = (0, 0);
    for k in 0..STEPS {
        let mut free = vec![[0.0; NX]; horizon];
        let mut v = x;
        for f in free.iter_mut() {
            v = mul(&sa, &v);
            *f = v;
        }
        let reference = |j: usize| -> [f64; NX] {
            let t = 0.15 * (k + j) as f64;
            [0.0, 0.0, 1.5 * t.sin(), 0.8 * (0.7 * t).cos()]
        };
        let mut q = vec![0.0; n];
        for j in 0..horizon {
            let r = reference(j + 1);
            for s in 0..NX {
                let g = gamma_row(j, s);
                let e = free[j][s] - r[s];
                for c in 0..nu {
                    q[c] += 2.0 * g[c] * e;
                }
            }
        }
        q[nu] = 1e4;
        q[nu + 1] = 1e4;
        let mut lower = vec![0.0; m];
        let mut upper = vec![0.0; m];
        let mut row = 0;
        for j in 0..horizon {
            for _ in 0..NU {
                (lower[row], upper[row]) = (-u_max, u_max);
                row += 1;
            }
            for c in 0..NU {
                let offset = if j == 0 { u_prev[c] } else { 0.0 };
                (lower[row], upper[row]) = (offset - du_max, offset + du_max);
                row += 1;
            }
            for s in 0..2 {
                // x_s − slack ≤ i_max, x_s + slack ≥ −i_max.
                (lower[row], upper[row]) = (f64::NEG_INFINITY, i_max - free[j][s]);
                row += 1;
                (lower[row], upper[row]) = (-i_max - free[j][s], f64::INFINITY);
                row += 1;
            }
        }
        for _ in 0..2 {
            (lower[row], upper[row]) = (0.0, f64::INFINITY);
            row += 1;
        }
        // The previous step's set, one stage earlier; stage 0 falls off, slack bounds stay.
        let shifted: Vec<ActiveRow> = previous
            .iter()
            .filter_map(|r| {
                if r.row >= ROWS_PER_STAGE * horizon {
                    Some(*r)
                } else {
                    r.row
                        .checked_sub(ROWS_PER_STAGE)
                        .map(|row| ActiveRow { row, ..*r })
                }
            })
            .collect();
        let out = solver.solve_pattern(&q, |t| lp.vals[t], &lower, &upper, None);
        assert!(out.is_solved(), "step {k}: {out:?}");
        active_total += solver.active_set().len();
        iter_total += out.iterations;
        previous = solver.active_set().to_vec();
        let z = solver.solution();
        let u0 = [z[0], z[1]];
        let mut nx = mul(&sa, &x);
        for i in 0..NX {
            nx[i] += sb[i][0] * u0[0] + sb[i][1] * u0[1];
        }
        x = nx;
        u_prev = u0;
        steps.push((q, lower, upper, shifted));
    }
    eprintln!(
        "N = {horizon}: n = {n}, m = {m}, mean active rows {:.1}, mean cold iterations {:.1}",
        active_total as f64 / STEPS as f64,
        iter_total as f64 / STEPS as f64
    );
    Loop { steps, ..lp }
}

/// Prints, for cold and warm solves, the mean over the loop's steps of each step's fastest of
/// `reps` solves, and the slowest such step: on a shared machine the minimum is the figure
/// least disturbed by other processes (criterion's means are not).
fn print_minimum_times(horizon: usize, lp: &Loop, reps: usize) {
    let mut solver = lp.solver();
    for warm in [false, true] {
        let mut best = [f64::INFINITY; STEPS];
        for _ in 0..reps {
            for (k, (q, lo, up, shifted)) in lp.steps.iter().enumerate() {
                let start = std::time::Instant::now();
                let out = solver.solve_pattern(
                    black_box(q),
                    |t| lp.vals[t],
                    lo,
                    up,
                    warm.then_some(&shifted[..]),
                );
                best[k] = best[k].min(start.elapsed().as_secs_f64() * 1e6);
                black_box(out);
            }
        }
        let mean = best.iter().sum::<f64>() / STEPS as f64;
        let worst = best.iter().fold(0.0_f64, |a, &b| a.max(b));
        let how = if warm { "warm" } else { "cold" };
        eprintln!("N = {horizon} {how}: per-step minimum of {reps} solves: mean {mean:.1} µs, worst step {worst:.1} µs");
    }
}

fn solves(c: &mut Criterion) {
    let loops: Vec<(usize, Loop)> = HORIZONS.iter().map(|&h| (h, record(h))).collect();
    for (horizon, lp) in &loops {
        print_minimum_times(*horizon, lp, 50);
    }
    for (warm, name) in [(false, "active_set_cold"), (true, "active_set_warm")] {
        let mut group = c.benchmark_group(name);
        for (horizon, lp) in &loops {
            let mut solver = lp.solver();
            let mut k = 0;
            let mut warm_iterations = 0;
            group.bench_function(BenchmarkId::from_parameter(horizon), |b| {
                b.iter(|| {
                    let (q, lo, up, shifted) = &lp.steps[k % STEPS];
                    k += 1;
                    let ws = warm.then_some(&shifted[..]);
                    let vals = black_box(&lp.vals);
                    let out = solver.solve_pattern(
                        black_box(q),
                        |t| vals[t],
                        black_box(lo),
                        black_box(up),
                        ws,
                    );
                    warm_iterations += out.iterations;
                    black_box(out)
                })
            });
            if k > 0 {
                eprintln!(
                    "{name}/{horizon}: mean iterations {:.1}",
                    warm_iterations as f64 / k as f64
                );
            }
        }
        group.finish();
    }
    let mut group = c.benchmark_group("factor");
    for (horizon, lp) in &loops {
        let mut solver = ActiveSetQp::new(lp.n, lp.m, ActiveSetSettings::default()).expect("sizes");
        group.bench_function(BenchmarkId::from_parameter(horizon), |b| {
            b.iter(|| solver.set_hessian(black_box(&lp.p)))
        });
    }
    group.finish();
}

criterion_group!(benches, solves);
criterion_main!(benches);
