//! The smallest real configuration the model tests train in seconds in a debug build.

use interaction_transformer::bev::{BevGeometry, VoxelizerConfig};
use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::model::bev_backbone::BevBackboneConfig;
use interaction_transformer::model::detection_targets::TargetConfig;
use interaction_transformer::model::image_stream::ImageStreamConfig;
use interaction_transformer::model::network::ModelConfig;
use interaction_transformer::model::prediction::{
    InteractionConfig, InteractionTransformerConfig, PredictorConfig, SecondStageConfig,
};
use interaction_transformer::model::DetectorConfig;
use interaction_transformer::train::TrainParams;

/// A 32 × 32-cell BEV: 1.6 m cells over ±25.6 m, two 2 m Z bins, 2 sweeps.
pub fn tiny_perception() -> PerceptionConfig {
    let mut config = PerceptionConfig::default();
    config.bev = VoxelizerConfig {
        grid: BevGeometry {
            x_min_m: -25.6,
            x_max_m: 25.6,
            y_min_m: -25.6,
            y_max_m: 25.6,
            resolution_m: 1.6,
        },
        z_min_m: -0.5,
        z_max_m: 3.5,
        z_bin_m: 2.0,
        max_sweeps: 2,
        ..config.bev
    };
    config
}

/// A two-level backbone with 16 feature channels (positives within 4 m) and the recurrent
/// Interaction Transformer at small widths.
pub fn tiny_model(bev: VoxelizerConfig) -> ModelConfig {
    let detector = DetectorConfig::new(
        BevBackboneConfig::new(bev.channels(), 8, 2, vec![8, 16], vec![1, 1], 4, 16),
        16,
    )
    .with_targets(TargetConfig::new().with_positive_radius_m(4.0));
    let transformer = InteractionTransformerConfig::new(16)
        .with_d_key(8)
        .with_d_feature_branch(8)
        .with_d_relative_branch(8)
        .with_d_hidden(16)
        .with_d_embedding(8);
    let predictor = PredictorConfig::new(16)
        .with_second_stage(Some(SecondStageConfig::new(
            InteractionConfig::Transformer(transformer),
        )))
        .with_d_hidden(16);
    ModelConfig::new(bev, detector, predictor)
}

/// [`tiny_model`] with a camera stream: a ResNet-18 of base width 4 on 64 × 48 px images, an
/// 8-channel FPN, fused into the BEV features.
pub fn tiny_camera_model(bev: VoxelizerConfig) -> ModelConfig {
    let mut config = tiny_model(bev);
    config.detector = config.detector.with_image(Some(
        ImageStreamConfig::new()
            .with_base_width(4)
            .with_output_channels(8)
            .with_input_width_px(64)
            .with_input_height_px(48),
    ));
    config
}

/// `steps` steps of two frames on two one-frame training scenes (one validation scene), the
/// prediction stage on ground-truth boxes for the first `ground_truth_steps`, a checkpoint
/// every `checkpoint_every`.
pub fn tiny_train(steps: usize, ground_truth_steps: usize, checkpoint_every: usize) -> TrainParams {
    TrainParams {
        steps,
        batch_size: 2,
        learning_rate: 3e-3,
        warmup_steps: 2,
        train_scenes: 2,
        val_scenes: 1,
        frames_per_scene: 1,
        scene_warmup_s: 2.0,
        ground_truth_actor_steps: ground_truth_steps,
        checkpoint_every,
        ..TrainParams::default()
    }
}
