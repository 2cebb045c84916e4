//! Controller configuration: one schema for Rust, Python, the command line and TOML files.
//!
//! [`MpcSettings`] is the plain data (every field public, possibly invalid); [`MpcConfig`] is a
//! validated, immutable copy and the only thing a [`crate::Controller`] accepts, so an invalid
//! configuration cannot reach it. Field names are the same everywhere (the paper's `T`, `N`,
//! `Qy`, `Rdu`). Each setting is declared once, in the table below, with its default, unit,
//! bounds and the part that honours it; [`MpcSettings::FIELDS`] lists them so the binding, the
//! command line, TOML parsing and `docs/config.md` read one table.
#![allow(non_snake_case)] // paper symbols: T, N, Qy, Rdu

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

#[macro_use]
mod schema;
mod choices;
mod validate;

pub use self::choices::{Formulation, Measured, ModelKind, Solver};
use self::schema::Setting;
pub use self::schema::{Bounds, FieldInfo, FieldKind, FieldValue, HonouredBy};
use crate::error::{Error, Result};
use crate::limits::{MAX_NOISE, MIN_MEASUREMENT_NOISE};
use Bounds::{Any, Count, NonNegative, Positive, Rule, Within};

/// [`MAX_HORIZON`] as a literal, for the texts put together at compile time.
macro_rules! max_horizon {
    () => {
        500
    };
}

/// [`MAX_INTRA_SAMPLE_POINTS`] as a literal, for the texts put together at compile time.
macro_rules! max_intra_sample_points {
    () => {
        64
    };
}

/// Largest horizon accepted: beyond it the condensed QP is large and nothing is gained.
pub const MAX_HORIZON: usize = max_horizon!();

/// Most instants per sample of the between-samples current limit.
pub const MAX_INTRA_SAMPLE_POINTS: usize = max_intra_sample_points!();

/// Shortest sample time \[s\]: below a microsecond a path's steps (duration / T) no longer fit
/// the step counter.
pub const MIN_SAMPLE_TIME_S: f64 = 1e-6;

/// Longest sample time \[s\].
pub const MAX_SAMPLE_TIME_S: f64 = 10.0;

const HORIZON_RANGE: &str = concat!("horizon must be in 1..=", max_horizon!());
const INTRA_RANGE: &str = concat!("must be in 1..=", max_intra_sample_points!());
const ITERATIONS_RANGE: &str = "must be >= 1";

