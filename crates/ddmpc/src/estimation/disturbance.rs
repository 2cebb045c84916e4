//! The integrating disturbances and the rank condition that makes them offset-free.

use nalgebra::{DMatrix, Matrix4x2};

use crate::error::{Error, Result};
use crate::model::stage::LtvModel;
use crate::reference::robot::Reference;

/// One integrating disturbance `d⁺ = d`, named by where it enters the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Disturbance {
    /// Added to wheel `i`'s input (fraction of `U0`): motor parameters, supply voltage.
    Voltage(usize),
    /// External torque on wheel `i`'s axle \[N·m\]: a slope, a towed load, friction.
    WheelTorque(usize),
    /// Added to the chassis' forward speed \[m/s\], in the body frame: wheel radius, gearing.
    BodyVelocity,
    /// Sideways speed of point B \[m/s\], in the body frame: what the forward speed and yaw rate
    /// cannot explain in the position (wheel distances, the chassis' inertia).
    LateralVelocity,
    /// Added to the yaw rate \[rad/s\]: wheel distances, unequal wheels.
    YawRate,
}

/// Order of [`Disturbance`]s in estimates: every kind once.
pub const ALL_DISTURBANCES: [Disturbance; 7] = [
    Disturbance::Voltage(0),
    Disturbance::Voltage(1),
    Disturbance::WheelTorque(0),
    Disturbance::WheelTorque(1),
    Disturbance::BodyVelocity,
    Disturbance::LateralVelocity,
    Disturbance::YawRate,
];

impl Disturbance {
    /// Position in [`ALL_DISTURBANCES`].
    pub fn index(self) -> usize {
        match self {
            Disturbance::Voltage(i) => i.min(1),
            Disturbance::WheelTorque(i) => 2 + i.min(1),
            Disturbance::BodyVelocity => 4,
            Disturbance::LateralVelocity => 5,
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
            Disturbance::BodyVelocity | Disturbance::LateralVelocity => 2,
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

    /// Writes `B_d(k)` column-major (`nx × n_d`) into `out`. The voltage columns are the
    /// stage's own `B(k)`; the body-frame ones rotate with the reference heading at mid-sample
    /// (a constant body-frame error is a constant `d` along any path); the yaw rate also moves
    /// the position by half a sample's turn. They need not be exact: the estimate absorbs the
    /// difference, and the same `B_d` serves the filter and the prediction.
    pub fn fill(&self, model: &LtvModel, reference: &Reference, k: usize, out: &mut [f64]) {
        let (nx, po) = (model.nx, model.pose_offset);
        let t = reference.sample_time_s;
        out.fill(0.0);
        let alpha = 0.5 * (reference.pose(k)[2] + reference.pose(k + 1)[2]);
        let (s, c) = alpha.sin_cos();
        let a = model.a(k);
        for (col, kind) in self.kinds.iter().enumerate() {
            let o = &mut out[col * nx..(col + 1) * nx];
            match *kind {
                Disturbance::Voltage(i) => o.copy_from_slice(&model.b(k)[i * nx..(i + 1) * nx]),
                Disturbance::WheelTorque(i) => {
                    for r in 0..4 {
                        o[r] = self.torque_d[(r, i)];
                    }
                }
                Disturbance::BodyVelocity => {
                    o[po] = c * t;
                    o[po + 1] = s * t;
                }
                Disturbance::LateralVelocity => {
                    o[po] = -s * t;
                    o[po + 1] = c * t;
                }
                Disturbance::YawRate => {
                    let heading_col = (po + 2) * nx;
                    o[po] = 0.5 * t * a[heading_col + po];
                    o[po + 1] = 0.5 * t * a[heading_col + po + 1];
                    o[po + 2] = t;
                }
            }
        }
    }

    /// The detectability condition of offset-free estimation at every stage:
    /// `rank [I − A(k), −B_d(k); C, C_d] = n_x + n_d` with the measured rows `C` and
    /// `C_d = 0` (every disturbance here enters the dynamics). Fails naming the first stage.
    pub fn check_rank(
        &self,
        model: &LtvModel,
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
            self.fill(model, reference, k, &mut bd);
            let a = DMatrix::from_column_slice(nx, nx, model.a(k));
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
