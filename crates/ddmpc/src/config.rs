//! Controller configuration: one schema for Rust, Python, the command line and TOML files.
//!
//! [`MpcSettings`] is the plain data (every field public, possibly invalid); [`MpcConfig`] is a
//! validated, immutable copy and the only thing a [`crate::Controller`] accepts, so an invalid
//! configuration cannot reach it. Field names are the same everywhere (the paper's `T`, `N`,
//! `Qy`, `Rdu`), and [`MpcSettings::FIELDS`] lists them with their kind, unit and meaning so the
//! binding, the command line and TOML parsing read one table.
#![allow(non_snake_case)] // paper symbols: T, N, Qy, Rdu

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::error::{finite, non_negative, positive, within, Error, Result};
use crate::limits::{MAX_NOISE, MIN_MEASUREMENT_NOISE};

/// Largest horizon accepted: beyond it the condensed QP is large and nothing is gained.
pub const MAX_HORIZON: usize = 500;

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

/// A setting with a fixed set of names.
trait Choice: Sized + Copy + 'static {
    const FIELD: &'static str;
    const ALL: &'static [(Self, &'static str)];
}

fn choice_name<C: Choice + PartialEq>(c: C) -> &'static str {
    C::ALL.iter().find(|(v, _)| *v == c).map_or("?", |(_, s)| s)
}

fn parse_choice<C: Choice>(s: &str) -> Result<C> {
    C::ALL
        .iter()
        .find(|(_, n)| *n == s)
        .map(|(v, _)| *v)
        .ok_or_else(|| {
            let names: Vec<String> = C::ALL.iter().map(|(_, n)| format!("\"{n}\"")).collect();
            Error::invalid(
                C::FIELD,
                s,
                &format!("expected one of {}", names.join(", ")),
            )
        })
}

impl Choice for ModelKind {
    const FIELD: &'static str = "model";
    const ALL: &'static [(Self, &'static str)] =
        &[(ModelKind::Paper, "paper"), (ModelKind::Exact, "exact")];
}

impl Choice for Formulation {
    const FIELD: &'static str = "formulation";
    const ALL: &'static [(Self, &'static str)] = &[
        (Formulation::Auto, "auto"),
        (Formulation::Condensed, "condensed"),
        (Formulation::Sparse, "sparse"),
    ];
}

/// Which parts of the plant state the controller is given each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Measured {
    /// `[i_L, i_R, ω_L, ω_R, x, y, α]` (7 values).
    #[default]
    Full,
    /// `[ω_L, ω_R, x, y, α]` (5 values): the wheel speeds and the pose, no currents.
    NoCurrents,
}

impl Choice for Measured {
    const FIELD: &'static str = "measured";
    const ALL: &'static [(Self, &'static str)] = &[
        (Measured::Full, "full"),
        (Measured::NoCurrents, "no_currents"),
    ];
}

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

    /// The setting's name: `"full"` or `"no_currents"`.
    pub fn as_str(self) -> &'static str {
        choice_name(self)
    }

    /// The choice named `s`; anything else is an error naming the field `measured`.
    pub fn parse(s: &str) -> Result<Self> {
        parse_choice(s)
    }
}

impl Choice for Solver {
    const FIELD: &'static str = "solver";
    const ALL: &'static [(Self, &'static str)] = &[
        (Solver::Auto, "auto"),
        (Solver::ActiveSet, "active_set"),
        (Solver::Clarabel, "clarabel"),
    ];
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

    /// The setting's name: `"auto"`, `"active_set"` or `"clarabel"`.
    pub fn as_str(self) -> &'static str {
        choice_name(self)
    }

    /// The solver named `s`; anything else is an error naming the field `solver`.
    pub fn parse(s: &str) -> Result<Self> {
        parse_choice(s)
    }
}

impl ModelKind {
    /// The setting's name: `"paper"` or `"exact"`.
    pub fn as_str(self) -> &'static str {
        choice_name(self)
    }

    /// The model named `s`; anything else is an error naming the field `model`.
    pub fn parse(s: &str) -> Result<Self> {
        parse_choice(s)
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

    /// The setting's name: `"auto"`, `"condensed"` or `"sparse"`.
    pub fn as_str(self) -> &'static str {
        choice_name(self)
    }

    /// The formulation named `s`; anything else is an error naming the field `formulation`.
    pub fn parse(s: &str) -> Result<Self> {
        parse_choice(s)
    }
}

