//! Tracking metrics over contiguous sequences: CLEAR-MOT (Bernardin & Stiefelhagen, 2008) —
//! MOTA, ID switches, fragmentations — and the mostly-tracked / mostly-lost ratios (Li et
//! al., 2009), as KITTI's tracking benchmark reports them.
//!
//! Per frame, a ground-truth vehicle and a hypothesis (a published actor with a track id,
//! scoring at least the operating point's threshold) correspond when their BEV IoU is at least
//! [`TrackingConfig::match_iou`]. Correspondences of the previous frame are kept while they
//! still overlap that much; the rest are assigned by the Kuhn–Munkres algorithm at greatest
//! total IoU. An ID switch is a ground-truth track matched to another track id than the last
//! one it was matched to; a fragmentation is a ground-truth track matched again after frames in
//! which it was seen but not matched.

use std::collections::HashMap;

use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;
use serde::{Deserialize, Serialize};

use super::{EvalActor, EvalRegion};
use crate::boxes::BevBox;

/// What counts as a match, where, and at which scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackingConfig {
    /// Least BEV IoU of a correspondence.
    pub match_iou: f32,
    pub region: EvalRegion,
    /// One operating point per score threshold (hypotheses below it are left out).
    pub score_thresholds: Vec<f32>,
    /// A ground-truth track matched in at least this share of its frames is mostly tracked; in
    /// at most `1 − mostly_tracked` of them, mostly lost.
    pub mostly_tracked: f64,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            match_iou: 0.5,
            region: EvalRegion::NUSCENES,
            score_thresholds: vec![0.3, 0.4, 0.5, 0.6],
            mostly_tracked: 0.8,
        }
    }
}

/// One published actor of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackHypothesis {
    pub track_id: u32,
    pub bbox: BevBox,
    pub score: f32,
}

/// The state of one ground-truth track.
#[derive(Debug, Clone, Default)]
struct TruthTrack {
    frames: u64,
    matched_frames: u64,
    /// The track id it was last matched to.
    last_hypothesis: Option<u32>,
    /// Matched in the last frame it was seen.
    matched_last: bool,
    /// Pairs of successive frames in which it was matched both times, and those of them in
    /// which both matches had the same track id.
    matched_pairs: u64,
    kept_pairs: u64,
}

/// The counts of one operating point.
#[derive(Debug, Clone, Default)]
struct Counts {
    /// Ground-truth tracks of the current sequence, by id.
    truth_tracks: HashMap<u32, TruthTrack>,
    /// Those of finished sequences (their ids may come again).
    archived: Vec<TruthTrack>,
    /// Last frame's correspondences, ground truth → hypothesis.
    previous: HashMap<u32, u32>,
    ground_truth: u64,
    matches: u64,
    misses: u64,
    false_positives: u64,
    id_switches: u64,
    fragmentations: u64,
    iou_sum: f64,
}

/// Accumulates frames of sequences; [`Self::report`] gives the table.
#[derive(Debug, Clone)]
pub struct TrackingEvaluator {
    config: TrackingConfig,
    points: Vec<Counts>,
    sequences: u64,
    frames: u64,
}

/// The figures of one operating point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingReport {
    pub min_score: f32,
    /// 1 − (misses + false positives + ID switches) / ground-truth objects.
    pub mota: f64,
    /// Mean IoU of the matches.
    pub motp_iou: f64,
    pub ground_truth_objects: u64,
    pub ground_truth_tracks: u64,
    pub misses: u64,
    pub false_positives: u64,
    pub id_switches: u64,
    pub id_switches_per_100_tracks: f64,
    pub fragmentations: u64,
    pub mostly_tracked_ratio: f64,
    pub mostly_lost_ratio: f64,
    /// Of the ground-truth tracks matched in at least [`ID_KEPT_MIN_FRAMES`] frames, the
    /// lowest share of successive matched frames that kept one track id; `None` without such
    /// a track.
    pub lowest_id_kept_share: Option<f64>,
}

/// Matched frames a ground-truth track needs to count in
/// [`TrackingReport::lowest_id_kept_share`].
pub const ID_KEPT_MIN_FRAMES: u64 = 10;

/// Every operating point of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingSummary {
    pub match_iou: f32,
    pub sequences: u64,
    pub frames: u64,
    pub points: Vec<TrackingReport>,
}

impl TrackingEvaluator {
    pub fn new(config: TrackingConfig) -> Self {
        let points = vec![Counts::default(); config.score_thresholds.len()];
        Self {
            config,
            points,
            sequences: 0,
            frames: 0,
        }
    }

