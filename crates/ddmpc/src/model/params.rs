//! Robot parameters, eqs (1)–(8). Field names are the paper's symbols.
#![allow(non_snake_case)]

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use crate::error::{within, Result};
use crate::limits::PARAM_RANGE;

/// Physical parameters of the robot (SI units). The defaults are a plausible 2 kg robot on a
/// 10 V supply (the paper's source values are not published); see docs/model.md §9.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams {
    /// Armature resistance \[Ω\].
    pub R: f64,
    /// Shared resistance \[Ω\].
    pub Rz: f64,
    /// Armature inductance \[H\].
    pub L: f64,
    /// Back-EMF = torque constant \[V·s/rad\].
    pub K: f64,
    /// Motor + wheel inertia, motor side \[kg·m²\].
    pub J: f64,
    /// Motor rotational resistance \[N·m·s/rad\].
    pub kr: f64,
    /// Supply voltage \[V\].
    pub U0: f64,
    /// Wheel radius \[m\].
    pub r: f64,
    /// Gearbox ratio \[-\].
    pub pG: f64,
    /// Left wheel distance from B \[m\].
    pub lL: f64,
    /// Right wheel distance from B \[m\].
    pub lR: f64,
    /// Distance of the centre of gravity T from B \[m\].
    pub lT: f64,
    /// Mass \[kg\].
    pub m: f64,
    /// Chassis inertia about T \[kg·m²\].
    pub JT: f64,
    /// Translational resistance \[N·s/m\].
    pub kv: f64,
    /// Rotational resistance \[N·m·s/rad\].
    pub kw: f64,
    /// Beyond the paper: the chassis terms of a centre of mass `lT` ahead of the axle, a
    /// forward force `m lT ω_B²` and a yaw moment `−m lT v_B ω_B` (docs/model.md §1). Off is
    /// the paper's model.
    pub com_coupling: bool,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self {
            R: 0.5,
            Rz: 0.1,
            L: 1e-3,
            K: 0.012,
            J: 2e-5,
            kr: 1e-5,
            U0: 10.0,
            r: 0.05,
            pG: 5.0,
            lL: 0.15,
            lR: 0.15,
            lT: 0.05,
            m: 2.0,
            JT: 0.03,
            kv: 0.5,
            kw: 0.05,
            com_coupling: false,
        }
    }
}

impl RobotParams {
    /// Names of the numeric fields in declaration order, as used by `values`/`set` and in
    /// error messages (`com_coupling` is the one switch beside them).
    pub const FIELDS: [&'static str; 16] = [
        "R", "Rz", "L", "K", "J", "kr", "U0", "r", "pG", "lL", "lR", "lT", "m", "JT", "kv", "kw",
    ];

    /// Every quantity at most [`PARAM_RANGE`]`.1`; those that physics needs strictly positive
    /// at least [`PARAM_RANGE`]`.0`, the others (`lT`, `kr`, `kv`, `kw`) at least 0.
    pub fn validate(&self) -> Result<()> {
        let (lo, hi) = PARAM_RANGE;
        for (name, v) in self.values() {
            match name {
                "lT" | "kr" | "kv" | "kw" => within(name, v, 0.0, hi)?,
                _ => within(name, v, lo, hi)?,
            };
        }
        Ok(())
    }

    /// `(name, value)` for every field.
    pub fn values(&self) -> [(&'static str, f64); 16] {
        let v = [
            self.R, self.Rz, self.L, self.K, self.J, self.kr, self.U0, self.r, self.pG, self.lL,
            self.lR, self.lT, self.m, self.JT, self.kv, self.kw,
        ];
        let mut out = [("", 0.0); 16];
        for (i, (name, value)) in Self::FIELDS.iter().zip(v).enumerate() {
            out[i] = (name, value);
        }
        out
    }

    /// Sets one field by name; unknown names are an error. The result is not validated here.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let slot = match name {
            "R" => &mut self.R,
            "Rz" => &mut self.Rz,
            "L" => &mut self.L,
            "K" => &mut self.K,
            "J" => &mut self.J,
            "kr" => &mut self.kr,
            "U0" => &mut self.U0,
            "r" => &mut self.r,
            "pG" => &mut self.pG,
            "lL" => &mut self.lL,
            "lR" => &mut self.lR,
            "lT" => &mut self.lT,
            "m" => &mut self.m,
            "JT" => &mut self.JT,
            "kv" => &mut self.kv,
            "kw" => &mut self.kw,
            _ => {
                return Err(crate::Error::invalid(
                    "RobotParams field",
                    name,
                    "unknown parameter name",
                ))
            }
        };
        *slot = value;
        Ok(())
    }

    /// Wheel radius over gear ratio, `r_G = r / p_G`.
    pub fn r_g(&self) -> f64 {
        self.r / self.pG
    }

    /// Chassis inertia about B, `J_B = J_T + m l_T²`.
    pub fn j_b(&self) -> f64 {
        self.JT + self.m * self.lT * self.lT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert!(RobotParams::default().validate().is_ok());
    }

    #[test]
    fn every_bad_field_is_named() {
        for name in RobotParams::FIELDS {
            let mut p = RobotParams::default();
            p.set(name, f64::NAN).unwrap();
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(&format!("`{name}`")), "{msg}");
            assert!(msg.contains("NaN"), "{msg}");
            let mut p = RobotParams::default();
            p.set(name, -1.0).unwrap();
            assert!(p.validate().is_err(), "{name} = -1 accepted");
        }
        let mut p = RobotParams::default();
        p.set("lT", 0.0).unwrap();
        assert!(p.validate().is_ok());
        p.set("m", 0.0).unwrap();
        assert!(p.validate().is_err());
        assert!(p.set("nope", 1.0).is_err());
    }
}
