//! The rolling window a step reads: the reference robot and its dynamic states at samples
//! `k−1..=k+N`, and the stage models `k−1..k+N−1` (the estimator predicts from the stage before the step), in rings of fixed size. Moving from step `k`
//! to `k + 1` computes one new sample and one new stage, so memory is O(N) whatever the
//! trajectory's duration and a step allocates nothing.
//!
//! The discrete inversion is a recursion (`x_D,r(k+1)` follows from `x_D,r(k)`), so the window
//! keeps its state and extends it forward. A step that jumps back, or more than
//! `memory_steps` ahead, restarts the recursion `memory_steps` samples before it from the
//! continuous model (from sample 0 when that is closer, which replays the forward run exactly):
//! the zero dynamics forget the start by `ρ^memory_steps < 1e−17`, so the result agrees with the
//! forward recursion to rounding, and `α_r` is continuous from the restart on (it may differ from
//! the forward run's by whole turns).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use alloc::sync::Arc;

use crate::config::{ModelKind, MpcConfig};
use crate::error::{Error, Result};
use crate::limits::InterruptCheck;
use crate::model::coupling::CoupledMotors;
use crate::model::discretize::DiscreteModel;
use crate::model::dynamics::{dynamics_matrices, ContinuousModel};
use crate::model::params::RobotParams;
use crate::reference::inversion::Inversion;
use crate::reference::robot::{point_from_path, Reference};
use crate::reference::trajectory::Trajectory;
use crate::stages::builder::StageBuilder;
use crate::stages::exact::ExactStages;
use crate::stages::ltv::LtvModel;

/// What every window of one robot and config is computed with.
#[derive(Debug, Clone)]
pub(crate) struct Parts {
    pub continuous: ContinuousModel,
    pub discrete: DiscreteModel,
    pub inversion: Inversion,
    pub builder: StageBuilder,
}

impl Parts {
    pub fn new(params: &RobotParams, config: &MpcConfig) -> Result<Self> {
        let continuous = dynamics_matrices(params)?;
        let discrete = DiscreteModel::new(&continuous, config.T)?;
        let inversion = Inversion::new(params, &continuous, &discrete)?;
        let coupled = params
            .com_coupling
            .then(|| CoupledMotors::for_model(params, &continuous, config.T))
            .transpose()?;
        let builder = match config.model {
            ModelKind::Paper => StageBuilder::Paper(discrete, coupled),
            ModelKind::Exact => StageBuilder::Exact(ExactStages::new(
                &continuous,
                &discrete.a_d,
                &discrete.b_d,
                config.T,
                coupled,
            )?),
        };
        Ok(Self {
            continuous,
            discrete,
            inversion,
            builder,
        })
    }
}

/// The reference at samples `0..n_samples` and the stage models `0..n_samples − 1`, in rings
/// that hold them all (for inspection and tests: O(n) memory).
pub(crate) fn precomputed(
    params: &RobotParams,
    config: &MpcConfig,
    trajectory: &dyn Trajectory,
    n_samples: usize,
) -> Result<(Reference, LtvModel)> {
    let parts = Parts::new(params, config)?;
    let n_samples = n_samples.max(2);
    let mut r = Reference::with_capacity(config.T, n_samples);
    parts.inversion.restart(&mut r, trajectory, 0)?;
    while r.end() < n_samples {
        parts.inversion.extend(&mut r, trajectory)?;
    }
    let mut m = parts.builder.ring(n_samples - 1);
    for _ in 0..n_samples - 1 {
        parts.builder.push(&mut m, &r)?;
    }
    Ok((r, m))
}

/// The path in force from sample `start` on.
#[derive(Debug, Clone)]
struct Segment {
    start: usize,
    trajectory: Arc<dyn Trajectory>,
}

/// Reference and stage models over the horizon of one step.
#[derive(Debug, Clone)]
pub(crate) struct Window {
    inversion: Inversion,
    builder: StageBuilder,
    horizon: usize,
    /// At most two: the path before the last replacement and the one from it on.
    segments: Vec<Segment>,
    reference: Reference,
    model: LtvModel,
}

impl Window {
    /// An empty window; [`Self::prepare`] fills it.
    pub fn new(
        inversion: Inversion,
        builder: StageBuilder,
        horizon: usize,
        sample_time_s: f64,
        trajectory: Arc<dyn Trajectory>,
    ) -> Self {
        // stages k−1..k+N−1: the estimator predicts from the stage before the step
        let model = builder.ring(horizon + 1);
        Self {
            inversion,
            builder,
            horizon,
            segments: vec![Segment {
                start: 0,
                trajectory,
            }],
            reference: Reference::with_capacity(sample_time_s, horizon + 2),
            model,
        }
    }

    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    pub fn model(&self) -> &LtvModel {
        &self.model
    }

