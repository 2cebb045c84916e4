#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // a test fails loudly
//! The active-set path against Clarabel on the MPC problems the controller builds: random
//! robots, states and horizons 1..=30, every constraint family (with the rows between the
//! samples), hard rows that cannot all hold, zero-width input bounds and duplicated rows. The
//! reference is an independent Clarabel solve of the condensed data, so the dense rows the
//! active set reads are checked too. The full count (10⁴ QPs) runs in release
//! (scripts/check.sh); a debug build runs a twentieth of it.

mod common;
#[path = "active_set/problems.rs"]
mod problems;
#[path = "common/whole_problem.rs"]
mod whole_problem;

use clarabel::solver::SolverStatus;
use common::{ClosedLoop, Rng};
use ddmpc::internals::{self, ActiveSetQp, ActiveSetSettings, ActiveSetStatus};
use ddmpc::{
    simulate, Controller, FigureEight, Formulation, MpcConfig, MpcSettings, PaperSCurve,
    RobotParams, SimulationOptions, SimulationResult, SolvePath, Solver, StepStatus,
};
use problems::{kkt, Qp};
use whole_problem::WholeProblem;

/// QPs of the full run; a debug build runs a twentieth.
const QPS: usize = 10_000;
/// Consecutive steps per random controller, so the shifted warm start is exercised.
const STEPS_PER_CONTROLLER: usize = 20;

fn random_settings(rng: &mut Rng) -> MpcSettings {
    let n = 1 + (rng.uniform() * 30.0) as usize;
    let zero_width = rng.uniform() < 0.1;
    let (u_min, u_max) = if zero_width {
        let u = rng.range(0.3, 0.7);
        (u, u)
    } else {
        (rng.range(0.0, 0.3), rng.range(0.6, 1.0))
    };
    let max_current = (rng.uniform() < 0.7).then(|| rng.range(2.0, 6.0));
    MpcSettings {
        N: n,
        Qy: [
            rng.range(0.1, 10.0),
            rng.range(1.0, 30.0),
            rng.range(1.0, 30.0),
        ],
        Rdu: [rng.range(0.5, 20.0), rng.range(0.5, 20.0)],
        u_min,
        u_max,
        // a tiny rate bound cannot follow a zero-width input bound along the reference
        max_du: (rng.uniform() < 0.5).then(|| {
            if rng.uniform() < 0.3 {
                rng.range(1e-4, 1e-2)
            } else {
                rng.range(0.02, 0.3)
            }
        }),
        max_current,
        current_limit_between_samples: max_current.is_some() && rng.uniform() < 0.5,
        intra_sample_points: 1 + (rng.uniform() * 4.0) as usize,
        max_wheel_speed: (rng.uniform() < 0.3).then(|| rng.range(40.0, 120.0)),
        output_min: if rng.uniform() < 0.2 {
            [-0.5, rng.range(-1.0, 3.0), f64::NEG_INFINITY]
        } else {
            [f64::NEG_INFINITY; 3]
        },
        output_max: [f64::INFINITY; 3],
        soft_constraint_weight: 10f64.powf(rng.range(2.0, 5.0)),
        fast_path: false,
        solver: Solver::ActiveSet,
        ..Default::default()
    }
}

/// The condensed data as one-sided rows `A z ≤ b`, for Clarabel.
fn condensed_qp(ctrl: &Controller) -> Qp {
    let (p, q, a, b) = internals::qp_data(ctrl).dense();
    let n = p.ncols();
    Qp {
        n,
        p: p.as_slice().to_vec(),
        q,
        a: (0..a.nrows())
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .map(|(r, c)| a[(r, c)])
            .collect(),
        lower: vec![f64::NEG_INFINITY; b.len()],
        upper: b,
    }
}

