//! One TF buffer, with a bounded configuration drawn by the fuzzer, driven by a sequence of
//! `/tf` and `/tf_static` inserts and lookups between frames of a small tree.
#![no_main]

use std::time::Duration;

use arbitrary::Arbitrary;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::tf::{TfBuffer, TfConfig};
use interaction_transformer_fuzz::arb::{ArbTransform, Name, FRAMES};
use libfuzzer_sys::fuzz_target;

#[derive(Debug, Arbitrary)]
enum Op {
    Insert {
        is_static: bool,
        transforms: Vec<ArbTransform>,
    },
    Lookup {
        target: Name,
        source: Name,
        stamp_ns: i64,
    },
    LookupBetween {
        target: Name,
        target_ns: i64,
        source: Name,
        source_ns: i64,
        fixed: Name,
    },
    LatestCommonTime {
        target: Name,
        source: Name,
    },
    Clear,
}

#[derive(Debug, Arbitrary)]
struct Input {
    max_age_ms: u64,
    max_samples_per_link: u8,
    extrapolation_tolerance_ms: u64,
    max_frames: u8,
    ops: Vec<Op>,
}

fuzz_target!(|input: Input| {
    let mut buffer = TfBuffer::new(TfConfig {
        max_age: Duration::from_millis(input.max_age_ms),
        max_samples_per_link: input.max_samples_per_link.into(),
        extrapolation_tolerance: Duration::from_millis(input.extrapolation_tolerance_ms),
        max_frames: input.max_frames.into(),
    });
    let frame = |name: &Name| name.pick(&FRAMES);
    for op in &input.ops {
        match op {
            Op::Insert {
                is_static,
                transforms,
            } => {
                let msg = TFMessage {
                    transforms: transforms.iter().map(ArbTransform::message).collect(),
                };
                if let Ok(kept) = buffer.insert_message(&msg, *is_static) {
                    assert!(kept <= msg.transforms.len());
                }
            }
            Op::Lookup {
                target,
                source,
                stamp_ns,
            } => {
                let _ = buffer.lookup(&frame(target), &frame(source), *stamp_ns);
            }
            Op::LookupBetween {
                target,
                target_ns,
                source,
                source_ns,
                fixed,
            } => {
                let _ = buffer.lookup_between(
                    &frame(target),
                    *target_ns,
                    &frame(source),
                    *source_ns,
                    &frame(fixed),
                );
            }
            Op::LatestCommonTime { target, source } => {
                let _ = buffer.latest_common_time(&frame(target), &frame(source));
            }
            Op::Clear => buffer.clear(),
        }
    }
});
