//! The newest decoded image, intrinsics and mounting of each configured camera, and the choice
//! of which of them go to the model with a sweep (those within the time tolerance).

use nalgebra::Isometry3;

use crate::camera::{
    decode_compressed_image, decode_image, CameraImage, CameraImageError, CameraInfoError,
    CameraIntrinsics, ImageLimits,
};
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image};

use super::predictor::CameraSnapshot;

/// A camera message as it arrived, tagged with the camera's index in the configured cameras.
#[derive(Debug)]
pub enum CameraMessage {
    Image(Image),
    Compressed(CompressedImage),
    Info(Box<CameraInfo>),
}

/// A camera message that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("camera `{camera}`: {source}")]
    Image {
        camera: String,
        source: CameraImageError,
    },
    #[error("camera `{camera}`: {source}")]
    Info {
        camera: String,
        source: CameraInfoError,
    },
}

struct CameraState {
    name: String,
    image: Option<CameraImage>,
    /// Where `image` was taken from: maps `base_link` points to its optical frame.
    camera_from_base: Option<Isometry3<f64>>,
    intrinsics: Option<CameraIntrinsics>,
}

/// The newest state of every camera.
pub struct CameraStore {
    cameras: Vec<CameraState>,
    limits: ImageLimits,
}

impl CameraStore {
    pub fn new(names: &[String]) -> Self {
        Self {
            cameras: names
                .iter()
                .map(|name| CameraState {
                    name: name.clone(),
                    image: None,
                    camera_from_base: None,
                    intrinsics: None,
                })
                .collect(),
            limits: ImageLimits::default(),
        }
    }

    /// The configured cameras' names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.cameras.iter().map(|camera| camera.name.as_str())
    }

    /// Forgets every image and calibration (a new drive), keeping the cameras.
    pub fn clear(&mut self) {
        for camera in &mut self.cameras {
            camera.image = None;
            camera.camera_from_base = None;
            camera.intrinsics = None;
        }
    }

    /// Decodes and keeps a message of camera `index`; a bad one leaves the previous state. An
    /// image is kept with `placement` of it (`camera_from_base` at its stamp, from TF; `None`
    /// when TF cannot answer yet, and the image is not fused).
    pub fn on_message(
        &mut self,
        index: usize,
        message: CameraMessage,
        placement: impl FnOnce(&CameraImage) -> Option<Isometry3<f64>>,
    ) -> Result<(), CameraError> {
        let Some(camera) = self.cameras.get_mut(index) else {
            return Ok(());
        };
        let image_error = |source| CameraError::Image {
            camera: camera.name.clone(),
            source,
        };
        let image = match message {
            CameraMessage::Image(msg) => decode_image(&msg, &self.limits).map_err(image_error)?,
            CameraMessage::Compressed(msg) => {
                decode_compressed_image(&msg, &self.limits).map_err(image_error)?
            }
            CameraMessage::Info(info) => {
                camera.intrinsics =
                    Some(CameraIntrinsics::from_camera_info(&info).map_err(|source| {
                        CameraError::Info {
                            camera: camera.name.clone(),
                            source,
                        }
                    })?);
                return Ok(());
            }
        };
        camera.camera_from_base = placement(&image);
        camera.image = Some(image);
        Ok(())
    }

    /// The cameras whose newest image is within `tolerance_ns` of `stamp_ns`.
    pub fn near(&self, stamp_ns: i64, tolerance_ns: i64) -> Vec<CameraSnapshot<'_>> {
        self.cameras
            .iter()
            .filter_map(|camera| {
                let image = camera.image.as_ref()?;
                (image.stamp_ns.abs_diff(stamp_ns) <= tolerance_ns.unsigned_abs()).then_some(
                    CameraSnapshot {
                        name: &camera.name,
                        image,
                        intrinsics: camera.intrinsics.as_ref(),
                        camera_from_base: camera.camera_from_base,
                    },
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::builtin_interfaces::Time;
    use crate::ros::msgs::std_msgs::Header;

    fn image(stamp_ns: i64, width: u32, data_bytes: usize) -> CameraMessage {
        CameraMessage::Image(Image {
            header: Header {
                stamp: Time::from_nanos(stamp_ns),
                frame_id: "cam_optical".into(),
            },
            height: 2,
            width,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: width * 3,
            data: vec![9; data_bytes],
        })
    }

    fn mounted(image: &CameraImage) -> Option<Isometry3<f64>> {
        assert_eq!(image.frame_id, "cam_optical");
        Some(Isometry3::translation(1.5, 0.0, 0.0))
    }

    #[test]
    fn keeps_the_newest_good_image_and_picks_by_tolerance() {
        let names = vec!["front".to_owned(), "rear".to_owned()];
        let mut store = CameraStore::new(&names);
        store.on_message(0, image(1_000, 2, 12), mounted).unwrap();
        store.on_message(1, image(5_000, 2, 12), |_| None).unwrap();
        let err = store
            .on_message(0, image(2_000, 4, 12), mounted)
            .unwrap_err();
        assert!(err.to_string().contains("front"), "{err}");
        let near: Vec<_> = store.near(1_500, 600).iter().map(|v| v.name).collect();
        assert_eq!(
            near,
            vec!["front"],
            "the wrong-size image did not replace the good one"
        );
        assert_eq!(store.near(1_500, 600)[0].image.stamp_ns, 1_000);
        // Each image keeps the placement TF gave it; the rear camera's TF was missing.
        let placements: Vec<_> = store
            .near(3_000, 2_000)
            .iter()
            .map(|v| v.camera_from_base.map(|p| p.translation.x))
            .collect();
        assert_eq!(placements, vec![Some(1.5), None]);
        assert_eq!(store.near(3_000, 2_000).len(), 2);
        assert!(store.near(10_000, 100).is_empty());
        assert!(
            store.on_message(7, image(0, 2, 12), mounted).is_ok(),
            "unknown index ignored"
        );
    }
}
