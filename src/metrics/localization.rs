//! Why boxes that find a vehicle at the looser AP IoU miss the stricter one (§IV computes AP
//! at 0.5 and 0.7): every true positive at the looser IoU, its error split along the label's
//! own axes (along and across the vehicle, length, width, heading), and for each part the share
//! of the boxes that would reach the stricter IoU were that part exact. The part whose fix
//! moves most boxes over is what holds AP at the stricter IoU back.

use serde::{Deserialize, Serialize};
use std::f32::consts::{FRAC_PI_2, PI};

use super::matching::{Outcome, RankedFrame};
use crate::boxes::BevBox;

/// One part of a box's error, in the label's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxComponent {
    /// Centre offset along the label's heading [m].
    AlongTrack,
    /// Centre offset across it [m].
    CrossTrack,
    /// Length, detection − label [m].
    Length,
    /// Width, detection − label [m].
    Width,
    /// Heading, detection − label, folded into (−90°, 90°] since a box is the same turned
    /// half a turn [deg].
    Heading,
}

impl BoxComponent {
    pub const ALL: [Self; 5] = [
        Self::AlongTrack,
        Self::CrossTrack,
        Self::Length,
        Self::Width,
        Self::Heading,
    ];

    /// What the report calls it, with its unit.
    pub fn name(self) -> &'static str {
        match self {
            Self::AlongTrack => "centre along the vehicle (m)",
            Self::CrossTrack => "centre across the vehicle (m)",
            Self::Length => "length (m)",
            Self::Width => "width (m)",
            Self::Heading => "heading (deg)",
        }
    }

    /// This part's error of `detection` against `label` (unit as [`Self::name`]).
    fn error(self, detection: &BevBox, label: &BevBox) -> f32 {
        let (along_m, across_m) = centre_offset_m(detection, label);
        match self {
            Self::AlongTrack => along_m,
            Self::CrossTrack => across_m,
            Self::Length => detection.length_m - label.length_m,
            Self::Width => detection.width_m - label.width_m,
            Self::Heading => heading_error_rad(detection, label).to_degrees(),
        }
    }

    /// `detection` with this part set to the label's, the others kept.
    fn corrected(self, detection: &BevBox, label: &BevBox) -> BevBox {
        let (along_m, across_m) = centre_offset_m(detection, label);
        let (sin, cos) = label.yaw_rad.sin_cos();
        let mut fixed = *detection;
        match self {
            Self::AlongTrack => {
                fixed.x_m -= along_m * cos;
                fixed.y_m -= along_m * sin;
            }
            Self::CrossTrack => {
                fixed.x_m += across_m * sin;
                fixed.y_m -= across_m * cos;
            }
            Self::Length => fixed.length_m = label.length_m,
            Self::Width => fixed.width_m = label.width_m,
            Self::Heading => fixed.yaw_rad -= heading_error_rad(detection, label),
        }
        fixed
    }
}

/// The detection's centre minus the label's, along and across the label's heading [m].
fn centre_offset_m(detection: &BevBox, label: &BevBox) -> (f32, f32) {
    let (dx, dy) = (detection.x_m - label.x_m, detection.y_m - label.y_m);
    let (sin, cos) = label.yaw_rad.sin_cos();
    (dx * cos + dy * sin, -dx * sin + dy * cos)
}

/// Heading difference folded into (−π/2, π/2] [rad].
fn heading_error_rad(detection: &BevBox, label: &BevBox) -> f32 {
    let d = (detection.yaw_rad - label.yaw_rad).rem_euclid(PI);
    if d > FRAC_PI_2 {
        d - PI
    } else {
        d
    }
}

/// One part's error over the matched boxes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentError {
    pub component: BoxComponent,
    /// Median signed error (a bias), unit as [`BoxComponent::name`].
    pub median: f32,
    /// Median absolute error, same unit.
    pub median_abs: f32,
    /// Share of the matched boxes at [`LocalizationReport::target_iou`] or more with this part
    /// exact, in [0, 1].
    pub reach_target_if_exact: f32,
}

/// How well the true positives at `match_iou` are placed; see the module doc.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalizationReport {
    pub match_iou: f32,
    pub target_iou: f32,
    /// True positives at `match_iou` (AP's greedy matching, every score).
    pub matched: usize,
    pub mean_iou: f32,
    /// Share of them at `target_iou` or more as they are, in [0, 1].
    pub reach_target: f32,
    pub errors: Vec<ComponentError>,
}

