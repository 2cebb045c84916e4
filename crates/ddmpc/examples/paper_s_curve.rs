//! The paper scenario, printed as one JSON line:
//! `cargo run --release --example paper_s_curve -- [--horizon N] [--max-current A]
//!  [--model paper|exact] [--between-samples] [--max-du D] [--max-wheel-speed W]`

mod out;

use ddmpc::{
    simulate, Formulation, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams,
    SimulationOptions,
};

const USAGE: &str = "cargo run --release --example paper_s_curve -- [--horizon N] \
[--max-current A] [--model paper|exact] [--between-samples] [--intra-points P] [--max-du D] \
[--max-wheel-speed W] [--formulation condensed|sparse] [--no-fast-path]
Runs the paper scenario and prints its metrics as one JSON line.";

fn parse<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
    let v = v.ok_or(format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: cannot parse {v:?}"))
}

fn run() -> Result<(), String> {
    let mut cfg = MpcSettings::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--horizon" => cfg.N = parse(&a, args.next())?,
            "--max-current" => cfg.max_current = Some(parse(&a, args.next())?),
            "--max-du" => cfg.max_du = Some(parse(&a, args.next())?),
            "--max-wheel-speed" => cfg.max_wheel_speed = Some(parse(&a, args.next())?),
            "--between-samples" => cfg.current_limit_between_samples = true,
            "--intra-points" => cfg.intra_sample_points = parse(&a, args.next())?,
            "--formulation" => {
                cfg.formulation =
                    Formulation::parse(&args.next().ok_or("--formulation needs a value")?)
                        .map_err(|e| e.to_string())?
            }
            "--no-fast-path" => cfg.fast_path = false,
            "--model" => {
                cfg.model = ModelKind::parse(&args.next().ok_or("--model needs a value")?)
                    .map_err(|e| e.to_string())?
            }
            "--help" | "-h" => {
                out::say!("{USAGE}");
                return Ok(());
            }
            _ => return Err(format!("unknown argument {a:?} (--help for the usage)")),
        }
    }
    let cfg = MpcConfig::new(cfg).map_err(|e| e.to_string())?;
    let res = simulate(
        RobotParams::default(),
        cfg.clone(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    out::say!(
        "{{\"model\": \"{}\", \"horizon\": {}, \"max_current\": {}, \"rms_position_error_m\": {:.6}, \
         \"max_position_error_m\": {:.6}, \"u_min\": {:.6}, \"u_max\": {:.6}, \"peak_current_a\": {:.4}, \
         \"peak_current_between_samples_a\": {:.4}, \"median_solve_time_us\": {:.1}, \"median_iterations\": {}, \"fallback_steps\": {}}}",
        cfg.model.as_str(),
        cfg.N,
        cfg.max_current.map_or("null".to_string(), |v| v.to_string()),
        res.rms_position_error(),
        res.max_position_error(),
        res.u_min(),
        res.u_max(),
        res.peak_current_at_samples_a(),
        res.peak_current_between_samples_a,
        res.median_solve_time_us(),
        {
            let mut it = res.iterations.clone();
            it.sort_unstable();
            it[it.len() / 2]
        },
        res.fallback_steps(),
    );
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
