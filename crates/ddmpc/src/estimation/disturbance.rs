//! The integrating disturbances and the rank condition that makes them offset-free.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{DMatrix, Matrix4x2};

use super::filter_model::FilterModel;
use crate::error::{Error, Result};
use crate::reference::robot::Reference;
use crate::stages::ltv::LtvModel;

/// One integrating disturbance `d⁺ = d`, named by where it enters the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Disturbance {
    /// Added to wheel `i`'s input (fraction of `U0`): motor parameters, supply voltage.
    Voltage(usize),
    /// External torque on wheel `i`'s axle \[N·m\]: a slope, a towed load, friction.
    WheelTorque(usize),
    /// Relative error of the whole body twist: the chassis moves at `(1 + d)·(v, ω)` of the
    /// model's. Wheel radius and gearing (`r_G`) scale the forward speed and the yaw rate alike,
    /// so on any path that error is this one constant (scaled by the reference speed).
    SpeedGain,
    /// Sideways speed of point B over its forward speed (a side-slip angle, in the body frame):
    /// what the forward speed and yaw rate cannot explain in the position.
    SideSlip,
    /// Added to the yaw rate \[rad/s\]: wheel distances, unequal wheels.
    YawRate,
}

/// Order of [`Disturbance`]s in estimates: every kind once.
pub const ALL_DISTURBANCES: [Disturbance; 7] = [
    Disturbance::Voltage(0),
    Disturbance::Voltage(1),
    Disturbance::WheelTorque(0),
    Disturbance::WheelTorque(1),
    Disturbance::SpeedGain,
    Disturbance::SideSlip,
    Disturbance::YawRate,
];

/// Smallest speed \[m/s\] that scales [`Disturbance::SpeedGain`] and [`Disturbance::SideSlip`]:
/// however slow the reference, their columns keep this length, so the rank condition holds
/// (below it a 20 % gain error moves the robot by less than 2 cm/s).
pub const MIN_GAIN_SPEED: f64 = 0.1;

impl Disturbance {
    /// Position in `ALL_DISTURBANCES`.
    pub fn index(self) -> usize {
        match self {
            Disturbance::Voltage(i) => i.min(1),
            Disturbance::WheelTorque(i) => 2 + i.min(1),
            Disturbance::SpeedGain => 4,
            Disturbance::SideSlip => 5,
            Disturbance::YawRate => 6,
        }
    }

    /// Name in estimates and messages.
    pub fn name(self) -> &'static str {
        crate::estimation::DISTURBANCE_NAMES[self.index()]
    }

    /// Which of the four covariance groups (voltage, torque, velocity, yaw rate) it is in.
    pub(crate) fn noise_group(self) -> usize {
        match self {
            Disturbance::Voltage(_) => 0,
            Disturbance::WheelTorque(_) => 1,
            Disturbance::SpeedGain | Disturbance::SideSlip => 2,
            Disturbance::YawRate => 3,
        }
    }
}

/// How the disturbances enter the stage models: `x̄(k+1) = A x̄ + B ū + c + B_d(k) d`.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceModel {
    /// The disturbances, in the order of the estimate.
    pub kinds: Vec<Disturbance>,
    /// Zero-order hold of the axle torques into `x̄_D` (4×2).
    torque_d: Matrix4x2<f64>,
}

impl DisturbanceModel {
    /// `torque_d` is the load-torque input matrix discretised like `B_D`.
    pub fn new(kinds: Vec<Disturbance>, torque_d: Matrix4x2<f64>) -> Self {
        Self { kinds, torque_d }
    }

