//! The reference robot, eqs (14)–(16): its point at one instant and the ring of samples the
//! window keeps. Its dynamic states come from the discrete inversion (`inversion.rs`).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use nalgebra::{Vector2, Vector4};

use crate::error::{Error, Result};
use crate::reference::trajectory::{PathPoint, Trajectory};
use crate::ring::RingStart;

/// Below this reference speed \[m/s\] the heading `α_r` is undefined.
pub const MIN_REFERENCE_SPEED: f64 = 1e-6;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// The reference robot at one instant: pose, eqs (14)–(16), and the rates of `v_r`, `ω_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    /// `x_r` (m).
    pub x: f64,
    /// `y_r` (m).
    pub y: f64,
    /// `atan2(ẏ_r, ẋ_r)`, wrapped; continuous along time in [`Reference`].
    pub alpha: f64,
    /// `v_r`, eq (14) (m/s).
    pub v: f64,
    /// `ω_r`, eq (16) (rad/s).
    pub omega: f64,
    /// `dv_r/dt` (m/s²).
    pub dv: f64,
    /// `dω_r/dt` (rad/s²).
    pub domega: f64,
}

/// Eqs (14)–(16), eq (16) without the misprinted square root.
pub fn reference_point(traj: &dyn Trajectory, t: f64) -> Result<ReferencePoint> {
    point_from_path(&traj.eval(t), t)
}

/// Eqs (14)–(16) at one evaluated point of a trajectory (`t` only names it in errors).
pub(crate) fn point_from_path(p: &PathPoint, t: f64) -> Result<ReferencePoint> {
    if let Some(v) = p.x.iter().chain(p.y.iter()).find(|v| !v.is_finite()) {
        return Err(Error::invalid(
            &format!("trajectory at t = {t}"),
            v,
            "must be finite",
        ));
    }
    let [x, xd, xdd, xddd, _] = p.x;
    let [y, yd, ydd, yddd, _] = p.y;
    let v2 = xd * xd + yd * yd;
    let v = v2.sqrt();
    if v < MIN_REFERENCE_SPEED {
        return Err(Error::invalid(
            &format!("trajectory speed v_r at t = {t}"),
            v,
            "the trajectory stops, so its heading alpha_r is undefined",
        ));
    }
    let num = xd * ydd - yd * xdd;
    let dv2 = 2.0 * (xd * xdd + yd * ydd);
    let rp = ReferencePoint {
        x,
        y,
        alpha: yd.atan2(xd),
        v,
        omega: num / v2,
        dv: dv2 / (2.0 * v),
        domega: ((xd * yddd - yd * xddd) * v2 - num * dv2) / (v2 * v2),
    };
    // Huge but finite positions can still overflow the squares above.
    for (name, val) in [
        ("v_r", rp.v),
        ("omega_r", rp.omega),
        ("dv_r", rp.dv),
        ("domega_r", rp.domega),
    ] {
        if !val.is_finite() {
            return Err(Error::invalid(
                &format!("trajectory {name} at t = {t}"),
                val,
                "must be finite",
            ));
        }
    }
    Ok(rp)
}

/// One sample of the reference robot: what the window keeps per step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// `[x_r, y_r, α_r]`, `α_r` continuous along the window.
    pub pose: [f64; 3],
    /// `v_r(k)` (m/s).
    pub v: f64,
    /// `ω_r(k)` (rad/s).
    pub omega: f64,
    /// `x_D,r(k) = [i_L, i_R, ω_L, ω_R]`.
    pub x_d: Vector4<f64>,
    /// `u_D,r(k)`; known once sample `k + 1` is.
    pub u_d: Vector2<f64>,
}

/// The reference at consecutive samples `first()..end()` of `t_k = k T`, with the dynamic
/// states that obey the discrete model, in a ring of fixed capacity: extending it past the
/// capacity drops the oldest sample. `u_d(k)` is known for `first()..end() − 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// `T` (s).
    pub sample_time_s: f64,
    start: RingStart,
    len: usize,
    slots: Vec<Sample>,
}

impl Reference {
    /// [`Self::with_capacity`], or [`Error::OutOfMemory`] when the ring cannot be reserved.
    pub(crate) fn try_with_capacity(sample_time_s: f64, capacity: usize) -> Result<Self> {
        let n = capacity.max(2);
        let mut slots = crate::error::try_vec("reference", n)?;
        slots.resize(n, Sample::default());
        Ok(Self {
            sample_time_s,
            start: RingStart::default(),
            len: 0,
            slots,
        })
    }

    /// An empty ring for `capacity` samples.
    pub(crate) fn with_capacity(sample_time_s: f64, capacity: usize) -> Self {
        Self {
            sample_time_s,
            start: RingStart::default(),
            len: 0,
            slots: vec![Sample::default(); capacity.max(2)],
        }
    }

    /// Number of samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The first sample held.
    pub fn first(&self) -> usize {
        self.start.first()
    }

    /// One past the last sample held.
    pub fn end(&self) -> usize {
        self.first() + self.len
    }

    /// Whether sample `k` is held.
    pub fn contains(&self, k: usize) -> bool {
        k >= self.first() && k < self.end()
    }

    /// Sample `k`; it must be held (see [`Self::contains`]).
    #[inline]
    pub fn sample(&self, k: usize) -> &Sample {
        debug_assert!(
            self.contains(k),
            "sample {k} outside {}..{}",
            self.first(),
            self.end()
        );
        &self.slots[self.start.slot(k, self.slots.len())]
    }

    /// `[x_r, y_r, α_r](k)`.
    #[inline]
    pub fn pose(&self, k: usize) -> [f64; 3] {
        self.sample(k).pose
    }

    /// `v_r(k)`.
    #[inline]
    pub fn v(&self, k: usize) -> f64 {
        self.sample(k).v
    }

    /// `ω_r(k)`.
    #[inline]
    pub fn omega(&self, k: usize) -> f64 {
        self.sample(k).omega
    }

    /// `x_D,r(k)`.
    #[inline]
    pub fn x_d(&self, k: usize) -> Vector4<f64> {
        self.sample(k).x_d
    }

    /// `u_D,r(k)`, for `k < end() − 1`.
    #[inline]
    pub fn u_d(&self, k: usize) -> Vector2<f64> {
        debug_assert!(k + 1 < self.end(), "u_d({k}) needs sample {}", k + 1);
        self.sample(k).u_d
    }

    /// Restarts the ring at sample `k`.
    pub(crate) fn reset(&mut self, k: usize, s: Sample) {
        let n = self.slots.len();
        self.start = RingStart::at(k, n);
        self.len = 1;
        self.slots[self.start.slot(k, n)] = s;
    }

    /// Drops the samples from `end` on.
    pub(crate) fn truncate(&mut self, end: usize) {
        self.len = end.saturating_sub(self.first()).min(self.len);
    }

    /// The last sample held, mutably (its `u_d` is written when the next one is known).
    pub(super) fn last_mut(&mut self) -> &mut Sample {
        let (n, i) = (self.slots.len(), self.end() - 1);
        &mut self.slots[self.start.slot(i, n)]
    }

    /// Appends the sample `end()`, dropping the oldest when full.
    pub(super) fn push(&mut self, s: Sample) {
        let n = self.slots.len();
        let k = self.end();
        self.slots[self.start.slot(k, n)] = s;
        if self.len == n {
            self.start.advance(n);
        } else {
            self.len += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        use std::f64::consts::PI;
        for a in [-7.0, -PI, -3.0, 0.0, 3.0, PI, 7.0, 100.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(-PI), PI);
    }
}
