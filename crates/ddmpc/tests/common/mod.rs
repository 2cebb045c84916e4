#![allow(dead_code)]
//! Helpers shared by the integration tests.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::RobotParams;

/// Deterministic uniform numbers for the tests (xorshift64*).
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform in `0..k` (`k ≥ 1`).
    pub fn below(&mut self, k: usize) -> usize {
        ((self.uniform() * k as f64) as usize).min(k - 1)
    }

    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Every parameter scaled by a random factor in [0.5, 2].
    pub fn params(&mut self) -> RobotParams {
        let mut p = RobotParams::default();
        for (name, v) in RobotParams::default().values() {
            let f = self.range(0.5, 2.0);
            p.set(name, v * f).unwrap();
        }
        p
    }
}

pub fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}
