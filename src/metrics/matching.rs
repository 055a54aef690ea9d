//! Greedy association of detections to ground truth (paper §IV; as in PASCAL VOC / KITTI):
//! detections in descending score take the unused label they overlap most, each label at most
//! once. Labels with 0 LiDAR points take part in the matching, but a detection that lands on
//! one is ignored rather than counted.

use super::{EvalActor, EvalDetection, EvalRegion, FrameEval};
use crate::boxes::BevBox;

/// What a detection turned out to be at one association IoU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outcome {
    /// Found the observable label with this index in [`RankedFrame::ground_truth`].
    TruePositive {
        label: usize,
    },
    FalsePositive,
    /// Matched a label with 0 LiDAR points: neither a true nor a false positive.
    Ignored,
}

/// One frame inside the evaluation region, detections ranked by score, with the IoU of every
/// overlapping detection–label pair computed once for all thresholds.
pub(super) struct RankedFrame<'a> {
    /// Descending score; equal scores keep their input order.
    pub detections: Vec<&'a EvalDetection>,
    pub ground_truth: Vec<&'a EvalActor>,
    /// Per ranked detection: (label index, IoU > 0) of the labels it overlaps.
    overlaps: Vec<Vec<(usize, f32)>>,
}

impl<'a> RankedFrame<'a> {
    pub fn new(frame: &'a FrameEval, region: &EvalRegion) -> Self {
        Self::keeping(frame, |bbox| region.contains(bbox))
    }

    /// [`Self::new`] with the detections and labels whose box `keep` accepts.
    pub fn keeping(frame: &'a FrameEval, keep: impl Fn(&BevBox) -> bool) -> Self {
        let mut detections: Vec<_> = frame.detections.iter().filter(|d| keep(&d.bbox)).collect();
        detections.sort_by(|a, b| b.score.total_cmp(&a.score));
        let ground_truth: Vec<_> = frame
            .ground_truth
            .iter()
            .filter(|g| keep(&g.bbox))
            .collect();
        // `BevBox::iou` culls pairs whose circumscribed circles are apart before clipping, so
        // the all-pairs loop costs a distance per far pair.
        let overlaps = detections
            .iter()
            .map(|d| {
                ground_truth
                    .iter()
                    .enumerate()
                    .map(|(l, g)| (l, d.bbox.iou(&g.bbox)))
                    .filter(|&(_, iou)| iou > 0.0)
                    .collect()
            })
            .collect();
        Self {
            detections,
            ground_truth,
            overlaps,
        }
    }

    /// Observable labels (at least one LiDAR point).
    pub fn num_observable(&self) -> usize {
        self.ground_truth
            .iter()
            .filter(|g| g.num_lidar_points > 0)
            .count()
    }

    /// The outcome of each ranked detection when a match needs IoU ≥ `min_iou`.
    pub fn match_at(&self, min_iou: f32) -> Vec<Outcome> {
        let mut used = vec![false; self.ground_truth.len()];
        self.overlaps
            .iter()
            .map(|candidates| {
                let best = candidates
                    .iter()
                    .filter(|&&(l, iou)| !used[l] && iou >= min_iou)
                    .fold(None, |best: Option<(usize, f32)>, &(l, iou)| match best {
                        Some((_, b)) if b >= iou => best,
                        _ => Some((l, iou)),
                    });
                match best {
                    None => Outcome::FalsePositive,
                    Some((label, _)) => {
                        used[label] = true;
                        if self.ground_truth[label].num_lidar_points == 0 {
                            Outcome::Ignored
                        } else {
                            Outcome::TruePositive { label }
                        }
                    }
                }
            })
            .collect()
    }
}

/// One detection of the split, placed in the split-wide ranking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RankedDetection {
    pub score: f32,
    pub outcome: Outcome,
}

/// All detections of the split with their outcomes (from [`RankedFrame::match_at`], one list
/// per frame), by descending score; ties stay in frame order, then in-frame rank.
pub(super) fn rank_split(
    frames: &[RankedFrame],
    outcomes: &[Vec<Outcome>],
) -> Vec<RankedDetection> {
    let mut ranked: Vec<_> = frames
        .iter()
        .zip(outcomes)
        .flat_map(|(f, outcomes)| {
            f.detections
                .iter()
                .zip(outcomes)
                .map(|(d, &outcome)| RankedDetection {
                    score: d.score,
                    outcome,
                })
        })
        .collect();
    ranked.sort_by(|a, b| b.score.total_cmp(&a.score));
    ranked
}

