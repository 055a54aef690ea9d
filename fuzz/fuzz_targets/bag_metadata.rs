//! A bag directory holding a fuzzed `metadata.yaml` (and no storage files): parsing and
//! validating it, and what the reader builds from it.
#![no_main]

use interaction_transformer_fuzz::{check, scratch::Scratch};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let scratch = Scratch::new();
    scratch.write("metadata.yaml", data);
    check::bag(scratch.path());
});
