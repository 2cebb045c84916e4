#!/usr/bin/env bash
# Release artefacts for this machine's platform: the abi3 wheel (CPython >= 3.11) and the
# source distribution, in dist/. The wheel is then installed into a scratch venv with no Rust
# toolchain on PATH and run once. Wheels for the other platforms come from
# .github/workflows/release.yml.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
export PIP_DISABLE_PIP_VERSION_CHECK=1
VENV=target/release-venv
# shellcheck source=scripts/no_rust.sh
source scripts/no_rust.sh

"$PY" -m pip install --root-user-action=ignore --quiet "maturin>=1.9.4,<2"
rm -rf dist
"$PY" -m maturin build --release --out dist
"$PY" -m maturin sdist --out dist

rm -rf "$VENV"
"$PY" -m venv "$VENV"
assert_no_rust "$VENV"
no_rust "$VENV" python -m pip install --quiet --only-binary ddmpc_rs dist/ddmpc_rs-*-abi3-*.whl
no_rust "$VENV" ddmpc --version
no_rust "$VENV" ddmpc simulate --no-figures --json --out "$VENV/smoke"
assert_no_rust_used "$VENV"
ls -l dist