/// End (exclusive) of each run of equal scores in a ranking: the only places a score
/// threshold can cut it.
pub(super) fn tie_group_ends(ranked: &[RankedDetection]) -> impl Iterator<Item = usize> + '_ {
    (1..=ranked.len())
        .filter(|&end| end == ranked.len() || ranked[end].score != ranked[end - 1].score)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::boxes::BevBox;

    pub fn car(x_m: f32, y_m: f32) -> BevBox {
        BevBox::new(x_m, y_m, 4.0, 2.0, 0.0)
    }

    pub fn det(bbox: BevBox, score: f32) -> EvalDetection {
        EvalDetection {
            bbox,
            score,
            class: None,
            future: vec![],
        }
    }

    pub fn label(bbox: BevBox, num_lidar_points: u32) -> EvalActor {
        EvalActor {
            track_id: 0,
            bbox,
            class: None,
            num_lidar_points,
            future: vec![],
        }
    }

    #[test]
    fn higher_score_takes_the_label_and_duplicates_are_false_positives() {
        let frame = FrameEval {
            // Shifted 1 m along the length: IoU 3/5 = 0.6 for the low score, exact for the high.
            detections: vec![det(car(11.0, 0.0), 0.4), det(car(10.0, 0.0), 0.9)],
            ground_truth: vec![label(car(10.0, 0.0), 5)],
        };
        let ranked = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        assert_eq!(ranked.detections[0].score, 0.9);
        assert_eq!(
            ranked.match_at(0.5),
            [Outcome::TruePositive { label: 0 }, Outcome::FalsePositive]
        );
    }

    #[test]
    fn a_detection_takes_the_label_it_overlaps_most_and_respects_the_threshold() {
        let frame = FrameEval {
            detections: vec![det(car(10.0, 0.0), 0.9)],
            ground_truth: vec![label(car(12.0, 0.0), 5), label(car(10.5, 0.0), 5)],
        };
        let ranked = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        assert_eq!(ranked.match_at(0.5), [Outcome::TruePositive { label: 1 }]);
        // IoU with the nearer label is 3.5/4.5 ≈ 0.78: not enough at 0.8.
        assert_eq!(ranked.match_at(0.8), [Outcome::FalsePositive]);
    }

    #[test]
    fn labels_without_points_absorb_one_detection() {
        let frame = FrameEval {
            detections: vec![det(car(10.0, 0.0), 0.9), det(car(10.2, 0.0), 0.8)],
            ground_truth: vec![label(car(10.0, 0.0), 0)],
        };
        let ranked = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        assert_eq!(ranked.num_observable(), 0);
        assert_eq!(
            ranked.match_at(0.5),
            [Outcome::Ignored, Outcome::FalsePositive]
        );
    }

    #[test]
    fn region_drops_detections_and_labels_outside() {
        let frame = FrameEval {
            detections: vec![det(car(-20.0, 0.0), 0.9), det(car(60.0, 0.0), 0.8)],
            ground_truth: vec![label(car(-20.0, 0.0), 3), label(car(60.0, 0.0), 3)],
        };
        let around = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        assert_eq!((around.detections.len(), around.ground_truth.len()), (1, 1));
        assert_eq!(around.detections[0].bbox.x_m, -20.0);
        let front = RankedFrame::new(&frame, &EvalRegion::ATG4D);
        assert_eq!(front.detections[0].bbox.x_m, 60.0);
        assert_eq!(front.ground_truth[0].bbox.x_m, 60.0);
    }

    #[test]
    fn tie_groups_end_where_the_score_changes() {
        let r = |score| RankedDetection {
            score,
            outcome: Outcome::FalsePositive,
        };
        let ranked = [r(0.9), r(0.5), r(0.5), r(0.2)];
        assert_eq!(tie_group_ends(&ranked).collect::<Vec<_>>(), [1, 3, 4]);
    }
}
