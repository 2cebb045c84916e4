//! The settings with a fixed set of names: each name declared once, in its `choices!` table.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::schema::{FieldKind, FieldValue, Setting};
use super::MAX_HORIZON;
use crate::error::{Error, Result};

/// A setting with a fixed set of names.
pub(crate) trait Choice: Sized + Copy + PartialEq + 'static {
    const FIELD: &'static str;
    /// The choices, in the order of [`Choice::NAMES`].
    const VALUES: &'static [Self];
    const NAMES: &'static [&'static str];
}

fn choice_name<C: Choice>(c: C) -> &'static str {
    C::VALUES
        .iter()
        .position(|v| *v == c)
        .map_or("?", |i| C::NAMES[i])
}

fn parse_choice<C: Choice>(s: &str) -> Result<C> {
    C::NAMES
        .iter()
        .position(|n| *n == s)
        .map(|i| C::VALUES[i])
        .ok_or_else(|| {
            let names: Vec<String> = C::NAMES.iter().map(|n| format!("\"{n}\"")).collect();
            Error::invalid(
                C::FIELD,
                s,
                &format!("expected one of {}", names.join(", ")),
            )
        })
}

/// `choices!(Type, "field": Variant => "name", …)`: the names of a choice setting, read and
/// written by name as that field.
macro_rules! choices {
    ($ty:ident, $field:literal: $($variant:ident => $name:literal),+ $(,)?) => {
        impl Choice for $ty {
            const FIELD: &'static str = $field;
            const VALUES: &'static [Self] = &[$($ty::$variant),+];
            const NAMES: &'static [&'static str] = &[$($name),+];
        }

        impl Setting for $ty {
            const KIND: FieldKind = FieldKind::Choice(<$ty as Choice>::NAMES);

            fn value(&self) -> FieldValue {
                FieldValue::Choice(choice_name(*self).into())
            }

            fn from_value(name: &str, v: FieldValue) -> Result<Self> {
                match v {
                    FieldValue::Choice(s) => parse_choice(&s),
                    v => Err(super::schema::wrong_kind(name, &v, Self::KIND)),
                }
            }
        }

        impl $ty {
            /// The setting's name, as [`Self::parse`] reads it.
            pub fn as_str(self) -> &'static str {
                choice_name(self)
            }

            #[doc = concat!("The choice named `s`; anything else is an error naming the field `",
                $field, "`.")]
            pub fn parse(s: &str) -> Result<Self> {
                parse_choice(s)
            }
        }
    };
}

/// Which prediction model the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelKind {
    /// The paper's 9-state model, eqs (19)–(20): Euler kinematics, one-step velocity delay.
    #[default]
    Paper,
    /// 7-state error model discretised exactly along the reference, with the reference robot's
    /// drift as an affine term.
    Exact,
}

choices!(ModelKind, "model": Paper => "paper", Exact => "exact");

/// How the QP is posed for Clarabel. Both give the same optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// Condensed below [`Formulation::SPARSE_FROM_HORIZON`], sparse from there on.
    #[default]
    Auto,
    /// States eliminated (eq 24): `2N` variables, dense `P`; a solve grows like N³.
    Condensed,
    /// States kept as variables with the stage models as equalities: a solve grows like N.
    Sparse,
}

choices!(Formulation, "formulation": Auto => "auto", Condensed => "condensed", Sparse => "sparse");

/// Which QP solver a step that needs one uses. Both give the same optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// The active set up to [`Solver::ACTIVE_SET_UP_TO_HORIZON`], Clarabel beyond.
    #[default]
    Auto,
    /// The warm-started dual active-set method on the condensed QP; Clarabel when it cannot
    /// certify the optimum.
    ActiveSet,
    /// Clarabel's interior-point method, on the form `formulation` picks.
    Clarabel,
}

choices!(Solver, "solver": Auto => "auto", ActiveSet => "active_set", Clarabel => "clarabel");

/// Which parts of the plant state the controller is given each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Measured {
    /// `[i_L, i_R, ω_L, ω_R, x, y, α]` (7 values).
    #[default]
    Full,
    /// `[ω_L, ω_R, x, y, α]` (5 values): the wheel speeds and the pose, no currents.
    NoCurrents,
}

choices!(Measured, "measured": Full => "full", NoCurrents => "no_currents");

impl Measured {
    /// Indices into the plant state `[i_L, i_R, ω_L, ω_R, x, y, α]` of the measured values.
    pub fn plant_indices(self) -> &'static [usize] {
        match self {
            Measured::Full => &[0, 1, 2, 3, 4, 5, 6],
            Measured::NoCurrents => &[2, 3, 4, 5, 6],
        }
    }

    /// Length of the measurement vector.
    pub fn count(self) -> usize {
        self.plant_indices().len()
    }
}

impl Solver {
    /// Longest horizon at which `auto` takes the active set: every horizon the config
    /// accepts, since its median binding step is measured faster than Clarabel's at every
    /// one (benches/README.md, section 10: 2.1× at N = 500 at the samples, 4.3× at N = 400
    /// with the limit between them, the worst steps about equal there). Beyond it, were
    /// `MAX_HORIZON` raised, Clarabel.
    pub const ACTIVE_SET_UP_TO_HORIZON: usize = MAX_HORIZON;

    /// Longest horizon at which the active set alone (its first iterate is the unconstrained
    /// optimum) was measured clearly faster than the Riccati fast path on steps where nothing
    /// binds (benches/README.md, section 10: 1.4–2.1× at N = 40 … 60, even at 70). Up to it
    /// the fast path is the active set's first iterate, so a step that binds pays no
    /// Riccati try.
    pub const ACTIVE_SET_FIRST_UP_TO_HORIZON: usize = 60;

    /// Whether horizon `n` takes the unconstrained optimum from the active set instead of the
    /// Riccati recursion.
    pub fn tries_active_set_first(self, n: usize) -> bool {
        self.is_active_set(n) && n <= Self::ACTIVE_SET_FIRST_UP_TO_HORIZON
    }

    /// Whether horizon `n` is solved by the active set.
    pub fn is_active_set(self, n: usize) -> bool {
        match self {
            Solver::Auto => n <= Self::ACTIVE_SET_UP_TO_HORIZON,
            Solver::ActiveSet => true,
            Solver::Clarabel => false,
        }
    }
}

impl Formulation {
    /// Measured crossover of the two on the paper scenario (benches/README.md).
    pub const SPARSE_FROM_HORIZON: usize = 25;

    /// Whether horizon `n` is solved in the sparse form.
    pub fn is_sparse(self, n: usize) -> bool {
        match self {
            Formulation::Auto => n >= Self::SPARSE_FROM_HORIZON,
            Formulation::Condensed => false,
            Formulation::Sparse => true,
        }
    }
}
