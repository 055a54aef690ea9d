//! Training a prediction stage on a frozen, already trained detector: the budget-fair
//! protocol of the ablations (train the detector once, then every predictor variant from
//! scratch on it, same data, seed and steps), and late stages that train a model's own
//! prediction stage further without touching its detector ([`FrozenDetector::fine_tune`]).
//!
//! The detector runs once per example, in inference mode, and its feature map and decoded
//! detections are cached; each step then trains only the predictor on them, so the loop pays
//! for no detector forward or backward pass. The saved net carries the detector unchanged
//! ([`InteractionTransformerNet::freeze_detector`]), so a variant folder loads like any model.
//!
//! Memory: the cache holds `C_f · H/s · W/s` f32 per example (compact: 64 · 64 · 64 · 4 B =
//! 1 MiB) plus its detections, at most [`MAX_CACHE_BYTES`] in all, checked before any scene is
//! simulated (with the interact selector, whose count is known only after simulating, before
//! each chunk is cached). Training frames are built [`SCENES_PER_CHUNK`] scenes at a time, so their BEV
//! inputs (compact: 11 MiB each when densified) are never all held at once.

use std::path::Path;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};

use super::{
    train_loop, RunOptions, StepData, StepLoss, TrainConfig, TrainError, TrainParams, TrainSummary,
    ValidationReport,
};
use crate::dataset::FrameSelection;
use crate::dataset::{stack, Example, ExampleBuilder};
use crate::inference::TrainedModel;
use crate::model::network::{ActorSource, InteractionTransformerNet};
use crate::model::prediction::{PredictionLossConfig, PredictorConfig};
use crate::model::{try_init_seeded, ActorLabel, Detection};

/// Largest feature cache (training and validation examples together) [bytes]: about 8 000
/// compact examples, which a machine with 16 GiB of memory holds beside the rest of the run.
pub const MAX_CACHE_BYTES: usize = 8 << 30;
/// Training scenes simulated and run through the detector together.
const SCENES_PER_CHUNK: u64 = 4;

/// What the frozen detector gave for one example.
struct CachedExample {
    /// `[C_f, H/s, W/s]` row-major.
    features: Vec<f32>,
    /// Best first, `batch` 0.
    detections: Vec<Detection>,
    labels: Vec<ActorLabel>,
}

/// A trained model's detector run once over the training and validation scenes of `settings`,
/// ready to train prediction variants on.
pub struct FrozenDetector<'a> {
    base: &'a TrainedModel,
    settings: TrainParams,
    /// `[C_f, H/s, W/s]`.
    feature_shape: [usize; 3],
    train: Vec<CachedExample>,
    val: Vec<CachedExample>,
    /// The detector's side of every validation (it does not change).
    detector_report: Option<ValidationReport>,
}

