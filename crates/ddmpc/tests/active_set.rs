#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The active-set QP solver against Clarabel on random QPs (objective, solution, its own KKT
//! residuals), infeasible problems, warm starts of every quality, arbitrary inputs, and its
//! heap allocations per solve.

mod common;
#[path = "common/counting.rs"]
mod counting;
#[path = "active_set/problems.rs"]
mod problems;
#[path = "common/whole_problem.rs"]
mod whole_problem;

use std::sync::Arc;

use counting::allocs;
use ddmpc::{Deadline, MonotonicClock};

use clarabel::solver::SolverStatus;
use ddmpc::internals::{
    ActiveRow, ActiveSetOutcome, ActiveSetQp, ActiveSetSettings, ActiveSetStatus, Side,
};
use problems::{clarabel, kkt, make_infeasible, random_feasible, random_slack_mpc, Qp, Rng};
use proptest::prelude::*;
use whole_problem::{nonzeros, SparseRows, WholeProblem};

fn solver_for(qp: &Qp) -> ActiveSetQp {
    ActiveSetQp::new(qp.n, qp.m() + 2, ActiveSetSettings::default()).unwrap()
}

fn solve(s: &mut ActiveSetQp, qp: &Qp, warm: Option<&[ActiveRow]>) -> ActiveSetOutcome {
    s.solve_whole(&qp.p, &qp.q, &qp.a, &qp.lower, &qp.upper, warm)
}

/// Largest errors seen over a suite, printed with `--nocapture`.
#[derive(Debug, Default)]
struct Worst {
    problems: usize,
    compared: usize,
    solves: usize,
    objective_rel: f64,
    solution_rel: f64,
    kkt: f64,
    cold_iterations: usize,
    warm_right_iterations: usize,
    scaled_violation: f64,
}

/// Accuracy thresholds of the suites.
const OBJECTIVE_REL: f64 = 1e-9;
const KKT_MAX: f64 = 1e-8;
const SOLUTION_REL: f64 = 1e-6;

/// Solves `qp` cold, warm from its own optimal set, from that set shifted by one row, and from
/// a random list; each must pass the KKT check and, when `compare`, agree with Clarabel.
fn check_against_clarabel(qp: &Qp, rng: &mut Rng, worst: &mut Worst, what: &str, compare: bool) {
    // Clarabel is generic, so the test crate's debug build compiles it unoptimised (~10 ms a
    // solve): a fifth of the problems is compared, all are checked by their KKT residuals.
    let (status, ref_obj, ref_z) = if compare {
        worst.compared += 1;
        clarabel(qp)
    } else {
        (SolverStatus::Unsolved, f64::NAN, Vec::new())
    };
    if compare && status != SolverStatus::Solved {
        // No reference to compare to (Clarabel short of its tight tolerances): the solver
        // must still solve this feasible problem with small KKT residuals.
        assert!(
            matches!(
                status,
                SolverStatus::AlmostSolved | SolverStatus::InsufficientProgress
            ),
            "{what}: Clarabel {status:?} on a feasible problem"
        );
    }
    worst.problems += 1;
    let mut s = solver_for(qp);
    let cold = solve(&mut s, qp, None);
    let right: Vec<ActiveRow> = s.active_set().to_vec();
    let shifted: Vec<ActiveRow> = right
        .iter()
        .map(|r| ActiveRow {
            row: r.row + 1,
            side: r.side,
        })
        .collect();
    let random: Vec<ActiveRow> = (0..rng.below(qp.n + 6))
        .map(|_| ActiveRow {
            row: rng.below(qp.m() + 3),
            side: if rng.chance(0.5) {
                Side::Lower
            } else {
                Side::Upper
            },
        })
        .collect();
    worst.cold_iterations = worst.cold_iterations.max(cold.iterations);
    for (label, warm) in [
        ("cold", None),
        ("warm right", Some(&right[..])),
        ("warm shifted", Some(&shifted[..])),
        ("warm random", Some(&random[..])),
    ] {
        let out = solve(&mut s, qp, warm);
        worst.solves += 1;
        assert_eq!(
            out.status,
            ActiveSetStatus::Solved,
            "{what}, {label}: {out:?}"
        );
        let z = s.solution();
        // The optimum is certified to the solver's own tolerance, not only to the KKT check's:
        // beside rounding (the rows' products in the unscaled `z`), no row is violated by more
        // than `primal_tolerance` relative to `‖a_i‖ + |bound|`.
        let z_max = z.iter().fold(1f64, |m, v| m.max(v.abs()));
        let violation = qp.scaled_violation(z);
        worst.scaled_violation = worst.scaled_violation.max(violation);
        assert!(
            violation <= ActiveSetSettings::default().primal_tolerance + 1e-14 * z_max,
            "{what}, {label}: a row violated by {violation:e} (relative)"
        );
        let k = kkt(qp, z, s.multipliers());
        worst.kkt = worst.kkt.max(k.max());
        assert!(k.max() <= KKT_MAX, "{what}, {label}: KKT {k:?}");
        // The reported objective is the objective of the reported point.
        let f = qp.objective(z);
        assert!(
            (out.objective - f).abs() <= 1e-12 * f.abs().max(1.0),
            "{what}, {label}"
        );
        if label == "warm right" {
            worst.warm_right_iterations = worst.warm_right_iterations.max(out.iterations);
        }
        if status == SolverStatus::Solved {
            let obj_rel = (out.objective - ref_obj).abs() / ref_obj.abs().max(1.0);
            worst.objective_rel = worst.objective_rel.max(obj_rel);
            assert!(
                obj_rel <= OBJECTIVE_REL,
                "{what}, {label}: objective {} vs Clarabel {ref_obj}",
                out.objective
            );
            let z_scale = ref_z.iter().fold(1f64, |m, v| m.max(v.abs()));
            let z_rel = z
                .iter()
                .zip(&ref_z)
                .fold(0f64, |m, (a, b)| m.max((a - b).abs()))
                / z_scale;
            worst.solution_rel = worst.solution_rel.max(z_rel);
            assert!(
                z_rel <= SOLUTION_REL,
                "{what}, {label}: solution off by {z_rel}"
            );
        }
    }
}

