#!/usr/bin/env bash
# Every test and lint of the project, from a fresh machine that has cargo and Python >= 3.11:
# installs the package with its test needs, then runs the Rust and Python checks.
# Any failure stops the script with a non-zero exit.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
export PIP_DISABLE_PIP_VERSION_CHECK=1

step() { printf '\n==> %s\n' "$*"; }

step "install the package and its test needs"
"$PY" -m pip install --root-user-action=ignore ".[test]"

step "cargo fmt";      cargo fmt --all --check
step "cargo clippy";   cargo clippy --workspace --all-targets -- -D warnings
step "cargo test";     cargo test --workspace
# The million-step memory and drift test runs its full length in release only.
step "cargo test --release long_run"
cargo test --release -p ddmpc --test long_run
step "ruff check";     "$PY" -m ruff check python tests benches docs
step "ruff format";    "$PY" -m ruff format --check python tests benches docs
step "mypy";           "$PY" -m mypy
step "stubtest";       "$PY" -m mypy.stubtest ddmpc_rs._core
# pytest exits 5 when it collects nothing, which fails this script too.
step "pytest";         "$PY" -m pytest