/// The dense problem the active set solved, `P` made symmetric in full.
fn dense_qp(ctrl: &Controller) -> Qp {
    let path = internals::active_set(ctrl).expect("an active-set controller");
    let (p_lower, a, lower, upper) = path.problem(internals::qp_data(ctrl));
    let n = path.solver().n();
    let mut p = vec![0.0; n * n];
    for c in 0..n {
        for r in c..n {
            p[r + c * n] = p_lower[r + c * n];
            p[c + r * n] = p_lower[r + c * n];
        }
    }
    Qp {
        n,
        p,
        q: internals::qp_data(ctrl).dense().1,
        a: a[..lower.len() * n].to_vec(),
        lower: lower.to_vec(),
        upper: upper.to_vec(),
    }
}

#[derive(Debug, Default)]
struct Tally {
    qps: usize,
    solved: usize,
    infeasible: usize,
    fallbacks: usize,
    duplicated: usize,
    /// Clarabel stopped short of its tight tolerances (`AlmostSolved` or worse).
    reference_failed: usize,
    /// The active set reached the default `max_iterations` (and a higher limit solved it).
    iteration_limit: usize,
    worst_objective: f64,
    worst_kkt: f64,
}

/// Objective gap relative to `1 + |reference|` (the objective can pass through 0).
fn objective_gap(a: f64, reference: f64) -> f64 {
    (a - reference).abs() / (1.0 + reference.abs())
}

/// The same dense problem with some rows repeated, solved from scratch by the bare solver
/// (warm-started with the controller's set): the optimum must not move.
fn check_duplicated_rows(rng: &mut Rng, ctrl: &Controller, objective: f64, what: &str) -> f64 {
    let mut qp = dense_qp(ctrl);
    let m = qp.m();
    for _ in 0..1 + m / 8 {
        let i = ((rng.uniform() * m as f64) as usize).min(m - 1);
        let row = qp.row(i).to_vec();
        let (lo, up) = (qp.lower[i], qp.upper[i]);
        qp.push_row(&row, lo, up);
    }
    let path = internals::active_set(ctrl).unwrap();
    let mut s = ActiveSetQp::new(qp.n, qp.m(), ActiveSetSettings::default()).unwrap();
    let warm = path.solver().active_set().to_vec();
    let out = s.solve_whole(&qp.p, &qp.q, &qp.a, &qp.lower, &qp.upper, Some(&warm));
    assert_eq!(
        out.status,
        ActiveSetStatus::Solved,
        "{what}: duplicated rows"
    );
    let res = kkt(&qp, s.solution(), s.multipliers()).max();
    assert!(res <= 1e-8, "{what}: duplicated rows, KKT residual {res:e}");
    let gap = objective_gap(out.objective, objective);
    assert!(
        gap <= 1e-9,
        "{what}: duplicated rows moved the optimum by {gap:e}"
    );
    gap
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.qps += o.qps;
        self.solved += o.solved;
        self.infeasible += o.infeasible;
        self.fallbacks += o.fallbacks;
        self.duplicated += o.duplicated;
        self.reference_failed += o.reference_failed;
        self.iteration_limit += o.iteration_limit;
        self.worst_objective = self.worst_objective.max(o.worst_objective);
        self.worst_kkt = self.worst_kkt.max(o.worst_kkt);
    }
}

#[test]
fn random_mpc_qps_agree_with_clarabel() {
    let target = if cfg!(debug_assertions) {
        QPS / 20
    } else {
        QPS
    };
    // two independent streams on two threads: the run is one of the longest in the check
    let seeds = [0xa5e7_0010, 0x5eed_0c0d_e2a7_11f3];
    let mut t = Tally::default();
    std::thread::scope(|s| {
        let runs: Vec<_> = seeds
            .iter()
            .map(|&seed| s.spawn(move || random_qps(seed, target / seeds.len())))
            .collect();
        for run in runs {
            t.add(&run.join().unwrap());
        }
    });
    eprintln!("{t:?}");
    assert!(t.solved > target / 2, "{t:?}");
    assert!(t.infeasible > 0 && t.duplicated > 0, "{t:?}");
    assert!(t.fallbacks * 100 <= t.qps, "{t:?}");
    assert!(t.iteration_limit * 1000 <= t.qps, "{t:?}");
    assert!(t.reference_failed * 20 <= t.solved, "{t:?}");
}

