//! The exact model against central differences of the nonlinear plant, and its closed-loop
//! figures (an independent implementation: 0.00085 m at N = 5, 0.00048 m at N = 20).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use ddmpc::internals;
use ddmpc::{
    simulate, ModelKind, MpcConfig, MpcSettings, PaperSCurve, Plant, RobotParams, SimulationOptions,
};

fn exact_cfg(n: usize) -> MpcConfig {
    MpcConfig::new(MpcSettings {
        N: n,
        model: ModelKind::Exact,
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn stage_matrices_and_drift_match_the_nonlinear_plant() {
    let p = RobotParams::default();
    let (r, model) = internals::precomputed(&p, &exact_cfg(5), &PaperSCurve, 40).unwrap();
    let plant = Plant::new(&p, 0.1, 2e-5).unwrap();
    assert_eq!(model.nx, 7);
    for k in [0, 7, 15, 30] {
        // deviation after one sample from reference state + dx with input u_r + du
        let next = |dx: [f64; 7], du: [f64; 2]| {
            let (xr, q) = (r.x_d(k), r.pose(k));
            let mut s = [
                xr[0] + dx[0],
                xr[1] + dx[1],
                xr[2] + dx[2],
                xr[3] + dx[3],
                q[0] + dx[4],
                q[1] + dx[5],
                q[2] + dx[6],
            ];
            plant.advance(&mut s, [r.u_d(k)[0] + du[0], r.u_d(k)[1] + du[1]]);
            let (xr1, q1) = (r.x_d(k + 1), r.pose(k + 1));
            [
                s[0] - xr1[0],
                s[1] - xr1[1],
                s[2] - xr1[2],
                s[3] - xr1[3],
                s[4] - q1[0],
                s[5] - q1[1],
                s[6] - q1[2],
            ]
        };
        let c = model.c(k);
        let zero = next([0.0; 7], [0.0; 2]);
        for i in 0..7 {
            let tol = if i < 4 {
                1e-6 * (1.0 + r.x_d(k + 1).abs().max())
            } else {
                1e-7
            };
            assert!(
                (zero[i] - c[i]).abs() < tol,
                "k = {k}: drift[{i}] {} vs {}",
                zero[i],
                c[i]
            );
        }
        // the drift is real (the paper model ignores it): millimetres per sample
        assert!(c[4].abs() + c[5].abs() > 1e-5, "k = {k}: drift {c:?}");
        let scales = [0.01, 0.01, 1.0, 1.0, 1e-3, 1e-3, 1e-3];
        for col in 0..9 {
            let (mut dp, mut dm) = ([0.0; 7], [0.0; 7]);
            let (mut up, mut um) = ([0.0; 2], [0.0; 2]);
            let eps = if col < 7 { scales[col] } else { 1e-3 };
            if col < 7 {
                dp[col] = eps;
                dm[col] = -eps;
            } else {
                up[col - 7] = eps;
                um[col - 7] = -eps;
            }
            let (fp, fm) = (next(dp, up), next(dm, um));
            for i in 0..7 {
                let fd = (fp[i] - fm[i]) / (2.0 * eps);
                let m = if col < 7 {
                    model.a(k)[col * 7 + i]
                } else {
                    model.b(k)[(col - 7) * 7 + i]
                };
                assert!(
                    (fd - m).abs() < 1e-5 * (1.0 + m.abs()),
                    "k = {k}, d x̄[{i}] / d col {col}: fd {fd} vs {m}"
                );
            }
        }
    }
}

#[test]
fn exact_model_tracks_below_a_millimetre() {
    let r5 = simulate(
        RobotParams::default(),
        exact_cfg(5),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(
        r5.rms_position_error() <= 0.001,
        "N = 5: {}",
        r5.rms_position_error()
    );
    let r20 = simulate(
        RobotParams::default(),
        exact_cfg(20),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(
        r20.rms_position_error() <= 0.0006,
        "N = 20: {}",
        r20.rms_position_error()
    );
    for r in [&r5, &r20] {
        assert!(r.u_min() >= 0.0 && r.u_max() <= 1.0);
        assert_eq!(r.fallback_steps(), 0);
    }
    let paper = simulate(
        RobotParams::default(),
        MpcConfig::default(),
        &PaperSCurve,
        &SimulationOptions::default(),
    )
    .unwrap();
    assert!(paper.rms_position_error() > 5.0 * r5.rms_position_error());
}
