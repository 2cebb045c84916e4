//! Timed waypoints for planners that stream them, in an append-only log that every copy of the
//! path shares: `append` costs O(1) amortised and a copy (a controller's own) costs O(1), so a
//! path of any length can be extended while a controller follows it.

use alloc::sync::Arc;
use core::fmt;
use core::sync::atomic::{AtomicUsize, Ordering};

#[cfg(not(feature = "std"))]
use crate::prelude::*;
use spin::Once;

use crate::error::{finite, Error, Result};
use crate::reference::jet::Jet;
use crate::reference::trajectory::{from_jets, poly_jet, PathPoint, Trajectory};

/// Local power coefficients of one piece, per coordinate.
type Piece = [[f64; 6]; 2];

/// Waypoint `i` and the piece `i − 2` in its final form: once `i` exists, the knot `i − 1` is
/// an inner one and no later point changes that piece (zero for `i < 2`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    t: f64,
    p: [f64; 2],
    piece_before: Piece,
}

/// Size of the log's first chunk; chunk `c` holds `FIRST_CHUNK << c` entries, so the chunks
/// never move and 40 of them hold more points than memory can.
const FIRST_CHUNK: usize = 16;
const CHUNKS: usize = 40;

/// The entries of every copy of one path. An entry is written once, before any copy counts
/// it, so a read needs no lock. Copies that append different points at one index fork: the
/// later one moves to a log of its own.
struct Log {
    chunks: [Once<Box<[Once<Entry>]>>; CHUNKS],
    /// Entries copied into this log from another one, by forks (see [`Waypoints::copied`]).
    copied: AtomicUsize,
}

impl Log {
    fn new() -> Self {
        Self {
            chunks: [const { Once::new() }; CHUNKS],
            copied: AtomicUsize::new(0),
        }
    }

    fn slot(&self, i: usize) -> Result<&Once<Entry>> {
        let j = i + FIRST_CHUNK;
        let c = (j.ilog2() - FIRST_CHUNK.ilog2()) as usize;
        let Some(chunk) = self.chunks.get(c) else {
            return Err(Error::invalid(
                "waypoints",
                i,
                "more points than a path can hold",
            ));
        };
        let chunk = chunk.call_once(|| {
            (0..FIRST_CHUNK << c)
                .map(|_| Once::new())
                .collect::<Vec<_>>()
                .into_boxed_slice()
        });
        Ok(&chunk[j - (FIRST_CHUNK << c)])
    }

    /// Entry `i`, written before any copy of length `> i` exists.
    fn get(&self, i: usize) -> &Entry {
        let j = i + FIRST_CHUNK;
        let c = (j.ilog2() - FIRST_CHUNK.ilog2()) as usize;
        match self.chunks[c]
            .get()
            .and_then(|ch| ch[j - (FIRST_CHUNK << c)].get())
        {
            Some(e) => e,
            None => unreachable!("waypoint {i} read before it was written"),
        }
    }
}

