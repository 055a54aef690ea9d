//! The seam between the pipeline and the model: a BEV frame (and the cameras near it in time)
//! in, detected actors with their predicted trajectories out. The pipeline knows nothing of
//! the model beyond this trait, so it runs, and is tested, without one.

use thiserror::Error;

use crate::camera::{CameraImage, CameraIntrinsics};
use crate::frontend::BevFrame;
use crate::inference::TrainedModel;
use crate::model::ActorForecast;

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
}

/// A model that detects actors in a BEV frame and predicts their futures.
pub trait ActorPredictor: Send {
    /// Actors of `frame`, poses in the frame's `base_link` (`sweeps.base_frame`), trajectories
    /// starting at the sweep's stamp.
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        cameras: &[CameraSnapshot<'_>],
    ) -> Result<Vec<ActorForecast>, PredictError>;
}

impl ActorPredictor for TrainedModel {
    /// LiDAR and map only: the committed weights have no image stream yet.
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        _cameras: &[CameraSnapshot<'_>],
    ) -> Result<Vec<ActorForecast>, PredictError> {
        self.inference_net()
            .infer(frame.tensor, self.device())
            .map(|inference| inference.actors)
            .map_err(|e| PredictError {
                reason: e.to_string(),
            })
    }
}
