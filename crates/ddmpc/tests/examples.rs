//! Every example answers `--help` with its usage and exit 0, refuses an argument it does not
//! take with one line on stderr and a non-zero exit, and ends quietly with status 141 when its
//! stdout is closed. `cargo test` builds the examples
//! beside the test binaries (`target/<profile>/examples/`), so nothing is compiled here.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

/// The tests here take turns: a child one test forks holds, until its exec, every descriptor of
/// the process, so it could keep the reader of the other test's closed pipe alive.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The examples of the crate: the files of `examples/` and the `[[example]]` tables.
fn example_names() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<String> = std::fs::read_dir(root.join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let mut lines = manifest.lines();
    while let Some(line) = lines.next() {
        if line.trim() == "[[example]]" {
            let name = lines.next().and_then(|l| l.trim().strip_prefix("name = "));
            names.push(name.unwrap().trim_matches('"').to_string());
        }
    }
    names.sort();
    names
}

/// Where `cargo test` put the example `name`: `target/<profile>/examples/`, beside `deps/`.
fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap().join("examples");
    let path = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "{} is missing: `cargo test -p ddmpc` builds the examples, `--test examples` alone does not",
        path.display()
    );
    path
}

#[test]
fn every_example_answers_help_and_refuses_an_unknown_argument() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let names = example_names();
    assert!(names.len() >= 10, "{names:?}");
    for name in &names {
        let bin = binary(name);
        for flag in ["--help", "-h"] {
            let out = Command::new(&bin).arg(flag).output().unwrap();
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success(), "{name} {flag}: {:?}", out.status);
            assert!(
                stdout.contains(&format!("--example {name}")),
                "{name} {flag} prints no usage: {stdout:?}"
            );
        }
        let out = Command::new(&bin).arg("--no-such-flag").output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} took --no-such-flag");
        assert_eq!(stderr.trim().lines().count(), 1, "{name}: {stderr:?}");
        assert!(stderr.contains("--no-such-flag"), "{name}: {stderr:?}");
    }
}

/// A pipe whose reader has gone: every write to it fails with `EPIPE`.
fn closed_pipe() -> Stdio {
    let mut reader = Command::new("true").stdin(Stdio::piped()).spawn().unwrap();
    let writer = reader.stdin.take().unwrap();
    assert!(reader.wait().unwrap().success());
    Stdio::from(writer)
}

#[test]
fn a_closed_stdout_ends_every_example_quietly() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut runs: Vec<(String, Vec<&str>)> = example_names()
        .into_iter()
        .map(|n| (n, vec!["--help"]))
        .collect();
    // and one whole run, whose output is its last line
    runs.push(("paper_s_curve".into(), vec![]));
    for (name, args) in &runs {
        let out = Command::new(binary(name))
            .args(args)
            .stdout(closed_pipe())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{name} {args:?}: {stderr}");
        assert!(stderr.is_empty(), "{name} {args:?}: {stderr}");
    }
}
