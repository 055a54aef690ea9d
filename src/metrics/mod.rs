//! The paper's evaluation (§IV "Evaluation Metrics"): detection AP, ADE / FDE / L2 of the
//! predicted centres and the trajectory collision rate (TCR) at a fixed detection recall.
//!
//! Frames are accumulated with [`Evaluator::add`]; [`Evaluator::report`] matches detections to
//! ground truth across all frames of a split and gives a [`Report`] that prints in the layout
//! of the paper's Tables I and II and serialises to JSON. Only vehicles are evaluated: callers
//! pass vehicle detections and vehicle labels. Everything in one frame shares one frame of
//! reference, `base_link` of the sweep, so the [`EvalRegion`] is around the ego origin.

mod average_precision;
mod breakdown;
mod collision;
mod error;
mod fixed_recall;
mod localization;
mod matching;
mod report;
mod sensor_figures;
pub mod tracking;

pub use breakdown::{
    Breakdown, BreakdownConfig, BreakdownReport, LabelledFrame, LabelledObject, OperatingPoint,
    RangeRecall, RecallCell,
};
pub(crate) use collision::worst_future_iou;
pub use error::MetricsError;
pub use localization::{BoxComponent, ComponentError, LocalizationReport};
pub use report::{
    ApAtIou, AtRecall, ClassAp, CollisionRate, Displacement, ProtocolReport, RecallMetrics,
    RecallReport, Report,
};
pub use sensor_figures::{RangeFigures, SensorFigures, SensorFiguresReport};

use crate::boxes::{BevBox, VehicleClass};
use crate::model::labels::FUTURE_STEP_S;
use serde::{Deserialize, Serialize};

/// A frame may hold at most this many detections and as many ground-truth actors.
pub const MAX_ACTORS_PER_FRAME: usize = 4096;
/// A trajectory may hold at most this many future waypoints.
pub const MAX_FUTURE_STEPS: usize = 64;

/// One detected vehicle and its predicted future, in the frame's `base_link`.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalDetection {
    pub bbox: BevBox,
    /// Confidence; detections are ranked by it (higher first).
    pub score: f32,
    /// The most probable class (per-class AP ranks it by `score`); `None` without a
    /// classification head.
    pub class: Option<VehicleClass>,
    /// Predicted (x_m, y_m, yaw_rad) at each future step (one step every
    /// [`EvalConfig::future_step_s`]); the box keeps its size along it.
    pub future: Vec<[f32; 3]>,
}

/// One ground-truth vehicle and where it went, in the frame's `base_link`.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalActor {
    /// The label's track, the same in every frame of its scene (tracking metrics match by it).
    pub track_id: u32,
    pub bbox: BevBox,
    /// `None` where the labels give no vehicle class.
    pub class: Option<VehicleClass>,
    /// LiDAR points inside the box. With 0 the actor is unobservable and ignored (paper §IV:
    /// "We ignore object labels that are not observable by the LiDAR").
    pub num_lidar_points: u32,
    /// True (x_m, y_m, yaw_rad) at each future step; `None` where the actor was not observed.
    pub future: Vec<Option<[f32; 3]>>,
}

/// Detections and ground truth of one sweep.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameEval {
    pub detections: Vec<EvalDetection>,
    pub ground_truth: Vec<EvalActor>,
}

/// Where actors are evaluated; a detection or label counts only if its centre lies inside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum EvalRegion {
    /// Centre within `radius_m` of the ego (nuScenes: "the official evaluation range, which is
    /// 50m around the ego-car").
    AroundEgo { radius_m: f32 },
    /// Centre ahead of the ego (x ≥ 0) and within `range_m` of it (ATG4D: "the front region
    /// of the ego-car within a 100m range").
    Front { range_m: f32 },
}

impl EvalRegion {
    pub const NUSCENES: Self = Self::AroundEgo { radius_m: 50.0 };
    pub const ATG4D: Self = Self::Front { range_m: 100.0 };

    fn contains(&self, bbox: &BevBox) -> bool {
        let distance_m = bbox.x_m.hypot(bbox.y_m);
        match *self {
            Self::AroundEgo { radius_m } => distance_m <= radius_m,
            Self::Front { range_m } => bbox.x_m >= 0.0 && distance_m <= range_m,
        }
    }
}

