//! The constraints of the MPC problem, eq (26) and the limits beyond the paper, described once.
//!
//! Every row is a linear function of the prediction at one stage `j` of the horizon:
//! `z(k+j) = c · x_p(k+j) + d · Δu(k+j) + o(k+j)`, bounded `lower ≤ z ≤ upper`, where `x_p` is the
//! incremental state of eq (23), `Δu` the increment of that stage and `o` the reference's part
//! (for example `u_D,r(k+j)` for an input bound). Each QP form (condensed, sparse), the fast
//! path's feasibility check and every solver read these rows; none writes a row of its own.
//! Soft rows carry one slack per row, shared over the horizon and penalised exactly (linearly,
//! plus a tiny quadratic term that keeps the QP strictly convex).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::config::MpcConfig;
use crate::error::Result;
use crate::model::dynamics::ContinuousModel;
use crate::model::intra_sample::intra_sample_response;
use crate::reference::robot::Reference;
use crate::stages::ltv::{LtvModel, NU};

/// Quadratic weight on each slack, so `P` stays positive definite in the slack block.
pub(crate) const SLACK_QUADRATIC: f64 = 1e-6;

/// What a family of rows bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bounded {
    /// The absolute inputs `u(k+j) = u_D,r(k+j) + ū(k+j)`, eq (26); hard.
    Input,
    /// The input change `u(k+j) − u(k+j−1)`; hard.
    InputRate,
    /// The motor currents at the predicted samples; soft.
    CurrentAtSamples,
    /// The motor currents at instants inside each sample; soft.
    CurrentBetweenSamples,
    /// The motor shaft speeds at the predicted samples; soft.
    WheelSpeed,
    /// The absolute predicted pose `[x, y, α]`, eq (26); soft.
    Output,
}

impl Bounded {
    /// Short name, for messages and tests.
    pub fn as_str(self) -> &'static str {
        match self {
            Bounded::Input => "input",
            Bounded::InputRate => "input_rate",
            Bounded::CurrentAtSamples => "current",
            Bounded::CurrentBetweenSamples => "current_between_samples",
            Bounded::WheelSpeed => "wheel_speed",
            Bounded::Output => "output",
        }
    }
}

/// The reference's part `o(k+j)` of a row's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Offset {
    /// `u_D,r(k+j)[i]`.
    InputReference(usize),
    /// `u_D,r(k+j)[i] − u_D,r(k+j−1)[i]`; none is known before `k = 0`.
    InputReferenceChange(usize),
    /// `x_D,r(k+j)[i]`.
    StateReference(usize),
    /// `pose_r(k+j)[i]`.
    PoseReference(usize),
    /// `e · x_D,r(k+j) + g · u_D,r(k+j)`: the reference robot's current inside the sample.
    IntraSample { e: [f64; 4], g: [f64; 2] },
}

/// One bounded quantity of a family (the same at every stage of the family).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RowSpec {
    /// `c`, one entry per component of `x_p`.
    pub coeffs: Vec<f64>,
    /// `d`, on the increment of the same stage.
    pub du: [f64; 2],
    pub offset: Offset,
    pub lower: f64,
    pub upper: f64,
}

/// Rows of one kind over stages `first_stage..=last_stage`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Family {
    pub bounded: Bounded,
    pub specs: Vec<RowSpec>,
    pub first_stage: usize,
    pub last_stage: usize,
    pub soft: bool,
}

/// One row of the problem: a side (upper or lower) of a quantity at a stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    pub family: usize,
    pub spec: usize,
    pub stage: usize,
    /// `+1` for `z ≤ upper`, `−1` for `−z ≤ −lower`.
    pub sign: f64,
    /// The slack of a soft row.
    pub slack: Option<usize>,
}

/// Every constraint row of the problem, in the order all QP forms use.
#[derive(Debug, Clone)]
pub struct ConstraintSet {
    pub(crate) horizon: usize,
    pub(crate) nx: usize,
    pub(crate) families: Vec<Family>,
    pub(crate) rows: Vec<Row>,
    pub(crate) n_slack: usize,
    /// Linear weight of each slack.
    pub(crate) slack_weight: f64,
}

