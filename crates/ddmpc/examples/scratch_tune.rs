use ddmpc::robustness::{run_table, table_scenarios, table_trajectories};
use ddmpc::{ModelKind, MpcConfig, MpcSettings, RobotParams};
fn four(s: &str) -> [f64; 4] { let v: Vec<f64> = s.split(',').map(|x| x.parse().unwrap()).collect(); v.try_into().unwrap() }
fn main() -> Result<(), ddmpc::Error> {
    let p = RobotParams::default();
    let (tr, sc) = (table_trajectories()?, table_scenarios(&p));
    let args: Vec<String> = std::env::args().skip(1).collect();
    let base0: Vec<_> = [ModelKind::Paper, ModelKind::Exact].iter().map(|&m| run_table(&p, &MpcConfig::new(MpcSettings{model: m, ..Default::default()}).unwrap(), &tr, &sc).unwrap()).collect();
    let mut i = 0;
    while i + 1 < args.len() {
        let (ks, kd) = (four(&args[i]), four(&args[i+1])); i += 2;
        let mut worst = (0.0, String::new()); let mut fails = Vec::new();
        for (mi, m) in [ModelKind::Paper, ModelKind::Exact].iter().enumerate() {
            let of = run_table(&p, &MpcConfig::new(MpcSettings{model: *m, offset_free: true, kf_state_noise: ks, kf_disturbance_noise: kd, ..Default::default()}).unwrap(), &tr, &sc).unwrap();
            for (a, b) in base0[mi].iter().zip(&of) {
                let ratio = b.rms_m / a.rms_m;
                let lim = if a.scenario.starts_with("initial") { 1.2 } else if a.scenario.starts_with("noise, plant") { 1.0/1.5 } else { 1.05 };
                let name = format!("{} {} {}", m.as_str(), a.trajectory, a.scenario);
                if ratio / lim > worst.0 { worst = (ratio / lim, name.clone()); }
                if ratio > lim && a.rms_m > 1e-6 { fails.push(format!("{name}: {:.4}/{:.4}={:.2}", b.rms_m, a.rms_m, ratio)); }
                if b.at_bound > 0.1 { fails.push(format!("{name}: at bound {:.2}", b.at_bound)); }
                if *m == ModelKind::Paper && a.scenario != "nominal" && b.peak_current_a > 1.3 * a.peak_current_a { fails.push(format!("{name}: peak {:.2}/{:.2}", b.peak_current_a, a.peak_current_a)); }
                if a.trajectory == "circle" && (a.scenario.starts_with("plant") || a.scenario.starts_with("load")) && b.rms_m > 0.005 { fails.push(format!("{name}: circle {:.4}", b.rms_m)); }
                if b.fallbacks > 0 { fails.push(format!("{name}: fallbacks")); }
            }
        }
        println!("ks {ks:?} kd {kd:?}: worst {:.3} ({}), {} fails", worst.0, worst.1, fails.len());
        for f in &fails { println!("    {f}"); }
    }
    Ok(())
}
