//! State and disturbance estimation for offset-free tracking: integrating disturbances on the
//! stage models and a time-varying Kalman filter along the reference.
//!
//! # Disturbance model
//! The real robot differs from the model in its motors (resistance, torque constant), its
//! chassis (mass, inertia, friction), its kinematics (wheel radius, wheel distances) and in
//! loads (a slope, a towed cart). Each of these, held constant along a steady motion, acts as
//! a constant offset somewhere in the model, and offset-free theory asks for as many
//! integrating disturbances as measurements, each detectable. With every state measured
//! (7 values) they are:
//! - two **voltage** offsets, added to `u` through the stage's own `B(k)`: the motors' errors;
//! - two **axle torques**, through the zero-order hold of
//!   [`load_torque_matrix`](crate::model::dynamics::load_torque_matrix): loads and the
//!   chassis' errors. With the voltages they span every constant offset of the four motor
//!   states, so the measured currents and speeds leave no residual. The pose moves under a
//!   torque within the sample as under the voltage that turns the wheels alike, so a load
//!   is not mistaken for a kinematic error;
//! - three **kinematic** errors in the body frame, which no motor offset can explain once the
//!   wheel speeds are measured: a **speed gain** on the whole twist `(v, ω)`, a **side slip**
//!   (lateral over forward speed) and a **yaw-rate** offset. A wheel-radius or gearing error
//!   (`r_G`) scales the forward speed and the yaw rate alike, so it is a gain, and on a path
//!   whose speed and turn rate change all the time (an S-curve, a figure eight) an additive
//!   velocity offset would have to follow `v(t)` and `ω(t)` with a lag. Scaled by the
//!   reference's `v_r` and `ω_r`, the gain is one constant on every path, which an
//!   integrator holds. A wheel-distance error scales the yaw rate alone; it stays an additive
//!   integrator, which is constant on a circle and follows elsewhere: a yaw gain of its own
//!   would vanish wherever `ω_r = 0`, and the pose has room for three independent columns
//!   only. These three are independent whenever the forward component is nonzero, which the
//!   floor [`MIN_GAIN_SPEED`](disturbance::MIN_GAIN_SPEED) on the scaling speed keeps however
//!   slow the reference.
//!
//! Without the currents (5 values: wheel speeds and pose) the torques are dropped: they and
//! the voltages are not distinguishable from the speeds alone.
//! [`DisturbanceModel::check_rank`] checks `rank [I − A(k), −B_d(k); C, C_d] = n_x + n_d` at
//! every stage when the controller is built. With `n_d` equal to the number of measurements
//! the filter's steady state has zero innovation, so the estimated pose is the measured one
//! and the controller's zero predicted error is zero true error.
//!
//! # Filter
//! A Kalman filter on `[x̄; d]`: the stage models `x̄(k+1) = A(k) x̄ + B(k) ū + c(k) + B_d(k) d`,
//! `d(k+1) = d(k)`, driven by the input deviation actually applied, with the measured
//! deviations from the reference (heading wrapped). For the paper model `A(k)`, `B(k)` are
//! eq (20)'s without its one-step velocity delay in the pose rows ([`filter_model`] says
//! why: on eq (20) itself the filter reads every change of speed as a yaw-rate disturbance,
//! and the loop diverges). The filter ([`augmented`]) works on the blocks: the disturbance
//! rows of the transition are an identity and the measurement picks states, so a step costs
//! a fraction of the dense filter's products and allocates nothing.
//!
//! # Tuning
//! `Q` comes from `kf_state_noise` and `kf_disturbance_noise` (per-sample random walks),
//! `P0` of the disturbances is 100 samples of their walk. `R(k)` is the floor
//! `kf_measurement_noise` plus the sensors' noise the user declares (`measurement_noise`, the
//! shape of the simulation's `MeasurementNoise`; `simulate` declares its own noise when the
//! config declares none): absolute on the pose, relative to the reference's currents and
//! speeds at `k` (the gain must not depend on the noisy measurement itself). A Kalman gain
//! depends only on the ratios of `Q`, `P0` and `R`, so the defaults are one tuning scaled
//! down as a whole until the floor is a tenth of a typical sensor's noise: without declared
//! noise the filter is as fast as that tuning.
//!
//! Declared noise on the pose also slows the disturbances' walks, by the floor's share of
//! the pose noise (`floor / √(floor² + declared²)`, the smaller of position and heading;
//! 0.1 for 1 cm and 0.01 rad). A random walk's steady-state estimation error grows about as
//! `√(σ_walk σ_meas)`, so this keeps it at the noise-free value: the disturbances are not fed
//! by the noise, while the prior `P0` (what a disturbance may be before any data) stays as
//! it is and a real offset is still learnt at the start. The walks were chosen by a grid over
//! the robustness table (`robustness::table_scenarios`), on the worst ratio to the run
//! without offset-free: the kinematic walks slow enough that the paper model's nominal figure
//! eight no longer follows its own discretisation error (the speed gain at 0.002 took it to
//! 1.75×), fast enough that the exact model's noisy S-curve under ±20 % still gains 1.5×.
//!
//! # Sensor faults
//! Before each update the filter gates every measured value on its normalised innovation
//! `|e_i| / √S_ii` (`S = H P Hᵀ + R` of the prior): beyond `innovation_gate` the value takes
//! no part in the update, which is then the one of the other values alone, and the step's
//! [`Estimate::rejected`] says so. One glitch (1e300 m, 10 m) is dropped and the estimate
//! stays where the other sensors and the model put it. Each value keeps a level, one up
//! per rejection and one down per value taken in; from the third level on each level doubles
//! its gate, up to 10⁶× the setting, so a jump the robot really made is taken in three samples
//! later and a value no state could produce never. A fresh start (the first step, after `reset`, or after a skipped `k`) has
//! no prior but the reference: there each value is gated against the reference state with
//! [`FRESH_START_SCALE`], so by default a start up to 5 A, 50 rad/s, 5 m or 1 rad off the
//! reference is taken as the robot's, and one beyond is dropped (held at the reference) and the
//! next step starts afresh: from its own values, taken whatever they are, whether the first was
//! a glitch or the robot really started further off. With the default 100σ and the default
//! tuning no run of the robustness table rejects anything, and a 1 cm noise that was not
//! declared sits near 7σ.
//!
//! # Use in the MPC
//! The estimate replaces the measured `x̄(k)` in `x_p(k)`, and `B_d(k+j) d̂` is added to the
//! affine term of every horizon stage (`StepData::extra_affine`), so the prediction, every
//! constraint on predicted states and the fast path's check see it. The fallback applies the
//! feed-forward corrected by the estimated voltage offset.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

