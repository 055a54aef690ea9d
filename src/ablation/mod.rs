//! The ablations of the paper's Tables III and IV (and the interaction baselines of Tables I
//! and II) on one frozen detector: every variant's prediction stage is trained from scratch
//! on the same trained detector, data, seed and number of steps ([`FrozenDetector`]), each
//! into `OUT/<name>/` in the layout `itx train` writes, so evaluation loads it like any model.
//!
//! With the detector frozen, every variant has the same detections: the AP columns of the
//! paper (which come from joint training) cannot differ between variants here; the
//! prediction columns are the comparison. [`report`] scores the variants and writes the tables.

pub mod report;

use std::path::{Path, PathBuf};
use std::time::Instant;

use thiserror::Error;

use crate::dataset::FrameSelection;
use crate::inference::TrainedModel;
use crate::model::prediction::{
    AttentionNormalization, ConvSocialPoolConfig, InteractionConfig, InteractionTransformerConfig,
    PredictionLossConfig, PredictorConfig, RelativeFrame, ResBlockConfig, SecondStageConfig,
    SocialPoolConfig,
};
use crate::model::ModelDescription;
use crate::train::{
    checkpoint_step, same_json, FrozenDetector, RunOptions, TrainConfig, TrainError, TrainParams,
};
pub use report::{AblationEval, AblationResults};

/// Steps every variant trains by default: the quick run. On the committed detector the 12
/// variants train in about 11 min on two CPU cores (measured), after about 13 min caching the
/// frozen detector's outputs on its 2 048 training frames; a weaker detector hands the
/// prediction stage more boxes per frame, and the steps of the recurrent Transformers grow
/// with their square. `docs/results.md` holds a four times longer run on twice the frames.
pub const DEFAULT_STEPS: usize = 3000;

/// A table of the paper a variant reproduces a row of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperTable {
    /// State of the art on ATG4D-eval.
    I,
    /// State of the art on nuScenes val.
    II,
    /// Ablation of the prediction architecture and the collision loss.
    III,
    /// Ablation of the Interaction Transformer.
    IV,
}

impl PaperTable {
    /// The table's metric columns, in its order (AP in %, displacements in cm, TCR in %).
    pub fn columns(self) -> &'static [&'static str] {
        match self {
            Self::I => &[
                "AP IoU0.5",
                "AP IoU0.7",
                "ADE recall0.7",
                "ADE recall0.9",
                "FDE recall0.7",
                "FDE recall0.9",
                "TCR recall0.7",
                "TCR recall0.9",
            ],
            Self::II => &[
                "AP IoU0.5",
                "AP IoU0.7",
                "L2@0s recall0.6",
                "L2@0s recall0.8",
                "L2@1s recall0.6",
                "L2@1s recall0.8",
                "L2@3s recall0.6",
                "L2@3s recall0.8",
                "TCR IoU0.1 recall0.6",
                "TCR IoU0.1 recall0.8",
            ],
            Self::III | Self::IV => &[
                "ATG4D-interact AP IoU0.7",
                "ATG4D-interact ADE recall0.9",
                "ATG4D-interact FDE recall0.9",
                "ATG4D-interact TCR recall0.9",
                "nuScenes AP IoU0.5",
                "nuScenes ADE recall0.9",
                "nuScenes FDE recall0.9",
                "nuScenes TCR recall0.9",
            ],
        }
    }
}

/// One row of a paper table: its values in the order of [`PaperTable::columns`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    pub table: PaperTable,
    pub values: &'static [f64],
}

/// The interaction module of a variant's second stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interaction {
    /// Each actor on its own (a ResBlock).
    Independent,
    SocialPool,
    ConvSocialPool,
    Transformer {
        relative_frame: RelativeFrame,
        normalization: AttentionNormalization,
    },
}

/// A two-stage prediction head.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondStage {
    pub interaction: Interaction,
    pub recurrent: bool,
    pub refine: bool,
}

/// One ablation: what it changes and the paper rows it stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Folder name under the output folder.
    pub name: &'static str,
    /// `None`: single stage (FaF / NeuralMP style).
    pub second_stage: Option<SecondStage>,
    pub collision_loss: bool,
    pub paper: &'static [PaperRow],
}

