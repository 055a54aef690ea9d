//! The model (paper §III): the fused detector (§III-B) and its training targets and loss
//! (§III-E). The detector turns the BEV tensor (and camera images) into a BEV feature map at
//! the output stride and a dense 8-channel head output, decoded into [`Detection`]s.
//!
//! Feature-map convention shared by detector and prediction: the backbone outputs
//! `[B, C_f, H/s, W/s]` at stride `s`; feature cell (i, j) has its centre at base_link
//! x = x_min_m + (i + 0.5)·s·resolution_m, y = y_min_m + (j + 0.5)·s·resolution_m
//! ([`feature_cell_centre`]).

pub mod bev_backbone;
pub mod camera_input;
pub mod classification_head;
pub mod config;
pub mod continuous_fusion;
pub mod description;
pub mod detection;
pub mod detection_head;
pub mod detection_loss;
pub mod detection_targets;
pub mod forecast;
pub mod image_stream;
pub mod labels;
pub mod network;
pub mod prediction;
pub mod resnet_weights;

use std::path::Path;
use std::sync::Mutex;

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor};

pub use bev_backbone::InputFormat;
pub use camera_input::{CameraFrame, FrameCameras, PlannedCameras};
pub use config::{DetectorConfig, DetectorConfigError};
pub use continuous_fusion::{CameraView, FusionError, FusionGeometry, FusionSample, FusionTensors};
pub use description::ModelDescription;
pub use detection::{decode_detections, oriented_nms, DecodeConfig, Detection};
pub use detection_targets::{DetectionTargets, TargetTensors};
pub use forecast::{ActorForecast, ForecastWaypoint};
pub use labels::ActorLabel;
pub use resnet_weights::ResNetWeightsError;

use crate::bev::BevGeometry;
use bev_backbone::BevBackbone;
use continuous_fusion::ContinuousFusion;
use detection_head::DetectionHead;
use image_stream::ImageStream;

/// Burn's random generator is one per process, so a seeded initialization is reproducible only
/// if no other thread draws from it between the seed and the last weight. Burn initializes
/// parameters lazily, on their first use, so `init_seeded` also draws every parameter of the
/// new module before it lets go: every weight initialization in this crate runs here, under one
/// lock, right after seeding `device` with `seed`, and a run (or a test) is then the same
/// whatever else the process initializes. [`try_init_seeded`] is the same for an `init` that
/// can fail.
pub fn init_seeded<M: Module>(device: &Device, seed: u64, init: impl FnOnce() -> M) -> M {
    match try_init_seeded(device, seed, || Ok::<M, std::convert::Infallible>(init())) {
        Ok(module) => module,
        Err(never) => match never {},
    }
}

/// [`init_seeded`] for an `init` that returns a module or an error.
pub fn try_init_seeded<M: Module, E>(
    device: &Device,
    seed: u64,
    init: impl FnOnce() -> Result<M, E>,
) -> Result<M, E> {
    static RNG_LOCK: Mutex<()> = Mutex::new(());
    let _guard = RNG_LOCK
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    let module = init()?;
    module.visit(&mut DrawParameters);
    Ok(module)
}

/// Reads every float parameter once, which makes a lazily initialized one draw its values.
struct DrawParameters;

impl ModuleVisitor for DrawParameters {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let _ = param.val();
    }
}

/// Centre in `base_link` [m] of feature cell (`row`, `col`) of a feature map at `stride` over
/// `grid`.
pub fn feature_cell_centre(
    grid: &BevGeometry,
    stride: usize,
    row: usize,
    col: usize,
) -> (f32, f32) {
    let cell_m = stride as f32 * grid.resolution_m;
    (
        grid.x_min_m + (row as f32 + 0.5) * cell_m,
        grid.y_min_m + (col as f32 + 0.5) * cell_m,
    )
}

/// The fused detector (§III-B): BEV stream, optional image stream fused by continuous fusion,
/// dense head. Built by [`DetectorConfig::init`].
#[derive(Module, Debug)]
pub struct Detector {
    bev: BevBackbone,
    image: Option<ImageStream>,
    fusion: Option<ContinuousFusion>,
    head: DetectionHead,
    stride: usize,
}

