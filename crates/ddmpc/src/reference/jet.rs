//! Truncated Taylor series ("jets") so that every analytic trajectory is written once and gives
//! its time derivatives up to order 4 exactly.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::prelude::*;

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Taylor coefficients `c_k` of `f(t₀ + h) = Σ c_k h^k`, `k = 0..=4`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet(pub [f64; 5]);

impl Jet {
    /// The independent variable at `t`.
    pub fn var(t: f64) -> Self {
        Jet([t, 1.0, 0.0, 0.0, 0.0])
    }

    pub fn constant(c: f64) -> Self {
        Jet([c, 0.0, 0.0, 0.0, 0.0])
    }

    /// `(sin f, cos f)` by the recurrences `s' = c f'`, `c' = −s f'`.
    pub fn sin_cos(self) -> (Jet, Jet) {
        let a = self.0;
        let mut s = [0.0; 5];
        let mut c = [0.0; 5];
        s[0] = a[0].sin();
        c[0] = a[0].cos();
        for k in 1..5 {
            let (mut sk, mut ck) = (0.0, 0.0);
            for j in 1..=k {
                sk += j as f64 * a[j] * c[k - j];
                ck -= j as f64 * a[j] * s[k - j];
            }
            s[k] = sk / k as f64;
            c[k] = ck / k as f64;
        }
        (Jet(s), Jet(c))
    }

    pub fn sin(self) -> Jet {
        self.sin_cos().0
    }

    /// `[f, f', f'', f''', f'''']`.
    pub fn derivatives(self) -> [f64; 5] {
        let f = [1.0, 1.0, 2.0, 6.0, 24.0];
        let mut d = self.0;
        for (v, fk) in d.iter_mut().zip(f) {
            *v *= fk;
        }
        d
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        let mut r = self.0;
        for (x, y) in r.iter_mut().zip(o.0) {
            *x += y;
        }
        Jet(r)
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        self + (-o)
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        self * -1.0
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        let mut r = [0.0; 5];
        for (k, rk) in r.iter_mut().enumerate() {
            for j in 0..=k {
                *rk += self.0[j] * o.0[k - j];
            }
        }
        Jet(r)
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, d: Jet) -> Jet {
        let mut q = [0.0; 5];
        for k in 0..5 {
            let mut acc = self.0[k];
            for j in 1..=k {
                acc -= d.0[j] * q[k - j];
            }
            q[k] = acc / d.0[0];
        }
        Jet(q)
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, s: f64) -> Jet {
        Jet(self.0.map(|v| v * s))
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    fn add(self, s: f64) -> Jet {
        let mut r = self.0;
        r[0] += s;
        Jet(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_of_a_composite_match_closed_form() {
        // f = sin(2t) / (1 + t²) at t = 0.7, derivatives checked by central differences of f'.
        let f = |t: f64| {
            let x = Jet::var(t);
            (x * 2.0).sin() / (x * x + 1.0)
        };
        let t = 0.7;
        let d = f(t).derivatives();
        let g = |t: f64| (2.0 * t).sin() / (1.0 + t * t);
        assert!((d[0] - g(t)).abs() < 1e-15);
        let h = 1e-3;
        let (up, down) = (f(t + h).derivatives(), f(t - h).derivatives());
        for (k, &dk) in d.iter().enumerate().skip(1) {
            let fd = (up[k - 1] - down[k - 1]) / (2.0 * h);
            assert!(
                (fd - dk).abs() < 1e-4 * (1.0 + dk.abs()),
                "order {k}: {fd} vs {dk}"
            );
        }
    }
}
