//! Scoring the ablation's variants and writing the paper's Tables I–IV with our numbers beside
//! the paper's.
//!
//! Every variant shares the base model's frozen detector, so all of them (and the base model)
//! are scored in one pass over each split ([`evaluate_shared_detector`]): each frame is
//! simulated, voxelized and detected once. Results are kept as `OUT/<name>/eval_<split>.json`
//! ([`SplitResult`]) and reused while the split's scenes and frames are unchanged; training a
//! variant again removes its results.
//!
//! The simulator's splits stand in for the paper's datasets: `test-interact` for
//! ATG4D-interact (Tables III–IV), `test` for ATG4D-eval (Table I) and nuScenes (Tables II–IV).
//! ADE, FDE and TCR are taken at 90 % recall with association IoU 0.1 (§IV), TCR at collision
//! IoU 0.05 on the ATG4D stand-ins and 0.1 on the nuScenes one, as the paper's tables do.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{AblationError, Interaction, PaperTable, Variant, VariantRun, VARIANTS};
use crate::dataset::FrameSelection;
use crate::evaluation::{evaluate_shared_detector, SplitEval, SplitResult};
use crate::files;
use crate::inference::TrainedModel;
use crate::metrics::{AtRecall, DisplacementMetric, RecallMetrics};
use crate::model::prediction::{AttentionNormalization, RelativeFrame};
use crate::sim::Split;
use crate::train::TrainParams;

/// Largest result file read back [bytes].
const MAX_RESULT_BYTES: u64 = 16 << 20;

/// Where the base model's results are kept under the output folder (no variant has this name).
pub const BASE_FOLDER: &str = "base";

/// The first and last lines of the generated block in a results file: the text between them
/// is replaced, everything else is kept.
pub const BEGIN_MARKER: &str = "<!-- itx ablate: generated tables begin -->";
pub const END_MARKER: &str = "<!-- itx ablate: generated tables end -->";

/// The two splits every variant is scored on.
#[derive(Debug, Clone, PartialEq)]
pub struct AblationEval {
    /// Stands for ATG4D-interact (Tables III and IV).
    pub interact: SplitEval,
    /// Stands for ATG4D-eval (Table I) and nuScenes (Tables II–IV).
    pub test: SplitEval,
}

impl Default for AblationEval {
    /// The committed model's test protocol (10 scenes × 10 frames); test-interact keeps only
    /// the frames around blocking events (about 1 in 20), so it runs over 120 scenes: with 40,
    /// its 366 kept detections gave a TCR a standard error of about 2 points, as large as the
    /// differences between variants.
    fn default() -> Self {
        Self {
            interact: SplitEval {
                split: Split::TestInteract,
                scenes: 120,
                ..SplitEval::default()
            },
            test: SplitEval::default(),
        }
    }
}

/// One model's results on both splits.
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    pub interact: SplitResult,
    pub test: SplitResult,
}

