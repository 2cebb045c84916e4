#!/usr/bin/env bash
# The C API: checks that include/ddmpc.h is what cbindgen makes of crates/ddmpc-ffi, builds
# examples/c/fixed_rate_loop.c with gcc against the host's static library and compares its
# inputs with the same loop on the core's Rust API (to 1e-12), then builds the same C file
# with arm-none-eabi-gcc (newlib, semihosting) against the thumbv7em-none-eabihf library, runs
# it in QEMU (mps2-an500) and compares its inputs with the host's (to 1e-9, like firmware.sh).
# The chip's library comes from `scripts/firmware.sh --build`, which installs the cross
# toolchain when it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
step() { printf '\n==> capi: %s (at %d s)\n' "$*" "$SECONDS"; }
OUT=target/capi
mkdir -p "$OUT"
CBINDGEN_VERSION=0.29.4

CBINDGEN=target/tools/bin/cbindgen
install_cbindgen() {
    if ! "$CBINDGEN" --version 2>/dev/null | grep -qx "cbindgen $CBINDGEN_VERSION"; then
        # a debug build: it compiles in about half the time and runs once
        cargo install cbindgen --locked --debug --version "$CBINDGEN_VERSION" --root target/tools \
            --quiet
    fi
}
# --install-tools: only install cbindgen (check.sh does it beside the other steps)
if [ "${1:-}" = "--install-tools" ]; then
    install_cbindgen
    exit 0
fi

step "include/ddmpc.h is up to date (cbindgen $CBINDGEN_VERSION)"
install_cbindgen
"$CBINDGEN" --quiet --config crates/ddmpc-ffi/cbindgen.toml --crate ddmpc-ffi \
    --output "$OUT/ddmpc.h" crates/ddmpc-ffi
if ! diff -u include/ddmpc.h "$OUT/ddmpc.h"; then
    echo "include/ddmpc.h is stale: cp $OUT/ddmpc.h include/ddmpc.h" >&2
    exit 1
fi

step "the C example on the host, against the Rust loop"
# The host's library and this crate's test binary as `cargo test --workspace` builds them
# (check.sh has built them by now): the whole workspace, so that the features are those of
# that build and nothing compiles again.
read -r lib tests < <(cargo test --workspace --no-run --quiet --message-format=json | python3 -c '
import json, sys
lib = tests = ""
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "ddmpc_ffi":
        if m["profile"]["test"]:
            tests = m["executable"]
        else:
            lib = next(f for f in m["filenames"] if f.endswith(".a"))
print(lib, tests)
')
[ -f "$lib" ] && [ -x "$tests" ] || { echo "no ddmpc-ffi library or tests in the test build" >&2; exit 1; }
gcc -std=c11 -Wall -Wextra -Werror -O2 -Iinclude examples/c/fixed_rate_loop.c \
    "$lib" -lm -lpthread -ldl -o "$OUT/fixed_rate_loop"
"$OUT/fixed_rate_loop" > "$OUT/host.log"
grep -v '^u ' "$OUT/host.log"
DDMPC_CAPI_LOG="$PWD/$OUT/host.log" "$tests" --ignored --nocapture c_example_log_matches_rust \
    2>&1 | grep -E 'steps compared|test result|panicked|FAILED'

step "the C example on a Cortex-M7 (thumbv7em-none-eabihf, QEMU mps2-an500)"
# the library as firmware.sh builds it (firmware/capi in the firmware's workspace, its
# toolchain, profile and flags): nothing to do when that has run
bash scripts/firmware.sh --build > "$OUT/chip.log" 2>&1 || { cat "$OUT/chip.log"; exit 1; }
ARMFLAGS=(-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard -O2)
arm-none-eabi-gcc "${ARMFLAGS[@]}" -std=c11 -Wall -Wextra -Werror -Iinclude \
    --specs=rdimon.specs -T examples/c/thumb/mps2_an500.ld -Wl,--gc-sections,--no-warn-execstack \
    examples/c/fixed_rate_loop.c examples/c/thumb/startup.c \
    target/firmware/target/thumbv7em-none-eabihf/release/libddmpc_c.a -lm -o "$OUT/fixed_rate_loop.elf"
arm-none-eabi-objdump -d "$OUT/fixed_rate_loop.elf" > "$OUT/fixed_rate_loop.dis"
soft=$(grep -c 'bl.*__aeabi_d\(mul\|add\)' "$OUT/fixed_rate_loop.dis" || true)
hard=$(grep -c 'vmul\.f64' "$OUT/fixed_rate_loop.dis" || true)
echo "double-precision FPU: $hard vmul.f64, $soft calls of the soft-float routines"
[ "$soft" = 0 ] && [ "$hard" -gt 0 ] || { echo "f64 arithmetic does not use the FPU" >&2; exit 1; }
status=0
timeout 300 qemu-system-arm -cpu cortex-m7 -machine mps2-an500 -nographic \
    -semihosting-config enable=on,target=native -kernel "$OUT/fixed_rate_loop.elf" \
    > "$OUT/qemu.log" || status=$?
grep -v '^u ' "$OUT/qemu.log"
[ "$status" = 0 ] || { echo "the C example exited with $status in QEMU" >&2; exit 1; }
python3 - "$OUT/host.log" "$OUT/qemu.log" <<'PY'
import sys
def inputs(path):
    return [tuple(map(float, l.split()[2:4])) for l in open(path) if l.startswith("u ")]
host, chip = inputs(sys.argv[1]), inputs(sys.argv[2])
if len(host) != len(chip) or not host:
    sys.exit(f"steps: host {len(host)}, QEMU {len(chip)}")
worst = max(abs(a - b) for h, c in zip(host, chip) for a, b in zip(h, c))
print(f"QEMU against the host: {len(chip)} steps, largest difference {worst:.3g}")
sys.exit(0 if worst <= 1e-9 else "the chip's inputs differ from the host's by more than 1e-9")
PY
step "done"
