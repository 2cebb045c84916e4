#!/usr/bin/env bash
# The core without std on a Cortex-M7: installs the cross toolchain when it is missing (Debian's
# packages: a Rust with its library source, the ARM linker, QEMU), lints `ddmpc` for the
# host without its `std` feature and checks it links no std crate, builds `firmware/` for
# thumbv7em-none-eabihf, runs it in QEMU (mps2-an500) and compares its inputs with the host's
# (`crates/ddmpc/tests/firmware_parity.rs`). Prints the costs on the chip; fails when a run
# fails, a step allocates, the inputs differ by more than 1e-9, or the FPU is not used.
set -euo pipefail
cd "$(dirname "$0")/.."
step() { printf '\n==> firmware: %s (at %d s)\n' "$*" "$SECONDS"; }
OUT=target/firmware
mkdir -p "$OUT"

# The ordinary route: rustup with the target and rust-src. Else Debian's Rust builds core
# and alloc from its library source.
rustup_route() { rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; }
install_toolchain() {
    local need=()
    rustup_route || { [ -x /usr/bin/rustc ] && [ -d /usr/lib/rustlib/src/rust/library ]; } \
        || need+=(rustc-web cargo-web rust-web-src)
    command -v arm-none-eabi-ld >/dev/null || need+=(binutils-arm-none-eabi)
    # the C API's example links newlib's semihosting runtime (rdimon)
    { command -v arm-none-eabi-gcc >/dev/null \
        && [ -f "$(arm-none-eabi-gcc -print-file-name=rdimon.specs)" ]; } \
        || need+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
    command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
    [ "${#need[@]}" = 0 ] && return 0
    step "install the cross toolchain (Debian packages: ${need[*]})"
    SUDO=$([ "$(id -u)" = 0 ] || echo sudo)
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
        "${need[@]}" >/dev/null
}
toolchain() {
    install_toolchain
    if rustup_route; then
        CARGO=(cargo)
        BUILD_STD=()
    else
        CARGO=(env RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo)
        BUILD_STD=(-Z build-std=core,alloc)
    fi
    for tool in arm-none-eabi-ld arm-none-eabi-size arm-none-eabi-objdump qemu-system-arm; do
        command -v "$tool" >/dev/null || { echo "missing $tool" >&2; exit 1; }
    done
}
# The firmware and the C API's library for the chip (scripts/capi.sh links it) in one build,
# in a target dir of its own.
build_chip() {
    step "build firmware/ for thumbv7em-none-eabihf"
    (cd firmware && CARGO_TARGET_DIR="$PWD/../$OUT/target" "${CARGO[@]}" build --release \
        --workspace "${BUILD_STD[@]}")
}
# The core without std for the host: its lints, and no crate that needs std. A target dir of
# its own (nothing else builds this configuration), so it waits for no other build.
nostd_check() {
    step "the core without std on the host (clippy, warnings are errors)"
    CARGO_TARGET_DIR="$PWD/$OUT/host-nostd" cargo clippy -p ddmpc --no-default-features \
        -- -D warnings
    if cargo tree -p ddmpc --no-default-features -e normal --prefix none \
        | grep -E '^(clarabel|std) '; then
        echo "the core without std pulls in a crate that needs std" >&2
        exit 1
    fi
}
# --build: only install the toolchain, build for the chip and check the core without std
# (check.sh does it beside the host's checks; the full run then finds it done)
if [ "${1:-}" = "--build" ]; then
    toolchain
    build_chip
    nostd_check
    exit 0
fi

toolchain
build_chip
ELF="$OUT/target/thumbv7em-none-eabihf/release/ddmpc-firmware"
arm-none-eabi-objdump -d "$ELF" > "$OUT/firmware.dis"
soft=$(grep -c '__aeabi_dmul\|__aeabi_dadd' "$OUT/firmware.dis" || true)
hard=$(grep -c 'vmul\.f64' "$OUT/firmware.dis" || true)
echo "double-precision FPU: $hard vmul.f64, $soft calls of the soft-float routines"
[ "$soft" = 0 ] && [ "$hard" -gt 0 ] || { echo "f64 arithmetic does not use the FPU" >&2; exit 1; }

nostd_check

step "run it in QEMU (mps2-an500, -icount shift=0)"
status=0
timeout 600 qemu-system-arm -cpu cortex-m7 -machine mps2-an500 -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$ELF" \
    > "$OUT/qemu.log" || status=$?
grep -v '^u ' "$OUT/qemu.log"
[ "$status" = 0 ] || { echo "the firmware exited with $status" >&2; exit 1; }

step "the host's loops against the chip's"
# -p ddmpc-py: the wheel's features, as check.sh's release tests have them (nothing recompiles)
DDMPC_FIRMWARE_LOG="$PWD/$OUT/qemu.log" cargo test --release -p ddmpc -p ddmpc-py \
    --test firmware_parity \
    -- --ignored --nocapture 2>&1 | grep -E 'steps compared|test result|panicked|FAILED'

step "costs on the chip"
# SysTick under -icount shift=0 runs at a fixed number of instructions per tick, measured by
# the firmware on a loop of 10⁶ instructions
python3 - "$OUT/qemu.log" "$ELF" <<'PY'
import re, subprocess, sys
log = open(sys.argv[1]).read()
per_tick = 1e6 / int(re.search(r"^calibration 1000000 (\d+)", log, re.M).group(1))
heap_array = int(re.search(r"^heap_bytes (\d+)", log, re.M).group(1))
stack = int(re.search(r"^stack_peak (\d+)", log, re.M).group(1))
sizes = {}
for line in subprocess.run(["arm-none-eabi-size", "-A", sys.argv[2]], capture_output=True,
                           text=True, check=True).stdout.splitlines():
    f = line.split()
    if len(f) >= 2 and f[0].startswith("."):
        sizes[f[0]] = int(f[1])
flash = sizes.get(".vector_table", 0) + sizes[".text"] + sizes[".rodata"] + sizes.get(".data", 0)
statics = sizes.get(".data", 0) + sizes[".bss"] - heap_array
print(f"flash (.vector_table + .text + .rodata + .data): {flash / 1024:.1f} KiB")
print(f"statics without the heap array: {statics} B; stack high-water: {stack / 1024:.1f} KiB")
print("| run | instructions per step, median | worst | heap at peak [KiB] | allocations in steps |")
print("|---|---|---|---|---|")
for m in re.finditer(r"^run (\S+) steps \d+ fallbacks \d+ ticks_median (\d+) ticks_worst (\d+) "
                     r"step_allocations (\d+) construction_allocations \d+ heap_live \d+ "
                     r"heap_peak (\d+)", log, re.M):
    name, med, worst, allocs, peak = m.groups()
    print(f"| {name} | {int(med) * per_tick:,.0f} | {int(worst) * per_tick:,.0f} | "
          f"{int(peak) / 1024:.0f} | {allocs} |")
PY
step "done"