pub(crate) mod augmented;
pub(crate) mod disturbance;
pub(crate) mod filter_model;
pub(crate) mod kalman;
mod step;

use nalgebra::{DMatrix, DVector, Matrix2x4};

use crate::config::{Measured, MpcConfig};
use crate::error::Result;
use crate::reference::robot::Reference;
use crate::stages::ltv::LtvModel;
use augmented::AugmentedFilter;
use disturbance::{Disturbance, DisturbanceModel, ALL_DISTURBANCES};
use filter_model::FilterModel;

/// What the estimator holds after a step: the plant state and the disturbances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// `[i_L, i_R, ω_L, ω_R, x, y, α]`.
    pub state: [f64; 7],
    /// `[voltage_L, voltage_R, torque_L, torque_R, speed_gain, side_slip, yaw_rate]`
    /// (fraction of `U0`, N·m, relative, relative, rad/s); zero where the model has none.
    pub disturbance: [f64; 7],
    /// Which measured values of `[i_L, i_R, ω_L, ω_R, x, y, α]` the innovation gate
    /// rejected at this step (`MpcConfig::innovation_gate`); false where not measured.
    pub rejected: [bool; 7],
}

/// The standard deviation a fresh start gates each measured value with, against the reference
/// state: currents \[A\], wheel speeds \[rad/s\], position \[m\], heading \[rad\]. Times the
/// default gate: 5 A, 50 rad/s, 5 m, 1 rad.
pub const FRESH_START_SCALE: [f64; 4] = [0.05, 0.5, 0.05, 0.01];

