//! The evaluation result: serialisable for JSON, and printed in the layout of the paper's
//! Tables I and II (metric groups across, one sub-column per IoU or recall).

use super::average_precision::average_precision;
use super::fixed_recall::{at_recall, Association};
use super::localization::{localization, LocalizationReport};
use super::matching::{rank_split, Outcome, RankedDetection, RankedFrame};
use super::{DisplacementMetric, EvalConfig, EvalRegion, FrameEval};
use crate::boxes::BevBox;
use crate::boxes::VehicleClass;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Everything [`super::Evaluator::report`] measured on a split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub region: EvalRegion,
    pub frames: usize,
    /// Labels inside the region with at least one LiDAR point: the denominator of recall.
    pub labels: usize,
    /// Labels inside the region with 0 LiDAR points, left out of the metrics.
    pub ignored_labels: usize,
    /// Detections inside the region.
    pub detections: usize,
    pub average_precision: Vec<ApAtIou>,
    pub protocols: Vec<ProtocolReport>,
    /// AP of each vehicle class, when the detections carry classes; empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_class: Vec<ClassAp>,
    /// AP in each distance band of [`EvalConfig::ap_range_edges_m`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub by_range: Vec<RangeAp>,
    /// How the true positives at the lowest AP IoU fall short of the highest; `None` with
    /// fewer than two AP IoUs or no true positive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub localization: Option<LocalizationReport>,
}

/// Detection AP of the detections and labels centred `from_m` ≤ distance < `to_m` from the
/// ego (inside the region).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RangeAp {
    pub from_m: f32,
    pub to_m: f32,
    /// Observable labels in the band.
    pub labels: usize,
    pub average_precision: Vec<ApAtIou>,
}

/// Detection AP of one vehicle class: the detections whose most probable class it is, ranked
/// by score, against the labels of that class (a van found as a car is a car false positive
/// and a missed van).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassAp {
    pub class: VehicleClass,
    /// Observable labels of the class in the region.
    pub labels: usize,
    pub detections: usize,
    pub average_precision: Vec<ApAtIou>,
    /// Share of the class's labels some detection of any class finds at each IoU: what a
    /// perfect classification head could reach, the detector's own limit.
    pub found_as_vehicle: Vec<RecallAtIou>,
}

/// A recall at one association IoU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecallAtIou {
    pub iou: f32,
    /// In [0, 1]; `None` without observable labels.
    pub recall: Option<f32>,
}

/// Detection AP at one association IoU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApAtIou {
    pub iou: f32,
    /// In [0, 1]; `None` when the split has no observable label.
    pub ap: Option<f32>,
}

/// One [`super::RecallProtocol`]'s results, one entry per target recall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolReport {
    pub title: String,
    pub association_iou: f32,
    pub displacements: Vec<DisplacementMetric>,
    pub collision_ious: Vec<f32>,
    pub recalls: Vec<RecallReport>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecallReport {
    pub target_recall: f32,
    pub result: AtRecall,
}

/// The outcome at one target recall: measured, or why it could not be.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum AtRecall {
    Reached(RecallMetrics),
    /// Even keeping every detection finds fewer labels than the target needs.
    Unreachable {
        max_recall: f32,
    },
    /// The split has no observable label, so recall is undefined.
    NoGroundTruth,
}

impl From<RecallMetrics> for AtRecall {
    fn from(metrics: RecallMetrics) -> Self {
        Self::Reached(metrics)
    }
}

/// Metrics of the detections kept at the score threshold that reaches the target recall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecallMetrics {
    /// Detections with score ≥ this are kept.
    pub score_threshold: f32,
    /// The recall actually reached (≥ the target; ties in score can overshoot it).
    pub recall: f32,
    pub kept_detections: usize,
    pub true_positives: usize,
    pub displacement: Vec<Displacement>,
    pub collision: Vec<CollisionRate>,
}

/// One displacement metric over the kept true positives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Displacement {
    pub metric: DisplacementMetric,
    /// Mean error [cm]; `None` when no true positive has an observed label at that step (or
    /// the step lies beyond the horizon).
    pub cm: Option<f32>,
}

