#!/usr/bin/env bash
# The GPU build, kept out of the default CI build because it compiles for ~20 minutes:
#   scripts/check_wgpu.sh         checks that everything compiles with `--features wgpu`;
#   scripts/check_wgpu.sh --run   also runs the model and training tests on the GPU wgpu picks
#                                 (they take their device from `inference::default_device`).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo check --features wgpu --all-targets
if [ "${1:-}" = "--run" ]; then
    cargo test --release --features wgpu \
        --test model_detector --test model_detector_training --test model_prediction \
        --test model_prediction_loss --test model_prediction_training --test train_network
    cargo run --release --features wgpu -- bench --config compact
    cargo run --release --features wgpu -- bench --config paper --frames 5
fi
