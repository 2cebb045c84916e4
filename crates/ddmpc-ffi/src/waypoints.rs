//! Timed waypoints from a C buffer, without std: the core's `Waypoints` shares an append-only
//! log between copies (`Arc`, `OnceLock`) and needs std. This is the same path (quintic
//! Hermite pieces; at inner waypoints the velocity and acceleration of the parabola through
//! the waypoint and its neighbours, at the ends the chord's velocity and no acceleration;
//! straight on at that velocity outside `[t_0, t_n]`), held in plain vectors and built once.

use alloc::vec::Vec;
use core::fmt::Write;

use ddmpc::{PathPoint, Trajectory};

/// Local power coefficients of one piece, per coordinate.
type Piece = [[f64; 6]; 2];

/// Timed waypoints `(t_i, x_i, y_i)`, at least 2, `t` strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedWaypoints {
    t: Vec<f64>,
    p: Vec<[f64; 2]>,
    pieces: Vec<Piece>,
}

impl TimedWaypoints {
    /// From rows `(t, x, y)`; the error names the first bad entry.
    pub fn new(rows: &[[f64; 3]], msg: &mut impl Write) -> Option<Self> {
        if rows.len() < 2 {
            let _ = write!(
                msg,
                "`waypoints` has {} rows, expected at least 2",
                rows.len()
            );
            return None;
        }
        for (i, r) in rows.iter().enumerate() {
            for (c, name) in ["t", "x", "y"].iter().enumerate() {
                if !r[c].is_finite() {
                    let _ = write!(msg, "invalid `{name}[{i}]` = {}: must be finite", r[c]);
                    return None;
                }
            }
            if i > 0 && r[0] <= rows[i - 1][0] {
                let _ = write!(
                    msg,
                    "invalid `t[{i}]` = {}: must be later than the previous waypoint (t = {})",
                    r[0],
                    rows[i - 1][0]
                );
                return None;
            }
        }
        let mut w = Self {
            t: rows.iter().map(|r| r[0]).collect(),
            p: rows.iter().map(|r| [r[1], r[2]]).collect(),
            pieces: Vec::new(),
        };
        w.pieces = (0..rows.len() - 1).map(|i| w.piece(i)).collect();
        Some(w)
    }

    fn chord(&self, a: usize) -> [f64; 2] {
        let h = self.t[a + 1] - self.t[a];
        [0, 1].map(|c| (self.p[a + 1][c] - self.p[a][c]) / h)
    }

    /// Velocity and acceleration at waypoint `i`, per coordinate.
    fn knot(&self, i: usize) -> [[f64; 2]; 2] {
        let n = self.t.len();
        if i == 0 || i == n - 1 {
            let s = self.chord(if i == 0 { 0 } else { n - 2 });
            return [[s[0], 0.0], [s[1], 0.0]];
        }
        let (h0, h1) = (self.t[i] - self.t[i - 1], self.t[i + 1] - self.t[i]);
        let (s0, s1) = (self.chord(i - 1), self.chord(i));
        [0, 1].map(|c| {
            let v = (h1 * s0[c] + h0 * s1[c]) / (h0 + h1);
            let a = 2.0 * (s1[c] - s0[c]) / (h0 + h1);
            [v, a]
        })
    }

    /// Quintic Hermite coefficients on `[t_i, t_{i+1}]`.
    fn piece(&self, i: usize) -> Piece {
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

/// `Σ c_j h^j` and its first four derivatives in `h`.
fn derivatives(c: &[f64; 6], h: f64) -> [f64; 5] {
    let mut out = [0.0; 5];
    for (d, o) in out.iter_mut().enumerate() {
        // d-th derivative: Σ_{j≥d} c_j · j!/(j−d)! · h^(j−d), by Horner
        let mut acc = 0.0;
        for j in (d..6).rev() {
            let falling: f64 = ((j - d + 1)..=j).map(|m| m as f64).product();
            acc = acc * h + c[j] * falling;
        }
        *o = acc;
    }
    out
}

impl Trajectory for TimedWaypoints {
    fn eval(&self, t: f64) -> PathPoint {
        let n = self.t.len();
        let straight = |i: usize| {
            let k = self.knot(i);
            let h = t - self.t[i];
            let c = [0, 1].map(|c| [self.p[i][c], k[c][0], 0.0, 0.0, 0.0, 0.0]);
            PathPoint {
                x: derivatives(&c[0], h),
                y: derivatives(&c[1], h),
            }
        };
        if t < self.t[0] {
            return straight(0);
        }
        if t > self.t[n - 1] {
            return straight(n - 1);
        }
        let i = (self.t.partition_point(|&ti| ti <= t) - 1).min(n - 2);
        let h = t - self.t[i];
        let [cx, cy] = &self.pieces[i];
        PathPoint {
            x: derivatives(cx, h),
            y: derivatives(cy, h),
        }
    }

    /// Up to the last waypoint's time.
    fn duration_s(&self) -> f64 {
        self.t[self.t.len() - 1]
    }
}

#[cfg(all(test, feature = "std"))]
#[allow(clippy::unwrap_used)] // tests: a failure is a panic
mod tests {
    use super::*;

    #[test]
    fn same_path_as_the_core_waypoints() {
        let rows = [
            [0.0, 0.0, 0.0],
            [1.0, 0.5, 0.2],
            [2.5, 1.0, 1.1],
            [3.0, 2.0, 1.0],
            [4.2, 2.2, -0.3],
        ];
        let mut msg = String::new();
        let ours = TimedWaypoints::new(&rows, &mut msg).unwrap();
        let col = |c: usize| rows.iter().map(|r| r[c]).collect::<Vec<_>>();
        let core = ddmpc::Waypoints::new(&col(0), &col(1), &col(2)).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..=600 {
            let t = -0.5 + i as f64 * 0.01;
            let (a, b) = (ours.eval(t), core.eval(t));
            for d in 0..5 {
                let scale = 1.0 + b.x[d].abs().max(b.y[d].abs());
                worst = worst.max((a.x[d] - b.x[d]).abs().max((a.y[d] - b.y[d]).abs()) / scale);
            }
        }
        assert!(worst < 1e-12, "largest relative difference {worst:e}");
        assert_eq!(ours.duration_s(), core.duration_s());
    }

    #[test]
    fn rejects_bad_buffers() {
        let mut msg = String::new();
        assert!(TimedWaypoints::new(&[[0.0; 3]], &mut msg).is_none());
        assert!(msg.contains("at least 2"), "{msg}");
        msg.clear();
        assert!(TimedWaypoints::new(&[[0.0; 3], [0.0, 1.0, 1.0]], &mut msg).is_none());
        assert!(msg.contains("`t[1]`"), "{msg}");
        msg.clear();
        assert!(TimedWaypoints::new(&[[0.0; 3], [1.0, f64::NAN, 1.0]], &mut msg).is_none());
        assert!(msg.contains("`x[1]`"), "{msg}");
    }
}
