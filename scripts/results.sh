#!/usr/bin/env bash
# Regenerates the numbers in docs/results.md from the committed weights (release build).
#   scripts/results.sh            the committed model on the test and test-interact splits,
#                                 and the small split the reproduction test checks;
#   scripts/results.sh --ablate   also trains every variant of Tables III and IV on the frozen
#                                 detector and scores them (`itx ablate`), which rewrites the
#                                 generated tables in docs/results.md.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
itx=target/release/itx
mkdir -p docs/eval
$itx eval --split test --scenes 10 --frames-per-scene 10 \
    --json docs/eval/test.json --markdown docs/eval/test.md
# test-interact keeps only the frames around blocking events: more scenes for enough of them.
$itx eval --split test-interact --scenes 120 --frames-per-scene 10 \
    --json docs/eval/test_interact.json --markdown docs/eval/test_interact.md
$itx eval --split test --scenes 2 --frames-per-scene 4 --json docs/eval_test_small.json
if [ "${1:-}" = "--ablate" ]; then
    # Four times the default steps on about the base model's training scenes: about 65 min on
    # two cores (measured on the committed detector: 18 caching, 42 training, 7 scoring); an
    # interrupted run resumes from the variants' checkpoints. The collision weight was chosen
    # on val-interact for the sixth stage's detector, the learning rate is the earlier stages'
    # peak (docs/results.md).
    $itx ablate --steps 12000 --train-scenes 1000 --collision-weight 256 \
        --learning-rate 0.001 --out ablation \
        --results docs/results.md
fi
