//! Tail latency of the closed loop: a figure eight repeated for 999 s at `T = 0.01 s`
//! (99 900 steps) with a 4 A current limit that binds on every lap, on the simulated plant.
//! Prints the step-time percentiles over all steps and over the constrained ones (the fast
//! path declined), the share of each solver path and the iteration histogram.
//!
//! `cargo run --release --example tail_latency -- --solver active_set --horizon 20 [--between]
//! [--passes R] [--duration S]`
//!
//! `--duration S` runs `S` seconds of the figure eight instead of 999 (a lap is 6.3 s): the
//! long horizons, whose steps take milliseconds, on a lap or two.
//!
//! The loop is deterministic (the same plant states, so the same work at every step), so with
//! `--passes R` it runs `R` times with a new controller each time and also reports, per step,
//! the fastest of the `R` passes: a stall of the host hits one pass at one step, not every
//! pass at the same step, so these figures are the steps' own costs without the host's
//! interruptions. The first pass alone gives the wall-clock figures.

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
mod eight;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;
mod stats;
use stats::quantile;

use ddmpc::{Controller, MpcConfig, MpcSettings, Plant, RobotParams, SolvePath, Solver};

const USAGE: &str = "cargo run --release --example tail_latency -- \
[--solver active_set|clarabel|auto] [--horizon 20] [--between] [--passes R] [--duration S]
Step-time quantiles on the figure eight with a 4 A limit.";

fn arg(name: &str) -> Option<String> {
    let args = cli::args(
        USAGE,
        &["--solver", "--horizon", "--passes", "--duration"],
        &["--between"],
        0,
    );
    args.into_iter().skip_while(|a| a != name).nth(1)
}

fn report(what: &str, times: &mut [f64]) {
    times.sort_by(f64::total_cmp);
    let p50 = quantile(times, 0.5);
    let p999 = quantile(times, 0.999);
    let max = times.last().copied().unwrap_or(f64::NAN);
    out::say!(
        "{what}: {} steps, p50 {p50:.1} µs, p99 {:.1} µs, p99.9 {p999:.1} µs, max {max:.1} µs \
         (p99.9/p50 {:.2}, max/p50 {:.2})",
        times.len(),
        quantile(times, 0.99),
        p999 / p50,
        max / p50,
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let solver = Solver::parse(&arg("--solver").unwrap_or_else(|| "active_set".into()))?;
    let horizon: usize = arg("--horizon").map_or(Ok(20), |v| v.parse())?;
    let between = std::env::args().any(|a| a == "--between");
    let passes: usize = arg("--passes").map_or(Ok(1), |v| v.parse())?;
    if passes == 0 {
        return Err("--passes must be at least 1".into());
    }
    let duration_s: f64 = arg("--duration").map_or(Ok(999.0), |v| v.parse())?;
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(
            format!("--duration must be a positive number of seconds, got {duration_s}").into(),
        );
    }
    let config = MpcConfig::new(MpcSettings {
        T: 0.01,
        N: horizon,
        max_current: Some(4.0),
        current_limit_between_samples: between,
        solver,
        ..Default::default()
    })?;
    let path = eight::figure_eight(duration_s);
    let params = RobotParams::default();
    let plant = Plant::new(&params, config.T, 1e-3)?;
    let mut all: Vec<f64> = Vec::new();
    let mut fastest: Vec<f64> = Vec::new();
    let mut constrained_at: Vec<bool> = Vec::new();
    let mut histogram = std::collections::BTreeMap::<u32, usize>::new();
    let mut paths = std::collections::BTreeMap::<&str, usize>::new();
    let mut unsolved = 0usize;
    let mut peak_a = 0.0f64;
    let mut n = 0;
    for pass in 0..passes {
        let mut ctrl = Controller::new(params, config.clone(), &path)?;
        let mut state = ctrl.reference_state(0)?;
        n = ctrl.n_steps();
        if pass == 0 {
            all.reserve(n);
            fastest.reserve(n);
            constrained_at.reserve(n);
        }
        for k in 0..n {
            let out = ctrl.step(k, &state)?;
            if pass == 0 {
                all.push(out.step_time_us);
                fastest.push(out.step_time_us);
                *paths.entry(out.path.as_str()).or_default() += 1;
                let c = out.path != SolvePath::Unconstrained;
                constrained_at.push(c);
                if c {
                    *histogram.entry(out.iterations).or_default() += 1;
                }
                unsolved += usize::from(!out.status.is_solved());
            } else {
                fastest[k] = fastest[k].min(out.step_time_us);
            }
            plant.advance(&mut state, out.u);
            if pass == 0 {
                peak_a = peak_a.max(state[0].abs()).max(state[1].abs());
            }
        }
    }
    let mut constrained: Vec<f64> = all
        .iter()
        .zip(&constrained_at)
        .filter_map(|(&t, &c)| c.then_some(t))
        .collect();
    out::say!(
        "solver {}, N = {horizon}, limit {} samples, T = {} s: {n} steps, {unsolved} not solved, \
         peak current at the samples {peak_a:.2} A",
        solver.as_str(),
        if between { "at and between" } else { "at" },
        config.T
    );
    out::say!("paths: {paths:?}");
    report("all steps", &mut all);
    report("constrained steps", &mut constrained);
    if passes > 1 {
        let mut own: Vec<f64> = fastest
            .iter()
            .zip(&constrained_at)
            .filter_map(|(&t, &c)| c.then_some(t))
            .collect();
        report(
            &format!("all steps, fastest of {passes} passes"),
            &mut fastest,
        );
        report(
            &format!("constrained steps, fastest of {passes} passes"),
            &mut own,
        );
    }
    out::say!("iterations per constrained step (iterations: steps): {histogram:?}");
    Ok(())
}
