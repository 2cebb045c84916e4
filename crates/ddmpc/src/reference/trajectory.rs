//! Reference paths `(x_r(t), y_r(t))` with time derivatives up to order 4.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use std::f64::consts::PI;
use std::fmt::Debug;

use crate::error::{finite, positive, Error, Result};
use crate::reference::jet::Jet;

/// Position and derivatives at one instant: `x[k] = d^k x_r / dt^k`, `k = 0..=4`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// `x(t)` and its first four derivatives.
    pub x: [f64; 5],
    /// `y(t)` and its first four derivatives.
    pub y: [f64; 5],
}

/// A reference trajectory. It must be defined (and smooth) a little past `duration_s` too:
/// the prediction horizon looks beyond the last control step. Implementors derive `Clone`;
/// a controller keeps its own copy.
pub trait Trajectory: Send + Sync + Debug + CloneTrajectory {
    /// The point and its derivatives at time `t` (s).
    fn eval(&self, t: f64) -> PathPoint;
    /// Length of the run the trajectory describes \[s\]; `f64::INFINITY` for one without end.
    fn duration_s(&self) -> f64;
    /// The point at sample `k` of period `sample_time_s`, `t = k·T`. Periodic trajectories
    /// override it to reduce their phase exactly, so that `k = 10⁸` loses no accuracy.
    fn eval_sample(&self, k: u64, sample_time_s: f64) -> PathPoint {
        self.eval(k as f64 * sample_time_s)
    }
}

/// Boxed copies of any `Trajectory + Clone`, so controllers can own what they are given.
pub trait CloneTrajectory {
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn Trajectory>;
}

impl<T: Trajectory + Clone + 'static> CloneTrajectory for T {
    fn clone_box(&self) -> Box<dyn Trajectory> {
        Box::new(self.clone())
    }
}

/// `2π` as a double-double `(hi, lo)`.
const TWO_PI_HI: f64 = 2.0 * PI;
const TWO_PI_LO: f64 = 2.449_293_598_294_706_4e-16;

/// `rate·k·T + phase` reduced modulo `2π`, carried in double-double so that the rounding of
/// `k·T` (1e-10 s at `k = 10⁸`) never reaches the angle: the result is within a few ulp of
/// the angle in `[−π, π]`, whatever `k`.
pub fn sample_phase(rate: f64, k: u64, sample_time_s: f64, phase: f64) -> f64 {
    let kf = k as f64; // exact below 2^53
    let (t_hi, t_lo) = two_prod(kf, sample_time_s);
    let (a_hi, a_lo0) = two_prod(rate, t_hi);
    let a_lo = a_lo0 + rate * t_lo;
    let n = (a_hi / TWO_PI_HI).round();
    // a − n·2π with n·2π_hi exact in two parts
    let (m_hi, m_lo) = two_prod(n, TWO_PI_HI);
    let r = (a_hi - m_hi) - m_lo - n * TWO_PI_LO + a_lo;
    r + phase
}

/// `a·b = hi + lo` exactly.
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let hi = a * b;
    (hi, a.mul_add(b, -hi))
}

/// A duration: `> 0`, finite or `+∞` (no end).
fn duration(v: f64) -> Result<f64> {
    if v == f64::INFINITY {
        Ok(v)
    } else {
        positive("duration", v)
    }
}

pub(crate) fn from_jets(x: Jet, y: Jet) -> PathPoint {
    PathPoint {
        x: x.derivatives(),
        y: y.derivatives(),
    }
}

/// The paper's S: `x_r = sin 2t`, `y_r = 5 sin(t + π/2)`, `t ∈ [0, π]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PaperSCurve;

impl Trajectory for PaperSCurve {
    fn eval(&self, t: f64) -> PathPoint {
        let s = Jet::var(t);
        from_jets((s * 2.0).sin(), (s + PI / 2.0).sin() * 5.0)
    }
    fn duration_s(&self) -> f64 {
        PI
    }
}

