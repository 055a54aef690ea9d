//! The seam between the pipeline and the model: a BEV frame (and the cameras near it in time)
//! in, detected actors with their predicted trajectories out. The pipeline knows nothing of
//! the model beyond this trait, so it runs, and is tested, without one.

use nalgebra::Isometry3;
use thiserror::Error;

use crate::camera::{CameraImage, CameraIntrinsics};
use crate::frontend::BevFrame;
use crate::inference::TrainedModel;
use crate::model::{ActorForecast, CameraFrame};

/// Why a prediction failed; the caller logs it, counts it and goes on with the next sweep.
#[derive(Debug, Error)]
#[error("prediction failed: {reason}")]
pub struct PredictError {
    pub reason: String,
}

/// The newest image of one camera, given to the model when its stamp is within
/// `camera_tolerance_s` of the sweep's.
#[derive(Debug, Clone, Copy)]
pub struct CameraSnapshot<'a> {
    /// The camera's configured name.
    pub name: &'a str,
    pub image: &'a CameraImage,
    /// Absent until the camera's `camera_info` has arrived.
    pub intrinsics: Option<&'a CameraIntrinsics>,
    /// Maps the sweep's `base_link` points into the image's optical frame (TF at the image's
    /// stamp); absent when TF could not place the image.
    pub camera_from_base: Option<Isometry3<f64>>,
}

impl<'a> CameraSnapshot<'a> {
    /// The camera as the model takes it; `None` until it is calibrated and placed.
    fn to_frame(self) -> Option<CameraFrame<'a>> {
        Some(CameraFrame {
            image: self.image,
            intrinsics: self.intrinsics?,
            camera_from_base: self.camera_from_base?,
        })
    }
}

/// What the model made of one frame.
#[derive(Debug, Clone, Default)]
pub struct ModelAnswer {
    /// Actors in the frame's `base_link`.
    pub forecasts: Vec<ActorForecast>,
    /// Cameras the detector fused; 0: LiDAR (and map) only.
    pub cameras_fused: usize,
}

/// A model that detects actors in a BEV frame and predicts their futures.
pub trait ActorPredictor: Send {
    /// Actors of `frame`, poses in the frame's `base_link` (`sweeps.base_frame`), trajectories
    /// starting at the sweep's stamp.
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        cameras: &[CameraSnapshot<'_>],
    ) -> Result<ModelAnswer, PredictError>;
}

impl ActorPredictor for TrainedModel {
    /// Fuses the calibrated, placed cameras when the weights have an image stream; LiDAR and
    /// map only otherwise.
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        cameras: &[CameraSnapshot<'_>],
    ) -> Result<ModelAnswer, PredictError> {
        let cameras: Vec<CameraFrame<'_>> = cameras.iter().filter_map(|c| c.to_frame()).collect();
        self.inference_net()
            .infer(frame.tensor, &cameras, self.device())
            .map(|inference| ModelAnswer {
                forecasts: inference.actors,
                cameras_fused: inference.cameras_fused,
            })
            .map_err(|e| PredictError {
                reason: e.to_string(),
            })
    }
}