/// Names of [`Estimate::disturbance`]'s entries.
pub const DISTURBANCE_NAMES: [&str; 7] = [
    "voltage_L",
    "voltage_R",
    "torque_L",
    "torque_R",
    "speed_gain",
    "side_slip",
    "yaw_rate",
];

#[derive(Debug, Clone)]
struct Snapshot {
    k: Option<usize>,
    x: DVector<f64>,
    p: DMatrix<f64>,
    /// Per measured value: whether this step rejected it.
    rejected: Vec<bool>,
    /// Per measured value: the gate's level, one up for each rejection and one down for each
    /// value taken in, so a gate widened by a run of rejections narrows again only as fast.
    gate_level: Vec<u32>,
}

/// The estimator of one controller.
#[derive(Debug, Clone)]
pub struct Estimator {
    /// Model state of each measured value.
    measured_states: Vec<usize>,
    /// Index of the heading among the measured values.
    heading: usize,
    disturbances: DisturbanceModel,
    nx: usize,
    pose_offset: usize,
    horizon: usize,
    c_d: Matrix2x4<f64>,
    q: DMatrix<f64>,
    p0: DMatrix<f64>,
    /// Per measurement row: the variance that does not change (the floor and the declared
    /// absolute noise), and the declared relative noise with the reference state it scales.
    r_fixed: Vec<f64>,
    r_relative: Vec<(f64, usize)>,
    filter: AugmentedFilter,
    /// The stage the filter runs on (the paper model's without its velocity delay).
    filter_model: FilterModel,
    /// `MpcConfig::innovation_gate`.
    gate: Option<f64>,
    /// Work buffers of the gate: normalised innovations, rows skipped.
    nis: Vec<f64>,
    skip: Vec<bool>,
    /// Whether the last step was a fresh start that rejected a value.
    fresh_start_rejected: bool,
    /// Work buffers of a step: `[x̄; d]`, its covariance (column-major), the innovation,
    /// `B ū + c` and `B_d` (column-major) of one stage.
    z: Vec<f64>,
    p: Vec<f64>,
    e: Vec<f64>,
    w: Vec<f64>,
    b_d: Vec<f64>,
    last: Snapshot,
    before_last: Snapshot,
    extra_affine: Vec<f64>,
}

/// The disturbances for `offset_free` and `measured` (see the module docs).
pub fn default_disturbances(offset_free: bool, measured: Measured) -> Vec<Disturbance> {
    match (offset_free, measured) {
        (false, _) => Vec::new(),
        (true, Measured::Full) => ALL_DISTURBANCES.to_vec(),
        // the axle torques cannot be told apart from the voltages without the currents
        (true, Measured::NoCurrents) => ALL_DISTURBANCES
            .into_iter()
            .filter(|d| !matches!(d, Disturbance::WheelTorque(_)))
            .collect(),
    }
}

