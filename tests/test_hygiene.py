"""Tracked files hold no temporary paths, no machine paths, no commit hashes and cite nothing
outside the repository; the declared licence has its files."""

import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Built from pieces so that this file does not match itself.
FORBIDDEN = {
    "temporary path": re.compile("/" + "tmp/"),
    "machine path": re.compile("/" + "work/"),
    "engineering notes outside the repository": re.compile(r"\b" + "SP" + r"EC\b"),
    "commit-specific text": re.compile(r"\b(un)?commit" + r"ted change|\bcommit [0-9a-f]{7,40}\b"),
}
# Lowercase hex of 7 to 40 digits with both digits and letters reads as a commit hash; float
# literals such as 1e12f64 are not.
HASH = re.compile(
    r"(?<![0-9A-Za-z_.])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![0-9A-Za-z_])"
)
FLOAT_LITERAL = re.compile(r"^[0-9]+e[0-9]+f(32|64)$")
# benches/README.md names the commit each table was measured at, on a line of its own
# (tests/test_docs.py checks that the commit exists).
MEASURED_AT = re.compile(r"^Measured at commit `[0-9a-f]{7,40}`")
SKIP_SUFFIXES = {".png", ".gif", ".svg", ".pdf", ".lock"}


def tracked_files() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout.decode()
    files = [ROOT / f for f in out.split("\0") if f]
    return [f for f in files if f.suffix not in SKIP_SUFFIXES and f.is_file()]


def test_tracked_files_are_clean() -> None:
    found = []
    files = tracked_files()
    assert len(files) > 50
    for path in files:
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("LICENSE"):
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for what, pattern in FORBIDDEN.items():
                if pattern.search(line):
                    found.append(f"{rel}:{n}: {what}: {line.strip()[:100]}")
            if rel == "benches/README.md" and MEASURED_AT.match(line):
                continue
            for m in HASH.finditer(line):
                if not FLOAT_LITERAL.match(m.group()):
                    found.append(f"{rel}:{n}: commit hash? {m.group()}: {line.strip()[:100]}")
    assert not found, "\n".join(found)


def test_the_patterns_catch_what_they_should() -> None:
    bad = [
        "see " + "/" + "tmp/" + "x.whl",
        "cd " + "/" + "work/" + "main",
        "as " + "SP" + "EC §1 says",
        "Built from commit " + "1a08" + "177",
        "the working tree held an un" + "commit" + "ted change",
    ]
    for line in bad:
        assert any(p.search(line) for p in FORBIDDEN.values()), line
    assert HASH.search("built at " + "1a08" + "177" + " today")
    assert all(FLOAT_LITERAL.match(m.group()) for m in HASH.finditer("let x = 1e12f64;"))
    assert not HASH.search("RowSpec, deadline 2026, 0x9E37_79B9")
    assert MEASURED_AT.match("Measured at commit `" + "29a7" + "13b`.")
    assert not MEASURED_AT.match("see commit `" + "29a7" + "13b`")


def test_licence_files_match_the_declared_licence() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"]["text"] == "MIT OR Apache-2.0"
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    assert cargo["workspace"]["package"]["license"] == "MIT OR Apache-2.0"
    mit = (ROOT / "LICENSE-MIT").read_text()
    apache = (ROOT / "LICENSE-APACHE").read_text()
    assert "Permission is hereby granted, free of charge" in mit
    assert "Apache License" in apache and "Version 2.0, January 2004" in apache
    assert "END OF TERMS AND CONDITIONS" in apache


# A path in backticks that names a file of the repository, e.g. `crates/ddmpc/src/lib.rs`.
CITED_PATH = re.compile(
    r"`((?:crates|python|benches|tests|scripts|docs)/[^`\s*]+\.(?:rs|py|md|sh))`"
)


def test_the_docs_cite_files_that_exist() -> None:
    docs = [
        ROOT / "README.md",
        ROOT / "benches" / "README.md",
        *sorted((ROOT / "docs").glob("*.md")),
    ]
    cited = 0
    missing = []
    for doc in docs:
        for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            for m in CITED_PATH.finditer(line):
                cited += 1
                if not (ROOT / m.group(1)).is_file():
                    missing.append(f"{doc.relative_to(ROOT)}:{n}: {m.group(1)}")
    assert cited > 20
    assert not missing, "\n".join(missing)
