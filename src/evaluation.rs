//! Scoring a trained model on a simulator benchmark split (paper §IV): each scene is simulated
//! with the training scenario ([`TrainConfig::scene_template`](crate::train::TrainConfig)),
//! every frame goes through the same front end as training
//! ([`ExampleBuilder::frame`]) and the model, and its detections are scored against the whole
//! ground truth in `base_link` by [`crate::metrics`].
//!
//! Memory stays bounded by one scene: BEV tensors are dropped once the model has read them,
//! and only the small per-frame detections and labels are kept for the split's matching.
//! `test-interact` keeps, of each scene's frames, those the interact selector
//! ([`crate::dataset::interact_frames`]) picks within that scene's window. The selector
//! needs the frames after a frame to decide on it, so each simulated sample waits (at most 5 s
//! of frames, [`FrameSelector`]) until it is known to be kept, and the model runs only on
//! the kept ones.

use std::fmt;
use std::ops::Range;
use std::sync::Arc;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::bev::BevTensor;
use crate::box_fit::{fit_boxes, BoxFitConfig};
use crate::dataset::{
    scene_samples, DataError, ExampleBuilder, ExampleCamera, FrameSelection, FrameSelector,
    SampleFrame,
};
use crate::frontend::MapSource;
use crate::inference::TrainedModel;
use crate::map::{Lanelet2Options, MapRaster};
use crate::metrics::tracking::{
    TrackHypothesis, TrackingConfig, TrackingEvaluator, TrackingSummary,
};
use crate::metrics::{EvalActor, EvalConfig, EvalDetection, Evaluator, FrameEval, MetricsError};
use crate::model::network::{NetError, StageTimes};
use crate::model::ActorForecast;
use crate::sim::{lanelet2_xml, Split, TrainingSample, World};
use crate::tracking::{Tracker, TrackerConfig};
use crate::train::{TrainConfig, TrainError};

pub use crate::dataset::ground_truth_in_base;

/// Most labelled frames simulated per scene (10 min at 10 Hz).
pub const MAX_FRAMES_PER_SCENE: usize = 6000;

/// Why a split could not be evaluated.
#[derive(Debug, Error)]
pub enum EvalError {
    #[error("evaluation options: {0}")]
    Options(String),
    #[error("data: {0}")]
    Data(#[from] DataError),
    #[error("scene seed {seed}, frame {frame}: model: {source}")]
    Model {
        seed: u64,
        frame: usize,
        source: NetError,
    },
    #[error("metrics: {0}")]
    Metrics(#[from] MetricsError),
    #[error("the model's training recipe: {0}")]
    Recipe(#[from] Box<TrainError>),
}

/// The map each frame of a split is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SceneMap {
    /// The scene's `grid_map_msgs/GridMap`, as the simulator publishes it.
    #[default]
    GridMap,
    /// None (zero map channels), as a stack without a map runs.
    Without,
    /// The scene's roads written as a Lanelet2 map and rasterized by the node's reader
    /// ([`crate::sim::lanelet2_xml`], [`MapRaster::from_lanelet2`]).
    Lanelet2,
}

/// Which frames of which split to score, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitEval {
    pub split: Split,
    /// The split's first this many scenes (seeds).
    pub scenes: usize,
    /// Consecutive labelled frames (10 Hz) simulated per scene after the warm-up.
    pub frames_per_scene: usize,
    /// Which map the frames are built with.
    pub map: SceneMap,
    /// Render and fuse the front camera (for a model with a camera stream); false: LiDAR and
    /// map only, as with the camera missing.
    pub cameras: bool,
    pub metrics: EvalConfig,
    /// How the detected boxes are fitted to the returns, as the node fits them.
    pub box_fit: BoxFitConfig,
    /// How the actors are tracked across a scene's frames, and how the tracks of non-interact
    /// splits are scored.
    pub tracker: TrackerConfig,
    pub tracking: TrackingConfig,
}

impl Default for SplitEval {
    fn default() -> Self {
        Self {
            split: Split::Test,
            scenes: 10,
            frames_per_scene: 10,
            map: SceneMap::GridMap,
            cameras: true,
            metrics: EvalConfig::default(),
            box_fit: BoxFitConfig::default(),
            tracker: TrackerConfig::default(),
            tracking: TrackingConfig::default(),
        }
    }
}

impl SplitEval {
    fn seeds(&self) -> Result<Range<u64>, EvalError> {
        let seeds = self.split.seeds();
        let available = seeds.end - seeds.start;
        if self.scenes == 0 || self.scenes as u64 > available {
            return Err(EvalError::Options(format!(
                "{} scenes: the split has 1 to {available}",
                self.scenes
            )));
        }
        if self.frames_per_scene == 0 || self.frames_per_scene > MAX_FRAMES_PER_SCENE {
            return Err(EvalError::Options(format!(
                "{} frames per scene: expected 1 to {MAX_FRAMES_PER_SCENE}",
                self.frames_per_scene
            )));
        }
        // An empty evaluator reports only after checking the config: fail before the long run.
        Evaluator::default().report(&self.metrics)?;
        Ok(seeds.start..seeds.start + self.scenes as u64)
    }
}

/// Model time over the inferred frames [s] (see [`StageTimes`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct InferenceTime {
    pub frames: usize,
    pub detector_s: f64,
    pub decode_s: f64,
    pub prediction_s: f64,
}