/// `target` random MPC QPs from one random stream, each checked against Clarabel.
fn random_qps(seed: u64, target: usize) -> Tally {
    let mut rng = Rng(seed);
    let mut t = Tally::default();
    while t.qps < target {
        let params = rng.params();
        let settings = random_settings(&mut rng);
        let Ok(cfg) = MpcConfig::new(settings.clone()) else {
            continue;
        };
        // some random robots cannot follow the S-curve (unstable zero dynamics): skip them
        let Ok(mut ctrl) = Controller::new(params, cfg, &PaperSCurve) else {
            continue;
        };
        let last = ctrl.n_steps() - 1;
        let k0 = (rng.uniform() * last as f64) as usize;
        // binding or not: an offset from the reference of random size
        let size = 10f64.powf(rng.range(-3.0, 0.0));
        let mut states = Vec::with_capacity(STEPS_PER_CONTROLLER);
        for k in k0..(k0 + STEPS_PER_CONTROLLER).min(last + 1) {
            let r = ctrl.reference_state(k).unwrap();
            let (x, pose) = ([r[0], r[1], r[2], r[3]], [r[4], r[5], r[6]]);
            let state = [
                x[0] + size * rng.range(-4.0, 4.0),
                x[1] + size * rng.range(-4.0, 4.0),
                x[2] + size * rng.range(-40.0, 40.0),
                x[3] + size * rng.range(-40.0, 40.0),
                pose[0] + size * rng.range(-0.5, 0.5),
                pose[1] + size * rng.range(-0.5, 0.5),
                pose[2] + size * rng.range(-0.5, 0.5),
            ];
            let out = ctrl.step(k, &state).unwrap();
            states.push(state);
            let what = format!("N = {}, k = {k}, {settings:?}", settings.N);
            let reference_qp = condensed_qp(&ctrl);
            let (status, objective, z_ref) = problems::clarabel(&reference_qp);
            t.qps += 1;
            match out.path {
                SolvePath::ActiveSet if out.status == StepStatus::Infeasible => {
                    // no point satisfies the hard rows: Clarabel says so, or its answer
                    // violates them
                    let violation = kkt(&reference_qp, &z_ref, &vec![0.0; reference_qp.m()]).primal;
                    assert!(
                        matches!(
                            status,
                            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                        ) || violation > 1e-6,
                        "{what}: infeasible, but Clarabel {status:?} violates by {violation:e}"
                    );
                    t.infeasible += 1;
                }
                SolvePath::ActiveSet if out.status == StepStatus::MaxIterations => {
                    // the default limit (a documented fallback), on a few far-off states: with
                    // a hundred times the limit the same steps reach Clarabel's optimum
                    let mut more = settings.clone();
                    more.max_iterations *= 100;
                    let mut again =
                        Controller::new(params, MpcConfig::new(more).unwrap(), &PaperSCurve)
                            .unwrap();
                    let mut last_out = None;
                    for (j, s) in states.iter().enumerate() {
                        last_out = Some(again.step(k0 + j, s).unwrap());
                    }
                    let status_again = last_out.map(|o| o.status);
                    assert_eq!(status_again, Some(StepStatus::Solved), "{what}");
                    if status == SolverStatus::Solved {
                        let ours = reference_qp.objective(internals::qp_solution(&again));
                        let gap = objective_gap(ours, objective);
                        assert!(gap <= 1e-9, "{what}: objective {ours} vs {objective}");
                    }
                    t.iteration_limit += 1;
                }
                SolvePath::ActiveSet => {
                    assert!(out.status.is_solved(), "{what}: {:?}", out.status);
                    let z = internals::qp_solution(&ctrl);
                    let ours = reference_qp.objective(z);
                    // optimal on the condensed data (when Clarabel reaches its tight
                    // tolerances; the KKT check below needs no reference)…
                    if status == SolverStatus::Solved {
                        let gap = objective_gap(ours, objective);
                        assert!(
                            gap <= 1e-9,
                            "{what}: objective {ours} vs Clarabel {objective}"
                        );
                        t.worst_objective = t.worst_objective.max(gap);
                    } else {
                        t.reference_failed += 1;
                    }
                    let primal = kkt(&reference_qp, z, &vec![0.0; reference_qp.m()]).primal;
                    assert!(primal <= 1e-8, "{what}: row violated by {primal:e}");
                    // …and a KKT point of the dense problem it solved
                    let dense = dense_qp(&ctrl);
                    let y = internals::active_set(&ctrl).unwrap().solver().multipliers();
                    let res = kkt(&dense, z, y).max();
                    assert!(res <= 1e-8, "{what}: KKT residual {res:e}");
                    t.worst_kkt = t.worst_kkt.max(res);
                    t.solved += 1;
                    if rng.uniform() < 0.1 {
                        let gap = check_duplicated_rows(&mut rng, &ctrl, ours, &what);
                        t.worst_objective = t.worst_objective.max(gap);
                        t.duplicated += 1;
                    }
                }
                SolvePath::Condensed => {
                    // Clarabel behind the active set: counted, so a regression shows
                    t.fallbacks += 1;
                }
                p => panic!("{what}: path {p:?}"),
            }
        }
    }
    t
}

