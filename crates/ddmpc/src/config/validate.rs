//! The checks of [`MpcSettings::validate`]: each setting within the bounds the schema states,
//! and the rules between settings.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

#[cfg(not(feature = "std"))]
use super::Solver;
use super::{
    MpcSettings, HORIZON_RANGE, INTRA_RANGE, ITERATIONS_RANGE, MAX_HORIZON,
    MAX_INTRA_SAMPLE_POINTS, MAX_SAMPLE_TIME_S, MIN_SAMPLE_TIME_S,
};
use crate::error::{finite, non_negative, positive, within, Error, Result};
use crate::limits::{MAX_NOISE, MIN_MEASUREMENT_NOISE};

impl MpcSettings {
    /// Checks every setting; the error names the first bad field and its value.
    pub fn validate(&self) -> Result<()> {
        positive("T", self.T)?;
        if self.T > MAX_SAMPLE_TIME_S {
            return Err(Error::invalid(
                "T",
                self.T,
                &format!("sample time above {MAX_SAMPLE_TIME_S} s"),
            ));
        }
        // below a microsecond a path's steps (duration / T) no longer fit the step counter
        if self.T < MIN_SAMPLE_TIME_S {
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
            if self.intra_sample_points == 0 || self.intra_sample_points > MAX_INTRA_SAMPLE_POINTS {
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

#[cfg(test)]
mod tests {
    use super::super::{Bounds, FieldKind, FieldValue, MpcConfig};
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

    /// Settings under which every count is checked (the intra-sample points only are with the
    /// between-samples limit on).
    fn every_count_checked() -> MpcSettings {
        MpcSettings {
            current_limit_between_samples: true,
            max_current: Some(4.0),
            ..Default::default()
        }
    }

    #[test]
    fn a_count_out_of_range_gets_the_schemas_reason() {
        assert_eq!(
            HORIZON_RANGE,
            format!("horizon must be in 1..={MAX_HORIZON}")
        );
        assert_eq!(
            INTRA_RANGE,
            format!("must be in 1..={MAX_INTRA_SAMPLE_POINTS}")
        );
        for f in MpcSettings::FIELDS {
            if f.kind != FieldKind::Count {
                assert!(f.range.is_empty(), "{}", f.name);
                continue;
            }
            assert!(!f.range.is_empty(), "{} has no range", f.name);
            let mut s = every_count_checked();
            s.set(f.name, FieldValue::Count(0)).unwrap();
            let msg = s.validate().unwrap_err().to_string();
            assert!(msg.ends_with(f.range), "{}: {msg}", f.name);
        }
    }

    /// `v` in the field's kind (for a list, as its first entry).
    fn value(s: &MpcSettings, name: &str, v: f64) -> FieldValue {
        match s.get(name).unwrap() {
            FieldValue::Float(_) => FieldValue::Float(v),
            FieldValue::OptionalFloat(_) => FieldValue::OptionalFloat(Some(v)),
            FieldValue::Count(_) => FieldValue::Count(v as usize),
            FieldValue::Floats(mut all) => {
                all[0] = v;
                FieldValue::Floats(all)
            }
            other => other,
        }
    }

    /// Whether the settings take `v` for `name` (set and validated).
    fn accepts(name: &str, v: f64) -> bool {
        let mut s = every_count_checked();
        let v = value(&s, name, v);
        match s.set(name, v).and_then(|()| s.validate()) {
            Ok(()) => true,
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(name), "{name}: {msg}");
                false
            }
        }
    }

    #[test]
    fn validate_takes_the_stated_bounds_and_nothing_beyond() {
        let mut checked = 0;
        for f in MpcSettings::FIELDS {
            let name = f.name;
            let (inside, outside): (Vec<f64>, Vec<f64>) = match f.bounds {
                Bounds::Within(lo, hi) => {
                    let below = if lo > 0.0 { lo * 0.5 } else { lo - 1.0 };
                    (vec![lo, hi], vec![below, hi * 2.0, f64::NAN])
                }
                Bounds::Positive => (vec![1e-3, 1e3], vec![0.0, -1.0, f64::INFINITY]),
                Bounds::NonNegative => (vec![0.0, 1e3], vec![-1e-3, f64::NAN]),
                Bounds::Finite => (vec![-1e3, 1e3], vec![f64::NAN, f64::NEG_INFINITY]),
                Bounds::Count(lo, Some(hi)) => (
                    vec![lo as f64, hi as f64],
                    vec![lo as f64 - 1.0, hi as f64 + 1.0],
                ),
                Bounds::Count(_, None) | Bounds::Any | Bounds::Rule(_) => continue,
            };
            for v in inside {
                assert!(accepts(name, v), "{name} refuses {v}");
            }
            for v in outside {
                assert!(!accepts(name, v), "{name} takes {v}");
            }
            checked += 1;
        }
        assert!(checked >= 15, "{checked}");
    }
}
