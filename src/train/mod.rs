//! Training the whole network (paper §III-E) on simulated traffic: Adam with a warm-up +
//! cosine learning rate, global gradient-norm clipping, deterministic weight init and batch
//! order per seed, a small validation each epoch, and burnpack checkpoints that resume at the
//! same step with the same loss.
//!
//! Files in the output folder: `config.json` (the [`TrainConfig`]: the [`ModelDescription`]
//! inference reads, and the recipe), `model.bpk` (weights), `optimizer.bpk` (Adam moments) and
//! `state.json` (the next step). Data: the first `train_scenes` seeds of [`Split::Train`] and
//! the first `val_scenes` of [`Split::Val`], built in memory through the node's front end
//! ([`crate::dataset`]). Works on any backend: the caller picks the device.

pub mod classifier;
mod frozen;
pub mod params;
mod validation;

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::tensor::{Device, Tensor};
use indicatif::{ProgressBar, ProgressStyle};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{ConfigError, PerceptionConfig, RosParams};
use crate::dataset::FrameSelection;
use crate::dataset::{
    stack, stack_fused, stack_with, Augmentation, DataError, Example, ExampleBuilder,
};
use crate::files::{self, FileError};
use crate::inference::{TrainedModel, CONFIG_FILE};
use crate::model::network::{ActorSource, InteractionTransformerNet, ModelConfig, NetError};
use crate::model::prediction::{PredictionLossConfig, PredictorConfig};
use crate::model::{try_init_seeded, ModelDescription, PlannedCameras};
use crate::sim::{SceneDraw, SimConfig, Split};
pub use frozen::{FrozenDetector, MAX_CACHE_BYTES};
pub use params::{CameraStreamParams, ModelParams, ModelPreset, TrainParams};
pub use validation::ValidationReport;

/// Largest `state.json` read [bytes].
const MAX_STATE_BYTES: u64 = 4096;

/// Largest `config.json` read [bytes].
const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Everything a training run needs; saved as `config.json` beside the weights: the
/// [`ModelDescription`] that loading the weights reads (its `model` and `perception` keys),
/// and the recipe (`train`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainConfig {
    #[serde(flatten)]
    pub description: ModelDescription,
    pub train: TrainParams,
}

impl TrainConfig {
    pub fn new(model: ModelConfig, perception: PerceptionConfig, train: TrainParams) -> Self {
        Self {
            description: ModelDescription { model, perception },
            train,
        }
    }

    /// A saved `config.json`.
    pub fn load(path: &Path) -> Result<Self, TrainError> {
        let text = files::read_text(path, MAX_CONFIG_BYTES, "training config")?;
        serde_json::from_str(&text).map_err(|e| TrainError::Checkpoint {
            path: path.to_owned(),
            reason: e.to_string(),
        })
    }

    /// The recipe the weights of `model` were trained with (its folder's `config.json`).
    pub fn of_model(model: &TrainedModel) -> Result<Self, TrainError> {
        Self::load(&model.folder().join(CONFIG_FILE))
    }

    /// Writes `config.json` (pretty JSON, as `itx train` always has).
    pub fn save(&self, path: &Path) -> Result<(), TrainError> {
        let io = |source| TrainError::Io {
            path: path.to_owned(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| io(e.into()))?;
        std::fs::write(path, text).map_err(io)
    }

    /// From the `bev`, `sweeps`, `model` and `train` sections of a parameter file.
    pub fn from_params(params: &RosParams) -> Result<Self, ConfigError> {
        let (perception, model, train) = params::read_sections(params)?;
        let model = model.model_config(&perception);
        model
            .validate()
            .map_err(|e| ConfigError::Invalid(format!("model: {e}")))?;
        Ok(Self::new(model, perception, train))
    }

    /// From a parameter file (see [`RosParams::from_file`]).
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_params(&RosParams::from_file(path, PerceptionConfig::NODE_NAME)?)
    }

