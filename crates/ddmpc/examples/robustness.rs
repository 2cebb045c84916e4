//! Prints the robustness table of the README:
//! `cargo run --release --example robustness [-- --qy 1,10,10 --rdu 10,10 --horizon 5]`.
//! Each model runs without and with offset-free tracking (`offset_free`, full measurement).

use ddmpc::robustness::{run_scenarios, standard_scenarios};
use ddmpc::{ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams};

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
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--qy" => base.Qy = list(args.next()),
            "--rdu" => base.Rdu = list(args.next()),
            "--horizon" => base.N = list::<1>(args.next())[0] as usize,
            _ => {
                eprintln!("unknown argument {a:?}");
                std::process::exit(2);
            }
        }
    }
    println!("| model | offset-free | scenario | RMS error [m] | max error [m] | u range | peak current between samples [A] | fallbacks |");
    println!("|---|---|---|---|---|---|---|---|");
    for (model, offset_free) in [
        (ModelKind::Paper, false),
        (ModelKind::Paper, true),
        (ModelKind::Exact, false),
        (ModelKind::Exact, true),
    ] {
        let cfg = MpcConfig::new(MpcSettings {
            model,
            offset_free,
            ..base.clone()
        })?;
        for (name, r) in run_scenarios(&p, &cfg, &PaperSCurve, &standard_scenarios(&p))? {
            println!(
                "| {} | {} | {name} | {:.4} | {:.4} | [{:.3}, {:.3}] | {:.2} | {} |",
                model.as_str(),
                if offset_free { "yes" } else { "no" },
                r.rms_position_error(),
                r.max_position_error(),
                r.u_min(),
                r.u_max(),
                r.peak_current_between_samples_a,
                r.fallback_steps()
            );
        }
    }
    Ok(())
}
