//! The constrained loop's worst step with cold caches: the paper scenario with a 4 A limit,
//! one pass of the loop, a 16 MB buffer written (as other work between two runs of the loop
//! would), then [`Controller::reset`] and the step at `k = 0`, which builds the prediction, the
//! condensed problem and the active set from scratch. Prints the mean step time.
//!
//! Its cache misses, for a 32 KB first level and a 512 KB last level (one core's L1d and L2
//! here): `valgrind --tool=callgrind --cache-sim=yes --D1=32768,8,64 --LL=524288,8,64
//! --toggle-collect='ddmpc::controller::step::<impl ddmpc::controller::Controller>::step'
//! --dump-after='ddmpc::controller::step::<impl ddmpc::controller::Controller>::step'
//! target/release/examples/cold_cache_step 20 2`; dump 65 is the first cold step (`N = 20`:
//! 32 steps of the simulation, 32 of the pass, then `k = 0`).

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;

use ddmpc::{
    simulate, Controller, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
};

/// Writes every entry of `buf`, so the caches hold it instead of the controller.
#[inline(never)]
fn evict(buf: &mut [u64]) -> u64 {
    let mut s = 0;
    for (i, v) in buf.iter_mut().enumerate() {
        *v = v.wrapping_add(i as u64);
        s ^= *v;
    }
    s
}

const USAGE: &str = "cargo run --release --example cold_cache_step -- [N [REPS]]
Steps of the paper scenario with the caches evicted before each (defaults 20 200).";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = cli::args(USAGE, &[], &[], 2).into_iter();
    let n: usize = args.next().unwrap_or_else(|| "20".into()).parse()?;
    let reps: usize = args.next().unwrap_or_else(|| "200".into()).parse()?;
    let cfg = MpcConfig::new(MpcSettings {
        N: n,
        max_current: Some(4.0),
        ..Default::default()
    })?;
    let p = RobotParams::default();
    let run = simulate(p, cfg.clone(), &PaperSCurve, &SimulationOptions::default())?;
    let mut ctrl = Controller::new(p, cfg, &PaperSCurve)?;
    let mut buf = vec![0u64; 1 << 21];
    let (mut acc, mut total, mut mixed) = (0.0, 0.0, 0);
    for _ in 0..reps.max(1) {
        for (k, s) in run.state.iter().enumerate() {
            acc += ctrl.step(k, s)?.u[0];
        }
        mixed ^= evict(&mut buf);
        ctrl.reset();
        let out = ctrl.step(0, &run.state[0])?;
        acc += out.u[0];
        total += out.step_time_us;
        ctrl.reset();
    }
    // printed so neither loop is optimised away
    out::say!(
        "k = 0 after the caches were filled: {:.2} µs per step ({acc}, {mixed})",
        total / reps.max(1) as f64
    );
    Ok(())
}