impl InferenceTime {
    fn add(&mut self, times: &StageTimes) {
        self.frames += 1;
        self.detector_s += times.detector_s;
        self.decode_s += times.decode_s;
        self.prediction_s += times.prediction_s;
    }

    pub fn total_s(&self) -> f64 {
        self.detector_s + self.decode_s + self.prediction_s
    }

    /// Mean time per frame [s]; `None` before the first frame.
    pub fn mean_frame_s(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.total_s() / self.frames as f64)
    }
}

/// What [`evaluate_split`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitResult {
    /// Scene seeds evaluated, `[first, end)`.
    pub seeds: [u64; 2],
    /// Whether only the interact selector's frames were scored.
    pub interact_only: bool,
    /// Frames simulated and run through the model.
    pub frames_simulated: usize,
    /// Frames scored (all simulated ones, or the interact selector's).
    pub frames_evaluated: usize,
    pub inference: InferenceTime,
    pub report: crate::metrics::Report,
    /// The actors tracked across each scene's frames ([`crate::tracking`], the node's
    /// defaults) and scored by CLEAR-MOT; `None` for the interact splits, whose frames are not
    /// contiguous.
    pub tracking: Option<TrackingSummary>,
}

impl SplitResult {
    fn summary(&self) -> String {
        let [first, end] = self.seeds;
        format!(
            "scenes {first}..{end} ({} scenes){}, {} frames simulated, {} evaluated; model {:.1} ms \
             per frame",
            end - first,
            if self.interact_only {
                ", interact frames only"
            } else {
                ""
            },
            self.frames_simulated,
            self.frames_evaluated,
            1e3 * self.inference.mean_frame_s().unwrap_or(0.0)
        )
    }

    /// The summary line and the report's tables in Markdown.
    pub fn to_markdown(&self) -> String {
        let tracking = self
            .tracking
            .as_ref()
            .map_or(String::new(), |t| format!("\n\n{}", t.to_markdown()));
        format!(
            "{}\n\n{}{tracking}",
            self.summary(),
            self.report.to_markdown()
        )
    }
}

impl fmt::Display for SplitResult {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        writeln!(f, "{}", self.summary())?;
        write!(f, "{}", self.report)?;
        match &self.tracking {
            Some(tracking) => write!(f, "\n{tracking}"),
            None => Ok(()),
        }
    }
}