impl ConstraintSet {
    /// The rows the config asks for, on the stage models' incremental state.
    pub fn new(config: &MpcConfig, model: &LtvModel, continuous: &ContinuousModel) -> Result<Self> {
        let (n, nx, np) = (config.N, model.nx, model.np());
        let unit = |i: usize| {
            let mut c = vec![0.0; np];
            c[i] = 1.0;
            c
        };
        let mut families = Vec::new();
        // eq (26): u(k+j) = u_D,r(k+j) + ū(k+j−1) + Δu(k+j), ū(k+j−1) the last block of x_p(j)
        families.push(Family {
            bounded: Bounded::Input,
            specs: (0..NU)
                .map(|i| RowSpec {
                    coeffs: unit(nx + i),
                    du: unit_du(i),
                    offset: Offset::InputReference(i),
                    lower: config.u_min,
                    upper: config.u_max,
                })
                .collect(),
            first_stage: 0,
            last_stage: n - 1,
            soft: false,
        });
        if let Some(d) = config.max_du {
            families.push(Family {
                bounded: Bounded::InputRate,
                specs: (0..NU)
                    .map(|i| RowSpec {
                        coeffs: vec![0.0; np],
                        du: unit_du(i),
                        offset: Offset::InputReferenceChange(i),
                        lower: -d,
                        upper: d,
                    })
                    .collect(),
                first_stage: 0,
                last_stage: n - 1,
                soft: false,
            });
        }
        let state_family = |bounded, first: usize, limit: f64| Family {
            bounded,
            specs: (first..first + 2)
                .map(|i| RowSpec {
                    coeffs: unit(i),
                    du: [0.0; 2],
                    offset: Offset::StateReference(i),
                    lower: -limit,
                    upper: limit,
                })
                .collect(),
            first_stage: 1,
            last_stage: n,
            soft: true,
        };
        if let Some(i_max) = config.max_current {
            families.push(state_family(Bounded::CurrentAtSamples, 0, i_max));
            if config.current_limit_between_samples {
                // i(t_k + τ) = E(τ) x_D(t_k) + Γ(τ) u(k), u(k) = u_D,r + ū(k−1) + Δu(k)
                let mut specs = Vec::new();
                for (e, g) in
                    intra_sample_response(continuous, config.T, config.intra_sample_points)?
                {
                    for i in 0..2 {
                        let mut coeffs = vec![0.0; np];
                        coeffs[..4].copy_from_slice(&e[i]);
                        coeffs[nx..nx + 2].copy_from_slice(&g[i]);
                        specs.push(RowSpec {
                            coeffs,
                            du: g[i],
                            offset: Offset::IntraSample { e: e[i], g: g[i] },
                            lower: -i_max,
                            upper: i_max,
                        });
                    }
                }
                families.push(Family {
                    bounded: Bounded::CurrentBetweenSamples,
                    specs,
                    first_stage: 0,
                    last_stage: n - 1,
                    soft: true,
                });
            }
        }
        if let Some(w_max) = config.max_wheel_speed {
            families.push(state_family(Bounded::WheelSpeed, 2, w_max));
        }
        if config
            .output_min
            .iter()
            .chain(&config.output_max)
            .any(|v| v.is_finite())
        {
            let po = model.pose_offset;
            families.push(Family {
                bounded: Bounded::Output,
                specs: (0..3)
                    .map(|r| RowSpec {
                        coeffs: unit(po + r),
                        du: [0.0; 2],
                        offset: Offset::PoseReference(r),
                        lower: config.output_min[r],
                        upper: config.output_max[r],
                    })
                    .collect(),
                first_stage: 1,
                last_stage: n,
                soft: true,
            });
        }
        Ok(Self::from_families(
            n,
            nx,
            families,
            config.soft_constraint_weight,
        ))
    }

    /// Lays out the rows: hard families stage by stage, then each soft quantity over its
    /// stages with its own slack. Sides with an infinite bound and rows that depend on nothing
    /// to optimise (stage 0 without an increment) are left out.
    fn from_families(horizon: usize, nx: usize, families: Vec<Family>, slack_weight: f64) -> Self {
        let mut rows = Vec::new();
        let mut n_slack = 0;
        let sides = |spec: &RowSpec| {
            [(1.0, spec.upper), (-1.0, -spec.lower)]
                .into_iter()
                .filter(|(_, b)| b.is_finite())
        };
        let last = |f: &Family| f.last_stage.min(horizon);
        // a row at stage 0 without an increment is fixed by the measurement
        let free = |spec: &RowSpec, stage: usize| {
            stage == 0 && !(stage < horizon && spec.du.iter().any(|&d| d != 0.0))
        };
        for (fi, fam) in families.iter().enumerate().filter(|(_, f)| !f.soft) {
            for stage in fam.first_stage..=last(fam) {
                for (si, spec) in fam.specs.iter().enumerate() {
                    if free(spec, stage) {
                        continue;
                    }
                    for (sign, _) in sides(spec) {
                        rows.push(Row {
                            family: fi,
                            spec: si,
                            stage,
                            sign,
                            slack: None,
                        });
                    }
                }
            }
        }
        for (fi, fam) in families.iter().enumerate().filter(|(_, f)| f.soft) {
            for (si, spec) in fam.specs.iter().enumerate() {
                let slack = n_slack;
                n_slack += 1;
                for stage in fam.first_stage..=last(fam) {
                    if free(spec, stage) {
                        continue;
                    }
                    for (sign, _) in sides(spec) {
                        rows.push(Row {
                            family: fi,
                            spec: si,
                            stage,
                            sign,
                            slack: Some(slack),
                        });
                    }
                }
            }
        }
        Self {
            horizon,
            nx,
            families,
            rows,
            n_slack,
            slack_weight,
        }
    }