/// TCR at one collision IoU: the share of kept detections whose future box overlaps another
/// kept detection's by more than `iou` at some future step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollisionRate {
    pub iou: f32,
    /// In [0, 1].
    pub rate: f32,
    /// The same share with every kept true positive moved along its label's true future
    /// (observed steps; false and ignored detections keep their predictions): the lowest
    /// rate a prediction stage could reach on these detections. In [0, 1].
    pub rate_with_true_futures: f32,
}

/// Configured IoUs and recalls are matched to this tolerance when a report is queried.
const QUERY_TOLERANCE: f32 = 1e-6;

impl Report {
    /// AP at `iou`; `None` when it was not computed or the split has no observable label.
    pub fn ap_at(&self, iou: f32) -> Option<f32> {
        self.average_precision
            .iter()
            .find(|a| (a.iou - iou).abs() < QUERY_TOLERANCE)
            .and_then(|a| a.ap)
    }

    /// The outcome at `recall` of the protocol associating at `association_iou`, if one was
    /// run.
    pub fn at_recall(&self, association_iou: f32, recall: f32) -> Option<&AtRecall> {
        self.protocols
            .iter()
            .find(|p| (p.association_iou - association_iou).abs() < QUERY_TOLERANCE)?
            .recalls
            .iter()
            .find(|r| (r.target_recall - recall).abs() < QUERY_TOLERANCE)
            .map(|r| &r.result)
    }
}

impl RecallMetrics {
    /// The mean error of `metric` [cm], if measured.
    pub fn displacement_cm(&self, metric: DisplacementMetric) -> Option<f32> {
        self.displacement
            .iter()
            .find(|d| d.metric == metric)
            .and_then(|d| d.cm)
    }

    /// TCR at collision IoU `iou`, if measured.
    pub fn collision_at(&self, iou: f32) -> Option<CollisionRate> {
        self.collision
            .iter()
            .find(|c| (c.iou - iou).abs() < QUERY_TOLERANCE)
            .copied()
    }
}

pub(super) fn evaluate(frames: &[FrameEval], config: &EvalConfig) -> Report {
    let ranked_frames = rank_frames(frames, &config.region);
    let labels: usize = ranked_frames.iter().map(RankedFrame::num_observable).sum();
    let in_region: usize = ranked_frames.iter().map(|f| f.ground_truth.len()).sum();
    let average_precision = ap_at_ious(&ranked_frames, labels, &config.ap_ious);
    let protocols = config
        .protocols
        .iter()
        .map(|protocol| {
            let (outcomes, ranked) = associate(&ranked_frames, protocol.association_iou);
            let split = Association {
                frames: &ranked_frames,
                outcomes: &outcomes,
                ranked: &ranked,
                num_labels: labels,
            };
            ProtocolReport {
                title: protocol.title.clone(),
                association_iou: protocol.association_iou,
                displacements: protocol.displacements.clone(),
                collision_ious: protocol.collision_ious.clone(),
                recalls: protocol
                    .recalls
                    .iter()
                    .map(|&target_recall| RecallReport {
                        target_recall,
                        result: at_recall(&split, target_recall, protocol, config.future_step_s),
                    })
                    .collect(),
            }
        })
        .collect();
    Report {
        region: config.region,
        frames: frames.len(),
        labels,
        ignored_labels: in_region - labels,
        detections: ranked_frames.iter().map(|f| f.detections.len()).sum(),
        average_precision,
        protocols,
        per_class: per_class_ap(frames, config),
        by_range: range_ap(frames, config),
        localization: loosest_and_strictest(&config.ap_ious)
            .and_then(|(loose, strict)| localization(&ranked_frames, loose, strict)),
    }
}

/// The lowest and highest of `ious`, if they differ.
fn loosest_and_strictest(ious: &[f32]) -> Option<(f32, f32)> {
    let loose = ious.iter().copied().reduce(f32::min)?;
    let strict = ious.iter().copied().reduce(f32::max)?;
    (strict > loose).then_some((loose, strict))
}