impl Estimator {
    /// Checks the rank condition on every stage of `model` and sets the covariances.
    pub fn new(
        config: &MpcConfig,
        model: &LtvModel,
        reference: &Reference,
        c_d: Matrix2x4<f64>,
        disturbances: DisturbanceModel,
    ) -> Result<Self> {
        let (nx, po) = (model.nx, model.pose_offset);
        let measured = config.measured;
        let measured_states: Vec<usize> = measured
            .plant_indices()
            .iter()
            .map(|&i| if i < 4 { i } else { po + i - 4 })
            .collect();
        let ny = measured_states.len();
        let mut filter_model = FilterModel::new(model);
        disturbances.check_rank(
            model,
            &mut filter_model,
            reference,
            &measured_states,
            model.n_stages(),
        )?;
        let nd = disturbances.len();
        let nz = nx + nd;
        let [s_cur, s_speed, s_pos, s_head] = config.kf_state_noise;
        let [m_cur, m_speed, m_pos, m_head] = config.kf_measurement_noise;
        // the paper model's delayed velocities are chassis speeds: wheel-speed noise through C_D
        let s_vel = s_speed * c_d[(0, 2)].abs();
        let state_sigma = |i: usize| match i {
            0 | 1 => s_cur,
            2 | 3 => s_speed,
            i if i == po + 2 => s_head,
            i if i >= po => s_pos,
            _ => s_vel,
        };
        let meas_sigma = |i: usize| match i {
            0 | 1 => m_cur,
            2 | 3 => m_speed,
            i if i == po + 2 => m_head,
            _ => m_pos,
        };
        let mut q = DMatrix::zeros(nz, nz);
        let mut p0 = DMatrix::zeros(nz, nz);
        for i in 0..nx {
            q[(i, i)] = state_sigma(i).powi(2);
            p0[(i, i)] = if measured_states.contains(&i) {
                meas_sigma(i).powi(2)
            } else {
                (10.0 * state_sigma(i)).powi(2)
            };
        }
        // declared pose noise slows the walks by the floor's share of it, so the disturbance
        // estimate's steady-state error (about √(σ_walk σ_meas)) stays the noise-free one; the
        // prior, what a disturbance may be before any data, does not depend on the sensors
        let [n_pos, n_head, n_speed, n_cur] = config.measurement_noise;
        let share = |floor: f64, declared: f64| floor / floor.hypot(declared);
        let walk_scale = share(m_pos, n_pos).min(share(m_head, n_head));
        for (j, d) in disturbances.kinds.iter().enumerate() {
            let s = config.kf_disturbance_noise[d.noise_group()];
            q[(nx + j, nx + j)] = (walk_scale * s).powi(2);
            // 100 samples' walk: with the defaults 1.5 U0, 1.5 N·m, 5 %, 0.65 rad/s
            p0[(nx + j, nx + j)] = (100.0 * s).powi(2);
        }
        // the declared sensor noise: absolute on the pose, relative on speeds and currents
        let declared = |i: usize| match i {
            0 | 1 => (0.0, n_cur),
            2 | 3 => (0.0, n_speed),
            i if i == po + 2 => (n_head, 0.0),
            _ => (n_pos, 0.0),
        };
        let r_fixed: Vec<f64> = measured_states
            .iter()
            .map(|&i| meas_sigma(i).powi(2) + declared(i).0.powi(2))
            .collect();
        let r_relative: Vec<(f64, usize)> = measured_states
            .iter()
            .map(|&i| (declared(i).1, i))
            .collect();
        let filter = AugmentedFilter::new(
            nx,
            measured_states.clone(),
            q.diagonal().as_slice().to_vec(),
            r_fixed.clone(),
        );
        let snapshot = || Snapshot {
            k: None,
            x: DVector::zeros(nz),
            p: DMatrix::zeros(nz, nz),
            rejected: vec![false; ny],
            gate_level: vec![0; ny],
        };
        Ok(Self {
            heading: ny - 1,
            measured_states,
            nx,
            pose_offset: po,
            horizon: config.N,
            c_d,
            q,
            p0,
            r_fixed,
            r_relative,
            filter,
            filter_model,
            gate: config.innovation_gate,
            nis: vec![0.0; ny],
            skip: vec![false; ny],
            fresh_start_rejected: false,
            z: vec![0.0; nz],
            p: vec![0.0; nz * nz],
            e: vec![0.0; ny],
            w: vec![0.0; nx],
            b_d: vec![0.0; nx * nd],
            last: snapshot(),
            before_last: snapshot(),
            extra_affine: vec![0.0; config.N * nx],
            disturbances,
        })
    }

    /// Number of values a step measures.
    pub fn n_measured(&self) -> usize {
        self.measured_states.len()
    }

    /// Forgets the past: the next step starts from its measurement.
    pub fn reset(&mut self) {
        self.last.k = None;
        self.before_last.k = None;
        self.fresh_start_rejected = false;
    }

    /// `R(k)`: the fixed variances plus the relative noise of the reference's speeds and
    /// currents at `k` (the plant's are near them; the filter's gain must not depend on the
    /// noisy measurement itself).
    fn load_measurement_noise(&mut self, reference: &Reference, k: usize) {
        let x_r = reference.x_d(k);
        let r = self.filter.measurement_variance_mut();
        for ((o, &fixed), &(rel, i)) in r.iter_mut().zip(&self.r_fixed).zip(&self.r_relative) {
            *o = if rel > 0.0 {
                fixed + (rel * x_r[i]).powi(2)
            } else {
                fixed
            };
        }
    }