#[test]
fn random_qps_are_optimal_and_agree_with_clarabel() {
    let mut rng = Rng(0x5eed_0001);
    let mut worst = Worst::default();
    for trial in 0..4500 {
        let n = 1 + rng.below(24);
        let m = rng.below(3 * n + 4);
        let qp = random_feasible(&mut rng, n, m);
        let what = format!("trial {trial} (n {n}, m {m})");
        check_against_clarabel(&qp, &mut rng, &mut worst, &what, trial % 5 == 0);
    }
    println!("random QPs: {worst:?}");
}

#[test]
fn ill_conditioned_slack_qps_are_optimal_and_agree_with_clarabel() {
    let mut rng = Rng(0x5eed_0002);
    let mut worst = Worst::default();
    for trial in 0..3500 {
        let horizon = 1 + rng.below(10);
        let slacks = 1 + rng.below(4);
        let qp = random_slack_mpc(&mut rng, horizon, slacks);
        let what = format!("slack trial {trial} (N {horizon})");
        check_against_clarabel(&qp, &mut rng, &mut worst, &what, trial % 5 == 0);
    }
    println!("slack QPs: {worst:?}");
}

/// Problems of the largest size the solver is meant for (n = 150, m = 1500).
#[test]
fn large_problems_agree_with_clarabel() {
    let mut rng = Rng(0x5eed_0003);
    let mut worst = Worst::default();
    let qp = random_feasible(&mut rng, 150, 1500);
    check_against_clarabel(&qp, &mut rng, &mut worst, "large", true);
    let qp = random_slack_mpc(&mut rng, 50, 20);
    check_against_clarabel(&qp, &mut rng, &mut worst, "large slack", true);
    println!("large QPs: {worst:?}");
}

#[test]
fn infeasible_problems_are_reported_infeasible() {
    let mut rng = Rng(0x5eed_0004);
    let mut seen = std::collections::BTreeMap::new();
    let mut certified = 0;
    for trial in 0..1500 {
        let n = 2 + rng.below(15);
        let m = 1 + rng.below(2 * n);
        let mut qp = random_feasible(&mut rng, n, m);
        let how = make_infeasible(&mut rng, &mut qp);
        let (status, _, _) = clarabel(&qp);
        // Clarabel finds no solution either (on duplicated inconsistent equalities its KKT
        // system is singular and it may stop short of a certificate).
        assert!(
            !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved),
            "trial {trial}: {how}: Clarabel {status:?}"
        );
        certified += usize::from(status == SolverStatus::PrimalInfeasible);
        let mut s = solver_for(&qp);
        let random: Vec<ActiveRow> = (0..rng.below(n + 2))
            .map(|_| ActiveRow {
                row: rng.below(qp.m()),
                side: if rng.chance(0.5) {
                    Side::Lower
                } else {
                    Side::Upper
                },
            })
            .collect();
        for warm in [None, Some(&random[..])] {
            let out = solve(&mut s, &qp, warm);
            assert_eq!(
                out.status,
                ActiveSetStatus::Infeasible,
                "trial {trial}: {how}"
            );
            assert_eq!(out.objective, f64::INFINITY);
            assert!(s.solution().iter().all(|v| v.is_finite()));
        }
        *seen.entry(how).or_insert(0) += 1;
    }
    assert_eq!(seen.len(), 4, "{seen:?}");
    assert!(certified >= 1300, "Clarabel certified {certified} of 1500");
    println!("infeasible: {seen:?}, {certified} certified by Clarabel");
}

/// With its own optimal set as the warm start, a non-degenerate problem needs no change.
#[test]
fn the_right_warm_start_needs_no_iteration() {
    let mut rng = Rng(0x5eed_0005);
    let mut zero = 0;
    let total = 300;
    for _ in 0..total {
        let qp = random_slack_mpc(&mut rng, 5, 2);
        let mut s = solver_for(&qp);
        let cold = solve(&mut s, &qp, None);
        assert!(cold.is_solved());
        let right = s.active_set().to_vec();
        let warm = solve(&mut s, &qp, Some(&right));
        assert!(warm.is_solved());
        assert!(warm.iterations <= cold.iterations);
        zero += usize::from(warm.iterations == 0);
    }
    // Degenerate optima (a multiplier exactly 0) may take a step; nearly all take none.
    assert!(
        zero * 100 >= total * 95,
        "{zero} of {total} warm solves took no step"
    );
}

