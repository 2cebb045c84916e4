//! The firmware's closed loops (`firmware/`, run in QEMU by `scripts/firmware.sh`) against the
//! same loops on the host: every input within 1e-9. The firmware's log is read from
//! `DDMPC_FIRMWARE_LOG`; `scripts/firmware.sh` runs this test with `--ignored` after QEMU.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
#[path = "../../../firmware/src/scenario.rs"]
#[allow(dead_code)]
mod scenario;

use std::collections::BTreeMap;

use common::ClosedLoop;

#[test]
#[ignore = "needs the firmware's log: scripts/firmware.sh runs it"]
fn the_firmware_steps_as_the_host_does() {
    let path = std::env::var("DDMPC_FIRMWARE_LOG").expect("DDMPC_FIRMWARE_LOG names the log");
    let log = std::fs::read_to_string(&path).unwrap();
    let mut chip: BTreeMap<(String, usize), [f64; 2]> = BTreeMap::new();
    for line in log.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if let ["u", run, k, a, b] = f[..] {
            chip.insert(
                (run.to_string(), k.parse().unwrap()),
                [a.parse().unwrap(), b.parse().unwrap()],
            );
        }
    }
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for run in &scenario::RUNS {
        let (ctrl, plant, state) = scenario::build(run).unwrap();
        let mut lp = ClosedLoop { ctrl, plant, state };
        for k in 0..lp.ctrl.n_steps() {
            let u = lp.step(k).u;
            let c = chip
                .get(&(run.name.to_string(), k))
                .unwrap_or_else(|| panic!("{} step {k} missing from {path}", run.name));
            for i in 0..2 {
                let d = (u[i] - c[i]).abs();
                worst = worst.max(d);
                assert!(d <= 1e-9, "{} step {k}: host {u:?}, chip {c:?}", run.name);
            }
            compared += 1;
        }
    }
    assert_eq!(
        compared,
        chip.len(),
        "the chip logged steps the host did not make"
    );
    println!("{compared} steps compared, largest difference {worst:e}");
}