const ACTOR_SIGMOID: Interaction = Interaction::Transformer {
    relative_frame: RelativeFrame::Actor,
    normalization: AttentionNormalization::Sigmoid,
};

const fn stage(interaction: Interaction, recurrent: bool, refine: bool) -> Option<SecondStage> {
    Some(SecondStage {
        interaction,
        recurrent,
        refine,
    })
}

const fn softmax(relative_frame: RelativeFrame) -> Option<SecondStage> {
    stage(
        Interaction::Transformer {
            relative_frame,
            normalization: AttentionNormalization::Softmax,
        },
        true,
        true,
    )
}

const fn row(table: PaperTable, values: &'static [f64]) -> PaperRow {
    PaperRow { table, values }
}

use PaperTable::{I, II, III, IV};

/// Every variant, Table III's rows first in the paper's order, then Table IV's softmax rows
/// (its sigmoid row is Table III's full model without collision loss), then the pooling
/// baselines of Tables I–II dropped in where the Transformer sits (recurrent, refined, no
/// collision loss, like the "Ours, no collision loss" row they are compared with).
pub const VARIANTS: &[Variant] = &[
    Variant {
        name: "single_stage",
        second_stage: None,
        collision_loss: false,
        paper: &[row(
            III,
            &[79.13, 89.8, 159.6, 2.094, 81.43, 80.5, 134.5, 2.004],
        )],
    },
    Variant {
        name: "two_stage",
        second_stage: stage(Interaction::Independent, false, false),
        collision_loss: false,
        paper: &[row(
            III,
            &[80.31, 87.9, 157.7, 1.893, 82.45, 80.3, 135.1, 2.052],
        )],
    },
    Variant {
        name: "two_stage_collision",
        second_stage: stage(Interaction::Independent, false, false),
        collision_loss: true,
        paper: &[row(
            III,
            &[80.40, 89.7, 159.9, 1.701, 82.55, 80.8, 135.2, 1.667],
        )],
    },
    Variant {
        name: "transformer",
        second_stage: stage(ACTOR_SIGMOID, false, false),
        collision_loss: false,
        paper: &[row(
            III,
            &[80.44, 85.1, 152.4, 0.885, 82.88, 78.4, 130.1, 1.314],
        )],
    },
    Variant {
        name: "transformer_recurrent",
        second_stage: stage(ACTOR_SIGMOID, true, false),
        collision_loss: false,
        paper: &[row(
            III,
            &[80.51, 83.9, 149.3, 0.529, 82.76, 77.0, 126.0, 0.941],
        )],
    },
    Variant {
        name: "transformer_recurrent_refine",
        second_stage: stage(ACTOR_SIGMOID, true, true),
        collision_loss: false,
        paper: &[
            row(III, &[80.46, 83.7, 147.4, 0.354, 82.72, 76.6, 125.2, 0.909]),
            row(IV, &[80.46, 83.7, 147.4, 0.354, 82.72, 76.6, 125.2, 0.909]),
            row(I, &[94.62, 82.18, 52.6, 61.1, 92.1, 104.1, 0.080, 0.126]),
            row(
                II,
                &[
                    82.72, 70.29, 19.6, 22.5, 38.2, 42.7, 112.7, 118.3, 0.057, 0.269,
                ],
            ),
        ],
    },
    Variant {
        name: "full_collision",
        second_stage: stage(ACTOR_SIGMOID, true, true),
        collision_loss: true,
        paper: &[
            row(III, &[80.37, 84.0, 147.9, 0.157, 82.66, 76.8, 124.9, 0.122]),
            row(I, &[94.68, 82.09, 52.6, 61.3, 92.0, 104.4, 0.041, 0.055]),
            row(
                II,
                &[
                    82.66, 70.12, 20.1, 22.9, 38.4, 43.0, 112.4, 117.9, 0.016, 0.058,
                ],
            ),
        ],
    },
    Variant {
        name: "softmax_no_relative",
        second_stage: softmax(RelativeFrame::None),
        collision_loss: false,
        paper: &[row(
            IV,
            &[80.40, 86.9, 155.1, 1.439, 82.56, 79.9, 134.1, 1.923],
        )],
    },
    Variant {
        name: "softmax_global",
        second_stage: softmax(RelativeFrame::Global),
        collision_loss: false,
        paper: &[row(
            IV,
            &[80.33, 85.0, 150.8, 0.853, 82.88, 77.9, 127.1, 1.137],
        )],
    },
    Variant {
        name: "softmax_actor",
        second_stage: softmax(RelativeFrame::Actor),
        collision_loss: false,
        paper: &[row(
            IV,
            &[80.27, 84.6, 149.0, 0.476, 82.94, 77.5, 126.3, 1.043],
        )],
    },
    Variant {
        name: "social_pool",
        second_stage: stage(Interaction::SocialPool, true, true),
        collision_loss: false,
        paper: &[
            row(I, &[94.60, 82.02, 55.4, 63.8, 97.7, 109.2, 0.288, 0.403]),
            row(
                II,
                &[
                    82.53, 70.11, 20.1, 23.1, 39.2, 44.0, 119.9, 127.6, 0.158, 0.881,
                ],
            ),
        ],
    },
    Variant {
        name: "conv_social_pool",
        second_stage: stage(Interaction::ConvSocialPool, true, true),
        collision_loss: false,
        paper: &[
            row(I, &[94.47, 81.98, 55.0, 63.5, 96.5, 108.1, 0.207, 0.310]),
            row(
                II,
                &[
                    82.16, 69.55, 21.2, 24.2, 39.3, 44.2, 117.6, 124.5, 0.174, 0.722,
                ],
            ),
        ],
    },
];

