//! How a detector does on real labelled frames, in the terms a user deploying it asks about:
//! of the vehicles near the ego that the LiDAR sees well, how many are found, at what cost in
//! false alarms. Recall at IoU 0.5 and 0.3 by range (0–30 m, 30–50 m) and LiDAR points
//! (≥ [`BreakdownConfig::min_points`]) at a fixed score, false positives per frame within
//! [`BreakdownConfig::near_m`], and the operating point: the recall at the lowest score that
//! allows at most [`BreakdownConfig::max_false_positives_per_frame`]. A false positive is a
//! detection overlapping no labelled object of any class (vehicle or not, seen or not) at
//! [`BreakdownConfig::false_positive_iou`]. AP stays with [`super::Evaluator`].
//!
//! Datasets that label only part of the sweep (KITTI: the front camera's view) pass that part
//! as [`BreakdownConfig::field_of_view_deg`]: detections and labels outside it are not judged.

use serde::{Deserialize, Serialize};

use super::MetricsError;
use crate::boxes::BevBox;

/// A labelled object of one frame, in its `base_link`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledObject {
    pub bbox: BevBox,
    /// LiDAR returns inside the box.
    pub num_lidar_points: u32,
    /// Whether it is one of the detector's classes (vehicles); other objects (people, bicycles)
    /// only keep detections on them from counting as false positives.
    pub is_vehicle: bool,
}

/// One frame's detections (box and score) and labels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LabelledFrame {
    pub detections: Vec<(BevBox, f32)>,
    pub objects: Vec<LabelledObject>,
}

/// What [`Breakdown::report`] measures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BreakdownConfig {
    /// Near range: recall bin 0–`near_m` and the false-positive region [m].
    pub near_m: f32,
    /// Far edge of the second recall bin [m].
    pub far_m: f32,
    /// Vehicles with at least this many LiDAR points are "well seen".
    pub min_points: u32,
    /// IoUs the recall is given at.
    pub recall_ious: Vec<f32>,
    /// Score of the fixed-score columns.
    pub report_score: f32,
    /// A detection overlapping no labelled object at this IoU or more is a false positive.
    pub false_positive_iou: f32,
    /// The operating point allows at most this many false positives per frame.
    pub max_false_positives_per_frame: f32,
    /// Only what lies within ± half this angle of +x is judged [deg]; `None`: everything.
    pub field_of_view_deg: Option<f32>,
}

impl Default for BreakdownConfig {
    fn default() -> Self {
        Self {
            near_m: 30.0,
            far_m: 50.0,
            min_points: 20,
            recall_ious: vec![0.5, 0.3],
            report_score: 0.3,
            false_positive_iou: 0.1,
            max_false_positives_per_frame: 1.0,
            field_of_view_deg: None,
        }
    }
}

impl BreakdownConfig {
    /// Whether a box centred there is judged: inside the field of view, if one is set. The
    /// paper's metrics on the same frames should see only these boxes too.
    pub fn judges(&self, bbox: &BevBox) -> bool {
        self.field_of_view_deg
            .is_none_or(|fov_deg| bbox.y_m.atan2(bbox.x_m).abs() <= 0.5 * fov_deg.to_radians())
    }
}

/// Recall of one group of vehicles at one IoU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecallCell {
    pub iou: f32,
    pub found: usize,
    pub vehicles: usize,
}

impl RecallCell {
    pub fn recall(&self) -> Option<f32> {
        (self.vehicles > 0).then(|| self.found as f32 / self.vehicles as f32)
    }
}

/// Recall of vehicles in a range bin, at each of [`BreakdownConfig::recall_ious`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RangeRecall {
    pub from_m: f32,
    pub to_m: f32,
    /// Only vehicles with at least [`BreakdownConfig::min_points`] points.
    pub well_seen: bool,
    pub cells: Vec<RecallCell>,
}

/// The recall at the lowest score that keeps false positives within the allowance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// Detections scoring above this count; `None` when every detection fits the allowance.
    pub score_above: Option<f32>,
    pub false_positives_per_frame: f32,
    /// Vehicles within `near_m` with at least `min_points` points, found at IoU 0.5.
    pub recall: RecallCell,
}

/// The breakdown of a set of frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BreakdownReport {
    pub config: BreakdownConfig,
    pub frames: usize,
    /// At [`BreakdownConfig::report_score`].
    pub recall: Vec<RangeRecall>,
    /// Within `near_m`, at [`BreakdownConfig::report_score`].
    pub false_positives_per_frame: f32,
    pub operating_point: OperatingPoint,
}