    /// The first step the window can serve: where the older path it keeps begins.
    pub fn first_step(&self) -> usize {
        self.segments[0].start
    }

    fn trajectory_at(segments: &[Segment], k: usize) -> &dyn Trajectory {
        let i = segments.iter().rposition(|s| s.start <= k).unwrap_or(0);
        segments[i].trajectory.as_ref()
    }

    /// Makes samples `k−1..=k+N` (from `k` at the first step) and stages `k..k+N−1` available.
    /// Allocation-free. On an error (a trajectory that stops or turns too fast ahead) the
    /// window holds what it computed before the failing sample.
    pub fn prepare(&mut self, k: usize) -> Result<()> {
        let n = self.horizon;
        let lo = k.saturating_sub(1).max(self.first_step());
        debug_assert!(k >= self.first_step());
        let end = k + n + 1;
        let memory = self.inversion.memory_steps;
        let first_step = self.first_step();
        let r = &mut self.reference;
        let mut restarted = false;
        if r.is_empty() || lo < r.first() || lo > r.end() + memory {
            let start = lo.saturating_sub(memory).max(first_step);
            self.inversion
                .restart(r, Self::trajectory_at(&self.segments, start), start)?;
            restarted = true;
        }
        while r.end() < end {
            let traj = Self::trajectory_at(&self.segments, r.end());
            self.inversion.extend(r, traj)?;
        }
        let m = &mut self.model;
        let next = m.first_stage() + m.n_stages();
        if restarted || m.n_stages() == 0 || lo < m.first_stage() || next < lo {
            m.restart(lo);
        }
        while m.first_stage() + m.n_stages() < k + n {
            self.builder.push(m, r)?;
        }
        Ok(())
    }

    /// Follows `trajectory` from sample `k_start` on; the window then serves step
    /// `next_step ≤ k_start` (the samples before `k_start` stay on the old path). The dynamic
    /// reference continues from the old path's state at `k_start − 1`, so a replacement that
    /// agrees with the old path changes nothing. On an error the window is unchanged.
    pub fn replace(
        &mut self,
        trajectory: Arc<dyn Trajectory>,
        k_start: usize,
        next_step: usize,
    ) -> Result<()> {
        let t_s = self.reference.sample_time_s;
        // the new path must move over the samples its first step reads
        for s in k_start..=k_start + self.horizon + 1 {
            let p = trajectory.eval_sample(s as u64, t_s);
            point_from_path(&p, s as f64 * t_s)?;
        }
        let mut w = self.clone();
        let new = Segment {
            start: k_start,
            trajectory,
        };
        w.segments = if k_start == 0 {
            vec![new]
        } else {
            let i = w
                .segments
                .iter()
                .rposition(|s| s.start < k_start)
                .unwrap_or(0);
            vec![w.segments[i].clone(), new]
        };
        w.reference.truncate(k_start);
        // stage s reads sample s + 1
        w.model.truncate(k_start.saturating_sub(1));
        w.prepare(next_step)?;
        *self = w;
        Ok(())
    }

    /// The reference at samples `first..end` in a ring of its own, by the same recursion: from
    /// sample 0 (or the older kept path's start) when `first` is within reach of it, else
    /// restarted `memory_steps` before `first`.
    pub fn sample(
        &self,
        first: usize,
        end: usize,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> Result<Reference> {
        if end <= first {
            return Err(Error::invalid(
                "reference end",
                end,
                &format!("must be after its first sample {first}"),
            ));
        }
        if first < self.first_step() {
            return Err(Error::invalid(
                "reference first sample",
                first,
                &format!(
                    "precedes the oldest path kept, which starts at step {}",
                    self.first_step()
                ),
            ));
        }
        let mut r = Reference::try_with_capacity(self.reference.sample_time_s, end - first)?;
        let start = first
            .saturating_sub(self.inversion.memory_steps)
            .max(self.first_step());
        self.inversion
            .restart(&mut r, Self::trajectory_at(&self.segments, start), start)?;
        let mut check = InterruptCheck::new();
        while r.end() < end {
            check.check(r.end(), interrupted)?;
            let traj = Self::trajectory_at(&self.segments, r.end());
            self.inversion.extend(&mut r, traj)?;
        }
        Ok(r)
    }
}