impl Variant {
    pub fn find(name: &str) -> Option<&'static Variant> {
        VARIANTS.iter().find(|v| v.name == name)
    }

    /// The predictor of this variant on `template`'s widths (the base model's predictor: its
    /// feature and hidden widths, horizon, and Transformer widths when it has one).
    pub fn predictor(&self, template: &PredictorConfig) -> PredictorConfig {
        let d = template.d_feature;
        let transformer = match template.second_stage.as_ref().map(|s| &s.interaction) {
            Some(InteractionConfig::Transformer(c)) => c.clone(),
            _ => InteractionTransformerConfig::new(d),
        };
        let second_stage = self.second_stage.map(|s| {
            let interaction = match s.interaction {
                Interaction::Independent => {
                    InteractionConfig::Independent(ResBlockConfig::new(d, transformer.d_hidden))
                }
                Interaction::SocialPool => InteractionConfig::SocialPool(
                    SocialPoolConfig::new(d).with_d_hidden(transformer.d_hidden),
                ),
                Interaction::ConvSocialPool => InteractionConfig::ConvSocialPool(
                    ConvSocialPoolConfig::new(d).with_d_hidden(transformer.d_hidden),
                ),
                Interaction::Transformer {
                    relative_frame,
                    normalization,
                } => InteractionConfig::Transformer(
                    transformer
                        .clone()
                        .with_relative_frame(relative_frame)
                        .with_normalization(normalization),
                ),
            };
            SecondStageConfig::new(interaction)
                .with_recurrent(s.recurrent)
                .with_refine(s.refine)
        });
        PredictorConfig {
            second_stage,
            ..template.clone()
        }
    }

    /// `template` with this variant's collision-loss switch and, when the variant has the
    /// collision loss, `collision_weight` (`None`: the template's). Variants without it get
    /// the default weight, so neither another weight nor a base trained with one retrains
    /// them.
    pub fn prediction_loss(
        &self,
        template: &PredictionLossConfig,
        collision_weight: Option<f32>,
    ) -> PredictionLossConfig {
        let loss = template.clone().with_collision_loss(self.collision_loss);
        match collision_weight {
            Some(weight) if self.collision_loss => loss.with_collision_weight(weight),
            _ if self.collision_loss => loss,
            // The weight of a term the variant does not have: the default, so that variants
            // without the collision loss do not depend on the base's weight either.
            _ => loss.with_collision_weight(PredictionLossConfig::new().collision_weight),
        }
    }

    /// The full config this variant trains with on `base` (its detector, perception and
    /// data) under `settings`, with `collision_weight` as in [`Self::prediction_loss`].
    pub fn train_config(
        &self,
        base: &ModelDescription,
        collision_weight: Option<f32>,
        settings: TrainParams,
    ) -> Result<TrainConfig, TrainError> {
        TrainConfig::with_prediction_stage(
            base,
            self.predictor(&base.model.predictor),
            self.prediction_loss(&base.model.prediction_loss, collision_weight),
            settings,
        )
    }
}

