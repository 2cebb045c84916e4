//! Long runs: 10⁶ repeated steps of the S give the same bits; 10⁷ steps on an endless circle
//! (27 h at T = 0.01) keep the heap flat, repeat bit for bit and agree with a controller that
//! starts at the last step.
#![allow(unsafe_code)] // a counting global allocator needs an `unsafe impl`
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, Ordering};

use ddmpc::{Circle, Controller, MpcConfig, MpcSettings, PaperSCurve, RobotParams};

struct Counting;

static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);
static PEAK_BYTES: AtomicI64 = AtomicI64::new(0);

thread_local! {
    /// Only the test's own thread is counted: the harness's thread may print (and allocate)
    /// a "running for over 60 seconds" notice meanwhile.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn counted() -> bool {
    COUNTED.try_with(|c| c.get()).unwrap_or(false)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if counted() {
            let live = LIVE_BYTES.fetch_add(l.size() as i64, Ordering::Relaxed) + l.size() as i64;
            PEAK_BYTES.fetch_max(live, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if counted() {
            LIVE_BYTES.fetch_sub(l.size() as i64, Ordering::Relaxed);
        }
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The heap counters are global: the tests take turns.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Counts this thread's allocations until dropped. Declared after the turn's guard, so it is
/// dropped first: a test's thread that has given up its turn is counted no more (the
/// harness's work on that thread, sending the result and its captured output, would
/// otherwise land in the next test's window).
struct CountThisThread;

impl CountThisThread {
    fn start() -> Self {
        COUNTED.with(|c| c.set(true));
        Self
    }
}

impl Drop for CountThisThread {
    fn drop(&mut self) {
        COUNTED.with(|c| c.set(false));
    }
}

#[test]
fn a_million_steps_neither_grow_memory_nor_drift() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let _counted = CountThisThread::start();
    // u <= 0.8 binds at the S's bends: the fast path and Clarabel both run in the loop
    let cfg = MpcConfig::new(MpcSettings {
        u_max: 0.8,
        ..Default::default()
    })
    .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg, &PaperSCurve).unwrap();
    let n = ctrl.n_steps();
    let r = ctrl.sample_reference(0, n).unwrap();
    let states: Vec<[f64; 7]> = (0..n)
        .map(|k| {
            let (x, q) = (r.x_d(k), r.pose(k));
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
    // 10⁶ in release builds (the CI command runs this file with --release; `check.sh --soak`
    // sets 10⁷); fewer in debug.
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

/// The measured state at step `k`: the reference robot's, moved off it by a pattern that
/// changes with `k` (so constraints bind at times and every step differs).
fn measured(ctrl: &Controller, k: usize) -> [f64; 7] {
    let mut s = ctrl.reference_state(k).unwrap();
    let ph = (k % 977) as f64 * (2.0 * std::f64::consts::PI / 977.0);
    s[0] += 0.1 * ph.sin();
    s[3] -= 0.5 * ph.cos();
    s[4] += 0.005 * ph.cos();
    s[5] -= 0.005 * ph.sin();
    s[6] += 0.01 * (3.0 * ph).sin();
    s
}

/// Runs `steps` steps from 0; returns a hash of every input's bits and the last input.
fn endless_run(
    cfg: &MpcConfig,
    steps: usize,
    heap: Option<&mut (i64, i64, i64)>,
) -> (u64, [f64; 2]) {
    let circle = Circle::new(1.5, 1.5, [0.0, 0.0], 0.0)
        .unwrap()
        .with_duration(f64::INFINITY)
        .unwrap();
    let mut ctrl = Controller::new(RobotParams::default(), cfg.clone(), &circle).unwrap();
    assert_eq!(ctrl.n_steps(), usize::MAX);
    // warm up (the solver's first solves may size buffers), then measure
    let warm = 1000.min(steps);
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let mut last = [0.0; 2];
    let mut mix = |u: [f64; 2]| {
        for v in u {
            hash = (hash ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for k in 0..warm {
        let s = measured(&ctrl, k);
        let out = ctrl.step(k, &s).unwrap();
        mix(out.u);
    }
    let live_before = LIVE_BYTES.load(Ordering::Relaxed);
    PEAK_BYTES.store(live_before, Ordering::Relaxed);
    for k in warm..steps {
        let s = measured(&ctrl, k);
        let out = ctrl.step(k, &s).unwrap();
        assert!(out.status.is_solved(), "k = {k}: {:?}", out.status);
        mix(out.u);
        last = out.u;
    }
    if let Some(h) = heap {
        *h = (
            live_before,
            LIVE_BYTES.load(Ordering::Relaxed),
            PEAK_BYTES.load(Ordering::Relaxed),
        );
    }
    // the window after 10⁷ steps agrees with one computed afresh at the last step
    let k = steps - 1;
    let s = measured(&ctrl, k);
    ctrl.reset();
    let long = ctrl.step(k, &s).unwrap().u;
    let mut fresh = Controller::new(RobotParams::default(), cfg.clone(), &circle).unwrap();
    let short = fresh.step(k, &s).unwrap().u;
    for i in 0..2 {
        assert!(
            (long[i] - short[i]).abs() < 1e-9,
            "k = {k}: {long:?} after the run vs {short:?} from a fresh start"
        );
    }
    (hash, last)
}

#[test]
fn ten_million_steps_on_an_endless_circle_keep_the_heap_flat_and_repeat() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let _counted = CountThisThread::start();
    // the fast path takes most steps and Clarabel the rest, so 2 × 10⁷ steps fit in CI
    let cfg = MpcConfig::new(MpcSettings {
        T: 0.01,
        u_max: 0.9,
        ..Default::default()
    })
    .unwrap();
    // 10⁷ in release builds (the CI command runs this file with --release; `check.sh --soak`
    // sets 10⁸); fewer in debug.
    let default_steps = if cfg!(debug_assertions) {
        5_000
    } else {
        10_000_000
    };
    let steps: usize = std::env::var("DDMPC_ENDLESS_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_steps);
    let mut heap = (0, 0, 0);
    let t0 = std::time::Instant::now();
    // the repeat runs beside the counted run, on a thread of its own (not counted)
    let (h1, u1, (h2, u2)) = std::thread::scope(|s| {
        let repeat = s.spawn(|| endless_run(&cfg, steps, None));
        let (h1, u1) = endless_run(&cfg, steps, Some(&mut heap));
        (h1, u1, repeat.join().unwrap())
    });
    let first_s = t0.elapsed().as_secs_f64();
    let (live_before, live_after, peak) = heap;
    println!(
        "{steps} steps in {first_s:.1} s: live heap {live_before} B -> {live_after} B (peak {peak} B)"
    );
    assert!(
        live_after - live_before <= 0,
        "heap grew by {} B",
        live_after - live_before
    );
    assert_eq!(
        peak,
        live_before,
        "a step allocated {} B",
        peak - live_before
    );
    assert_eq!(h1, h2, "the repeat differs");
    assert_eq!(u1.map(f64::to_bits), u2.map(f64::to_bits));
}
