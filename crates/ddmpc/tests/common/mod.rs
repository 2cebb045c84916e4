#![allow(dead_code)]
//! Helpers shared by the integration tests.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{internals, Controller, MpcConfig, Plant, RobotParams, StepOutput, Trajectory};
use nalgebra::SVector;

/// A controller in closed loop with a plant: each step measures the plant's state, steps the
/// controller and advances the plant one sample under the input.
pub struct ClosedLoop {
    pub ctrl: Controller,
    pub plant: Plant,
    /// The plant's `[i_L, i_R, ω_L, ω_R, x, y, α]`.
    pub state: [f64; 7],
}

impl ClosedLoop {
    /// `ctrl` on `plant`, started at the reference state of step 0.
    pub fn new(ctrl: Controller, plant: Plant) -> Self {
        let state = ctrl.reference_state(0).unwrap();
        Self { ctrl, plant, state }
    }

    /// The controller of `params` and `cfg` on `traj`, on the plant of the same robot
    /// (sub-steps of `dt_s`).
    pub fn nominal(params: RobotParams, cfg: &MpcConfig, traj: &dyn Trajectory, dt_s: f64) -> Self {
        let plant = Plant::new(&params, cfg.T, dt_s).unwrap();
        Self::new(Controller::new(params, cfg.clone(), traj).unwrap(), plant)
    }

    /// Step `k` on the values of the state the controller measures, then the plant's sample.
    pub fn step(&mut self, k: usize) -> StepOutput {
        self.step_by(|ctrl, y| ctrl.step(k, y))
    }

    /// [`Self::step`] with the controller's step made by `control` from the measured values
    /// (to count its allocations or to corrupt a measurement).
    pub fn step_by(
        &mut self,
        control: impl FnOnce(&mut Controller, &[f64]) -> ddmpc::Result<StepOutput>,
    ) -> StepOutput {
        let idx = self.ctrl.config().measured.plant_indices();
        let mut y = [0.0; 7];
        for (o, &i) in y.iter_mut().zip(idx) {
            *o = self.state[i];
        }
        let out = control(&mut self.ctrl, &y[..idx.len()]).unwrap();
        self.plant.advance(&mut self.state, out.u);
        out
    }
}

/// The distance \[m\] of the position in `state` from the controller's reference at step `k`.
pub fn position_error(ctrl: &Controller, state: &[f64; 7], k: usize) -> f64 {
    let r = ctrl.reference_state(k).unwrap();
    (state[4] - r[4]).hypot(state[5] - r[5])
}

/// Deterministic uniform numbers for the tests (xorshift64*).
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform in `0..k` (`k ≥ 1`).
    pub fn below(&mut self, k: usize) -> usize {
        ((self.uniform() * k as f64) as usize).min(k - 1)
    }

    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Every parameter scaled by a random factor in [0.5, 2].
    pub fn params(&mut self) -> RobotParams {
        let mut p = RobotParams::default();
        for (name, v) in RobotParams::default().values() {
            let f = self.range(0.5, 2.0);
            p.set(name, v * f).unwrap();
        }
        p
    }
}

pub fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

/// The exact model's stages `ks` against central differences of the nonlinear plant (0.02 ms
/// sub-steps) at the reference robot, and its drift against where the plant lands: the worst
/// entry as a fraction of its tolerance (`1e-6` relative on the motors' drift, `1e-7` m on the
/// pose's, `1e-5` relative on the derivatives). Also checks the drift is real (millimetres).
pub fn stages_against_plant(
    p: &RobotParams,
    cfg: &MpcConfig,
    traj: &dyn Trajectory,
    ks: &[usize],
) -> f64 {
    let n = ks.iter().max().copied().unwrap_or(0) + 2;
    let (r, model) = internals::precomputed(p, cfg, traj, n).unwrap();
    let plant = Plant::new(p, cfg.T, 2e-5).unwrap();
    assert_eq!(model.nx, 7);
    let mut worst: f64 = 0.0;
    for &k in ks {
        // deviation after one sample from reference state + dx with input u_r + du
        let next = |dx: [f64; 7], du: [f64; 2]| {
            let (xr, q) = (r.x_d(k), r.pose(k));
            let mut s = [
                xr[0] + dx[0],
                xr[1] + dx[1],
                xr[2] + dx[2],
                xr[3] + dx[3],
                q[0] + dx[4],
                q[1] + dx[5],
                q[2] + dx[6],
            ];
            plant.advance(&mut s, [r.u_d(k)[0] + du[0], r.u_d(k)[1] + du[1]]);
            let (xr1, q1) = (r.x_d(k + 1), r.pose(k + 1));
            let mut out = [0.0; 7];
            for i in 0..4 {
                out[i] = s[i] - xr1[i];
            }
            for i in 0..3 {
                out[4 + i] = s[4 + i] - q1[i];
            }
            out
        };
        let c = model.c(k);
        let zero = next([0.0; 7], [0.0; 2]);
        for i in 0..7 {
            let tol = if i < 4 {
                1e-6 * (1.0 + r.x_d(k + 1).abs().max())
            } else {
                1e-7
            };
            let e = (zero[i] - c[i]).abs() / tol;
            if e > worst && std::env::var("DDMPC_PROBE").is_ok() {
                println!("k {k} drift[{i}]: plant {} model {} ({e})", zero[i], c[i]);
            }
            worst = worst.max(e);
        }
        // the drift is real (the paper model ignores it): millimetres per sample
        assert!(c[4].abs() + c[5].abs() > 1e-5, "k = {k}: drift {c:?}");
        let scales = [0.01, 0.01, 1.0, 1.0, 1e-3, 1e-3, 1e-3];
        for col in 0..9 {
            let (mut dp, mut dm) = ([0.0; 7], [0.0; 7]);
            let (mut up, mut um) = ([0.0; 2], [0.0; 2]);
            let eps = if col < 7 { scales[col] } else { 1e-3 };
            if col < 7 {
                dp[col] = eps;
                dm[col] = -eps;
            } else {
                up[col - 7] = eps;
                um[col - 7] = -eps;
            }
            let (fp, fm) = (next(dp, up), next(dm, um));
            for i in 0..7 {
                let fd = (fp[i] - fm[i]) / (2.0 * eps);
                let m = if col < 7 {
                    model.a(k)[col * 7 + i]
                } else {
                    model.b(k)[(col - 7) * 7 + i]
                };
                let e = (fd - m).abs() / (1e-5 * (1.0 + m.abs()));
                if e > worst && std::env::var("DDMPC_PROBE").is_ok() {
                    println!("k {k} d[{i}]/d[{col}]: fd {fd} model {m} ({e})");
                }
                worst = worst.max(e);
            }
        }
    }
    worst
}

/// Classical RK4 on the seven plant states from `s0` over `t` seconds in steps of about 10 µs:
/// the independent integration the plant tests compare with.
pub fn rk4_fine(s0: [f64; 7], t: f64, f: impl Fn(&SVector<f64, 7>) -> SVector<f64, 7>) -> [f64; 7] {
    let n = (t / 1e-5).round() as usize;
    let h = t / n as f64;
    let mut s = SVector::<f64, 7>::from_column_slice(&s0);
    for _ in 0..n {
        let k1 = f(&s);
        let k2 = f(&(s + 0.5 * h * k1));
        let k3 = f(&(s + 0.5 * h * k2));
        let k4 = f(&(s + h * k3));
        s += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    let mut out = [0.0; 7];
    out.copy_from_slice(s.as_slice());
    out
}