/// `center + radius·(cos(ωt+φ), sin(ωt+φ))`: counter-clockwise for `angular_rate > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Radius (m).
    pub radius_m: f64,
    /// Angular rate, positive counter-clockwise (rad/s).
    pub angular_rate_rad_s: f64,
    /// Centre `[x, y]` (m).
    pub center: [f64; 2],
    /// Angle at `t = 0` (rad).
    pub phase_rad: f64,
    /// How long it runs (s); infinite for a path without end.
    pub duration_s: f64,
}

impl Circle {
    /// One lap by default; validated.
    pub fn new(
        radius_m: f64,
        angular_rate_rad_s: f64,
        center: [f64; 2],
        phase_rad: f64,
    ) -> Result<Self> {
        positive("radius", radius_m)?;
        finite("angular_rate", angular_rate_rad_s)?;
        if angular_rate_rad_s == 0.0 {
            return Err(Error::invalid(
                "angular_rate",
                0.0,
                "a circle at rate 0 stops (v_r = 0)",
            ));
        }
        finite("center[0]", center[0])?;
        finite("center[1]", center[1])?;
        finite("phase", phase_rad)?;
        Ok(Self {
            radius_m,
            angular_rate_rad_s,
            center,
            phase_rad,
            duration_s: 2.0 * PI / angular_rate_rad_s.abs(),
        })
    }

    /// Runs for `duration_s` (`f64::INFINITY`: for ever) instead of one lap.
    pub fn with_duration(mut self, duration_s: f64) -> Result<Self> {
        self.duration_s = duration(duration_s)?;
        Ok(self)
    }

    fn at_phase(&self, theta: Jet) -> PathPoint {
        let (s, c) = theta.sin_cos();
        from_jets(
            c * self.radius_m + self.center[0],
            s * self.radius_m + self.center[1],
        )
    }
}

/// The jet of `θ(t) = rate·t + φ` at the phase `theta`.
fn phase_jet(theta: f64, rate: f64) -> Jet {
    Jet([theta, rate, 0.0, 0.0, 0.0])
}

impl Trajectory for Circle {
    fn eval(&self, t: f64) -> PathPoint {
        self.at_phase(Jet::var(t) * self.angular_rate_rad_s + self.phase_rad)
    }
    fn duration_s(&self) -> f64 {
        self.duration_s
    }
    fn eval_sample(&self, k: u64, sample_time_s: f64) -> PathPoint {
        let w = self.angular_rate_rad_s;
        self.at_phase(phase_jet(
            sample_phase(w, k, sample_time_s, self.phase_rad),
            w,
        ))
    }
}

/// Figure eight `x = a sin ωt`, `y = (a/2) sin 2ωt` (never stops: `ẏ ≠ 0` where `ẋ = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureEight {
    /// Half the width of each lobe (m).
    pub amplitude_m: f64,
    /// Angular rate of the parameter (rad/s).
    pub angular_rate_rad_s: f64,
    /// How long it runs (s): one period by default, infinite for a path without end.
    pub duration_s: f64,
}

impl FigureEight {
    /// A figure eight of the given size and rate, run for one period.
    pub fn new(amplitude_m: f64, angular_rate_rad_s: f64) -> Result<Self> {
        positive("amplitude", amplitude_m)?;
        positive("angular_rate", angular_rate_rad_s)?;
        Ok(Self {
            amplitude_m,
            angular_rate_rad_s,
            duration_s: 2.0 * PI / angular_rate_rad_s,
        })
    }

    /// Runs for `duration_s` (`f64::INFINITY`: for ever) instead of one period.
    pub fn with_duration(mut self, duration_s: f64) -> Result<Self> {
        self.duration_s = duration(duration_s)?;
        Ok(self)
    }

    fn at_phase(&self, s: Jet, s2: Jet) -> PathPoint {
        let a = self.amplitude_m;
        from_jets(s.sin() * a, s2.sin() * (a / 2.0))
    }
}

