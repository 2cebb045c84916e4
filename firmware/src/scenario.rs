//! The runs the firmware makes, shared with the host's test of the same loop: the paper
//! scenario (S-curve, T = 0.1 s) closed on the simulated plant, for N = 5 and 20, the paper and
//! the exact model, and the 4 A current limit at the samples or between them.

use ddmpc::{Controller, ModelKind, MpcConfig, MpcSettings, PaperSCurve, Plant, RobotParams};

/// One run's settings.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub name: &'static str,
    pub horizon: usize,
    pub model: ModelKind,
    pub between_samples: bool,
}

/// Every run, in order.
pub const RUNS: [Run; 8] = [
    run("n5_paper_at", 5, ModelKind::Paper, false),
    run("n5_paper_between", 5, ModelKind::Paper, true),
    run("n5_exact_at", 5, ModelKind::Exact, false),
    run("n5_exact_between", 5, ModelKind::Exact, true),
    run("n20_paper_at", 20, ModelKind::Paper, false),
    run("n20_paper_between", 20, ModelKind::Paper, true),
    run("n20_exact_at", 20, ModelKind::Exact, false),
    run("n20_exact_between", 20, ModelKind::Exact, true),
];

const fn run(name: &'static str, horizon: usize, model: ModelKind, between: bool) -> Run {
    Run {
        name,
        horizon,
        model,
        between_samples: between,
    }
}

/// Plant sub-step \[s\]: 1 ms keeps the chip's run short; the host uses the same.
pub const PLANT_SUBSTEP_S: f64 = 1e-3;

/// The controller and plant of `run`, from the reference's initial state.
pub fn build(run: &Run) -> ddmpc::Result<(Controller, Plant, [f64; 7])> {
    let params = RobotParams::default();
    let cfg = MpcConfig::new(MpcSettings {
        N: run.horizon,
        model: run.model,
        max_current: Some(4.0),
        current_limit_between_samples: run.between_samples,
        ..Default::default()
    })?;
    let plant = Plant::new(&params, cfg.T, PLANT_SUBSTEP_S)?;
    let ctrl = Controller::new(params, cfg, &PaperSCurve)?;
    let x0 = ctrl.reference_state(0)?;
    Ok((ctrl, plant, x0))
}
