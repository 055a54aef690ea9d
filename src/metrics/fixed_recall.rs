//! Prediction metrics at a fixed detection recall (paper §IV: "For a fair comparison between
//! models with different detections, we compute ADE, FDE, and TCR at a fixed 70% and 90%
//! recall rates (with 0.1 IoU threshold)").
//!
//! The score threshold is the highest one whose kept detections (score ≥ threshold, all
//! frames) reach the recall (up to 10⁻⁶, so that 0.6 of 60 000 labels needs 36 000 despite
//! 0.6 being a little above 3/5 in `f32`); equal scores are kept or dropped together. Displacements are
//! measured on the kept true positives against the label they matched, pooled over every
//! (actor, step) pair with an observed label waypoint (unobserved steps are skipped, and FDE
//! skips actors whose last step is unobserved). TCR counts all kept detections, whether true,
//! false or ignored, since it rates the predicted futures among themselves.
//!
//! Beside each TCR goes the same rate with every kept true positive moved along its label's
//! true future (our diagnostic, not the paper's): the collisions that remain come from the
//! detections themselves (false and ignored ones, boxes too long or too wide for the gaps
//! between vehicles): what perfect futures would score on these boxes. It is not a lower
//! bound — predicted futures can keep boxes apart that their true paths, with the detection's
//! size and position errors, would overlap.

use super::collision::colliding_actors;
use super::matching::{tie_group_ends, Outcome, RankedDetection, RankedFrame};
use super::report::{AtRecall, CollisionRate, Displacement, RecallMetrics};
use super::{DisplacementMetric, EvalActor, EvalDetection, RecallProtocol};
use rayon::prelude::*;

/// One split at one association IoU: frames, their outcomes and the split-wide ranking.
pub(super) struct Association<'s, 'f> {
    pub frames: &'s [RankedFrame<'f>],
    pub outcomes: &'s [Vec<Outcome>],
    pub ranked: &'s [RankedDetection],
    pub num_labels: usize,
}

/// The metrics of `protocol` at `target_recall` in (0, 1].
pub(super) fn at_recall(
    split: &Association,
    target_recall: f32,
    protocol: &RecallProtocol,
    future_step_s: f32,
) -> AtRecall {
    if split.num_labels == 0 {
        return AtRecall::NoGroundTruth;
    }
    let needed = ((f64::from(target_recall) - 1e-6) * split.num_labels as f64).ceil() as usize;
    let mut true_positives = 0;
    let mut cut = None;
    let mut start = 0;
    for end in tie_group_ends(split.ranked) {
        true_positives += split.ranked[start..end]
            .iter()
            .filter(|r| matches!(r.outcome, Outcome::TruePositive { .. }))
            .count();
        start = end;
        if true_positives >= needed {
            cut = Some(end);
            break;
        }
    }
    let Some(end) = cut else {
        return AtRecall::Unreachable {
            max_recall: true_positives as f32 / split.num_labels as f32,
        };
    };
    let score_threshold = split.ranked[end - 1].score;
    let tally = split
        .frames
        .par_iter()
        .zip(split.outcomes)
        .map(|(frame, outcomes)| {
            tally_frame(frame, outcomes, score_threshold, protocol, future_step_s)
        })
        .reduce(|| Tally::new(protocol), Tally::sum);
    RecallMetrics {
        score_threshold,
        recall: true_positives as f32 / split.num_labels as f32,
        kept_detections: tally.kept,
        true_positives,
        displacement: protocol
            .displacements
            .iter()
            .zip(&tally.error_sums_m)
            .map(|(&metric, &(sum_m, count))| Displacement {
                metric,
                cm: (count > 0).then(|| (100.0 * sum_m / count as f64) as f32),
            })
            .collect(),
        collision: protocol
            .collision_ious
            .iter()
            .zip(tally.colliding.iter().zip(&tally.colliding_true_futures))
            .map(|(&iou, (&colliding, &colliding_true))| CollisionRate {
                iou,
                rate: colliding as f32 / tally.kept as f32,
                rate_with_true_futures: colliding_true as f32 / tally.kept as f32,
            })
            .collect(),
    }
    .into()
}

