//! The whole network of paper §III-E: the fused detector and the recurrent Interaction
//! Transformer in one module, trained end to end with L_total = L_detect + α (L_prop + L_refine)
//! (the prediction loss already sums the proposal and refine terms), and decoded into
//! [`ActorForecast`]s in `base_link`.
//!
//! Which boxes the prediction stage sees while training ([`ActorSource`]): an untrained head
//! scores every cell near 0.5, so decoding it online would hand the prediction stage hundreds
//! of junk boxes (and spend the step in NMS). Training therefore starts on the ground-truth
//! boxes ([`ActorSource::GroundTruth`]) and switches to the decoded detections once the
//! detector has warmed up ([`ActorSource::Detections`]); in that phase every label no
//! detection found (IoU ≤ `missed_label_iou`) is added as a ground-truth box, so the
//! prediction stage keeps its full supervision while learning on the detector's real box noise.

use std::path::Path;
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::store::bridge::to_data;
use burn::store::ModuleSnapshot;
use burn::tensor::{Device, Tensor, TensorData};
use thiserror::Error;

use super::camera_input::{CameraFrame, FrameCameras, FusionLayout, PlannedCameras};
use super::classification_head::{ClassificationHead, ClassificationHeadConfig};
use super::continuous_fusion::occupied_cell_heights;
use super::detection::DecodeError;
use super::detection_loss::DetectionLoss;
use super::detection_targets::TargetError;
use super::forecast::{ActorForecast, ForecastWaypoint};
use super::prediction::{
    ActorBatch, ActorLimits, FeatureGrid, PredictionError, PredictionLoss, PredictionLossConfig,
    PredictionTargets, PredictorConfig, TrajectoryPredictor,
};
use super::{
    decode_detections, ActorLabel, CameraBatch, Detection, DetectionTargets, Detector,
    DetectorConfig, DetectorConfigError, DetectorOutput, FusionError, InputFormat,
    ResNetWeightsError,
};
use crate::bev::{BevTensor, VoxelizerConfig};
use crate::boxes::{BevBox, ClassProbabilities};
use crate::model::labels::FUTURE_STEP_S;
/// The whole model: input representation, detector, predictor and the loss weighting.
#[derive(Config, Debug)]
pub struct ModelConfig {
    /// The BEV input the model was built for (channels and grid).
    pub bev: VoxelizerConfig,
    pub detector: DetectorConfig,
    /// `d_feature` must equal the detector's output channels.
    pub predictor: PredictorConfig,
    #[config(default = "PredictionLossConfig::new()")]
    pub prediction_loss: PredictionLossConfig,
    /// α, the weight of L_prop + L_refine in L_total.
    #[config(default = 1.0)]
    pub prediction_weight: f32,
    /// Actors per sample the prediction stage takes at most (highest scores first).
    #[config(default = 128)]
    pub max_actors_per_sample: usize,
    /// A label counts as found by a detection above this IoU ([`ActorSource::Detections`]).
    #[config(default = 0.3)]
    pub missed_label_iou: f32,
    /// The vehicle classification head; `None`: every detection is an unclassified vehicle.
    #[config(default = "None")]
    pub classification: Option<ClassificationHeadConfig>,
}

impl ModelConfig {
    /// The compact detector (CPU frame budget) with the paper's full prediction stage.
    pub fn compact(bev: VoxelizerConfig) -> Self {
        let detector = DetectorConfig::compact(bev.channels());
        let predictor = PredictorConfig::paper(detector.bev.output_channels);
        Self::new(bev, detector, predictor)
    }

    /// Paper widths throughout, with the detector's camera stream (used for the cameras given
    /// to [`InteractionTransformerNet::infer`]).
    pub fn paper(bev: VoxelizerConfig) -> Self {
        let detector = DetectorConfig::paper(bev.channels());
        let predictor = PredictorConfig::paper(detector.bev.output_channels);
        Self::new(bev, detector, predictor)
    }

