//! The C API called as C would, against the core called from Rust.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a failure is a panic

use super::*;
use std::ptr::{null, null_mut};

fn defaults() -> (DdmpcSettings, DdmpcRobotParams) {
    let mut s = std::mem::MaybeUninit::uninit();
    let mut p = std::mem::MaybeUninit::uninit();
    unsafe {
        assert_eq!(ddmpc_settings_default(s.as_mut_ptr()), DdmpcOk);
        assert_eq!(ddmpc_robot_params_default(p.as_mut_ptr()), DdmpcOk);
        (s.assume_init(), p.assume_init())
    }
}

fn s_curve() -> DdmpcTrajectory {
    DdmpcTrajectory {
        kind: DdmpcTrajectoryKind::DdmpcTrajectorySCurve as i32,
        radius_m: 0.0,
        angular_rate_rad_s: 0.0,
        center: [0.0; 2],
        phase_rad: 0.0,
        duration_s: 0.0,
        waypoints: null(),
        n_waypoints: 0,
    }
}

fn message() -> String {
    let mut buf = [0u8; DDMPC_MESSAGE_CAPACITY + 1];
    let n = unsafe { ddmpc_last_error_message(buf.as_mut_ptr().cast(), buf.len()) };
    String::from_utf8_lossy(&buf[..n.min(DDMPC_MESSAGE_CAPACITY)]).into_owned()
}

/// The paper scenario's closed loop through the C API: the inputs of every step.
fn c_api_loop(s: &DdmpcSettings, traj: &DdmpcTrajectory) -> Vec<[f64; 2]> {
    let (_, p) = defaults();
    let (mut ctrl, mut plant) = (null_mut(), null_mut());
    let mut us = Vec::new();
    unsafe {
        assert_eq!(
            ddmpc_create(s, &p, traj, &mut ctrl),
            DdmpcOk,
            "{}",
            message()
        );
        assert_eq!(ddmpc_plant_create(&p, s.T, 1e-3, &mut plant), DdmpcOk);
        let (mut n, mut m) = (0, 0);
        assert_eq!(ddmpc_dimensions(ctrl, &mut n, &mut m), DdmpcOk);
        assert_eq!(m, 7);
        let mut x = [0.0; 7];
        assert_eq!(ddmpc_reference_state(ctrl, 0, x.as_mut_ptr()), DdmpcOk);
        for k in 0..n {
            let (mut u, mut status) = ([0.0; 2], -1);
            assert_eq!(ddmpc_prepare(ctrl, k), DdmpcOk);
            let e = ddmpc_step(ctrl, k, x.as_ptr(), 7, u.as_mut_ptr(), &mut status);
            assert_eq!(e, DdmpcOk, "{}", message());
            assert!(status <= DdmpcStepStatus::DdmpcStepAlmostSolved as i32);
            assert_eq!(
                ddmpc_plant_advance(plant, x.as_mut_ptr(), u.as_ptr(), null_mut()),
                DdmpcOk
            );
            us.push(u);
        }
        ddmpc_plant_destroy(plant);
        ddmpc_destroy(ctrl);
    }
    us
}

/// The same loop on the core's Rust API.
pub(crate) fn rust_loop(settings: MpcSettings, traj: &dyn Trajectory) -> Vec<[f64; 2]> {
    let params = RobotParams::default();
    let cfg = MpcConfig::new(settings).unwrap();
    let plant = Plant::new(&params, cfg.T, 1e-3).unwrap();
    let mut ctrl = Controller::new(params, cfg, traj).unwrap();
    let mut x = ctrl.reference_state(0).unwrap();
    (0..ctrl.n_steps())
        .map(|k| {
            ctrl.prepare(k).unwrap();
            let u = ctrl.step(k, &x).unwrap().u;
            plant.advance(&mut x, u);
            u
        })
        .collect()
}

#[test]
fn the_c_api_loop_is_the_rust_loop() {
    let (mut s, _) = defaults();
    assert_eq!(
        c_api_loop(&s, &s_curve()),
        rust_loop(MpcSettings::default(), &PaperSCurve)
    );
    s.max_current_a = 4.0;
    s.current_limit_between_samples = true;
    s.model = DdmpcModel::DdmpcModelExact as i32;
    let settings = MpcSettings {
        max_current: Some(4.0),
        current_limit_between_samples: true,
        model: ModelKind::Exact,
        ..Default::default()
    };
    assert_eq!(
        c_api_loop(&s, &s_curve()),
        rust_loop(settings, &PaperSCurve)
    );
}