#[test]
fn duplicated_rows_and_zero_width_bounds() {
    // min ½‖z‖² − 2 z₀ − 2 z₁ with z₀ + z₁ ≤ 1 three times (once scaled), z₀ − z₁ = 0 twice.
    let p = [1.0, 0.0, 0.0, 1.0];
    let q = [-2.0, -2.0];
    let a = [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 1.0, -1.0, 1.0, -1.0];
    let inf = f64::INFINITY;
    let lower = [-inf, -inf, -inf, 0.0, 0.0];
    let upper = [1.0, 1.0, 2.0, 0.0, 0.0];
    let mut s = ActiveSetQp::new(2, 5, ActiveSetSettings::default()).unwrap();
    let out = s.solve_whole(&p, &q, &a, &lower, &upper, None);
    assert!(out.is_solved(), "{out:?}");
    assert!((s.solution()[0] - 0.5).abs() < 1e-14 && (s.solution()[1] - 0.5).abs() < 1e-14);
    // The multipliers of the copies add up to the one multiplier of the row: 1.5.
    let y = s.multipliers();
    assert!((y[0] + y[1] + 2.0 * y[2] - 1.5).abs() < 1e-12, "{y:?}");
    assert!((out.objective - (0.25 - 2.0)).abs() < 1e-14);
}

#[test]
fn solve_same_hessian_reuses_the_factor() {
    let mut rng = Rng(0x5eed_0006);
    for _ in 0..50 {
        let qp = random_feasible(&mut rng, 8, 16);
        let mut s = solver_for(&qp);
        let first = solve(&mut s, &qp, None);
        let z1 = s.solution().to_vec();
        let again = s.solve_same_hessian(&qp.q, &qp.a, &qp.lower, &qp.upper, None);
        assert_eq!(first, again);
        assert_eq!(z1, s.solution());
    }
    let mut s = ActiveSetQp::new(2, 0, ActiveSetSettings::default()).unwrap();
    let out = s.solve_same_hessian(&[0.0, 0.0], &[], &[], &[], None);
    assert!(matches!(out.status, ActiveSetStatus::InvalidInput(_)));
}

/// Row-compressed copies of `qp`'s rows: the nonzeros in column order, and with every
/// `extra_zero`-th zero kept as an explicit entry.
fn compressed(qp: &Qp, extra_zero: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let (mut start, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
    let mut zeros = 0;
    for i in 0..qp.m() {
        for (c, &v) in qp.row(i).iter().enumerate() {
            let keep_zero = v == 0.0 && {
                zeros += 1;
                zeros % extra_zero == 0
            };
            if v != 0.0 || keep_zero {
                cols.push(c);
                vals.push(v);
            }
        }
        start.push(cols.len());
    }
    (start, cols, vals)
}

/// Problem `i` of the row-form comparisons: feasible, slack-structured and (every fifth)
/// infeasible, of small random sizes.
fn mixed_problem(rng: &mut Rng, i: usize) -> Qp {
    let (a, b) = (rng.below(10), rng.below(25));
    let mut qp = match i % 3 {
        0 => random_feasible(rng, 2 + a, 1 + b),
        _ => random_slack_mpc(rng, 1 + a % 6, 1 + b % 3),
    };
    if i % 5 == 4 {
        make_infeasible(rng, &mut qp);
    }
    qp
}

/// The same rows, dense or row-compressed with explicit zeros, pose the same problem: the
/// same result bit for bit, on feasible, slack-structured and infeasible problems, cold and
/// warm, so either form can be the other's reference.
#[test]
fn row_compressed_rows_give_the_dense_result_bit_for_bit() {
    let mut rng = Rng(0x5eed_0011);
    for i in 0..300 {
        let qp = mixed_problem(&mut rng, i);
        let (start, cols, vals) = compressed(&qp, 1 + i % 4);
        let rows = SparseRows {
            row_start: &start,
            cols: &cols,
            vals: &vals,
        };
        let mut dense = solver_for(&qp);
        let mut sparse = solver_for(&qp);
        let cold = solve(&mut dense, &qp, None);
        sparse.set_hessian(&qp.p).unwrap();
        let cold_sparse = sparse.solve_same_hessian_sparse(&qp.q, rows, &qp.lower, &qp.upper, None);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(cold, cold_sparse, "problem {i}");
        assert_eq!(
            bits(dense.solution()),
            bits(sparse.solution()),
            "problem {i}"
        );
        assert_eq!(
            bits(dense.multipliers()),
            bits(sparse.multipliers()),
            "problem {i}"
        );
        let warm = dense.active_set().to_vec();
        let w_dense = dense.solve_same_hessian(&qp.q, &qp.a, &qp.lower, &qp.upper, Some(&warm));
        let w_sparse =
            sparse.solve_same_hessian_sparse(&qp.q, rows, &qp.lower, &qp.upper, Some(&warm));
        assert_eq!(w_dense, w_sparse, "problem {i}, warm");
        assert_eq!(
            bits(dense.solution()),
            bits(sparse.solution()),
            "problem {i}, warm"
        );
    }
}

/// Row-compressed rows out of order, out of range or not finite are refused by name, and
/// the previous answer stays.
#[test]
fn bad_row_compressed_rows_are_refused_by_name() {
    let mut rng = Rng(0x5eed_0012);
    let qp = random_feasible(&mut rng, 4, 6);
    let (start, cols, vals) = compressed(&qp, usize::MAX);
    let mut s = solver_for(&qp);
    assert!(solve(&mut s, &qp, None).is_solved());
    let z = s.solution().to_vec();
    let refuse = |s: &mut ActiveSetQp, start: &[usize], cols: &[usize], vals: &[f64]| {
        let rows = SparseRows {
            row_start: start,
            cols,
            vals,
        };
        match s
            .solve_same_hessian_sparse(&qp.q, rows, &qp.lower, &qp.upper, None)
            .status
        {
            ActiveSetStatus::InvalidInput(e) => e.to_string(),
            other => panic!("{other:?}"),
        }
    };
    let mut down = start.clone();
    down[2] = down[1].wrapping_sub(1).min(down[3] + 1);
    assert!(refuse(&mut s, &down, &cols, &vals).starts_with("`row_start[2]`"));
    let mut short_end = start.clone();
    *short_end.last_mut().unwrap() -= 1;
    assert!(refuse(&mut s, &short_end, &cols, &vals).starts_with("`row_start[6]`"));
    let mut far = cols.clone();
    far[3] = 4;
    assert_eq!(
        refuse(&mut s, &start, &far, &vals),
        "`cols[3]` = 4 is out of order or not below 4"
    );
    let mut nan = vals.clone();
    nan[1] = f64::NAN;
    assert_eq!(
        refuse(&mut s, &start, &cols, &nan),
        "`vals[1]` = NaN is not finite"
    );
    // five rows against six bounds
    let five = start[5];
    assert_eq!(
        refuse(&mut s, &start[..6], &cols[..five], &vals[..five]),
        "`lower` has 6 entries, expected 5"
    );
    assert_eq!(s.solution(), &z[..]);
}

/// Whether two solves agree: status, iterations and active set, and when solved the
/// objective, solution and multipliers to `1e-12` relative (the last iterate of an
/// infeasible solve is no answer to compare). The objective is relative to the size of its
/// terms, `1 + |f| + |qᵀz|`, since they can cancel.
fn assert_same_answer(
    q: &[f64],
    (out, s): (ActiveSetOutcome, &ActiveSetQp),
    (reference, r): (ActiveSetOutcome, &ActiveSetQp),
    what: &str,
) {
    assert_eq!(out.status, reference.status, "{what}");
    assert_eq!(out.iterations, reference.iterations, "{what}");
    assert_eq!(s.active_set(), r.active_set(), "{what}");
    if !reference.is_solved() {
        return;
    }
    let close = |a: &[f64], b: &[f64]| {
        let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * scale)
    };
    let linear: f64 = q.iter().zip(r.solution()).map(|(a, b)| a * b).sum();
    let gap = (out.objective - reference.objective).abs();
    let terms = 1.0 + reference.objective.abs() + linear.abs();
    assert!(gap <= 1e-12 * terms, "{what}: {out:?} {reference:?}");
    assert!(close(s.solution(), r.solution()), "{what}");
    assert!(close(s.multipliers(), r.multipliers()), "{what}");
}