impl Trajectory for FigureEight {
    fn eval(&self, t: f64) -> PathPoint {
        let s = Jet::var(t) * self.angular_rate_rad_s;
        self.at_phase(s, s * 2.0)
    }
    fn duration_s(&self) -> f64 {
        self.duration_s
    }
    fn eval_sample(&self, k: u64, sample_time_s: f64) -> PathPoint {
        let w = self.angular_rate_rad_s;
        let s = phase_jet(sample_phase(w, k, sample_time_s, 0.0), w);
        let s2 = phase_jet(sample_phase(2.0 * w, k, sample_time_s, 0.0), 2.0 * w);
        self.at_phase(s, s2)
    }
}

/// Lemniscate of Bernoulli `x = a cos s / (1 + sin² s)`, `y = a sin s cos s / (1 + sin² s)`,
/// `s = ωt + π/2`: it starts at the crossing point, heading down-right.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lemniscate {
    /// Half the width (m).
    pub half_width_m: f64,
    /// Angular rate of the parameter (rad/s).
    pub angular_rate_rad_s: f64,
    /// How long it runs (s): one period by default, infinite for a path without end.
    pub duration_s: f64,
}

impl Lemniscate {
    /// A lemniscate of the given size and rate, run for one period.
    pub fn new(half_width_m: f64, angular_rate_rad_s: f64) -> Result<Self> {
        positive("half_width", half_width_m)?;
        positive("angular_rate", angular_rate_rad_s)?;
        Ok(Self {
            half_width_m,
            angular_rate_rad_s,
            duration_s: 2.0 * PI / angular_rate_rad_s,
        })
    }

    /// Runs for `duration_s` (`f64::INFINITY`: for ever) instead of one period.
    pub fn with_duration(mut self, duration_s: f64) -> Result<Self> {
        self.duration_s = duration(duration_s)?;
        Ok(self)
    }

    fn at_phase(&self, theta: Jet) -> PathPoint {
        let (s, c) = theta.sin_cos();
        let den = s * s + 1.0;
        let a = self.half_width_m;
        from_jets(c * a / den, s * c * a / den)
    }
}

impl Trajectory for Lemniscate {
    fn eval(&self, t: f64) -> PathPoint {
        self.at_phase(Jet::var(t) * self.angular_rate_rad_s + PI / 2.0)
    }
    fn duration_s(&self) -> f64 {
        self.duration_s
    }
    fn eval_sample(&self, k: u64, sample_time_s: f64) -> PathPoint {
        let w = self.angular_rate_rad_s;
        self.at_phase(phase_jet(sample_phase(w, k, sample_time_s, PI / 2.0), w))
    }
}

/// Piecewise polynomial in local powers: on `[breaks[i], breaks[i+1])`,
/// `x(t) = Σ_j coeffs_x[i][j] (t − breaks[i])^j`. Extrapolates with the end pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewisePolynomial {
    breaks: Vec<f64>,
    coeffs_x: Vec<[f64; 6]>,
    coeffs_y: Vec<[f64; 6]>,
}

impl PiecewisePolynomial {
    /// `breaks` strictly increasing, one coefficient row (degree ≤ 5) per interval.
    pub fn new(breaks: Vec<f64>, coeffs_x: Vec<[f64; 6]>, coeffs_y: Vec<[f64; 6]>) -> Result<Self> {
        if breaks.len() < 2 {
            return Err(Error::shape("breaks", "at least 2 entries", breaks.len()));
        }
        for (i, &b) in breaks.iter().enumerate() {
            finite(&format!("breaks[{i}]"), b)?;
            if i > 0 && b <= breaks[i - 1] {
                return Err(Error::invalid(
                    &format!("breaks[{i}]"),
                    b,
                    &format!("must be strictly increasing (previous {})", breaks[i - 1]),
                ));
            }
        }
        for (name, c) in [("coeffs_x", &coeffs_x), ("coeffs_y", &coeffs_y)] {
            if c.len() != breaks.len() - 1 {
                return Err(Error::shape(
                    name,
                    format!("{} rows", breaks.len() - 1),
                    c.len(),
                ));
            }
            for (i, row) in c.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    finite(&format!("{name}[{i}][{j}]"), v)?;
                }
            }
        }
        Ok(Self {
            breaks,
            coeffs_x,
            coeffs_y,
        })
    }

    /// The break points (s).
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }

    fn piece(&self, t: f64) -> usize {
        let n = self.breaks.len() - 1;
        match self.breaks.partition_point(|&b| b <= t) {
            0 => 0,
            i => (i - 1).min(n - 1),
        }
    }
}

