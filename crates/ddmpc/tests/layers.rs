//! The core's layers point one way: every module of `src/` uses only modules of its own or a
//! lower layer (the list in `lib.rs`), and no two files use each other. Test code is left out.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;

/// Each top-level module's layer, from the bottom.
const LAYERS: &[(&str, usize)] = &[
    ("prelude", 0),
    ("error", 0),
    ("limits", 0),
    ("config", 0),
    ("clock", 0),
    ("kernels", 0),
    ("ring", 0),
    ("model", 1),
    ("reference", 2),
    ("stages", 3),
    ("problem", 4),
    ("solvers", 5),
    ("estimation", 6),
    ("controller", 7),
    ("simulation", 8),
    ("robustness", 9),
];

/// `src/a/b.rs` → `a::b`, `src/a/mod.rs` → `a`, `src/c.rs` → `c`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

/// The file's text without its test module (`#[cfg(test)]` then `mod …`, to the end).
fn without_tests(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let next = lines.get(i + 1).map_or("", |l| l.trim_start());
        if line.trim() == "#[cfg(test)]" && next.starts_with("mod ") && next.ends_with('{') {
            break;
        }
        out.push(*line);
    }
    out.join("\n")
}

/// Every `crate::x::y…` path the text names, as its segments.
fn crate_paths(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (i, _) in text.match_indices("crate::") {
        if text[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `extern crate::` never; `mycrate::` is another name
        }
        let rest = &text[i + "crate::".len()..];
        let mut segs = Vec::new();
        let mut s = rest;
        loop {
            let end = s
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(s.len());
            if end == 0 {
                break;
            }
            segs.push(s[..end].to_string());
            if s[end..].starts_with("::") {
                s = &s[end + 2..];
            } else {
                break;
            }
        }
        if !segs.is_empty() {
            out.push(segs);
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_module_uses_only_its_layer_and_those_below() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layer: BTreeMap<&str, usize> = LAYERS.iter().copied().collect();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for f in &files {
        let m = module_of(&src, f);
        if m == "lib" {
            continue; // the crate root re-exports every layer
        }
        let top = m.split("::").next().unwrap().to_string();
        let own = *layer
            .get(top.as_str())
            .unwrap_or_else(|| panic!("module `{top}` has no layer in LAYERS"));
        let text = without_tests(&fs::read_to_string(f).unwrap());
        for segs in crate_paths(&text) {
            let dep_top = segs[0].as_str();
            let Some(&dep) = layer.get(dep_top) else {
                continue; // an item of the crate root (a re-export)
            };
            if dep > own {
                wrong.push(format!(
                    "{m} uses crate::{} (layer {dep} > {own})",
                    segs.join("::")
                ));
            }
            // the file it names: the longest prefix that is a module file
            let target = (1..=segs.len())
                .rev()
                .map(|n| segs[..n].join("::"))
                .find(|p| modules.contains(p));
            if let Some(t) = target {
                if t != m {
                    uses.entry(m.clone()).or_default().insert(t);
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "layers used upwards:\n{}",
        wrong.join("\n")
    );
    let mut cycles = Vec::new();
    for (a, deps) in &uses {
        for b in deps {
            if a < b && uses.get(b).is_some_and(|d| d.contains(a)) {
                cycles.push(format!("{a} <-> {b}"));
            }
        }
    }
    assert!(
        cycles.is_empty(),
        "files that use each other:\n{}",
        cycles.join("\n")
    );
    // the test sees the crate: every layer has a file, and the stages use the reference
    assert!(LAYERS
        .iter()
        .all(|(t, _)| modules.iter().any(|m| m.split("::").next() == Some(t))));
    assert!(uses["stages::window"].contains("reference::robot"));
}
