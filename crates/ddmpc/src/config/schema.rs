//! The schema's types: what a setting is (its kind, unit, range and who honours it), how it is
//! read and written by name, and the `settings!` macro that declares every setting once.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::error::{shown, Error, Result};

/// The type of a setting, for readers that go by name (the binding, TOML, the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A number.
    Float,
    /// A number or none.
    OptionalFloat,
    /// A non-negative integer.
    Count,
    /// True or false.
    Flag,
    /// A fixed number of numbers.
    Floats(usize),
    /// One of the listed names.
    Choice(&'static [&'static str]),
}

/// The values a setting accepts, as [`MpcSettings::validate`](super::MpcSettings::validate)
/// checks them; for a list, each entry's.
#[derive(Debug, Clone, Copy)]
pub enum Bounds {
    /// Any value of its kind: a flag, or one of the names of a choice.
    Any,
    /// A finite number.
    Finite,
    /// A finite number above zero.
    Positive,
    /// A finite number, zero or above.
    NonNegative,
    /// A finite number in `[lo, hi]`.
    Within(f64, f64),
    /// An integer in `lo..=hi`, or from `lo` on.
    Count(usize, Option<usize>),
    /// A condition that involves another setting, in words.
    Rule(&'static str),
}

impl PartialEq for Bounds {
    fn eq(&self, other: &Self) -> bool {
        use Bounds as B;
        match (self, other) {
            (B::Within(a, b), B::Within(c, d)) => {
                (a.to_bits(), b.to_bits()) == (c.to_bits(), d.to_bits())
            }
            (B::Count(a, b), B::Count(c, d)) => (a, b) == (c, d),
            (B::Rule(a), B::Rule(b)) => a == b,
            (a, b) => core::mem::discriminant(a) == core::mem::discriminant(b),
        }
    }
}

// the bounds compare bit for bit, so equality is total
impl Eq for Bounds {}

impl std::fmt::Display for Bounds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Bounds::Any => Ok(()),
            Bounds::Finite => f.write_str("finite"),
            Bounds::Positive => f.write_str("> 0"),
            Bounds::NonNegative => f.write_str(">= 0"),
            Bounds::Within(lo, hi) => write!(f, "[{}, {}]", shown(lo), shown(hi)),
            Bounds::Count(lo, Some(hi)) => write!(f, "{lo}..={hi}"),
            Bounds::Count(lo, None) => write!(f, ">= {lo}"),
            Bounds::Rule(rule) => f.write_str(rule),
        }
    }
}

/// Which part of the controller reads a setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HonouredBy {
    /// The QP (or the choice between its solvers): the active set and Clarabel alike.
    BothSolvers,
    /// Clarabel only.
    Clarabel,
    /// The state estimator.
    Estimator,
}

impl HonouredBy {
    /// In words: `"active set, Clarabel"`, `"Clarabel"` or `"estimator"`.
    pub fn as_str(self) -> &'static str {
        match self {
            HonouredBy::BothSolvers => "active set, Clarabel",
            HonouredBy::Clarabel => "Clarabel",
            HonouredBy::Estimator => "estimator",
        }
    }
}

/// One row of the schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldInfo {
    /// The name in Rust, Python, TOML and on the command line (`--max-current` for
    /// `max_current`).
    pub name: &'static str,
    /// Its type.
    pub kind: FieldKind,
    /// Unit, empty where there is none.
    pub unit: &'static str,
    /// One line on what it sets.
    pub doc: &'static str,
    /// The field's doc comment, one line per line of it, as `rustdoc` shows it.
    pub details: &'static str,
    /// For a count, the reason the core gives for a value outside its range (so a reader that
    /// meets a negative number says the same); empty otherwise.
    pub range: &'static str,
    /// The values it accepts.
    pub bounds: Bounds,
    /// Which part of the controller reads it.
    pub honoured_by: HonouredBy,
}

impl FieldInfo {
    /// The accepted values in words: `1..=500`, `each >= 0`, `> 0 or none`,
    /// `"paper" | "exact"`; empty for a flag.
    pub fn range_text(&self) -> String {
        match (self.kind, self.bounds) {
            (FieldKind::Choice(names), _) => {
                let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
                quoted.join(" | ")
            }
            (_, Bounds::Any | Bounds::Rule(_)) => self.bounds.to_string(),
            (FieldKind::Floats(_), b) => format!("each {b}"),
            (FieldKind::OptionalFloat, b) => format!("{b} or none"),
            (_, b) => b.to_string(),
        }
    }
}

