//! Closed loop: the controller steps on the measured plant state; the plant moves under the
//! held input. Logs every sample.

use crate::config::MpcConfig;
use crate::controller::Controller;
use crate::error::{finite, non_negative, positive, try_vec, Error, Result};
use crate::limits::{InterruptCheck, MAX_SAMPLES};
use crate::model::params::RobotParams;
use crate::model::plant::{Plant, PlantState};
use crate::reference::trajectory::Trajectory;
use crate::solvers::{SolvePath, StepStatus};

/// `floor(t_end / t_s) + 1` samples, refused by name past [`MAX_SAMPLES`] (a float that does
/// not fit a `usize` included).
fn samples_until(field: &str, t_end: f64, t_s: f64) -> Result<usize> {
    let steps = (t_end / t_s + 1e-9).floor();
    if steps.is_nan() || steps >= MAX_SAMPLES as f64 {
        return Err(Error::invalid(
            field,
            crate::error::shown(t_end),
            &format!(
                "needs {steps:e} samples of T = {t_s} s, more than the limit MAX_SAMPLES = \
                 {MAX_SAMPLES}"
            ),
        ));
    }
    Ok(steps as usize + 1)
}

/// Gaussian measurement noise (standard deviations); speeds and currents relative to their value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementNoise {
    /// On `x`, `y` (m).
    pub position_m: f64,
    /// On `α` (rad).
    pub angle_rad: f64,
    /// On the wheel speeds, relative to their value.
    pub relative_speed: f64,
    /// On the currents, relative to their value.
    pub relative_current: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

/// Everything about a run besides the robot, the controller config and the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationOptions {
    /// End time \[s\]; `None` runs the trajectory's duration.
    pub t_end_s: Option<f64>,
    /// The real robot, if it differs from the controller's model.
    pub plant_params: Option<RobotParams>,
    /// Longest plant sub-step \[s\]; the largest current between samples is read on this grid.
    pub plant_substep_s: f64,
    /// Initial pose offset from the reference `[dx, dy, dα]`.
    pub initial_offset: [f64; 3],
    /// Noise on the measured state.
    pub noise: Option<MeasurementNoise>,
    /// Constant external torque on the plant's wheel axles `[τ_L, τ_R]` \[N·m\] (positive drives
    /// forward; a slope is negative). The controller does not know it.
    pub load_torque: [f64; 2],
}

impl Default for SimulationOptions {
    fn default() -> Self {
        Self {
            t_end_s: None,
            plant_params: None,
            plant_substep_s: 1e-4,
            initial_offset: [0.0; 3],
            noise: None,
            load_torque: [0.0; 2],
        }
    }
}

/// The logged run: row `k` is sample `t_k = k T`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationResult {
    /// `t_k = k T` (s).
    pub t: Vec<f64>,
    /// True plant state `[i_L, i_R, ω_L, ω_R, x, y, α]` at `t_k`.
    pub state: Vec<[f64; 7]>,
    /// Input applied over `[t_k, t_k + T)`.
    pub u: Vec<[f64; 2]>,
    /// `[x_r, y_r, α_r]` at `t_k`.
    pub reference: Vec<[f64; 3]>,
    /// Feed-forward `u_D,r(k)`.
    pub u_reference: Vec<[f64; 2]>,
    /// Reference `[v_r, ω_r]` at `t_k`.
    pub velocity_reference: Vec<[f64; 2]>,
    /// QP update and solve time per step (µs).
    pub solve_time_us: Vec<f64>,
    /// Whole step time per step (µs).
    pub step_time_us: Vec<f64>,
    /// Solver iterations per step.
    pub iterations: Vec<u32>,
    /// Solver status per step.
    pub status: Vec<StepStatus>,
    /// Which solver produced each step's input.
    pub path: Vec<SolvePath>,
    /// Largest `|i|` of the plant on its sub-step grid over the whole run \[A\].
    pub peak_current_between_samples_a: f64,
}

