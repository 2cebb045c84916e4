//! Reference paths `(x_r(t), y_r(t))` with time derivatives up to order 4.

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

fn from_jets(x: Jet, y: Jet) -> PathPoint {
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

fn poly_jet(c: &[f64; 6], h: Jet) -> Jet {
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

/// Timed waypoints `(t_i, x_i, y_i)` joined by quintic Hermite pieces, for planners that stream
/// points: [`Waypoints::append`] changes only the last two pieces, so the path already driven
/// stays as it was. Times are the controller's (`t = k·T`). At each inner waypoint the velocity
/// and acceleration are those of the parabola through it and its neighbours (continuous to the
/// second derivative); at the ends the velocity is the chord's and the acceleration zero, and
/// outside `[t_0, t_n]` the path goes on straight at that velocity, so it never stops.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoints {
    t: Vec<f64>,
    p: Vec<[f64; 2]>,
    /// Local power coefficients of piece `i` on `[t_i, t_{i+1}]`, per coordinate.
    pieces: Vec<[[f64; 6]; 2]>,
}

impl Waypoints {
    /// At least 2 waypoints, `t` strictly increasing, all finite.
    pub fn new(t: &[f64], x: &[f64], y: &[f64]) -> Result<Self> {
        if t.len() < 2 {
            return Err(Error::shape("t", "at least 2 waypoints", t.len()));
        }
        for (name, v) in [("x", x), ("y", y)] {
            if v.len() != t.len() {
                return Err(Error::shape(
                    name,
                    format!("{} entries like `t`", t.len()),
                    v.len(),
                ));
            }
        }
        let mut w = Self {
            t: Vec::with_capacity(t.len()),
            p: Vec::with_capacity(t.len()),
            pieces: Vec::with_capacity(t.len()),
        };
        for i in 0..t.len() {
            w.push_point(i, t[i], x[i], y[i])?;
        }
        for i in 0..t.len() - 1 {
            w.pieces.push(w.piece(i));
        }
        Ok(w)
    }

    /// Adds the waypoint `(t, x, y)` after the last one (`t` later than every waypoint).
    /// On an error the trajectory is unchanged.
    pub fn append(&mut self, t: f64, x: f64, y: f64) -> Result<()> {
        let n = self.t.len();
        self.push_point(n, t, x, y)?;
        // the old last waypoint is now an inner one: its piece changes, and one is added
        self.pieces[n - 2] = self.piece(n - 2);
        let last = self.piece(n - 1);
        self.pieces.push(last);
        Ok(())
    }

    /// The waypoint times.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    fn push_point(&mut self, i: usize, t: f64, x: f64, y: f64) -> Result<()> {
        finite(&format!("t[{i}]"), t)?;
        finite(&format!("x[{i}]"), x)?;
        finite(&format!("y[{i}]"), y)?;
        if let Some(&prev) = self.t.last() {
            if t <= prev {
                return Err(Error::invalid(
                    &format!("t[{i}]"),
                    t,
                    &format!("must be later than the previous waypoint (t = {prev})"),
                ));
            }
        }
        self.t.push(t);
        self.p.push([x, y]);
        Ok(())
    }

    /// Velocity and acceleration at waypoint `i`, per coordinate.
    fn knot(&self, i: usize) -> [[f64; 2]; 2] {
        let n = self.t.len();
        let chord = |a: usize| {
            let h = self.t[a + 1] - self.t[a];
            [0, 1].map(|c| (self.p[a + 1][c] - self.p[a][c]) / h)
        };
        if i == 0 || i == n - 1 {
            let s = chord(if i == 0 { 0 } else { n - 2 });
            return [[s[0], 0.0], [s[1], 0.0]];
        }
        let (h0, h1) = (self.t[i] - self.t[i - 1], self.t[i + 1] - self.t[i]);
        let (s0, s1) = (chord(i - 1), chord(i));
        [0, 1].map(|c| {
            let v = (h1 * s0[c] + h0 * s1[c]) / (h0 + h1);
            let a = 2.0 * (s1[c] - s0[c]) / (h0 + h1);
            [v, a]
        })
    }

    /// Quintic Hermite coefficients on `[t_i, t_{i+1}]` matching position, velocity and
    /// acceleration at both ends.
    fn piece(&self, i: usize) -> [[f64; 6]; 2] {
        let h = self.t[i + 1] - self.t[i];
        let (k0, k1) = (self.knot(i), self.knot(i + 1));
        [0, 1].map(|c| {
            let (p0, p1) = (self.p[i][c], self.p[i + 1][c]);
            let ([v0, a0], [v1, a1]) = (k0[c], k1[c]);
            let (h2, h3) = (h * h, h * h * h);
            [
                p0,
                v0,
                0.5 * a0,
                (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h3),
                (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2)
                    / (2.0 * h3 * h),
                (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * h - (a0 - a1) * h2) / (2.0 * h3 * h2),
            ]
        })
    }
}