/// Each frame's outcomes at association IoU `iou`, and the split's detections by descending
/// score with them.
fn associate(frames: &[RankedFrame], iou: f32) -> (Vec<Vec<Outcome>>, Vec<RankedDetection>) {
    let outcomes: Vec<_> = frames.par_iter().map(|f| f.match_at(iou)).collect();
    let ranked = rank_split(frames, &outcomes);
    (outcomes, ranked)
}

/// The split's detections by descending score with their outcomes at `iou`.
fn ranking(frames: &[RankedFrame], iou: f32) -> Vec<RankedDetection> {
    associate(frames, iou).1
}

/// AP at each of `ious` of `frames`' detections against their `labels` observable labels.
fn ap_at_ious(frames: &[RankedFrame], labels: usize, ious: &[f32]) -> Vec<ApAtIou> {
    ious.iter()
        .map(|&iou| ApAtIou {
            iou,
            ap: average_precision(&ranking(frames, iou), labels),
        })
        .collect()
}

/// [`RangeAp`] of every band.
fn range_ap(frames: &[FrameEval], config: &EvalConfig) -> Vec<RangeAp> {
    config
        .ap_range_edges_m
        .windows(2)
        .map(|band| {
            let (from_m, to_m) = (band[0], band[1]);
            let in_band = |bbox: &BevBox| {
                let distance_m = bbox.x_m.hypot(bbox.y_m);
                config.region.contains(bbox) && (from_m..to_m).contains(&distance_m)
            };
            let ranked: Vec<RankedFrame> = frames
                .par_iter()
                .map(|f| RankedFrame::keeping(f, in_band))
                .collect();
            let labels = ranked.iter().map(RankedFrame::num_observable).sum();
            RangeAp {
                from_m,
                to_m,
                labels,
                average_precision: ap_at_ious(&ranked, labels, &config.ap_ious),
            }
        })
        .collect()
}

/// Each frame's detections ranked and its labels in `region`.
fn rank_frames<'a>(frames: &'a [FrameEval], region: &EvalRegion) -> Vec<RankedFrame<'a>> {
    frames
        .par_iter()
        .map(|f| RankedFrame::new(f, region))
        .collect()
}

/// [`ClassAp`] of every class, when any detection has a class.
fn per_class_ap(frames: &[FrameEval], config: &EvalConfig) -> Vec<ClassAp> {
    if !frames
        .iter()
        .flat_map(|f| &f.detections)
        .any(|d| d.class.is_some())
    {
        return Vec::new();
    }
    VehicleClass::ALL
        .into_iter()
        .map(|class| {
            // The class's labels against its own detections, and against every detection.
            let select = |own_only: bool| -> Vec<FrameEval> {
                frames
                    .iter()
                    .map(|f| FrameEval {
                        detections: f
                            .detections
                            .iter()
                            .filter(|d| !own_only || d.class == Some(class))
                            .cloned()
                            .collect(),
                        ground_truth: f
                            .ground_truth
                            .iter()
                            .filter(|a| a.class == Some(class))
                            .cloned()
                            .collect(),
                    })
                    .collect()
            };
            let (own_frames, any_frames) = (select(true), select(false));
            let (own, any) = (
                rank_frames(&own_frames, &config.region),
                rank_frames(&any_frames, &config.region),
            );
            let labels: usize = own.iter().map(RankedFrame::num_observable).sum();
            let average_precision = ap_at_ious(&own, labels, &config.ap_ious);
            let found_as_vehicle = config
                .ap_ious
                .iter()
                .map(|&iou| {
                    let found = ranking(&any, iou)
                        .iter()
                        .filter(|r| matches!(r.outcome, Outcome::TruePositive { .. }))
                        .count();
                    RecallAtIou {
                        iou,
                        recall: (labels > 0).then(|| found as f32 / labels as f32),
                    }
                })
                .collect();
            ClassAp {
                class,
                labels,
                detections: own.iter().map(|f| f.detections.len()).sum(),
                average_precision,
                found_as_vehicle,
            }
        })
        .collect()
}

const CELL: usize = 10;

/// A column group of the paper's tables: a heading over sub-columns of (sub-heading, cell).
struct Group {
    heading: String,
    columns: Vec<(String, String)>,
}