/// The model's forecasts (in `base_link`) as scored detections, beside the frame's ground
/// truth (in the same `base_link`); the waypoints are the detection's future steps in order.
pub fn frame_eval(forecasts: &[ActorForecast], ground_truth: Vec<EvalActor>) -> FrameEval {
    let detections = forecasts
        .iter()
        .map(|forecast| EvalDetection {
            bbox: forecast.bbox,
            score: forecast.score,
            class: forecast.class_probabilities.map(|p| p.best().0),
            future: forecast
                .waypoints
                .iter()
                .map(|w| [w.x_m, w.y_m, w.yaw_rad])
                .collect(),
        })
        .collect();
    FrameEval {
        detections,
        ground_truth,
    }
}

/// One simulated frame run through a model.
#[derive(Debug, Clone)]
pub struct EvaluatedFrame {
    /// The model's input.
    pub bev: BevTensor,
    /// Its detections beside the whole ground truth, in `base_link`.
    pub eval: FrameEval,
    pub times: StageTimes,
}

/// Runs `model` on `sample` through the front end it was trained with; `seed` and `frame` are
/// for error context.
pub fn evaluate_sample(
    model: &TrainedModel,
    sample: &TrainingSample,
    seed: u64,
    frame: usize,
) -> Result<EvaluatedFrame, EvalError> {
    let builder = ExampleBuilder::new(model.config().perception.clone())?;
    let input = builder.frame(sample)?;
    let mut scored =
        shared_detector_frame(&[model], &input, &BoxFitConfig::default(), seed, frame)?;
    let (_, eval, times) = scored.remove(0);
    Ok(EvaluatedFrame {
        bev: input.bev,
        eval,
        times,
    })
}

/// The first model's detections on `input` (its BEV tensor, and its camera if it has one),
/// and each model's prediction stage run on them: its forecasts with their boxes fitted to the
/// returns, and them scored against its ground truth.
fn shared_detector_frame(
    models: &[&TrainedModel],
    input: &SampleFrame,
    box_fit: &BoxFitConfig,
    seed: u64,
    frame: usize,
) -> Result<Vec<(Vec<ActorForecast>, FrameEval, StageTimes)>, EvalError> {
    let (bev, ground_truth) = (&input.bev, &input.ground_truth);
    let cameras: Vec<_> = input.camera.iter().map(ExampleCamera::frame).collect();
    let model_error = |source| EvalError::Model {
        seed,
        frame,
        source,
    };
    let detector = models[0];
    let found = detector
        .inference_net()
        .detect_frame(bev, &cameras, detector.device())
        .map_err(model_error)?;
    models
        .iter()
        .map(|model| {
            let started = Instant::now();
            let mut actors = model
                .inference_net()
                .predict(found.features.clone(), &found.detections)
                .map_err(model_error)?;
            fit_boxes(box_fit, &input.returns, input.sensor_xy_m, &mut actors);
            let times = StageTimes {
                prediction_s: started.elapsed().as_secs_f64(),
                ..found.times
            };
            let eval = frame_eval(&actors, ground_truth.to_vec());
            Ok((actors, eval, times))
        })
        .collect()
}

/// Runs `model` on the first `options.scenes` scenes × `options.frames_per_scene` frames of
/// `options.split`, scene by scene, and scores the frames; `progress` draws a bar.
pub fn evaluate_split(
    model: &TrainedModel,
    options: &SplitEval,
    progress: bool,
) -> Result<SplitResult, EvalError> {
    let mut results = evaluate_shared_detector(&[model], options, progress)?;
    Ok(results.remove(0))
}

