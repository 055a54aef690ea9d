//! The MCAP reader over a fuzzed `.mcap` file (summary, chunks, records), each message it
//! yields decoded by its recorded type.
#![no_main]

use interaction_transformer_fuzz::{check, scratch::Scratch};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let scratch = Scratch::new();
    check::bag(&scratch.write("fuzz.mcap", data));
});
