//! Scoring a trained model on a simulator benchmark split (paper §IV): each scene is simulated
//! with the training scenario ([`TrainConfig::scene_template`](crate::train::TrainConfig)),
//! every frame goes through the same front end as training
//! ([`ExampleBuilder::frame`]) and the model, and its detections are scored against the whole
//! ground truth in `base_link` by [`crate::metrics`].
//!
//! Memory stays bounded by one scene: BEV tensors are dropped once the model has read them,
//! and only the small per-frame detections and labels are kept for the split's matching.
//! `test-interact` keeps, of each scene's frames, those the interact selector
//! ([`crate::sim::interact::interact_frames`]) picks within that scene's window. The selector
//! needs the frames after a frame to decide on it, so each simulated sample waits (at most 5 s
//! of frames, [`FrameSelector`]) until it is known to be kept, and the model runs only on
//! the kept ones.

use std::fmt;
use std::ops::Range;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::bev::BevTensor;
use crate::boxes::BevBox;
use crate::inference::TrainedModel;
use crate::metrics::{EvalActor, EvalConfig, EvalDetection, Evaluator, FrameEval, MetricsError};
use crate::model::network::{NetError, StageTimes};
use crate::ros::msgs::interaction_transformer_msgs::PredictedActor;
use crate::sim::interact::{FrameSelection, FrameSelector};
use crate::sim::{Split, TrainingSample};
pub use crate::train::data::ground_truth_in_base;
use crate::train::data::{scene_samples, DataError, ExampleBuilder};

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
}

/// Which frames of which split to score, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitEval {
    pub split: Split,
    /// The split's first this many scenes (seeds).
    pub scenes: usize,
    /// Consecutive labelled frames (10 Hz) simulated per scene after the warm-up.
    pub frames_per_scene: usize,
    pub metrics: EvalConfig,
}

impl Default for SplitEval {
    fn default() -> Self {
        Self {
            split: Split::Test,
            scenes: 10,
            frames_per_scene: 10,
            metrics: EvalConfig::default(),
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
        format!("{}\n\n{}", self.summary(), self.report.to_markdown())
    }
}

impl fmt::Display for SplitResult {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        writeln!(f, "{}", self.summary())?;
        write!(f, "{}", self.report)
    }
}

/// The model's actors (in `base_link`) as scored detections, beside the frame's ground truth
/// (in the same `base_link`). Box heading and waypoints are taken about `base_link` z; the
/// trajectory's waypoints are the detection's future steps in order.
pub fn frame_eval(actors: &[PredictedActor], ground_truth: Vec<EvalActor>) -> FrameEval {
    let detections = actors
        .iter()
        .map(|actor| {
            let p = &actor.pose.position;
            let q = &actor.pose.orientation;
            let forward =
                UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)) * Vector3::x();
            EvalDetection {
                bbox: BevBox {
                    x_m: p.x as f32,
                    y_m: p.y as f32,
                    length_m: actor.length as f32,
                    width_m: actor.width as f32,
                    yaw_rad: forward.y.atan2(forward.x) as f32,
                },
                score: actor.score,
                future: actor
                    .trajectory
                    .iter()
                    .map(|w| [w.x as f32, w.y as f32, w.yaw as f32])
                    .collect(),
            }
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
    let mut scored = shared_detector_frame(&[model], &input.bev, &input.ground_truth, seed, frame)?;
    let (eval, times) = scored.remove(0);
    Ok(EvaluatedFrame {
        bev: input.bev,
        eval,
        times,
    })
}