/// A fixed row pattern holding explicit zeros (every entry of the dense rows, or every
/// `k`-th zero), solved with its values, gives the result of the row-compressed rows: cold,
/// warm, on new values in the same pattern (some entries turned 0, some rows all 0 with
/// bounds that hold or exclude 0), and when set again after another pattern.
#[test]
fn a_fixed_row_pattern_gives_the_row_compressed_result() {
    let mut rng = Rng(0x5eed_0013);
    let mut zero_rows = [0; 2];
    for i in 0..300 {
        let mut qp = mixed_problem(&mut rng, i);
        let (start, cols, mut vals) = compressed(&qp, 1 + i % 4);
        let mut sparse = solver_for(&qp);
        let mut fixed = solver_for(&qp);
        sparse.set_hessian(&qp.p).unwrap();
        fixed.set_hessian(&qp.p).unwrap();
        fixed.set_row_pattern(&start, &cols).unwrap();
        let mut warm: Option<Vec<ActiveRow>> = None;
        for round in 0..3 {
            let what = format!("problem {i}, round {round}");
            let rows = SparseRows {
                row_start: &start,
                cols: &cols,
                vals: &vals,
            };
            let w = warm.as_deref();
            let reference = sparse.solve_same_hessian_sparse(&qp.q, rows, &qp.lower, &qp.upper, w);
            let with = |t: usize| vals[t];
            let out = fixed.solve_pattern(&qp.q, with, &qp.lower, &qp.upper, w);
            assert_same_answer(&qp.q, (out, &fixed), (reference, &sparse), &what);
            // Another pattern in between (the dense rows' nonzeros) leaves nothing behind.
            let dense = fixed.solve_same_hessian(&qp.q, &qp.a, &qp.lower, &qp.upper, w);
            assert_same_answer(&qp.q, (dense, &fixed), (reference, &sparse), &what);
            fixed.set_row_pattern(&start, &cols).unwrap();
            let again = fixed.solve_pattern(&qp.q, with, &qp.lower, &qp.upper, w);
            assert_same_answer(&qp.q, (again, &fixed), (reference, &sparse), &what);
            warm = Some(sparse.active_set().to_vec());
            // New values in the same pattern: some entries 0, sometimes a whole row.
            for (t, v) in vals.iter_mut().enumerate() {
                if rng.chance(0.1) {
                    *v = 0.0;
                } else if *v != 0.0 {
                    *v *= rng.range(0.5, 1.5);
                }
                let (r, c) = (start.partition_point(|&s| s <= t) - 1, cols[t]);
                qp.a[r * qp.n + c] = *v;
            }
            if rng.chance(0.3) && qp.m() > 0 {
                let r = rng.below(qp.m());
                vals[start[r]..start[r + 1]].fill(0.0);
                qp.a[r * qp.n..(r + 1) * qp.n].fill(0.0);
                let excludes_zero = rng.chance(0.3);
                (qp.lower[r], qp.upper[r]) = if excludes_zero {
                    (0.5, 2.0)
                } else {
                    (-rng.range(0.0, 1.0), rng.range(0.0, 1.0))
                };
                zero_rows[usize::from(excludes_zero)] += 1;
            }
        }
    }
    assert!(zero_rows.iter().all(|&k| k >= 20), "{zero_rows:?}");
}

