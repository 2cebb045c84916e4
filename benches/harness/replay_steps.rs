//! Replays the paper scenario's closed-loop states through `Controller::step`, for counting
//! instructions per step (load-independent, unlike wall time):
//! `valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!   target/release/examples/replay_steps CONFIG N REPS [reset]`,
//! CONFIG one of `fast`, `qp`, `binding`, `exact`, `current`, `limit` (the 4 A limit with the
//! default settings, as `benches/compare.py --scenario constrained`), `between` (the same with
//! the limit between the samples too). Subtracting the count of
//! `REPS = 1` from a larger `REPS` leaves the steps alone.

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;

use ddmpc::{
    simulate, Controller, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SimulationOptions,
};

const USAGE: &str = "cargo run --release --example replay_steps -- [CONFIG [N [REPS [reset]]]]
Replays the paper scenario's closed-loop states through Controller::step REPS times, CONFIG one \
of fast, qp, binding, exact, current, limit, between (defaults fast 5 1).";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = cli::args(USAGE, &[], &[], 4).into_iter();
    let which = args.next().unwrap_or_else(|| "fast".into());
    let n: usize = args.next().unwrap_or_else(|| "5".into()).parse()?;
    let reps: usize = args.next().unwrap_or_else(|| "1".into()).parse()?;
    // `reset`: each pass starts from a reset, as `benches/compare.py` does
    let reset = match args.next() {
        None => false,
        Some(a) if a == "reset" => true,
        Some(a) => cli::fail(&format!("the fourth argument is reset, not {a:?}")),
    };
    let d = MpcSettings {
        N: n,
        ..Default::default()
    };
    let settings = match which.as_str() {
        "fast" => d,
        "qp" => MpcSettings {
            fast_path: false,
            ..d
        },
        "binding" => MpcSettings { u_max: 0.8, ..d },
        "exact" => MpcSettings {
            model: ModelKind::Exact,
            ..d
        },
        "current" => MpcSettings {
            max_current: Some(4.0),
            fast_path: false,
            ..d
        },
        "limit" => MpcSettings {
            max_current: Some(4.0),
            ..d
        },
        "between" => MpcSettings {
            max_current: Some(4.0),
            current_limit_between_samples: true,
            ..d
        },
        other => return Err(format!("unknown config {other:?}").into()),
    };
    let cfg = MpcConfig::new(settings)?;
    let p = RobotParams::default();
    let run = simulate(p, cfg.clone(), &PaperSCurve, &SimulationOptions::default())?;
    let mut ctrl = Controller::new(p, cfg, &PaperSCurve)?;
    let mut acc = 0.0;
    for _ in 0..reps {
        if reset {
            ctrl.reset();
        }
        for (k, s) in run.state.iter().enumerate() {
            acc += ctrl.step(k, s)?.u[0];
        }
    }
    // printed so the loop is not optimised away
    out::say!("{acc}");
    Ok(())
}