#[test]
fn circles_and_waypoints() {
    let (s, _) = defaults();
    let mut circle = s_curve();
    circle.kind = DdmpcTrajectoryKind::DdmpcTrajectoryCircle as i32;
    (
        circle.radius_m,
        circle.angular_rate_rad_s,
        circle.duration_s,
    ) = (1.0, 0.5, 3.0);
    let c = Circle::new(1.0, 0.5, [0.0; 2], 0.0)
        .unwrap()
        .with_duration(3.0)
        .unwrap();
    assert_eq!(
        c_api_loop(&s, &circle),
        rust_loop(MpcSettings::default(), &c)
    );
    let rows = [0.0, 0.0, 0.0, 1.0, 0.3, 0.1, 2.0, 0.7, 0.5, 3.0, 1.0, 1.0];
    let mut w = s_curve();
    w.kind = DdmpcTrajectoryKind::DdmpcTrajectoryWaypoints as i32;
    (w.waypoints, w.n_waypoints) = (rows.as_ptr(), 4);
    let ours = c_api_loop(&s, &w);
    let col = |c: usize| rows.iter().skip(c).step_by(3).copied().collect::<Vec<_>>();
    let core = ddmpc::Waypoints::new(&col(0), &col(1), &col(2)).unwrap();
    let theirs = rust_loop(MpcSettings::default(), &core);
    assert_eq!(ours.len(), theirs.len());
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "waypoint loops differ by {worst:e}");
}

/// Every message check in one test: the message buffer is shared by the whole process.
#[test]
fn errors_are_codes_with_messages() {
    let (mut s, p) = defaults();
    let t = s_curve();
    let mut ctrl = null_mut();
    unsafe {
        assert_eq!(ddmpc_create(null(), &p, &t, &mut ctrl), DdmpcNullPointer);
        assert!(message().contains("`settings` is NULL"), "{}", message());
        assert_eq!(ddmpc_create(&s, &p, &t, null_mut()), DdmpcNullPointer);
        s.N = 0;
        assert_eq!(ddmpc_create(&s, &p, &t, &mut ctrl), DdmpcInvalidValue);
        assert!(ctrl.is_null());
        assert!(
            message().contains("`N`") || message().contains("horizon"),
            "{}",
            message()
        );
        s.N = 5;
        s.model = 7;
        assert_eq!(ddmpc_create(&s, &p, &t, &mut ctrl), DdmpcInvalidValue);
        assert!(message().contains("`model` = 7"), "{}", message());
        s.model = 0;
        let mut bad = p;
        bad.R = -1.0;
        assert_eq!(ddmpc_create(&s, &bad, &t, &mut ctrl), DdmpcInvalidValue);
        assert!(message().contains("`R`"), "{}", message());
        let mut w = t;
        w.kind = 2;
        w.n_waypoints = 3;
        assert_eq!(ddmpc_create(&s, &p, &w, &mut ctrl), DdmpcNullPointer);
        assert!(message().contains("`waypoints` is NULL"), "{}", message());
        w.n_waypoints = usize::MAX;
        assert_eq!(ddmpc_create(&s, &p, &w, &mut ctrl), DdmpcInvalidValue);
        // the core's checks, by the core's names: one row, time going back, a NaN
        let one = [0.0; 3];
        (w.waypoints, w.n_waypoints) = (one.as_ptr(), 1);
        assert_eq!(ddmpc_create(&s, &p, &w, &mut ctrl), DdmpcShortBuffer);
        assert!(message().contains("`t`"), "{}", message());
        let back = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0];
        (w.waypoints, w.n_waypoints) = (back.as_ptr(), 2);
        assert_eq!(ddmpc_create(&s, &p, &w, &mut ctrl), DdmpcInvalidValue);
        assert!(message().contains("`t[1]`"), "{}", message());
        let nan = [0.0, 0.0, 0.0, 1.0, f64::NAN, 1.0];
        (w.waypoints, w.n_waypoints) = (nan.as_ptr(), 2);
        assert_eq!(ddmpc_create(&s, &p, &w, &mut ctrl), DdmpcInvalidValue);
        assert!(message().contains("`x[1]`"), "{}", message());

        assert_eq!(ddmpc_create(&s, &p, &t, &mut ctrl), DdmpcOk);
        let y = [0.0; 7];
        let mut u = [9.0; 2];
        assert_eq!(
            ddmpc_step(ctrl, 0, y.as_ptr(), 6, u.as_mut_ptr(), null_mut()),
            DdmpcShortBuffer
        );
        assert!(
            message().contains("`y` has 6 values, expected 7"),
            "{}",
            message()
        );
        assert_eq!(
            ddmpc_step(ctrl, 0, null(), 7, u.as_mut_ptr(), null_mut()),
            DdmpcNullPointer
        );
        assert_eq!(
            ddmpc_step(ctrl, 0, y.as_ptr(), 7, null_mut(), null_mut()),
            DdmpcNullPointer
        );
        assert_eq!(
            ddmpc_step(null_mut(), 0, y.as_ptr(), 7, u.as_mut_ptr(), null_mut()),
            DdmpcNullPointer
        );
        assert_eq!(u, [9.0; 2]);
        let nan = [f64::NAN; 7];
        assert_eq!(
            ddmpc_step(ctrl, 0, nan.as_ptr(), 7, u.as_mut_ptr(), null_mut()),
            DdmpcInvalidValue
        );
        assert_eq!(
            ddmpc_step(ctrl, 100_000, y.as_ptr(), 7, u.as_mut_ptr(), null_mut()),
            DdmpcInvalidValue
        );
        assert_eq!(ddmpc_set_trajectory(ctrl, null(), 3), DdmpcNullPointer);
        assert_eq!(ddmpc_prepare(null_mut(), 0), DdmpcNullPointer);
        assert_eq!(ddmpc_reset(ctrl), DdmpcOk);
        assert_eq!(ddmpc_reference_state(ctrl, 0, null_mut()), DdmpcNullPointer);
        let mut status = -1;
        assert_eq!(
            ddmpc_step(ctrl, 0, y.as_ptr(), 7, u.as_mut_ptr(), &mut status),
            DdmpcOk
        );
        let name = std::ffi::CStr::from_ptr(ddmpc_step_status_name(status));
        assert!(name.to_str().unwrap() == "solved", "{name:?}");
        assert_eq!(
            std::ffi::CStr::from_ptr(ddmpc_step_status_name(99)).to_str(),
            Ok("?")
        );
        ddmpc_destroy(ctrl);
        ddmpc_destroy(null_mut());
        ddmpc_plant_destroy(null_mut());

        // the buffer: cut at its capacity on a character boundary, NUL-terminated
        let long = "é".repeat(200);
        error::fail(DdmpcOther, format_args!("{long}"));
        let mut buf = [0xffu8; 300];
        assert_eq!(
            ddmpc_last_error_message(buf.as_mut_ptr().cast(), buf.len()),
            256
        );
        assert_eq!(buf[256], 0);
        assert!(std::str::from_utf8(&buf[..256]).is_ok());
        let mut short = [0xffu8; 5];
        assert_eq!(ddmpc_last_error_message(short.as_mut_ptr().cast(), 5), 256);
        assert_eq!(short[4], 0);
        assert_eq!(ddmpc_last_error_message(null_mut(), 0), 256);
    }
}

