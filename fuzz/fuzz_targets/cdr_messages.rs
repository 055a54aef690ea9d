//! CDR decoding of every input message type, each decoded message passed on to its
//! consumer. The first byte picks the type ([`check::INPUT_TYPES`]); the rest is the message
//! with its encapsulation header, as DDS and rosbag2 carry it.
#![no_main]

use interaction_transformer_fuzz::check;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&selector, cdr)) = data.split_first() else {
        return;
    };
    let type_name = check::INPUT_TYPES[usize::from(selector) % check::INPUT_TYPES.len()];
    check::cdr_message(type_name, cdr);
});