impl Report {
    fn ap_group(&self) -> Group {
        Group {
            heading: "AP (%)".into(),
            columns: self
                .average_precision
                .iter()
                .map(|a| {
                    (
                        format!("IoU{}", a.iou),
                        a.ap.map_or("-".into(), |ap| percent(ap, 2)),
                    )
                })
                .collect(),
        }
    }
}

fn percent(fraction: f32, decimals: usize) -> String {
    format!("{:.*}", decimals, 100.0 * fraction)
}

/// The protocol's groups after AP: one per displacement metric, one per collision IoU, each
/// with a column per recall; unreachable recalls read `n/r`.
fn recall_groups(protocol: &ProtocolReport) -> Vec<Group> {
    let columns = |cell: &dyn Fn(&RecallMetrics) -> String| {
        protocol
            .recalls
            .iter()
            .map(|r| {
                let value = match &r.result {
                    AtRecall::Reached(m) => cell(m),
                    AtRecall::Unreachable { .. } => "n/r".into(),
                    AtRecall::NoGroundTruth => "-".into(),
                };
                (format!("recall{}", r.target_recall), value)
            })
            .collect()
    };
    let displacement = protocol
        .displacements
        .iter()
        .enumerate()
        .map(|(i, d)| Group {
            heading: match *d {
                DisplacementMetric::Ade => "ADE (cm)".into(),
                DisplacementMetric::Fde => "FDE (cm)".into(),
                DisplacementMetric::L2At { t_s } => format!("L2 @ {t_s}s (cm)"),
            },
            columns: columns(&|m| {
                m.displacement[i]
                    .cm
                    .map_or("-".into(), |cm| format!("{cm:.1}"))
            }),
        });
    let collision = protocol
        .collision_ious
        .iter()
        .enumerate()
        .map(|(i, iou)| Group {
            heading: format!("TCR IoU{iou} (%)"),
            columns: columns(&|m| percent(m.collision[i].rate, 3)),
        });
    displacement.chain(collision).collect()
}

