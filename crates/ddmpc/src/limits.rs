//! Limits on what one call may take: the samples it holds and how long it runs before it
//! looks for an interrupt.

#[cfg(feature = "std")]
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// Most samples one run logs, and most samples one reference range holds: 10^7, about 160
/// bytes a row in the core (1.6 GB), as much again once copied to numpy. A longer run or range
/// is refused by name before anything is allocated.
pub const MAX_SAMPLES: usize = 10_000_000;

/// Largest robot parameter in SI units, and the smallest positive one: within them the model's
/// products (eq 10, the 8×8 steady state) stay far from overflow and rank loss.
pub const PARAM_RANGE: (f64, f64) = (1e-12, 1e12);

/// Largest Kalman-filter and declared sensor noise (standard deviations): their squares and
/// the covariances built from them stay finite. Far beyond any sensor (1e6 m, 1e6 rad).
pub const MAX_NOISE: f64 = 1e6;

/// Smallest `kf_measurement_noise`: its variance keeps the innovation covariance invertible.
pub const MIN_MEASUREMENT_NOISE: f64 = 1e-12;

/// How often a long loop calls its interrupt hook.
#[cfg(feature = "std")]
pub const INTERRUPT_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// Without `std` (no clock), how many checks pass between two calls of the hook.
#[cfg(not(feature = "std"))]
pub const INTERRUPT_CHECK_EVERY: u32 = 4096;

/// Calls `hook` when [`INTERRUPT_CHECK_INTERVAL`] has passed since the last call (without
/// `std`, every `INTERRUPT_CHECK_EVERY` checks); a hook that returns true stops the loop
/// with [`Error::Interrupted`].
#[derive(Debug)]
pub(crate) struct InterruptCheck {
    #[cfg(feature = "std")]
    last: Instant,
    #[cfg(not(feature = "std"))]
    count: u32,
}

impl InterruptCheck {
    pub(crate) fn new() -> Self {
        Self {
            #[cfg(feature = "std")]
            last: Instant::now(),
            #[cfg(not(feature = "std"))]
            count: 0,
        }
    }

    pub(crate) fn check(&mut self, step: usize, hook: &mut dyn FnMut() -> bool) -> Result<()> {
        #[cfg(feature = "std")]
        {
            if self.last.elapsed() < INTERRUPT_CHECK_INTERVAL {
                return Ok(());
            }
            self.last = Instant::now();
        }
        #[cfg(not(feature = "std"))]
        {
            self.count += 1;
            if self.count < INTERRUPT_CHECK_EVERY {
                return Ok(());
            }
            self.count = 0;
        }
        if hook() {
            Err(Error::Interrupted { step })
        } else {
            Ok(())
        }
    }
}