/// A row with all its pattern entries 0 is ignored when its bounds hold 0 (an equality at 0
/// included) and makes the problem infeasible when they exclude it, as a row with no entry:
/// found on loading, not by the iteration.
#[test]
fn an_all_zero_pattern_row_is_ignored_or_infeasible() {
    let mut rng = Rng(0x5eed_0014);
    let qp = random_feasible(&mut rng, 4, 6);
    let mut s = solver_for(&qp);
    assert!(solve(&mut s, &qp, None).is_solved());
    let (z, objective) = (s.solution().to_vec(), s.active_set().to_vec());
    let (mut start, mut cols, mut vals) = compressed(&qp, usize::MAX);
    // one more row with every column in the pattern, all 0
    cols.extend(0..qp.n);
    vals.extend(std::iter::repeat_n(0.0, qp.n));
    start.push(cols.len());
    s.set_row_pattern(&start, &cols).unwrap();
    for (lo, up, feasible) in [
        (-1.0, 1.0, true),
        (0.0, 0.0, true),
        (f64::NEG_INFINITY, 0.0, true),
        (1e-3, 1.0, false),
        (-1.0, -1e-3, false),
        (0.0, -1.0, false),
    ] {
        let (mut lower, mut upper) = (qp.lower.clone(), qp.upper.clone());
        lower.push(lo);
        upper.push(up);
        let out = s.solve_pattern(&qp.q, |t| vals[t], &lower, &upper, None);
        if feasible {
            assert!(out.is_solved(), "[{lo}, {up}]: {out:?}");
            assert_eq!(s.solution(), &z[..], "[{lo}, {up}]");
            assert_eq!(s.active_set(), &objective[..], "[{lo}, {up}]");
            assert_eq!(s.multipliers()[qp.m()], 0.0, "[{lo}, {up}]");
        } else {
            // found on loading the rows, before any iteration
            assert_eq!(out.status, ActiveSetStatus::Infeasible, "[{lo}, {up}]");
            assert_eq!(out.iterations, 0, "[{lo}, {up}]");
        }
    }
}

/// Bad patterns and non-finite values are refused by name; a refused update changes neither
/// the last answer nor the pattern and rows, so the next solve gives the same bits.
#[test]
fn bad_row_patterns_and_values_are_refused_by_name() {
    let mut rng = Rng(0x5eed_0015);
    let qp = random_feasible(&mut rng, 4, 6);
    let (start, cols, vals) = compressed(&qp, 2);
    let mut s = solver_for(&qp);
    s.set_hessian(&qp.p).unwrap();
    let message = |out: ActiveSetOutcome| match out.status {
        ActiveSetStatus::InvalidInput(e) => e.to_string(),
        other => panic!("{other:?}"),
    };
    assert_eq!(
        message(s.solve_pattern(&qp.q, |t| vals[t], &qp.lower, &qp.upper, None)),
        "`row_start` was never set"
    );
    s.set_row_pattern(&start, &cols).unwrap();
    let first = s.solve_pattern(&qp.q, |t| vals[t], &qp.lower, &qp.upper, None);
    assert!(first.is_solved(), "{first:?}");
    let bits = |s: &ActiveSetQp| {
        let z = s.solution().iter().chain(s.multipliers());
        (
            z.map(|x| x.to_bits()).collect::<Vec<_>>(),
            s.active_set().to_vec(),
        )
    };
    let answer = bits(&s);
    let pattern_error = |s: &mut ActiveSetQp, start: &[usize], cols: &[usize]| {
        s.set_row_pattern(start, cols).unwrap_err().to_string()
    };
    let mut down = start.clone();
    down[2] = down[1].wrapping_sub(1).min(down[3] + 1);
    assert!(pattern_error(&mut s, &down, &cols).starts_with("`row_start[2]`"));
    let mut late = start.clone();
    late[0] = 1;
    assert!(pattern_error(&mut s, &late, &cols).starts_with("`row_start[0]` = 1"));
    let mut short_end = start.clone();
    *short_end.last_mut().unwrap() -= 1;
    assert!(pattern_error(&mut s, &short_end, &cols).starts_with("`row_start[6]`"));
    let mut far = cols.clone();
    far[3] = 4;
    assert_eq!(
        pattern_error(&mut s, &start, &far),
        "`cols[3]` = 4 is out of order or not below 4"
    );
    assert_eq!(
        pattern_error(&mut s, &[], &[]),
        "`row_start` has 0 entries, expected 1"
    );
    assert_eq!(
        pattern_error(&mut s, &[0; 10], &[]),
        "`row_start` has 9 rows, the solver holds at most 8"
    );
    // a missing value reads as NaN, so a short list is refused at its first missing entry
    let mut rows_error = |vals: &[f64], lower: &[f64], upper: &[f64]| {
        let value = |t: usize| vals.get(t).copied().unwrap_or(f64::NAN);
        s.set_rows(value, lower, upper).unwrap_err().to_string()
    };
    let last = vals.len() - 1;
    for (index, bad) in [(1, f64::NAN), (last, f64::INFINITY), (0, f64::NEG_INFINITY)] {
        let mut v = vals.clone();
        v[index] = bad;
        assert_eq!(
            rows_error(&v, &qp.lower, &qp.upper),
            format!("`vals[{index}]` = {bad} is not finite")
        );
    }
    assert_eq!(
        rows_error(&vals[1..], &qp.lower, &qp.upper),
        format!("`vals[{last}]` = NaN is not finite")
    );
    assert_eq!(
        rows_error(&vals, &qp.lower[1..], &qp.upper[1..]),
        "`lower` has 5 entries, expected 6"
    );
    let mut crossed = qp.upper.clone();
    crossed[2] = f64::NEG_INFINITY;
    assert_eq!(
        rows_error(&vals, &qp.lower, &crossed),
        "`upper[2]` = -inf cannot be met by any point"
    );
    assert_eq!(bits(&s), answer);
    assert_eq!(s.solve(), first);
    assert_eq!(bits(&s), answer);
    let again = s.solve_pattern(&qp.q, |t| vals[t], &qp.lower, &qp.upper, None);
    assert_eq!(again, first);
    assert_eq!(bits(&s), answer);
    // Finite values whose squares overflow are no refusal.
    let mut huge = vals.clone();
    huge[0] = 1e200;
    let out = s.solve_pattern(&qp.q, |t| huge[t], &qp.lower, &qp.upper, None);
    assert!(
        !matches!(out.status, ActiveSetStatus::InvalidInput(_)),
        "{out:?}"
    );
}

