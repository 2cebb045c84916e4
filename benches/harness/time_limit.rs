//! How well the active set keeps `time_limit`: the figure eight of `tail_latency` (4 A
//! limit, `T = 0.01 s`, N = 20, active set) on the simulated plant, first without a limit,
//! then with `time_limit` at a fraction of the median solve time of the steps that iterated.
//! Prints, for the limited run, how many steps hit the limit and the quantiles of
//! `solve_time_us / limit` over those steps (split by whether the limit passed in an
//! iteration or in the solve's set-up) and over every step; the rest of a step
//! (`step_time_us − solve_time_us`) is its fixed cost. Run it on an idle machine: a
//! preempted step counts the time it waited.
//!
//! `cargo run --release --example time_limit -- [--fraction 0.5] [--duration 63] [--horizon 20]`

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
mod eight;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;
mod stats;
use stats::quantile;

use ddmpc::{
    Controller, MpcConfig, MpcSettings, Plant, RobotParams, Solver, StepOutput, StepStatus,
};

const USAGE: &str = "cargo run --release --example time_limit -- [--fraction 0.5] \
[--duration 63] [--horizon 20]
How well the active set keeps time_limit on the figure eight with a 4 A limit.";

fn arg(name: &str) -> Option<String> {
    let args = cli::args(USAGE, &["--fraction", "--duration", "--horizon"], &[], 0);
    args.into_iter().skip_while(|a| a != name).nth(1)
}

fn run(config: &MpcConfig, duration_s: f64) -> Result<Vec<StepOutput>, ddmpc::Error> {
    let path = eight::figure_eight(duration_s);
    let params = RobotParams::default();
    let plant = Plant::new(&params, config.T, 1e-3)?;
    let mut ctrl = Controller::new(params, config.clone(), &path)?;
    let mut state = ctrl.reference_state(0)?;
    let mut outs = Vec::with_capacity(ctrl.n_steps());
    for k in 0..ctrl.n_steps() {
        let out = ctrl.step(k, &state)?;
        plant.advance(&mut state, out.u);
        outs.push(out);
    }
    Ok(outs)
}

fn line(what: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    out::say!(
        "{what}: {} steps, p50 {:.2}, p99 {:.2}, max {:.2}",
        v.len(),
        quantile(&v, 0.5),
        quantile(&v, 0.99),
        v.last().copied().unwrap_or(f64::NAN)
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let fraction: f64 = arg("--fraction").map_or(Ok(0.5), |v| v.parse())?;
    let duration_s: f64 = arg("--duration").map_or(Ok(63.0), |v| v.parse())?;
    let horizon: usize = arg("--horizon").map_or(Ok(20), |v| v.parse())?;
    let settings = MpcSettings {
        T: 0.01,
        N: horizon,
        max_current: Some(4.0),
        solver: Solver::ActiveSet,
        ..Default::default()
    };
    let free = run(&MpcConfig::new(settings.clone())?, duration_s)?;
    let mut iterated: Vec<f64> = free
        .iter()
        .filter(|o| o.iterations > 0)
        .map(|o| o.solve_time_us)
        .collect();
    iterated.sort_by(f64::total_cmp);
    let median_us = quantile(&iterated, 0.5);
    let limit_us = fraction * median_us;
    out::say!(
        "N = {horizon}, {} steps, {} iterated; their median solve {median_us:.2} µs; \
         time_limit {limit_us:.2} µs ({fraction} of it)",
        free.len(),
        iterated.len()
    );
    let limited = run(
        &MpcConfig::new(MpcSettings {
            time_limit: Some(limit_us * 1e-6),
            ..settings
        })?,
        duration_s,
    )?;
    let hit: Vec<&StepOutput> = limited
        .iter()
        .filter(|o| o.status == StepStatus::MaxTime)
        .collect();
    let other = limited
        .iter()
        .filter(|o| !o.status.is_solved() && o.status != StepStatus::MaxTime)
        .count();
    out::say!(
        "with the limit: {} steps hit it (status {}), {other} other fallbacks",
        hit.len(),
        StepStatus::MaxTime.as_str()
    );
    // the limit is checked after the factor, in the warm start and before each iteration:
    // a step whose set-up outlasts it stops before its first iteration
    for (what, iterated) in [("in an iteration", true), ("in the set-up", false)] {
        line(
            &format!("solve time / limit, steps that hit it {what}"),
            hit.iter()
                .filter(|o| (o.iterations > 0) == iterated)
                .map(|o| o.solve_time_us / limit_us)
                .collect(),
        );
    }
    line(
        "solve time / limit, every step",
        limited.iter().map(|o| o.solve_time_us / limit_us).collect(),
    );
    line(
        "fixed cost (step − solve) [µs], steps that hit it",
        hit.iter()
            .map(|o| o.step_time_us - o.solve_time_us)
            .collect(),
    );
    // A 1 ns limit stops every QP step right after the Hessian's factor: the part of a solve
    // no limit can cut, to add to the limit.
    let floor = run(
        &MpcConfig::new(MpcSettings {
            time_limit: Some(1e-9),
            ..settings
        })?,
        duration_s,
    )?;
    let mut floor_us: Vec<f64> = floor
        .iter()
        .filter(|o| o.status == StepStatus::MaxTime)
        .map(|o| o.solve_time_us)
        .collect();
    floor_us.sort_by(f64::total_cmp);
    let floor_p50 = quantile(&floor_us, 0.5);
    out::say!(
        "the factor alone (time_limit 1 ns): {} steps, p50 {floor_p50:.2} µs, p99 {:.2} µs",
        floor_us.len(),
        quantile(&floor_us, 0.99)
    );
    line(
        "solve time / (limit + the factor's p50), steps that hit it",
        hit.iter()
            .map(|o| o.solve_time_us / (limit_us + floor_p50))
            .collect(),
    );
    Ok(())
}