pub(crate) fn poly_jet(c: &[f64; 6], h: Jet) -> Jet {
    // Horner in jets.
    let mut acc = Jet::constant(c[5]);
    for &cj in c[..5].iter().rev() {
        acc = acc * h + cj;
    }
    acc
}

impl Trajectory for PiecewisePolynomial {
    fn eval(&self, t: f64) -> PathPoint {
        let i = self.piece(t);
        let h = Jet::var(t - self.breaks[i]);
        from_jets(
            poly_jet(&self.coeffs_x[i], h),
            poly_jet(&self.coeffs_y[i], h),
        )
    }
    fn duration_s(&self) -> f64 {
        self.breaks[self.breaks.len() - 1] - self.breaks[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_is_counter_clockwise_with_radius() {
        let c = Circle::new(1.5, 1.5, [1.0, -2.0], 0.0).unwrap();
        let p = c.eval(0.3);
        let (dx, dy) = (p.x[0] - 1.0, p.y[0] + 2.0);
        assert!(((dx * dx + dy * dy).sqrt() - 1.5).abs() < 1e-12);
        assert!(dx * p.y[1] - dy * p.x[1] > 0.0);
        assert!(Circle::new(-1.0, 1.0, [0.0, 0.0], 0.0).is_err());
        assert!(Circle::new(1.0, 0.0, [0.0, 0.0], 0.0).is_err());
    }

    #[test]
    fn piecewise_polynomial_evaluates_and_validates() {
        let pp = PiecewisePolynomial::new(
            vec![0.0, 1.0, 3.0],
            vec![
                [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                [1.0, 1.0, 0.5, 0.0, 0.0, 0.0],
            ],
            vec![
                [2.0, 0.0, 0.0, 1.0, 0.0, 0.0],
                [3.0, 3.0, 3.0, 1.0, 0.0, 0.0],
            ],
        )
        .unwrap();
        let p = pp.eval(2.0);
        assert!((p.x[0] - 2.5).abs() < 1e-14 && (p.x[1] - 2.0).abs() < 1e-14);
        assert!((p.y[0] - 10.0).abs() < 1e-14 && (p.y[3] - 6.0).abs() < 1e-14);
        assert_eq!(pp.duration_s(), 3.0);
        assert!(PiecewisePolynomial::new(vec![0.0, 0.0], vec![[0.0; 6]], vec![[0.0; 6]]).is_err());
        assert!(PiecewisePolynomial::new(vec![0.0, 1.0], vec![], vec![[0.0; 6]]).is_err());
    }

    #[test]
    fn sample_phase_is_exact_at_large_k() {
        // k = 10⁸, T = 0.01: the exact real phase ω·k·T0 where T0 is the double nearest 0.01
        let (w, k, t) = (1.5, 100_000_000u64, 0.01);
        let got = sample_phase(w, k, t, 0.0);
        // T0 = 0.01 + 2.0816681711721685e-19 exactly to these digits, so ω k T0 = 1.5e6 + 3.1225e-11
        let reduced = (1.5e6f64 % (2.0 * PI)) - 1.5e6f64.div_euclid(2.0 * PI) * TWO_PI_LO
            + 3.122_502_256_758_253e-11;
        let reduced = if reduced > PI {
            reduced - 2.0 * PI
        } else {
            reduced
        };
        assert!((got - reduced).abs() < 1e-13, "{got} vs {reduced}");
        assert!((sample_phase(w, 7, t, 0.3) - (w * 0.07 + 0.3)).abs() < 1e-15);
    }
}