/// Each update refuses bad input by name and leaves the solver as it was: the answer stays,
/// and the next solve gives it again bit for bit.
#[test]
fn bad_input_changes_nothing() {
    let mut rng = Rng(0x5eed_0007);
    let qp = random_feasible(&mut rng, 5, 10);
    let mut s = solver_for(&qp);
    let first = solve(&mut s, &qp, None);
    assert!(first.is_solved());
    let bits = |s: &ActiveSetQp| {
        let z = s.solution().iter().chain(s.multipliers());
        z.map(|x| x.to_bits()).collect::<Vec<_>>()
    };
    let answer = bits(&s);
    let (_, _, vals) = nonzeros(&qp.a, qp.n);
    let mut not_pd = qp.p.clone();
    not_pd[0] = -1.0;
    let mut nan_q = qp.q.clone();
    nan_q[3] = f64::NAN;
    let refusals: [(&str, Result<(), _>); 4] = [
        (
            "`vals[7]` = NaN is not finite",
            s.set_rows(
                |t| if t == 7 { f64::NAN } else { vals[t] },
                &qp.lower,
                &qp.upper,
            ),
        ),
        ("`p` is not positive definite", s.set_hessian(&not_pd)),
        ("`q[3]` = NaN is not finite", s.set_gradient(&nan_q)),
        ("`q` has 4 entries", s.set_gradient(&qp.q[1..])),
    ];
    for (message, refused) in refusals {
        let e = refused.unwrap_err().to_string();
        assert!(e.starts_with(message), "{e}");
    }
    assert_eq!(bits(&s), answer);
    assert_eq!(s.solve(), first);
    assert_eq!(bits(&s), answer);
}

#[test]
fn the_iteration_cap_is_a_status() {
    let mut rng = Rng(0x5eed_0008);
    let qp = random_slack_mpc(&mut rng, 10, 2);
    let settings = ActiveSetSettings {
        max_iterations: 2,
        ..Default::default()
    };
    let mut s = ActiveSetQp::new(qp.n, qp.m(), settings).unwrap();
    let out = solve(&mut s, &qp, None);
    assert_eq!(out.status, ActiveSetStatus::MaxIterations);
    assert_eq!(out.iterations, 2);
    assert!(out.objective.is_finite());
    assert!(s.solution().iter().all(|v| v.is_finite()));
}

/// A deadline that has passed already.
fn passed() -> Deadline {
    Deadline::after(Arc::new(MonotonicClock::new()), 0.0)
}

#[test]
fn the_deadline_is_a_status() {
    let mut rng = Rng(0x5eed_0008);
    let qp = random_slack_mpc(&mut rng, 10, 2);
    let mut s = ActiveSetQp::new(qp.n, qp.m(), ActiveSetSettings::default()).unwrap();
    let free = solve(&mut s, &qp, None);
    assert!(free.is_solved() && free.iterations > 0);
    let z = s.solution().to_vec();
    // passed before the first iteration
    s.set_deadline(Some(passed()));
    let out = solve(&mut s, &qp, None);
    assert_eq!(out.status, ActiveSetStatus::MaxTime);
    assert_eq!(out.iterations, 0);
    assert!(s.solution().iter().all(|v| v.is_finite()));
    // one that never comes changes nothing
    s.set_deadline(Some(Deadline::after(
        Arc::new(MonotonicClock::new()),
        3600.0,
    )));
    let again = solve(&mut s, &qp, None);
    assert_eq!(again, free);
    assert_eq!(s.solution(), &z[..]);
}