/// The first model's detections on `bev`, and each model's prediction stage run on them,
/// scored against `ground_truth`.
fn shared_detector_frame(
    models: &[&TrainedModel],
    bev: &BevTensor,
    ground_truth: &[EvalActor],
    seed: u64,
    frame: usize,
) -> Result<Vec<(FrameEval, StageTimes)>, EvalError> {
    let model_error = |source| EvalError::Model {
        seed,
        frame,
        source,
    };
    let detector = models[0];
    let found = detector
        .net()
        .detect_frame(bev, detector.device())
        .map_err(model_error)?;
    models
        .iter()
        .map(|model| {
            let started = Instant::now();
            let actors = model
                .net()
                .predict(found.features.clone(), &found.detections)
                .map_err(model_error)?;
            let times = StageTimes {
                prediction_s: started.elapsed().as_secs_f64(),
                ..found.times
            };
            Ok((frame_eval(&actors, ground_truth.to_vec()), times))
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
    let builder = ExampleBuilder::new(first.perception.clone())?;
    let template = first.scene_template(options.frames_per_scene);
    let bar = progress_bar(progress, (options.scenes * options.frames_per_scene) as u64);
    let mut evaluators: Vec<Evaluator> = models.iter().map(|_| Evaluator::default()).collect();
    let mut inference = vec![InferenceTime::default(); models.len()];
    let (mut simulated, mut evaluated) = (0, 0);
    let selection = if options.split.interact_only() {
        FrameSelection::Interact
    } else {
        FrameSelection::All
    };
    for seed in seeds.clone() {
        bar.set_message(format!("scene {seed}"));
        let mut score = |(index, sample): (usize, TrainingSample)| -> Result<(), EvalError> {
            let input = builder.frame(&sample)?;
            let scored =
                shared_detector_frame(models, &input.bev, &input.ground_truth, seed, index)?;
            for ((eval, times), (evaluator, time)) in scored
                .into_iter()
                .zip(evaluators.iter_mut().zip(&mut inference))
            {
                time.add(&times);
                evaluator.add(eval)?;
            }
            evaluated += 1;
            Ok(())
        };
        let mut selector = FrameSelector::new(selection);
        for sample in scene_samples(&template, seed, options.frames_per_scene)? {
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
        .map(|(evaluator, inference)| {
            Ok(SplitResult {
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
    use crate::ros::msgs::builtin_interfaces::Duration;
    use crate::ros::msgs::geometry_msgs::{Point, Pose, Quaternion as RosQuaternion};
    use crate::ros::msgs::interaction_transformer_msgs::Waypoint;

    fn actor(x: f64, y: f64, yaw_rad: f64, score: f32, waypoints: &[[f64; 3]]) -> PredictedActor {
        let (sin, cos) = (0.5 * yaw_rad).sin_cos();
        PredictedActor {
            id: 0,
            score,
            pose: Pose {
                position: Point { x, y, z: 0.8 },
                orientation: RosQuaternion {
                    x: 0.0,
                    y: 0.0,
                    z: sin,
                    w: cos,
                },
            },
            length: 4.5,
            width: 1.9,
            height: 1.6,
            trajectory: waypoints
                .iter()
                .enumerate()
                .map(|(k, &[x, y, yaw])| Waypoint {
                    time_from_start: Duration {
                        sec: 0,
                        nanosec: 500_000_000 * (k as u32 + 1),
                    },
                    x,
                    y,
                    yaw,
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn predicted_actors_become_detections_and_truth_is_kept() {
        let truth = vec![EvalActor {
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
        let actors = [
            actor(
                10.0,
                -2.0,
                2.5,
                0.8,
                &[[11.0, -2.5, 2.4], [12.0, -3.0, 2.3]],
            ),
            // A heading past ±π comes back wrapped.
            actor(-5.0, 6.0, 4.0, 0.3, &[[-5.0, 6.0, 4.0], [-5.0, 6.0, 4.0]]),
        ];
        let frame = frame_eval(&actors, truth.clone());
        assert_eq!(frame.ground_truth, truth);
        assert_eq!(frame.detections.len(), 2);
        let d = &frame.detections[0];
        assert_eq!(
            (d.bbox.x_m, d.bbox.y_m, d.bbox.length_m, d.bbox.width_m),
            (10.0, -2.0, 4.5, 1.9)
        );
        assert!((d.bbox.yaw_rad - 2.5).abs() < 1e-6, "{}", d.bbox.yaw_rad);
        assert_eq!(d.score, 0.8);
        assert_eq!(d.future, vec![[11.0, -2.5, 2.4], [12.0, -3.0, 2.3]]);
        let wrapped = frame.detections[1].bbox.yaw_rad;
        let expected = (4.0 - std::f64::consts::TAU) as f32;
        assert!((wrapped - expected).abs() < 1e-5, "{wrapped}");
        assert_eq!(frame.detections[1].score, 0.3);
    }

    #[test]
    fn a_degenerate_pose_is_caught_by_the_evaluator() {
        let mut bad = actor(1.0, 1.0, 0.0, 0.5, &[[1.0, 1.0, 0.0]]);
        bad.pose.position.x = f64::NAN;
        let mut evaluator = Evaluator::default();
        assert!(matches!(
            evaluator.add(frame_eval(&[bad], Vec::new())),
            Err(MetricsError::InvalidActor { index: 0, .. })
        ));
    }
}