/// Everything the tables show.
#[derive(Debug, Clone)]
pub struct AblationResults {
    pub eval: AblationEval,
    /// The settings every variant trained with.
    pub settings: TrainParams,
    /// The weight of the collision term in the variants with the collision loss.
    pub collision_weight: f32,
    /// The jointly trained base model, scored like the variants.
    pub base: Scores,
    /// The finished variants with results, in [`VARIANTS`] order.
    pub variants: Vec<(&'static Variant, Scores)>,
}

fn result_path(folder: &Path, split: Split) -> PathBuf {
    folder.join(format!("eval_{}.json", split.name().replace('-', "_")))
}

/// Removes `folder`'s results (its model is about to change).
pub(super) fn forget_results(folder: &Path, eval: &AblationEval) {
    for split in [eval.interact.split, eval.test.split] {
        // A missing file is what we want; any other failure shows up when results are read.
        let _ = std::fs::remove_file(result_path(folder, split));
    }
}

/// `folder`'s saved result of `options`, if there is one for exactly these scenes and frames.
fn saved_result(folder: &Path, options: &SplitEval) -> Option<SplitResult> {
    let path = result_path(folder, options.split);
    let bytes = files::read_bytes(&path, MAX_RESULT_BYTES, "saved result").ok()?;
    let result: SplitResult = serde_json::from_slice(&bytes).ok()?;
    let first = options.split.seeds().start;
    let same = result.seeds == [first, first + options.scenes as u64]
        && result.frames_simulated == options.scenes * options.frames_per_scene
        && result.interact_only == options.split.interact_only();
    same.then_some(result)
}

/// Scores `base` and the variants of `runs` (trained, in their folders) that lack results on
/// either split, writes their results, then gathers the results of every finished variant
/// under `out_dir` — also those trained by earlier calls with `--only`.
pub fn evaluate(
    base: &TrainedModel,
    out_dir: &Path,
    runs: &[VariantRun],
    settings: &TrainParams,
    collision_weight: f32,
    eval: &AblationEval,
    progress: bool,
) -> Result<AblationResults, AblationError> {
    let failed = |what: &str| {
        let what = what.to_owned();
        move |reason: String| AblationError::Evaluation { what, reason }
    };
    let base_folder = out_dir.join(BASE_FOLDER);
    std::fs::create_dir_all(&base_folder)
        .map_err(|e| failed(BASE_FOLDER)(format!("{}: {e}", base_folder.display())))?;
    for options in [&eval.interact, &eval.test] {
        let mut folders = Vec::new();
        let mut models = Vec::new();
        if saved_result(&base_folder, options).is_none() {
            folders.push(base_folder.clone());
            models.push(None);
        }
        for run in runs {
            if saved_result(&run.folder, options).is_none() {
                let model = TrainedModel::load(&run.folder, base.device())
                    .map_err(|e| failed(run.variant.name)(e.to_string()))?;
                folders.push(run.folder.clone());
                models.push(Some(model));
            }
        }
        if folders.is_empty() {
            continue;
        }
        if progress {
            println!(
                "scoring {} model(s) on {} ({} scenes × {} frames)",
                folders.len(),
                options.split.name(),
                options.scenes,
                options.frames_per_scene
            );
        }
        let refs: Vec<&TrainedModel> = models.iter().map(|m| m.as_ref().unwrap_or(base)).collect();
        let results = evaluate_shared_detector(&refs, options, progress)
            .map_err(|e| failed(options.split.name())(e.to_string()))?;
        for (folder, result) in folders.iter().zip(results) {
            let path = result_path(folder, options.split);
            let json =
                serde_json::to_string_pretty(&result).map_err(|e| failed("json")(e.to_string()))?;
            std::fs::write(&path, json + "\n")
                .map_err(|e| failed("results")(format!("{}: {e}", path.display())))?;
        }
    }
    let scores = |folder: &Path| {
        Some(Scores {
            interact: saved_result(folder, &eval.interact)?,
            test: saved_result(folder, &eval.test)?,
        })
    };
    let base_scores = scores(&base_folder)
        .ok_or_else(|| failed(BASE_FOLDER)("results were not written".into()))?;
    let variants = VARIANTS
        .iter()
        .filter_map(|v| Some((v, scores(&out_dir.join(v.name))?)))
        .collect();
    Ok(AblationResults {
        eval: eval.clone(),
        settings: settings.clone(),
        collision_weight,
        base: base_scores,
        variants,
    })
}

/// Which split a column reads.
#[derive(Debug, Clone, Copy)]
enum On {
    Interact,
    Test,
}

/// One metric column of a paper table.
#[derive(Debug, Clone, Copy)]
enum Column {
    Ap(On, f32),
    /// A displacement at `recall` of the protocol associating at `association_iou`.
    Displacement {
        on: On,
        association_iou: f32,
        recall: f32,
        metric: DisplacementMetric,
    },
    Tcr {
        on: On,
        association_iou: f32,
        recall: f32,
        collision_iou: f32,
        /// With the kept true positives moved along their true futures (our diagnostic).
        true_futures: bool,
    },
}

const fn ade(on: On, recall: f32) -> Column {
    displacement(on, 0.1, recall, DisplacementMetric::Ade)
}

const fn fde(on: On, recall: f32) -> Column {
    displacement(on, 0.1, recall, DisplacementMetric::Fde)
}

const fn displacement(
    on: On,
    association_iou: f32,
    recall: f32,
    metric: DisplacementMetric,
) -> Column {
    Column::Displacement {
        on,
        association_iou,
        recall,
        metric,
    }
}

const fn tcr(on: On, association_iou: f32, recall: f32, collision_iou: f32) -> Column {
    Column::Tcr {
        on,
        association_iou,
        recall,
        collision_iou,
        true_futures: false,
    }
}

/// The columns of the true-future table: TCR at 90 % recall, IoU 0.05, on both splits, with
/// the predicted futures and with the true ones.
fn true_future_columns() -> Vec<Column> {
    [On::Interact, On::Test]
        .into_iter()
        .flat_map(|on| {
            [false, true].map(|true_futures| Column::Tcr {
                on,
                association_iou: 0.1,
                recall: 0.9,
                collision_iou: 0.05,
                true_futures,
            })
        })
        .collect()
}

const fn l2(recall: f32, t_s: f32) -> Column {
    displacement(On::Test, 0.5, recall, DisplacementMetric::L2At { t_s })
}

/// Our columns of each table, in the order of [`PaperTable::columns`].
fn columns(table: PaperTable) -> Vec<Column> {
    use On::{Interact, Test};
    match table {
        PaperTable::I => vec![
            Column::Ap(Test, 0.5),
            Column::Ap(Test, 0.7),
            ade(Test, 0.7),
            ade(Test, 0.9),
            fde(Test, 0.7),
            fde(Test, 0.9),
            tcr(Test, 0.1, 0.7, 0.05),
            tcr(Test, 0.1, 0.9, 0.05),
        ],
        PaperTable::II => vec![
            Column::Ap(Test, 0.5),
            Column::Ap(Test, 0.7),
            l2(0.6, 0.0),
            l2(0.8, 0.0),
            l2(0.6, 1.0),
            l2(0.8, 1.0),
            l2(0.6, 3.0),
            l2(0.8, 3.0),
            tcr(Test, 0.5, 0.6, 0.1),
            tcr(Test, 0.5, 0.8, 0.1),
        ],
        PaperTable::III | PaperTable::IV => vec![
            Column::Ap(Interact, 0.7),
            ade(Interact, 0.9),
            fde(Interact, 0.9),
            tcr(Interact, 0.1, 0.9, 0.05),
            Column::Ap(Test, 0.5),
            ade(Test, 0.9),
            fde(Test, 0.9),
            tcr(Test, 0.1, 0.9, 0.1),
        ],
    }
}

impl Column {
    /// Our value as the paper prints it (AP and TCR in %, displacements in cm): `n/r` where
    /// the recall is not reached, `–` where it is undefined.
    fn cell(&self, scores: &Scores) -> String {
        let report = |on: On| match on {
            On::Interact => &scores.interact.report,
            On::Test => &scores.test.report,
        };
        let at = |on: On, association_iou: f32, recall: f32| {
            report(on).at_recall(association_iou, recall)
        };
        let show = |value: Option<f32>, decimals: usize| {
            value.map_or("–".into(), |v| format!("{v:.decimals$}"))
        };
        let measured = |outcome: Option<&AtRecall>,
                        value: &dyn Fn(&RecallMetrics) -> Option<f32>,
                        decimals| match outcome {
            Some(AtRecall::Reached(m)) => show(value(m), decimals),
            Some(AtRecall::Unreachable { .. }) => "n/r".into(),
            _ => "–".into(),
        };
        match *self {
            Column::Ap(on, iou) => show(report(on).ap_at(iou).map(|ap| 100.0 * ap), 2),
            Column::Displacement {
                on,
                association_iou,
                recall,
                metric,
            } => measured(
                at(on, association_iou, recall),
                &|m| m.displacement_cm(metric),
                1,
            ),
            Column::Tcr {
                on,
                association_iou,
                recall,
                collision_iou,
                true_futures,
            } => measured(
                at(on, association_iou, recall),
                &|m| {
                    let c = m.collision_at(collision_iou)?;
                    Some(
                        100.0
                            * if true_futures {
                                c.rate_with_true_futures
                            } else {
                                c.rate
                            },
                    )
                },
                3,
            ),
        }
    }
}

impl Variant {
    /// What the variant is, in the paper's words.
    pub fn describe(&self) -> String {
        let Some(stage) = self.second_stage else {
            return "single stage".into();
        };
        let mut parts = vec!["two stage".to_owned()];
        parts.push(match stage.interaction {
            Interaction::Independent => "no interaction".into(),
            Interaction::SocialPool => "SocialPooling".into(),
            Interaction::ConvSocialPool => "ConvSocialPooling".into(),
            Interaction::Transformer {
                relative_frame,
                normalization,
            } => {
                let normalization = match normalization {
                    AttentionNormalization::Sigmoid => "sigmoid",
                    AttentionNormalization::Softmax => "softmax",
                };
                let frame = match relative_frame {
                    RelativeFrame::None => "no relative location",
                    RelativeFrame::Global => "global frame",
                    RelativeFrame::Actor => "actor frame",
                };
                format!("Transformer ({normalization}, {frame})")
            }
        });
        if stage.recurrent {
            parts.push("recurrent".into());
        }
        if stage.refine {
            parts.push("refine".into());
        }
        if self.collision_loss {
            parts.push("collision loss".into());
        }
        parts.join(", ")
    }
}

/// The training frames of `settings`, in words.
fn training_frames(settings: &TrainParams) -> String {
    let (scenes, frames) = (settings.train_scenes, settings.frames_per_scene);
    match settings.frame_selection {
        FrameSelection::All => format!("{scenes} training scenes × {frames} frames"),
        FrameSelection::Interact => format!(
            "the frames the interact selector keeps of {scenes} training scenes × {frames} frames"
        ),
    }
}

impl AblationResults {
    /// The generated block: how the numbers were made, then Tables III, IV, I and II, each
    /// cell `ours (paper)`.
    pub fn to_markdown(&self) -> String {
        let s = &self.settings;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Each variant's prediction stage trained {} steps (batch {}, learning rate {}, seed {}, \
             warm-up {} steps, ground-truth actors for the first {} steps, collision loss weight \
             {}) on the frozen detector of the base model, on {}. Scored \
             on `{}` (scenes {}–{}, {} of {} frames kept by the interact selector) and `{}` \
             (scenes {}–{}, {} frames). Cells read `ours (paper)`; AP and TCR in %, ADE, FDE and \
             L2 in cm; `n/r`: the recall is not reached at that association IoU. The base row is \
             the jointly trained model itself.\n",
            s.steps,
            s.batch_size,
            s.learning_rate,
            s.seed,
            s.warmup_steps,
            s.ground_truth_actor_steps,
            self.collision_weight,
            training_frames(s),
            self.eval.interact.split.name(),
            self.base.interact.seeds[0],
            self.base.interact.seeds[1] - 1,
            self.base.interact.frames_evaluated,
            self.base.interact.frames_simulated,
            self.eval.test.split.name(),
            self.base.test.seeds[0],
            self.base.test.seeds[1] - 1,
            self.base.test.frames_evaluated,
        );
        for (table, title) in [
            (
                PaperTable::III,
                "Table III: prediction architecture and collision loss",
            ),
            (
                PaperTable::IV,
                "Table IV: the Interaction Transformer's attention and relative location",
            ),
            (
                PaperTable::I,
                "Table I: against interaction baselines (test split for ATG4D-eval)",
            ),
            (
                PaperTable::II,
                "Table II: against interaction baselines (test split for nuScenes)",
            ),
        ] {
            let _ = writeln!(out, "#### {title}\n");
            out.push_str(&self.table(&columns(table), table.columns(), Some(table)));
            out.push('\n');
        }
        let _ = writeln!(
            out,
            "#### TCR with true futures (our diagnostic, not the paper's)\n\n\
             TCR at 90 % recall (association IoU 0.1, collision IoU 0.05) with each model's \
             predicted futures, and with every kept true positive moved along its label's true \
             future instead: what is left comes from the detections themselves (the rate of \
             perfect futures on these boxes, not a bound: a stage can steer boxes that are too \
             long or misplaced clear of each other, below it).\n"
        );
        out.push_str(&self.table(
            &true_future_columns(),
            &[
                "ATG4D-interact TCR recall0.9",
                "ATG4D-interact TCR recall0.9, true futures",
                "ATG4D-eval TCR recall0.9",
                "ATG4D-eval TCR recall0.9, true futures",
            ],
            None,
        ));
        out
    }

