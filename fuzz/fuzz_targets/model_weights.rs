//! Loading trained weights from a folder holding a fuzzed `config.json` and `model.bpk`: the
//! input is the config, then (after a NUL) the weights file. The committed config seeds it,
//! with the start of the committed weights.
#![no_main]

use interaction_transformer::inference::{self, TrainedModel, CONFIG_FILE, WEIGHTS_FILE};
use interaction_transformer_fuzz::{scratch::Scratch, split};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (config, weights) = split::first_and_rest(data);
    let scratch = Scratch::new();
    scratch.write(CONFIG_FILE, config);
    scratch.write(WEIGHTS_FILE, weights);
    let _ = TrainedModel::load(scratch.path(), &inference::default_device());
});
