//! The trained model as the node and the bag replay run it: the folder `itx train` writes
//! (`config.json`, the [`TrainConfig`], beside `model.bpk`, the weights) loaded onto a device,
//! and plugged into the node through [`ActorPredictor`].
//!
//! The weights define the input: the BEV grid, Z bins, sweep count and map channels they were
//! trained on come from `config.json`, and a front end configured otherwise is refused at start
//! ([`TrainedModel::check_perception`]) instead of feeding the network a tensor it never saw.

use std::path::{Path, PathBuf};

use burn::config::Config;
use burn::module::Module;
use burn::tensor::Device;
use thiserror::Error;

use crate::config::PerceptionConfig;
use crate::frontend::BevFrame;
use crate::model::network::{Inference, InteractionTransformerNet};
use crate::model::try_init_seeded;
use crate::node::{ActorPredictor, CameraView, PredictError};
use crate::ros::msgs::interaction_transformer_msgs::PredictedActor;
use crate::train::TrainConfig;

/// The weights file inside a weights folder.
pub const WEIGHTS_FILE: &str = "model.bpk";
/// The training configuration beside it.
pub const CONFIG_FILE: &str = "config.json";
/// Largest `config.json` read [bytes].
const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest weights file read [bytes] (the paper config is ~100 MB in f32).
const MAX_WEIGHTS_BYTES: u64 = 2 << 30;

/// Why a model could not be loaded or used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {size} bytes is more than the {limit} a {what} may have")]
    TooLarge {
        path: PathBuf,
        size: u64,
        limit: u64,
        what: &'static str,
    },
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error(
        "the weights in {weights} were trained on another BEV input than the front end is \
         configured for ({detail}); use the perception parameters saved with the weights"
    )]
    PerceptionMismatch { weights: PathBuf, detail: String },
}

/// A trained network and the configuration it was trained with, on one device.
#[derive(Debug)]
pub struct TrainedModel {
    net: InteractionTransformerNet,
    config: TrainConfig,
    device: Device,
    folder: PathBuf,
}

impl TrainedModel {
    /// Loads `path` onto `device`: a weights folder, or the `model.bpk` inside one.
    pub fn load(path: &Path, device: &Device) -> Result<Self, ModelError> {
        let folder = if path.is_dir() {
            path.to_owned()
        } else {
            path.parent().map_or_else(PathBuf::new, Path::to_owned)
        };
        let weights = if path.is_dir() {
            path.join(WEIGHTS_FILE)
        } else {
            path.to_owned()
        };
        let config_path = folder.join(CONFIG_FILE);
        check_size(&config_path, MAX_CONFIG_BYTES, "training config")?;
        check_size(&weights, MAX_WEIGHTS_BYTES, "weights file")?;
        let config = TrainConfig::load(&config_path).map_err(|e| ModelError::Invalid {
            path: config_path.clone(),
            reason: e.to_string(),
        })?;
        let invalid = |path: &Path, reason: String| ModelError::Invalid {
            path: path.to_owned(),
            reason,
        };
        // The initial weights are replaced by the file's; the seed only keeps other threads'
        // seeded initializations reproducible.
        let net = try_init_seeded(device, 0, || config.model.init(device))
            .map_err(|e| invalid(&config_path, e.to_string()))?;
        let net = net
            .try_load_file(&weights)
            .map_err(|e| invalid(&weights, format!("{e:?}")))?;
        Ok(Self {
            net,
            config,
            device: device.clone(),
            folder,
        })
    }

    pub fn net(&self) -> &InteractionTransformerNet {
        &self.net
    }

    /// The configuration the weights were trained with (`config.json`).
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Refuses a front end whose BEV input differs from the one the weights were trained on.
    pub fn check_perception(&self, perception: &PerceptionConfig) -> Result<(), ModelError> {
        let trained = &self.config.perception;
        let detail = if trained.bev != perception.bev {
            Some(format!(
                "trained: {:?}; configured: {:?}",
                trained.bev, perception.bev
            ))
        } else if trained.sweeps != perception.sweeps {
            Some(format!(
                "trained frames: {:?}; configured: {:?}",
                trained.sweeps, perception.sweeps
            ))
        } else {
            None
        };
        match detail {
            None => Ok(()),
            Some(detail) => Err(ModelError::PerceptionMismatch {
                weights: self.folder.clone(),
                detail,
            }),
        }
    }

    /// Detections and trajectories of one BEV frame (LiDAR and map; see the module docs of
    /// [`crate::model::network`] for the camera path).
    pub fn infer(&self, frame: &BevFrame<'_>) -> Result<Inference, PredictError> {
        self.net
            .infer(frame.tensor, &self.device)
            .map_err(|e| PredictError {
                reason: e.to_string(),
            })
    }
}

impl ActorPredictor for TrainedModel {
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        _cameras: &[CameraView<'_>],
    ) -> Result<Vec<PredictedActor>, PredictError> {
        self.infer(frame).map(|inference| inference.actors)
    }
}

fn check_size(path: &Path, limit: u64, what: &'static str) -> Result<(), ModelError> {
    let size = std::fs::metadata(path)
        .map_err(|source| ModelError::Io {
            path: path.to_owned(),
            source,
        })?
        .len();
    if size > limit {
        return Err(ModelError::TooLarge {
            path: path.to_owned(),
            size,
            limit,
            what,
        });
    }
    Ok(())
}

/// The device models run on: with the `wgpu` feature the GPU wgpu prefers (override with
/// `CUBECL_WGPU_DEFAULT_DEVICE`), otherwise Flex on the CPU.
#[cfg(feature = "wgpu")]
pub fn default_device() -> Device {
    Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)
}

/// The device models run on: with the `wgpu` feature the GPU wgpu prefers (override with
/// `CUBECL_WGPU_DEFAULT_DEVICE`), otherwise Flex on the CPU.
#[cfg(not(feature = "wgpu"))]
pub fn default_device() -> Device {
    Device::flex()
}
