//! Camera inputs. The first byte picks: a compressed image whose stream is the rest of the
//! input (its `format` string picked by the second byte from
//! [`check::COMPRESSED_FORMATS`]), a raw image drawn field by field,
//! or a CameraInfo in CDR for the intrinsics.
#![no_main]

use arbitrary::{Arbitrary, Unstructured};
use interaction_transformer::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage};
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer_fuzz::{arb::ArbImage, check};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    match mode % 3 {
        0 => {
            let Some((&format, stream)) = rest.split_first() else {
                return;
            };
            check::compressed_image(&CompressedImage {
                format: check::COMPRESSED_FORMATS
                    [usize::from(format) % check::COMPRESSED_FORMATS.len()]
                .to_owned(),
                data: stream.to_vec(),
                ..Default::default()
            });
        }
        1 => {
            if let Ok(image) = ArbImage::arbitrary_take_rest(Unstructured::new(rest)) {
                check::image(&image.message());
            }
        }
        _ => check::cdr_message(CameraInfo::TYPE_NAME, rest),
    }
});