impl<'a> FrozenDetector<'a> {
    /// Simulates the scenes of `settings` (with `base`'s perception config) and caches
    /// `base`'s detector outputs on them, on `base`'s device.
    pub fn new(base: &'a TrainedModel, settings: TrainParams) -> Result<Self, TrainError> {
        settings.validate()?;
        let config = TrainConfig::new(
            base.config().model.clone(),
            base.config().perception.clone(),
            settings,
        );
        let model = &config.description.model;
        let stride = model.detector.bev.output_stride;
        let feature_shape = [
            model.detector.bev.output_channels,
            model.bev.grid.rows() / stride,
            model.bev.grid.cols() / stride,
        ];
        let frames = config.train.frames_per_scene;
        let example_bytes = 4 * feature_shape.iter().product::<usize>() as u64;
        let too_many = |examples: u64| {
            let bytes = examples.saturating_mul(example_bytes);
            (bytes > MAX_CACHE_BYTES as u64).then(|| {
                TrainError::Mismatch(format!(
                    "caching the frozen detector's features of {examples} examples needs \
                     {bytes} bytes, more than {MAX_CACHE_BYTES}"
                ))
            })
        };
        let val_examples = config.train.val_scenes.saturating_mul(frames as u64);
        // How many frames the interact selector keeps is known only once they are simulated.
        if config.train.frame_selection == FrameSelection::All {
            let train_examples = config.train.train_scenes.saturating_mul(frames as u64);
            if let Some(e) = too_many(train_examples + val_examples) {
                return Err(e);
            }
        }
        let builder = ExampleBuilder::new(config.description.perception.clone())?;
        let selection = config.train.frame_selection;
        let scenes = config.training_scenes(frames);
        let net = base.net();
        let batch_size = config.train.batch_size;
        let mut frozen = Self {
            base,
            feature_shape,
            train: Vec::new(),
            val: Vec::new(),
            detector_report: None,
            settings: config.train.clone(),
        };
        let seeds = config.train_seeds();
        let mut first = seeds.start;
        while first < seeds.end {
            let last = (first + SCENES_PER_CHUNK).min(seeds.end);
            let chunk = builder.examples(&scenes, first..last, frames, selection)?;
            if let Some(e) = too_many((frozen.train.len() + chunk.len()) as u64 + val_examples) {
                return Err(e);
            }
            frozen.train.extend(frozen.cache(net, &chunk)?);
            first = last;
        }
        let val = builder.examples(
            &config.validation_scenes(frames),
            config.val_seeds(),
            frames,
            FrameSelection::All,
        )?;
        if !val.is_empty() {
            let report = super::validation::validate(net, &val, batch_size, base.device())?;
            frozen.detector_report = Some(report);
        }
        frozen.val = frozen.cache(net, &val)?;
        Ok(frozen)
    }

    /// Bytes the cached feature maps take.
    pub fn cache_bytes(&self) -> usize {
        (self.train.len() + self.val.len()) * 4 * self.feature_shape.iter().product::<usize>()
    }

    /// The training settings every variant shares.
    pub fn settings(&self) -> &TrainParams {
        &self.settings
    }

    /// Trains a fresh `predictor` (with `prediction_loss`) on the frozen detector into
    /// `out_dir`, in the folder layout of [`super::run`].
    pub fn train(
        &self,
        predictor: PredictorConfig,
        prediction_loss: PredictionLossConfig,
        out_dir: &Path,
        options: RunOptions,
    ) -> Result<TrainSummary, TrainError> {
        let train_device = self.base.device().clone().autodiff();
        let model = try_init_seeded(&train_device, self.settings.seed, || {
            self.base.net().clone().fork(&train_device).with_predictor(
                predictor,
                prediction_loss,
                &train_device,
            )
        })?;
        self.train_net(model, out_dir, options)
    }

    /// Trains the base model's own prediction stage further, under `prediction_loss`, on the
    /// frozen detector into `out_dir`: a late training stage that leaves the detector (and so
    /// the detections and AP) exactly as they were.
    pub fn fine_tune(
        &self,
        prediction_loss: PredictionLossConfig,
        out_dir: &Path,
        options: RunOptions,
    ) -> Result<TrainSummary, TrainError> {
        let train_device = self.base.device().clone().autodiff();
        let model = self
            .base
            .net()
            .clone()
            .fork(&train_device)
            // Weights loaded for inference track no gradient; this restores their training
            // state on the autodiff device (the detector is frozen again below).
            .train()
            .with_prediction_loss(prediction_loss)?;
        self.train_net(model, out_dir, options)
    }

    /// Trains `model`'s prediction stage with its detector frozen; the saved config is the
    /// base's with `model`'s prediction stage and the shared settings.
    fn train_net(
        &self,
        model: InteractionTransformerNet,
        out_dir: &Path,
        options: RunOptions,
    ) -> Result<TrainSummary, TrainError> {
        let saved = TrainConfig::with_prediction_stage(
            self.base.config(),
            model.config().predictor.clone(),
            model.config().prediction_loss.clone(),
            self.settings.clone(),
        )?;
        let model = model.freeze_detector();
        train_loop(model, self, &saved, self.base.device(), out_dir, options)
    }