    /// The next frames belong to a new sequence: ground-truth and track ids start over.
    pub fn start_sequence(&mut self) {
        self.sequences += 1;
        for counts in &mut self.points {
            counts.previous.clear();
            let finished = std::mem::take(&mut counts.truth_tracks);
            counts.archived.extend(finished.into_values());
        }
    }

    /// One frame: the vehicles `truth` (those seen by the LiDAR in the region count) and the
    /// published `hypotheses`, all in the frame's `base_link`.
    pub fn add_frame(&mut self, truth: &[EvalActor], hypotheses: &[TrackHypothesis]) {
        if self.sequences == 0 {
            self.sequences = 1;
        }
        self.frames += 1;
        let region = self.config.region;
        let truth: Vec<&EvalActor> = truth
            .iter()
            .filter(|a| a.num_lidar_points > 0 && region.contains(&a.bbox))
            .collect();
        for (counts, &min_score) in self.points.iter_mut().zip(&self.config.score_thresholds) {
            let kept: Vec<&TrackHypothesis> = hypotheses
                .iter()
                .filter(|h| h.score >= min_score && region.contains(&h.bbox))
                .collect();
            counts.add_frame(&truth, &kept, self.config.match_iou);
        }
    }

    pub fn report(&self) -> TrackingSummary {
        TrackingSummary {
            match_iou: self.config.match_iou,
            sequences: self.sequences,
            frames: self.frames,
            points: self
                .points
                .iter()
                .zip(&self.config.score_thresholds)
                .map(|(counts, &min_score)| counts.report(min_score, self.config.mostly_tracked))
                .collect(),
        }
    }
}

impl Counts {
    fn add_frame(&mut self, truth: &[&EvalActor], hypotheses: &[&TrackHypothesis], min_iou: f32) {
        let mut pairs: Vec<(usize, usize, f32)> = Vec::new();
        let (mut truth_free, mut hypothesis_free) =
            (vec![true; truth.len()], vec![true; hypotheses.len()]);
        // Last frame's correspondences hold while they still overlap enough.
        for (t, actor) in truth.iter().enumerate() {
            let Some(&previous) = self.previous.get(&actor.track_id) else {
                continue;
            };
            if let Some(h) = (0..hypotheses.len())
                .find(|&h| hypothesis_free[h] && hypotheses[h].track_id == previous)
            {
                let iou = actor.bbox.iou(&hypotheses[h].bbox);
                if iou >= min_iou {
                    pairs.push((t, h, iou));
                    truth_free[t] = false;
                    hypothesis_free[h] = false;
                }
            }
        }
        let (free_t, free_h): (Vec<usize>, Vec<usize>) = (
            (0..truth.len()).filter(|&t| truth_free[t]).collect(),
            (0..hypotheses.len())
                .filter(|&h| hypothesis_free[h])
                .collect(),
        );
        pairs.extend(assign_by_iou(truth, hypotheses, &free_t, &free_h, min_iou));

        let mut matched_truth = vec![None; truth.len()];
        for &(t, h, iou) in &pairs {
            matched_truth[t] = Some(hypotheses[h].track_id);
            self.iou_sum += f64::from(iou);
        }
        self.previous.clear();
        for (actor, matched) in truth.iter().zip(&matched_truth) {
            let track = self.truth_tracks.entry(actor.track_id).or_default();
            track.frames += 1;
            match *matched {
                Some(hypothesis) => {
                    track.matched_frames += 1;
                    if track.matched_last {
                        track.matched_pairs += 1;
                        if track.last_hypothesis == Some(hypothesis) {
                            track.kept_pairs += 1;
                        }
                    }
                    if track.last_hypothesis.is_some_and(|last| last != hypothesis) {
                        self.id_switches += 1;
                    }
                    if track.last_hypothesis.is_some() && !track.matched_last {
                        self.fragmentations += 1;
                    }
                    track.last_hypothesis = Some(hypothesis);
                    track.matched_last = true;
                    self.previous.insert(actor.track_id, hypothesis);
                }
                None => track.matched_last = false,
            }
        }
        self.ground_truth += truth.len() as u64;
        self.matches += pairs.len() as u64;
        self.misses += (truth.len() - pairs.len()) as u64;
        self.false_positives += (hypotheses.len() - pairs.len()) as u64;
    }