/// A deadline that passes during the warm start stops it there: no row of the warm start is
/// activated after it.
#[test]
fn the_deadline_stops_the_warm_start() {
    let mut rng = Rng(0x5eed_0018);
    let qp = random_slack_mpc(&mut rng, 10, 2);
    let mut s = ActiveSetQp::new(qp.n, qp.m(), ActiveSetSettings::default()).unwrap();
    assert!(solve(&mut s, &qp, None).is_solved());
    let warm = s.active_set().to_vec();
    assert!(warm.len() > 2, "{} rows", warm.len());
    let z = s.solution().to_vec();
    s.set_deadline(Some(passed()));
    let out = solve(&mut s, &qp, Some(&warm));
    assert_eq!(out.status, ActiveSetStatus::MaxTime);
    assert_eq!(out.iterations, 0);
    assert!(s.active_set().is_empty(), "{:?}", s.active_set());
    assert!(s.solution().iter().all(|v| v.is_finite()));
    // without the deadline the same warm start solves at once
    s.set_deadline(None);
    let warm_out = solve(&mut s, &qp, Some(&warm));
    assert!(warm_out.is_solved());
    assert_eq!(warm_out.iterations, 0);
    for (a, b) in s.solution().iter().zip(&z) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} against {b}");
    }
}

/// A clock that moves one second per reading, so a deadline passes at a known check.
#[derive(Debug, Default)]
struct Ticks(std::sync::atomic::AtomicU64);

impl ddmpc::Clock for Ticks {
    fn now_s(&self) -> f64 {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed) as f64
    }
}

/// A deadline that passes while the warm start's wrong rows are dropped stops the drops
/// there: each drop is an O(n²) update, and a warm start far from the optimum has many.
#[test]
fn the_deadline_stops_the_drops() {
    // min ½‖z‖² with −1 ≤ z_i ≤ 1: the optimum 0 has no active row, so a warm start with
    // every row at its upper bound has six multipliers of the wrong sign to drop
    let n = 6;
    let mut qp = Qp {
        n,
        p: (0..n * n)
            .map(|t| if t % (n + 1) == 0 { 1.0 } else { 0.0 })
            .collect(),
        q: vec![0.0; n],
        a: Vec::new(),
        lower: Vec::new(),
        upper: Vec::new(),
    };
    for i in 0..n {
        let row: Vec<f64> = (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect();
        qp.push_row(&row, -1.0, 1.0);
    }
    let warm: Vec<ActiveRow> = (0..n)
        .map(|row| ActiveRow {
            row,
            side: Side::Upper,
        })
        .collect();
    let mut s = solver_for(&qp);
    let free = solve(&mut s, &qp, Some(&warm));
    assert!(free.is_solved() && free.iterations == 0, "{free:?}");
    assert!(s.active_set().is_empty(), "{:?}", s.active_set());
    assert!(s.solution().iter().all(|v| v.abs() < 1e-12));
    // The clock is read once for the deadline, once before each of the six activations,
    // then after each drop: a deadline `n + d` seconds on passes after the d-th drop.
    for d in 1..=3 {
        let clock = Arc::new(Ticks::default());
        s.set_deadline(Some(Deadline::after(clock, (n + d) as f64)));
        let out = solve(&mut s, &qp, Some(&warm));
        assert_eq!(out.status, ActiveSetStatus::MaxTime, "d = {d}");
        assert_eq!(out.iterations, 0);
        assert!(s.warm_start_tried());
        assert_eq!(s.active_set().len(), n - d, "d = {d}: {:?}", s.active_set());
    }
    // cut before the warm start ended: not tried
    s.set_deadline(Some(Deadline::after(Arc::new(Ticks::default()), 2.0)));
    assert_eq!(
        solve(&mut s, &qp, Some(&warm)).status,
        ActiveSetStatus::MaxTime
    );
    assert!(!s.warm_start_tried());
    s.set_deadline(None);
    assert_eq!(solve(&mut s, &qp, Some(&warm)), free);
    assert!(s.warm_start_tried());
}

/// 0 heap allocations per solve after construction: cold, warm, infeasible, refused.
#[test]
fn solving_allocates_nothing() {
    let mut rng = Rng(0x5eed_0009);
    let qps: Vec<Qp> = (0..20)
        .map(|k| {
            if k % 2 == 0 {
                random_slack_mpc(&mut rng, 20, 3)
            } else {
                let mut qp = random_feasible(&mut rng, 30, 80);
                if k % 3 == 0 {
                    make_infeasible(&mut rng, &mut qp);
                }
                qp
            }
        })
        .collect();
    let n_max = qps.iter().map(|q| q.n).max().unwrap();
    let m_max = qps.iter().map(|q| q.m()).max().unwrap();
    let mut solvers: Vec<ActiveSetQp> = qps
        .iter()
        .map(|q| ActiveSetQp::new(q.n, m_max, ActiveSetSettings::default()).unwrap())
        .collect();
    let warm: Vec<ActiveRow> = (0..n_max)
        .map(|i| ActiveRow {
            row: i * 3,
            side: Side::Upper,
        })
        .collect();
    let mut solved = 0;
    for (s, qp) in solvers.iter_mut().zip(&qps) {
        let (start, cols, vals) = compressed(qp, 3);
        s.set_row_pattern(&start, &cols).unwrap();
        // the longest list once, so that setting it again allocates nothing
        s.set_warm_start(&warm);
        let mut nan = vals.clone();
        nan[0] = f64::NAN;
        for w in [None, Some(&warm[..])] {
            let before = allocs();
            s.set_hessian(&qp.p).unwrap();
            let out = s.solve_pattern(&qp.q, |t| vals[t], &qp.lower, &qp.upper, w);
            let own = s.active_set().len();
            let again = s.solve();
            let bad = s.solve_pattern(&qp.q[1..], |t| vals[t], &qp.lower, &qp.upper, w);
            let bad_rows = s.solve_pattern(&qp.q, |t| nan[t], &qp.lower, &qp.upper, w);
            assert_eq!(
                allocs() - before,
                0,
                "{out:?}, {own}, {again:?}, {bad:?}, {bad_rows:?}"
            );
            solved += usize::from(out.is_solved());
        }
    }
    assert!(solved >= 20, "{solved}");
}

fn arbitrary_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -10.0..10.0f64,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-1e-300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Any data: a status, finite outputs, no panic; NaN anywhere but the bounds' own
    /// infinities is refused.
    #[test]
    fn any_input_gives_a_status(
        n in 1usize..5,
        data in prop::collection::vec(arbitrary_value(), 80),
        m in 0usize..6,
        warm_rows in prop::collection::vec((0usize..8, any::<bool>()), 0..6),
        square in any::<bool>(),
    ) {
        let take = |start: usize, len: usize| data[start % 80..].iter().chain(data.iter()).take(len).copied().collect::<Vec<f64>>();
        let mut p = take(0, n * n);
        if square {
            // A PD Hessian built from the data, so the iteration itself is exercised.
            let b = p.clone();
            for c in 0..n {
                for r in 0..n {
                    p[r + c * n] = (0..n).map(|k| b[r + k * n] * b[c + k * n]).sum::<f64>() + if r == c { 1.0 } else { 0.0 };
                }
            }
        }
        let q = take(17, n);
        let a = take(29, m * n);
        let lower = take(53, m);
        let upper = take(61, m);
        let warm: Vec<ActiveRow> = warm_rows.iter().map(|&(row, up)| ActiveRow { row, side: if up { Side::Upper } else { Side::Lower } }).collect();
        let mut s = ActiveSetQp::new(n, 6, ActiveSetSettings::default()).unwrap();
        let out = s.solve_whole(&p, &q, &a, &lower, &upper, Some(&warm));
        prop_assert!(!out.objective.is_nan());
        prop_assert!(s.solution().iter().all(|v| v.is_finite()));
        prop_assert!(s.multipliers().iter().all(|v| v.is_finite()));
        let has_nan = p.iter().chain(&q).chain(&a).chain(&lower).chain(&upper).any(|v| v.is_nan());
        if has_nan {
            prop_assert!(matches!(out.status, ActiveSetStatus::InvalidInput(_)), "{:?}", out);
        }
        if out.is_solved() {
            prop_assert!(out.objective.is_finite());
        }
    }
}

