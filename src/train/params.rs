//! The `model:` and `train:` sections of a parameter file, typed with defaults; unknown keys
//! are rejected by name.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, PerceptionConfig, RosParams};
use crate::dataset::{Augmentation, FrameSelection};
use crate::model::image_stream::ImageStreamConfig;
use crate::model::network::ModelConfig;
use crate::sim::{SensorDraw, VehicleSizes, WorldConfig};

/// Which widths the model is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelPreset {
    /// Sized for a CPU frame budget ([`ModelConfig::compact`]).
    #[default]
    Compact,
    /// The paper's widths ([`ModelConfig::paper`]).
    Paper,
}

/// `model:` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelParams {
    pub preset: ModelPreset,
    /// α in L_total = L_detect + α (L_prop + L_refine).
    pub prediction_weight: f32,
    /// Weight of the ℓ2 box regression in L_detect (paper §III-E: "the weighted sum of three
    /// losses"); classification and the orientation flip keep weight 1.
    pub box_weight: f32,
    /// β [m, and log-size and sin/cos units] of a smooth ℓ1 box regression instead of the
    /// paper's ℓ2; `None`: ℓ2.
    pub box_smooth_l1_beta: Option<f32>,
    /// Weight of the collision term of the prediction loss (§III-E gives none; the committed
    /// model's last stage uses the one chosen on val-interact, `docs/results.md`).
    pub collision_weight: f32,
    pub max_actors_per_sample: usize,
    /// The detector's camera stream (paper §III-B); `None`: the preset's (none for
    /// `compact`, the full ResNet-18 on 800 × 450 px images for `paper`).
    pub camera: Option<CameraStreamParams>,
}

/// `model.camera:` the image stream's input size and widths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraStreamParams {
    /// Every image is resized to this many pixels across, and its calibration with it.
    pub input_width_px: u32,
    pub input_height_px: u32,
    /// Width of the ResNet-18's first stage (each later stage doubles it; torchvision's: 64).
    pub base_width: usize,
    /// Channels of the FPN's output, fused into the BEV features.
    pub output_channels: usize,
}

impl Default for CameraStreamParams {
    /// The paper's stream: ResNet-18 at full width, 800 × 450 px.
    fn default() -> Self {
        let stream = ImageStreamConfig::new();
        Self {
            input_width_px: stream.input_width_px,
            input_height_px: stream.input_height_px,
            base_width: stream.base_width,
            output_channels: stream.output_channels,
        }
    }
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            preset: ModelPreset::Compact,
            prediction_weight: 1.0,
            box_weight: 1.0,
            box_smooth_l1_beta: None,
            collision_weight: 1.0,
            max_actors_per_sample: 128,
            camera: None,
        }
    }
}

impl ModelParams {
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(beta) = self.box_smooth_l1_beta {
            if !(beta.is_finite() && beta > 0.0) {
                return Err(ConfigError::Invalid(format!(
                    "model.box_smooth_l1_beta must be finite and positive, got {beta}"
                )));
            }
        }
        Ok(())
    }

    /// The model for `perception`'s BEV input.
    pub fn model_config(&self, perception: &PerceptionConfig) -> ModelConfig {
        let bev = perception.bev.clone();
        let mut config = match self.preset {
            ModelPreset::Compact => ModelConfig::compact(bev),
            ModelPreset::Paper => ModelConfig::paper(bev),
        };
        if let Some(camera) = &self.camera {
            config.detector = config.detector.with_image(Some(
                ImageStreamConfig::new()
                    .with_input_width_px(camera.input_width_px)
                    .with_input_height_px(camera.input_height_px)
                    .with_base_width(camera.base_width)
                    .with_output_channels(camera.output_channels),
            ));
        }
        config.detector.loss.box_weight = self.box_weight;
        config.detector.loss.box_smooth_l1_beta = self.box_smooth_l1_beta;
        config.prediction_loss.collision_weight = self.collision_weight;
        config
            .with_prediction_weight(self.prediction_weight)
            .with_max_actors_per_sample(self.max_actors_per_sample)
    }
}

/// `train:` section: optimisation, schedule and data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainParams {
    /// Optimiser steps in all (a resumed run continues up to this).
    pub steps: usize,
    pub batch_size: usize,
    /// Peak Adam learning rate.
    pub learning_rate: f64,
    /// Linear warm-up from 0 to the peak over this many steps, then cosine decay.
    pub warmup_steps: usize,
    /// The cosine ends at `learning_rate · final_lr_fraction`.
    pub final_lr_fraction: f64,
    /// Global gradient-norm clip.
    pub grad_clip_norm: f32,
    /// Seeds weight init and batch order.
    pub seed: u64,
    /// Training scenes: the first `train_scenes` seeds of the train split.
    pub train_scenes: u64,
    /// Validation scenes: the first `val_scenes` seeds of the val split.
    pub val_scenes: u64,
    /// Labelled frames simulated in each scene (10 Hz, consecutive).
    pub frames_per_scene: usize,
    /// Which of each training scene's frames are trained on (validation uses all of its).
    pub frame_selection: FrameSelection,
    /// Simulated traffic time before a scene's first frame [s].
    pub scene_warmup_s: f64,
    /// The prediction stage trains on ground-truth boxes for this many steps, then on the
    /// decoded detections (see [`crate::model::network`]).
    pub ground_truth_actor_steps: usize,
    /// A checkpoint every this many steps (and at the end).
    pub checkpoint_every: usize,
    /// What is done to each training example before its step ([`Augmentation`]); nothing by
    /// default.
    pub augment: Augmentation,
    /// The LiDAR and mounting each training scene is simulated with ([`SensorDraw`]); the
    /// simulator's HDL-32E by default.
    pub sensors: SensorDraw,
    /// How the training scenes' vehicle sizes are drawn (validation keeps the simulator's own).
    pub vehicle_sizes: VehicleSizes,
    /// What the training scenes' worlds hold beyond the splits' clutter ([`WorldConfig`];
    /// validation keeps the splits' world).
    pub world: WorldConfig,
    /// A torchvision ResNet-18 `.safetensors` file (ImageNet weights, paper §III-B) the camera
    /// stream's ResNet starts from; `None`: trained from scratch. Needs `model.camera` at
    /// torchvision's widths (`base_width: 64`).
    pub resnet18_safetensors: Option<PathBuf>,
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            steps: 2000,
            batch_size: 2,
            learning_rate: 1e-3,
            warmup_steps: 100,
            final_lr_fraction: 0.05,
            grad_clip_norm: 10.0,
            seed: 0,
            train_scenes: 64,
            val_scenes: 2,
            frames_per_scene: 4,
            frame_selection: FrameSelection::All,
            scene_warmup_s: 20.0,
            ground_truth_actor_steps: 500,
            checkpoint_every: 200,
            augment: Augmentation::default(),
            sensors: SensorDraw::default(),
            vehicle_sizes: VehicleSizes::Uniform,
            world: WorldConfig::default(),
            resnet18_safetensors: None,
        }
    }
}