/// [`evaluate_split`] for models that share one detector — the frozen-detector ablation's
/// variants — each scene simulated, voxelized and detected once: the first model's detector
/// runs, and every model's prediction stage runs on its output. One result per model, in
/// order. Models with another front end or detector config than the first are refused (their
/// detector weights are the caller's promise).
pub fn evaluate_shared_detector(
    models: &[&TrainedModel],
    options: &SplitEval,
    progress: bool,
) -> Result<Vec<SplitResult>, EvalError> {
    let seeds = options.seeds()?;
    options
        .box_fit
        .validate()
        .map_err(|e| EvalError::Options(e.to_string()))?;
    let first = models
        .first()
        .ok_or_else(|| EvalError::Options("no model to evaluate".into()))?
        .config();
    if let Some(other) = models
        .iter()
        .map(|m| m.config())
        .find(|c| c.perception != first.perception || c.model.detector != first.model.detector)
    {
        return Err(EvalError::Options(format!(
            "a model's front end or detector differs from the first's: {:?}",
            other.model.detector
        )));
    }
    let mut builder = ExampleBuilder::new(first.perception.clone())?;
    if options.map == SceneMap::Without {
        builder = builder.without_map();
    }
    let stream = first
        .model
        .detector
        .image
        .as_ref()
        .filter(|_| options.cameras);
    if let Some(stream) = stream {
        builder = builder.with_camera([stream.input_width_px, stream.input_height_px]);
    }
    let template = TrainConfig::of_model(models[0])
        .map_err(Box::new)?
        .scene_template(options.frames_per_scene);
    let bar = progress_bar(progress, (options.scenes * options.frames_per_scene) as u64);
    let mut evaluators: Vec<Evaluator> = models.iter().map(|_| Evaluator::default()).collect();
    let mut inference = vec![InferenceTime::default(); models.len()];
    let (mut simulated, mut evaluated) = (0, 0);
    let selection = if options.split.interact_only() {
        FrameSelection::Interact
    } else {
        FrameSelection::All
    };
    let contiguous = !options.split.interact_only();
    let tracker =
        Tracker::new(options.tracker.clone()).map_err(|e| EvalError::Options(e.to_string()))?;
    let mut trackers = vec![tracker; models.len()];
    let mut tracking: Vec<Option<TrackingEvaluator>> = models
        .iter()
        .map(|_| contiguous.then(|| TrackingEvaluator::new(options.tracking.clone())))
        .collect();
    for seed in seeds.clone() {
        bar.set_message(format!("scene {seed}"));
        let builder = match options.map {
            SceneMap::Lanelet2 => {
                let xml = lanelet2_xml(&World::generate(seed));
                let (map, _) = MapRaster::from_lanelet2(&xml, &Lanelet2Options::default())
                    .map_err(|e| EvalError::Options(format!("scene {seed}'s Lanelet2 map: {e}")))?;
                builder
                    .clone()
                    .with_map_source(MapSource::Fixed(Arc::new(map)))
            }
            SceneMap::GridMap | SceneMap::Without => builder.clone(),
        };
        for (tracker, tracking) in trackers.iter_mut().zip(&mut tracking) {
            tracker.clear();
            if let Some(tracking) = tracking {
                tracking.start_sequence();
            }
        }
        let mut score = |(index, sample): (usize, TrainingSample)| -> Result<(), EvalError> {
            let input = builder.frame(&sample)?;
            let scored = shared_detector_frame(models, &input, &options.box_fit, seed, index)?;
            for ((actors, eval, times), ((evaluator, time), (tracker, tracking))) in
                scored.into_iter().zip(
                    evaluators
                        .iter_mut()
                        .zip(&mut inference)
                        .zip(trackers.iter_mut().zip(&mut tracking)),
                )
            {
                time.add(&times);
                if let Some(tracking) = tracking {
                    let update = tracker.update(sample.stamp_ns, &input.map_from_base, &actors);
                    let hypotheses: Vec<TrackHypothesis> = actors
                        .iter()
                        .zip(&update.detection_tracks)
                        .filter_map(|(actor, track)| {
                            Some(TrackHypothesis {
                                track_id: (*track)?,
                                bbox: actor.bbox,
                                score: actor.score,
                            })
                        })
                        .collect();
                    tracking.add_frame(&eval.ground_truth, &hypotheses);
                }
                evaluator.add(eval)?;
            }
            evaluated += 1;
            Ok(())
        };
        let mut selector = FrameSelector::new(selection);
        let with_camera = stream.is_some();
        for sample in scene_samples(&template, seed, options.frames_per_scene, with_camera)? {
            selector
                .push(sample?)
                .into_iter()
                .try_for_each(&mut score)?;
            simulated += 1;
            bar.inc(1);
        }
        selector.finish().into_iter().try_for_each(&mut score)?;
    }
    bar.finish_and_clear();
    evaluators
        .iter()
        .zip(inference)
        .zip(tracking)
        .map(|((evaluator, inference), tracking)| {
            Ok(SplitResult {
                tracking: tracking.map(|t| t.report()),
                seeds: [seeds.start, seeds.end],
                interact_only: options.split.interact_only(),
                frames_simulated: simulated,
                frames_evaluated: evaluated,
                inference,
                report: evaluator.report(&options.metrics)?,
            })
        })
        .collect()
}