/// Sums over frames: per displacement metric (Σ error [m], count), per collision IoU the
/// colliding actors (with predicted and with true futures), and the kept detections.
struct Tally {
    error_sums_m: Vec<(f64, usize)>,
    colliding: Vec<usize>,
    colliding_true_futures: Vec<usize>,
    kept: usize,
}

impl Tally {
    fn new(protocol: &RecallProtocol) -> Self {
        Self {
            error_sums_m: vec![(0.0, 0); protocol.displacements.len()],
            colliding: vec![0; protocol.collision_ious.len()],
            colliding_true_futures: vec![0; protocol.collision_ious.len()],
            kept: 0,
        }
    }

    fn sum(mut self, other: Self) -> Self {
        for (a, b) in self.error_sums_m.iter_mut().zip(other.error_sums_m) {
            *a = (a.0 + b.0, a.1 + b.1);
        }
        let colliding = self.colliding.iter_mut().zip(other.colliding);
        let colliding_true =
            (self.colliding_true_futures.iter_mut()).zip(other.colliding_true_futures);
        for (a, b) in colliding.chain(colliding_true) {
            *a += b;
        }
        self.kept += other.kept;
        self
    }
}

fn tally_frame(
    frame: &RankedFrame,
    outcomes: &[Outcome],
    score_threshold: f32,
    protocol: &RecallProtocol,
    future_step_s: f32,
) -> Tally {
    let mut tally = Tally::new(protocol);
    let kept = frame
        .detections
        .partition_point(|d| d.score >= score_threshold);
    let kept_detections = &frame.detections[..kept];
    tally.kept = kept;
    tally.colliding = colliding_actors(kept_detections, &protocol.collision_ious);
    let true_futures = with_true_futures(kept_detections, outcomes, &frame.ground_truth);
    let true_futures: Vec<_> = true_futures.iter().collect();
    tally.colliding_true_futures = colliding_actors(&true_futures, &protocol.collision_ious);
    for (detection, outcome) in kept_detections.iter().zip(outcomes) {
        let Outcome::TruePositive { label } = *outcome else {
            continue;
        };
        let truth = frame.ground_truth[label];
        for (&metric, sum) in protocol.displacements.iter().zip(&mut tally.error_sums_m) {
            for error_m in errors_m(metric, detection, truth, future_step_s) {
                *sum = (sum.0 + f64::from(error_m), sum.1 + 1);
            }
        }
    }
    tally
}

/// `kept` with each true positive's waypoints replaced by its label's, where the label was
/// observed: the futures a perfect prediction stage would give these detections.
fn with_true_futures(
    kept: &[&EvalDetection],
    outcomes: &[Outcome],
    ground_truth: &[&EvalActor],
) -> Vec<EvalDetection> {
    kept.iter()
        .zip(outcomes)
        .map(|(&detection, outcome)| {
            let mut detection = detection.clone();
            if let Outcome::TruePositive { label } = *outcome {
                for (waypoint, truth) in
                    detection.future.iter_mut().zip(&ground_truth[label].future)
                {
                    if let Some(truth) = truth {
                        *waypoint = *truth;
                    }
                }
            }
            detection
        })
        .collect()
}

/// The centre errors [m] that `metric` averages for one true positive.
fn errors_m(
    metric: DisplacementMetric,
    detection: &EvalDetection,
    truth: &EvalActor,
    future_step_s: f32,
) -> Vec<f32> {
    let error_at = |step: usize| {
        let [x_m, y_m, _] = *detection.future.get(step)?;
        let [true_x_m, true_y_m, _] = (*truth.future.get(step)?)?;
        Some((x_m - true_x_m).hypot(y_m - true_y_m))
    };
    let horizon = detection.future.len();
    match metric {
        DisplacementMetric::Ade => (0..horizon).filter_map(error_at).collect(),
        DisplacementMetric::Fde => horizon
            .checked_sub(1)
            .and_then(error_at)
            .into_iter()
            .collect(),
        DisplacementMetric::L2At { t_s } => match (t_s / future_step_s).round() as usize {
            0 => {
                let (d, t) = (&detection.bbox, &truth.bbox);
                vec![(d.x_m - t.x_m).hypot(d.y_m - t.y_m)]
            }
            steps => error_at(steps - 1).into_iter().collect(),
        },
    }
}