/// The closed loop of `cfg(solver)` on the plant, and the largest input difference of a
/// Clarabel controller (`cfg(Solver::Clarabel)`) given the same states, every step solved.
fn loop_against_clarabel(
    cfg: impl Fn(Solver) -> MpcConfig,
    solver: Solver,
) -> (SimulationResult, f64) {
    let ours = simulate(
        RobotParams::default(),
        cfg(solver),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    let mut clarabel =
        Controller::new(RobotParams::default(), cfg(Solver::Clarabel), &PaperSCurve).unwrap();
    let mut worst = 0.0f64;
    for (k, (state, u)) in ours.state.iter().zip(&ours.u).enumerate() {
        let theirs = clarabel.step(k, state).unwrap();
        assert!(theirs.status.is_solved());
        worst = worst
            .max((theirs.u[0] - u[0]).abs())
            .max((theirs.u[1] - u[1]).abs());
    }
    (ours, worst)
}

/// The paper scenario with 4 A at the samples and between them, at N = 5 and 20: along the
/// active set's closed loop, a Clarabel controller given the same states applies the same
/// inputs.
#[test]
fn closed_loops_match_clarabel() {
    for n in [5, 20] {
        for between in [false, true] {
            let cfg = |solver| {
                MpcConfig::new(MpcSettings {
                    N: n,
                    max_current: Some(4.0),
                    current_limit_between_samples: between,
                    formulation: Formulation::Condensed,
                    solver,
                    ..Default::default()
                })
                .unwrap()
            };
            let (ours, worst) = loop_against_clarabel(cfg, Solver::ActiveSet);
            assert!(ours.path.contains(&SolvePath::ActiveSet));
            assert!(!ours.path.contains(&SolvePath::Condensed));
            assert!(ours.status.iter().all(|s| s.is_solved()));
            eprintln!("N = {n}, between = {between}: worst input difference {worst:e}");
            // Clarabel's default tolerances (the path's) leave 1.4e-6 at N = 20 between samples
            let tol = if n == 20 && between { 2e-6 } else { 1e-6 };
            assert!(worst <= tol, "N = {n}, between = {between}: {worst:e}");
        }
    }
}

/// The paper scenario's settings with the 4 A limit on the active set, horizon `n`.
fn four_amps(n: usize) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        N: n,
        max_current: Some(4.0),
        solver: Solver::ActiveSet,
        ..Default::default()
    })
    .unwrap()
}

/// The largest gap, relative to `1 + |z|`, between the controller's last active-set solution
/// and the bare solver's on the same dense problem factored afresh; asserts it is at most 1e-9.
fn fresh_factor_gap(ctrl: &Controller, what: &str) -> f64 {
    let path = internals::active_set(ctrl).unwrap();
    let qp = dense_qp(ctrl);
    let mut fresh = ActiveSetQp::new(qp.n, qp.lower.len(), ActiveSetSettings::default()).unwrap();
    let o = fresh.solve_whole(&qp.p, &qp.q, &qp.a, &qp.lower, &qp.upper, None);
    assert!(o.is_solved(), "{what}: {o:?}");
    let mut worst = 0.0f64;
    for (i, (a, b)) in path.solution().iter().zip(fresh.solution()).enumerate() {
        let gap = (a - b).abs() / (1.0 + b.abs());
        assert!(gap <= 1e-9, "{what}, z[{i}]: {a} against {b} afresh");
        worst = worst.max(gap);
    }
    worst
}