/// Writes the heading, sub-heading and value rows; groups without columns are left out.
fn write_table(f: &mut fmt::Formatter, groups: &[Group]) -> fmt::Result {
    let groups: Vec<_> = groups.iter().filter(|g| !g.columns.is_empty()).collect();
    let width = |g: &Group| g.columns.len() * (CELL + 1) - 1;
    let line = |cell: &dyn Fn(&Group) -> String| {
        groups
            .iter()
            .map(|g| cell(g))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    writeln!(
        f,
        "{}",
        line(&|g| format!("{:^w$}", g.heading, w = width(g)))
    )?;
    for row in [
        |c: &(String, String)| c.0.clone(),
        |c: &(String, String)| c.1.clone(),
    ] {
        writeln!(
            f,
            "{}",
            line(&|g| {
                let cells: Vec<_> = g
                    .columns
                    .iter()
                    .map(|c| format!("{:>CELL$}", row(c)))
                    .collect();
                cells.join(" ")
            })
        )?;
    }
    Ok(())
}

impl Report {
    /// The same tables as the text layout, as GitHub-flavoured Markdown: one table per
    /// protocol, a column per (metric, IoU or recall), and the recall notes as a list.
    pub fn to_markdown(&self) -> String {
        let mut text = self.headline();
        let table = |groups: &[Group]| {
            let columns: Vec<(String, &str)> = groups
                .iter()
                .flat_map(|g| {
                    g.columns
                        .iter()
                        .map(|(sub, value)| (format!("{} {sub}", g.heading), value.as_str()))
                })
                .collect();
            let row = |cells: Vec<&str>| format!("| {} |\n", cells.join(" | "));
            row(columns.iter().map(|c| c.0.as_str()).collect())
                + &row(columns.iter().map(|_| "---:").collect())
                + &row(columns.iter().map(|c| c.1).collect())
        };
        for protocol in &self.protocols {
            let mut groups = vec![self.ap_group()];
            groups.extend(recall_groups(protocol));
            text += &format!("\n\n### {}\n\n{}\n", protocol.title, table(&groups));
            for r in &protocol.recalls {
                text += &format!("- {}\n", recall_note(r));
            }
        }
        if self.protocols.is_empty() {
            text += &format!("\n\n{}", table(&[self.ap_group()]));
        }
        if !self.by_range.is_empty() {
            text += &format!("\n\n### AP by range\n\n{}", self.range_table());
        }
        if !self.per_class.is_empty() {
            text += &format!("\n\n### AP per class\n\n{}", self.per_class_table());
        }
        if let Some(localization) = &self.localization {
            text += &format!("\n\n### Box errors\n\n{}", localization.to_markdown());
        }
        text
    }

    /// One row per distance band: labels and AP at each IoU (markdown).
    fn range_table(&self) -> String {
        let headings: Vec<String> = (self.average_precision.iter())
            .map(|a| format!("AP (%) IoU{}", a.iou))
            .collect();
        let mut text = format!("| range | labels | {} |\n", headings.join(" | "));
        text += &format!("| --- | ---: |{}\n", " ---: |".repeat(headings.len()));
        for band in &self.by_range {
            let cells: Vec<String> = (band.average_precision.iter())
                .map(|a| a.ap.map_or("-".into(), |v| percent(v, 2)))
                .collect();
            text += &format!(
                "| {}–{} m | {} | {} |\n",
                band.from_m,
                band.to_m,
                band.labels,
                cells.join(" | ")
            );
        }
        text
    }

    /// One row per class: labels, detections, AP and the labels found as any class, at each
    /// IoU (markdown).
    fn per_class_table(&self) -> String {
        let ious: Vec<f32> = self.average_precision.iter().map(|a| a.iou).collect();
        let headings: Vec<String> = ious
            .iter()
            .map(|iou| format!("AP (%) IoU{iou}"))
            .chain(
                ious.iter()
                    .map(|iou| format!("found as any class (%) IoU{iou}")),
            )
            .collect();
        let mut text = format!(
            "| class | labels | detections | {} |\n",
            headings.join(" | ")
        );
        text += &format!(
            "| --- | ---: | ---: |{}\n",
            " ---: |".repeat(headings.len())
        );
        for c in &self.per_class {
            let cells: Vec<String> = c
                .average_precision
                .iter()
                .map(|a| a.ap)
                .chain(c.found_as_vehicle.iter().map(|r| r.recall))
                .map(|v| v.map_or("-".into(), |v| percent(v, 2)))
                .collect();
            text += &format!(
                "| {} | {} | {} | {} |\n",
                c.class.name(),
                c.labels,
                c.detections,
                cells.join(" | ")
            );
        }
        text
    }

    fn headline(&self) -> String {
        let region = match self.region {
            EvalRegion::AroundEgo { radius_m } => format!("within {radius_m} m of the ego"),
            EvalRegion::Front { range_m } => format!("ahead of the ego within {range_m} m"),
        };
        format!(
            "{} frames, {} vehicles {region} ({} without LiDAR points ignored), {} detections",
            self.frames, self.labels, self.ignored_labels, self.detections
        )
    }
}

/// What happened at one target recall, in words.
fn recall_note(r: &RecallReport) -> String {
    match &r.result {
        AtRecall::Reached(m) => {
            let mut note = format!(
                "recall{}: score >= {:.3}, {} kept, {} true positives",
                r.target_recall, m.score_threshold, m.kept_detections, m.true_positives
            );
            let with_true_futures: Vec<_> = (m.collision.iter())
                .map(|c| format!("{} % at IoU{}", percent(c.rate_with_true_futures, 3), c.iou))
                .collect();
            if !with_true_futures.is_empty() {
                note += &format!("; TCR with true futures {}", with_true_futures.join(", "));
            }
            note
        }
        AtRecall::Unreachable { max_recall } => format!(
            "recall{}: n/r, not reached (all detections reach {} %)",
            r.target_recall,
            percent(*max_recall, 1)
        ),
        AtRecall::NoGroundTruth => format!("recall{}: no ground truth", r.target_recall),
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        writeln!(f, "{}", self.headline())?;
        for protocol in &self.protocols {
            writeln!(f, "\n{}", protocol.title)?;
            let mut groups = vec![self.ap_group()];
            groups.extend(recall_groups(protocol));
            write_table(f, &groups)?;
            for r in &protocol.recalls {
                writeln!(f, "{}", recall_note(r))?;
            }
        }
        if self.protocols.is_empty() {
            write_table(f, &[self.ap_group()])?;
        }
        if !self.by_range.is_empty() {
            write!(f, "\nAP by range\n{}", self.range_table())?;
        }
        if !self.per_class.is_empty() {
            write!(f, "\nAP per class\n{}", self.per_class_table())?;
        }
        if let Some(localization) = &self.localization {
            write!(f, "\nBox errors\n{}", localization.to_markdown())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::matching::tests::{car, det, label};
    use super::super::{EvalConfig, Evaluator, FrameEval};

    #[test]
    fn markdown_has_one_column_per_metric_and_the_same_values() {
        // One hit, one false positive ranked above it: AP 50 %, recall 1 at score 0.6.
        let frame = FrameEval {
            detections: vec![det(car(10.0, 0.0), 0.6), det(car(-20.0, 5.0), 0.9)],
            ground_truth: vec![label(car(10.0, 0.0), 5)],
        };
        let mut evaluator = Evaluator::default();
        evaluator.add(frame).unwrap();
        let report = evaluator.report(&EvalConfig::default()).unwrap();
        let markdown = report.to_markdown();
        let tables: Vec<&str> = markdown
            .lines()
            .filter(|l| l.starts_with("| AP (%) IoU0.5 |"))
            .collect();
        assert_eq!(tables.len(), 2, "{markdown}");
        assert!(tables[0].contains("| ADE (cm) recall0.7 | ADE (cm) recall0.9 |"));
        assert!(tables[0].contains("| TCR IoU0.05 (%) recall0.7 |"));
        assert!(tables[1].contains("| L2 @ 3s (cm) recall0.8 |"));
        let columns = tables[0].matches(" | ").count() + 1;
        let rule = markdown.lines().find(|l| l.starts_with("| ---:")).unwrap();
        assert_eq!(rule.matches("---:").count(), columns);
        assert!(markdown.contains("| 50.00 | 50.00 |"), "{markdown}");
        assert!(markdown.contains(
            "- recall0.7: score >= 0.600, 2 kept, 1 true positives; TCR with true futures \
             0.000 % at IoU0.05, 0.000 % at IoU0.1"
        ));
        assert!(markdown.starts_with(&report.to_string().lines().next().unwrap().to_string()));
    }

    #[test]
    fn ap_by_range_scores_each_band_on_its_own() {
        // 0–30 m: one label, found. 30–50 m: one label missed, one false positive beside it.
        // Beyond 50 m: outside the region, in no band.
        let frame = FrameEval {
            detections: vec![
                det(car(10.0, 0.0), 0.5),
                det(car(40.0, 10.0), 0.9),
                det(car(60.0, 0.0), 0.9),
            ],
            ground_truth: vec![
                label(car(10.0, 0.0), 5),
                label(car(40.0, 0.0), 5),
                label(car(60.0, 0.0), 5),
            ],
        };
        let mut evaluator = Evaluator::default();
        evaluator.add(frame).unwrap();
        let report = evaluator.report(&EvalConfig::default()).unwrap();
        let bands: Vec<_> = (report.by_range.iter())
            .map(|b| (b.from_m, b.to_m, b.labels, b.average_precision[0].ap))
            .collect();
        assert_eq!(
            bands,
            [(0.0, 30.0, 1, Some(1.0)), (30.0, 50.0, 1, Some(0.0))]
        );
        assert!(report
            .to_markdown()
            .contains("| 0–30 m | 1 | 100.00 | 100.00 |"));
        for edges in [vec![30.0], vec![30.0, 10.0], vec![-1.0, 10.0]] {
            let config = EvalConfig {
                ap_range_edges_m: edges,
                ..EvalConfig::default()
            };
            assert!(evaluator.report(&config).is_err());
        }
    }
}