    fn report(&self, min_score: f32, mostly_tracked: f64) -> TrackingReport {
        let tracks: Vec<&TruthTrack> = self
            .archived
            .iter()
            .chain(self.truth_tracks.values())
            .collect();
        let share = |t: &&TruthTrack| t.matched_frames as f64 / t.frames.max(1) as f64;
        let count = tracks.len().max(1) as f64;
        let ratio = |keep: &dyn Fn(f64) -> bool| {
            tracks.iter().filter(|t| keep(share(t))).count() as f64 / count
        };
        let errors = self.misses + self.false_positives + self.id_switches;
        TrackingReport {
            min_score,
            mota: 1.0 - errors as f64 / self.ground_truth.max(1) as f64,
            motp_iou: self.iou_sum / self.matches.max(1) as f64,
            ground_truth_objects: self.ground_truth,
            ground_truth_tracks: tracks.len() as u64,
            misses: self.misses,
            false_positives: self.false_positives,
            id_switches: self.id_switches,
            id_switches_per_100_tracks: 100.0 * self.id_switches as f64 / count,
            fragmentations: self.fragmentations,
            mostly_tracked_ratio: ratio(&|s| s >= mostly_tracked),
            mostly_lost_ratio: ratio(&|s| s <= 1.0 - mostly_tracked),
            lowest_id_kept_share: tracks
                .iter()
                .filter(|t| t.matched_frames >= ID_KEPT_MIN_FRAMES && t.matched_pairs > 0)
                .map(|t| t.kept_pairs as f64 / t.matched_pairs as f64)
                .min_by(f64::total_cmp),
        }
    }
}

/// The free truth–hypothesis pairs at greatest total IoU, each at least `min_iou`.
fn assign_by_iou(
    truth: &[&EvalActor],
    hypotheses: &[&TrackHypothesis],
    free_truth: &[usize],
    free_hypotheses: &[usize],
    min_iou: f32,
) -> Vec<(usize, usize, f32)> {
    if free_truth.is_empty() || free_hypotheses.is_empty() {
        return Vec::new();
    }
    let iou = |t: usize, h: usize| {
        truth[free_truth[t]]
            .bbox
            .iou(&hypotheses[free_hypotheses[h]].bbox)
    };
    // Rows must not outnumber columns: one dummy column per row scores 0 (left unmatched).
    let (rows, columns) = (free_truth.len(), free_hypotheses.len() + free_truth.len());
    let weights = Matrix::from_fn(rows, columns, |(t, h)| {
        if h >= free_hypotheses.len() {
            return 0;
        }
        let overlap = iou(t, h);
        if overlap >= min_iou {
            (f64::from(overlap) * 1e6).round() as i64
        } else {
            0
        }
    });
    let (_, assigned) = kuhn_munkres(&weights);
    assigned
        .into_iter()
        .enumerate()
        .filter(|&(_, h)| h < free_hypotheses.len())
        .filter_map(|(t, h)| {
            let overlap = iou(t, h);
            (overlap >= min_iou).then_some((free_truth[t], free_hypotheses[h], overlap))
        })
        .collect()
}

/// The tracking table's columns, and [`cells`] of one operating point in them.
const COLUMNS: [&str; 13] = [
    "score ≥",
    "MOTA",
    "MOTP (IoU)",
    "GT objects",
    "GT tracks",
    "misses",
    "FP",
    "ID switches",
    "per 100 tracks",
    "fragmentations",
    "mostly tracked",
    "mostly lost",
    "id kept, worst track (%)",
];

fn cells(p: &TrackingReport) -> [String; 13] {
    [
        format!("{:.2}", p.min_score),
        format!("{:.3}", p.mota),
        format!("{:.3}", p.motp_iou),
        p.ground_truth_objects.to_string(),
        p.ground_truth_tracks.to_string(),
        p.misses.to_string(),
        p.false_positives.to_string(),
        p.id_switches.to_string(),
        format!("{:.2}", p.id_switches_per_100_tracks),
        p.fragmentations.to_string(),
        format!("{:.1} %", 100.0 * p.mostly_tracked_ratio),
        format!("{:.1} %", 100.0 * p.mostly_lost_ratio),
        p.lowest_id_kept_share
            .map_or("-".into(), |s| format!("{:.1}", 100.0 * s)),
    ]
}

impl TrackingSummary {
    fn title(&self) -> String {
        format!(
            "CLEAR-MOT at BEV IoU {}, {} sequences, {} frames.",
            self.match_iou, self.sequences, self.frames
        )
    }

    /// The table as Markdown.
    pub fn to_markdown(&self) -> String {
        let row = |cells: &[&str]| format!("| {} |\n", cells.join(" | "));
        let mut out = format!("{}\n\n", self.title());
        out += &row(&COLUMNS);
        out += &row(&[("---:"); COLUMNS.len()]);
        for p in &self.points {
            let cells = cells(p);
            out += &row(&cells.each_ref().map(String::as_str));
        }
        out
    }
}

