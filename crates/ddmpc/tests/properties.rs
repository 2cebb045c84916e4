//! Property tests over random valid and invalid inputs: finite outputs within bounds,
//! bit-for-bit determinism, and no panics.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::{
    Circle, Controller, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams, Trajectory,
};
use proptest::prelude::*;

fn params_strategy() -> impl Strategy<Value = RobotParams> {
    prop::collection::vec(0.7f64..1.4, 16).prop_map(|f| {
        let mut p = RobotParams::default();
        for ((name, v), fi) in RobotParams::default().values().into_iter().zip(f) {
            p.set(name, v * fi).unwrap();
        }
        p
    })
}

fn config_strategy() -> impl Strategy<Value = MpcConfig> {
    (
        1usize..25,
        prop::array::uniform3(0.0f64..50.0),
        prop::array::uniform2(0.01f64..50.0),
        0.0f64..0.3,
        0.7f64..1.0,
        prop::option::of(2.0f64..8.0),
        prop::option::of(0.02f64..0.5),
        prop::bool::ANY,
    )
        .prop_map(|(n, qy, rdu, lo, hi, i_max, du, exact)| {
            MpcConfig::new(MpcSettings {
                N: n,
                Qy: qy,
                Rdu: rdu,
                u_min: lo,
                u_max: hi,
                max_current: i_max,
                max_du: du,
                model: if exact {
                    ModelKind::Exact
                } else {
                    ModelKind::Paper
                },
                ..Default::default()
            })
            .unwrap()
        })
}

#[derive(Debug, Clone)]
enum TrajSpec {
    S,
    Circle(f64, f64, f64),
}

impl TrajSpec {
    fn build(&self) -> Box<dyn Trajectory> {
        match *self {
            TrajSpec::S => Box::new(PaperSCurve),
            TrajSpec::Circle(r, w, ph) => Box::new(
                Circle::new(r, w, [0.0, 0.0], ph)
                    .unwrap()
                    .with_duration(3.0)
                    .unwrap(),
            ),
        }
    }
}

fn trajectory_strategy() -> impl Strategy<Value = TrajSpec> {
    prop_oneof![
        Just(TrajSpec::S),
        (0.5f64..3.0, 0.3f64..1.5, -3.0f64..3.0).prop_map(|(r, w, ph)| TrajSpec::Circle(r, w, ph)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn outputs_are_finite_bounded_and_deterministic(
        p in params_strategy(),
        cfg in config_strategy(),
        spec in trajectory_strategy(),
        offsets in prop::collection::vec(prop::array::uniform7(-1.0f64..1.0), 6),
    ) {
        let traj = spec.build();
        let Ok(mut a) = Controller::new(p, cfg.clone(), traj.as_ref()) else {
            // some random robots cannot follow the reference (an error, never a panic)
            return Ok(());
        };
        let mut b = Controller::new(p, cfg.clone(), traj.as_ref()).unwrap();
        for (k, off) in offsets.iter().enumerate().take(a.n_steps()) {
            let r = a.reference_state(k).unwrap();
            let (x, q) = (&r[..4], &r[4..]);
            let s = [x[0] + off[0], x[1] + off[1], x[2] + 10.0 * off[2], x[3] + 10.0 * off[3],
                     q[0] + 0.3 * off[4], q[1] + 0.3 * off[5], q[2] + 0.3 * off[6]];
            let (oa, ob) = (a.step(k, &s).unwrap(), b.step(k, &s).unwrap());
            for i in 0..2 {
                prop_assert!(oa.u[i].is_finite());
                prop_assert!(oa.u[i] >= cfg.u_min && oa.u[i] <= cfg.u_max, "{:?}", oa.u);
                prop_assert_eq!(oa.u[i].to_bits(), ob.u[i].to_bits());
            }
            prop_assert_eq!(oa.status, ob.status);
        }
    }

    #[test]
    fn random_invalid_input_never_panics(
        values in prop::collection::vec(prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0), -1e12f64..1e12], 16),
        state in prop::collection::vec(prop_oneof![Just(f64::NAN), Just(f64::NEG_INFINITY), -1e12f64..1e12], 0..10),
        k in 0usize..100,
        n in 0usize..600,
        t in prop_oneof![Just(0.0), Just(f64::NAN), -1.0f64..0.5],
    ) {
        let mut p = RobotParams::default();
        for (name, v) in RobotParams::FIELDS.iter().zip(&values[..4]) {
            p.set(name, *v).unwrap();
        }
        let _ = Controller::new(p, MpcConfig::default(), &PaperSCurve);
        if let Ok(cfg) = MpcConfig::new(MpcSettings { N: n.min(40), T: t, u_min: values[5], u_max: values[6], ..Default::default() }) {
            let _ = Controller::new(RobotParams::default(), cfg, &PaperSCurve);
        }
        let mut ctrl = Controller::new(RobotParams::default(), MpcConfig::default(), &PaperSCurve).unwrap();
        if let Ok(out) = ctrl.step(k, &state) {
            prop_assert!(out.u.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
        }
    }
}