/// Rebuilding the factorisation every iteration, or never, reaches the same optimum.
#[test]
fn refactoring_does_not_change_the_optimum() {
    let mut rng = Rng(0x5eed_000a);
    for trial in 0..200 {
        let (n, m, horizon) = (2 + rng.below(20), 1 + rng.below(50), 1 + rng.below(8));
        let qp = if trial % 2 == 0 {
            random_feasible(&mut rng, n, m)
        } else {
            random_slack_mpc(&mut rng, horizon, 2)
        };
        let mut objectives = Vec::new();
        for refactor_every in [0, 1, 3] {
            let settings = ActiveSetSettings {
                refactor_every,
                ..Default::default()
            };
            let mut s = ActiveSetQp::new(qp.n, qp.m(), settings).unwrap();
            let out = solve(&mut s, &qp, None);
            assert!(
                out.is_solved(),
                "trial {trial}, every {refactor_every}: {out:?}"
            );
            let k = kkt(&qp, s.solution(), s.multipliers());
            assert!(
                k.max() <= KKT_MAX,
                "trial {trial}, every {refactor_every}: {k:?}"
            );
            objectives.push(out.objective);
        }
        for f in &objectives[1..] {
            let rel = (f - objectives[0]).abs() / objectives[0].abs().max(1.0);
            assert!(rel <= 1e-10, "trial {trial}: {objectives:?}");
        }
    }
}

#[test]
fn more_rows_than_the_solver_holds_are_refused() {
    let mut s = ActiveSetQp::new(1, 1, ActiveSetSettings::default()).unwrap();
    let e = s.set_row_pattern(&[0, 1, 2], &[0, 0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`row_start` has 2 rows, the solver holds at most 1"
    );
    s.set_row_pattern(&[0, 1], &[0]).unwrap();
    let e = s.set_rows(|_| 1.0, &[0.0, 0.0], &[1.0, 1.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`lower` has 2 rows, the solver holds at most 1"
    );
    let e = s
        .set_rows(|_| 1.0, &[f64::INFINITY], &[f64::INFINITY])
        .unwrap_err();
    assert_eq!(e.to_string(), "`lower[0]` = inf cannot be met by any point");
}