    /// `base`'s detector and perception with another prediction stage and `train` settings:
    /// the config of a variant trained on `base`'s frozen detector ([`FrozenDetector`]).
    pub fn with_prediction_stage(
        base: &ModelDescription,
        predictor: PredictorConfig,
        prediction_loss: PredictionLossConfig,
        train: TrainParams,
    ) -> Result<Self, TrainError> {
        let model = ModelConfig {
            predictor,
            prediction_loss,
            ..base.model.clone()
        };
        model.validate()?;
        train.validate()?;
        Ok(Self::new(model, base.perception.clone(), train))
    }

    /// Seeds of the training scenes: the first `train_scenes` of [`Split::Train`].
    fn train_seeds(&self) -> Range<u64> {
        first_seeds(Split::Train, self.train.train_scenes)
    }

    /// Seeds of the validation scenes: the first `val_scenes` of [`Split::Val`].
    fn val_seeds(&self) -> Range<u64> {
        first_seeds(Split::Val, self.train.val_scenes)
    }

    /// The scenario of every training, validation and evaluation scene, apart from its seed:
    /// the training warm-up, the front end's sweep history, then long enough for
    /// `frames_per_scene` labelled frames (see [`SimConfig::scene_for_samples`]).
    pub fn scene_template(&self, frames_per_scene: usize) -> SimConfig {
        SimConfig {
            warmup_s: self.train.scene_warmup_s,
            ..SimConfig::default()
        }
        .scene_for_samples(self.description.perception.bev.max_sweeps, frames_per_scene)
    }

    /// The training scenes: [`Self::scene_template`] with `train.vehicle_sizes`, `train.world`
    /// and a sensor drawn per scene by `train.sensors`.
    pub fn training_scenes(&self, frames_per_scene: usize) -> SceneDraw {
        let mut template = self.scene_template(frames_per_scene);
        template.traffic.sizes = self.train.vehicle_sizes;
        template.world = self.train.world;
        SceneDraw {
            template,
            sensors: self.train.sensors.clone(),
        }
    }

    /// The validation scenes: [`Self::scene_template`] as it is, so that validation figures
    /// compare across recipes.
    pub fn validation_scenes(&self, frames_per_scene: usize) -> SceneDraw {
        SceneDraw::fixed(self.scene_template(frames_per_scene))
    }
}

fn first_seeds(split: Split, count: u64) -> Range<u64> {
    let seeds = split.seeds();
    seeds.start..(seeds.start + count).min(seeds.end)
}

