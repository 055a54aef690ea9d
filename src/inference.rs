//! Trained weights loaded for use: the folder `itx train` writes (`config.json` beside
//! `model.bpk`) read as a [`ModelDescription`] and its network, on one device. The pipeline
//! runs it behind [`crate::pipeline::ActorPredictor`]; evaluation, pictures and the ablation
//! run its network directly.
//!
//! The weights define the input: the BEV grid, Z bins, sweep count and map channels they were
//! trained on come from `config.json`, and a front end configured otherwise is refused
//! ([`TrainedModel::check_perception`]) instead of feeding the network a tensor it never saw.

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::Device;
use thiserror::Error;

use crate::config::PerceptionConfig;
use crate::files::{self, FileError};
use crate::model::network::InteractionTransformerNet;
use crate::model::{try_init_seeded, ModelDescription};

/// The weights file inside a weights folder.
pub const WEIGHTS_FILE: &str = "model.bpk";
/// The model's description beside it (with the training recipe, which loading ignores).
pub const CONFIG_FILE: &str = "config.json";
/// Largest `config.json` read [bytes].
const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest weights file read [bytes] (the paper config is ~100 MB in f32).
const MAX_WEIGHTS_BYTES: u64 = 2 << 30;

/// Why a model could not be loaded or used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error(
        "the weights in {weights} were trained on another BEV input than the front end is \
         configured for ({detail}); use the perception parameters saved with the weights"
    )]
    PerceptionMismatch { weights: PathBuf, detail: String },
}

/// A trained network and its description, on one device.
#[derive(Debug)]
pub struct TrainedModel {
    net: InteractionTransformerNet,
    /// `net` with its batch norms folded, for running.
    inference: InteractionTransformerNet,
    config: ModelDescription,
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
        let text = files::read_text(&config_path, MAX_CONFIG_BYTES, "model config")?;
        files::checked_size(&weights, MAX_WEIGHTS_BYTES, "weights file")?;
        let config: ModelDescription =
            serde_json::from_str(&text).map_err(|e| ModelError::Invalid {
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
            inference: net.clone().fold_batch_norm(),
            net,
            config,
            device: device.clone(),
            folder,
        })
    }

    /// The network as trained and saved: the one to train further.
    pub fn net(&self) -> &InteractionTransformerNet {
        &self.net
    }

    /// The same network as it runs for inference (the node, replay, evaluation): batch norms
    /// folded into their convolutions ([`InteractionTransformerNet::fold_batch_norm`]).
    pub fn inference_net(&self) -> &InteractionTransformerNet {
        &self.inference
    }

    /// The network and the BEV input the weights were trained with (`config.json`).
    pub fn config(&self) -> &ModelDescription {
        &self.config
    }

    /// The weights folder (its `config.json` also holds the training recipe).
    pub fn folder(&self) -> &Path {
        &self.folder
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
