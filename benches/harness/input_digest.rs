//! A digest of the closed loop's inputs, bit for bit, on the paper scenario under 24
//! configurations (N = 5, 20, 40, 80; both models; offset-free; the 4 A limit at and between
//! the samples; with and without the fast path). A change that must not change behaviour
//! prints the same lines before and after it:
//! `cargo run --release --example input_digest > before.txt` at one commit, the same at the
//! other, then `cmp`.

#[path = "../../crates/ddmpc/examples/cli/mod.rs"]
mod cli;
#[path = "../../crates/ddmpc/examples/out/mod.rs"]
mod out;

use ddmpc::{
    simulate, ModelKind, MpcConfig, MpcSettings, PaperSCurve, RobotParams, SimulationOptions,
};

const USAGE: &str = "cargo run --release --example input_digest\n\
prints one line per configuration: its settings, an FNV-1a digest of every input's bits, the\n\
active-set iterations and the path of each step";

/// FNV-1a over the bytes of `words`: stable across toolchains, unlike `DefaultHasher`.
fn fnv1a(words: impl Iterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

fn main() -> Result<(), ddmpc::Error> {
    cli::args(USAGE, &[], &[], 0);
    for n in [5usize, 20, 40, 80] {
        for (model, offset_free, between, fast_path, max_current) in [
            (ModelKind::Exact, true, true, true, Some(4.0)),
            (ModelKind::Exact, true, false, true, Some(4.0)),
            (ModelKind::Exact, false, true, false, Some(4.0)),
            (ModelKind::Paper, false, false, true, Some(4.0)),
            (ModelKind::Paper, false, false, true, None),
            (ModelKind::Paper, true, false, false, Some(3.0)),
        ] {
            let config = MpcConfig::new(MpcSettings {
                N: n,
                model,
                offset_free,
                current_limit_between_samples: between,
                fast_path,
                max_current,
                max_du: (n == 40).then_some(0.05),
                ..Default::default()
            })?;
            let run = simulate(
                RobotParams::default(),
                config,
                &PaperSCurve,
                &SimulationOptions::default(),
            )?;
            let digest = fnv1a(run.u.iter().flat_map(|u| [u[0].to_bits(), u[1].to_bits()]));
            let paths: Vec<&str> = run.path.iter().map(|p| p.as_str()).collect();
            out::say!(
                "N={n} {model:?} offset_free={offset_free} between={between} fast_path={fast_path} \
                 max_current={max_current:?} inputs={digest:016x} iterations={:?} paths={paths:?}",
                run.iterations
            );
        }
    }
    Ok(())
}