/// The camera input of one batch: every sample's images, stacked in the order the fusion
/// geometry lists them, and that geometry.
#[derive(Debug, Clone, Copy)]
pub struct CameraBatch<'a> {
    images: &'a Tensor<4>,
    geometry: &'a FusionTensors,
}

impl<'a> CameraBatch<'a> {
    /// `images`: `[N_images, 3, H, W]` RGB in [0, 1], the batch `geometry` was built for.
    pub fn new(images: &'a Tensor<4>, geometry: &'a FusionTensors) -> Result<Self, FusionError> {
        geometry.check_images(images)?;
        Ok(Self { images, geometry })
    }
}

/// What the detector computes for a batch.
#[derive(Debug, Clone)]
pub struct DetectorOutput {
    /// `[B, C_f, H/s, W/s]`: the fused BEV features the prediction module reads.
    pub features: Tensor<4>,
    /// `[B, 8, H/s, W/s]`: the raw head output (layout in [`detection_head`]).
    pub head: Tensor<4>,
}

impl Detector {
    /// Stride s of the feature map relative to the BEV grid.
    pub fn output_stride(&self) -> usize {
        self.stride
    }

    /// Whether the detector has an image stream (and uses cameras when given them).
    pub fn has_image_stream(&self) -> bool {
        self.image.is_some()
    }

    /// `bev`: `[B, C, H, W]` (H, W multiples of the stride). `cameras` are fused in when the
    /// detector has an image stream; without one, or without cameras, it runs LiDAR + map only.
    ///
    /// Panics if `cameras` was planned for another batch size or grid than `bev` (a programming
    /// error: the plan is built from the same frames).
    pub fn forward(&self, bev: Tensor<4>, cameras: Option<CameraBatch<'_>>) -> DetectorOutput {
        let features = self.bev.forward(bev); // [B, C_f, H/s, W/s]
        let features = match (&self.image, &self.fusion, cameras) {
            (Some(image), Some(fusion), Some(cameras)) => {
                let [batch, _, rows, cols] = features.dims();
                assert_eq!(
                    (batch, rows * cols),
                    (cameras.geometry.batch(), cameras.geometry.cells()),
                    "fusion geometry planned for another batch or grid"
                );
                let image_features = image.forward(cameras.images.clone()); // [N_img, C_i, H/4, W/4]
                fusion.forward(features, image_features, cameras.geometry) // [B, C_f, H/s, W/s]
            }
            _ => features,
        };
        let head = self.head.forward(features.clone()); // [B, 8, H/s, W/s]
        DetectorOutput { features, head }
    }

    /// This detector with `lidar`'s BEV stream and head and its own image stream: a camera
    /// stream added to trained LiDAR + map weights of the same widths. The fusion's output is
    /// zeroed ([`ContinuousFusion::with_zero_output`]), so the detector starts from exactly
    /// `lidar`'s detections, with or without a camera.
    pub fn with_lidar_parts_of(self, lidar: Detector) -> Self {
        Self {
            bev: lidar.bev,
            head: lidar.head,
            fusion: self.fusion.map(ContinuousFusion::with_zero_output),
            ..self
        }
    }

    /// For inference: [`BevBackbone::fold_batch_norm`]. The image stream's own norms are
    /// left as they are.
    pub fn fold_batch_norm(self) -> Self {
        Self {
            bev: self.bev.fold_batch_norm(),
            ..self
        }
    }

    /// The detector with its ResNet-18 taken from a torchvision safetensors file (a no-op
    /// error when it has no image stream).
    pub fn with_imagenet_resnet18(self, path: &Path) -> Result<Self, ResNetWeightsError> {
        let Some(image) = self.image else {
            return Err(ResNetWeightsError::NoImageStream);
        };
        let resnet = image.resnet().clone().load_torchvision_safetensors(path)?;
        Ok(Self {
            image: Some(image.with_resnet(resnet)),
            ..self
        })
    }
}