/// From N = 6 on, each step's factor is the last step's slid one stage on (copied and
/// updated by the three pose rows of the new last stage, no Cholesky). Along the paper loop
/// with 4 A, every step after the first slides at N = 6, 20 and 45 (none at N = 5), and each
/// solution equals, to 1e-9, that of the bare solver factoring the same dense problem afresh.
#[test]
fn slid_factors_give_the_optimum_of_a_fresh_factor() {
    for n in [5, 6, 20, 45] {
        let cfg = four_amps(n);
        let run = simulate(
            RobotParams::default(),
            cfg.clone(),
            &PaperSCurve,
            &SimulationOptions::default(),
        )
        .unwrap();
        let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
        let mut slid = 0;
        for (k, state) in run.state.iter().enumerate() {
            let out = ctrl.step(k, state).unwrap();
            assert!(out.status.is_solved(), "N = {n}, k = {k}: {:?}", out.status);
            let path = internals::active_set(&ctrl).unwrap();
            slid += usize::from(path.slid());
            fresh_factor_gap(&ctrl, &format!("N = {n}, k = {k}"));
        }
        let want = if n >= 6 { run.state.len() - 1 } else { 0 };
        assert_eq!(slid, want, "N = {n}");
    }
}

/// A loop that runs on slides its factor at every step and never factors afresh, so the
/// rounding of each slide must not pile up: each stage's rows leave the factor N steps after
/// they enter. On an endless figure eight with 4 A at N = 20 (the plant in the loop, the
/// limit binding at the bends), after 2·10⁴ steps every step has still slid and each sampled
/// solution equals, to 1e-9, the bare solver's on the same dense problem factored afresh.
#[test]
fn a_factor_slid_for_twenty_thousand_steps_keeps_the_optimum_of_a_fresh_one() {
    let steps = if cfg!(debug_assertions) {
        1_000
    } else {
        20_000
    };
    let cfg = MpcConfig::new(MpcSettings {
        T: 0.01,
        N: 20,
        max_current: Some(4.0),
        solver: Solver::ActiveSet,
        ..Default::default()
    })
    .unwrap();
    let eight = FigureEight {
        amplitude_m: 1.5,
        angular_rate_rad_s: 1.0,
        duration_s: f64::INFINITY,
    };
    let mut lp = ClosedLoop::nominal(RobotParams::default(), &cfg, &eight, 1e-3);
    let (mut slid, mut binding, mut checked, mut worst) = (0, 0, 0, 0.0f64);
    for k in 0..steps {
        let out = lp.step(k);
        assert!(out.status.is_solved(), "k = {k}: {:?}", out.status);
        let path = internals::active_set(&lp.ctrl).unwrap();
        slid += usize::from(path.slid());
        let binds = out.path == SolvePath::ActiveSet && out.iterations > 0;
        binding += usize::from(binds);
        // every binding step in the last lap, and every 500th step before it
        if k % 500 == 0 || (binds && k + 630 >= steps) {
            worst = worst.max(fresh_factor_gap(&lp.ctrl, &format!("k = {k}")));
            checked += 1;
        }
    }
    eprintln!(
        "{steps} steps: {slid} slid, {binding} binding, {checked} checked afresh, \
         largest gap {worst:e}"
    );
    assert_eq!(slid, steps - 1);
    assert!(binding * 20 >= steps, "{binding} binding steps of {steps}");
    assert!(checked > steps / 500 + 10, "{checked}");
}