/// A displacement error between predicted and true centres, averaged over the true positives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DisplacementMetric {
    /// "The mean of ℓ2 distances between the predicted future trajectory and the ground-truth
    /// trajectory at all time steps within the prediction horizon."
    Ade,
    /// "The ℓ2 distance between the predicted and ground-truth trajectories at the end of the
    /// prediction horizon."
    Fde,
    /// The ℓ2 distance of the centre `t_s` seconds ahead (0 s: the detected box itself), as in
    /// the nuScenes table ("L2 error of actor's center, at 0s, 1s, and 3s").
    L2At { t_s: f32 },
}

/// One fixed-recall evaluation: associate at `association_iou`, lower the score threshold
/// until each of `recalls` is reached, then measure the kept detections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecallProtocol {
    /// Shown above the table.
    pub title: String,
    /// Minimum oriented BEV IoU for a detection to count as finding a label.
    pub association_iou: f32,
    /// Target recalls in (0, 1].
    pub recalls: Vec<f32>,
    pub displacements: Vec<DisplacementMetric>,
    /// A pair of kept detections collides when their boxes overlap by more than this IoU at
    /// some future step.
    pub collision_ious: Vec<f32>,
}

impl RecallProtocol {
    /// Paper Table I: "ADE, FDE, and TCR at a fixed 70% and 90% recall rates (with 0.1 IoU
    /// threshold)"; collision is "> 0.05 IoU", and 0.1 IoU as in the nuScenes table.
    pub fn table_i() -> Self {
        Self {
            title: "ADE / FDE / TCR at fixed recall (association IoU 0.1)".into(),
            association_iou: 0.1,
            recalls: vec![0.7, 0.9],
            displacements: vec![DisplacementMetric::Ade, DisplacementMetric::Fde],
            collision_ious: vec![0.05, 0.1],
        }
    }

    /// Paper Table II (nuScenes, after SpAGNN): L2 at 0, 1 and 3 s and TCR at IoU 0.1, at
    /// recall 60 % and 80 % with association IoU 0.5.
    pub fn table_ii() -> Self {
        Self {
            title: "L2 / TCR at fixed recall (association IoU 0.5)".into(),
            association_iou: 0.5,
            recalls: vec![0.6, 0.8],
            displacements: [0.0, 1.0, 3.0]
                .map(|t_s| DisplacementMetric::L2At { t_s })
                .to_vec(),
            collision_ious: vec![0.1],
        }
    }
}

/// What to compute; [`Default`] is the paper's nuScenes setting with both tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    pub region: EvalRegion,
    /// IoU thresholds of detection AP ("we compute AP at 0.5 and 0.7 IoUs").
    pub ap_ious: Vec<f32>,
    /// Time between future waypoints [s].
    pub future_step_s: f32,
    pub protocols: Vec<RecallProtocol>,
    /// Edges of the distance bands [m] (from the ego's origin, increasing) AP is also given in,
    /// `[from, to)` each, inside the region: where LiDAR is dense and where it is sparse,
    /// which the camera's worth depends on (§IV). Empty: no bands.
    #[serde(default)]
    pub ap_range_edges_m: Vec<f32>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            region: EvalRegion::NUSCENES,
            ap_ious: vec![0.5, 0.7],
            future_step_s: FUTURE_STEP_S,
            protocols: vec![RecallProtocol::table_i(), RecallProtocol::table_ii()],
            ap_range_edges_m: vec![0.0, 30.0, 50.0],
        }
    }
}