    /// The detector's features and detections of `examples`, in order.
    fn cache(
        &self,
        net: &InteractionTransformerNet,
        examples: &[Example],
    ) -> Result<Vec<CachedExample>, TrainError> {
        let per_example = self.feature_shape.iter().product::<usize>();
        let mut cached = Vec::with_capacity(examples.len());
        let refs: Vec<&Example> = examples.iter().collect();
        for chunk in refs.chunks(self.settings.batch_size) {
            let batch = stack(chunk, &net.input_format(), self.base.device())?;
            let (output, detections) = net.detect(batch.bev)?;
            let features: Vec<f32> = output
                .features
                .into_data()
                .try_into_vec()
                .map_err(|e| TrainError::Mismatch(format!("reading features: {e:?}")))?;
            if features.len() != chunk.len() * per_example {
                return Err(TrainError::Mismatch(format!(
                    "the detector gave {} feature values for {} examples of {:?}",
                    features.len(),
                    chunk.len(),
                    self.feature_shape
                )));
            }
            for (b, (values, example)) in features.chunks_exact(per_example).zip(chunk).enumerate()
            {
                cached.push(CachedExample {
                    features: values.to_vec(),
                    detections: detections
                        .iter()
                        .filter(|d| d.batch == b)
                        .map(|d| Detection { batch: 0, ..*d })
                        .collect(),
                    labels: example.labels.clone(),
                });
            }
        }
        Ok(cached)
    }

    /// The prediction loss of `examples` under `model` on `device`.
    fn prediction_loss(
        &self,
        model: &InteractionTransformerNet,
        examples: &[&CachedExample],
        source: ActorSource,
        device: &Device,
    ) -> Result<Tensor<1>, TrainError> {
        let [c, h, w] = self.feature_shape;
        let mut values = Vec::with_capacity(examples.len() * c * h * w);
        let mut detections = Vec::new();
        for (b, example) in examples.iter().enumerate() {
            values.extend_from_slice(&example.features);
            detections.extend(
                example
                    .detections
                    .iter()
                    .map(|d| Detection { batch: b, ..*d }),
            );
        }
        let features =
            Tensor::<4>::from_data(TensorData::new(values, [examples.len(), c, h, w]), device);
        let labels: Vec<Vec<ActorLabel>> = examples.iter().map(|e| e.labels.clone()).collect();
        let loss = model.forward_prediction_train(features, detections, &labels, source)?;
        Ok(loss.total)
    }
}

impl StepData for FrozenDetector<'_> {
    fn train_len(&self) -> usize {
        self.train.len()
    }

    /// L_total = α (L_prop + L_refine): the detection term is constant here and left out
    /// (reported as 0).
    fn step_loss(
        &self,
        model: &InteractionTransformerNet,
        _step: usize,
        indices: &[usize],
        source: ActorSource,
        train_device: &Device,
    ) -> Result<StepLoss, TrainError> {
        let examples: Vec<&CachedExample> = indices.iter().map(|&i| &self.train[i]).collect();
        let prediction = self.prediction_loss(model, &examples, source, train_device)?;
        let value = prediction.clone().into_scalar::<f32>();
        Ok(StepLoss {
            total: prediction * model.config().prediction_weight,
            detection: 0.0,
            prediction: value,
        })
    }

    /// The prediction loss on ground-truth boxes, beside the frozen detector's own figures.
    fn validate(
        &self,
        model: &InteractionTransformerNet,
        batch_size: usize,
        device: &Device,
    ) -> Result<Option<ValidationReport>, TrainError> {
        let Some(detector) = self.detector_report else {
            return Ok(None);
        };
        let refs: Vec<&CachedExample> = self.val.iter().collect();
        let (mut sum, mut batches) = (0.0, 0usize);
        for chunk in refs.chunks(batch_size.max(1)) {
            let loss = self.prediction_loss(model, chunk, ActorSource::GroundTruth, device)?;
            sum += loss.into_scalar::<f32>();
            batches += 1;
        }
        Ok(Some(ValidationReport {
            prediction_loss: sum / batches.max(1) as f32,
            ..detector
        }))
    }
}