    /// Number of disturbances.
    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }

    /// Writes `B_d(k)` column-major (`nx × n_d`) into `out`, from the reference at mid-sample.
    /// The voltage columns are the stage's own `B(k)`. A torque's motor rows are its zero-order
    /// hold; its pose rows are those of the held voltage that moves the wheel speeds the same
    /// way over the sample (after the millisecond electrical transient a voltage acts on the
    /// chassis as a torque does), so a load does not show as a speed error. The kinematic
    /// columns rotate with the reference heading (a body-frame error is a constant `d` along
    /// any path); the speed gain and the side slip scale with the reference speed `v_r`
    /// (at least `MIN_GAIN_SPEED`) and the gain with the yaw rate `ω_r` too, so a wheel-radius
    /// error is one constant while `v_r` and `ω_r` change. A yaw rate also moves the position by
    /// half a sample's turn. They need not be exact: the estimate absorbs the difference, and
    /// the same `B_d` serves the filter and the prediction.
    pub fn fill(&self, model: &LtvModel, reference: &Reference, k: usize, out: &mut [f64]) {
        self.fill_stage((model.a(k), model.b(k)), model, reference, k, out);
    }

    /// [`Self::fill`] on the stage `(A, B)` = `ab` of `model`'s shape (the filter's stage).
    pub(crate) fn fill_stage(
        &self,
        (a, b): (&[f64], &[f64]),
        model: &LtvModel,
        reference: &Reference,
        k: usize,
        out: &mut [f64],
    ) {
        let (nx, po) = (model.nx, model.pose_offset);
        let t = reference.sample_time_s;
        out.fill(0.0);
        let alpha = 0.5 * (reference.pose(k)[2] + reference.pose(k + 1)[2]);
        let (s, c) = alpha.sin_cos();
        let v = 0.5 * (reference.v(k) + reference.v(k + 1));
        let v = v.signum() * v.abs().max(MIN_GAIN_SPEED);
        let omega = 0.5 * (reference.omega(k) + reference.omega(k + 1));
        let heading = &a[(po + 2) * nx..(po + 3) * nx];
        // yaw rate `w` over the sample: the heading moves by `w T`, the position by half of it
        let yaw = |o: &mut [f64], w: f64| {
            o[po] += 0.5 * t * w * heading[po];
            o[po + 1] += 0.5 * t * w * heading[po + 1];
            o[po + 2] += t * w;
        };
        for (col, kind) in self.kinds.iter().enumerate() {
            let o = &mut out[col * nx..(col + 1) * nx];
            match *kind {
                Disturbance::Voltage(i) => o.copy_from_slice(&b[i * nx..(i + 1) * nx]),
                Disturbance::WheelTorque(i) => {
                    for r in 0..4 {
                        o[r] = self.torque_d[(r, i)];
                    }
                    if let Some(u) = self.equivalent_voltage(b, nx, i) {
                        for r in 4..nx {
                            o[r] = b[r] * u[0] + b[nx + r] * u[1];
                        }
                    }
                }
                Disturbance::SpeedGain => {
                    o[po] = c * t * v;
                    o[po + 1] = s * t * v;
                    yaw(o, omega);
                }
                Disturbance::SideSlip => {
                    o[po] = -s * t * v;
                    o[po + 1] = c * t * v;
                }
                Disturbance::YawRate => yaw(o, 1.0),
            }
        }
    }

    /// The held voltage `u` with `B(k)`'s wheel-speed rows times `u` equal to axle torque `i`'s
    /// (its zero-order hold), when those rows are invertible.
    fn equivalent_voltage(&self, b: &[f64], nx: usize, i: usize) -> Option<[f64; 2]> {
        let (b00, b01, b10, b11) = (b[2], b[nx + 2], b[3], b[nx + 3]);
        let det = b00 * b11 - b01 * b10;
        let (t0, t1) = (self.torque_d[(2, i)], self.torque_d[(3, i)]);
        (det.abs() > 1e-12 * (b00 * b00 + b01 * b01 + b10 * b10 + b11 * b11))
            .then(|| [(b11 * t0 - b01 * t1) / det, (b00 * t1 - b10 * t0) / det])
    }

    /// The detectability condition of offset-free estimation at every stage of the filter's
    /// model: `rank [I − A(k), −B_d(k); C, C_d] = n_x + n_d` with the measured rows `C` and
    /// `C_d = 0` (every disturbance here enters the dynamics). Fails naming the first stage.
    pub(crate) fn check_rank(
        &self,
        model: &LtvModel,
        filter: &mut FilterModel,
        reference: &Reference,
        measured_states: &[usize],
        stages: usize,
    ) -> Result<()> {
        let (nx, nd, ny) = (model.nx, self.len(), measured_states.len());
        let mut c = DMatrix::zeros(ny, nx);
        for (row, &i) in measured_states.iter().enumerate() {
            c[(row, i)] = 1.0;
        }
        let cd = DMatrix::zeros(ny, nd);
        let mut bd = vec![0.0; nx * nd];
        for k in 0..stages {
            filter.load(model, k);
            let (a, b) = filter.stage(model, k);
            self.fill_stage((a, b), model, reference, k, &mut bd);
            let a = DMatrix::from_column_slice(nx, nx, a);
            let b = DMatrix::from_column_slice(nx, nd, &bd);
            let rank = offset_free_rank(&(DMatrix::identity(nx, nx) - a), &b, &c, &cd);
            if rank < nx + nd {
                let names: Vec<&str> = self.kinds.iter().map(|d| d.name()).collect();
                return Err(Error::invalid(
                    "offset_free",
                    format!("disturbances [{}]", names.join(", ")),
                    &format!(
                        "not offset-free with {ny} measurements: rank [I-A, -B_d; C, C_d] = \
                         {rank} < n_x + n_d = {} at stage {k}",
                        nx + nd
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// `rank [I − A, −B_d; C, C_d]` by singular values (relative tolerance 1e-10).
pub fn offset_free_rank(
    i_minus_a: &DMatrix<f64>,
    b_d: &DMatrix<f64>,
    c: &DMatrix<f64>,
    c_d: &DMatrix<f64>,
) -> usize {
    let (nx, nd, ny) = (i_minus_a.nrows(), b_d.ncols(), c.nrows());
    let mut m = DMatrix::zeros(nx + ny, nx + nd);
    m.view_mut((0, 0), (nx, nx)).copy_from(i_minus_a);
    m.view_mut((0, nx), (nx, nd)).copy_from(&(-b_d));
    m.view_mut((nx, 0), (ny, nx)).copy_from(c);
    m.view_mut((nx, nx), (ny, nd)).copy_from(c_d);
    let sv = m.singular_values();
    let top = sv.iter().copied().fold(0.0, f64::max);
    sv.iter().filter(|&&s| s > 1e-10 * top.max(1e-300)).count()
}
