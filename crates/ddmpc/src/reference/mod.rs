//! What the robot follows: trajectories (with derivatives by Taylor jets) and the reference
//! robot along them, eqs (14)–(16), with its dynamic states by discrete inversion.

pub(crate) mod inversion;
pub(crate) mod jet;
pub(crate) mod robot;
pub(crate) mod trajectory;
pub(crate) mod waypoints;

pub use robot::Reference;