impl std::fmt::Display for TrackingSummary {
    /// The same table as [`Self::to_markdown`], its columns aligned for a terminal.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let rows: Vec<[String; 13]> = self.points.iter().map(cells).collect();
        let widths: Vec<usize> = (0..COLUMNS.len())
            .map(|c| {
                rows.iter()
                    .map(|r| r[c].chars().count())
                    .chain([COLUMNS[c].chars().count()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |cells: &mut dyn Iterator<Item = &str>| {
            cells
                .zip(&widths)
                .map(|(cell, &width)| format!("{cell:>width$}"))
                .collect::<Vec<_>>()
                .join(" | ")
        };
        writeln!(f, "Tracking: {}", self.title())?;
        writeln!(f, "  {}", line(&mut COLUMNS.iter().copied()))?;
        for r in &rows {
            writeln!(f, "  {}", line(&mut r.iter().map(String::as_str)))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(track_id: u32, x_m: f32) -> EvalActor {
        EvalActor {
            track_id,
            bbox: BevBox::new(x_m, 0.0, 4.0, 2.0, 0.0),
            class: None,
            num_lidar_points: 30,
            future: vec![],
        }
    }

    fn hypothesis(track_id: u32, x_m: f32) -> TrackHypothesis {
        TrackHypothesis {
            track_id,
            bbox: BevBox::new(x_m, 0.0, 4.0, 2.0, 0.0),
            score: 0.9,
        }
    }

    fn one_point() -> TrackingEvaluator {
        TrackingEvaluator::new(TrackingConfig {
            score_thresholds: vec![0.5],
            ..TrackingConfig::default()
        })
    }

    #[test]
    fn a_perfect_track_scores_mota_1() {
        let mut eval = one_point();
        for k in 0..10 {
            let x = 10.0 + k as f32;
            eval.add_frame(&[truth(7, x)], &[hypothesis(3, x)]);
        }
        let p = &eval.report().points[0];
        assert_eq!((p.mota, p.id_switches, p.fragmentations), (1.0, 0, 0));
        assert_eq!(p.lowest_id_kept_share, Some(1.0));
        assert_eq!((p.ground_truth_objects, p.ground_truth_tracks), (10, 1));
        assert_eq!(p.mostly_tracked_ratio, 1.0);
    }

    #[test]
    fn a_new_id_is_a_switch_a_gap_is_a_fragmentation_and_extras_are_false_positives() {
        let mut eval = one_point();
        eval.add_frame(&[truth(1, 10.0)], &[hypothesis(5, 10.0)]);
        eval.add_frame(&[truth(1, 11.0)], &[hypothesis(6, 11.0)]); // switch
        eval.add_frame(&[truth(1, 12.0)], &[]); // miss
        eval.add_frame(
            &[truth(1, 13.0)],
            &[hypothesis(6, 13.0), hypothesis(9, 30.0)],
        ); // fragmentation, FP
        let p = &eval.report().points[0];
        assert_eq!(
            (p.id_switches, p.fragmentations, p.misses, p.false_positives),
            (1, 1, 1, 1)
        );
        assert!((p.mota - (1.0 - 3.0 / 4.0)).abs() < 1e-12, "{p:?}");
        assert_eq!(p.mostly_tracked_ratio, 0.0, "3 of 4 frames is not 80 %");
    }

    #[test]
    fn a_kept_correspondence_beats_a_slightly_better_newcomer() {
        let mut eval = one_point();
        eval.add_frame(&[truth(1, 10.0)], &[hypothesis(5, 10.0)]);
        // Track 5 drifts 0.3 m; a duplicate sits exactly on the truth: no switch to it.
        eval.add_frame(
            &[truth(1, 11.0)],
            &[hypothesis(5, 11.3), hypothesis(8, 11.0)],
        );
        let p = &eval.report().points[0];
        assert_eq!((p.id_switches, p.false_positives), (0, 1));
    }

    #[test]
    fn sequences_do_not_share_ids_and_the_unseen_do_not_count() {
        let mut eval = one_point();
        eval.add_frame(&[truth(1, 10.0)], &[hypothesis(1, 10.0)]);
        eval.start_sequence();
        let mut unseen = truth(2, 20.0);
        unseen.num_lidar_points = 0;
        eval.add_frame(&[truth(1, 10.0), unseen], &[hypothesis(2, 10.0)]);
        let report = eval.report();
        let p = &report.points[0];
        assert_eq!(
            (p.id_switches, p.ground_truth_tracks, p.ground_truth_objects),
            (0, 2, 2)
        );
        assert_eq!(report.sequences, 2);
    }
}
