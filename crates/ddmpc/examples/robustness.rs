//! Prints the robustness table of docs/robustness.md:
//! `cargo run --release --example robustness [-- --qy 1,10,10 --rdu 10,10 --horizon 5
//! --kf-state-noise a,b,c,d --kf-disturbance-noise a,b,c,d --model paper|exact]`.
//! Both models, each without and with offset-free tracking, on the S-curve, the circle (RMS
//! over the last 30 s) and the figure eight (RMS over its last lap); the controller is nominal
//! and only the plant and the measurements are perturbed. Where a column has two entries they
//! are without / with offset-free.

mod out;

use ddmpc::robustness::{run_table, table_scenarios, table_trajectories, TableRow};
use ddmpc::{ModelKind, MpcConfig, MpcSettings, RobotParams};

const USAGE: &str = "cargo run --release --example robustness -- [--qy 1,10,10] [--rdu 10,10] \
[--horizon 5] [--kf-state-noise a,b,c,d] [--kf-disturbance-noise a,b,c,d] \
[--kf-measurement-noise a,b,c,d] [--model paper|exact]";

fn list<const M: usize>(v: Option<String>) -> [f64; M] {
    let vals: Vec<f64> = v
        .unwrap_or_default()
        .split(',')
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    let mut out = [0.0; M];
    if vals.len() != M {
        eprintln!("expected {M} comma-separated numbers");
        std::process::exit(2);
    }
    out.copy_from_slice(&vals);
    out
}

fn main() -> Result<(), ddmpc::Error> {
    let p = RobotParams::default();
    let mut base = MpcSettings::default();
    let mut models = vec![ModelKind::Paper, ModelKind::Exact];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--qy" => base.Qy = list(args.next()),
            "--rdu" => base.Rdu = list(args.next()),
            "--horizon" => base.N = list::<1>(args.next())[0] as usize,
            "--kf-state-noise" => base.kf_state_noise = list(args.next()),
            "--kf-disturbance-noise" => base.kf_disturbance_noise = list(args.next()),
            "--kf-measurement-noise" => base.kf_measurement_noise = list(args.next()),
            "--model" => {
                models = match args.next().as_deref() {
                    Some("paper") => vec![ModelKind::Paper],
                    Some("exact") => vec![ModelKind::Exact],
                    other => {
                        eprintln!("--model takes paper or exact, not {other:?}");
                        std::process::exit(2);
                    }
                }
            }
            "--help" | "-h" => {
                out::say!("{}", USAGE);
                return Ok(());
            }
            _ => {
                eprintln!("unknown argument {a:?} (--help for the usage)");
                std::process::exit(2);
            }
        }
    }
    let (trajectories, scenarios) = (table_trajectories()?, table_scenarios(&p));
    let run = |model, offset_free| -> Result<Vec<TableRow>, ddmpc::Error> {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            offset_free,
            ..base.clone()
        })?;
        run_table(&p, &cfg, &trajectories, &scenarios)
    };
    out::say!(
        "| trajectory | scenario | model | RMS [m] | RMS offset-free [m] | ratio | u range | at a \
         bound | peak current between samples [A] | fallbacks |"
    );
    out::say!("|---|---|---|---|---|---|---|---|---|---|");
    for &model in &models {
        let (plain, of) = (run(model, false)?, run(model, true)?);
        for (a, b) in plain.iter().zip(&of) {
            out::say!(
                "| {} | {} | {} | {:.4} | {:.4} | {:.2} | [{:.2}, {:.2}] / [{:.2}, {:.2}] | {:.0} % / {:.0} % | \
                 {:.2} / {:.2} | {} / {} |",
                a.trajectory,
                a.scenario,
                model.as_str(),
                a.rms_m,
                b.rms_m,
                b.rms_m / a.rms_m.max(1e-300),
                a.u_range[0],
                a.u_range[1],
                b.u_range[0],
                b.u_range[1],
                100.0 * a.at_bound,
                100.0 * b.at_bound,
                a.peak_current_a,
                b.peak_current_a,
                a.fallbacks,
                b.fallbacks
            );
        }
    }
    Ok(())
}
