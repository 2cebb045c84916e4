//! The one error type of the crate.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

/// Every fallible public function returns `Result<T, Error>`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A value a user passed is outside its domain; names the field and the value.
    #[error("invalid `{field}` = {value}: {reason}")]
    InvalidValue {
        /// The field, as the user named it.
        field: String,
        /// The value given.
        value: String,
        /// What it must be instead.
        reason: String,
    },
    /// An array has the wrong length or shape.
    #[error("`{field}` has shape {got}, expected {expected}")]
    Shape {
        /// The array, as the user named it.
        field: String,
        /// The shape it must have.
        expected: String,
        /// The shape given.
        got: String,
    },
    /// The reference cannot be followed: a stopping trajectory, unstable zero dynamics, a
    /// model that is not finite along it.
    #[error("reference: {reason}")]
    Reference {
        /// What is wrong with it.
        reason: String,
    },
    /// A QP solver could not be built for the problem.
    #[error("solver set-up of the {problem} failed: {reason}")]
    SolverSetup {
        /// Which problem (form and dimensions).
        problem: String,
        /// The solver's own message.
        reason: String,
    },
    /// A resident solver refused a step's data (`P`, `q`, `A` or `b`).
    #[error("the solver refused the new `{data}`: {reason}")]
    DataUpdate {
        /// Which data block.
        data: &'static str,
        /// The solver's own message.
        reason: String,
    },
    /// The simulated plant's state left the finite numbers.
    #[error("plant diverged: its state became non-finite at t = {t_s} s (step {step})")]
    PlantDiverged {
        /// The step after which it happened.
        step: usize,
        /// The time it happened \[s\].
        t_s: f64,
    },
    /// The caller's interrupt hook asked a long run to stop (Ctrl-C in Python).
    #[error("interrupted at step {step}")]
    Interrupted {
        /// The step (or sample) the run had reached.
        step: usize,
    },
    /// Memory for a result of a size within the limits could not be reserved.
    #[error("out of memory: {what} of {count} entries ({bytes} bytes) could not be reserved")]
    OutOfMemory {
        /// What was being allocated.
        what: &'static str,
        /// Entries asked for.
        count: usize,
        /// Bytes asked for.
        bytes: usize,
    },
}

impl Error {
    pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        Error::InvalidValue {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }

    pub(crate) fn reference(reason: impl Into<String>) -> Self {
        Error::Reference {
            reason: reason.into(),
        }
    }

    pub(crate) fn shape(
        field: &str,
        expected: impl std::fmt::Display,
        got: impl std::fmt::Display,
    ) -> Self {
        Error::Shape {
            field: field.to_string(),
            expected: expected.to_string(),
            got: got.to_string(),
        }
    }
}

/// An empty vector with room for `count` entries, or [`Error::OutOfMemory`] (never an abort).
pub(crate) fn try_vec<T>(what: &'static str, count: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(count).map_err(|_| Error::OutOfMemory {
        what,
        count,
        bytes: count.saturating_mul(std::mem::size_of::<T>()),
    })?;
    Ok(v)
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// `Ok(v)` if `v` is finite, else an error naming `field`.
pub(crate) fn finite(field: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::invalid(field, shown(v), "must be finite"))
    }
}

pub(crate) fn positive(field: &str, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(Error::invalid(field, shown(v), "must be > 0"))
    }
}

/// `v` as written, in exponent form when far from 1 (`1e160`, not 161 digits).
pub(crate) fn shown(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// `Ok(v)` if `lo <= v <= hi`, else an error naming `field` and the range.
pub(crate) fn within(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64> {
    finite(field, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(Error::invalid(
            field,
            shown(v),
            &format!("must be in [{}, {}]", shown(lo), shown(hi)),
        ))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Result<f64> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::invalid(field, shown(v), "must be >= 0"))
    }
}