impl SimulationResult {
    fn position_errors(&self) -> impl Iterator<Item = f64> + '_ {
        self.state
            .iter()
            .zip(&self.reference)
            .map(|(s, r)| ((s[4] - r[0]).powi(2) + (s[5] - r[1]).powi(2)).sqrt())
    }

    /// RMS distance to the reference point over the run (m).
    pub fn rms_position_error(&self) -> f64 {
        let n = self.state.len().max(1) as f64;
        (self.position_errors().map(|e| e * e).sum::<f64>() / n).sqrt()
    }

    /// Largest distance to the reference point (m).
    pub fn max_position_error(&self) -> f64 {
        self.position_errors().fold(0.0, f64::max)
    }

    /// Largest `|i_L|, |i_R|` at the samples.
    pub fn peak_current_at_samples_a(&self) -> f64 {
        self.state
            .iter()
            .map(|s| s[0].abs().max(s[1].abs()))
            .fold(0.0, f64::max)
    }

    /// Smallest input applied.
    pub fn u_min(&self) -> f64 {
        self.u
            .iter()
            .flatten()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest input applied.
    pub fn u_max(&self) -> f64 {
        self.u
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Median of the per-step QP solve times \[µs\].
    pub fn median_solve_time_us(&self) -> f64 {
        median(&self.solve_time_us)
    }

    /// Steps that applied the fallback input.
    pub fn fallback_steps(&self) -> usize {
        self.status.iter().filter(|s| !s.is_solved()).count()
    }
}

/// Median of `v` (NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// A small deterministic normal generator (xorshift64* + Box–Muller): runs are reproducible.
#[derive(Debug, Clone)]
struct Normal {
    state: u64,
    spare: Option<f64>,
}

impl Normal {
    /// Every seed its own stream: the state is the seed through SplitMix64's finaliser, a
    /// bijection of `u64`, so neighbouring seeds start far apart (xorshift needs a nonzero
    /// state; the one seed that maps to zero takes the finaliser's constant instead).
    fn new(seed: u64) -> Self {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        Self {
            state: if z == 0 { 0x9E37_79B9_7F4A_7C15 } else { z },
            spare: None,
        }
    }

    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let x = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let th = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * th.sin());
        r * th.cos()
    }
}

fn validate_options(o: &SimulationOptions) -> Result<()> {
    if let Some(t) = o.t_end_s {
        positive("t_end", t)?;
    }
    if let Some(p) = &o.plant_params {
        p.validate()?;
    }
    positive("plant_substep", o.plant_substep_s)?;
    for (i, &v) in o.initial_offset.iter().enumerate() {
        finite(&format!("initial_offset[{i}]"), v)?;
    }
    for (i, &v) in o.load_torque.iter().enumerate() {
        finite(&format!("load_torque[{i}]"), v)?;
    }
    if let Some(n) = &o.noise {
        non_negative("noise.position", n.position_m)?;
        non_negative("noise.angle", n.angle_rad)?;
        non_negative("noise.relative_speed", n.relative_speed)?;
        non_negative("noise.relative_current", n.relative_current)?;
    }
    Ok(())
}

/// Runs the closed loop from the reference's initial state (plus `initial_offset`).
pub fn simulate(
    params: RobotParams,
    config: MpcConfig,
    trajectory: &dyn Trajectory,
    options: &SimulationOptions,
) -> Result<SimulationResult> {
    simulate_with(params, config, trajectory, options, &mut || false)
}

