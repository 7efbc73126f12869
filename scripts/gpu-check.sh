#!/usr/bin/env bash
# GPU check on a machine with a real GPU: shader validation, GPU parity
# (both kernel layouts) and painter tests, then the benchmark (CPU vs GPU f64
# vs GPU f32, each in the thread and the workgroup layout) at 65,536
# trajectories of the paper's N = 3 slice and at N = 100 on a bounded
# protocol, with a short summary. Whole run bounded to 8 minutes.
#
# Assumptions (the target machine has no network):
# - A Vulkan driver for the GPU is installed (libvulkan1 + the vendor ICD,
#   e.g. NVIDIA's); wgpu picks it through WGPU_BACKEND=vulkan (the default
#   set below) and, if set, WGPU_ADAPTER_NAME (e.g. "nvidia").
# - Either cargo works offline (a populated ~/.cargo registry or vendored
#   sources): the script then builds the test binaries and the benchmark in
#   release mode (`cargo test --release --offline --no-run` and `cargo bench
#   --offline --no-run --bench gpu_large`, at most 4 minutes),
# - or they were built elsewhere (same OS/glibc) with `cargo test --release
#   --no-run` and `cargo bench --no-run --bench gpu_large` and carried in
#   target/release/deps/ (gpu_parity-*, gpu_wide-*, gpu_paint-*,
#   gpu_bench-*, shader_validation-*, gpu_large-*); the newest of each is run.
# - BASINS_REQUIRE_GPU=1 is exported, so a missing adapter fails the tests
#   instead of skipping them.
# Knobs: GPU_CHECK_SIDE (grid side of the benchmark, default 256 = 65,536
# trajectories), GPU_CHECK_CPU (trajectories the CPU engine times, default
# 512), GPU_CHECK_PRESET (preview | fast | reference | bounded, default preview),
# GPU_CHECK_WIDE_N (disks of the large-N benchmark, default 100; 0 skips it),
# GPU_CHECK_WIDE_SIDE (its grid side, default 64 = 4,096 starts).
set -uo pipefail
cd "$(dirname "$0")/.."

export BASINS_REQUIRE_GPU=1
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
TARGET="${CARGO_TARGET_DIR:-target}"
DEADLINE=$((SECONDS + 470))
LOG_DIR="${GPU_CHECK_LOGS:-$TARGET/gpu-check}"
mkdir -p "$LOG_DIR"
TESTS="shader_validation gpu_parity gpu_wide gpu_paint gpu_bench"
status=0

left() { echo $((DEADLINE - SECONDS)); }

newest_bin() {
    # Newest executable test binary of that name (skip .d files).
    find "$TARGET/release/deps" -maxdepth 1 -type f -name "$1-*" -perm -u+x 2>/dev/null |
        xargs -r ls -t 2>/dev/null | head -n 1
}

echo "== gpu-check: $(date -u +%FT%TZ), WGPU_BACKEND=$WGPU_BACKEND WGPU_ADAPTER_NAME=${WGPU_ADAPTER_NAME:-}"
if command -v nvidia-smi >/dev/null 2>&1; then
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || true
fi

if command -v cargo >/dev/null 2>&1; then
    args=()
    for t in $TESTS; do args+=(--test "$t"); done
    echo "== building release test binaries (offline, at most 240 s)"
    if timeout 240 cargo test --release --offline --no-run "${args[@]}" >"$LOG_DIR/build.log" 2>&1 &&
        timeout 120 cargo bench --offline --no-run --bench gpu_large >>"$LOG_DIR/build.log" 2>&1; then
        echo "   built"
    else
        echo "   cargo build failed or timed out (see $LOG_DIR/build.log); using carried binaries"
    fi
else
    echo "== no cargo here; using carried binaries in target/release/deps"
fi

run_test() {
    local name=$1
    shift
    local bin
    bin=$(newest_bin "$name")
    if [ -z "$bin" ]; then
        echo "!! $name: no test binary in target/release/deps"
        status=1
        return
    fi
    local budget
    budget=$(left)
    if [ "$budget" -le 10 ]; then
        echo "!! $name: out of time"
        status=1
        return
    fi
    echo "== $name ($bin, at most ${budget} s)"
    if timeout "$budget" "$bin" "$@" >"$LOG_DIR/$name.log" 2>&1; then
        :
    else
        echo "!! $name failed (exit $?), see $LOG_DIR/$name.log"
        status=1
    fi
    # The measured numbers each suite prints, then its verdict.
    grep -E "GPU test device|max \|dx\||md_steps cpu|f32 vs f64|cancelled after|test result|panicked|FAILED" \
        "$LOG_DIR/$name.log" | sort -u | sed 's/^/   /'
}

run_test shader_validation
run_test gpu_parity --test-threads 1 --nocapture
run_test gpu_wide --test-threads 1 --nocapture
run_test gpu_paint --nocapture

# bench NAME BUDGET_SHARE: the large benchmark (benches/gpu_large.rs) with the BASINS_BENCH_*
# variables set by the caller, at most that share (percent) of the time left.
bench() {
    local name=$1 share=$2 bin budget
    bin=$(newest_bin gpu_large)
    budget=$(($(left) * share / 100))
    if [ -z "$bin" ]; then
        echo "!! gpu_large: no benchmark binary"
        status=1
        return
    elif [ "$budget" -le 10 ]; then
        echo "!! benchmark $name: out of time"
        status=1
        return
    fi
    echo "== benchmark $name: $((BASINS_BENCH_SIDE * BASINS_BENCH_SIDE)) trajectories, preset $BASINS_BENCH_PRESET, CPU on $BASINS_BENCH_CPU, at most ${budget} s"
    if ! timeout "$budget" "$bin" >"$LOG_DIR/bench-$name.log" 2>&1; then
        echo "!! benchmark $name failed or timed out, see $LOG_DIR/bench-$name.log"
        status=1
    fi
    # The table: from the "system:" line to the end of the report.
    sed -n '/^system:/,$p' "$LOG_DIR/bench-$name.log" | sed 's/^/   /'
}

export BASINS_BENCH_SIDE="${GPU_CHECK_SIDE:-256}"
export BASINS_BENCH_CPU="${GPU_CHECK_CPU:-512}"
export BASINS_BENCH_PRESET="${GPU_CHECK_PRESET:-preview}"
export BASINS_BENCH_JSON="$LOG_DIR/bench.json"
WIDE_N="${GPU_CHECK_WIDE_N:-100}"
# The N = 3 slice gets half the time left when a large-N run follows.
bench n3 "$([ "$WIDE_N" -gt 0 ] && echo 50 || echo 100)"
if [ "$WIDE_N" -gt 0 ]; then
    # Large N from uniform starts on the bounded protocol of tests/gpu_wide.rs
    # (dphi 5e-2, relaxation cap 1,500: most runs end relax-failed after a
    # few thousand MD steps; the rates are what counts).
    export BASINS_BENCH_N="$WIDE_N" BASINS_BENCH_PRESET=bounded
    export BASINS_BENCH_SIDE="${GPU_CHECK_WIDE_SIDE:-64}" BASINS_BENCH_CPU=8
    export BASINS_BENCH_JSON="$LOG_DIR/bench-n$WIDE_N.json"
    bench "n$WIDE_N" 100
fi

echo "== gpu-check done in ${SECONDS} s: $([ $status -eq 0 ] && echo PASS || echo FAIL) (logs in $LOG_DIR)"
exit $status
