#!/usr/bin/env bash
# Regenerates the numbers in docs/results.md from the committed weights (release build).
#   scripts/results.sh            the committed model on the test and test-interact splits,
#                                 and the small split the reproduction test checks;
#   scripts/results.sh --ablate   also trains every variant of Tables III and IV on the frozen
#                                 detector (`itx ablate`) and evaluates each on test-interact.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
itx=target/release/itx
mkdir -p docs/eval
$itx eval --split test --scenes 10 --frames-per-scene 10 \
    --json docs/eval/test.json --markdown docs/eval/test.md
$itx eval --split test-interact --scenes 10 --frames-per-scene 10 \
    --json docs/eval/test_interact.json --markdown docs/eval/test_interact.md
$itx eval --split test --scenes 2 --frames-per-scene 4 --json docs/eval_test_small.json
if [ "${1:-}" = "--ablate" ]; then
    $itx ablate --out ablation
    for variant in ablation/*/; do
        name=$(basename "$variant")
        $itx eval --weights "$variant" --split test-interact --scenes 10 --frames-per-scene 10 \
            --json "docs/eval/ablation_$name.json" --markdown "docs/eval/ablation_$name.md"
    done
fi
