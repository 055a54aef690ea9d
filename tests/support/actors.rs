//! Boxes, labels and detections the model tests build by the dozen.

use interaction_transformer::boxes::BevBox;
use interaction_transformer::model::{ActorLabel, Detection};

/// A label standing still at `bbox` for the six future steps.
pub fn label(bbox: BevBox) -> ActorLabel {
    ActorLabel {
        bbox,
        class: None,
        future: vec![[bbox.x_m, bbox.y_m, bbox.yaw_rad]; 6],
        future_valid: vec![true; 6],
    }
}

/// A 4.5 m × 2 m car detected with score 0.9 in sample `batch`.
pub fn car_detection(batch: usize, x_m: f32, y_m: f32, yaw_rad: f32) -> Detection {
    Detection {
        batch,
        score: 0.9,
        bbox: BevBox::new(x_m, y_m, 4.5, 2.0, yaw_rad),
    }
}
