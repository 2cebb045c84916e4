#!/usr/bin/env bash
# Runs the command behind every measured table of benches/README.md and docs/, in the order of
# their sections, and keeps each command's output in target/reproduce/NAME.log. It takes hours
# (the long horizons of section 10 alone take most of one) and is not run by the tests. Needs
# cargo, Python >= 3.11 with pip, and valgrind for the cache counts; it installs the package
# with its bench, mujoco and dask extras into the Python on PATH. Timed commands are pinned to core 1.
# Run from anywhere: bash benches/reproduce.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=target/reproduce
mkdir -p "$OUT"
PIN=(taskset -c 1)
command -v taskset >/dev/null || PIN=()

run() {
    local name="$1"
    shift
    printf '==> %s: %s\n' "$name" "$*"
    "$@" >>"$OUT/$name.log" 2>&1
}
rm -f "$OUT"/*.log

python -m pip install --quiet '.[bench,mujoco,dask]'
cargo build --release -p ddmpc --examples

# 1. Allocations per step
run alloc cargo test -p ddmpc --test alloc -- --nocapture
# 2. The step, by Criterion (also the README's speed table)
run criterion_step "${PIN[@]}" cargo bench -p ddmpc-bench --bench step -- "^(first_try|constrained_step)" \
    --warm-up-time 1 --measurement-time 3
run criterion_prepared "${PIN[@]}" cargo bench -p ddmpc-bench --bench step -- \
    "^(cold_step/|prepared_step/|constrained_step(_between)?/active_set/(5|20)$)" \
    --warm-up-time 1 --measurement-time 3
# 3. The active-set solver alone
run active_set cargo bench -p ddmpc-bench --bench active_set -- --warm-up-time 2 --measurement-time 5
# 4. Construction and set_trajectory; 5. the estimator
run construction cargo bench -p ddmpc-bench --bench step -- "^(construction|set_trajectory)/"
run estimator cargo bench -p ddmpc-bench --bench step -- step_estimator
# 6. Sweeps
run sweeps python benches/sweep_scaling.py --runs 1000 --repeats 3
# 7. Tail latency
for n in 5 20; do
    for b in "" --between; do
        # shellcheck disable=SC2086
        run tail_latency "${PIN[@]}" target/release/examples/tail_latency --solver active_set \
            --horizon "$n" $b --passes 5
    done
done
# 8. Against numpy + DAQP
run compare "${PIN[@]}" python benches/compare.py --scenario constrained --horizons 5 20 \
    --passes 30 --blocks 6 --split --peers daqp
# 9. time_limit on the active set
for f in 0.5 1.0; do
    run time_limit "${PIN[@]}" target/release/examples/time_limit --fraction "$f" --duration 63
done
# 10. Where auto switches
run first_try_long cargo bench -p ddmpc-bench --bench step -- "^first_try.*/(40|50|60|70)$" \
    --warm-up-time 1 --measurement-time 3
for n in 200 300 400 500; do
    for s in active_set clarabel; do
        run long_horizons "${PIN[@]}" target/release/examples/tail_latency --solver "$s" \
            --horizon "$n" --duration 7
    done
done
for s in active_set clarabel; do
    run long_horizons "${PIN[@]}" target/release/examples/tail_latency --solver "$s" \
        --horizon 400 --duration 3 --between
done
run clarabel_forms cargo bench -p ddmpc-bench --bench step -- "^step_qp_(condensed|sparse)/"
# 11. Identification (the tables of docs/real-robot.md)
run identification python benches/identification.py
run identification python benches/identification.py --fit all
run identification python benches/identification.py --no-currents --fit K,kv,kw
run identification python benches/identification.py --com-coupling --fit R,Rz,K,J,JT,kv,kw,lT
# 12. The step in a real loop, and where the cold step's time goes
run real_loop python benches/real_loop.py
run tinympc python benches/tinympc_lti.py --time-anyway
if command -v valgrind >/dev/null; then
    for n in 5 20; do
        for c in 0 4; do
            for reps in 1 5; do
                run cache valgrind --tool=callgrind --cache-sim=yes --D1=32768,8,64 \
                    --I1=32768,8,64 --LL=524288,8,64 --toggle-collect='*__pymethod_step_into__*' \
                    --callgrind-out-file="$OUT/cg.$n.$c.$reps" \
                    python benches/replay_step.py "$n" "$reps" --into --expm --max-current "$c"
            done
        done
    done
fi
run hostile_inputs python benches/hostile_inputs.py

# The measured tables of docs/
run figures python docs/make_figures.py
run paper_s_curve cargo run --release --example paper_s_curve -- --model exact --horizon 20
run robustness cargo run --release --example robustness
run offset_free cargo run --release --example offset_free
run com_coupling cargo run --release --example com_coupling
for part in contacts open-loop closed-loop perturbations; do
    run physics_engine python docs/physics_engine.py "$part"
done
run physics_engine python docs/physics_engine.py closed-loop --timestep 2.5e-4
run firmware bash scripts/firmware.sh
run capi bash scripts/capi.sh
echo "==> done: $OUT"