/// The report over `frames`, or `None` when no detection matches at `match_iou`.
pub(super) fn localization(
    frames: &[RankedFrame],
    match_iou: f32,
    target_iou: f32,
) -> Option<LocalizationReport> {
    let pairs: Vec<(BevBox, BevBox)> = frames
        .iter()
        .flat_map(|f| {
            f.match_at(match_iou)
                .into_iter()
                .zip(&f.detections)
                .filter_map(|(outcome, d)| match outcome {
                    Outcome::TruePositive { label } => Some((d.bbox, f.ground_truth[label].bbox)),
                    _ => None,
                })
                .collect::<Vec<_>>()
        })
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let share = |hits: usize| hits as f32 / pairs.len() as f32;
    let ious: Vec<f32> = pairs.iter().map(|(d, l)| d.iou(l)).collect();
    let reaches = |d: &BevBox, l: &BevBox| d.iou(l) >= target_iou;
    let errors = BoxComponent::ALL
        .into_iter()
        .map(|component| {
            let signed: Vec<f32> = pairs.iter().map(|(d, l)| component.error(d, l)).collect();
            let abs: Vec<f32> = signed.iter().map(|e| e.abs()).collect();
            let fixed = pairs
                .iter()
                .filter(|(d, l)| reaches(&component.corrected(d, l), l))
                .count();
            ComponentError {
                component,
                median: median(signed),
                median_abs: median(abs),
                reach_target_if_exact: share(fixed),
            }
        })
        .collect();
    Some(LocalizationReport {
        match_iou,
        target_iou,
        matched: pairs.len(),
        mean_iou: ious.iter().sum::<f32>() / pairs.len() as f32,
        reach_target: share(ious.iter().filter(|&&iou| iou >= target_iou).count()),
        errors,
    })
}

/// Median of a non-empty list (the mean of the middle two for an even count).
fn median(mut values: Vec<f32>) -> f32 {
    values.sort_by(f32::total_cmp);
    let mid = values.len() / 2;
    if values.len().is_multiple_of(2) {
        0.5 * (values[mid - 1] + values[mid])
    } else {
        values[mid]
    }
}

impl LocalizationReport {
    /// The errors as a Markdown table, after a line on the matched boxes.
    pub fn to_markdown(&self) -> String {
        let mut text = format!(
            "{} vehicles found at IoU {}: mean IoU {:.3}, {:.1} % at IoU {} or more.\n\n",
            self.matched,
            self.match_iou,
            self.mean_iou,
            100.0 * self.reach_target,
            self.target_iou
        );
        text += &format!(
            "| error (detection − label) | median | median of the magnitude | at IoU {} with it exact (%) |\n",
            self.target_iou
        );
        text += "| --- | ---: | ---: | ---: |\n";
        for e in &self.errors {
            text += &format!(
                "| {} | {:+.2} | {:.2} | {:.1} |\n",
                e.component.name(),
                e.median,
                e.median_abs,
                100.0 * e.reach_target_if_exact
            );
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::super::matching::tests::{det, label};
    use super::super::{EvalRegion, FrameEval};
    use super::*;

    /// A 4 × 2 m car at (x, y) heading `yaw`.
    fn car(x_m: f32, y_m: f32, yaw_rad: f32) -> BevBox {
        BevBox::new(x_m, y_m, 4.0, 2.0, yaw_rad)
    }

    #[test]
    fn errors_are_in_the_labels_frame_and_each_fix_is_scored() {
        let yaw = FRAC_PI_2;
        // Label heading +y. Detection 1: 0.8 m too far along it (IoU 3.2/4.8 = 0.67).
        // Detection 2: 0.4 m too long (IoU 8/8.8 = 0.91), turned half a turn (no error).
        let frame = FrameEval {
            detections: vec![
                det(car(10.0, 0.8, yaw), 0.9),
                det(BevBox::new(20.0, 0.0, 4.4, 2.0, yaw + PI), 0.8),
            ],
            ground_truth: vec![label(car(10.0, 0.0, yaw), 5), label(car(20.0, 0.0, yaw), 5)],
        };
        let ranked = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        let report = localization(&[ranked], 0.5, 0.7).unwrap();
        assert_eq!(report.matched, 2);
        assert!((report.reach_target - 0.5).abs() < 1e-6);
        let error = |c: BoxComponent| report.errors.iter().find(|e| e.component == c).unwrap();
        let along = error(BoxComponent::AlongTrack);
        assert!((along.median - 0.4).abs() < 1e-4, "{along:?}");
        assert!((along.reach_target_if_exact - 1.0).abs() < 1e-6);
        let across = error(BoxComponent::CrossTrack);
        assert!(
            across.median_abs.abs() < 1e-4 && (across.reach_target_if_exact - 0.5).abs() < 1e-6
        );
        assert!((error(BoxComponent::Length).median - 0.2).abs() < 1e-4);
        assert!(error(BoxComponent::Heading).median_abs < 1e-3);
        assert!(report
            .to_markdown()
            .contains("| centre along the vehicle (m) | +0.40 | 0.40 | 100.0 |"));
    }

    #[test]
    fn nothing_matched_gives_no_report() {
        let frame = FrameEval {
            detections: vec![det(car(30.0, 0.0, 0.0), 0.9)],
            ground_truth: vec![label(car(10.0, 0.0, 0.0), 5)],
        };
        let ranked = RankedFrame::new(&frame, &EvalRegion::NUSCENES);
        assert_eq!(localization(&[ranked], 0.5, 0.7), None);
    }
}
