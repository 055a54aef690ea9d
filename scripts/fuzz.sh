#!/usr/bin/env bash
# Coverage-guided fuzzing of the input decoders (docs/fuzzing.md): builds the fuzz package,
# rewrites the seed corpora, then runs each target for SECONDS_PER_TARGET and prints what it
# did. Corpora (fuzz/corpus/<target>/) grow from run to run; crashing, stalling and
# memory-hungry inputs land in fuzz/artifacts/<target>/; fuzz/runs.tsv logs every run.
#
# Usage: scripts/fuzz.sh SECONDS_PER_TARGET [TARGET...]   (default: every target)
# Environment: FUZZ_TIMEOUT_S (per input, default 10), FUZZ_RSS_LIMIT_MB (default 2048),
# FUZZ_MALLOC_LIMIT_MB (default 1024), FUZZ_NICE (default 10), CARGO_BUILD_JOBS.
set -euo pipefail
cd "$(dirname "$0")/.."

all_targets=(cdr_messages point_cloud camera tf_buffer map_raster lanelet2_map mcap_bag sqlite_bag
    bag_metadata ros_params model_weights)
seconds=${1:?usage: scripts/fuzz.sh SECONDS_PER_TARGET [TARGET...]}
shift
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=("${all_targets[@]}")

timeout_s=${FUZZ_TIMEOUT_S:-10}
rss_limit_mb=${FUZZ_RSS_LIMIT_MB:-2048}
malloc_limit_mb=${FUZZ_MALLOC_LIMIT_MB:-1024}
nice=(nice -n "${FUZZ_NICE:-10}")
# The map rasterizer and the model run on rayon: one thread keeps a fuzzer on one core.
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}

# libFuzzer's coverage instrumentation as cargo-fuzz applies it with `--sanitizer none`:
# stable rustc, no sanitizer runtime. An explicit --target keeps these flags off build scripts
# and proc macros.
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
host=$(rustc -vV | sed -n 's/^host: //p')
"${nice[@]}" cargo build --release --manifest-path fuzz/Cargo.toml --target "$host" \
    --target-dir fuzz/target --bins
bin=fuzz/target/$host/release

"$bin/seeds" .

mkdir -p fuzz/logs
[[ -f fuzz/runs.tsv ]] || printf 'date\ttarget\tseconds\texecutions\n' > fuzz/runs.tsv
rows=()
for target in "${targets[@]}"; do
    artifacts=fuzz/artifacts/$target
    mkdir -p "$artifacts" "fuzz/corpus/$target"
    log=fuzz/logs/$target.log
    echo "== $target: ${seconds}s" >&2
    start=$(date +%s)
    # libFuzzer stops at the first crash, stall (timeout) or OOM and saves it in $artifacts.
    "${nice[@]}" "$bin/$target" -max_total_time="$seconds" -timeout="$timeout_s" \
        -rss_limit_mb="$rss_limit_mb" -malloc_limit_mb="$malloc_limit_mb" \
        -print_final_stats=1 -artifact_prefix="$artifacts/" "fuzz/corpus/$target" \
        > "$log" 2>&1 || echo "   $target stopped with a finding; see $log" >&2
    wall=$(($(date +%s) - start))
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    execs=${execs:-0}
    printf '%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$target" "$wall" "$execs" >> fuzz/runs.tsv
    total=$(awk -F'\t' -v t="$target" '$2 == t { s += $4 } END { print s + 0 }' fuzz/runs.tsv)
    count() { find "$artifacts" -maxdepth 1 -name "$1-*" | wc -l; }
    corpus=$(find "fuzz/corpus/$target" -maxdepth 1 -type f | wc -l)
    rows+=("$(printf '%-14s %12s %14s %6s %7s %7s %8s %5s' "$target" "$execs" "$total" \
        "$wall" "$corpus" "$(count crash)" "$(count timeout)" "$(count oom)")")
done

printf '%-14s %12s %14s %6s %7s %7s %8s %5s\n' target executions "all runs" wall_s corpus \
    crashes timeouts ooms
printf '%s\n' "${rows[@]}"
