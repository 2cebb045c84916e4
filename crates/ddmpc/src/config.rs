//! Controller configuration and its validation.

use crate::error::{finite, non_negative, positive, Error, Result};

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

impl ModelKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Paper => "paper",
            ModelKind::Exact => "exact",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "paper" => Ok(ModelKind::Paper),
            "exact" => Ok(ModelKind::Exact),
            _ => Err(Error::invalid(
                "model",
                s,
                "expected \"paper\" or \"exact\"",
            )),
        }
    }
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

    pub fn as_str(self) -> &'static str {
        match self {
            Formulation::Auto => "auto",
            Formulation::Condensed => "condensed",
            Formulation::Sparse => "sparse",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Formulation::Auto),
            "condensed" => Ok(Formulation::Condensed),
            "sparse" => Ok(Formulation::Sparse),
            _ => Err(Error::invalid(
                "formulation",
                s,
                "expected \"auto\", \"condensed\" or \"sparse\"",
            )),
        }
    }
}

/// MPC settings. Defaults are the paper scenario: `T = 0.1 s`, `N = 5`, `Qy = diag(1, 10, 10)`,
/// `Rdu = diag(10, 10)`, `u ∈ [0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Sample time `T` [s].
    pub sample_time_s: f64,
    /// Prediction and control horizon `N` (eq 21 with `N₂ = N₃ = N`).
    pub horizon: usize,
    /// Weights of the output errors `[x̄, ȳ, ᾱ]`.
    pub qy: [f64; 3],
    /// Weights of the input increments `Δu`.
    pub rdu: [f64; 2],
    /// Hard bounds on both absolute inputs (fractions of `U0`), eq (26).
    pub u_min: f64,
    pub u_max: f64,
    /// Hard bound on `|Δu|` per step.
    pub max_du: Option<f64>,
    /// Soft bound on `|i_L|, |i_R|` [A] at the predicted samples.
    pub max_current_a: Option<f64>,
    /// Also bound the current at instants inside each sample (exact intra-sample response).
    pub current_limit_between_samples: bool,
    /// How many instants per sample the between-samples current limit uses.
    pub intra_sample_points: usize,
    /// Soft bound on `|ω_L|, |ω_R|` [rad/s] (motor shaft speeds).
    pub max_wheel_speed_rad_s: Option<f64>,
    /// Soft bounds on the absolute predicted outputs `[x, y, α]` (eq 26); ±∞ for none.
    pub output_min: [f64; 3],
    pub output_max: [f64; 3],
    /// Linear (exact-penalty) weight of each soft-constraint slack.
    pub soft_constraint_weight: f64,
    pub model: ModelKind,
    /// Iteration limit of the interior-point solver.
    pub max_iterations: u32,
    /// Wall-time limit of one solve [s]; `None` for none. A solve that hits it falls back.
    pub time_limit_s: Option<f64>,
    /// Try the unconstrained optimum (Riccati recursion, O(N)) first and skip the interior-point
    /// solve when it satisfies every constraint (it is then the QP's optimum).
    pub fast_path: bool,
    /// Condensed or sparse QP; `Auto` picks by the horizon.
    pub formulation: Formulation,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            sample_time_s: 0.1,
            horizon: 5,
            qy: [1.0, 10.0, 10.0],
            rdu: [10.0, 10.0],
            u_min: 0.0,
            u_max: 1.0,
            max_du: None,
            max_current_a: None,
            current_limit_between_samples: false,
            intra_sample_points: 4,
            max_wheel_speed_rad_s: None,
            output_min: [f64::NEG_INFINITY; 3],
            output_max: [f64::INFINITY; 3],
            soft_constraint_weight: 1e4,
            model: ModelKind::Paper,
            max_iterations: 100,
            time_limit_s: None,
            fast_path: true,
            formulation: Formulation::Auto,
        }
    }
}

impl MpcConfig {
    pub fn validate(&self) -> Result<()> {
        positive("T", self.sample_time_s)?;
        if self.sample_time_s > 10.0 {
            return Err(Error::invalid(
                "T",
                self.sample_time_s,
                "sample time above 10 s",
            ));
        }
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(Error::invalid(
                "N",
                self.horizon,
                &format!("horizon must be in 1..={MAX_HORIZON}"),
            ));
        }
        for (i, &q) in self.qy.iter().enumerate() {
            non_negative(&format!("Qy[{i}]"), q)?;
        }
        for (i, &r) in self.rdu.iter().enumerate() {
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
        if let Some(i) = self.max_current_a {
            positive("max_current", i)?;
        }
        if let Some(w) = self.max_wheel_speed_rad_s {
            positive("max_wheel_speed", w)?;
        }
        if self.current_limit_between_samples {
            if self.max_current_a.is_none() {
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
                    "must be in 1..=64",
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
        if let Some(t) = self.time_limit_s {
            positive("time_limit", t)?;
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", 0, "must be >= 1"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_bad_fields_are_named() {
        assert!(MpcConfig::default().validate().is_ok());
        let cases: Vec<(MpcConfig, &str)> = vec![
            (
                MpcConfig {
                    sample_time_s: 0.0,
                    ..Default::default()
                },
                "`T`",
            ),
            (
                MpcConfig {
                    horizon: 0,
                    ..Default::default()
                },
                "`N`",
            ),
            (
                MpcConfig {
                    horizon: 100_000,
                    ..Default::default()
                },
                "`N`",
            ),
            (
                MpcConfig {
                    qy: [1.0, -1.0, 1.0],
                    ..Default::default()
                },
                "`Qy[1]`",
            ),
            (
                MpcConfig {
                    rdu: [f64::NAN, 1.0],
                    ..Default::default()
                },
                "`Rdu[0]`",
            ),
            (
                MpcConfig {
                    u_min: 1.0,
                    u_max: 0.0,
                    ..Default::default()
                },
                "`u_min`",
            ),
            (
                MpcConfig {
                    max_current_a: Some(-4.0),
                    ..Default::default()
                },
                "`max_current`",
            ),
            (
                MpcConfig {
                    max_du: Some(0.0),
                    ..Default::default()
                },
                "`max_du`",
            ),
            (
                MpcConfig {
                    current_limit_between_samples: true,
                    ..Default::default()
                },
                "`current_limit_between_samples`",
            ),
        ];
        for (cfg, field) in cases {
            let msg = cfg.validate().unwrap_err().to_string();
            assert!(msg.contains(field), "{msg} lacks {field}");
        }
    }
}