/// Accumulates frames; [`Breakdown::report`] matches them.
#[derive(Debug, Clone, Default)]
pub struct Breakdown {
    frames: Vec<LabelledFrame>,
}

impl Breakdown {
    /// Adds one frame; boxes and scores must be finite.
    pub fn add(&mut self, frame: LabelledFrame) -> Result<(), MetricsError> {
        let index = self.frames.len();
        let boxes = frame
            .detections
            .iter()
            .map(|(b, _)| b)
            .chain(frame.objects.iter().map(|o| &o.bbox));
        for (k, b) in boxes.enumerate() {
            let values = [b.x_m, b.y_m, b.length_m, b.width_m, b.yaw_rad];
            if !values.iter().all(|v| v.is_finite()) || b.length_m <= 0.0 || b.width_m <= 0.0 {
                return Err(MetricsError::InvalidActor {
                    frame: index,
                    what: "detection or label",
                    index: k,
                    problem: "non-finite or empty box",
                });
            }
        }
        if let Some(k) = frame.detections.iter().position(|(_, s)| !s.is_finite()) {
            return Err(MetricsError::InvalidActor {
                frame: index,
                what: "detection",
                index: k,
                problem: "non-finite score",
            });
        }
        self.frames.push(frame);
        Ok(())
    }

    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    pub fn report(&self, config: &BreakdownConfig) -> Result<BreakdownReport, MetricsError> {
        validate(config)?;
        let frames: Vec<LabelledFrame> = self.frames.iter().map(|f| judged(f, config)).collect();
        let bins = [
            (0.0, config.near_m, true),
            (config.near_m, config.far_m, true),
            (0.0, config.near_m, false),
            (config.near_m, config.far_m, false),
        ];
        let recall = bins
            .iter()
            .map(|&(from_m, to_m, well_seen)| RangeRecall {
                from_m,
                to_m,
                well_seen,
                cells: config
                    .recall_ious
                    .iter()
                    .map(|&iou| {
                        let group = VehicleGroup {
                            from_m,
                            to_m,
                            min_points: if well_seen { config.min_points } else { 1 },
                        };
                        recall_at(&frames, config.report_score, iou, &group)
                    })
                    .collect(),
            })
            .collect();
        let per_frame = |count: usize| count as f32 / frames.len().max(1) as f32;
        let false_positives = false_positive_scores(&frames, config);
        let fp_at_report = false_positives
            .iter()
            .filter(|&&s| s >= config.report_score)
            .count();
        // Scores descending: the allowance admits the first `allowed` false positives.
        let allowed = (config.max_false_positives_per_frame * frames.len() as f32).floor() as usize;
        let score_above = false_positives.get(allowed).copied();
        let kept = |s: f32| score_above.is_none_or(|t| s > t);
        let near_well_seen = VehicleGroup {
            from_m: 0.0,
            to_m: config.near_m,
            min_points: config.min_points,
        };
        let operating_point = OperatingPoint {
            score_above,
            false_positives_per_frame: per_frame(
                false_positives.iter().filter(|&&s| kept(s)).count(),
            ),
            recall: recall_matching(&frames, kept, 0.5, &near_well_seen),
        };
        Ok(BreakdownReport {
            config: config.clone(),
            frames: frames.len(),
            recall,
            false_positives_per_frame: per_frame(fp_at_report),
            operating_point,
        })
    }
}

fn validate(config: &BreakdownConfig) -> Result<(), MetricsError> {
    let bad = |what: String| Err(MetricsError::InvalidConfig(what));
    if !(config.near_m > 0.0 && config.far_m > config.near_m && config.far_m.is_finite()) {
        return bad(format!("ranges 0 < {} < {} m", config.near_m, config.far_m));
    }
    let unit = |v: f32| v > 0.0 && v <= 1.0;
    if !config.recall_ious.iter().all(|&v| unit(v)) || !unit(config.false_positive_iou) {
        return bad("IoUs must be in (0, 1]".into());
    }
    if !(config.max_false_positives_per_frame >= 0.0 && config.report_score.is_finite()) {
        return bad("allowance and score must be finite, the allowance ≥ 0".into());
    }
    if let Some(fov) = config.field_of_view_deg {
        if !(fov > 0.0 && fov <= 360.0) {
            return bad(format!("field of view {fov}° outside (0, 360]"));
        }
    }
    Ok(())
}