/// MPC settings as plain data. Defaults are the paper scenario: `T = 0.1 s`, `N = 5`,
/// `Qy = diag(1, 10, 10)`, `Rdu = diag(10, 10)`, `u ∈ [0, 1]`. Turn them into an
/// [`MpcConfig`] with [`MpcConfig::new`], which checks them.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSettings {
    /// Sample time \[s\].
    pub T: f64,
    /// Prediction and control horizon \[samples\] (eq 21 with `N₂ = N₃ = N`).
    pub N: usize,
    /// Weights of the output errors `[x̄, ȳ, ᾱ]`.
    pub Qy: [f64; 3],
    /// Weights of the input increments `Δu`.
    pub Rdu: [f64; 2],
    /// Hard lower bound of both inputs (fraction of `U0`), eq (26).
    pub u_min: f64,
    /// Hard upper bound of both inputs (fraction of `U0`), eq (26).
    pub u_max: f64,
    /// Hard bound on `|Δu|` per step; `None` for none.
    pub max_du: Option<f64>,
    /// Soft limit on `|i_L|, |i_R|` \[A\] at the predicted samples; `None` for none.
    pub max_current: Option<f64>,
    /// Also limit the current at instants inside each sample (exact intra-sample response).
    pub current_limit_between_samples: bool,
    /// How many instants per sample the between-samples current limit uses.
    pub intra_sample_points: usize,
    /// Soft limit on `|ω_L|, |ω_R|` \[rad/s\] (motor shaft speeds); `None` for none.
    pub max_wheel_speed: Option<f64>,
    /// Soft lower bounds on the absolute predicted outputs `[x, y, α]` (eq 26); −∞ for none.
    pub output_min: [f64; 3],
    /// Soft upper bounds on the absolute predicted outputs `[x, y, α]` (eq 26); +∞ for none.
    pub output_max: [f64; 3],
    /// Linear (exact-penalty) weight of each soft-constraint slack.
    pub soft_constraint_weight: f64,
    /// Prediction model.
    pub model: ModelKind,
    /// Iteration limit of each QP solve, honoured as given: active-set changes (one row added
    /// or dropped) for the active set, interior-point iterations for Clarabel. A solve that
    /// hits it falls back ([`StepStatus::MaxIterations`](crate::StepStatus::MaxIterations)).
    pub max_iterations: u32,
    /// Wall-time limit of one QP solve \[s\], counted from the solve's start (the Hessian's
    /// factor included) and checked after the factor, before each warm-start activation and
    /// before each iteration; `None` for none. A solve that hits it falls back
    /// ([`StepStatus::MaxTime`](crate::StepStatus::MaxTime)).
    pub time_limit: Option<f64>,
    /// Try the unconstrained optimum first and skip the QP solve when it satisfies every
    /// constraint (it is then the QP's optimum): up to
    /// [`Solver::ACTIVE_SET_FIRST_UP_TO_HORIZON`] with the active set it is that solver's
    /// first iterate, beyond by a Riccati recursion (O(N)), which the active set skips right
    /// after a step it solved with rows active. `false` reports every step as the QP's.
    pub fast_path: bool,
    /// Condensed or sparse QP for Clarabel; `Auto` picks by the horizon.
    pub formulation: Formulation,
    /// Active set or Clarabel; `Auto` picks by the horizon.
    pub solver: Solver,
    /// Estimate integrating disturbances and predict with them (offset-free tracking); off is
    /// the paper's controller.
    pub offset_free: bool,
    /// What each step measures; anything but `Full` runs the state estimator.
    pub measured: Measured,
    /// Kalman filter: per-sample process noise (standard deviations) of the states
    /// `[current A, wheel speed rad/s, position m, heading rad]`.
    pub kf_state_noise: [f64; 4],
    /// Kalman filter: per-sample random walk (standard deviations) of the disturbances
    /// `[voltage (fraction of U0), wheel torque N·m, speed gain and side slip (relative),
    /// yaw rate rad/s]`.
    pub kf_disturbance_noise: [f64; 4],
    /// Kalman filter: measurement noise floor (standard deviations)
    /// `[current A, wheel speed rad/s, position m, heading rad]`, added (in variance) to
    /// [`Self::measurement_noise`].
    pub kf_measurement_noise: [f64; 4],
    /// The sensors' noise as the simulation's `MeasurementNoise` declares it (standard
    /// deviations): `[position m, heading rad, speed relative, current relative]`, the
    /// relative ones of the reference's wheel speeds and currents. The filter's measurement
    /// covariance follows it; all zero (the default) declares none, and a simulation with
    /// noise then gives its controller the simulated noise.
    pub measurement_noise: [f64; 4],
    /// The estimator rejects a measured value whose innovation exceeds this many standard
    /// deviations of its prediction (`|e_i| > g·√S_ii`, the normalised innovation); `None`
    /// takes every value. A value rejected for several samples in a row is gated ever more
    /// widely (a real jump is taken in, a value no state could produce never).
    pub innovation_gate: Option<f64>,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            T: 0.1,
            N: 5,
            Qy: [1.0, 10.0, 10.0],
            Rdu: [10.0, 10.0],
            u_min: 0.0,
            u_max: 1.0,
            max_du: None,
            max_current: None,
            current_limit_between_samples: false,
            intra_sample_points: 4,
            max_wheel_speed: None,
            output_min: [f64::NEG_INFINITY; 3],
            output_max: [f64::INFINITY; 3],
            soft_constraint_weight: 1e4,
            model: ModelKind::Paper,
            max_iterations: 1000,
            time_limit: None,
            fast_path: true,
            formulation: Formulation::Auto,
            solver: Solver::Auto,
            offset_free: false,
            measured: Measured::Full,
            kf_state_noise: [0.05, 0.5, 0.001, 0.001],
            kf_disturbance_noise: [0.01, 0.01, 0.002, 0.01],
            kf_measurement_noise: [0.005, 0.1, 0.001, 0.001],
            measurement_noise: [0.0; 4],
            innovation_gate: Some(100.0),
        }
    }
}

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
    /// For a count, the reason the core gives for a value outside its range (so a reader that
    /// meets a negative number says the same); empty otherwise.
    pub range: &'static str,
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