/// Why training stopped.
#[derive(Debug, Error)]
pub enum TrainError {
    #[error("config: {0}")]
    Config(#[from] ConfigError),
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{0}")]
    Mismatch(String),
    #[error("model: {0}")]
    Net(#[from] NetError),
    #[error("data: {0}")]
    Data(#[from] DataError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Checkpoint { path: PathBuf, reason: String },
    #[error("loss is {value} at step {step}")]
    NonFiniteLoss { step: usize, value: f32 },
}

/// The losses of one optimiser step (before the update).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    pub step: usize,
    pub learning_rate: f64,
    pub total: f32,
    pub detection: f32,
    pub prediction: f32,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSummary {
    /// The steps this call ran (a resumed run starts at its checkpoint).
    pub steps: Vec<StepRecord>,
    pub validations: Vec<ValidationReport>,
    /// The step the next run would start at.
    pub next_step: usize,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct CheckpointState {
    next_step: usize,
}

/// How one call of [`run`] behaves.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// Continue from the checkpoint in the output folder.
    pub resume: bool,
    /// Draw a progress bar with the loss and throughput.
    pub progress: bool,
    /// Stop after this many steps in this call (the schedule still spans `train.steps`).
    pub max_steps: Option<usize>,
}

/// Trains `config`'s model on `device` (gradients are enabled on it here), writing
/// checkpoints to `out_dir`.
pub fn run(
    config: &TrainConfig,
    device: &Device,
    out_dir: &Path,
    options: RunOptions,
) -> Result<TrainSummary, TrainError> {
    train_whole_network(config, device, out_dir, None, options)
}

/// [`run`], starting from the weights of a trained model in `weights_dir` (its `model.bpk`,
/// which must fit `config`'s model) with a fresh optimizer and schedule: more steps or more
/// data for a model whose optimizer state is gone. A resumed run still starts from its own
/// checkpoint.
pub fn run_from_weights(
    config: &TrainConfig,
    device: &Device,
    out_dir: &Path,
    weights_dir: &Path,
    options: RunOptions,
) -> Result<TrainSummary, TrainError> {
    train_whole_network(config, device, out_dir, Some(weights_dir), options)
}

/// Trains only the prediction stage of the model in `weights_dir` on its frozen detector
/// ([`FrozenDetector::fine_tune`]), from that stage's own weights, with `config.train`'s data
/// and schedule and under `config.description.model.prediction_loss`. `config` must otherwise describe
/// the model in `weights_dir`. A resumed run starts from `out_dir`'s checkpoint, whose
/// detector is the same.
pub fn fine_tune_prediction(
    config: &TrainConfig,
    device: &Device,
    out_dir: &Path,
    weights_dir: &Path,
    options: RunOptions,
) -> Result<TrainSummary, TrainError> {
    let weights = if options.resume { out_dir } else { weights_dir };
    let base = TrainedModel::load(weights, device)
        .map_err(|e| checkpoint_error(weights, e.to_string()))?;
    let expected = TrainConfig::with_prediction_stage(
        base.config(),
        base.config().model.predictor.clone(),
        config.description.model.prediction_loss.clone(),
        config.train.clone(),
    )?;
    if !same_json(&expected.description.model, &config.description.model)
        || !same_json(
            &expected.description.perception,
            &config.description.perception,
        )
    {
        return Err(TrainError::Mismatch(format!(
            "{}: the parameters describe another model or input than these weights (only \
             model.collision_weight and the train section may differ)",
            weights.display()
        )));
    }
    let frozen = FrozenDetector::new(&base, config.train.clone())?;
    frozen.fine_tune(
        config.description.model.prediction_loss.clone(),
        out_dir,
        options,
    )
}

/// Two configs compared as the JSON they are saved as (f32 fields round-trip exactly).
pub(crate) fn same_json<T: Serialize>(a: &T, b: &T) -> bool {
    matches!(
        (serde_json::to_value(a), serde_json::to_value(b)),
        (Ok(a), Ok(b)) if a == b
    )
}

fn train_whole_network(
    config: &TrainConfig,
    device: &Device,
    out_dir: &Path,
    weights_dir: Option<&Path>,
    options: RunOptions,
) -> Result<TrainSummary, TrainError> {
    config.train.validate()?;
    config.description.model.validate()?;
    config
        .train
        .augment
        .validate(&config.description.perception.bev)?;
    if config.description.model.bev != config.description.perception.bev {
        return Err(TrainError::Mismatch(
            "the model was configured for another BEV input than the front end's".into(),
        ));
    }
    let mut builder = ExampleBuilder::new(config.description.perception.clone())?;
    if let Some(stream) = &config.description.model.detector.image {
        builder = builder.with_camera([stream.input_width_px, stream.input_height_px]);
    }
    let frames = config.train.frames_per_scene;
    let data = FrameData {
        augment: config.train.augment.clone(),
        seed: config.train.seed,
        train: builder
            .clone()
            .with_map_free_share(config.train.augment.map_free, config.train.seed)
            .examples(
                &config.training_scenes(frames),
                config.train_seeds(),
                frames,
                config.train.frame_selection,
            )?,
        val: builder.examples(
            &config.validation_scenes(frames),
            config.val_seeds(),
            frames,
            FrameSelection::All,
        )?,
    };
    let train_device = device.clone().autodiff();
    // Initial weights may carry a classification head (`itx train-classifier`). It reads the
    // detector's features, which this training changes, so it is loaded and then left out;
    // train a head again on the new weights.
    let init_classification = match weights_dir {
        Some(dir) => {
            TrainConfig::load(&dir.join(CONFIG_FILE))?
                .description
                .model
                .classification
        }
        None => None,
    };
    let init_model = ModelConfig {
        classification: init_classification.clone(),
        ..config.description.model.clone()
    };
    let mut model = try_init_seeded(&train_device, config.train.seed, || {
        init_model.init(&train_device)
    })?;
    if let Some(dir) = weights_dir {
        let model_path = dir.join("model.bpk");
        let base_config = TrainConfig::load(&dir.join(CONFIG_FILE))?.description.model;
        let adds_camera =
            base_config.detector.image.is_none() && init_model.detector.image.is_some();
        model = if adds_camera {
            // LiDAR + map weights under a fresh camera stream: loaded into their own network,
            // then moved over.
            let lidar = try_init_seeded(&train_device, config.train.seed, || {
                base_config.init(&train_device)
            })?
            .try_load_file(&model_path)
            .map_err(|e| checkpoint_error(&model_path, format!("{e:?}")))?;
            model.with_lidar_weights_of(lidar)?
        } else {
            model
                .try_load_file(&model_path)
                .map_err(|e| checkpoint_error(&model_path, format!("{e:?}")))?
        };
        if init_classification.is_some() {
            eprintln!(
                "{}: its classification head is left out (run `itx train-classifier` on the \
                 new weights)",
                model_path.display()
            );
            model = model.without_classifier();
        }
    }
    if let Some(path) = &config.train.resnet18_safetensors {
        model = model
            .with_imagenet_resnet18(path)
            .map_err(|e| checkpoint_error(path, e.to_string()))?;
    }
    train_loop(model, &data, config, device, out_dir, options)
}

/// Where a step's loss comes from: the whole network on BEV frames ([`FrameData`]), or the
/// prediction stage alone on a frozen detector's cached outputs ([`frozen`]).
trait StepData {
    /// Examples in the training set.
    fn train_len(&self) -> usize;
    /// The loss of step `step`'s training examples `indices` under `model`, on `train_device`
    /// (the model's, with autodiff).
    fn step_loss(
        &self,
        model: &InteractionTransformerNet,
        step: usize,
        indices: &[usize],
        source: ActorSource,
        train_device: &Device,
    ) -> Result<StepLoss, TrainError>;
    /// The held-out check of the inference `model` on `device`; `None` without held-out data.
    fn validate(
        &self,
        model: &InteractionTransformerNet,
        batch_size: usize,
        device: &Device,
    ) -> Result<Option<ValidationReport>, TrainError>;
}

/// The loss a step descends and the parts it reports.
struct StepLoss {
    total: Tensor<1>,
    detection: f32,
    prediction: f32,
}

/// Whole frames for end-to-end training, augmented per step (validation is not).
struct FrameData {
    train: Vec<Example>,
    val: Vec<Example>,
    augment: Augmentation,
    /// With the step, seeds the augmentation's draws, so a resumed run draws the same.
    seed: u64,
}

impl StepData for FrameData {
    fn train_len(&self) -> usize {
        self.train.len()
    }

    fn step_loss(
        &self,
        model: &InteractionTransformerNet,
        step: usize,
        indices: &[usize],
        source: ActorSource,
        train_device: &Device,
    ) -> Result<StepLoss, TrainError> {
        let examples: Vec<&Example> = indices.iter().map(|&i| &self.train[i]).collect();
        let mut rng = rand::rngs::StdRng::seed_from_u64(
            self.seed ^ (step as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03),
        );
        let bev = &model.config().bev;
        let active = self.augment.is_active();
        let loss = if model.has_image_stream() {
            let (batch, cameras) =
                stack_fused(&examples, model, train_device, |x, labels, camera| {
                    if active {
                        self.augment.apply(bev, x, labels, camera, &mut rng);
                    }
                })?;
            let cameras = cameras.as_ref().map(PlannedCameras::batch);
            model.forward_train_fused(batch.bev, &batch.labels, source, cameras)?
        } else {
            let batch = if active {
                stack_with(
                    &examples,
                    &model.input_format(),
                    train_device,
                    |x, labels| self.augment.apply(bev, x, labels, &mut None, &mut rng),
                )?
            } else {
                stack(&examples, &model.input_format(), train_device)?
            };
            model.forward_train(batch.bev, &batch.labels, source)?
        };
        Ok(StepLoss {
            detection: scalar(&loss.detection.total),
            prediction: scalar(&loss.prediction.total),
            total: loss.total,
        })
    }

    fn validate(
        &self,
        model: &InteractionTransformerNet,
        batch_size: usize,
        device: &Device,
    ) -> Result<Option<ValidationReport>, TrainError> {
        if self.val.is_empty() {
            return Ok(None);
        }
        validation::validate(model, &self.val, batch_size, device).map(Some)
    }
}

fn scalar(t: &Tensor<1>) -> f32 {
    t.clone().into_scalar::<f32>()
}

/// The loop both kinds of run share: Adam from `model` (built on `device` with autodiff; or
/// the checkpoint in `out_dir` when resuming), `saved` written as `config.json`, a validation
/// each epoch on `device` and checkpoints.
fn train_loop(
    mut model: InteractionTransformerNet,
    data: &dyn StepData,
    saved: &TrainConfig,
    device: &Device,
    out_dir: &Path,
    options: RunOptions,
) -> Result<TrainSummary, TrainError> {
    let settings = &saved.train;
    let train_device = device.clone().autodiff();
    if data.train_len() == 0 {
        return Err(TrainError::Mismatch(
            "the training scenes gave no frame".into(),
        ));
    }
    std::fs::create_dir_all(out_dir).map_err(|source| TrainError::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let mut optimizer = AdamConfig::new()
        .with_grad_clipping(Some(GradientClippingConfig::Norm(settings.grad_clip_norm)))
        .init();
    let mut start_step = 0;
    if options.resume {
        (model, optimizer, start_step) = load_checkpoint(model, optimizer, out_dir)?;
    }
    let config_path = out_dir.join("config.json");
    saved.save(&config_path)?;

    let batches_per_epoch = data.train_len().div_ceil(settings.batch_size);
    let bar = progress_bar(options.progress, settings.steps, start_step);
    let end_step = options
        .max_steps
        .map_or(settings.steps, |n| (start_step + n).min(settings.steps));
    let mut summary = TrainSummary {
        steps: Vec::new(),
        validations: Vec::new(),
        next_step: start_step,
    };
    let started = Instant::now();
    for step in start_step..end_step {
        let indices = batch_indices(data.train_len(), settings, step, batches_per_epoch);
        let source = if step < settings.ground_truth_actor_steps {
            ActorSource::GroundTruth
        } else {
            ActorSource::Detections
        };
        let loss = data.step_loss(&model, step, &indices, source, &train_device)?;
        let record = StepRecord {
            step,
            learning_rate: settings.learning_rate_at(step),
            total: scalar(&loss.total),
            detection: loss.detection,
            prediction: loss.prediction,
        };
        if !record.total.is_finite() {
            return Err(TrainError::NonFiniteLoss {
                step,
                value: record.total,
            });
        }
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        model = optimizer.step(record.learning_rate, model, grads);
        summary.steps.push(record);
        summary.next_step = step + 1;

        let done = (summary.steps.len() * settings.batch_size) as f64;
        bar.set_message(format!(
            "loss {:.3} (det {:.3}, pred {:.3}) {:.2} samples/s",
            record.total,
            record.detection,
            record.prediction,
            done / started.elapsed().as_secs_f64()
        ));
        bar.inc(1);
        if (step + 1).is_multiple_of(batches_per_epoch) {
            if let Some(report) = data.validate(&model.valid(), settings.batch_size, device)? {
                let line = format!("step {}: {report}", step + 1);
                // A hidden bar (no terminal) drops `println`; the report still belongs in the log.
                if bar.is_hidden() {
                    eprintln!("{line}");
                } else {
                    bar.println(line);
                }
                summary.validations.push(report);
            }
        }
        if (step + 1).is_multiple_of(settings.checkpoint_every) || step + 1 == end_step {
            save_checkpoint(&model, &optimizer, step + 1, out_dir)?;
        }
    }
    bar.finish();
    Ok(summary)
}

/// The example indices of `step` among `len`: epoch `step / batches_per_epoch` visits every
/// example once in an order drawn from (seed, epoch), so any step's batch is known without
/// replaying the run.
fn batch_indices(
    len: usize,
    settings: &TrainParams,
    step: usize,
    batches_per_epoch: usize,
) -> Vec<usize> {
    let epoch = (step / batches_per_epoch) as u64;
    let mut order: Vec<usize> = (0..len).collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(
        settings.seed ^ epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    order.shuffle(&mut rng);
    let first = (step % batches_per_epoch) * settings.batch_size;
    order[first..(first + settings.batch_size).min(len)].to_vec()
}

fn progress_bar(visible: bool, steps: usize, start: usize) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(steps as u64).with_position(start as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}")
    {
        bar.set_style(style);
    }
    bar
}

fn checkpoint_error(path: &Path, reason: impl ToString) -> TrainError {
    TrainError::Checkpoint {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// Writes weights, optimiser state and the next step; the state file goes last, so a crash
/// mid-write leaves the previous checkpoint's step pointing at complete files or fails loudly.
fn save_checkpoint(
    model: &InteractionTransformerNet,
    optimizer: &ModuleOptimizer,
    next_step: usize,
    out_dir: &Path,
) -> Result<(), TrainError> {
    let model_path = out_dir.join("model.bpk");
    model
        .clone()
        .save_file(&model_path)
        .map_err(|e| checkpoint_error(&model_path, format!("{e:?}")))?;
    let optimizer_path = out_dir.join("optimizer.bpk");
    optimizer
        .to_record()
        .save(&optimizer_path)
        .map_err(|e| checkpoint_error(&optimizer_path, format!("{e:?}")))?;
    let state_path = out_dir.join("state.json");
    let text = serde_json::to_string(&CheckpointState { next_step })
        .map_err(|e| checkpoint_error(&state_path, e))?;
    std::fs::write(&state_path, text).map_err(|source| TrainError::Io {
        path: state_path,
        source,
    })
}

/// The step a run in `out_dir` would resume at, `None` when it holds no checkpoint.
pub fn checkpoint_step(out_dir: &Path) -> Result<Option<usize>, TrainError> {
    let state_path = out_dir.join("state.json");
    if !state_path.exists() {
        return Ok(None);
    }
    let text = files::read_text(&state_path, MAX_STATE_BYTES, "checkpoint state")?;
    let state: CheckpointState =
        serde_json::from_str(&text).map_err(|e| checkpoint_error(&state_path, e))?;
    Ok(Some(state.next_step))
}

fn load_checkpoint(
    model: InteractionTransformerNet,
    optimizer: ModuleOptimizer,
    out_dir: &Path,
) -> Result<(InteractionTransformerNet, ModuleOptimizer, usize), TrainError> {
    let state_path = out_dir.join("state.json");
    let next_step = checkpoint_step(out_dir)?.ok_or_else(|| TrainError::Io {
        path: state_path,
        source: std::io::ErrorKind::NotFound.into(),
    })?;
    let model_path = out_dir.join("model.bpk");
    let model = model
        .try_load_file(&model_path)
        .map_err(|e| checkpoint_error(&model_path, format!("{e:?}")))?;
    let optimizer_path = out_dir.join("optimizer.bpk");
    let record = OptimizerRecord::load(&optimizer_path)
        .map_err(|e| checkpoint_error(&optimizer_path, format!("{e:?}")))?;
    Ok((model, optimizer.load_record(record), next_step))
}