fn progress_bar(visible: bool, frames: u64) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(frames);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:30} {pos}/{len} frames [{elapsed_precise}<{eta_precise}] {msg}",
    ) {
        bar.set_style(style);
    }
    bar
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boxes::BevBox;
    use crate::model::ForecastWaypoint;

    fn forecast(
        x_m: f32,
        y_m: f32,
        yaw_rad: f32,
        score: f32,
        waypoints: &[[f32; 3]],
    ) -> ActorForecast {
        ActorForecast {
            bbox: BevBox {
                x_m,
                y_m,
                length_m: 4.5,
                width_m: 1.9,
                yaw_rad,
            },
            score,
            class: None,
            class_probabilities: None,
            waypoints: waypoints
                .iter()
                .enumerate()
                .map(|(k, &[x_m, y_m, yaw_rad])| ForecastWaypoint {
                    time_s: 0.5 * (k + 1) as f64,
                    x_m,
                    y_m,
                    yaw_rad,
                })
                .collect(),
        }
    }

    #[test]
    fn forecasts_become_detections_and_truth_is_kept() {
        let truth = vec![EvalActor {
            track_id: 1,
            class: None,
            bbox: BevBox {
                x_m: 3.0,
                y_m: 4.0,
                length_m: 4.0,
                width_m: 2.0,
                yaw_rad: 0.1,
            },
            num_lidar_points: 7,
            future: vec![Some([3.5, 4.0, 0.1]), None],
        }];
        let forecasts = [
            forecast(
                10.0,
                -2.0,
                2.5,
                0.8,
                &[[11.0, -2.5, 2.4], [12.0, -3.0, 2.3]],
            ),
            forecast(-5.0, 6.0, -2.0, 0.3, &[[-5.0, 6.0, -2.0]]),
        ];
        let frame = frame_eval(&forecasts, truth.clone());
        assert_eq!(frame.ground_truth, truth);
        assert_eq!(frame.detections.len(), 2);
        let d = &frame.detections[0];
        assert_eq!(d.bbox, forecasts[0].bbox);
        assert_eq!(d.score, 0.8);
        assert_eq!(d.future, vec![[11.0, -2.5, 2.4], [12.0, -3.0, 2.3]]);
        assert_eq!(frame.detections[1].future, vec![[-5.0, 6.0, -2.0]]);
        assert_eq!(frame.detections[1].score, 0.3);
    }

    #[test]
    fn a_degenerate_box_is_caught_by_the_evaluator() {
        let bad = forecast(f32::NAN, 1.0, 0.0, 0.5, &[[1.0, 1.0, 0.0]]);
        let mut evaluator = Evaluator::default();
        assert!(matches!(
            evaluator.add(frame_eval(&[bad], Vec::new())),
            Err(MetricsError::InvalidActor { index: 0, .. })
        ));
    }
}
