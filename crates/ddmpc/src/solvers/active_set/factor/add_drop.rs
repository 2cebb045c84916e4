//! Adding an active normal (a column appended, no rotation) and dropping one (Givens
//! rotations restore `R`'s triangle).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::Factor;

/// A rotation `(c, s)` with `[c s; −s c] [a; b] = [ρ; 0]`, and `ρ`.
#[inline]
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let mut rho = (a * a + b * b).sqrt();
    if !rho.is_finite() || rho < f64::MIN_POSITIVE {
        rho = a.hypot(b);
    }
    if rho == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / rho, b / rho, rho)
    }
}

/// Rotates columns `a < b` of the column-major `n`-row matrix `m` over rows `from..n`.
#[inline]
fn rotate_columns(m: &mut [f64], n: usize, (a, b): (usize, usize), from: usize, c: f64, s: f64) {
    let (left, right) = m.split_at_mut(b * n);
    let a = &mut left[a * n + from..(a + 1) * n];
    let b = &mut right[from..n];
    for (x, y) in a.iter_mut().zip(b.iter_mut()) {
        let (xv, yv) = (*x, *y);
        *x = c * xv + s * yv;
        *y = c * yv - s * xv;
    }
}

impl Factor {
    /// Appends the last projected normal. The caller checks that it is independent of the
    /// active normals (`‖v₂‖` not negligible).
    pub(crate) fn add(&mut self) {
        let n = self.n;
        let k = self.nact;
        let rho = self.v2_norm_sq.sqrt();
        let inv = 1.0 / rho;
        let from = self.v_start;
        let col = &mut self.q1[k * n..(k + 1) * n];
        col[..from].fill(0.0);
        for (c, &v) in col[from..].iter_mut().zip(&self.v[from..]) {
            *c = v * inv;
        }
        self.q1_start[k] = from;
        self.r[k * n..k * n + k].copy_from_slice(&self.d1[..k]);
        self.r[k * n + k] = rho;
        self.nact += 1;
    }

    /// Removes the active normal at position `idx` (`idx < nact`).
    pub(crate) fn remove(&mut self, idx: usize) {
        let n = self.n;
        let nact = self.nact;
        // Shift R's later columns left: it becomes upper Hessenberg from `idx` on, with `Q₁`
        // unchanged; the rotations that restore the triangle turn `Q₁`'s last column into
        // the one that leaves.
        for k in idx..nact - 1 {
            let (head, tail) = self.r.split_at_mut((k + 1) * n);
            head[k * n..k * n + k + 2].copy_from_slice(&tail[..k + 2]);
        }
        for k in idx..nact - 1 {
            let (a, b) = (self.r[k + k * n], self.r[k + 1 + k * n]);
            let (c, s, rho) = givens(a, b);
            self.r[k + k * n] = rho;
            self.r[k + 1 + k * n] = 0.0;
            if s == 0.0 && c == 1.0 {
                continue;
            }
            for col in k + 1..nact - 1 {
                let (x, y) = (self.r[k + col * n], self.r[k + 1 + col * n]);
                self.r[k + col * n] = c * x + s * y;
                self.r[k + 1 + col * n] = c * y - s * x;
            }
            let from = self.q1_start[k].min(self.q1_start[k + 1]);
            // rows before both starts are 0 in both columns and stay so
            rotate_columns(&mut self.q1, n, (k, k + 1), from, c, s);
            self.q1_start[k] = from;
            self.q1_start[k + 1] = from;
        }
        self.nact -= 1;
    }
}