/// The frame without what lies outside the field of view.
fn judged(frame: &LabelledFrame, config: &BreakdownConfig) -> LabelledFrame {
    LabelledFrame {
        detections: frame
            .detections
            .iter()
            .filter(|(b, _)| config.judges(b))
            .copied()
            .collect(),
        objects: frame
            .objects
            .iter()
            .filter(|o| config.judges(&o.bbox))
            .copied()
            .collect(),
    }
}

/// Vehicles centred `from_m`..`to_m` from the ego with at least `min_points` points.
struct VehicleGroup {
    from_m: f32,
    to_m: f32,
    min_points: u32,
}

impl VehicleGroup {
    fn contains(&self, object: &LabelledObject) -> bool {
        let range_m = object.bbox.x_m.hypot(object.bbox.y_m);
        object.is_vehicle
            && object.num_lidar_points >= self.min_points
            && range_m >= self.from_m
            && range_m < self.to_m
    }
}

fn recall_at(
    frames: &[LabelledFrame],
    min_score: f32,
    iou: f32,
    group: &VehicleGroup,
) -> RecallCell {
    recall_matching(frames, |s| s >= min_score, iou, group)
}

/// Greedy matching per frame, best score first: each detection takes the unmatched vehicle it
/// overlaps most (at `iou` or more); the group's matched vehicles over its vehicles.
fn recall_matching(
    frames: &[LabelledFrame],
    kept: impl Fn(f32) -> bool,
    iou: f32,
    group: &VehicleGroup,
) -> RecallCell {
    let (mut found, mut vehicles) = (0, 0);
    for frame in frames {
        let mut detections: Vec<&(BevBox, f32)> =
            frame.detections.iter().filter(|(_, s)| kept(*s)).collect();
        detections.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut used = vec![false; frame.objects.len()];
        for (bbox, _) in detections {
            let best = frame
                .objects
                .iter()
                .enumerate()
                .filter(|(k, o)| !used[*k] && o.is_vehicle)
                .map(|(k, o)| (k, bbox.iou(&o.bbox)))
                .filter(|&(_, overlap)| overlap >= iou)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, _)) = best {
                used[k] = true;
            }
        }
        for (k, object) in frame.objects.iter().enumerate() {
            if group.contains(object) {
                vehicles += 1;
                found += usize::from(used[k]);
            }
        }
    }
    RecallCell {
        iou,
        found,
        vehicles,
    }
}

/// Scores of the false positives within `near_m`, highest first.
fn false_positive_scores(frames: &[LabelledFrame], config: &BreakdownConfig) -> Vec<f32> {
    let mut scores: Vec<f32> = frames
        .iter()
        .flat_map(|frame| {
            frame.detections.iter().filter(|(bbox, _)| {
                bbox.x_m.hypot(bbox.y_m) < config.near_m
                    && !frame
                        .objects
                        .iter()
                        .any(|o| bbox.iou(&o.bbox) >= config.false_positive_iou)
            })
        })
        .map(|(_, score)| *score)
        .collect();
    scores.sort_by(|a, b| b.total_cmp(a));
    scores
}