/// [`simulate`], calling `interrupted` about every [`crate::INTERRUPT_CHECK_INTERVAL`]: when it
/// returns true the run stops with [`Error::Interrupted`]. A run longer than [`MAX_SAMPLES`]
/// is refused before anything is allocated.
pub fn simulate_with(
    params: RobotParams,
    config: MpcConfig,
    trajectory: &dyn Trajectory,
    options: &SimulationOptions,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<SimulationResult> {
    validate_options(options)?;
    // a controller that declares no sensor noise gets the simulated one
    let config = match options.noise {
        Some(n) if config.measurement_noise == [0.0; 4] => config.with(|s| {
            s.measurement_noise = [
                n.position_m,
                n.angle_rad,
                n.relative_speed,
                n.relative_current,
            ]
        })?,
        _ => config,
    };
    let t_s = config.T;
    // the controller's set-up does not depend on the run's length
    let mut ctrl = Controller::new(params, config, trajectory)?;
    let n_rows = match options.t_end_s {
        None if trajectory.duration_s() == f64::INFINITY => {
            return Err(Error::invalid(
                "t_end",
                "None",
                "is needed for a trajectory without end",
            ))
        }
        None => samples_until("t_end", trajectory.duration_s(), t_s).map_err(|_| {
            Error::invalid(
                "t_end",
                "None",
                &format!(
                    "the trajectory's duration {} s needs more than the limit MAX_SAMPLES = \
                     {MAX_SAMPLES} samples of T = {t_s} s; pass a shorter t_end",
                    crate::error::shown(trajectory.duration_s())
                ),
            )
        })?,
        Some(t_end) => {
            let n = samples_until("t_end", t_end, t_s)?;
            if n > ctrl.n_steps() {
                return Err(Error::invalid(
                    "t_end",
                    t_end,
                    &format!(
                        "beyond the trajectory's duration {}",
                        trajectory.duration_s()
                    ),
                ));
            }
            n
        }
    };
    let plant = Plant::new(
        options.plant_params.as_ref().unwrap_or(&params),
        t_s,
        options.plant_substep_s,
    )?
    .with_load_torque(options.load_torque)?;
    let measured_idx = ctrl.config().measured.plant_indices();
    let mut y = [0.0; 7];
    let mut state: PlantState = ctrl.reference_state(0)?;
    for (s, off) in state[4..].iter_mut().zip(options.initial_offset) {
        *s += off;
    }
    let mut rng = options.noise.map(|n| (n, Normal::new(n.seed)));
    let log = "simulation log";
    let mut out = SimulationResult {
        t: try_vec(log, n_rows)?,
        state: try_vec(log, n_rows)?,
        u: try_vec(log, n_rows)?,
        reference: try_vec(log, n_rows)?,
        u_reference: try_vec(log, n_rows)?,
        velocity_reference: try_vec(log, n_rows)?,
        solve_time_us: try_vec(log, n_rows)?,
        step_time_us: try_vec(log, n_rows)?,
        iterations: try_vec(log, n_rows)?,
        status: try_vec(log, n_rows)?,
        path: try_vec(log, n_rows)?,
        peak_current_between_samples_a: state[0].abs().max(state[1].abs()),
    };
    let mut check = InterruptCheck::new();
    for k in 0..n_rows {
        check.check(k, interrupted)?;
        let mut measured = state;
        if let Some((n, g)) = rng.as_mut() {
            measured[0] += n.relative_current * state[0].abs() * g.sample();
            measured[1] += n.relative_current * state[1].abs() * g.sample();
            measured[2] += n.relative_speed * state[2].abs() * g.sample();
            measured[3] += n.relative_speed * state[3].abs() * g.sample();
            measured[4] += n.position_m * g.sample();
            measured[5] += n.position_m * g.sample();
            measured[6] += n.angle_rad * g.sample();
        }
        for (o, &i) in y.iter_mut().zip(measured_idx) {
            *o = measured[i];
        }
        let step = ctrl.step(k, &y[..measured_idx.len()])?;
        out.t.push(k as f64 * t_s);
        out.state.push(state);
        out.u.push(step.u);
        // the window the step read holds sample k
        let r = ctrl.reference();
        let u_r = r.u_d(k);
        out.reference.push(r.pose(k));
        out.u_reference.push([u_r[0], u_r[1]]);
        out.velocity_reference.push([r.v(k), r.omega(k)]);
        out.solve_time_us.push(step.solve_time_us);
        out.step_time_us.push(step.step_time_us);
        out.iterations.push(step.iterations);
        out.status.push(step.status);
        out.path.push(step.path);
        let ext = plant.advance(&mut state, step.u);
        if k + 1 < n_rows {
            out.peak_current_between_samples_a = out
                .peak_current_between_samples_a
                .max(ext.max_abs_current_a);
        }
        if state.iter().any(|v| !v.is_finite()) {
            return Err(Error::PlantDiverged {
                step: k,
                t_s: (k + 1) as f64 * t_s,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbouring_seeds_give_independent_noise() {
        // the old seeding (`seed ^ C | 1`) gave seeds 2k and 2k + 1 the same stream
        for seed in 0..2000u64 {
            let (mut a, mut b) = (Normal::new(seed), Normal::new(seed + 1));
            let xa: Vec<f64> = (0..64).map(|_| a.sample()).collect();
            let xb: Vec<f64> = (0..64).map(|_| b.sample()).collect();
            assert!(
                xa.iter().zip(&xb).all(|(u, v)| u != v),
                "seeds {seed}, {}",
                seed + 1
            );
            // and uncorrelated: |r| of 64 normal pairs is below 0.5 with overwhelming odds
            let r: f64 = xa.iter().zip(&xb).map(|(u, v)| u * v).sum::<f64>()
                / (xa.iter().map(|u| u * u).sum::<f64>() * xb.iter().map(|v| v * v).sum::<f64>())
                    .sqrt();
            assert!(r.abs() < 0.5, "seeds {seed}, {}: correlation {r}", seed + 1);
        }
        for seed in [0, u64::MAX, 0x9E37_79B9_7F4A_7C15u64.wrapping_neg()] {
            let mut g = Normal::new(seed);
            assert!(
                (0..100).map(|_| g.sample()).all(f64::is_finite),
                "seed {seed}"
            );
        }
    }
}
