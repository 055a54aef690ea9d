//! The decoded camera frame every image message becomes, and the bounds on decoding one.

use image::imageops::FilterType;

/// One camera frame as packed 8-bit RGB, row-major, no row padding.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CameraImage {
    /// Header stamp [ns since the epoch].
    pub stamp_ns: i64,
    /// The camera's optical frame.
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    /// `height × width × 3` bytes: R, G, B of each pixel.
    pub rgb: Vec<u8>,
}

impl CameraImage {
    /// The image as the model consumes it: planar `[3, height, width]` (R, G, B planes,
    /// row-major), each value scaled from 0..=255 to [0, 1].
    pub fn to_chw_f32(&self) -> Vec<f32> {
        let plane = self.rgb.len() / 3;
        let mut chw = vec![0.0; plane * 3];
        for (i, pixel) in self.rgb.chunks_exact(3).enumerate() {
            for (c, &value) in pixel.iter().enumerate() {
                chw[c * plane + i] = f32::from(value) / 255.0;
            }
        }
        chw
    }

    /// The image resized to `width_px` × `height_px` (a triangle filter: bilinear, widened to
    /// average when shrinking); a copy when it already has that size.
    pub fn resized(&self, [width_px, height_px]: [u32; 2]) -> Self {
        let source = image::ImageBuffer::<image::Rgb<u8>, &[u8]>::from_raw(
            self.width,
            self.height,
            &self.rgb,
        );
        let rgb = match source {
            _ if [self.width, self.height] == [width_px, height_px] => self.rgb.clone(),
            Some(source) => {
                image::imageops::resize(&source, width_px, height_px, FilterType::Triangle)
                    .into_raw()
            }
            // A decoder's output always fills `width × height × 3`; keep the requested size.
            None => vec![0; 3 * width_px as usize * height_px as usize],
        };
        Self {
            stamp_ns: self.stamp_ns,
            frame_id: self.frame_id.clone(),
            width: width_px,
            height: height_px,
            rgb,
        }
    }
}

/// Upper bounds on what one image message may claim, checked before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageLimits {
    pub max_width_px: u32,
    pub max_height_px: u32,
    /// Most bytes of message `data` (raw pixels or the compressed stream).
    pub max_data_bytes: usize,
    /// Most bytes a JPEG/PNG decoder may allocate at once, output included: bounds
    /// decompression bombs whose header claims a huge image.
    pub max_decoder_alloc_bytes: u64,
}

impl Default for ImageLimits {
    /// 8192 × 8192 px (beyond 8K video), 256 MiB of data, 512 MiB for the decoder.
    fn default() -> Self {
        Self {
            max_width_px: 8192,
            max_height_px: 8192,
            max_data_bytes: 256 << 20,
            max_decoder_alloc_bytes: 512 << 20,
        }
    }
}

impl ImageLimits {
    /// Rejects dimensions beyond the limits.
    pub(super) fn check_size(&self, width: u32, height: u32) -> Result<(), CameraImageError> {
        if width > self.max_width_px || height > self.max_height_px {
            return Err(CameraImageError::TooLarge {
                width,
                height,
                max_width: self.max_width_px,
                max_height: self.max_height_px,
            });
        }
        Ok(())
    }

    /// Rejects a message `data` longer than the limit.
    pub(super) fn check_data(&self, data: &[u8]) -> Result<(), CameraImageError> {
        if data.len() > self.max_data_bytes {
            return Err(CameraImageError::DataTooLarge {
                bytes: data.len() as u64,
                max_bytes: self.max_data_bytes as u64,
            });
        }
        Ok(())
    }
}

/// A malformed, oversized or undecodable image message.
#[derive(Debug, thiserror::Error)]
pub enum CameraImageError {
    #[error(
        "unsupported pixel encoding `{encoding}` (expected rgb8, bgr8, rgba8, bgra8 or mono8)"
    )]
    UnknownEncoding { encoding: String },
    #[error("image of {width}×{height} px exceeds the limit of {max_width}×{max_height}")]
    TooLarge {
        width: u32,
        height: u32,
        max_width: u32,
        max_height: u32,
    },
    #[error("image data of {bytes} bytes exceeds the limit of {max_bytes}")]
    DataTooLarge { bytes: u64, max_bytes: u64 },
    #[error("step {step} is smaller than width {width} × {bytes_per_pixel} bytes per pixel")]
    StepTooSmall {
        step: u32,
        width: u32,
        bytes_per_pixel: u32,
    },
    #[error("data holds {actual_bytes} bytes, step × height needs {expected_bytes}")]
    DataTooShort {
        expected_bytes: u64,
        actual_bytes: u64,
    },
    #[error("compressed format `{format}` is neither JPEG nor PNG")]
    UnsupportedFormat { format: String },
    #[error("{format} stream exceeds the decoder limits")]
    DecoderLimit {
        format: &'static str,
        #[source]
        source: image::error::LimitError,
    },
    #[error("corrupt {format} stream")]
    Corrupt {
        format: &'static str,
        #[source]
        source: image::ImageError,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chw_planes_are_r_g_b_scaled_to_unit_range() {
        // 2 rows × 3 columns; pixel (row, col) = (10·row + col, 255, 0) except one black pixel.
        let mut rgb = Vec::new();
        for row in 0..2u8 {
            for col in 0..3u8 {
                rgb.extend([10 * row + col, 255, 0]);
            }
        }
        rgb[15..18].copy_from_slice(&[0, 0, 51]); // (1, 2)
        let image = CameraImage {
            width: 3,
            height: 2,
            rgb,
            ..CameraImage::default()
        };
        let chw = image.to_chw_f32();
        assert_eq!(chw.len(), 18);
        let at = |c: usize, row: usize, col: usize| chw[c * 6 + row * 3 + col];
        assert_eq!(at(0, 0, 1), 1.0 / 255.0);
        assert_eq!(at(0, 1, 0), 10.0 / 255.0);
        assert_eq!(at(1, 0, 2), 1.0);
        assert_eq!(at(2, 0, 0), 0.0);
        assert_eq!((at(0, 1, 2), at(1, 1, 2), at(2, 1, 2)), (0.0, 0.0, 0.2));
    }

    #[test]
    fn resizing_halves_a_two_tone_image_and_keeps_its_size_when_it_fits() {
        // 4 × 2: left half red, right half blue.
        let rgb = (0..8)
            .flat_map(|i| if i % 4 < 2 { [255, 0, 0] } else { [0, 0, 255] })
            .collect();
        let image = CameraImage {
            width: 4,
            height: 2,
            rgb,
            ..CameraImage::default()
        };
        assert_eq!(image.resized([4, 2]), image);
        let half = image.resized([2, 1]).to_chw_f32();
        assert_eq!(half.len(), 6);
        // Planes R, G, B of the 2 × 1 result: red on the left, blue on the right.
        assert!(half[0] > 0.7 && half[1] < 0.3, "{half:?}");
        assert!(half[4] < 0.3 && half[5] > 0.7, "{half:?}");
        assert_eq!(&half[2..4], &[0.0, 0.0]);
    }
}