settings! {
    /// MPC settings as plain data. Defaults are the paper scenario: `T = 0.1 s`, `N = 5`,
    /// `Qy = diag(1, 10, 10)`, `Rdu = diag(10, 10)`, `u ∈ [0, 1]`. Turn them into an
    /// [`MpcConfig`] with [`MpcConfig::new`], which checks them.
    pub struct MpcSettings {
        /// Sample time \[s\].
        T: f64 = 0.1,
            unit "s", Within(MIN_SAMPLE_TIME_S, MAX_SAMPLE_TIME_S), BothSolvers,
            "sample time";
        /// Prediction and control horizon \[samples\] (eq 21 with `N₂ = N₃ = N`).
        N: usize = 5,
            unit "samples", Count(1, Some(MAX_HORIZON)), BothSolvers, reason HORIZON_RANGE,
            "prediction and control horizon";
        /// Weights of the output errors `[x̄, ȳ, ᾱ]`.
        Qy: [f64; 3] = [1.0, 10.0, 10.0],
            unit "", NonNegative, BothSolvers,
            "weights of the output errors [x, y, alpha]";
        /// Weights of the input increments `Δu`.
        Rdu: [f64; 2] = [10.0, 10.0],
            unit "", Positive, BothSolvers,
            "weights of the input increments";
        /// Hard lower bound of both inputs (fraction of `U0`), eq (26).
        u_min: f64 = 0.0,
            unit "fraction of U0", Rule("finite, <= u_max"), BothSolvers,
            "hard lower bound of both inputs";
        /// Hard upper bound of both inputs (fraction of `U0`), eq (26).
        u_max: f64 = 1.0,
            unit "fraction of U0", Rule("finite, >= u_min"), BothSolvers,
            "hard upper bound of both inputs";
        /// Hard bound on `|Δu|` per step; `None` for none.
        max_du: Option<f64> = None,
            unit "fraction of U0", Positive, BothSolvers,
            "hard bound on |du| per step";
        /// Soft limit on `|i_L|, |i_R|` \[A\] at the predicted samples; `None` for none.
        max_current: Option<f64> = None,
            unit "A", Positive, BothSolvers,
            "soft limit on |iL|, |iR|";
        /// Also limit the current at instants inside each sample (exact intra-sample response).
        current_limit_between_samples: bool = false,
            unit "", Rule("true needs max_current"), BothSolvers,
            "also limit the current inside each sample (needs max_current)";
        /// How many instants per sample the between-samples current limit uses.
        intra_sample_points: usize = 4,
            unit "", Count(1, Some(MAX_INTRA_SAMPLE_POINTS)), BothSolvers, reason INTRA_RANGE,
            "instants per sample of the between-samples current limit";
        /// Soft limit on `|ω_L|, |ω_R|` \[rad/s\] (motor shaft speeds); `None` for none.
        max_wheel_speed: Option<f64> = None,
            unit "rad/s", Positive, BothSolvers,
            "soft limit on |wL|, |wR|";
        /// Soft lower bounds on the absolute predicted outputs `[x, y, α]` (eq 26); −∞ for none.
        output_min: [f64; 3] = [f64::NEG_INFINITY; 3],
            unit "m, m, rad", Rule("each <= output_max, below +inf"), BothSolvers,
            "soft lower bounds on [x, y, alpha]";
        /// Soft upper bounds on the absolute predicted outputs `[x, y, α]` (eq 26); +∞ for none.
        output_max: [f64; 3] = [f64::INFINITY; 3],
            unit "m, m, rad", Rule("each >= output_min, above -inf"), BothSolvers,
            "soft upper bounds on [x, y, alpha]";
        /// Linear (exact-penalty) weight of each soft-constraint slack.
        soft_constraint_weight: f64 = 1e4,
            unit "", Positive, BothSolvers,
            "linear penalty weight of each soft-constraint slack";
        /// Prediction model.
        model: ModelKind = ModelKind::Paper,
            unit "", Any, BothSolvers,
            "prediction model";
        /// Iteration limit of each QP solve, honoured as given: active-set changes (one row added
        /// or dropped) for the active set, interior-point iterations for Clarabel. A solve that
        /// hits it falls back ([`StepStatus::MaxIterations`](crate::StepStatus::MaxIterations)).
        max_iterations: u32 = 1000,
            unit "", Count(1, Some(u32::MAX as usize)), BothSolvers, reason ITERATIONS_RANGE,
            "iteration limit of each QP solve (active-set changes or interior-point iterations)";
        /// Wall-time limit of one QP solve \[s\], counted from the solve's start (the Hessian's
        /// factor included) and checked after the factor, before each warm-start activation,
        /// between the drops of warm-start rows and before each iteration; `None` for none. A
        /// solve that hits it falls back
        /// ([`StepStatus::MaxTime`](crate::StepStatus::MaxTime)).
        time_limit: Option<f64> = None,
            unit "s", Positive, BothSolvers,
            "wall-time limit of one solve";
        /// Try the unconstrained optimum first and skip the QP solve when it satisfies every
        /// constraint (it is then the QP's optimum): up to
        /// [`Solver::ACTIVE_SET_FIRST_UP_TO_HORIZON`] with the active set it is that solver's
        /// first iterate, beyond by a Riccati recursion (O(N)), which the active set skips right
        /// after a step it solved with rows active. `false` reports every step as the QP's.
        fast_path: bool = true,
            unit "", Any, BothSolvers,
            "try the unconstrained optimum first, solve the QP only when it violates a limit";
        /// Condensed or sparse QP for Clarabel; `Auto` picks by the horizon.
        formulation: Formulation = Formulation::Auto,
            unit "", Any, Clarabel,
            "condensed or sparse QP";
        /// Active set or Clarabel; `Auto` picks by the horizon.
        solver: Solver = Solver::Auto,
            unit "", Any, BothSolvers,
            "QP solver of the constrained steps: active set or Clarabel";
        /// Estimate integrating disturbances and predict with them (offset-free tracking); off is
        /// the paper's controller.
        offset_free: bool = false,
            unit "", Any, Estimator,
            "estimate integrating disturbances and predict with them (no standing error)";
        /// What each step measures; anything but `Full` runs the state estimator.
        measured: Measured = Measured::Full,
            unit "", Any, Estimator,
            "what a step measures: full state or no currents (then a Kalman filter estimates)";
        /// Kalman filter: per-sample process noise (standard deviations) of the states
        /// `[current A, wheel speed rad/s, position m, heading rad]`.
        kf_state_noise: [f64; 4] = [0.05, 0.5, 0.001, 0.001],
            unit "A, rad/s, m, rad", Within(0.0, MAX_NOISE), Estimator,
            "Kalman filter process noise per sample on [current, wheel speed, position, heading]";
        /// Kalman filter: per-sample random walk (standard deviations) of the disturbances
        /// `[voltage (fraction of U0), wheel torque N·m, speed gain and side slip (relative),
        /// yaw rate rad/s]`, without declared noise; declared pose noise slows them by the
        /// floor's share of it (`kf_measurement_noise` over the total, 0.1 for 1 cm). Chosen by
        /// a grid over the robustness table on the worst ratio to the run without offset-free:
        /// kinematic walks slower let the paper model's nominal figure eight follow its own
        /// discretisation error no more, faster keep the noisy ±20 % S-curves 1.5× better.
        kf_disturbance_noise: [f64; 4] = [0.015, 0.015, 0.0005, 0.0065],
            unit "fraction of U0, N m, 1, rad/s", Within(0.0, MAX_NOISE), Estimator,
            "Kalman filter random walk per sample of [voltage, wheel torque, speed gain and side \
             slip, yaw rate]";
        /// Kalman filter: measurement noise floor (standard deviations)
        /// `[current A, wheel speed rad/s, position m, heading rad]`, added (in variance) to
        /// [`Self::measurement_noise`].
        kf_measurement_noise: [f64; 4] = [0.005, 0.1, 0.001, 0.001],
            unit "A, rad/s, m, rad", Within(MIN_MEASUREMENT_NOISE, MAX_NOISE), Estimator,
            "Kalman filter measurement noise floor of [current, wheel speed, position, heading]";
        /// The sensors' noise as the simulation's `MeasurementNoise` declares it (standard
        /// deviations): `[position m, heading rad, speed relative, current relative]`, the
        /// relative ones of the reference's wheel speeds and currents. The filter's measurement
        /// covariance follows it; all zero (the default) declares none, and a simulation with
        /// noise then gives its controller the simulated noise.
        measurement_noise: [f64; 4] = [0.0; 4],
            unit "m, rad, 1, 1", Within(0.0, MAX_NOISE), Estimator,
            "declared sensor noise [position, heading, relative speed, relative current]; the \
             filter's measurement covariance follows it (zero: none declared)";
        /// The estimator rejects a measured value whose innovation exceeds this many standard
        /// deviations of its prediction (`|e_i| > g·√S_ii`, the normalised innovation); `None`
        /// takes every value. A value rejected for several samples in a row is gated ever more
        /// widely (a real jump is taken in, a value no state could produce never).
        innovation_gate: Option<f64> = Some(100.0),
            unit "σ", Positive, Estimator,
            "the estimator rejects a measured value whose innovation exceeds this many standard \
             deviations (none: take every value)";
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

    /// The struct's fields in order, as its `Debug` output names them.
    fn struct_fields() -> Vec<String> {
        format!("{:#?}", MpcSettings::default())
            .lines()
            .filter_map(|l| {
                let name = l.strip_prefix("    ")?.split(':').next()?;
                let ident =
                    !name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_');
                ident.then(|| name.to_string())
            })
            .collect()
    }

    #[test]
    fn the_schema_lists_every_field_of_the_struct_once_in_order() {
        let names: Vec<&str> = MpcSettings::FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(names, struct_fields());
        assert_eq!(names.len(), 27);
    }

    /// A value of `v`'s kind other than `v`.
    fn another(v: FieldValue, info: &FieldInfo) -> FieldValue {
        use FieldValue as V;
        match (v, info.kind) {
            (V::Float(x), _) => V::Float(x + 0.5),
            (V::OptionalFloat(Some(_)), _) => V::OptionalFloat(None),
            (V::OptionalFloat(None), _) => V::OptionalFloat(Some(3.0)),
            (V::Count(n), _) => V::Count(n + 1),
            (V::Flag(b), _) => V::Flag(!b),
            (V::Floats(xs), _) => V::Floats(
                xs.iter()
                    .map(|x| if x.is_finite() { x + 1.0 } else { 0.0 })
                    .collect(),
            ),
            (V::Choice(s), FieldKind::Choice(names)) => {
                V::Choice(names.iter().find(|n| **n != s).unwrap().to_string())
            }
            (V::Choice(_), kind) => panic!("{}: a choice of kind {kind:?}", info.name),
        }
    }

    #[test]
    fn set_and_get_reach_the_same_field_and_no_other() {
        let default = MpcSettings::default();
        for f in MpcSettings::FIELDS {
            let mut s = MpcSettings::default();
            let v = another(s.get(f.name).unwrap(), f);
            s.set(f.name, v.clone()).unwrap();
            assert_eq!(s.get(f.name).unwrap(), v, "{}", f.name);
            for other in MpcSettings::FIELDS.iter().filter(|o| o.name != f.name) {
                assert_eq!(
                    s.get(other.name).unwrap(),
                    default.get(other.name).unwrap(),
                    "setting {} changed {}",
                    f.name,
                    other.name
                );
            }
            assert_ne!(s, default, "{}", f.name);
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
        assert_eq!(wrong, "invalid `N` = Float(1.0): expected Count");
        let short = s.set("Qy", FieldValue::Floats(vec![1.0])).unwrap_err();
        assert_eq!(short.to_string(), "`Qy` has shape (1,), expected (3,)");
        let big = s.set("max_iterations", FieldValue::Count(1 << 33));
        assert!(big
            .unwrap_err()
            .to_string()
            .ends_with("must fit in 32 bits"));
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
        assert_eq!(
            model.unwrap_err().to_string(),
            "invalid `model` = linear: expected one of \"paper\", \"exact\""
        );
    }

    #[test]
    fn range_texts_come_from_the_constants_and_the_choice_tables() {
        let info = |name: &str| MpcSettings::FIELDS.iter().find(|f| f.name == name).unwrap();
        assert_eq!(info("N").range_text(), format!("1..={MAX_HORIZON}"));
        assert_eq!(info("T").range_text(), "[1e-6, 10]");
        assert_eq!(info("Qy").range_text(), "each >= 0");
        assert_eq!(info("max_current").range_text(), "> 0 or none");
        assert_eq!(info("kf_state_noise").range_text(), "each [0, 1e6]");
        assert_eq!(info("fast_path").range_text(), "");
        assert_eq!(
            info("solver").range_text(),
            "\"auto\" | \"active_set\" | \"clarabel\""
        );
        for (name, kind) in [
            ("model", ModelKind::Exact.as_str()),
            ("formulation", Formulation::Sparse.as_str()),
            ("solver", Solver::ActiveSet.as_str()),
            ("measured", Measured::NoCurrents.as_str()),
        ] {
            assert!(info(name).range_text().contains(kind), "{name}");
        }
        assert_eq!(info("formulation").honoured_by.as_str(), "Clarabel");
    }
}
