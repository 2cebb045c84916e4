//! Writes the stage models one stage at a time along the reference: the paper's eq (20)
//! (`paper.rs`) or the exact error model (`exact.rs`), into the ring of `ltv.rs`.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::config::ModelKind;
use crate::error::Result;
use crate::model::coupling::CoupledMotors;
use crate::model::discretize::DiscreteModel;
use crate::reference::robot::{Reference, Sample};
use crate::stages::exact::ExactStages;
use crate::stages::ltv::LtvModel;
use crate::stages::paper::paper_stage;

/// Writes the stage models one stage at a time: the paper's eq (20) or the exact error model.
#[derive(Debug, Clone)]
pub(crate) enum StageBuilder {
    /// With `com_coupling`, the coupled sample map: its derivatives along the reference robot
    /// are each stage's motor block.
    Paper(DiscreteModel, Option<CoupledMotors>),
    Exact(ExactStages),
}

impl StageBuilder {
    /// An empty ring of `capacity` stages of this builder's model.
    pub fn ring(&self, capacity: usize) -> LtvModel {
        match self {
            StageBuilder::Paper(disc, _) => {
                let mut m = LtvModel::zeros(ModelKind::Paper, 9, 6, capacity);
                // the pattern of a stage at a generic heading and speed
                let probe = Sample {
                    pose: [0.0, 0.0, 1.0],
                    v: 1.0,
                    ..Default::default()
                };
                let (a, b, c) = m.slot_mut(0);
                paper_stage((&mut *a, &mut *b, c), 9, &probe, disc);
                let a_structure = a.iter().map(|&v| v != 0.0).collect();
                let b_structure = b.iter().map(|&v| v != 0.0).collect();
                m.set_structure(a_structure, b_structure);
                m
            }
            StageBuilder::Exact(e) => e.ring(capacity),
        }
    }

    /// Writes stage `k` from the reference at `k` and `k + 1` and appends it to the ring.
    pub fn push(&self, model: &mut LtvModel, reference: &Reference) -> Result<()> {
        let k = model.first_stage() + model.n_stages();
        match self {
            StageBuilder::Paper(disc, coupled) => {
                let s = *reference.sample(k);
                match coupled {
                    Some(c) => {
                        let (_, d) = c.advance_with_jacobian(&s.x_d, &reference.u_d(k));
                        let local = DiscreteModel {
                            a_d: d.fixed_view::<4, 4>(0, 0).into_owned(),
                            b_d: d.fixed_view::<4, 2>(0, 4).into_owned(),
                            ..*disc
                        };
                        paper_stage(model.slot_mut(k), 9, &s, &local);
                    }
                    None => paper_stage(model.slot_mut(k), 9, &s, disc),
                }
            }
            StageBuilder::Exact(e) => e.stage(model, k, reference)?,
        }
        model.commit(k);
        Ok(())
    }
}

impl LtvModel {
    /// Eq (20) at every stage the reference allows (`reference.len() − 1`, from its first
    /// sample), in a ring that holds them all.
    pub fn paper(reference: &Reference, disc: &DiscreteModel) -> Self {
        let b = StageBuilder::Paper(*disc, None);
        let mut m = b.ring(reference.len() - 1);
        m.restart(reference.first());
        for _ in 0..reference.len() - 1 {
            // the paper model cannot fail
            let _ = b.push(&mut m, reference);
        }
        m
    }
}