    /// The filter's stage `k`, its `B_d` and `w = B ū + c`: with its `A`, the transition
    /// `F = [[A, B_d], [0, I]]`, `[w; 0]`.
    fn load_transition(&mut self, model: &LtvModel, reference: &Reference, k: usize, du: [f64; 2]) {
        let nx = self.nx;
        self.filter_model.load(model, k);
        let (a, b) = self.filter_model.stage(model, k);
        self.disturbances
            .fill_stage((a, b), model, reference, k, &mut self.b_d);
        let c = model.c(k);
        for r in 0..nx {
            self.w[r] = c[r] + b[r] * du[0] + b[nx + r] * du[1];
        }
    }

    /// The estimated deviation `x̄(k)` of the last step.
    pub fn state_deviation(&self) -> &[f64] {
        &self.last.x.as_slice()[..self.nx]
    }

    /// `B_d(k+j) d̂` for `j = 0..N`, as [`crate::problem::StepData::extra_affine`] takes it.
    pub fn extra_affine(&self) -> &[f64] {
        &self.extra_affine
    }

    /// The estimated voltage offset `[d_L, d_R]` (zero when not estimated).
    pub fn voltage(&self) -> [f64; 2] {
        let mut v = [0.0; 2];
        for (j, d) in self.disturbances.kinds.iter().enumerate() {
            if let Disturbance::Voltage(i) = *d {
                v[i] = self.last.x[self.nx + j];
            }
        }
        v
    }

    /// The last step's estimate in plant terms, with the reference of step `k` added back.
    pub fn estimate(&self, reference: &Reference, k: usize) -> Estimate {
        let x = &self.last.x;
        let po = self.pose_offset;
        let (xr, pr) = (reference.x_d(k), reference.pose(k));
        let mut state = [0.0; 7];
        for i in 0..4 {
            state[i] = xr[i] + x[i];
        }
        for i in 0..3 {
            state[4 + i] = pr[i] + x[po + i];
        }
        let mut disturbance = [0.0; 7];
        for (j, d) in self.disturbances.kinds.iter().enumerate() {
            disturbance[d.index()] = x[self.nx + j];
        }
        let mut rejected = [false; 7];
        for (&s, &r) in self.measured_states.iter().zip(&self.last.rejected) {
            rejected[if s < 4 { s } else { 4 + s - po }] = r;
        }
        Estimate {
            state,
            disturbance,
            rejected,
        }
    }

    /// The filter's covariance after the last step.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.last.p
    }

    /// `(F, w)` of stage `k` under the input deviation `du`, `Q`, `H`, `R` of the update at
    /// `k + 1` and `P0`, as the filter uses them (allocates; for checks against other
    /// implementations).
    #[allow(clippy::type_complexity)]
    pub fn matrices(
        &mut self,
        model: &LtvModel,
        reference: &Reference,
        k: usize,
        du: [f64; 2],
    ) -> (
        DMatrix<f64>,
        DVector<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
    ) {
        self.load_transition(model, reference, k, du);
        let a = self.filter_model.stage(model, k).0.to_vec();
        let (nx, nz) = (self.nx, self.z.len());
        let mut f = DMatrix::identity(nz, nz);
        f.view_mut((0, 0), (nx, nx)).copy_from_slice(&a);
        f.view_mut((0, nx), (nx, nz - nx))
            .copy_from_slice(&self.b_d);
        let mut w = DVector::zeros(nz);
        w.rows_mut(0, nx).copy_from_slice(&self.w);
        let mut h = DMatrix::zeros(self.e.len(), nz);
        for (row, &i) in self.measured_states.iter().enumerate() {
            h[(row, i)] = 1.0;
        }
        self.load_measurement_noise(reference, k + 1);
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(
            self.filter.measurement_variance_mut(),
        ));
        (f, w, self.q.clone(), h, r, self.p0.clone())
    }
}