impl BreakdownReport {
    /// One Markdown table row per range bin, then the operating point.
    pub fn to_markdown(&self) -> String {
        let c = &self.config;
        let percent = |cell: &RecallCell| {
            cell.recall().map_or("–".into(), |r| {
                format!("{:.0} % ({}/{})", 100.0 * r, cell.found, cell.vehicles)
            })
        };
        let mut out = format!(
            "{} frames{}; detections scoring ≥ {}\n\n| vehicles | ",
            self.frames,
            c.field_of_view_deg.map_or(String::new(), |f| format!(
                ", judged within a {f:.0}° front view"
            )),
            c.report_score
        );
        let ious: Vec<String> = c
            .recall_ious
            .iter()
            .map(|i| format!("recall @ IoU {i}"))
            .collect();
        out += &ious.join(" | ");
        out += " |\n| --- |";
        out += &" ---: |".repeat(c.recall_ious.len());
        out += "\n";
        for bin in &self.recall {
            let points = if bin.well_seen {
                format!(", ≥ {} points", c.min_points)
            } else {
                ", ≥ 1 point".into()
            };
            out += &format!("| {:.0}–{:.0} m{points} |", bin.from_m, bin.to_m);
            for cell in &bin.cells {
                out += &format!(" {} |", percent(cell));
            }
            out += "\n";
        }
        let op = &self.operating_point;
        out += &format!(
            "\nFalse positives within {:.0} m: {:.2} per frame at score ≥ {}. At most {} per \
             frame (score > {}): {:.2} per frame, recall @ IoU 0.5 of vehicles within {:.0} m \
             with ≥ {} points {}.\n",
            c.near_m,
            self.false_positives_per_frame,
            c.report_score,
            c.max_false_positives_per_frame,
            op.score_above.map_or("any".into(), |s| format!("{s:.3}")),
            op.false_positives_per_frame,
            c.near_m,
            c.min_points,
            percent(&op.recall)
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vehicle(x_m: f32, y_m: f32, points: u32) -> LabelledObject {
        LabelledObject {
            bbox: BevBox::new(x_m, y_m, 4.0, 2.0, 0.0),
            num_lidar_points: points,
            is_vehicle: true,
        }
    }

    fn at(x_m: f32, y_m: f32, score: f32) -> (BevBox, f32) {
        (BevBox::new(x_m, y_m, 4.0, 2.0, 0.0), score)
    }

    #[test]
    fn recall_by_range_and_points_false_positives_and_the_operating_point() {
        let cyclist = LabelledObject {
            bbox: BevBox::new(5.0, 5.0, 1.8, 0.8, 0.0),
            num_lidar_points: 50,
            is_vehicle: false,
        };
        let frames = [
            LabelledFrame {
                // Found near and well seen; found far; a near vehicle with 5 points missed.
                detections: vec![at(10.0, 0.0, 0.9), at(40.0, 0.0, 0.8), at(5.0, 5.0, 0.7)],
                objects: vec![
                    vehicle(10.0, 0.0, 100),
                    vehicle(40.0, 0.0, 30),
                    vehicle(20.0, 8.0, 5),
                    cyclist,
                ],
            },
            LabelledFrame {
                // Two false positives near the ego (0.6 and 0.2), one far away (not counted).
                detections: vec![
                    at(-10.0, 0.0, 0.6),
                    at(0.0, -15.0, 0.2),
                    at(45.0, 20.0, 0.95),
                    at(20.5, 0.0, 0.5),
                ],
                objects: vec![vehicle(20.0, 0.0, 40)],
            },
        ];
        let mut breakdown = Breakdown::default();
        for f in frames {
            breakdown.add(f).unwrap();
        }
        let report = breakdown.report(&BreakdownConfig::default()).unwrap();
        assert_eq!(report.frames, 2);
        let near_well_seen = &report.recall[0].cells[0];
        assert_eq!((near_well_seen.found, near_well_seen.vehicles), (2, 2));
        let far_well_seen = &report.recall[1].cells[0];
        assert_eq!((far_well_seen.found, far_well_seen.vehicles), (1, 1));
        let near_all = &report.recall[2].cells[0];
        assert_eq!(
            (near_all.found, near_all.vehicles),
            (2, 3),
            "the 5-point one is missed"
        );
        // At score ≥ 0.3 one false positive near the ego (0.6): the one on the cyclist is not one.
        assert_eq!(report.false_positives_per_frame, 0.5);
        // One per frame allowed: 2 frames admit the first two (0.6, 0.2), so every score counts.
        assert_eq!(report.operating_point.score_above, None);
        let strict = BreakdownConfig {
            max_false_positives_per_frame: 0.0,
            ..BreakdownConfig::default()
        };
        let report = breakdown.report(&strict).unwrap();
        let op = report.operating_point;
        assert_eq!(op.score_above, Some(0.6));
        assert_eq!(op.false_positives_per_frame, 0.0);
        // Above 0.6: 10 m (0.9) found, 20.5 m (0.5) no longer.
        assert_eq!((op.recall.found, op.recall.vehicles), (1, 2));
        // A 90° front view leaves out what is behind and beside the ego.
        let front = BreakdownConfig {
            field_of_view_deg: Some(90.0),
            ..BreakdownConfig::default()
        };
        let report = breakdown.report(&front).unwrap();
        assert_eq!(report.false_positives_per_frame, 0.0);
        assert!(
            report.to_markdown().contains("90° front view"),
            "{}",
            report.to_markdown()
        );
    }

    #[test]
    fn bad_boxes_and_configs_are_errors() {
        let mut breakdown = Breakdown::default();
        let bad = LabelledFrame {
            detections: vec![at(f32::NAN, 0.0, 0.5)],
            objects: vec![],
        };
        assert!(breakdown.add(bad).is_err());
        let config = BreakdownConfig {
            far_m: 10.0,
            ..BreakdownConfig::default()
        };
        assert!(breakdown.report(&config).is_err());
    }
}