    /// One table: a row per variant (those with a row in the paper's `table`, with the paper's
    /// values beside ours; every variant where `table` is `None`), then the base model.
    fn table(&self, columns: &[Column], headings: &[&str], table: Option<PaperTable>) -> String {
        let mut out = format!("| variant | {} |\n", headings.join(" | "));
        out.push_str(&format!("| --- |{}\n", " ---: |".repeat(columns.len())));
        let mut row = |name: String, scores: &Scores, paper: Option<&[f64]>| {
            let cells: Vec<String> = columns
                .iter()
                .enumerate()
                .map(|(i, c)| match paper {
                    Some(values) => format!("{} ({})", c.cell(scores), values[i]),
                    None => c.cell(scores),
                })
                .collect();
            out.push_str(&format!("| {name} | {} |\n", cells.join(" | ")));
        };
        for (variant, scores) in &self.variants {
            let name = format!("`{}`: {}", variant.name, variant.describe());
            match table {
                None => row(name, scores, None),
                Some(table) => {
                    if let Some(paper) = variant.paper.iter().find(|r| r.table == table) {
                        row(name, scores, Some(paper.values));
                    }
                }
            }
        }
        row("base model (joint training)".into(), &self.base, None);
        out
    }
}

/// Writes `block` into the results file at `path` between [`BEGIN_MARKER`] and [`END_MARKER`],
/// keeping the text around them; a file without the markers gets the block appended.
pub fn write_results(path: &Path, block: &str) -> std::io::Result<()> {
    let old = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(e),
    };
    let generated = format!("{BEGIN_MARKER}\n{}{END_MARKER}", block);
    let new = match (old.find(BEGIN_MARKER), old.find(END_MARKER)) {
        (Some(begin), Some(end)) if begin < end => format!(
            "{}{generated}{}",
            &old[..begin],
            &old[end + END_MARKER.len()..]
        ),
        _ if old.is_empty() => format!("{generated}\n"),
        _ => format!("{}\n{generated}\n", old.trim_end()),
    };
    std::fs::write(path, new)
}
