//! The stage models along the reference: the LTV ring (`ltv.rs`), the paper's stages
//! (`paper.rs`, eqs 19–20), the exact error model's (`exact.rs`), the builder that writes
//! either (`builder.rs`), and the rolling window of reference and stages a step reads
//! (`window.rs`). They sit above the reference, which sits above the robot's model.

pub(crate) mod builder;
pub(crate) mod exact;
pub(crate) mod ltv;
pub(crate) mod paper;
pub(crate) mod window;
