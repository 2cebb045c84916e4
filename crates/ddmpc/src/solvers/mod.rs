//! QP solvers of the core.

pub mod active_set;
