//! The robot: parameters, the motors' and chassis' dynamics (eqs 1–10), their zero-order-hold
//! discretisation, the response inside a sample, the centre-of-mass terms, and the nonlinear
//! plant that stands in for the real robot in simulation. Nothing here knows the reference.

pub(crate) mod coupling;
pub(crate) mod discretize;
pub(crate) mod dynamics;
pub(crate) mod intra_sample;
pub(crate) mod params;
pub(crate) mod plant;
