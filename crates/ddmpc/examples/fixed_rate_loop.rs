//! A firmware-style fixed-rate loop: every `T` the controller reads the state, computes the two
//! motor voltages and hands them on; here a simulated plant stands in for the motors.
//! `cargo run --release --example fixed_rate_loop [-- --speedup 10]`
//!
//! Everything is built before the loop; inside it `step` allocates nothing. Once the input is
//! handed on, `prepare` builds the next step's prediction, Hessian and factor while the loop
//! waits for its next sample (the preparation phase of a real-time iteration), so the next
//! `step` (the time from the measurement to the input) does only the measured part.

use std::time::{Duration, Instant};

mod cli;
mod out;

use ddmpc::{Controller, MpcConfig, PaperSCurve, Plant, RobotParams};

const USAGE: &str = "cargo run --release --example fixed_rate_loop -- [--speedup 10]
A firmware-style fixed-rate loop on a simulated plant, faster than real time by the speedup.";

fn main() -> Result<(), ddmpc::Error> {
    // Run faster than real time by this factor (1 = real time).
    let speedup = cli::args(USAGE, &["--speedup"], &[], 0)
        .into_iter()
        .skip_while(|a| a != "--speedup")
        .nth(1)
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(10.0)
        .max(1e-3);
    let params = RobotParams::default();
    let config = MpcConfig::default();
    let t_s = config.T;
    let mut ctrl = Controller::new(params, config, &PaperSCurve)?;
    let plant = Plant::new(&params, t_s, 1e-4)?;
    let mut state = ctrl.reference_state(0)?;

    let period = Duration::from_secs_f64(t_s / speedup);
    let mut deadline = Instant::now() + period;
    let (mut worst_us, mut misses) = (0.0f64, 0usize);
    for k in 0..ctrl.n_steps() {
        let out = ctrl.step(k, &state)?;
        worst_us = worst_us.max(out.step_time_us);
        // a real loop would write out.u to the motor drivers here
        plant.advance(&mut state, out.u);
        if k + 1 < ctrl.n_steps() {
            ctrl.prepare(k + 1)?;
        }
        let now = Instant::now();
        if now > deadline {
            misses += 1;
        } else {
            std::thread::sleep(deadline - now);
        }
        deadline += period;
        if k % 8 == 0 {
            out::say!(
                "k = {k:2}  u = [{:.3}, {:.3}]  {}  {:.0} µs",
                out.u[0],
                out.u[1],
                out.status.as_str(),
                out.step_time_us
            );
        }
    }
    // the window of the last step reaches a horizon past it, so sample n_steps is there
    let r = ctrl.reference().pose(ctrl.n_steps());
    let err = ((state[4] - r[0]).powi(2) + (state[5] - r[1]).powi(2)).sqrt();
    out::say!("{} steps at {:.1} ms: worst step {worst_us:.0} µs, {misses} missed deadlines; final error {err:.4} m",
        ctrl.n_steps(), period.as_secs_f64() * 1e3);
    Ok(())
}
