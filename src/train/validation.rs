//! The per-epoch check: losses on held-out scenes (prediction on ground-truth boxes, so epochs
//! compare) and a plain detection recall/precision at IoU 0.5. The benchmark metrics live in
//! their own module; this only tells whether training is going anywhere.

use std::fmt;

use burn::tensor::Device;

use super::TrainError;
use crate::dataset::{stack_fused, Example};
use crate::model::network::{ActorSource, InteractionTransformerNet};
use crate::model::PlannedCameras;

/// IoU at which a detection finds a label.
const MATCH_IOU: f32 = 0.5;

/// Validation of one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidationReport {
    /// Mean over batches.
    pub detection_loss: f32,
    pub prediction_loss: f32,
    /// Found labels / labels.
    pub recall: f32,
    /// Detections that found a label / detections.
    pub precision: f32,
}

impl fmt::Display for ValidationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "val detection {:.3}, prediction {:.3}, recall@0.5 {:.3}, precision@0.5 {:.3}",
            self.detection_loss, self.prediction_loss, self.recall, self.precision
        )
    }
}

/// Validates the inference `model` on `examples` in batches of `batch_size` on `device`.
pub fn validate(
    model: &InteractionTransformerNet,
    examples: &[Example],
    batch_size: usize,
    device: &Device,
) -> Result<ValidationReport, TrainError> {
    let (mut detection_loss, mut prediction_loss, mut batches) = (0.0, 0.0, 0usize);
    let (mut labels, mut detections, mut matched) = (0usize, 0usize, 0usize);
    let refs: Vec<&Example> = examples.iter().collect();
    for chunk in refs.chunks(batch_size.max(1)) {
        let (batch, planned) = stack_fused(chunk, model, device, |_, _, _| {})?;
        let cameras = planned.as_ref().map(PlannedCameras::batch);
        let loss = model.forward_train_fused(
            batch.bev.clone(),
            &batch.labels,
            ActorSource::GroundTruth,
            cameras,
        )?;
        detection_loss += loss.detection.total.into_scalar::<f32>();
        prediction_loss += loss.prediction.total.into_scalar::<f32>();
        batches += 1;
        let (_, found) = model.detect_fused(batch.bev, cameras)?;
        for (b, truth) in batch.labels.iter().enumerate() {
            let mut taken = vec![false; truth.len()];
            labels += truth.len();
            // Detections arrive best first: each takes the best free label above the IoU.
            for d in found.iter().filter(|d| d.batch == b) {
                detections += 1;
                let best = truth
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !taken[*i])
                    .map(|(i, l)| (i, d.bbox.iou(&l.bbox)))
                    .filter(|&(_, iou)| iou >= MATCH_IOU)
                    .max_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((i, _)) = best {
                    taken[i] = true;
                    matched += 1;
                }
            }
        }
    }
    let ratio = |num: usize, den: usize| {
        if den == 0 {
            0.0
        } else {
            num as f32 / den as f32
        }
    };
    Ok(ValidationReport {
        detection_loss: detection_loss / batches.max(1) as f32,
        prediction_loss: prediction_loss / batches.max(1) as f32,
        recall: ratio(matched, labels),
        precision: ratio(matched, detections),
    })
}
