//! What the solver refuses, by field and value, and the checks that find it.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use std::fmt;

/// What is wrong with an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputProblem {
    /// The slice has `actual` entries, `expected` were due.
    Length {
        /// Entries due.
        expected: usize,
        /// Entries given.
        actual: usize,
    },
    /// More rows than the solver was built for.
    TooManyRows {
        /// Rows the solver was built for.
        max: usize,
        /// Rows given.
        actual: usize,
    },
    /// `field[index]` is NaN or infinite.
    NotFinite {
        /// Position in the slice.
        index: usize,
        /// The entry.
        value: f64,
    },
    /// `lower[index] = +∞` or `upper[index] = −∞`: no point satisfies the row.
    InfiniteBound {
        /// The row.
        index: usize,
        /// The bound.
        value: f64,
    },
    /// The Cholesky pivot of `column` is not positive.
    NotPositiveDefinite {
        /// The column.
        column: usize,
        /// Its pivot.
        pivot: f64,
    },
    /// A setting is outside its domain.
    Setting {
        /// The value given.
        value: f64,
    },
    /// A solve before any Hessian was accepted.
    NoHessian,
    /// [`ActiveSetQp::set_rows`](super::ActiveSetQp::set_rows) before any row pattern was accepted.
    NoPattern,
    /// A solve before any rows were set.
    NoRows,
    /// A solve whose rows were set before the last Hessian: they are scaled by the
    /// Hessian's diagonal as they are set, so they must be set again.
    RowsBeforeHessian,
    /// `field[index] = value` is out of order or not below `limit`.
    Index {
        /// Position in the slice.
        index: usize,
        /// The entry.
        value: usize,
        /// What it must stay below.
        limit: usize,
    },
}

/// An input refused before solving; names the field and the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputError {
    /// The argument or setting.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: InputProblem,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let field = self.field;
        match self.problem {
            InputProblem::Length { expected, actual } => {
                write!(f, "`{field}` has {actual} entries, expected {expected}")
            }
            InputProblem::TooManyRows { max, actual } => {
                write!(
                    f,
                    "`{field}` has {actual} rows, the solver holds at most {max}"
                )
            }
            InputProblem::NotFinite { index, value } => {
                write!(f, "`{field}[{index}]` = {value} is not finite")
            }
            InputProblem::InfiniteBound { index, value } => {
                write!(f, "`{field}[{index}]` = {value} cannot be met by any point")
            }
            InputProblem::NotPositiveDefinite { column, pivot } => write!(
                f,
                "`{field}` is not positive definite (Cholesky pivot {pivot} in column {column})"
            ),
            InputProblem::Setting { value } => write!(f, "setting `{field}` = {value} is invalid"),
            InputProblem::NoHessian | InputProblem::NoPattern | InputProblem::NoRows => {
                write!(f, "`{field}` was never set")
            }
            InputProblem::RowsBeforeHessian => {
                write!(f, "`{field}` were set before the last Hessian")
            }
            InputProblem::Index {
                index,
                value,
                limit,
            } => write!(
                f,
                "`{field}[{index}]` = {value} is out of order or not below {limit}"
            ),
        }
    }
}

impl core::error::Error for InputError {}

impl From<InputError> for crate::error::Error {
    fn from(e: InputError) -> Self {
        crate::error::Error::SolverSetup {
            problem: "active-set QP".into(),
            reason: e.to_string(),
        }
    }
}

pub(super) fn check_len(
    field: &'static str,
    actual: usize,
    expected: usize,
) -> Result<(), InputError> {
    if actual == expected {
        Ok(())
    } else {
        Err(InputError {
            field,
            problem: InputProblem::Length { expected, actual },
        })
    }
}

/// Whether every entry is finite: `0 · x` is 0 for a finite `x` and NaN otherwise, and a sum
/// in four lanes runs without a branch per entry.
fn all_finite(v: &[f64]) -> bool {
    let chunks = v.chunks_exact(4);
    let mut acc = [0.0; 4];
    for x in chunks.clone() {
        for l in 0..4 {
            acc[l] += x[l] * 0.0;
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|x| x * 0.0).sum();
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
}

pub(super) fn check_finite(field: &'static str, v: &[f64]) -> Result<(), InputError> {
    if all_finite(v) {
        return Ok(());
    }
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(InputError {
            field,
            problem: InputProblem::NotFinite {
                index,
                value: v[index],
            },
        }),
    }
}

/// Bounds may be infinite only on their own side, and never NaN.
fn check_bounds(field: &'static str, v: &[f64], forbidden: f64) -> Result<(), InputError> {
    for (index, &value) in v.iter().enumerate() {
        if value.is_nan() {
            return Err(InputError {
                field,
                problem: InputProblem::NotFinite { index, value },
            });
        }
        if value == forbidden {
            return Err(InputError {
                field,
                problem: InputProblem::InfiniteBound { index, value },
            });
        }
    }
    Ok(())
}

/// Bounds may be infinite only on their own side.
pub(super) fn check_bound_pair(lower: &[f64], upper: &[f64]) -> Result<(), InputError> {
    check_bounds("lower", lower, f64::INFINITY)?;
    check_bounds("upper", upper, f64::NEG_INFINITY)
}
