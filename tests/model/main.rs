//! The detector and the Interaction Transformer: shapes, losses, training steps, the whole
//! network's training loop, the split metrics and the frozen-detector ablation.

#[path = "../support/mod.rs"]
mod support;

mod ablation;
mod camera_fusion;
mod convolution;
mod detector;
mod detector_training;
mod metrics_split;
mod prediction;
mod prediction_loss;
mod prediction_training;
mod train_network;
