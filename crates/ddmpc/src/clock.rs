//! The clock a controller reads for its step times and for the active set's `time_limit`.
//! With `std` it is the monotonic system clock; without, the caller hands one in (a cycle
//! counter, a timer), or none, when step times read 0 and no time limit fires.

use alloc::sync::Arc;
use core::fmt::Debug;

/// A monotonic time source.
pub trait Clock: Debug + Send + Sync {
    /// Seconds since a fixed origin of the clock's choosing; never decreases.
    fn now_s(&self) -> f64;
}

/// No clock: every reading is 0.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl Clock for NoClock {
    fn now_s(&self) -> f64 {
        0.0
    }
}

/// The system's monotonic clock (`std::time::Instant`), from its creation.
#[cfg(feature = "std")]
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: std::time::Instant,
}

#[cfg(feature = "std")]
impl MonotonicClock {
    /// A clock that reads 0 now.
    pub fn new() -> Self {
        Self {
            origin: std::time::Instant::now(),
        }
    }
}

#[cfg(feature = "std")]
impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(feature = "std")]
impl Clock for MonotonicClock {
    fn now_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }
}

/// The clock a new controller reads: [`MonotonicClock`] with `std`, else [`NoClock`].
pub(crate) fn default_clock() -> Arc<dyn Clock> {
    #[cfg(feature = "std")]
    {
        Arc::new(MonotonicClock::new())
    }
    #[cfg(not(feature = "std"))]
    {
        Arc::new(NoClock)
    }
}

/// An instant on a clock after which a solve stops.
#[derive(Debug, Clone)]
pub struct Deadline {
    clock: Arc<dyn Clock>,
    at_s: f64,
}

impl Deadline {
    /// `seconds` from now on `clock`.
    pub fn after(clock: Arc<dyn Clock>, seconds: f64) -> Self {
        let at_s = clock.now_s() + seconds;
        Self { clock, at_s }
    }

    /// Whether it has passed.
    #[inline]
    pub fn passed(&self) -> bool {
        self.clock.now_s() >= self.at_s
    }
}