const fn field(
    name: &'static str,
    kind: FieldKind,
    unit: &'static str,
    doc: &'static str,
) -> FieldInfo {
    FieldInfo {
        name,
        kind,
        unit,
        doc,
        range: "",
    }
}

const fn count(name: &'static str, doc: &'static str, range: &'static str) -> FieldInfo {
    FieldInfo {
        name,
        kind: FieldKind::Count,
        unit: "",
        doc,
        range,
    }
}

const HORIZON_RANGE: &str = "horizon must be in 1..=500";
const INTRA_RANGE: &str = "must be in 1..=64";
const ITERATIONS_RANGE: &str = "must be >= 1";

const MODELS: &[&str] = &["paper", "exact"];
const FORMULATIONS: &[&str] = &["auto", "condensed", "sparse"];
const SOLVERS: &[&str] = &["auto", "active_set", "clarabel"];
const MEASURED: &[&str] = &["full", "no_currents"];

impl MpcSettings {
    /// Every setting in declaration order.
    pub const FIELDS: &'static [FieldInfo] = &[
        field("T", FieldKind::Float, "s", "sample time"),
        FieldInfo {
            unit: "samples",
            ..count("N", "prediction and control horizon", HORIZON_RANGE)
        },
        field(
            "Qy",
            FieldKind::Floats(3),
            "",
            "weights of the output errors [x, y, alpha]",
        ),
        field(
            "Rdu",
            FieldKind::Floats(2),
            "",
            "weights of the input increments",
        ),
        field(
            "u_min",
            FieldKind::Float,
            "fraction of U0",
            "hard lower bound of both inputs",
        ),
        field(
            "u_max",
            FieldKind::Float,
            "fraction of U0",
            "hard upper bound of both inputs",
        ),
        field(
            "max_du",
            FieldKind::OptionalFloat,
            "fraction of U0",
            "hard bound on |du| per step",
        ),
        field(
            "max_current",
            FieldKind::OptionalFloat,
            "A",
            "soft limit on |iL|, |iR|",
        ),
        field(
            "current_limit_between_samples",
            FieldKind::Flag,
            "",
            "also limit the current inside each sample (needs max_current)",
        ),
        count(
            "intra_sample_points",
            "instants per sample of the between-samples current limit",
            INTRA_RANGE,
        ),
        field(
            "max_wheel_speed",
            FieldKind::OptionalFloat,
            "rad/s",
            "soft limit on |wL|, |wR|",
        ),
        field(
            "output_min",
            FieldKind::Floats(3),
            "m, m, rad",
            "soft lower bounds on [x, y, alpha]",
        ),
        field(
            "output_max",
            FieldKind::Floats(3),
            "m, m, rad",
            "soft upper bounds on [x, y, alpha]",
        ),
        field(
            "soft_constraint_weight",
            FieldKind::Float,
            "",
            "linear penalty weight of each soft-constraint slack",
        ),
        field("model", FieldKind::Choice(MODELS), "", "prediction model"),
        count(
            "max_iterations",
            "iteration limit of each QP solve (active-set changes or interior-point iterations)",
            ITERATIONS_RANGE,
        ),
        field(
            "time_limit",
            FieldKind::OptionalFloat,
            "s",
            "wall-time limit of one solve",
        ),
        field(
            "fast_path",
            FieldKind::Flag,
            "",
            "try the unconstrained optimum first, solve the QP only when it violates a limit",
        ),
        field(
            "formulation",
            FieldKind::Choice(FORMULATIONS),
            "",
            "condensed or sparse QP",
        ),
        field(
            "solver",
            FieldKind::Choice(SOLVERS),
            "",
            "QP solver of the constrained steps: active set or Clarabel",
        ),
        field(
            "offset_free",
            FieldKind::Flag,
            "",
            "estimate integrating disturbances and predict with them (no standing error)",
        ),
        field(
            "measured",
            FieldKind::Choice(MEASURED),
            "",
            "what a step measures: full state or no currents (then a Kalman filter estimates)",
        ),
        field(
            "kf_state_noise",
            FieldKind::Floats(4),
            "A, rad/s, m, rad",
            "Kalman filter process noise per sample on [current, wheel speed, position, heading]",
        ),
        field(
            "kf_disturbance_noise",
            FieldKind::Floats(4),
            "fraction of U0, N m, 1, rad/s",
            "Kalman filter random walk per sample of [voltage, wheel torque, speed gain and side \
             slip, yaw rate]",
        ),
        field(
            "kf_measurement_noise",
            FieldKind::Floats(4),
            "A, rad/s, m, rad",
            "Kalman filter measurement noise floor of [current, wheel speed, position, heading]",
        ),
        field(
            "measurement_noise",
            FieldKind::Floats(4),
            "m, rad, 1, 1",
            "declared sensor noise [position, heading, relative speed, relative current]; the \
             filter's measurement covariance follows it (zero: none declared)",
        ),
        field(
            "innovation_gate",
            FieldKind::OptionalFloat,
            "σ",
            "the estimator rejects a measured value whose innovation exceeds this many standard \
             deviations (none: take every value)",
        ),
    ];

    /// The setting called `name`.
    pub fn get(&self, name: &str) -> Result<FieldValue> {
        use FieldValue as V;
        Ok(match name {
            "T" => V::Float(self.T),
            "N" => V::Count(self.N),
            "Qy" => V::Floats(self.Qy.to_vec()),
            "Rdu" => V::Floats(self.Rdu.to_vec()),
            "u_min" => V::Float(self.u_min),
            "u_max" => V::Float(self.u_max),
            "max_du" => V::OptionalFloat(self.max_du),
            "max_current" => V::OptionalFloat(self.max_current),
            "current_limit_between_samples" => V::Flag(self.current_limit_between_samples),
            "intra_sample_points" => V::Count(self.intra_sample_points),
            "max_wheel_speed" => V::OptionalFloat(self.max_wheel_speed),
            "output_min" => V::Floats(self.output_min.to_vec()),
            "output_max" => V::Floats(self.output_max.to_vec()),
            "soft_constraint_weight" => V::Float(self.soft_constraint_weight),
            "model" => V::Choice(self.model.as_str().into()),
            "max_iterations" => V::Count(self.max_iterations as usize),
            "time_limit" => V::OptionalFloat(self.time_limit),
            "fast_path" => V::Flag(self.fast_path),
            "formulation" => V::Choice(self.formulation.as_str().into()),
            "solver" => V::Choice(self.solver.as_str().into()),
            "offset_free" => V::Flag(self.offset_free),
            "measured" => V::Choice(self.measured.as_str().into()),
            "kf_state_noise" => V::Floats(self.kf_state_noise.to_vec()),
            "kf_disturbance_noise" => V::Floats(self.kf_disturbance_noise.to_vec()),
            "kf_measurement_noise" => V::Floats(self.kf_measurement_noise.to_vec()),
            "measurement_noise" => V::Floats(self.measurement_noise.to_vec()),
            "innovation_gate" => V::OptionalFloat(self.innovation_gate),
            _ => return Err(unknown(name)),
        })
    }

    /// Sets the setting called `name`; a value of the wrong kind is an error naming the field.
    /// The result is checked by [`MpcConfig::new`], not here.
    pub fn set(&mut self, name: &str, value: FieldValue) -> Result<()> {
        use FieldValue as V;
        let wrong = |v: &FieldValue| {
            let info = Self::FIELDS.iter().find(|f| f.name == name);
            let expected = info.map_or("?".to_string(), |f| format!("{:?}", f.kind));
            Error::invalid(name, format!("{v:?}"), &format!("expected {expected}"))
        };
        match (name, value) {
            ("T", V::Float(v)) => self.T = v,
            ("N", V::Count(v)) => self.N = v,
            ("Qy", V::Floats(v)) => self.Qy = array(name, &v)?,
            ("Rdu", V::Floats(v)) => self.Rdu = array(name, &v)?,
            ("u_min", V::Float(v)) => self.u_min = v,
            ("u_max", V::Float(v)) => self.u_max = v,
            ("max_du", V::OptionalFloat(v)) => self.max_du = v,
            ("max_current", V::OptionalFloat(v)) => self.max_current = v,
            ("current_limit_between_samples", V::Flag(v)) => self.current_limit_between_samples = v,
            ("intra_sample_points", V::Count(v)) => self.intra_sample_points = v,
            ("max_wheel_speed", V::OptionalFloat(v)) => self.max_wheel_speed = v,
            ("output_min", V::Floats(v)) => self.output_min = array(name, &v)?,
            ("output_max", V::Floats(v)) => self.output_max = array(name, &v)?,
            ("soft_constraint_weight", V::Float(v)) => self.soft_constraint_weight = v,
            ("model", V::Choice(s)) => self.model = ModelKind::parse(&s)?,
            ("max_iterations", V::Count(v)) => {
                self.max_iterations =
                    u32::try_from(v).map_err(|_| Error::invalid(name, v, "must fit in 32 bits"))?
            }
            ("time_limit", V::OptionalFloat(v)) => self.time_limit = v,
            ("fast_path", V::Flag(v)) => self.fast_path = v,
            ("formulation", V::Choice(s)) => self.formulation = Formulation::parse(&s)?,
            ("solver", V::Choice(s)) => self.solver = Solver::parse(&s)?,
            ("offset_free", V::Flag(v)) => self.offset_free = v,
            ("measured", V::Choice(s)) => self.measured = Measured::parse(&s)?,
            ("kf_state_noise", V::Floats(v)) => self.kf_state_noise = array(name, &v)?,
            ("kf_disturbance_noise", V::Floats(v)) => self.kf_disturbance_noise = array(name, &v)?,
            ("kf_measurement_noise", V::Floats(v)) => self.kf_measurement_noise = array(name, &v)?,
            ("measurement_noise", V::Floats(v)) => self.measurement_noise = array(name, &v)?,
            ("innovation_gate", V::OptionalFloat(v)) => self.innovation_gate = v,
            (n, v) if Self::FIELDS.iter().any(|f| f.name == n) => return Err(wrong(&v)),
            (n, _) => return Err(unknown(n)),
        }
        Ok(())
    }

    /// Checks every setting; the error names the first bad field and its value.
    pub fn validate(&self) -> Result<()> {
        positive("T", self.T)?;
        if self.T > 10.0 {
            return Err(Error::invalid("T", self.T, "sample time above 10 s"));
        }
        // below a microsecond a path's steps (duration / T) no longer fit the step counter
        if self.T < 1e-6 {
            return Err(Error::invalid(
                "T",
                crate::error::shown(self.T),
                "sample time below 1 µs",
            ));
        }
        if self.N == 0 || self.N > MAX_HORIZON {
            return Err(Error::invalid("N", self.N, HORIZON_RANGE));
        }
        #[cfg(not(feature = "std"))]
        if self.solver == Solver::Clarabel {
            return Err(Error::invalid(
                "solver",
                "clarabel",
                "this build has no Clarabel (the core without its `std` feature)",
            ));
        }
        for (i, &q) in self.Qy.iter().enumerate() {
            non_negative(&format!("Qy[{i}]"), q)?;
        }
        for (i, &r) in self.Rdu.iter().enumerate() {
            positive(&format!("Rdu[{i}]"), r)?;
        }
        finite("u_min", self.u_min)?;
        finite("u_max", self.u_max)?;
        if self.u_min > self.u_max {
            return Err(Error::invalid(
                "u_min",
                self.u_min,
                &format!("must not exceed u_max = {}", self.u_max),
            ));
        }
        if let Some(d) = self.max_du {
            positive("max_du", d)?;
        }
        if let Some(i) = self.max_current {
            positive("max_current", i)?;
        }
        if let Some(w) = self.max_wheel_speed {
            positive("max_wheel_speed", w)?;
        }
        if self.current_limit_between_samples {
            if self.max_current.is_none() {
                return Err(Error::invalid(
                    "current_limit_between_samples",
                    true,
                    "needs max_current to be set",
                ));
            }
            if self.intra_sample_points == 0 || self.intra_sample_points > 64 {
                return Err(Error::invalid(
                    "intra_sample_points",
                    self.intra_sample_points,
                    INTRA_RANGE,
                ));
            }
        }
        for i in 0..3 {
            let (lo, hi) = (self.output_min[i], self.output_max[i]);
            if lo.is_nan()
                || hi.is_nan()
                || lo > hi
                || lo == f64::INFINITY
                || hi == f64::NEG_INFINITY
            {
                return Err(Error::invalid(
                    &format!("output_min[{i}]/output_max[{i}]"),
                    format!("[{lo}, {hi}]"),
                    "need output_min <= output_max, not NaN",
                ));
            }
        }
        positive("soft_constraint_weight", self.soft_constraint_weight)?;
        if let Some(t) = self.time_limit {
            positive("time_limit", t)?;
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", 0, ITERATIONS_RANGE));
        }
        // zero process noise is allowed (a model trusted exactly); the measurement noise must
        // be positive so the innovation covariance stays invertible
        // bounded so their squares and the covariances stay finite (1e160 once made every
        // other step fail on the innovation covariance)
        for (name, v) in [
            ("kf_state_noise", &self.kf_state_noise),
            ("kf_disturbance_noise", &self.kf_disturbance_noise),
            ("measurement_noise", &self.measurement_noise),
        ] {
            for (i, &s) in v.iter().enumerate() {
                within(&format!("{name}[{i}]"), s, 0.0, MAX_NOISE)?;
            }
        }
        for (i, &s) in self.kf_measurement_noise.iter().enumerate() {
            within(
                &format!("kf_measurement_noise[{i}]"),
                s,
                MIN_MEASUREMENT_NOISE,
                MAX_NOISE,
            )?;
        }
        if let Some(g) = self.innovation_gate {
            positive("innovation_gate", g)?;
        }
        Ok(())
    }
}