impl EvalConfig {
    fn validate(&self) -> Result<(), MetricsError> {
        let bad = |what: String| Err(MetricsError::InvalidConfig(what));
        let unit = |v: f32| v > 0.0 && v <= 1.0;
        let size_ok = match self.region {
            EvalRegion::AroundEgo { radius_m: r } | EvalRegion::Front { range_m: r } => r > 0.0,
        };
        if !size_ok {
            return bad(format!(
                "region {:?} must have a positive size",
                self.region
            ));
        }
        if let Some(iou) = self.ap_ious.iter().find(|&&v| !unit(v)) {
            return bad(format!("AP IoU {iou} is outside (0, 1]"));
        }
        let edges = &self.ap_range_edges_m;
        let increasing = edges.windows(2).all(|band| band[0] < band[1]);
        if edges.len() == 1 || !increasing || edges.iter().any(|e| !(e.is_finite() && *e >= 0.0)) {
            return bad(format!(
                "AP range edges {edges:?} must be none, or two or more increasing distances ≥ 0"
            ));
        }
        if !(self.future_step_s > 0.0 && self.future_step_s.is_finite()) {
            return bad(format!(
                "future step {} s must be positive",
                self.future_step_s
            ));
        }
        for p in &self.protocols {
            let ious = std::iter::once(&p.association_iou).chain(&p.collision_ious);
            if let Some(iou) = ious.clone().find(|&&v| !unit(v)) {
                return bad(format!("{}: IoU {iou} is outside (0, 1]", p.title));
            }
            if let Some(r) = p.recalls.iter().find(|&&v| !unit(v)) {
                return bad(format!("{}: recall {r} is outside (0, 1]", p.title));
            }
            for d in &p.displacements {
                if let DisplacementMetric::L2At { t_s } = *d {
                    let steps = t_s / self.future_step_s;
                    if !(t_s >= 0.0 && (steps - steps.round()).abs() < 1e-3) {
                        return bad(format!(
                            "{}: L2 at {t_s} s is not a whole number of {} s steps",
                            p.title, self.future_step_s
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Accumulates the frames of a split; all matching happens in [`Evaluator::report`].
#[derive(Debug, Clone, Default)]
pub struct Evaluator {
    frames: Vec<FrameEval>,
    /// Future steps of every trajectory, fixed by the first frame that has one.
    horizon_steps: Option<usize>,
}

impl Evaluator {
    /// Adds one frame after checking it: finite boxes, scores and waypoints, bounded counts
    /// and one horizon for every trajectory of the split.
    pub fn add(&mut self, frame: FrameEval) -> Result<(), MetricsError> {
        let index = self.frames.len();
        for (what, count) in [
            ("detections", frame.detections.len()),
            ("ground-truth actors", frame.ground_truth.len()),
        ] {
            if count > MAX_ACTORS_PER_FRAME {
                return Err(MetricsError::TooMany {
                    frame: index,
                    what,
                    count,
                    max: MAX_ACTORS_PER_FRAME,
                });
            }
        }
        let mut horizon = self.horizon_steps;
        let mut check =
            |what: &'static str, i: usize, bbox: &BevBox, steps: usize, finite: bool| {
                let invalid = |problem| MetricsError::InvalidActor {
                    frame: index,
                    what,
                    index: i,
                    problem,
                };
                let b = bbox;
                if ![b.x_m, b.y_m, b.yaw_rad, b.length_m, b.width_m]
                    .iter()
                    .all(|v| v.is_finite())
                {
                    return Err(invalid("box has a non-finite value"));
                }
                if b.length_m < 0.0 || b.width_m < 0.0 {
                    return Err(invalid("box has a negative size"));
                }
                if !finite {
                    return Err(invalid("non-finite score or future waypoint"));
                }
                if steps > MAX_FUTURE_STEPS {
                    return Err(invalid("more future steps than MAX_FUTURE_STEPS"));
                }
                match *horizon.get_or_insert(steps) {
                    expected if expected != steps => Err(MetricsError::HorizonMismatch {
                        frame: index,
                        what,
                        index: i,
                        got: steps,
                        expected,
                    }),
                    _ => Ok(()),
                }
            };
        let finite = |w: &[f32; 3]| w.iter().all(|v| v.is_finite());
        for (i, d) in frame.detections.iter().enumerate() {
            let ok = d.score.is_finite() && d.future.iter().all(finite);
            check("detection", i, &d.bbox, d.future.len(), ok)?;
        }
        for (i, g) in frame.ground_truth.iter().enumerate() {
            let ok = g.future.iter().flatten().all(finite);
            check("ground-truth actor", i, &g.bbox, g.future.len(), ok)?;
        }
        self.horizon_steps = horizon;
        self.frames.push(frame);
        Ok(())
    }

    /// Evaluates every frame added so far.
    pub fn report(&self, config: &EvalConfig) -> Result<Report, MetricsError> {
        config.validate()?;
        Ok(report::evaluate(&self.frames, config))
    }
}

#[cfg(test)]
mod tests {
    use super::matching::tests::{car, det, label};
    use super::*;

    fn moving(bbox: BevBox, score: f32, future: &[[f32; 2]]) -> EvalDetection {
        EvalDetection {
            future: future.iter().map(|&[x, y]| [x, y, 0.0]).collect(),
            ..det(bbox, score)
        }
    }

    fn observed(bbox: BevBox, points: u32, future: &[Option<[f32; 2]>]) -> EvalActor {
        EvalActor {
            future: future.iter().map(|w| w.map(|[x, y]| [x, y, 0.0])).collect(),
            ..label(bbox, points)
        }
    }

    fn protocol(association_iou: f32, recalls: &[f32]) -> RecallProtocol {
        RecallProtocol {
            title: "test".into(),
            association_iou,
            recalls: recalls.to_vec(),
            displacements: [0.0, 0.5, 1.0, 3.0]
                .map(|t_s| DisplacementMetric::L2At { t_s })
                .into_iter()
                .chain([DisplacementMetric::Ade, DisplacementMetric::Fde])
                .collect(),
            collision_ious: vec![0.05],
        }
    }

    fn config(protocols: Vec<RecallProtocol>) -> EvalConfig {
        EvalConfig {
            protocols,
            ..EvalConfig::default()
        }
    }

    fn evaluate(frames: Vec<FrameEval>, config: &EvalConfig) -> Report {
        let mut evaluator = Evaluator::default();
        for frame in frames {
            evaluator.add(frame).unwrap();
        }
        evaluator.report(config).unwrap()
    }

    fn reached(report: &Report, protocol: usize, recall: usize) -> &RecallMetrics {
        match &report.protocols[protocol].recalls[recall].result {
            AtRecall::Reached(m) => m,
            other => panic!("recall not reached: {other:?}"),
        }
    }

    fn close(a: Option<f32>, b: f32) -> bool {
        a.is_some_and(|a| (a - b).abs() < 1e-3)
    }

    /// Two observable labels, one without points (at x = 30 m), a false positive behind the
    /// ego; horizon 2 steps of 0.5 s.
    fn scene() -> FrameEval {
        FrameEval {
            detections: vec![
                moving(car(10.0, 0.0), 0.9, &[[11.0, 0.3], [12.0, 0.4]]),
                moving(car(10.5, 10.0), 0.6, &[[11.0, 10.6], [20.0, 20.0]]),
                moving(car(30.0, 0.0), 0.8, &[[30.0, 0.0], [30.0, 0.0]]),
                moving(car(-20.0, 0.0), 0.7, &[[-20.0, 0.0], [30.0, 0.0]]),
            ],
            ground_truth: vec![
                observed(car(10.0, 0.0), 5, &[Some([11.0, 0.0]), Some([12.0, 0.0])]),
                observed(car(10.0, 10.0), 5, &[Some([11.0, 10.0]), None]),
                observed(car(30.0, 0.0), 0, &[None, None]),
            ],
        }
    }

    #[test]
    fn hand_computed_scene() {
        let report = evaluate(vec![scene()], &config(vec![protocol(0.1, &[0.5, 0.9])]));
        assert_eq!(
            (report.labels, report.ignored_labels, report.detections),
            (2, 1, 4)
        );
        // Ranking 0.9 TP, 0.8 ignored, 0.7 FP, 0.6 TP: points (½, 1), (½, ½), (1, ⅔).
        for ap in &report.average_precision {
            assert!(close(ap.ap, 0.5 + 1.0 / 3.0), "{ap:?}");
        }
        // Recall ½: the top detection alone, errors 0.3 and 0.4 m.
        let half = reached(&report, 0, 0);
        assert_eq!(
            (
                half.score_threshold,
                half.kept_detections,
                half.true_positives
            ),
            (0.9, 1, 1)
        );
        let cm: Vec<_> = half.displacement.iter().map(|d| d.cm).collect();
        assert_eq!(cm[3], None, "3 s lies beyond a 1 s horizon");
        for (got, want) in cm
            .iter()
            .zip([0.0, 30.0, 40.0])
            .chain([(&cm[4], 35.0), (&cm[5], 40.0)])
        {
            assert!(close(*got, want), "{cm:?}");
        }
        assert_eq!(half.collision[0].rate, 0.0);
        // Recall 0.9 needs both labels: all four detections kept. The second true positive
        // adds 0.5 m now and 0.6 m at 0.5 s; its unobserved last step is skipped.
        let high = reached(&report, 0, 1);
        assert_eq!(
            (
                high.score_threshold,
                high.kept_detections,
                high.true_positives
            ),
            (0.6, 4, 2)
        );
        assert_eq!(high.recall, 1.0);
        let cm: Vec<_> = high.displacement.iter().map(|d| d.cm).collect();
        let want = [(0, 25.0), (1, 45.0), (2, 40.0), (4, 130.0 / 3.0), (5, 40.0)];
        assert!(want.iter().all(|&(i, w)| close(cm[i], w)), "{cm:?}");
        // The ignored and the false detection meet at (30, 0) at 1 s: 2 of 4 collide, with
        // or without the true positives' true futures.
        assert_eq!(high.collision[0].rate, 0.5);
        assert_eq!(high.collision[0].rate_with_true_futures, 0.5);
    }

    #[test]
    fn true_futures_show_the_collisions_the_predictions_add() {
        // Two true positives predicted to meet at (15, 5) at 0.5 s while they drive 10 m
        // apart, and a false positive parked far away, scoring highest so it is kept.
        let frame = |first_step_observed: bool| {
            let truth = |y_m: f32| {
                let first = first_step_observed.then_some([15.0, y_m]);
                observed(car(10.0, y_m), 5, &[first, Some([20.0, y_m])])
            };
            FrameEval {
                detections: vec![
                    moving(car(10.0, 0.0), 0.9, &[[15.0, 5.0], [20.0, 5.0]]),
                    moving(car(10.0, 10.0), 0.8, &[[15.0, 5.0], [20.0, 15.0]]),
                    moving(car(-20.0, 0.0), 0.95, &[[-20.0, 0.0], [-20.0, 0.0]]),
                ],
                ground_truth: vec![truth(0.0), truth(10.0)],
            }
        };
        let cfg = config(vec![protocol(0.1, &[1.0])]);
        let report = evaluate(vec![frame(true)], &cfg);
        let rate = reached(&report, 0, 0).collision[0];
        assert_eq!((rate.rate, rate.rate_with_true_futures), (2.0 / 3.0, 0.0));
        // Where the labels were not observed at 0.5 s the predictions stand, and still meet.
        let report = evaluate(vec![frame(false)], &cfg);
        let rate = reached(&report, 0, 0).collision[0];
        assert_eq!(
            (rate.rate, rate.rate_with_true_futures),
            (2.0 / 3.0, 2.0 / 3.0)
        );
    }

    #[test]
    fn equal_scores_are_kept_together() {
        let frame = |detections| FrameEval {
            detections,
            ground_truth: vec![label(car(10.0, 0.0), 9)],
        };
        let frames = vec![
            frame(vec![det(car(10.0, 0.0), 0.5)]),
            frame(vec![det(car(-10.0, 0.0), 0.5), det(car(10.0, 0.0), 0.3)]),
        ];
        let report = evaluate(frames, &config(vec![protocol(0.5, &[0.5])]));
        // Points only after each score: (½, ½), (1, ⅔).
        assert!(close(report.average_precision[0].ap, 2.0 / 3.0));
        let m = reached(&report, 0, 0);
        assert_eq!(
            (m.score_threshold, m.kept_detections, m.true_positives),
            (0.5, 2, 1)
        );
    }

    #[test]
    fn recall_out_of_reach_no_detections_and_no_ground_truth() {
        let labels = vec![label(car(10.0, 0.0), 3), label(car(20.0, 0.0), 3)];
        let one_found = FrameEval {
            detections: vec![det(car(10.0, 0.0), 0.9)],
            ground_truth: labels.clone(),
        };
        let cfg = config(vec![protocol(0.1, &[0.5, 0.7])]);
        let report = evaluate(vec![one_found], &cfg);
        assert_eq!(reached(&report, 0, 0).true_positives, 1);
        assert_eq!(
            report.protocols[0].recalls[1].result,
            AtRecall::Unreachable { max_recall: 0.5 }
        );

        let undetected = FrameEval {
            detections: vec![],
            ground_truth: labels,
        };
        let report = evaluate(vec![undetected], &cfg);
        assert_eq!(report.average_precision[0].ap, Some(0.0));
        assert_eq!(
            report.protocols[0].recalls[0].result,
            AtRecall::Unreachable { max_recall: 0.0 }
        );

        // Only an unobservable label: nothing to recall, and its detection is no false one.
        let unobservable = FrameEval {
            detections: vec![det(car(10.0, 0.0), 0.9)],
            ground_truth: vec![label(car(10.0, 0.0), 0)],
        };
        let report = evaluate(vec![unobservable, FrameEval::default()], &cfg);
        assert_eq!(
            (report.frames, report.labels, report.ignored_labels),
            (2, 0, 1)
        );
        assert_eq!(report.average_precision[0].ap, None);
        assert_eq!(
            report.protocols[0].recalls[0].result,
            AtRecall::NoGroundTruth
        );
    }

    #[test]
    fn report_prints_the_table_and_serialises() {
        let mut cfg = config(vec![protocol(0.1, &[0.5, 0.99])]);
        cfg.protocols[0].displacements = vec![DisplacementMetric::Ade];
        let text = evaluate(vec![scene()], &cfg).to_string();
        assert!(text.contains("2 vehicles within 50 m of the ego (1 without LiDAR points"));
        for cell in [
            "AP (%)",
            "IoU0.5",
            "83.33",
            "ADE (cm)",
            "recall0.5",
            "35.0",
            "TCR IoU0.05 (%)",
        ] {
            assert!(text.contains(cell), "{cell} missing in\n{text}");
        }
        let cfg = config(vec![protocol(0.1, &[0.5, 1.0])]);
        let mut one_label = scene();
        one_label.ground_truth[0].bbox.x_m = 40.0;
        let report = evaluate(vec![one_label], &cfg);
        let text = report.to_string();
        assert!(text.contains("n/r, not reached (all detections reach 50.0 %)"));
        assert!(text.contains("       n/r"), "{text}");
        let json = serde_json::to_value(&report).unwrap();
        let second = &json["protocols"][0]["recalls"][1]["result"];
        assert_eq!(second["status"], "unreachable");
        assert_eq!(second["max_recall"], 0.5);
        assert_eq!(
            json["protocols"][0]["recalls"][0]["result"]["status"],
            "reached"
        );
    }

    #[test]
    fn malformed_frames_are_rejected_with_context() {
        let mut evaluator = Evaluator::default();
        let mut nan_score = scene();
        nan_score.detections[2].score = f32::NAN;
        assert!(matches!(
            evaluator.add(nan_score),
            Err(MetricsError::InvalidActor {
                frame: 0,
                index: 2,
                ..
            })
        ));
        let mut nan_future = scene();
        nan_future.ground_truth[1].future[0] = Some([f32::NAN, 0.0, 0.0]);
        assert!(matches!(
            evaluator.add(nan_future),
            Err(MetricsError::InvalidActor { .. })
        ));
        let mut negative = scene();
        negative.ground_truth[0].bbox.width_m = -1.0;
        assert!(matches!(
            evaluator.add(negative),
            Err(MetricsError::InvalidActor { .. })
        ));

        evaluator.add(scene()).unwrap();
        let mut longer = scene();
        longer.detections[1].future.push([0.0; 3]);
        assert_eq!(
            evaluator.add(longer),
            Err(MetricsError::HorizonMismatch {
                frame: 1,
                what: "detection",
                index: 1,
                got: 3,
                expected: 2
            })
        );
        let crowd = FrameEval {
            detections: vec![det(car(0.0, 0.0), 0.5); MAX_ACTORS_PER_FRAME + 1],
            ground_truth: vec![],
        };
        assert!(matches!(
            evaluator.add(crowd),
            Err(MetricsError::TooMany { .. })
        ));
        // Rejected frames leave no trace.
        assert_eq!(evaluator.report(&EvalConfig::default()).unwrap().frames, 1);
    }

    #[test]
    fn bad_configs_are_rejected() {
        let evaluator = Evaluator::default();
        let mut recall = EvalConfig::default();
        recall.protocols[0].recalls.push(1.5);
        let mut off_grid = EvalConfig::default();
        off_grid.protocols[1]
            .displacements
            .push(DisplacementMetric::L2At { t_s: 0.7 });
        let region = EvalConfig {
            region: EvalRegion::Front { range_m: f32::NAN },
            ..EvalConfig::default()
        };
        let ap = EvalConfig {
            ap_ious: vec![0.0],
            ..EvalConfig::default()
        };
        for cfg in [recall, off_grid, region, ap] {
            assert!(matches!(
                evaluator.report(&cfg),
                Err(MetricsError::InvalidConfig(_))
            ));
        }
    }
}