/// Timed waypoints `(t_i, x_i, y_i)` joined by quintic Hermite pieces, for planners that stream
/// points: [`Waypoints::append`] changes only the last two pieces, so the path already driven
/// stays as it was. Times are the controller's (`t = k·T`). At each inner waypoint the velocity
/// and acceleration are those of the parabola through it and its neighbours (continuous to the
/// second derivative); at the ends the velocity is the chord's and the acceleration zero, and
/// outside `[t_0, t_n]` the path goes on straight at that velocity, so it never stops.
///
/// Copies share the points (`clone` is O(1)), and `append` is O(1) amortised: the points live
/// in an append-only log that is never copied unless two copies of one path are extended by
/// different points (then the second copies the points once, [`Waypoints::copied`]).
#[derive(Clone)]
pub struct Waypoints {
    log: Arc<Log>,
    len: usize,
    /// The last piece, whose end knot is the path's end (it changes when a point is added).
    last: Piece,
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
        for i in 0..t.len() {
            check_point(i, t[i], x[i], y[i], (i > 0).then(|| t[i - 1]))?;
        }
        let log = Arc::new(Log::new());
        for i in 0..2 {
            write(&log, i, entry(t[i], [x[i], y[i]], [[0.0; 6]; 2]))?;
        }
        let mut w = Self {
            log,
            len: 2,
            last: [[0.0; 6]; 2],
        };
        w.last = w.piece(0, 2);
        for i in 2..t.len() {
            w.append(t[i], x[i], y[i])?;
        }
        Ok(w)
    }

    /// Adds the waypoint `(t, x, y)` after the last one (`t` later than every waypoint).
    /// On an error the trajectory is unchanged.
    pub fn append(&mut self, t: f64, x: f64, y: f64) -> Result<()> {
        let n = self.len;
        check_point(n, t, x, y, Some(self.t(n - 1)))?;
        // with point n, knot n − 1 becomes an inner one: piece n − 2 is final
        let p = [x, y];
        let before = self.piece_with(n - 2, n + 1, Some((t, p)));
        let e = entry(t, p, before);
        let slot = self.log.slot(n)?;
        // the slot keeps the first value written to it
        if *slot.call_once(|| e) != e {
            // another copy of this path went on differently: continue in a log of our own
            let own = Arc::new(Log::new());
            for i in 0..n {
                write(&own, i, *self.log.get(i))?;
            }
            own.copied.fetch_add(n, Ordering::Relaxed);
            write(&own, n, e)?;
            self.log = own;
        }
        self.len = n + 1;
        self.last = self.piece(n - 1, n + 1);
        Ok(())
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a path has at least 2 waypoints.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The waypoint times.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len).map(|i| self.t(i)).collect()
    }

    /// Waypoints this path's log took over from another when two copies were extended by
    /// different points (0 for a path only ever extended one way): `append` never copies
    /// the path otherwise.
    pub fn copied(&self) -> usize {
        self.log.copied.load(Ordering::Relaxed)
    }

    fn t(&self, i: usize) -> f64 {
        self.log.get(i).t
    }

    fn p(&self, i: usize) -> [f64; 2] {
        self.log.get(i).p
    }

    /// Piece `i` of the path's first `n` points.
    fn piece(&self, i: usize, n: usize) -> Piece {
        self.piece_with(i, n, None)
    }

    /// Velocity and acceleration at waypoint `i` of the first `n` points, per coordinate;
    /// `extra` is point `n − 1` when it is not written yet.
    fn knot(&self, i: usize, n: usize, extra: Option<(f64, [f64; 2])>) -> [[f64; 2]; 2] {
        let at = |a: usize| match extra {
            Some(e) if a == n - 1 => e,
            _ => (self.t(a), self.p(a)),
        };
        let chord = |a: usize| {
            let ((t0, p0), (t1, p1)) = (at(a), at(a + 1));
            [0, 1].map(|c| (p1[c] - p0[c]) / (t1 - t0))
        };
        if i == 0 || i == n - 1 {
            let s = chord(if i == 0 { 0 } else { n - 2 });
            return [[s[0], 0.0], [s[1], 0.0]];
        }
        let (t_prev, t_i, t_next) = (at(i - 1).0, at(i).0, at(i + 1).0);
        let (h0, h1) = (t_i - t_prev, t_next - t_i);
        let (s0, s1) = (chord(i - 1), chord(i));
        [0, 1].map(|c| {
            let v = (h1 * s0[c] + h0 * s1[c]) / (h0 + h1);
            let a = 2.0 * (s1[c] - s0[c]) / (h0 + h1);
            [v, a]
        })
    }

    /// Quintic Hermite coefficients on `[t_i, t_{i+1}]` matching position, velocity and
    /// acceleration at both ends.
    fn piece_with(&self, i: usize, n: usize, extra: Option<(f64, [f64; 2])>) -> Piece {
        let at = |a: usize| match extra {
            Some(e) if a == n - 1 => e,
            _ => (self.t(a), self.p(a)),
        };
        let ((t0, q0), (t1, q1)) = (at(i), at(i + 1));
        let h = t1 - t0;
        let (k0, k1) = (self.knot(i, n, extra), self.knot(i + 1, n, extra));
        [0, 1].map(|c| {
            let (p0, p1) = (q0[c], q1[c]);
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

    /// The piece `[t_i, t_{i+1}]` as the path's first `len` points have it.
    fn piece_at(&self, i: usize) -> &Piece {
        if i + 2 == self.len {
            &self.last
        } else {
            &self.log.get(i + 2).piece_before
        }
    }
}

fn entry(t: f64, p: [f64; 2], piece_before: Piece) -> Entry {
    Entry { t, p, piece_before }
}

fn write(log: &Log, i: usize, e: Entry) -> Result<()> {
    // a fresh log's slot is empty; a shared one's was checked by the caller
    log.slot(i)?.call_once(|| e);
    Ok(())
}

fn check_point(i: usize, t: f64, x: f64, y: f64, prev: Option<f64>) -> Result<()> {
    finite(&format!("t[{i}]"), t)?;
    finite(&format!("x[{i}]"), x)?;
    finite(&format!("y[{i}]"), y)?;
    if let Some(prev) = prev {
        if t <= prev {
            return Err(Error::invalid(
                &format!("t[{i}]"),
                t,
                &format!("must be later than the previous waypoint (t = {prev})"),
            ));
        }
    }
    Ok(())
}

impl PartialEq for Waypoints {
    fn eq(&self, other: &Self) -> bool {
        self.len == other.len
            && self.last == other.last
            && (0..self.len).all(|i| self.log.get(i) == other.log.get(i))
    }
}

impl fmt::Debug for Waypoints {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Waypoints")
            .field("len", &self.len)
            .field("t", &(self.t(0)..=self.t(self.len - 1)))
            .finish_non_exhaustive()
    }
}

impl Trajectory for Waypoints {
    fn eval(&self, t: f64) -> PathPoint {
        let n = self.len;
        let straight = |i: usize| {
            let k = self.knot(i, n, None);
            let h = Jet::var(t - self.t(i));
            let p = self.p(i);
            from_jets(h * k[0][0] + p[0], h * k[1][0] + p[1])
        };
        if t < self.t(0) {
            return straight(0);
        }
        if t > self.t(n - 1) {
            return straight(n - 1);
        }
        // the last waypoint at or before t, within 0..n − 1
        let (mut lo, mut hi) = (0, n - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.t(mid) <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let h = Jet::var(t - self.t(lo));
        let [cx, cy] = self.piece_at(lo);
        from_jets(poly_jet(cx, h), poly_jet(cy, h))
    }
    /// Up to the last waypoint's time.
    fn duration_s(&self) -> f64 {
        self.t(self.len - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn append_shares_the_points_and_copies_only_on_a_fork() {
        let mut w = Waypoints::new(&[0.0, 1.0], &[0.0, 1.0], &[0.0, 0.0]).unwrap();
        let mut followed = Vec::new();
        for i in 2..5000 {
            let t = i as f64;
            w.append(t, t, (0.3 * t).sin()).unwrap();
            // a controller's copy at every step, as set_trajectory takes it
            followed.push(w.clone());
        }
        assert_eq!(w.copied(), 0, "a path only appended to is never copied");
        assert_eq!(w.len(), 5000);
        // the copies see the path as it was when taken
        let old = &followed[10];
        assert_eq!(old.len(), 13);
        assert_eq!(old.duration_s(), 12.0);
        // two copies that go on with one point share it
        let (mut a, mut b) = (w.clone(), w.clone());
        a.append(6000.0, 1.0, 2.0).unwrap();
        b.append(6000.0, 1.0, 2.0).unwrap();
        assert_eq!((a.copied(), b.copied()), (0, 0));
        // a copy that goes on differently forks: it takes the points over once
        b.append(6001.0, 5.0, 2.0).unwrap();
        a.append(6001.0, -5.0, 2.0).unwrap();
        assert_eq!((b.copied(), a.copied()), (0, 5001));
        a.append(6002.0, -5.0, 2.0).unwrap();
        assert_eq!(a.copied(), 5001, "and goes on in its own log");
        let mut c = followed[100].clone();
        c.append(1000.0, -1.0, 2.0).unwrap();
        assert_eq!((c.copied(), c.len()), (103, 104));
        assert_ne!(c.eval(102.5), w.eval(102.5));
        assert_eq!(c.eval(50.5), w.eval(50.5));
        // and every copy evaluates as a path built from its points at once
        let n = 40;
        let ts: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let ys: Vec<f64> = ts.iter().map(|t| (0.3 * t).sin()).collect();
        let mut ys2 = ys.clone();
        ys2[0] = 0.0;
        ys2[1] = 0.0;
        assert_eq!(Waypoints::new(&ts, &ts, &ys2).unwrap(), followed[n - 3]);
    }
}