fn unknown(name: &str) -> Error {
    let names: Vec<&str> = MpcSettings::FIELDS.iter().map(|f| f.name).collect();
    Error::invalid(
        "MpcConfig field",
        name,
        &format!("unknown name (known: {})", names.join(", ")),
    )
}

fn array<const K: usize>(name: &str, v: &[f64]) -> Result<[f64; K]> {
    v.try_into()
        .map_err(|_| Error::shape(name, format!("({K},)"), format!("({},)", v.len())))
}

/// Validated MPC settings: the only configuration a [`crate::Controller`] accepts. Read the
/// settings through `Deref` (`config.N`); change them with [`MpcConfig::with`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MpcConfig(MpcSettings);

impl MpcConfig {
    /// Checks the settings; the error names the first bad field and its value.
    pub fn new(settings: MpcSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self(settings))
    }

    /// A copy with `change` applied, checked again.
    pub fn with(&self, change: impl FnOnce(&mut MpcSettings)) -> Result<Self> {
        let mut s = self.0.clone();
        change(&mut s);
        Self::new(s)
    }

    /// The settings as plain data.
    pub fn settings(&self) -> &MpcSettings {
        &self.0
    }
}

impl std::ops::Deref for MpcConfig {
    type Target = MpcSettings;
    fn deref(&self) -> &MpcSettings {
        &self.0
    }
}

