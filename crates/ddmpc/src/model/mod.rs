//! The robot: parameters, the motors' and chassis' dynamics (eqs 1–10), their zero-order-hold
//! discretisation, the stage models along the reference (eqs 19–20, or the exact error model),
//! and the nonlinear plant that stands in for the real robot in simulation.

pub(crate) mod coupling;
pub(crate) mod discretize;
pub(crate) mod dynamics;
pub(crate) mod exact;
pub(crate) mod params;
pub(crate) mod plant;
pub(crate) mod stage;
pub(crate) mod window;