impl Trajectory for Waypoints {
    fn eval(&self, t: f64) -> PathPoint {
        let n = self.t.len();
        let straight = |i: usize| {
            let k = self.knot(i);
            let h = Jet::var(t - self.t[i]);
            from_jets(h * k[0][0] + self.p[i][0], h * k[1][0] + self.p[i][1])
        };
        if t < self.t[0] {
            return straight(0);
        }
        if t > self.t[n - 1] {
            return straight(n - 1);
        }
        let i = match self.t.partition_point(|&b| b <= t) {
            0 => 0,
            i => (i - 1).min(n - 2),
        };
        let h = Jet::var(t - self.t[i]);
        let [cx, cy] = &self.pieces[i];
        from_jets(poly_jet(cx, h), poly_jet(cy, h))
    }
    /// Up to the last waypoint's time.
    fn duration_s(&self) -> f64 {
        self.t[self.t.len() - 1]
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
    fn waypoints_pass_through_their_points_with_continuous_second_derivatives() {
        let (t, x, y) = (
            [0.0, 1.0, 2.5, 3.0],
            [0.0, 1.0, 1.5, 3.0],
            [0.0, 0.5, -1.0, 0.0],
        );
        let w = Waypoints::new(&t, &x, &y).unwrap();
        for i in 0..4 {
            let p = w.eval(t[i]);
            assert!((p.x[0] - x[i]).abs() < 1e-13 && (p.y[0] - y[i]).abs() < 1e-13);
        }
        for &ti in &t[1..3] {
            let (a, b) = (w.eval(ti - 1e-9), w.eval(ti + 1e-9));
            for d in 0..3 {
                assert!((a.x[d] - b.x[d]).abs() < 1e-6, "order {d} at {ti}");
                assert!((a.y[d] - b.y[d]).abs() < 1e-6, "order {d} at {ti}");
            }
        }
        // appending changes only the last two pieces
        let mut w2 = w.clone();
        w2.append(4.0, 4.0, 1.0).unwrap();
        assert_eq!(w.eval(1.7), w2.eval(1.7));
        assert_ne!(w.eval(2.7), w2.eval(2.7));
        let full = Waypoints::new(
            &[0.0, 1.0, 2.5, 3.0, 4.0],
            &[0.0, 1.0, 1.5, 3.0, 4.0],
            &[0.0, 0.5, -1.0, 0.0, 1.0],
        )
        .unwrap();
        assert_eq!(full, w2);
        assert!(w2.append(4.0, 0.0, 0.0).is_err());
        assert_eq!(full, w2, "a refused point changes nothing");
        // beyond the last point the path goes on straight
        let (a, b) = (w2.eval(5.0), w2.eval(6.0));
        assert!(a.x[2] == 0.0 && (b.x[0] - a.x[0] - a.x[1]).abs() < 1e-12);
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
