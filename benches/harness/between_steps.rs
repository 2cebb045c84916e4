//! Steps of a loop with other work between them: the paper scenario's closed-loop states
//! replayed, and before every step a buffer written (as a plant model, a camera frame or a
//! planner would), so each step starts with caches that work has filled. Prints the mean step
//! time over the passes, and over the same loop with nothing between the steps.
//!
//! `cargo run --release --example between_steps -- N MAX_CURRENT_A BUFFER_KB PASSES [between|back]`
//! (`MAX_CURRENT_A` 0 for none). Its cache misses per step, for a 32 KB first level and a
//! 512 KB last level (one core's L1d and L2 here): `valgrind --tool=callgrind --cache-sim=yes
//! --D1=32768,8,64 --I1=32768,8,64 --LL=524288,8,64
//! --toggle-collect='ddmpc::controller::step::<impl ddmpc::controller::Controller>::step'
//! target/release/examples/between_steps 5 4 1024 2 between`.

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;

use ddmpc::{
    simulate, Controller, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
};
use std::time::Instant;

/// Writes every entry of `buf`, so the caches hold it instead of the controller.
#[inline(never)]
fn evict(buf: &mut [u64], k: usize) -> u64 {
    let mut s = 0;
    for (i, v) in buf.iter_mut().enumerate() {
        *v = v.wrapping_add((i ^ k) as u64);
        s ^= *v;
    }
    s
}

const USAGE: &str = "cargo run --release --example between_steps -- [N [MAX_CURRENT_A \
[BUFFER_KB [PASSES [between|back]]]]]
Mean step time of the paper scenario's replayed states, back to back and with a buffer written \
before each step (MAX_CURRENT_A 0 for no limit; defaults 5 4 1024 200).";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = cli::args(USAGE, &[], &[], 5).into_iter();
    let n: usize = args.next().unwrap_or_else(|| "5".into()).parse()?;
    let limit: f64 = args.next().unwrap_or_else(|| "4".into()).parse()?;
    let kb: usize = args.next().unwrap_or_else(|| "1024".into()).parse()?;
    let passes: usize = args.next().unwrap_or_else(|| "200".into()).parse()?;
    // `between` or `back` runs only that loop (for callgrind); both by default
    let only = args.next();
    if let Some(o) = only.as_deref().filter(|o| *o != "between" && *o != "back") {
        cli::fail(&format!("the fifth argument is between or back, not {o:?}"));
    }
    let cfg = MpcConfig::new(MpcSettings {
        N: n,
        max_current: (limit > 0.0).then_some(limit),
        ..Default::default()
    })?;
    let p = RobotParams::default();
    let run = simulate(p, cfg.clone(), &PaperSCurve, &SimulationOptions::default())?;
    let states = &run.state[..run.state.len() - 1];
    let mut ctrl = Controller::new(p, cfg, &PaperSCurve)?;
    let mut buf = vec![0u64; (kb * 1024 / 8).max(1)];
    let (mut acc, mut mixed) = (0.0, 0);
    for between in [false, true] {
        if only.as_deref() == Some(if between { "back" } else { "between" }) {
            continue;
        }
        let (mut total, mut steps) = (0.0, 0);
        let wall = Instant::now();
        for _ in 0..passes.max(1) {
            ctrl.reset();
            for (k, s) in states.iter().enumerate() {
                if between {
                    mixed ^= evict(&mut buf, k);
                }
                let out = ctrl.step(k, s)?;
                acc += out.u[0];
                total += out.step_time_us;
                steps += 1;
            }
        }
        // printed so neither loop is optimised away
        out::say!(
            "{}: {:.2} µs per step over {steps} steps ({:.1} ms in all; {acc}, {mixed})",
            if between {
                "buffer written between steps"
            } else {
                "back to back"
            },
            total / steps as f64,
            wall.elapsed().as_secs_f64() * 1e3,
        );
    }
    Ok(())
}
