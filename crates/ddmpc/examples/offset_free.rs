//! Offset-free tracking against the paper's controller under plant errors, loads and noise:
//! `cargo run --release --example offset_free [-- --kf-state a,b,c,d --kf-disturbance a,b,c,d
//! --kf-measurement a,b,c,d --only circle|s-curve|eight|eight-laps]`. The controller is nominal (exact
//! model, N = 5, the paper's weights); only the plant is perturbed.

mod out;

use ddmpc::robustness::{offset_free_scenarios, rms_after};
use ddmpc::{
    simulate, Circle, FigureEight, Measured, ModelKind, MpcConfig, MpcSettings, PaperSCurve,
    RobotParams, Trajectory,
};

const USAGE: &str = "cargo run --release --example offset_free -- [--kf-state a,b,c,d] \
[--kf-disturbance a,b,c,d] [--kf-measurement a,b,c,d] [--only circle|s-curve|eight|eight-laps]
Prints offset-free tracking against the paper's controller under plant errors, loads and noise.";

fn main() -> Result<(), ddmpc::Error> {
    let p = RobotParams::default();
    let mut base = MpcSettings {
        model: ModelKind::Exact,
        ..Default::default()
    };
    let mut only = String::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut four = || -> [f64; 4] {
            let v: Vec<f64> = args
                .next()
                .unwrap_or_default()
                .split(',')
                .filter_map(|x| x.trim().parse().ok())
                .collect();
            v.try_into().unwrap_or_else(|_| {
                eprintln!("expected 4 comma-separated numbers after {a}");
                std::process::exit(2)
            })
        };
        match a.as_str() {
            "--kf-state" => base.kf_state_noise = four(),
            "--kf-disturbance" => base.kf_disturbance_noise = four(),
            "--kf-measurement" => base.kf_measurement_noise = four(),
            "--only" => only = args.next().unwrap_or_default(),
            "--help" | "-h" => {
                out::say!("{USAGE}");
                return Ok(());
            }
            _ => {
                eprintln!("unknown argument {a:?} (--help for the usage)");
                std::process::exit(2);
            }
        }
    }
    let circle = Circle::new(1.0, 0.5, [0.0, 0.0], 0.0)?.with_duration(60.0)?;
    let eight = FigureEight::new(2.0, 0.8)?;
    let lap = eight.duration_s();
    let eights = FigureEight::new(2.0, 0.8)?.with_duration(3.0 * lap)?;
    let runs: [(&str, &str, &dyn Trajectory, f64); 4] = [
        (
            "circle",
            "circle r = 1 m, 0.5 rad/s, 60 s (RMS over the last 30 s)",
            &circle,
            30.0,
        ),
        ("s-curve", "paper S-curve", &PaperSCurve, 0.0),
        ("eight", "figure eight a = 2 m, 0.8 rad/s", &eight, 0.0),
        (
            "eight-laps",
            "figure eight, 3 laps (RMS over the last lap)",
            &eights,
            2.0 * lap,
        ),
    ];
    out::say!("| trajectory | plant | RMS paper controller [m] | RMS offset-free [m] | offset-free no currents [m] | fallbacks | u range (offset-free) |");
    out::say!("|---|---|---|---|---|---|---|");
    for (key, tname, traj, from_s) in runs {
        if !only.is_empty() && only != key {
            continue;
        }
        for s in offset_free_scenarios(&p) {
            let mut rms = [0.0; 3];
            let mut fallbacks = 0;
            let mut range = (f64::INFINITY, f64::NEG_INFINITY);
            for (i, (offset_free, measured)) in [
                (false, Measured::Full),
                (true, Measured::Full),
                (true, Measured::NoCurrents),
            ]
            .into_iter()
            .enumerate()
            {
                let cfg = MpcConfig::new(MpcSettings {
                    offset_free,
                    measured,
                    ..base.clone()
                })?;
                let r = simulate(p, cfg, traj, &s.options)?;
                rms[i] = rms_after(&r, from_s);
                fallbacks += r.fallback_steps();
                if i == 1 {
                    range = (r.u_min(), r.u_max());
                }
            }
            out::say!(
                "| {tname} | {} | {:.4} | {:.4} | {:.4} | {fallbacks} | [{:.3}, {:.3}] |",
                s.name,
                rms[0],
                rms[1],
                rms[2],
                range.0,
                range.1
            );
        }
    }
    Ok(())
}