/// A setting's value, read or written by name.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldValue {
    /// For [`FieldKind::Float`].
    Float(f64),
    /// For [`FieldKind::OptionalFloat`].
    OptionalFloat(Option<f64>),
    /// For [`FieldKind::Count`].
    Count(usize),
    /// For [`FieldKind::Flag`].
    Flag(bool),
    /// For [`FieldKind::Floats`].
    Floats(Vec<f64>),
    /// For [`FieldKind::Choice`].
    Choice(String),
}

/// A Rust type a setting can have: its kind, and its value read and written by name.
pub(crate) trait Setting: Sized {
    const KIND: FieldKind;
    fn value(&self) -> FieldValue;
    /// `v` as this type; a value of another kind is an error naming the field `name`.
    fn from_value(name: &str, v: FieldValue) -> Result<Self>;
}

pub(crate) fn wrong_kind(name: &str, v: &FieldValue, kind: FieldKind) -> Error {
    Error::invalid(name, format!("{v:?}"), &format!("expected {kind:?}"))
}

/// `impl Setting` for a type held in one variant of [`FieldValue`].
macro_rules! setting {
    ($ty:ty, $kind:ident, |$name:ident, $v:ident| $from:expr, |$s:ident| $to:expr) => {
        impl Setting for $ty {
            const KIND: FieldKind = FieldKind::$kind;
            fn value(&self) -> FieldValue {
                let $s = self;
                FieldValue::$kind($to)
            }
            fn from_value($name: &str, v: FieldValue) -> Result<Self> {
                match v {
                    FieldValue::$kind($v) => $from,
                    v => Err(wrong_kind($name, &v, Self::KIND)),
                }
            }
        }
    };
}

setting!(f64, Float, |_name, v| Ok(v), |s| *s);
setting!(Option<f64>, OptionalFloat, |_name, v| Ok(v), |s| *s);
setting!(usize, Count, |_name, v| Ok(v), |s| *s);
setting!(bool, Flag, |_name, v| Ok(v), |s| *s);
setting!(
    u32,
    Count,
    |name, v| u32::try_from(v).map_err(|_| Error::invalid(name, v, "must fit in 32 bits")),
    |s| *s as usize
);

impl<const K: usize> Setting for [f64; K] {
    const KIND: FieldKind = FieldKind::Floats(K);
    fn value(&self) -> FieldValue {
        FieldValue::Floats(self.to_vec())
    }
    fn from_value(name: &str, v: FieldValue) -> Result<Self> {
        match v {
            FieldValue::Floats(v) => v
                .as_slice()
                .try_into()
                .map_err(|_| Error::shape(name, format!("({K},)"), format!("({},)", v.len()))),
            v => Err(wrong_kind(name, &v, Self::KIND)),
        }
    }
}

/// The empty string, or the one expression given.
macro_rules! or_empty {
    () => {
        ""
    };
    ($e:expr) => {
        $e
    };
}

/// Declares the settings once: each field with its docs, type, default, unit, bounds, the
/// part that honours it, one line on what it sets and (for a count) the reason a value out of
/// range is refused. Generates the struct, `Default`, [`MpcSettings::FIELDS`](super::MpcSettings::FIELDS),
/// `get` and `set`.
macro_rules! settings {
    (
        $(#[$struct_attr:meta])*
        pub struct $settings:ident {
            $(
                $(#[doc = $fdoc:literal])*
                $name:ident: $ty:ty = $default:expr,
                    unit $unit:literal, $bounds:expr, $by:ident,
                    $(reason $reason:expr,)?
                    $doc:literal;
            )+
        }
    ) => {
        $(#[$struct_attr])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $settings {
            $($(#[doc = $fdoc])* pub $name: $ty,)+
        }

        impl Default for $settings {
            fn default() -> Self {
                Self { $($name: $default,)+ }
            }
        }

        impl $settings {
            /// Every setting in declaration order.
            pub const FIELDS: &'static [FieldInfo] = &[$(FieldInfo {
                name: stringify!($name),
                kind: <$ty as Setting>::KIND,
                unit: $unit,
                doc: $doc,
                details: concat!($($fdoc, "\n"),*),
                range: or_empty!($($reason)?),
                bounds: $bounds,
                honoured_by: HonouredBy::$by,
            },)+];

            /// The setting called `name`.
            pub fn get(&self, name: &str) -> Result<FieldValue> {
                match name {
                    $(stringify!($name) => Ok(self.$name.value()),)+
                    _ => Err(unknown(name)),
                }
            }

            /// Sets the setting called `name`; a value of the wrong kind is an error naming
            /// the field. The result is checked by [`MpcConfig::new`], not here.
            pub fn set(&mut self, name: &str, value: FieldValue) -> Result<()> {
                match name {
                    $(stringify!($name) => self.$name = Setting::from_value(name, value)?,)+
                    _ => return Err(unknown(name)),
                }
                Ok(())
            }
        }
    };
}