/// What every variant trains on, and at what peak learning rate, where it differs from the
/// base model's training; `None` keeps the base model's value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrainData {
    /// Training scenes (`train.train_scenes`).
    pub scenes: Option<u64>,
    /// Labelled frames simulated per scene (`train.frames_per_scene`).
    pub frames_per_scene: Option<usize>,
    /// Which of a training scene's frames are used (`train.frame_selection`).
    pub selection: Option<FrameSelection>,
    /// Peak learning rate (`train.learning_rate`): a base whose last stage ran at a lower one
    /// would otherwise hand it to variants trained from scratch.
    pub learning_rate: Option<f64>,
}

/// The settings every variant shares: `base`'s (seed, batch, learning rate) with `steps` steps
/// on `data` (and its learning rate, if set), and its warm-up and ground-truth-actor phases scaled by the same factor as the
/// steps, so the schedule keeps its shape.
pub fn settings(base: &TrainParams, steps: usize, data: TrainData) -> TrainParams {
    let scale = |n: usize| (n as u128 * steps as u128 / base.steps.max(1) as u128) as usize;
    TrainParams {
        steps,
        warmup_steps: scale(base.warmup_steps),
        ground_truth_actor_steps: scale(base.ground_truth_actor_steps),
        train_scenes: data.scenes.unwrap_or(base.train_scenes),
        frames_per_scene: data.frames_per_scene.unwrap_or(base.frames_per_scene),
        frame_selection: data.selection.unwrap_or(base.frame_selection),
        learning_rate: data.learning_rate.unwrap_or(base.learning_rate),
        ..base.clone()
    }
}

/// Why the ablation could not run.
#[derive(Debug, Error)]
pub enum AblationError {
    #[error("no variant named `{name}`; known: {known}")]
    UnknownVariant { name: String, known: String },
    #[error(
        "{folder}: holds a run of another config than variant `{variant}` with these settings \
         (remove it or pick another output folder)"
    )]
    ConfigChanged { folder: PathBuf, variant: String },
    #[error("variant `{variant}`: {source}")]
    Train {
        variant: String,
        source: Box<TrainError>,
    },
    #[error(
        "{folder}: variant `{variant}` was trained on another base model's detector (remove it \
         or pick another output folder)"
    )]
    OtherBase { folder: PathBuf, variant: String },
    #[error("evaluating {what}: {reason}")]
    Evaluation { what: String, reason: String },
}

/// How [`run`] behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct AblationOptions {
    pub steps: usize,
    /// What every variant learns on.
    pub train_data: TrainData,
    /// Run only the variants of these names (every variant when empty).
    pub only: Vec<String>,
    /// Weight of the collision term for the variants with the collision loss (the paper gives
    /// none; see [`Variant::prediction_loss`]); `None` keeps the base model's
    /// `prediction_loss.collision_weight`.
    pub collision_weight: Option<f32>,
    /// The splits variants are scored on after training; `None` trains only.
    pub eval: Option<AblationEval>,
    pub progress: bool,
}

impl Default for AblationOptions {
    fn default() -> Self {
        Self {
            steps: DEFAULT_STEPS,
            train_data: TrainData::default(),
            only: Vec::new(),
            collision_weight: None,
            eval: Some(AblationEval::default()),
            progress: false,
        }
    }
}

/// What [`run`] did: the selected variants, and their scores when evaluating.
#[derive(Debug, Clone)]
pub struct Ablation {
    pub runs: Vec<VariantRun>,
    pub results: Option<AblationResults>,
}

/// What became of one variant.
#[derive(Debug, Clone, PartialEq)]
pub struct VariantRun {
    pub variant: &'static Variant,
    pub folder: PathBuf,
    /// The step training started at in this call (`steps`: it was already finished).
    pub started_at: usize,
}