    pub fn validate(&self) -> Result<(), NetError> {
        let bad = |what: String| Err(NetError::InvalidConfig(what));
        if let Err(e) = self.bev.validate() {
            return bad(e.to_string());
        }
        self.detector.validate()?;
        self.predictor.validate()?;
        if self.detector.bev.input_channels != self.bev.channels() {
            return bad(format!(
                "detector takes {} channels, the BEV input has {}",
                self.detector.bev.input_channels,
                self.bev.channels()
            ));
        }
        if self.predictor.d_feature != self.detector.bev.output_channels {
            return bad(format!(
                "predictor reads {} feature channels, the detector gives {}",
                self.predictor.d_feature, self.detector.bev.output_channels
            ));
        }
        if self.predictor.horizon_steps != self.prediction_loss.horizon_steps {
            return bad("predictor and prediction loss horizons differ".into());
        }
        let stride = self.detector.bev.output_stride;
        if !self.bev.grid.rows().is_multiple_of(stride)
            || !self.bev.grid.cols().is_multiple_of(stride)
        {
            return bad(format!("BEV grid is not a multiple of stride {stride}"));
        }
        if !(self.prediction_weight.is_finite() && self.prediction_weight >= 0.0) {
            return bad(format!("prediction_weight = {}", self.prediction_weight));
        }
        let loss = &self.detector.loss;
        let weights = [
            loss.classification_weight,
            loss.box_weight,
            loss.flip_weight,
        ];
        if !weights.iter().all(|w| w.is_finite() && *w >= 0.0) {
            return bad(format!(
                "detection loss weights (classification, box, flip) {weights:?} must be finite and ≥ 0"
            ));
        }
        let loss = &self.prediction_loss;
        let weights = [loss.heading_weight, loss.flip_weight, loss.collision_weight];
        if !weights.iter().all(|w| w.is_finite() && *w >= 0.0) {
            return bad(format!(
                "prediction loss weights (heading, flip, collision) {weights:?} must be finite and ≥ 0"
            ));
        }
        if let Some(head) = &self.classification {
            head.validate().map_err(NetError::InvalidConfig)?;
            if head.input_channels != self.detector.bev.output_channels {
                return bad(format!(
                    "classification head reads {} feature channels, the detector gives {}",
                    head.input_channels, self.detector.bev.output_channels
                ));
            }
        }
        if self.max_actors_per_sample == 0 || self.max_actors_per_sample > 512 {
            return bad(format!(
                "max_actors_per_sample = {} outside 1..=512",
                self.max_actors_per_sample
            ));
        }
        Ok(())
    }

    /// Builds the network with fresh weights on `device`.
    pub fn init(&self, device: &Device) -> Result<InteractionTransformerNet, NetError> {
        self.validate()?;
        Ok(InteractionTransformerNet {
            detector: self.detector.init(device)?,
            predictor: self.predictor.init(device)?,
            classifier: self.classification.as_ref().map(|c| c.init(device)),
            config: self.clone(),
        })
    }
}