impl TrainParams {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |what: &str| Err(ConfigError::Invalid(format!("train.{what}")));
        if self.batch_size == 0 || self.batch_size > 64 {
            return bad("batch_size must be in 1..=64");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("learning_rate must be finite and positive");
        }
        if !(0.0..=1.0).contains(&self.final_lr_fraction) {
            return bad("final_lr_fraction must be in [0, 1]");
        }
        if !(self.grad_clip_norm.is_finite() && self.grad_clip_norm > 0.0) {
            return bad("grad_clip_norm must be finite and positive");
        }
        if self.train_scenes == 0 || self.train_scenes > 10_000 {
            return bad("train_scenes must be in 1..=10000");
        }
        if self.val_scenes > 500 {
            return bad("val_scenes must be at most 500");
        }
        if self.frames_per_scene == 0 || self.frames_per_scene > 200 {
            return bad("frames_per_scene must be in 1..=200");
        }
        if !(self.scene_warmup_s.is_finite() && (0.0..=600.0).contains(&self.scene_warmup_s)) {
            return bad("scene_warmup_s must be in [0, 600]");
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every must be positive");
        }
        if let Some(problem) = self.sensors.problem() {
            return bad(&format!("sensors.{problem}"));
        }
        Ok(())
    }

    /// Learning rate at `step`: linear warm-up, then cosine decay to the final fraction.
    pub fn learning_rate_at(&self, step: usize) -> f64 {
        if step < self.warmup_steps {
            return self.learning_rate * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let span = self.steps.saturating_sub(self.warmup_steps).max(1) as f64;
        let progress = ((step - self.warmup_steps) as f64 / span).min(1.0);
        let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress).cos());
        self.learning_rate * (self.final_lr_fraction + (1.0 - self.final_lr_fraction) * cosine)
    }
}

/// The `bev`, `sweeps`, `model` and `train` sections of `params`.
pub fn read_sections(
    params: &RosParams,
) -> Result<(PerceptionConfig, ModelParams, TrainParams), ConfigError> {
    let perception = PerceptionConfig::from_params(params)?;
    let model: ModelParams = params.section("model")?;
    model.validate()?;
    let train: TrainParams = params.section("train")?;
    train.validate()?;
    Ok((perception, model, train))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_l1_beta_must_be_positive() {
        for (value, ok) in [("0.1", true), ("0.0", false), ("-1.0", false)] {
            let mut params = RosParams::default();
            params
                .set_override(&format!("model.box_smooth_l1_beta:={value}"))
                .unwrap();
            assert_eq!(read_sections(&params).is_ok(), ok, "{value}");
        }
    }

    #[test]
    fn the_frame_selection_is_read_by_name() {
        let mut params = RosParams::default();
        params
            .set_override("train.frame_selection:=interact")
            .unwrap();
        params.set_override("train.frames_per_scene:=200").unwrap();
        let (_, _, train) = read_sections(&params).unwrap();
        assert_eq!(train.frame_selection, FrameSelection::Interact);
        assert_eq!(
            train.frames_per_scene, 200,
            "the selector holds 5 s, not the scene"
        );

        params
            .set_override("train.frame_selection:=blocked")
            .unwrap();
        assert!(read_sections(&params).is_err());
    }

    #[test]
    fn a_camera_stream_is_added_to_the_compact_preset_by_its_keys() {
        let mut params = RosParams::default();
        let (perception, model, _) = read_sections(&params).unwrap();
        assert!(model.model_config(&perception).detector.image.is_none());
        params
            .set_override("model.camera.input_width_px:=320")
            .unwrap();
        params.set_override("model.camera.base_width:=16").unwrap();
        let (perception, model, _) = read_sections(&params).unwrap();
        let stream = model.model_config(&perception).detector.image.unwrap();
        assert_eq!(
            (stream.input_hw(), stream.base_width, stream.output_channels),
            ([450, 320], 16, 64),
            "unset keys keep the paper's values"
        );
        params.set_override("model.camera.width_px:=320").unwrap();
        let err = read_sections(&params).unwrap_err().to_string();
        assert!(err.contains("width_px"), "{err}");
    }
}