/// Trains the selected variants on `base`'s frozen detector into `out_dir/<name>/` — a folder
/// holding a finished run is skipped, a partial one resumes from its checkpoint — then, with
/// `options.eval`, scores them and `base` ([`report::evaluate`]).
pub fn run(
    base: &TrainedModel,
    out_dir: &Path,
    options: &AblationOptions,
) -> Result<Ablation, AblationError> {
    let recipe = TrainConfig::of_model(base).map_err(|e| AblationError::Train {
        variant: "the base model".into(),
        source: Box::new(e),
    })?;
    let settings = settings(&recipe.train, options.steps, options.train_data);
    let runs = train(base, out_dir, options, &settings)?;
    let results = match &options.eval {
        None => None,
        Some(eval) => Some(report::evaluate(
            base,
            out_dir,
            &runs,
            &settings,
            options
                .collision_weight
                .unwrap_or(base.config().model.prediction_loss.collision_weight),
            eval,
            options.progress,
        )?),
    };
    Ok(Ablation { runs, results })
}

fn train(
    base: &TrainedModel,
    out_dir: &Path,
    options: &AblationOptions,
    settings: &TrainParams,
) -> Result<Vec<VariantRun>, AblationError> {
    let selected: Vec<&'static Variant> = if options.only.is_empty() {
        VARIANTS.iter().collect()
    } else {
        options
            .only
            .iter()
            .map(|name| {
                Variant::find(name).ok_or_else(|| AblationError::UnknownVariant {
                    name: name.clone(),
                    known: VARIANTS
                        .iter()
                        .map(|v| v.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            })
            .collect::<Result<_, _>>()?
    };
    let failed = |variant: &Variant| {
        let variant = variant.name.to_owned();
        move |e: TrainError| AblationError::Train {
            variant,
            source: Box::new(e),
        }
    };
    let mut runs = Vec::with_capacity(selected.len());
    for &variant in &selected {
        let folder = out_dir.join(variant.name);
        let wanted = variant
            .train_config(base.config(), options.collision_weight, settings.clone())
            .map_err(failed(variant))?;
        let started_at = checkpoint_step(&folder).map_err(failed(variant))?;
        if let Some(step) = started_at {
            let saved_path = folder.join("config.json");
            let same = TrainConfig::load(&saved_path).is_ok_and(|saved| same_json(&saved, &wanted));
            if !same || step > settings.steps {
                return Err(AblationError::ConfigChanged {
                    folder,
                    variant: variant.name.to_owned(),
                });
            }
            // The config names the base's settings, not its weights: a retrained base model
            // with the same config would otherwise reuse variants of the old detector.
            let saved = TrainedModel::load(&folder, base.device()).map_err(|e| {
                failed(variant)(TrainError::Checkpoint {
                    path: folder.clone(),
                    reason: e.to_string(),
                })
            })?;
            if !saved.net().same_detector(base.net()) {
                return Err(AblationError::OtherBase {
                    folder,
                    variant: variant.name.to_owned(),
                });
            }
        }
        runs.push(VariantRun {
            variant,
            folder,
            started_at: started_at.unwrap_or(0),
        });
    }
    if runs.iter().all(|r| r.started_at >= settings.steps) {
        return Ok(runs);
    }
    let started = Instant::now();
    let frozen = FrozenDetector::new(base, settings.clone()).map_err(|e| AblationError::Train {
        variant: "frozen detector".into(),
        source: Box::new(e),
    })?;
    if options.progress {
        println!(
            "frozen detector cached: {:.0} MiB of features in {:.0} s",
            frozen.cache_bytes() as f64 / f64::from(1 << 20),
            started.elapsed().as_secs_f64()
        );
    }
    for (i, r) in runs.iter().enumerate() {
        if r.started_at >= settings.steps {
            continue;
        }
        if options.progress {
            println!("[{}/{}] {}", i + 1, runs.len(), r.variant.name);
        }
        if let Some(eval) = &options.eval {
            report::forget_results(&r.folder, eval);
        }
        let template = &base.config().model;
        let run_options = RunOptions {
            resume: r.started_at > 0,
            progress: options.progress,
            max_steps: None,
        };
        let started = Instant::now();
        let summary = frozen
            .train(
                r.variant.predictor(&template.predictor),
                r.variant
                    .prediction_loss(&template.prediction_loss, options.collision_weight),
                &r.folder,
                run_options,
            )
            .map_err(failed(r.variant))?;
        if options.progress {
            let seconds = started.elapsed().as_secs_f64();
            println!(
                "{}: {} steps in {seconds:.0} s ({:.2} s/step)",
                r.variant.name,
                summary.steps.len(),
                seconds / summary.steps.len().max(1) as f64
            );
        }
    }
    Ok(runs)
}