/// A cold step (no previous step to shift from) starts with the slacks' `s ≥ 0` active: the
/// paper scenario's first and last binding steps with 4 A at N = 5 and 20, each stepped
/// cold, take fewer iterations than the bare solver started from nothing on the same dense
/// problem, and reach its optimum.
#[test]
fn a_cold_step_starts_from_the_slacks() {
    for n in [5, 20] {
        let cfg = four_amps(n);
        let p = RobotParams::default();
        let run = simulate(p, cfg.clone(), &PaperSCurve, &SimulationOptions::default()).unwrap();
        let binding: Vec<usize> = (0..run.path.len())
            .filter(|&k| run.path[k] == SolvePath::ActiveSet)
            .collect();
        let (first, last) = (binding[0], binding[binding.len() - 1]);
        assert!(last > first + 1, "N = {n}: binding steps {binding:?}");
        let mut ctrl = Controller::new(p, cfg, &PaperSCurve).unwrap();
        for k in [first, last] {
            let out = ctrl.step(k, &run.state[k]).unwrap();
            assert_eq!(out.path, SolvePath::ActiveSet, "N = {n}, k = {k}");
            let qp = dense_qp(&ctrl);
            let mut s = ActiveSetQp::new(qp.n, qp.m(), ActiveSetSettings::default()).unwrap();
            let bare = s.solve_whole(&qp.p, &qp.q, &qp.a, &qp.lower, &qp.upper, None);
            assert_eq!(bare.status, ActiveSetStatus::Solved, "N = {n}, k = {k}");
            assert!(
                (out.iterations as usize) < bare.iterations,
                "N = {n}, k = {k}: {} iterations, {} from nothing",
                out.iterations,
                bare.iterations
            );
            let z = internals::qp_solution(&ctrl);
            let gap = z
                .iter()
                .zip(s.solution())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(gap <= 1e-9, "N = {n}, k = {k}: solutions differ by {gap:e}");
        }
    }
}

/// `auto` at the long horizons it gives the active set (N = 30 with the active set's first
/// iterate in front, 100 and, in release, 200 with the Riccati recursion in front): the
/// active set solves every binding step, and a Clarabel controller (sparse form) given the
/// same states applies the same inputs.
#[test]
fn auto_takes_the_active_set_at_long_horizons_with_clarabels_inputs() {
    let horizons: &[usize] = if cfg!(debug_assertions) {
        &[30, 100]
    } else {
        &[30, 100, 200]
    };
    for &n in horizons {
        assert!(Solver::Auto.is_active_set(n), "N = {n}");
        let cfg = |solver| {
            MpcConfig::new(MpcSettings {
                N: n,
                max_current: Some(4.0),
                solver,
                ..Default::default()
            })
            .unwrap()
        };
        let (ours, worst) = loop_against_clarabel(cfg, Solver::Auto);
        let active = ours
            .path
            .iter()
            .filter(|&&p| p == SolvePath::ActiveSet)
            .count();
        assert!(active >= 10, "N = {n}: {active} active-set steps");
        assert!(
            ours.path
                .iter()
                .all(|p| matches!(p, SolvePath::ActiveSet | SolvePath::Unconstrained)),
            "N = {n}: {:?}",
            ours.path
        );
        assert!(ours.status.iter().all(|s| s.is_solved()));
        eprintln!("auto, N = {n}: {active} active-set steps, worst input difference {worst:e}");
        assert!(worst <= 1e-6, "N = {n}: {worst:e}");
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Any state, however far off, ends in a status and an admissible input.
        #[test]
        fn any_state_terminates_with_a_bounded_input(
            n in 1usize..12,
            between in any::<bool>(),
            seed in any::<u64>(),
            scale in prop_oneof![Just(1e-3), Just(1.0), Just(1e3), Just(1e8)],
        ) {
            let mut rng = Rng(seed | 1);
            let cfg = MpcConfig::new(MpcSettings {
                N: n,
                max_current: Some(3.0),
                current_limit_between_samples: between,
                max_du: Some(0.2),
                fast_path: false,
                solver: Solver::ActiveSet,
                ..Default::default()
            }).unwrap();
            let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
            for k in 0..ctrl.n_steps().min(6) {
                let state: Vec<f64> = (0..7).map(|_| scale * rng.range(-1.0, 1.0)).collect();
                let out = ctrl.step(k, &state).unwrap();
                prop_assert!(out.u.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
            }
        }
    }
}
