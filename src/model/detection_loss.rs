//! Detection loss (paper §III-E): "the weighted sum of three losses: object classification
//! loss, ℓ2 loss for the box regression, and orientation classification loss for the
//! orientation flip". Classification uses online hard negative mining: all positives and only
//! the `negative_ratio × positives` negatives with the largest loss. Regression and the flip
//! loss are over positives only. Every term is divided by the number of positives (at least 1).
//! All on the device, no loop over cells.

use burn::config::Config;
use burn::tensor::Tensor;

use super::detection_head::channel;
use super::detection_targets::TargetTensors;

/// Binary cross-entropy of `logits` against soft `targets` in [0, 1], elementwise, in the
/// overflow-free form `max(x, 0) − x·t + ln(1 + e^(−|x|))`.
pub fn bce_with_logits<const D: usize>(logits: Tensor<D>, targets: Tensor<D>) -> Tensor<D> {
    logits.clone().clamp_min(0.0) - logits.clone() * targets + logits.abs().neg().exp().log1p()
}

/// Sum of the `keep` largest entries of `losses` `[N]` (0 for `keep` = 0). The selection is
/// made on detached values, the gradient flows through the kept entries only.
pub fn sum_of_largest(losses: Tensor<1>, keep: usize) -> Tensor<1> {
    if keep == 0 {
        return losses.zeros_like().sum();
    }
    if keep >= losses.dims()[0] {
        return losses.sum();
    }
    let indices = losses.clone().detach().argtopk(keep, 0); // [keep]
    losses.select(0, indices).sum() // [1]
}

/// Huber loss of `error` elementwise: ½ e² / β below `beta`, |e| − ½ β above, in the
/// mask-free form ½ m² / β + (|e| − m) with m = min(|e|, β).
pub fn smooth_l1<const D: usize>(error: Tensor<D>, beta: f32) -> Tensor<D> {
    let magnitude = error.abs();
    let quadratic = magnitude.clone().clamp_max(beta);
    quadratic.clone().square() * (0.5 / beta) + (magnitude - quadratic)
}

#[derive(Config, Debug, PartialEq)]
pub struct DetectionLossConfig {
    /// Hard negatives kept per positive.
    #[config(default = 3.0)]
    pub negative_ratio: f32,
    /// Hard negatives kept at least (so a batch without actors still teaches "nothing here").
    #[config(default = 16)]
    pub min_negatives: usize,
    #[config(default = 1.0)]
    pub classification_weight: f32,
    #[config(default = 1.0)]
    pub box_weight: f32,
    /// The box regression per target: the paper's ℓ2 with `None`; with `Some(β)` the smooth
    /// ℓ1 (Huber) loss of PIXOR and PointPillars, quadratic below β and linear above, so the
    /// large offsets of cells far from a centre pull less and a small error keeps its pull.
    #[config(default = "None")]
    pub box_smooth_l1_beta: Option<f32>,
    #[config(default = 1.0)]
    pub flip_weight: f32,
}

/// The loss and its parts, each `[1]`.
#[derive(Debug, Clone)]
pub struct DetectionLoss {
    pub total: Tensor<1>,
    pub classification: Tensor<1>,
    pub box_regression: Tensor<1>,
    pub orientation_flip: Tensor<1>,
}

impl DetectionLossConfig {
    /// Negatives kept out of `negatives` for `positives`.
    pub fn negatives_kept(&self, positives: usize, negatives: usize) -> usize {
        let by_ratio = (self.negative_ratio.max(0.0) * positives as f32).ceil() as usize;
        by_ratio.max(self.min_negatives).min(negatives)
    }

    /// Loss of the head output `[B, 8, H, W]` against `targets` on the same feature map.
    pub fn loss(&self, head_output: Tensor<4>, targets: &TargetTensors) -> DetectionLoss {
        let [batch, _, rows, cols] = head_output.dims();
        let cells = batch * rows * cols;
        let positive = targets.positive.clone(); // [B, 1, H, W]
        let normalizer = targets.positives.max(1) as f32;

        let score = head_output.clone().narrow(1, channel::SCORE, 1); // [B, 1, H, W]
        let score_loss = bce_with_logits(score, positive.clone()); // [B, 1, H, W]
        let positive_sum = (score_loss.clone() * positive.clone()).sum(); // [1]
        let negative_losses = (score_loss * (positive.clone().neg() + 1.0)).reshape([cells]);
        let keep = self.negatives_kept(targets.positives, cells - targets.positives);
        let classification = (positive_sum + sum_of_largest(negative_losses, keep)) / normalizer;

        let boxes = head_output.clone().narrow(1, channel::DX, 6); // [B, 6, H, W]
        let box_targets = targets.boxes.clone().narrow(1, 0, 6); // [B, 6, H, W]
        let error = boxes - box_targets;
        let per_target = match self.box_smooth_l1_beta {
            None => error.square(),
            Some(beta) => smooth_l1(error, beta),
        };
        let box_regression = (per_target * positive.clone()).sum() / normalizer;

        let flip = head_output.narrow(1, channel::FLIP, 1); // [B, 1, H, W]
        let flip_target = targets.boxes.clone().narrow(1, 6, 1); // [B, 1, H, W]
        let orientation_flip = (bce_with_logits(flip, flip_target) * positive).sum() / normalizer;

        let total = classification.clone() * self.classification_weight
            + box_regression.clone() * self.box_weight
            + orientation_flip.clone() * self.flip_weight;
        DetectionLoss {
            total,
            classification,
            box_regression,
            orientation_flip,
        }
    }
}
