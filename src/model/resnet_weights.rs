//! ImageNet-pretrained ResNet-18 weights for the image stream (paper §III-B: "a ResNet-18
//! pre-trained on ImageNet"), read from a `.safetensors` file with torchvision's parameter names
//! (`conv1.weight`, `bn1.running_mean`, `layer1.0.conv1.weight`, `layer2.0.downsample.0.weight`,
//! …; `fc.*` and `num_batches_tracked` are ignored). Batch-norm `weight`/`bias` become burn's
//! `gamma`/`beta`; `downsample.0`/`.1` become our `downsample.conv`/`.bn`.

use std::path::Path;

use burn::store::{ModuleSnapshot, PyTorchToBurnAdapter, SafetensorsStore};
use thiserror::Error;

use super::image_stream::ResNet18;
use crate::files::{self, FileError};

/// Largest weights file accepted [bytes] (torchvision's ResNet-18 is 47 MB).
pub const MAX_WEIGHTS_FILE_BYTES: u64 = 512 << 20;

/// A weights file that does not fit the ResNet-18.
#[derive(Debug, Error)]
pub enum ResNetWeightsError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("weights file {path} is not valid safetensors: {message}")]
    Format { path: String, message: String },
    #[error("weights file {path} lacks {missing:?}")]
    Missing { path: String, missing: Vec<String> },
    #[error("the detector has no image stream to load ResNet-18 weights into")]
    NoImageStream,
    #[error("weights file {path} does not fit the network: {errors:?}")]
    Mismatch { path: String, errors: Vec<String> },
}

impl ResNet18 {
    /// The network with every parameter and batch-norm statistic taken from the torchvision
    /// safetensors file at `path`. Every parameter must be present with its shape.
    pub fn load_torchvision_safetensors(self, path: &Path) -> Result<Self, ResNetWeightsError> {
        let name = path.display().to_string();
        files::checked_size(path, MAX_WEIGHTS_FILE_BYTES, "ResNet-18 weights file")?;
        // Partial loading without validation turns missing and mis-shaped tensors into a
        // structured result instead of an error string; both are refused below all the same.
        let mut store = SafetensorsStore::from_file(path)
            .allow_partial(true)
            .validate(false)
            .with_from_adapter(PyTorchToBurnAdapter)
            .with_key_remapping(r"\.downsample\.0\.", ".downsample.conv.")
            .with_key_remapping(r"\.downsample\.1\.", ".downsample.bn.");
        let mut resnet = self;
        let result = resnet
            .load_from(&mut store)
            .map_err(|e| ResNetWeightsError::Format {
                path: name.clone(),
                message: e.to_string(),
            })?;
        if !result.errors.is_empty() {
            return Err(ResNetWeightsError::Mismatch {
                path: name,
                errors: result.errors.iter().map(|e| e.to_string()).collect(),
            });
        }
        if !result.missing.is_empty() {
            return Err(ResNetWeightsError::Missing {
                path: name,
                missing: result.missing.into_iter().map(|(n, _)| n).collect(),
            });
        }
        Ok(resnet)
    }
}
