//! `decode_point_cloud` on clouds whose every header field and point layout is drawn by the
//! fuzzer, so that it reaches the layout checks and the row decoder rather than stopping at
//! CDR framing.
#![no_main]

use interaction_transformer_fuzz::{arb::ArbCloud, check};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|cloud: ArbCloud| check::point_cloud(&cloud.message()));
