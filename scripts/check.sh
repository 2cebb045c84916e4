#!/usr/bin/env bash
# Every test and lint of the project, from a fresh machine that has cargo and Python >= 3.11:
# builds the release wheel, installs it with the test needs into a fresh venv that has no
# Rust toolchain on PATH (so the wheel is what users get: nothing compiles at install), then
# runs the Rust checks and the Python checks against that install.
# Any failure stops the script with a non-zero exit.
set -euo pipefail
cd "$(dirname "$0")/.."
# --soak: the long runs at full length (10⁸ steps of the endless circle, 10⁷ of the closed
# loop, 20 identification trials) instead of the sizes that keep this near 10 minutes.
SOAK=0
for arg in "$@"; do
    case "$arg" in
        --soak) SOAK=1 ;;
        *) echo "check.sh: unknown option $arg (see the comment at the top)" >&2; exit 2 ;;
    esac
done
if [ "$SOAK" = 1 ]; then
    export DDMPC_ENDLESS_STEPS=100000000 DDMPC_LONG_RUN_STEPS=10000000 DDMPC_IDENTIFY_TRIALS=20
fi
# A fresh clone builds everything once: incremental caches, the release profile's line tables
# (for profilers) and the dev profile's (for backtraces) only cost time there.
if [ -n "${CI:-}" ]; then
    export CARGO_INCREMENTAL=0 CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_DEV_DEBUG=0
fi
PY="${PYTHON:-python3}"
export PIP_DISABLE_PIP_VERSION_CHECK=1
WHEELS=target/check-wheels
VENV=target/check-venv

# Each step says how long the script has run, so a slow step shows.
step() { printf '\n==> %s (at %d s)\n' "$*" "$SECONDS"; }
# shellcheck source=scripts/no_rust.sh
source scripts/no_rust.sh
in_venv() { no_rust "$VENV" "$@"; }

# Steps that wait mostly on downloads or on one core run beside the others and are awaited
# where their result is needed; each one's output is printed then.
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
mkdir -p target
background() {
    local name="$1"
    shift
    "$@" > "target/check-$name.log" 2>&1 &
    eval "PID_${name}=\$!"
}
await() {
    local name="$1" pid
    eval "pid=\$PID_${name}"
    step "$name (run in the background)"
    if ! wait "$pid"; then
        cat "target/check-$name.log"
        echo "check.sh: $name failed" >&2
        exit 1
    fi
    cat "target/check-$name.log"
}

install_venv() {
    set -e
    rm -rf "$VENV"
    "$PY" -m venv "$VENV"
    # cargo and rustc that refuse to run come first on PATH: the install and the Python
    # checks cannot compile anything, even with a Rust in /usr/bin.
    assert_no_rust "$VENV"
    in_venv python -m pip install --quiet --only-binary ddmpc_rs "$wheel[test]"
    in_venv python -c 'import ddmpc_rs, sys; sys.exit("not the wheel" if "check-venv" not in ddmpc_rs.__file__ else 0)'
    echo "installed $(basename "$wheel") into $VENV"
}
python_lints() {
    set -e
    step "ruff check";     in_venv python -m ruff check python tests benches docs
    step "ruff format";    in_venv python -m ruff format --check python tests benches docs
    step "mypy";           in_venv python -m mypy
    step "stubtest";       in_venv python -m mypy.stubtest ddmpc_rs._core
    # The Python API reference from the docstrings (pdoc), failing on any warning.
    step "API reference (scripts/api_docs.sh)"; in_venv bash scripts/api_docs.sh
}
# cbindgen for the C API's header check (a compile of its own)
background cbindgen bash scripts/capi.sh --install-tools
# the Cortex-M7 toolchain, where it is missing (Debian's packages), the chip's build and the
# core's lints without std (target dirs of their own; the link-time optimisation fills a core
# the host's steps leave idle)
background chip bash scripts/firmware.sh --build

step "build the wheel (maturin build --release)"
"$PY" -m pip install --root-user-action=ignore --quiet "maturin>=1.9.4,<2"
rm -rf "$WHEELS"
"$PY" -m maturin build --release --out "$WHEELS"
wheel=$(ls "$WHEELS"/ddmpc_rs-*-cp311-abi3-*.whl)

background venv install_venv

step "cargo fmt";      cargo fmt --all --check
step "cargo clippy";   cargo clippy --workspace --all-targets -- -D warnings
step "cargo doc";      RUSTDOCFLAGS="-D warnings" cargo doc -p ddmpc --no-deps
step "cargo test (build)"; cargo test --workspace --no-run
# The Python lints and the API reference beside the Rust tests, which leave a core idle
await venv
background python_lints python_lints
step "cargo test";     cargo test --workspace
# In release, in one build: the million-step memory and drift test at its full length, the
# offset-free circles (eight 60 s closed loops, ignored in debug) and the 10⁴ random MPC QPs
# of the active set against Clarabel (the two long ones each on two threads).
# With `-p ddmpc-py` the features are the wheel's, so the core and its dependencies are the
# wheel's build: only the test files compile.
step "cargo test --release: long_run, offset_free, active_set_mpc"
cargo test --release -p ddmpc -p ddmpc-py --test long_run --test offset_free --test active_set_mpc
# Beside pytest, once the chip's build and cbindgen are in (light work, mostly QEMU and
# gcc): the core without std on a Cortex-M7 in QEMU against the host, and the C API (the
# header against cbindgen, the C example on the host against Rust and in QEMU).
await chip
await cbindgen
background firmware bash scripts/firmware.sh
background capi bash scripts/capi.sh
await python_lints
# pytest exits 5 when it collects nothing, which fails this script too.
step "pytest (against the installed wheel, two workers)"; in_venv python -m pytest -n 2
await firmware
await capi
assert_no_rust_used "$VENV"
step "done"