    /// Number of rows (not counting the slacks' own `s ≥ 0`).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Number of slacks (one per soft quantity).
    pub fn n_slack(&self) -> usize {
        self.n_slack
    }

    /// What row `r` bounds.
    pub fn bounded(&self, r: usize) -> Bounded {
        self.families[self.rows[r].family].bounded
    }

    /// Stage `j` of row `r`.
    pub fn stage(&self, r: usize) -> usize {
        self.rows[r].stage
    }

    pub(crate) fn spec(&self, row: &Row) -> &RowSpec {
        &self.families[row.family].specs[row.spec]
    }

    /// The structural columns of `U` that row `row` depends on in the condensed form, where
    /// `x_p(j) = S_j U + F_j`: every earlier increment reaches the model states, but the
    /// input block `ū` of `x_p` only sums the increments of its own input (eq 23).
    pub(crate) fn condensed_columns(&self, row: &Row, out: &mut Vec<usize>) {
        out.clear();
        let spec = self.spec(row);
        let j = row.stage;
        if spec.coeffs[..self.nx].iter().any(|&c| c != 0.0) {
            out.extend(0..NU * j);
        } else {
            for s in 0..j {
                for i in 0..NU {
                    if spec.coeffs[self.nx + i] != 0.0 {
                        out.push(NU * s + i);
                    }
                }
            }
            out.sort_unstable();
        }
        if j < self.horizon {
            for i in 0..NU {
                if spec.du[i] != 0.0 {
                    out.push(NU * j + i);
                }
            }
        }
    }

    /// `o(k+j)` of row `row` at step `k`.
    pub(crate) fn offset(&self, row: &Row, reference: &Reference, k: usize) -> f64 {
        let idx = k + row.stage;
        match self.spec(row).offset {
            Offset::InputReference(i) => reference.u_d(idx)[i],
            Offset::InputReferenceChange(i) => reference_input_change(reference, idx, i),
            Offset::StateReference(i) => reference.x_d(idx)[i],
            Offset::PoseReference(i) => reference.pose(idx)[i],
            Offset::IntraSample { e, g } => {
                let x = reference.x_d(idx);
                let u = reference.u_d(idx);
                e[0] * x[0] + e[1] * x[1] + e[2] * x[2] + e[3] * x[3] + g[0] * u[0] + g[1] * u[1]
            }
        }
    }

    /// The bound of row `row` in `≤` form: `sign · z ≤ bound`.
    pub(crate) fn bound(&self, row: &Row) -> f64 {
        let spec = self.spec(row);
        if row.sign > 0.0 {
            spec.upper
        } else {
            -spec.lower
        }
    }

    /// Right-hand side of row `row` once the parts of `z` that are fixed at step `k` are moved
    /// over: `sign · (c·x_p + d·Δu) − s ≤ bound − sign · (fixed + o(k+j))`.
    pub(crate) fn rhs(&self, row: &Row, reference: &Reference, k: usize, fixed: f64) -> f64 {
        self.bound(row) - row.sign * (fixed + self.offset(row, reference, k))
    }

    /// How far row `r` is violated (`> 0`) at the given `x_p(k+j)` and `Δu(k+j)` with a zero
    /// slack: `sign · z − bound`.
    pub fn violation(
        &self,
        r: usize,
        reference: &Reference,
        k: usize,
        xp: &[f64],
        du: [f64; 2],
    ) -> f64 {
        let row = &self.rows[r];
        let z = self.value(row, reference, k, xp, du);
        row.sign * z - self.bound(row)
    }

    /// `z(k+j) = c · x_p + d · Δu + o(k+j)`.
    pub(crate) fn value(
        &self,
        row: &Row,
        reference: &Reference,
        k: usize,
        xp: &[f64],
        du: [f64; 2],
    ) -> f64 {
        let spec = self.spec(row);
        let cx: f64 = spec.coeffs.iter().zip(xp).map(|(a, b)| a * b).sum();
        cx + spec.du[0] * du[0] + spec.du[1] * du[1] + self.offset(row, reference, k)
    }
}

fn unit_du(i: usize) -> [f64; 2] {
    let mut d = [0.0; 2];
    d[i] = 1.0;
    d
}

/// `u_r(k) − u_r(k−1)` for input `i`, the reference's part of a voltage change; none is known
/// before the reference's first sample (`k = 0`).
pub(crate) fn reference_input_change(reference: &Reference, k: usize, i: usize) -> f64 {
    if k >= 1 && reference.contains(k - 1) {
        reference.u_d(k)[i] - reference.u_d(k - 1)[i]
    } else {
        0.0
    }
}
