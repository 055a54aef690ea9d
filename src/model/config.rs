//! The detector's model-tied settings (paper §III-B, §III-E) in one config, with a `compact`
//! preset sized for a CPU frame budget and a `paper` preset at full widths, and the analytic
//! FLOP count that sizes them (2 FLOPs per multiply–add, convolutions and MLPs only).

use burn::config::Config;
use burn::tensor::Device;
use thiserror::Error;

use super::bev_backbone::BevBackboneConfig;
use super::continuous_fusion::ContinuousFusionConfig;
use super::detection::DecodeConfig;
use super::detection_head::DetectionHeadConfig;
use super::detection_loss::DetectionLossConfig;
use super::detection_targets::TargetConfig;
use super::image_stream::ImageStreamConfig;
use super::Detector;

/// Smallest image input: the ResNet's last stage is at stride 32.
const MIN_IMAGE_INPUT_PX: u32 = 32;
/// Largest image input (8K video).
const MAX_IMAGE_INPUT_PX: u32 = 8192;

/// The whole detector: backbone streams, fusion, head, decoding, targets and loss.
#[derive(Config, Debug, PartialEq)]
pub struct DetectorConfig {
    pub bev: BevBackboneConfig,
    /// The camera stream; `None` runs LiDAR + map only (as the paper does on nuScenes).
    pub image: Option<ImageStreamConfig>,
    /// Hidden width of the continuous-fusion MLP.
    #[config(default = 64)]
    pub fusion_hidden_channels: usize,
    /// Occupied cells each BEV cell gathers image features from.
    #[config(default = 3)]
    pub fusion_neighbours: usize,
    #[config(default = 2.5)]
    pub fusion_max_neighbour_distance_m: f32,
    /// Width and depth of the head's hidden 1×1 convs.
    pub head_hidden_channels: usize,
    #[config(default = 1)]
    pub head_hidden_layers: usize,
    #[config(default = "DecodeConfig::new()")]
    pub decode: DecodeConfig,
    #[config(default = "TargetConfig::new()")]
    pub targets: TargetConfig,
    #[config(default = "DetectionLossConfig::new()")]
    pub loss: DetectionLossConfig,
}

/// A detector config that cannot be built.
#[derive(Debug, Error, PartialEq)]
pub enum DetectorConfigError {
    #[error("invalid BEV backbone (empty or mismatched stages, or no stage at the output stride): {0:?}")]
    Backbone(BevBackboneConfig),
    #[error("invalid continuous fusion: {0:?}")]
    Fusion(ContinuousFusionConfig),
    #[error(
        "image stream widths must be positive and its input {MIN_IMAGE_INPUT_PX} to \
         {MAX_IMAGE_INPUT_PX} px: {0:?}"
    )]
    Image(ImageStreamConfig),
    #[error("head_hidden_channels must be positive")]
    Head,
}

impl DetectorConfig {
    /// Sized for a whole frame within ~100 ms on two CPU cores: about 1.6 GFLOP for a
    /// `[input_channels, 256, 256]` input (see [`DetectorConfig::flops`]); LiDAR + map only.
    /// Output stride 4. Positives within 2 m of a label's centre: with 0.4 m voxels the output
    /// cells are 1.6 m, so the paper's radius would leave a vehicle one positive cell (none for
    /// ~5 % of centres) where the paper's 0.64 m cells give it about eight; 2 m gives about
    /// five.
    pub fn compact(input_channels: usize) -> Self {
        Self::new(
            BevBackboneConfig::new(
                input_channels,
                32,
                2,
                vec![32, 64, 96, 128],
                vec![1; 4],
                4,
                64,
            )
            .with_log_input(true),
            64,
        )
        .with_targets(TargetConfig::new().with_positive_radius_m(2.0))
    }

    /// Full widths for the paper's 0.156 m, 640 × 640 grid with the camera stream
    /// (ImageNet-sized ResNet-18, 128-channel FPN). The paper does not list its BEV widths;
    /// these follow the MMF-style backbone it cites, deeper at the coarse stages.
    pub fn paper(input_channels: usize) -> Self {
        Self::new(
            BevBackboneConfig::new(
                input_channels,
                64,
                2,
                vec![64, 128, 192, 256],
                vec![2, 4, 6, 4],
                4,
                128,
            )
            .with_log_input(true),
            128,
        )
        .with_image(Some(ImageStreamConfig::new().with_output_channels(128)))
        .with_fusion_hidden_channels(128)
        .with_head_hidden_layers(2)
    }

    /// The fusion block's config, when there is a camera stream.
    pub fn fusion(&self) -> Option<ContinuousFusionConfig> {
        self.image.as_ref().map(|image| {
            ContinuousFusionConfig::new(image.output_channels, self.bev.output_channels)
                .with_hidden_channels(self.fusion_hidden_channels)
                .with_neighbours(self.fusion_neighbours)
                .with_max_neighbour_distance_m(self.fusion_max_neighbour_distance_m)
        })
    }

    pub fn head(&self) -> DetectionHeadConfig {
        DetectionHeadConfig::new(self.bev.output_channels, self.head_hidden_channels)
            .with_hidden_layers(self.head_hidden_layers)
    }

    pub fn validate(&self) -> Result<(), DetectorConfigError> {
        if !self.bev.is_valid() {
            return Err(DetectorConfigError::Backbone(self.bev.clone()));
        }
        if let Some(image) = &self.image {
            let input_ok = |px: u32| (MIN_IMAGE_INPUT_PX..=MAX_IMAGE_INPUT_PX).contains(&px);
            if image.base_width == 0
                || image.output_channels == 0
                || !input_ok(image.input_width_px)
                || !input_ok(image.input_height_px)
            {
                return Err(DetectorConfigError::Image(image.clone()));
            }
        }
        if let Some(fusion) = self.fusion().filter(|f| !f.is_valid()) {
            return Err(DetectorConfigError::Fusion(fusion));
        }
        if self.head_hidden_channels == 0 {
            return Err(DetectorConfigError::Head);
        }
        Ok(())
    }

    /// Builds the detector with fresh weights (training from scratch is the default; see
    /// [`Detector::with_imagenet_resnet18`] for pretrained image weights).
    pub fn init(&self, device: &Device) -> Result<Detector, DetectorConfigError> {
        self.validate()?;
        Ok(Detector {
            bev: self.bev.init(device),
            image: self.image.as_ref().map(|image| image.init(device)),
            fusion: self.fusion().map(|fusion| fusion.init(device)),
            head: self.head().init(device),
            stride: self.bev.output_stride,
        })
    }

    /// FLOPs of the BEV backbone and head (and the fusion MLP, with a camera stream) for one
    /// `[input_channels, rows, cols]` input; the image stream is [`Self::image_flops`].
    pub fn flops(&self, bev_hw: [usize; 2]) -> u64 {
        let out_hw = bev_hw.map(|n| n.div_ceil(self.bev.output_stride));
        let fusion = self.fusion().map_or(0, |f| f.flops(out_hw[0] * out_hw[1]));
        self.bev.flops(bev_hw) + self.head().flops(out_hw) + fusion
    }

    /// FLOPs of the image stream on one image of `image_hw` pixels (0 without cameras).
    pub fn image_flops(&self, image_hw: [usize; 2]) -> u64 {
        self.image.as_ref().map_or(0, |image| image.flops(image_hw))
    }
}