impl TryFrom<MpcSettings> for MpcConfig {
    type Error = Error;
    fn try_from(s: MpcSettings) -> Result<Self> {
        Self::new(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_bad_fields_are_named() {
        assert!(MpcSettings::default().validate().is_ok());
        let d = MpcSettings::default;
        let cases: Vec<(MpcSettings, &str)> = vec![
            (MpcSettings { T: 0.0, ..d() }, "`T`"),
            (MpcSettings { N: 0, ..d() }, "`N`"),
            (MpcSettings { N: 100_000, ..d() }, "`N`"),
            (
                MpcSettings {
                    Qy: [1.0, -1.0, 1.0],
                    ..d()
                },
                "`Qy[1]`",
            ),
            (
                MpcSettings {
                    Rdu: [f64::NAN, 1.0],
                    ..d()
                },
                "`Rdu[0]`",
            ),
            (
                MpcSettings {
                    u_min: 1.0,
                    u_max: 0.0,
                    ..d()
                },
                "`u_min`",
            ),
            (
                MpcSettings {
                    max_current: Some(-4.0),
                    ..d()
                },
                "`max_current`",
            ),
            (
                MpcSettings {
                    max_du: Some(0.0),
                    ..d()
                },
                "`max_du`",
            ),
            (
                MpcSettings {
                    current_limit_between_samples: true,
                    ..d()
                },
                "`current_limit_between_samples`",
            ),
        ];
        for (s, field) in cases {
            let msg = MpcConfig::new(s).unwrap_err().to_string();
            assert!(msg.contains(field), "{msg} lacks {field}");
        }
    }

    #[test]
    fn a_count_out_of_range_gets_the_schemas_reason() {
        assert_eq!(
            HORIZON_RANGE,
            format!("horizon must be in 1..={MAX_HORIZON}")
        );
        for f in MpcSettings::FIELDS {
            if f.kind != FieldKind::Count {
                assert!(f.range.is_empty(), "{}", f.name);
                continue;
            }
            assert!(!f.range.is_empty(), "{} has no range", f.name);
            let mut s = MpcSettings {
                current_limit_between_samples: true,
                max_current: Some(4.0),
                ..Default::default()
            };
            s.set(f.name, FieldValue::Count(0)).unwrap();
            let msg = s.validate().unwrap_err().to_string();
            assert!(msg.ends_with(f.range), "{}: {msg}", f.name);
        }
    }

    #[test]
    fn every_schema_field_reads_and_writes_back_by_name() {
        let mut s = MpcSettings::default();
        for f in MpcSettings::FIELDS {
            let v = s.get(f.name).unwrap();
            s.set(f.name, v.clone()).unwrap();
            assert_eq!(s.get(f.name).unwrap(), v, "{}", f.name);
        }
        assert_eq!(s, MpcSettings::default());
        s.set("N", FieldValue::Count(17)).unwrap();
        assert_eq!(s.N, 17);
        let wrong = s.set("N", FieldValue::Float(1.0)).unwrap_err().to_string();
        assert!(wrong.contains("`N`"), "{wrong}");
        let unknown = s
            .set("horizon", FieldValue::Count(3))
            .unwrap_err()
            .to_string();
        assert!(
            unknown.contains("horizon") && unknown.contains("known: T, N"),
            "{unknown}"
        );
        let measured = s.set("measured", FieldValue::Choice("pose".into()));
        assert!(measured
            .unwrap_err()
            .to_string()
            .contains("`measured` = pose"));
        let bad = MpcSettings {
            kf_measurement_noise: [0.1, 0.0, 0.1, 0.1],
            ..MpcSettings::default()
        };
        let msg = MpcConfig::new(bad).unwrap_err().to_string();
        assert!(msg.contains("`kf_measurement_noise[1]`"), "{msg}");
        let model = s.set("model", FieldValue::Choice("linear".into()));
        assert!(model.unwrap_err().to_string().contains("`model` = linear"));
    }
}