/// Why the network could not be built, trained or run.
#[derive(Debug, Error)]
pub enum NetError {
    #[error("invalid model config: {0}")]
    InvalidConfig(String),
    #[error("detector config: {0}")]
    Detector(#[from] DetectorConfigError),
    #[error("detection targets: {0}")]
    Targets(#[from] TargetError),
    #[error("decoding detections: {0}")]
    Decode(#[from] DecodeError),
    #[error("prediction: {0}")]
    Prediction(#[from] PredictionError),
    #[error("BEV input {got:?} does not match the model's {expected:?} [C, H, W]")]
    InputShape {
        got: Vec<usize>,
        expected: [usize; 3],
    },
    #[error("{labels} label lists for a batch of {batch}")]
    LabelBatch { labels: usize, batch: usize },
    #[error("camera fusion: {0}")]
    Fusion(#[from] FusionError),
}

/// Which boxes the prediction stage is trained on; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActorSource {
    GroundTruth,
    /// Decoded detections plus the labels they missed.
    Detections,
}

/// L_total and its two parts, each `[1]`.
#[derive(Debug, Clone)]
pub struct NetLoss {
    pub total: Tensor<1>,
    pub detection: DetectionLoss,
    pub prediction: PredictionLoss,
}

/// Wall time of each inference stage [s].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Backbone and head (ends when decoding reads the head to the host).
    pub detector_s: f64,
    /// Of `detector_s`: resizing the cameras' images and planning their fusion.
    pub cameras_s: f64,
    /// Score threshold and NMS.
    pub decode_s: f64,
    /// Feature sampling, the Interaction Transformer passes and waypoint decoding.
    pub prediction_s: f64,
}

/// The actors of one frame and what finding them cost.
#[derive(Debug, Clone)]
pub struct Inference {
    pub actors: Vec<ActorForecast>,
    pub times: StageTimes,
    /// Cameras the detector fused (0: LiDAR + map only).
    pub cameras_fused: usize,
}

/// The detector's output for one frame, before the prediction stage.
#[derive(Debug, Clone)]
pub struct FrameDetections {
    /// BEV feature map `[1, C_f, H/s, W/s]`.
    pub features: Tensor<4>,
    /// Decoded detections, best first, at most `max_actors_per_sample`.
    pub detections: Vec<Detection>,
    pub times: StageTimes,
    /// Cameras the detector fused (0: LiDAR + map only).
    pub cameras_fused: usize,
}

/// Detector and prediction stage as one module (paper §III-E).
#[derive(Module, Debug)]
pub struct InteractionTransformerNet {
    detector: Detector,
    predictor: TrajectoryPredictor,
    classifier: Option<ClassificationHead>,
    #[module(skip)]
    config: ModelConfig,
}

impl InteractionTransformerNet {
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    fn feature_grid(&self) -> FeatureGrid {
        FeatureGrid {
            geometry: self.config.bev.grid,
            stride: self.detector.output_stride(),
        }
    }

    fn limits(&self) -> ActorLimits {
        ActorLimits {
            max_actors_per_sample: self.config.max_actors_per_sample,
            ..ActorLimits::default()
        }
    }

    /// [C, H, W] of the BEV input.
    pub fn input_shape(&self) -> [usize; 3] {
        self.input_format().shape
    }

    /// Shape and encoding of the BEV input: every tensor given to [`Self::forward_train`] and
    /// [`Self::detect`] holds front-end values passed through [`InputFormat::encode`].
    pub fn input_format(&self) -> InputFormat {
        let grid = &self.config.bev.grid;
        self.config
            .detector
            .bev
            .input_format(grid.rows(), grid.cols())
    }

    /// The network for inference only: [`Detector::fold_batch_norm`]. Not for training or
    /// saving.
    pub fn fold_batch_norm(self) -> Self {
        Self {
            detector: self.detector.fold_batch_norm(),
            ..self
        }
    }

    fn check_input(&self, bev: &Tensor<4>) -> Result<(), NetError> {
        let [_, c, h, w] = bev.dims();
        let expected = self.input_shape();
        if [c, h, w] != expected {
            return Err(NetError::InputShape {
                got: bev.dims().to_vec(),
                expected,
            });
        }
        Ok(())
    }

    /// L_total of a batch: `bev` `[B, C, H, W]` (encoded: [`Self::input_format`]) and its
    /// labels (one list per sample, in `base_link`), with the prediction stage run on
    /// `source`'s boxes.
    pub fn forward_train(
        &self,
        bev: Tensor<4>,
        labels: &[Vec<ActorLabel>],
        source: ActorSource,
    ) -> Result<NetLoss, NetError> {
        self.forward_train_fused(bev, labels, source, None)
    }

    /// [`Self::forward_train`] with the batch's cameras ([`Self::plan_cameras`]) fused in.
    pub fn forward_train_fused(
        &self,
        bev: Tensor<4>,
        labels: &[Vec<ActorLabel>],
        source: ActorSource,
        cameras: Option<CameraBatch<'_>>,
    ) -> Result<NetLoss, NetError> {
        self.check_input(&bev)?;
        check_labels(labels, bev.dims()[0])?;
        let device = bev.device();
        let grid = self.config.bev.grid;
        let stride = self.detector.output_stride();
        let DetectorOutput { features, head } = self.detector.forward(bev, cameras);
        let targets =
            DetectionTargets::build(labels, &grid, stride, &self.config.detector.targets)?
                .to_tensors(&device);
        let detection = self.config.detector.loss.loss(head.clone(), &targets);
        let found = match source {
            ActorSource::GroundTruth => Vec::new(),
            ActorSource::Detections => {
                decode_detections(head.detach(), &grid, stride, &self.config.detector.decode)?
            }
        };
        let prediction = self.forward_prediction_train(features, found, labels, source)?;
        let total =
            detection.total.clone() + prediction.total.clone() * self.config.prediction_weight;
        Ok(NetLoss {
            total,
            detection,
            prediction,
        })
    }

    /// L_prop + L_refine of the prediction stage alone, on detector `features`
    /// `[B, C_f, H/s, W/s]` and decoded `detections` (best first per sample, `batch` indexing
    /// `labels`) computed elsewhere — a frozen detector's cached outputs — with the prediction
    /// stage run on `source`'s boxes (`detections` is ignored for ground truth).
    pub fn forward_prediction_train(
        &self,
        features: Tensor<4>,
        detections: Vec<Detection>,
        labels: &[Vec<ActorLabel>],
        source: ActorSource,
    ) -> Result<PredictionLoss, NetError> {
        let batch = features.dims()[0];
        check_labels(labels, batch)?;
        let device = features.device();
        let boxes = match source {
            ActorSource::GroundTruth => label_detections(labels, |_, _| true),
            ActorSource::Detections => self.with_missed_labels(detections, labels),
        };
        let actors = ActorBatch::from_detections(&boxes, batch, self.limits(), &device)?;
        let output = self
            .predictor
            .forward(features, &self.feature_grid(), &actors)?;
        let targets =
            PredictionTargets::new(&actors, labels, &self.config.prediction_loss, &device)?;
        Ok(self
            .config
            .prediction_loss
            .loss(&output, &targets, &actors)?)
    }

    /// This net's trained detector with a fresh prediction stage of another config (and its
    /// loss), initialised on `device`: the budget-fair ablation trains only the new predictor.
    pub fn with_predictor(
        self,
        predictor: PredictorConfig,
        prediction_loss: PredictionLossConfig,
        device: &Device,
    ) -> Result<Self, NetError> {
        let config = ModelConfig {
            predictor,
            prediction_loss,
            ..self.config
        };
        config.validate()?;
        Ok(Self {
            detector: self.detector,
            predictor: config.predictor.init(device)?,
            classifier: self.classifier,
            config,
        })
    }

    /// The same net, detector and prediction stage, trained from now on under
    /// `prediction_loss` (fine-tuning a prediction stage with another collision weight).
    pub fn with_prediction_loss(
        self,
        prediction_loss: PredictionLossConfig,
    ) -> Result<Self, NetError> {
        let config = ModelConfig {
            prediction_loss,
            ..self.config
        };
        config.validate()?;
        Ok(Self { config, ..self })
    }

    /// The same net with the detector frozen: no gradient reaches its weights and its batch
    /// norms keep their running statistics, so an optimiser step leaves it bit-identical.
    pub fn freeze_detector(self) -> Self {
        Self {
            detector: self.detector.freeze(),
            ..self
        }
    }

    /// The detections of each sample, best first, plus the labels none of them found (IoU ≤
    /// `missed_label_iou`), within `max_actors_per_sample`: the missed labels take precedence
    /// (they are the supervision), so the weakest detections give way — and a label only a
    /// dropped detection had found counts as missed in turn.
    fn with_missed_labels(
        &self,
        found: Vec<Detection>,
        labels: &[Vec<ActorLabel>],
    ) -> Vec<Detection> {
        let max = self.config.max_actors_per_sample;
        let min_iou = self.config.missed_label_iou;
        let mut actors = Vec::new();
        for sample in 0..labels.len() {
            let mut kept: Vec<Detection> = found
                .iter()
                .filter(|d| d.batch == sample)
                .copied()
                .collect();
            kept.truncate(max);
            loop {
                let missed = label_detections(labels, |b, label| {
                    b == sample && !kept.iter().any(|d| d.bbox.iou(&label.bbox) > min_iou)
                });
                if kept.len() + missed.len() <= max || kept.is_empty() {
                    let room = max - kept.len();
                    kept.extend(missed.into_iter().take(room));
                    break;
                }
                let fits = max.saturating_sub(missed.len());
                kept.truncate(fits.min(kept.len() - 1));
            }
            actors.extend(kept);
        }
        actors
    }

    /// At most `max_actors_per_sample` detections per sample, best first (decoding sorts them
    /// by sample, then score).
    fn keep_best(&self, detections: Vec<Detection>) -> Vec<Detection> {
        let mut kept: Vec<Detection> = Vec::with_capacity(detections.len());
        let mut run = 0;
        for d in detections {
            run = if kept.last().is_some_and(|l| l.batch == d.batch) {
                run + 1
            } else {
                0
            };
            if run < self.config.max_actors_per_sample {
                kept.push(d);
            }
        }
        kept
    }

    /// The detector's output and decoded detections for `bev` `[B, C, H, W]` (encoded:
    /// [`Self::input_format`]).
    pub fn detect(&self, bev: Tensor<4>) -> Result<(DetectorOutput, Vec<Detection>), NetError> {
        self.detect_fused(bev, None)
    }

    /// [`Self::detect`] with a batch's cameras ([`Self::plan_cameras`]) fused in.
    pub fn detect_fused(
        &self,
        bev: Tensor<4>,
        cameras: Option<CameraBatch<'_>>,
    ) -> Result<(DetectorOutput, Vec<Detection>), NetError> {
        self.check_input(&bev)?;
        let output = self.detector.forward(bev, cameras);
        let detections = decode_detections(
            output.head.clone(),
            &self.config.bev.grid,
            self.detector.output_stride(),
            &self.config.detector.decode,
        )?;
        Ok((output, self.keep_best(detections)))
    }

    /// Trajectories for `detections` (of a batch of one) from the detector's `features`,
    /// in `base_link`, in detection order.
    pub fn predict(
        &self,
        features: Tensor<4>,
        detections: &[Detection],
    ) -> Result<Vec<ActorForecast>, NetError> {
        let device = features.device();
        let actors = ActorBatch::from_detections(detections, 1, self.limits(), &device)?;
        let output = self
            .predictor
            .forward(features.clone(), &self.feature_grid(), &actors)?;
        let trajectories = output.trajectories(&actors)?;
        let classes = self.classify(features, detections);
        Ok(detections
            .iter()
            .zip(trajectories)
            .enumerate()
            .map(|(i, (d, trajectory))| {
                let mut actor = forecast(d, &trajectory);
                if let Some((probabilities, min_confidence)) = &classes {
                    actor.class_probabilities = probabilities.get(i).copied();
                    actor.class = actor
                        .class_probabilities
                        .and_then(|p| p.confident(*min_confidence));
                }
                actor
            })
            .collect())
    }

    /// The class probabilities of `detections` (of a batch of one) and the head's confidence
    /// threshold; `None` without a classification head.
    fn classify(
        &self,
        features: Tensor<4>,
        detections: &[Detection],
    ) -> Option<(Vec<ClassProbabilities>, f32)> {
        let head = self.classifier.as_ref()?;
        let config = self.config.classification.as_ref()?;
        let boxes: Vec<BevBox> = detections.iter().map(|d| d.bbox).collect();
        let probabilities = head.classify(
            features,
            &self.config.bev.grid,
            self.detector.output_stride(),
            &boxes,
        );
        Some((probabilities, config.min_confidence))
    }

    /// This net with `head` (trained for `config`) as its classification head; the detector
    /// and prediction stage are unchanged.
    pub fn with_classifier(
        self,
        head: ClassificationHead,
        config: ClassificationHeadConfig,
    ) -> Result<Self, NetError> {
        let config = ModelConfig {
            classification: Some(config),
            ..self.config
        };
        config.validate()?;
        Ok(Self {
            classifier: Some(head),
            config,
            ..self
        })
    }

    /// This net (with a camera stream) with `lidar`'s LiDAR + map detector parts, prediction
    /// stage and classification head: trained weights under a new camera stream. `lidar` must
    /// have no camera stream and this net's widths (BEV stream, head, prediction stage); loss
    /// weights and decoding may differ, this net's are kept.
    pub fn with_lidar_weights_of(self, lidar: Self) -> Result<Self, NetError> {
        let (ours, theirs) = (&self.config, &lidar.config);
        let predictor_json = |c: &ModelConfig| serde_json::to_value(&c.predictor).ok();
        let same_widths = theirs.detector.bev == ours.detector.bev
            && theirs.detector.head() == ours.detector.head()
            && predictor_json(theirs).is_some()
            && predictor_json(theirs) == predictor_json(ours);
        if !same_widths || lidar.detector.has_image_stream() {
            return Err(NetError::InvalidConfig(
                "the LiDAR weights differ from this network by more than its camera stream".into(),
            ));
        }
        Ok(Self {
            detector: self.detector.with_lidar_parts_of(lidar.detector),
            predictor: lidar.predictor,
            classifier: lidar.classifier,
            config: ModelConfig {
                classification: lidar.config.classification,
                ..self.config
            },
        })
    }

    /// This net with its camera stream's ResNet-18 taken from a torchvision safetensors file
    /// ([`Detector::with_imagenet_resnet18`]).
    pub fn with_imagenet_resnet18(self, path: &Path) -> Result<Self, ResNetWeightsError> {
        Ok(Self {
            detector: self.detector.with_imagenet_resnet18(path)?,
            ..self
        })
    }

    /// This net without its classification head (for training that changes the features the
    /// head reads).
    pub fn without_classifier(self) -> Self {
        Self {
            classifier: None,
            config: ModelConfig {
                classification: None,
                ..self.config
            },
            ..self
        }
    }

    /// Detections and trajectories of one BEV frame (and the cameras near it in time) on
    /// `device`, for the node.
    pub fn infer(
        &self,
        frame: &BevTensor,
        cameras: &[CameraFrame<'_>],
        device: &Device,
    ) -> Result<Inference, NetError> {
        let found = self.detect_frame(frame, cameras, device)?;
        let started = Instant::now();
        let actors = self.predict(found.features, &found.detections)?;
        Ok(Inference {
            actors,
            times: StageTimes {
                prediction_s: started.elapsed().as_secs_f64(),
                ..found.times
            },
            cameras_fused: found.cameras_fused,
        })
    }

    /// Whether the detector has an image stream, so that cameras given to [`Self::infer`]
    /// are used.
    pub fn has_image_stream(&self) -> bool {
        self.detector.has_image_stream()
    }

    /// The fusion plan of each frame's cameras (a batch's, or one frame's); `None` without an
    /// image stream, a usable camera or one that sees an occupied cell.
    pub fn plan_cameras(
        &self,
        frames: &[FrameCameras<'_>],
        device: &Device,
    ) -> Result<Option<PlannedCameras>, NetError> {
        let detector = &self.config.detector;
        let (Some(stream), Some(fusion)) = (&detector.image, detector.fusion()) else {
            return Ok(None);
        };
        let layout = FusionLayout {
            grid: &self.config.bev.grid,
            stream,
            fusion: &fusion,
            stride: self.detector.output_stride(),
        };
        Ok(PlannedCameras::plan(layout, frames, device)?)
    }

    /// The mean point height of each feature cell of `frame` (not yet encoded), which
    /// [`Self::plan_cameras`] places the cameras' pixels at.
    pub fn cell_heights(&self, frame: &BevTensor) -> Result<Vec<Option<f32>>, NetError> {
        Ok(occupied_cell_heights(
            frame,
            &self.config.bev,
            self.detector.output_stride(),
        )?)
    }

    /// Whether `other`'s detector has this one's config and exactly its weights and running
    /// statistics: a frozen-detector variant belongs to the base model it was trained on.
    pub fn same_detector(&self, other: &Self) -> bool {
        fn bits(detector: &Detector) -> Vec<(String, Option<Vec<u32>>)> {
            detector
                .collect(None, None, false)
                .into_iter()
                .map(|t| {
                    let values = to_data(&t).ok().and_then(|d| d.try_to_vec::<f32>().ok());
                    (
                        t.name.clone(),
                        values.map(|v| v.iter().map(|x| x.to_bits()).collect()),
                    )
                })
                .collect()
        }
        self.config.detector == other.config.detector
            && bits(&self.detector) == bits(&other.detector)
    }

    /// The detector's half of [`Self::infer`]: features and decoded detections of one BEV
    /// frame on `device`, timed (the prediction time is left 0; the detector time includes
    /// resizing the camera images and planning their fusion). Models that share this detector
    /// (the frozen-detector ablation) can each [`Self::predict`] from one call.
    pub fn detect_frame(
        &self,
        frame: &BevTensor,
        cameras: &[CameraFrame<'_>],
        device: &Device,
    ) -> Result<FrameDetections, NetError> {
        let got = [frame.channels, frame.rows, frame.cols];
        if frame.data.len() != got.iter().product::<usize>() {
            return Err(NetError::InputShape {
                got: vec![frame.data.len()],
                expected: self.input_shape(),
            });
        }
        let started = Instant::now();
        let mut values = frame.data.clone();
        self.input_format().encode(&mut values);
        let bev = Tensor::<4>::from_data(
            TensorData::new(values, [1, frame.channels, frame.rows, frame.cols]),
            device,
        );
        self.check_input(&bev)?;
        let planning = Instant::now();
        let planned = if cameras.is_empty() || !self.has_image_stream() {
            None
        } else {
            let cell_heights_m = self.cell_heights(frame)?;
            let frame = FrameCameras {
                cell_heights_m: &cell_heights_m,
                cameras,
            };
            self.plan_cameras(&[frame], device)?
        };
        let cameras_s = planning.elapsed().as_secs_f64();
        let output = self
            .detector
            .forward(bev, planned.as_ref().map(PlannedCameras::batch));
        let head_values = output.head.clone().into_data(); // waits for the detector
        let detector_s = started.elapsed().as_secs_f64();
        let detections = decode_detections(
            Tensor::from_data(head_values, device),
            &self.config.bev.grid,
            self.detector.output_stride(),
            &self.config.detector.decode,
        )?;
        let detections = self.keep_best(detections);
        Ok(FrameDetections {
            features: output.features,
            detections,
            times: StageTimes {
                detector_s,
                cameras_s,
                decode_s: started.elapsed().as_secs_f64() - detector_s,
                prediction_s: 0.0,
            },
            cameras_fused: planned.as_ref().map_or(0, PlannedCameras::count),
        })
    }
}

fn check_labels(labels: &[Vec<ActorLabel>], batch: usize) -> Result<(), NetError> {
    if labels.len() != batch {
        return Err(NetError::LabelBatch {
            labels: labels.len(),
            batch,
        });
    }
    Ok(())
}

/// The labels `keep` accepts, as score-1 detections.
fn label_detections(
    labels: &[Vec<ActorLabel>],
    keep: impl Fn(usize, &ActorLabel) -> bool,
) -> Vec<Detection> {
    let mut detections = Vec::new();
    for (b, sample) in labels.iter().enumerate() {
        for label in sample.iter().filter(|l| keep(b, l)) {
            detections.push(Detection {
                batch: b,
                score: 1.0,
                bbox: label.bbox,
            });
        }
    }
    detections
}

/// A detection and its trajectory's `(x_m, y_m, yaw_rad)` waypoints, [`FUTURE_STEP_S`] apart.
fn forecast(detection: &Detection, trajectory: &[[f32; 3]]) -> ActorForecast {
    let waypoints = trajectory
        .iter()
        .enumerate()
        .map(|(step, pose)| ForecastWaypoint {
            time_s: (step + 1) as f64 * f64::from(FUTURE_STEP_S),
            x_m: pose[0],
            y_m: pose[1],
            yaw_rad: pose[2],
        })
        .collect();
    ActorForecast {
        bbox: detection.bbox,
        score: detection.score,
        class: None,
        class_probabilities: None,
        waypoints,
    }
}