#[test]
fn a_panic_becomes_an_error_code() {
    let e = guard(|| {
        let v: Vec<i32> = Vec::new();
        #[allow(clippy::unwrap_used)]
        let x = v.first().copied().unwrap();
        std::hint::black_box(x);
        Ok(())
    });
    assert_eq!(e, DdmpcPanic);
}

/// The C example's log (`DDMPC_CAPI_LOG`, lines `u k u_L u_R status`) against the same loop
/// on the core's Rust API; run by scripts/capi.sh.
#[test]
#[ignore = "needs the C example's output (scripts/capi.sh)"]
fn c_example_log_matches_rust() {
    let path = std::env::var("DDMPC_CAPI_LOG").expect("DDMPC_CAPI_LOG");
    let log = std::fs::read_to_string(&path).unwrap();
    let got: Vec<[f64; 2]> = log
        .lines()
        .filter_map(|l| l.strip_prefix("u "))
        .map(|l| {
            let f: Vec<f64> = l
                .split_whitespace()
                .take(3)
                .map(|v| v.parse().unwrap())
                .collect();
            [f[1], f[2]]
        })
        .collect();
    let want = rust_loop(MpcSettings::default(), &PaperSCurve);
    assert_eq!(got.len(), want.len(), "steps in {path}");
    let worst = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max);
    println!("{} steps compared, largest difference {worst:e}", got.len());
    assert!(worst <= 1e-12, "largest difference {worst:e}");
}

#[test]
fn set_trajectory_is_the_core_s() {
    let (s, p) = defaults();
    let t = s_curve();
    let rows = [0.0, 0.0, 5.0, 1.0, 0.9, 4.6, 2.0, 0.7, 2.3, 3.0, -0.4, -4.9];
    let mut w = s_curve();
    w.kind = DdmpcTrajectoryKind::DdmpcTrajectoryWaypoints as i32;
    (w.waypoints, w.n_waypoints) = (rows.as_ptr(), 4);
    let col = |c: usize| rows.iter().skip(c).step_by(3).copied().collect::<Vec<_>>();
    let core_w = ddmpc::Waypoints::new(&col(0), &col(1), &col(2)).unwrap();
    let params = RobotParams::default();
    let cfg = MpcConfig::new(MpcSettings::default()).unwrap();
    let mut rust = Controller::new(params, cfg, &PaperSCurve).unwrap();
    let mut ctrl = null_mut();
    unsafe {
        assert_eq!(ddmpc_create(&s, &p, &t, &mut ctrl), DdmpcOk);
        let mut x = rust.reference_state(0).unwrap();
        let plant = Plant::new(&params, 0.1, 1e-3).unwrap();
        for k in 0..20 {
            if k == 10 {
                let (a, b) = (
                    ddmpc_set_trajectory(ctrl, &w, 10),
                    rust.set_trajectory(&core_w, 10),
                );
                assert_eq!(b, Ok(()));
                assert_eq!(a, DdmpcOk, "{}", message());
            }
            let mut u = [0.0; 2];
            assert_eq!(
                ddmpc_step(ctrl, k, x.as_ptr(), 7, u.as_mut_ptr(), null_mut()),
                DdmpcOk
            );
            let want = rust.step(k, &x).unwrap().u;
            for i in 0..2 {
                assert!((u[i] - want[i]).abs() < 1e-9, "step {k}: {u:?} vs {want:?}");
            }
            plant.advance(&mut x, u);
        }
        ddmpc_destroy(ctrl);
    }
}
