//! 10⁶ steps: no growth in heap use and no drift in the answer for a repeated state.
#![allow(unsafe_code)] // a counting global allocator needs an `unsafe impl`
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, Ordering};

use ddmpc::{Controller, MpcConfig, MpcSettings, PaperSCurve, RobotParams};

struct Counting;

static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);
static PEAK_BYTES: AtomicI64 = AtomicI64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let live = LIVE_BYTES.fetch_add(l.size() as i64, Ordering::Relaxed) + l.size() as i64;
        PEAK_BYTES.fetch_max(live, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE_BYTES.fetch_sub(l.size() as i64, Ordering::Relaxed);
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_million_steps_neither_grow_memory_nor_drift() {
    // u <= 0.8 binds at the S's bends: the fast path and Clarabel both run in the loop
    let cfg = MpcConfig::new(MpcSettings {
        u_max: 0.8,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    let n = ctrl.n_steps();
    let states: Vec<[f64; 7]> = (0..n)
        .map(|k| {
            let r = ctrl.reference();
            let (x, q) = (r.x_d[k], r.pose[k]);
            [
                x[0] + 0.1,
                x[1],
                x[2],
                x[3] - 1.0,
                q[0] + 0.01,
                q[1],
                q[2] - 0.01,
            ]
        })
        .collect();
    let first: Vec<[f64; 2]> = (0..n)
        .map(|k| ctrl.step(k, &states[k]).unwrap().u)
        .collect();
    let qp_steps = (0..n)
        .filter(|&k| ctrl.step(k, &states[k]).unwrap().path != ddmpc::SolvePath::Unconstrained)
        .count();
    assert!(
        qp_steps > 0 && qp_steps < n,
        "{qp_steps} of {n} steps solve the QP"
    );
    ctrl.reset();
    // 10⁶ in release builds (the CI command runs this file with --release); fewer in debug.
    let default_steps = if cfg!(debug_assertions) {
        20_000
    } else {
        1_000_000
    };
    let steps: usize = std::env::var("DDMPC_LONG_RUN_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_steps);
    let live_before = LIVE_BYTES.load(Ordering::Relaxed);
    PEAK_BYTES.store(live_before, Ordering::Relaxed);
    for i in 0..steps {
        let k = i % n;
        if k == 0 {
            ctrl.reset();
        }
        let out = ctrl.step(k, &states[k]).unwrap();
        // the same sequence of (k, state) after a reset gives the same bits
        assert_eq!(out.u[0].to_bits(), first[k][0].to_bits(), "step {i}");
        assert_eq!(out.u[1].to_bits(), first[k][1].to_bits(), "step {i}");
    }
    let live_after = LIVE_BYTES.load(Ordering::Relaxed);
    let max_live = PEAK_BYTES.load(Ordering::Relaxed);
    println!("{steps} steps: live heap {live_before} B -> {live_after} B (peak {max_live} B)");
    assert!(
        live_after - live_before <= 0,
        "heap grew by {} B",
        live_after - live_before
    );
    assert!(
        max_live - live_before < 64 * 1024,
        "transient heap {} B",
        max_live - live_before
    );
    // a repeated (k, state) gives the same answer however often it is asked
    let again = ctrl.step(5, &states[5]).unwrap().u;
    let again2 = ctrl.step(5, &states[5]).unwrap().u;
    assert_eq!(again, again2);
}
