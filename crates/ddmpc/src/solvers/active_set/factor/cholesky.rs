//! The Cholesky factorisation of a new Hessian.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use super::{Factor, PivotError};

/// Takes the square root of column `k`'s pivot and divides the column below it by that
/// root; fails when the pivot is not safely positive.
#[inline]
fn pivot_column(l: &mut [f64], n: usize, k: usize) -> Result<(), PivotError> {
    let pivot = l[k + k * n];
    if pivot.is_nan() || pivot <= f64::EPSILON * n as f64 {
        return Err(PivotError { column: k, pivot });
    }
    let d = pivot.sqrt();
    l[k + k * n] = d;
    let inv = 1.0 / d;
    l[k * n + k + 1..(k + 1) * n]
        .iter_mut()
        .for_each(|v| *v *= inv);
    Ok(())
}

impl Factor {
    /// Cholesky of `h` (the lower triangle of the column-major, already scaled Hessian),
    /// with no normal active. On failure the previous `L` stays: the new one is computed in
    /// `Q₁`'s place.
    pub(crate) fn set_hessian(&mut self, h: &[f64]) -> Result<(), PivotError> {
        let n = self.n;
        self.nact = 0;
        let l = &mut self.q1;
        for c in 0..n {
            l[c * n + c..(c + 1) * n].copy_from_slice(&h[c * n + c..(c + 1) * n]);
        }
        // Right-looking, column-oriented: every inner loop runs down a contiguous column.
        // Four pivots at a time: columns k + 1 … k + 3 are finished first, then each later
        // column takes the four updates in one pass, `((l_c − l_k·a) − l_{k+1}·b) − …`: the
        // same operations in the same order as one pivot at a time, with a quarter of the
        // passes over the columns (each pass has a fixed cost the short columns feel). The
        // last columns go two and one at a time.
        let mut k = 0;
        while k + 4 <= n {
            for j in k..k + 4 {
                pivot_column(l, n, j)?;
                // the block's later columns take column j's update now, in pivot order
                let (head, tail) = l.split_at_mut((j + 1) * n);
                let col_j = &head[j * n..];
                // columns by index, not `chunks_exact_mut(n)`, which divides by `n` each call
                for c in j + 1..k + 4 {
                    let lc = &mut tail[(c - j - 1) * n..(c - j) * n];
                    let a = col_j[c];
                    if a != 0.0 {
                        for (v, &x) in lc[c..n].iter_mut().zip(&col_j[c..n]) {
                            *v -= x * a;
                        }
                    }
                }
            }
            let (head, tail) = l.split_at_mut((k + 4) * n);
            let (c0, rest) = head[k * n..].split_at(n);
            let (c1, rest) = rest.split_at(n);
            let (c2, c3) = rest.split_at(n);
            for c in k + 4..n {
                let lc = &mut tail[(c - k - 4) * n..(c - k - 3) * n];
                let m = [c0[c], c1[c], c2[c], c3[c]];
                if m.iter().all(|&x| x != 0.0) {
                    for ((((v, &x0), &x1), &x2), &x3) in lc[c..n]
                        .iter_mut()
                        .zip(&c0[c..n])
                        .zip(&c1[c..n])
                        .zip(&c2[c..n])
                        .zip(&c3[c..n])
                    {
                        *v = (((*v - x0 * m[0]) - x1 * m[1]) - x2 * m[2]) - x3 * m[3];
                    }
                } else {
                    // a zero multiplier (the slacks' columns) adds nothing: the others in order
                    for (col, &a) in [c0, c1, c2, c3].into_iter().zip(&m) {
                        if a != 0.0 {
                            for (v, &x) in lc[c..n].iter_mut().zip(&col[c..n]) {
                                *v -= x * a;
                            }
                        }
                    }
                }
            }
            k += 4;
        }
        while k < n {
            pivot_column(l, n, k)?;
            if k + 1 == n {
                break;
            }
            let (k1, a1) = (k + 1, l[k + 1 + k * n]);
            if a1 != 0.0 {
                let (head, tail) = l.split_at_mut(k1 * n);
                for (lc, &lk) in tail[k1..n].iter_mut().zip(&head[k * n + k1..(k + 1) * n]) {
                    *lc -= lk * a1;
                }
            }
            pivot_column(l, n, k1)?;
            let (head, tail) = l.split_at_mut((k + 2) * n);
            let (colk, colk1) = head[k * n..].split_at(n);
            for c in k + 2..n {
                let lc = &mut tail[(c - k - 2) * n..(c - k - 1) * n];
                let (a, b) = (colk[c], colk1[c]);
                let (lk, lk1) = (&colk[c..n], &colk1[c..n]);
                match (a != 0.0, b != 0.0) {
                    (true, true) => {
                        for ((v, &x), &y) in lc[c..n].iter_mut().zip(lk).zip(lk1) {
                            *v = (*v - x * a) - y * b;
                        }
                    }
                    (true, false) => {
                        for (v, &x) in lc[c..n].iter_mut().zip(lk) {
                            *v -= x * a;
                        }
                    }
                    (false, true) => {
                        for (v, &y) in lc[c..n].iter_mut().zip(lk1) {
                            *v -= y * b;
                        }
                    }
                    (false, false) => {}
                }
            }
            k += 2;
        }
        self.accept();
        Ok(())
    }
}
