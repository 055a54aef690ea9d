//! The bag-replay harness behind `itx replay BAG…`: every bag goes message by message, in
//! recorded order, through the node's own [`Pipeline`] — front end, model, output messages —
//! as fast as the machine goes and deterministically. What comes out can be recorded to a new bag (with the inputs if
//! asked), scored against the bag's `/ground_truth/actors` with the [`metrics`] module and
//! drawn to PNGs; the summary gives frames, per-frame latency and the metrics.
//!
//! Each bag restarts the pipeline (bags are separate drives); the recorded outputs carry
//! the log time of the sweep they answer, so they interleave with the inputs as a live
//! recording of the node would, minus the processing delay.
//!
//! [`metrics`]: crate::metrics

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use ros2_client::qos::Durability;
use serde::Serialize;
use thiserror::Error;
use tracing::warn;

use super::{pointcloud_topic, replay_bag, ReplayError, ReplaySink};
use crate::bag::{BagError, BagMessage, BagReader, BagWriter};
use crate::bench::Percentiles;
use crate::bev::voxelizer::InvalidConfig;
use crate::bev::{BevTensor, VoxelizerConfig};
use crate::evaluation::{frame_eval, ground_truth_in_base};
use crate::frontend::{BevFrame, FrontendCounters};
use crate::metrics::tracking::{
    TrackHypothesis, TrackingConfig, TrackingEvaluator, TrackingSummary,
};
use crate::metrics::{
    Breakdown, BreakdownConfig, BreakdownReport, EvalActor, EvalConfig, Evaluator, LabelledFrame,
    LabelledObject, MetricsError, Report, SensorFigures, SensorFiguresReport,
};
use crate::model::ActorForecast;
use crate::pipeline::{
    Pipeline, SweepOutputs, ACTORS_TOPIC, MARKERS_TOPIC, OBJECTS_TOPIC, TRACKED_OBJECTS_TOPIC,
};
use crate::player::topic_qos;
use crate::render::RenderError;
use crate::render::{render_frame, FrameOverlay};
use crate::ros::args::NodeArgs;
use crate::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use crate::ros::msgs::RosMessage;
use crate::shutdown::ShutdownSignal;
use crate::sim::topics::GROUND_TRUTH;

/// Predicted frames kept while waiting for their ground truth, and ground truth kept while
/// waiting for its frame: recorders write the two in either order, but close together.
const MAX_PENDING_FRAMES: usize = 64;

/// What a replay does besides running the model.
#[derive(Debug, Clone, Default)]
pub struct HarnessOptions {
    /// The point-cloud topic that drives frames (default: each bag's first).
    pub pointcloud_topic: Option<String>,
    /// Stop each bag after this many frames.
    pub max_frames: Option<u64>,
    /// Record the outputs to a new bag directory here.
    pub record: Option<PathBuf>,
    /// Record the input messages too.
    pub record_inputs: bool,
    /// Score the outputs against the bag's ground truth ([`GROUND_TRUTH`]): the paper's
    /// metrics on its vehicles, and the breakdown by range and points on all its objects.
    pub evaluate: bool,
    /// What the breakdown measures (and where the bags' labels hold).
    pub breakdown: BreakdownConfig,
    /// Write BEV PNGs here.
    pub render_dir: Option<PathBuf>,
    /// Draw every n-th frame (0 is taken as 1).
    pub render_every: u64,
    /// Draw a progress bar.
    pub progress: bool,
}

/// Why a replay stopped (bad messages only skip a message).
#[derive(Debug, Error)]
pub enum HarnessError {
    #[error("{bag}: {source}")]
    Replay {
        bag: PathBuf,
        source: Box<ReplayError>,
    },
    #[error("recording: {0}")]
    Record(#[from] BagError),
    #[error(transparent)]
    FrontEnd(#[from] InvalidConfig),
    #[error("{path}: {source}")]
    Render {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("drawing: {0}")]
    Draw(#[from] RenderError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("metrics: {0}")]
    Metrics(#[from] MetricsError),
}

/// What a replay did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct HarnessSummary {
    pub bags: usize,
    pub messages_read: u64,
    /// BEV frames built (each answered by one set of outputs unless the model failed).
    pub frames: u64,
    pub actors_published: u64,
    /// Of them, by `ActorClass` value: unknown, car, van, truck, bus.
    pub actors_by_class: [u64; 5],
    pub prediction_errors: u64,
    /// Answered frames into which the detector fused at least one camera, and the others.
    pub frames_fused: u64,
    pub frames_lidar_only: u64,
    /// Per frame, from handing the sweep to the front end to the output messages [ms].
    pub latency: Option<Percentiles>,
    /// Summed over the bags.
    pub counters: FrontendCounters,
    /// Frames scored against ground truth, and ground-truth messages no frame answered.
    pub evaluated_frames: u64,
    pub unmatched_ground_truth: u64,
    pub report: Option<Report>,
    pub breakdown: Option<BreakdownReport>,
    /// Points per sweep and per judged vehicle, to set beside other sensors and the simulator.
    pub sensor: Option<SensorFiguresReport>,
    /// The published track ids scored against the labels' (CLEAR-MOT, each bag a sequence).
    pub tracking: Option<TrackingSummary>,
    pub recorded: Option<PathBuf>,
    pub rendered: Vec<PathBuf>,
    pub stopped_early: bool,
}

/// Replays `bags` through `pipeline`, restarted for each bag.
pub fn run(
    bags: &[PathBuf],
    pipeline: &mut Pipeline,
    options: &HarnessOptions,
    shutdown: Option<&ShutdownSignal>,
) -> Result<HarnessSummary, HarnessError> {
    let readers = bags
        .iter()
        .map(|bag| {
            BagReader::open(bag).map_err(|e| HarnessError::Replay {
                bag: bag.clone(),
                source: Box::new(e.into()),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut sweeps_total = 0;
    for (reader, bag) in readers.iter().zip(bags) {
        let topic =
            pointcloud_topic(reader, options.pointcloud_topic.as_deref()).map_err(|source| {
                HarnessError::Replay {
                    bag: bag.clone(),
                    source: Box::new(source),
                }
            })?;
        let count = reader.topics().iter().find(|t| t.name == topic);
        let count = count.map_or(0, |t| t.message_count);
        sweeps_total += options.max_frames.map_or(count, |m| m.min(count));
    }
    if let Some(dir) = &options.render_dir {
        std::fs::create_dir_all(dir).map_err(|source| HarnessError::Io {
            path: dir.clone(),
            source,
        })?;
    }
    let mut state = Harness {
        options,
        bev: pipeline.frontend().config().bev.clone(),
        outputs_namespace: NodeArgs::default(),
        recorder: options
            .record
            .as_deref()
            .map(BagWriter::create)
            .transpose()?,
        latched_inputs: Vec::new(),
        latencies_s: Vec::new(),
        pending_frames: BTreeMap::new(),
        pending_truth: BTreeMap::new(),
        breakdown: Breakdown::default(),
        sensor: SensorFigures::default(),
        evaluator: Evaluator::default(),
        tracking: TrackingEvaluator::new(TrackingConfig::default()),
        bar: progress_bar(options.progress, sweeps_total),
        summary: HarnessSummary {
            bags: bags.len(),
            ..HarnessSummary::default()
        },
        pending_picture: None,
        error: None,
        bag_index: 0,
    };
    for (bag_index, (reader, bag)) in readers.iter().zip(bags).enumerate() {
        state.bag_index = bag_index;
        state.latched_inputs = reader
            .topics()
            .iter()
            .filter(|t| topic_qos(t).durability == Durability::TransientLocal)
            .map(|t| t.name.clone())
            .collect();
        pipeline.restart()?;
        state.tracking.start_sequence();
        let replay = replay_bag(
            reader,
            pipeline,
            options.pointcloud_topic.as_deref(),
            options.max_frames,
            shutdown,
            &mut state,
        )
        .map_err(|source| HarnessError::Replay {
            bag: bag.clone(),
            source: Box::new(source),
        })?;
        state.flush_picture();
        if let Some(error) = state.error.take() {
            return Err(error);
        }
        state.summary.messages_read += replay.messages_read;
        state.summary.counters += replay.counters;
        if options.evaluate {
            state.summary.unmatched_ground_truth += state.pending_truth.len() as u64;
        }
        state.pending_truth.clear();
        state.pending_frames.clear();
        if replay.stopped_early && shutdown.is_some_and(ShutdownSignal::is_requested) {
            state.summary.stopped_early = true;
            break;
        }
    }
    state.bar.finish_and_clear();
    let mut summary = state.summary;
    summary.latency = Percentiles::of(std::mem::take(&mut state.latencies_s));
    if options.evaluate {
        summary.report = Some(state.evaluator.report(&EvalConfig::default())?);
        summary.breakdown = Some(state.breakdown.report(&options.breakdown)?);
        summary.sensor = state.sensor.report();
        summary.tracking = Some(state.tracking.report());
    }
    if let Some(recorder) = state.recorder {
        summary.recorded = Some(recorder.finish()?);
    }
    Ok(summary)
}

/// The replay's state, fed by [`replay_bag`] through [`ReplaySink`].
struct Harness<'a> {
    options: &'a HarnessOptions,
    /// The BEV input, for the pictures.
    bev: VoxelizerConfig,
    /// The node's default name, for the recorded topic names.
    outputs_namespace: NodeArgs,
    recorder: Option<BagWriter>,
    /// Input topics recorded as latched.
    latched_inputs: Vec<String>,
    latencies_s: Vec<f64>,
    /// Forecasts by sweep stamp [ns], waiting for their ground truth.
    pending_frames: BTreeMap<i64, PendingFrame>,
    /// Ground truth in `base_link` by stamp [ns], waiting for its frame.
    pending_truth: BTreeMap<i64, FrameTruth>,
    evaluator: Evaluator,
    breakdown: Breakdown,
    sensor: SensorFigures,
    tracking: TrackingEvaluator,
    bar: ProgressBar,
    summary: HarnessSummary,
    /// A frame due for drawing, waiting for its ground truth.
    pending_picture: Option<PendingPicture>,
    /// The first error a callback met; the replay of that bag ends with it.
    error: Option<HarnessError>,
    bag_index: usize,
}

impl Harness<'_> {
    fn record<T: RosMessage>(&mut self, name: &str, log_time_ns: i64, message: &T) {
        let Some(recorder) = self.recorder.as_mut() else {
            return;
        };
        let topic = match self.outputs_namespace.resolve(name) {
            Ok(topic) => topic,
            Err(e) => {
                self.error.get_or_insert(HarnessError::Io {
                    path: PathBuf::from(name),
                    source: std::io::Error::other(e.to_string()),
                });
                return;
            }
        };
        if let Err(e) = recorder.write(&topic, log_time_ns, message) {
            self.error.get_or_insert(e.into());
        }
    }

    /// Draws the frame if it is due: at once when its ground truth is in, otherwise once the
    /// truth arrives (recorders write it after the sweep) or the next picture is due.
    fn render(&mut self, frame: &BevFrame<'_>, forecasts: &[ActorForecast]) {
        if self.options.render_dir.is_none()
            || !(self.summary.frames - 1).is_multiple_of(self.options.render_every.max(1))
        {
            return;
        }
        self.flush_picture();
        match self.pending_truth.get(&frame.stamp_ns) {
            Some(truth) => {
                let truth = truth.actors.clone();
                self.draw(frame.stamp_ns, frame.tensor, forecasts, &truth);
            }
            None => {
                self.pending_picture = Some(PendingPicture {
                    stamp_ns: frame.stamp_ns,
                    bev: frame.tensor.clone(),
                    forecasts: forecasts.to_vec(),
                });
            }
        }
    }

    /// Draws the picture waiting for its ground truth, with the truth if it has come.
    fn flush_picture(&mut self) {
        if let Some(picture) = self.pending_picture.take() {
            let truth = self.pending_truth.get(&picture.stamp_ns);
            let truth = truth.map(|t| t.actors.clone()).unwrap_or_default();
            self.draw(picture.stamp_ns, &picture.bev, &picture.forecasts, &truth);
        }
    }

    fn draw(
        &mut self,
        stamp_ns: i64,
        bev: &BevTensor,
        forecasts: &[ActorForecast],
        truth: &[EvalActor],
    ) {
        let Some(dir) = self.options.render_dir.as_deref() else {
            return;
        };
        let overlay = FrameOverlay::new(forecasts, truth);
        let image = match render_frame(bev, &self.bev, &overlay) {
            Ok(image) => image,
            Err(e) => {
                self.error.get_or_insert(e.into());
                return;
            }
        };
        let path = frame_png(dir, self.bag_index, stamp_ns);
        match image.save(&path) {
            Ok(()) => self.summary.rendered.push(path),
            Err(source) => {
                self.error
                    .get_or_insert(HarnessError::Render { path, source });
            }
        }
    }

    /// Scores the frame at `stamp_ns` once both its prediction and its ground truth are in.
    fn try_evaluate(&mut self, stamp_ns: i64) {
        let (Some(pending), Some(truth)) = (
            self.pending_frames.get(&stamp_ns),
            self.pending_truth.get(&stamp_ns),
        ) else {
            return;
        };
        let actors = &pending.forecasts;
        // The paper's metrics see what the labels cover: the vehicles, and of both only what
        // lies in the labelled field of view.
        let judged = &self.options.breakdown;
        let vehicles: Vec<EvalActor> = truth
            .actors
            .iter()
            .zip(&truth.is_vehicle)
            .filter(|(a, &v)| v && judged.judges(&a.bbox))
            .map(|(a, _)| a.clone())
            .collect();
        let forecasts: Vec<ActorForecast> = actors
            .iter()
            .filter(|f| judged.judges(&f.bbox))
            .cloned()
            .collect();
        let labelled = LabelledFrame {
            detections: actors.iter().map(|f| (f.bbox, f.score)).collect(),
            objects: truth
                .actors
                .iter()
                .zip(&truth.is_vehicle)
                .map(|(a, &is_vehicle)| LabelledObject {
                    bbox: a.bbox,
                    num_lidar_points: a.num_lidar_points,
                    is_vehicle,
                })
                .collect(),
        };
        let hypotheses: Vec<TrackHypothesis> = actors
            .iter()
            .zip(&pending.track_ids)
            .filter(|(f, &id)| id != 0 && judged.judges(&f.bbox))
            .map(|(f, &track_id)| TrackHypothesis {
                track_id,
                bbox: f.bbox,
                score: f.score,
            })
            .collect();
        self.tracking.add_frame(&vehicles, &hypotheses);
        let distances = vehicles.iter().map(|a| {
            let d = a.bbox.x_m.hypot(a.bbox.y_m);
            (d, a.num_lidar_points)
        });
        self.sensor.add(pending.sweep_points, distances);
        let frame = frame_eval(&forecasts, vehicles);
        self.pending_frames.remove(&stamp_ns);
        self.pending_truth.remove(&stamp_ns);
        match self
            .evaluator
            .add(frame)
            .and_then(|()| self.breakdown.add(labelled))
        {
            Ok(()) => self.summary.evaluated_frames += 1,
            Err(e) => {
                self.error.get_or_insert(e.into());
            }
        }
    }

    fn on_ground_truth(&mut self, pipeline: &Pipeline, message: &BagMessage) {
        let truth: GroundTruthActors = match message.decode() {
            Ok(truth) => truth,
            Err(e) => {
                warn!("ground truth skipped: {e}");
                return;
            }
        };
        let stamp_ns = truth.header.stamp.as_nanos();
        let frontend = pipeline.frontend();
        let base_from_truth = frontend.tf().lookup(
            &frontend.config().sweeps.base_frame,
            &truth.header.frame_id,
            stamp_ns,
        );
        let actors = match base_from_truth {
            Ok(base_from_truth) => ground_truth_in_base(&truth, &base_from_truth, stamp_ns),
            Err(e) => {
                warn!("ground truth at {stamp_ns} ns skipped: no transform into base_link: {e}");
                self.summary.unmatched_ground_truth += 1;
                return;
            }
        };
        match actors {
            Ok(actors) => {
                let is_vehicle = truth
                    .actors
                    .iter()
                    .map(|a| a.classification.is_vehicle())
                    .collect();
                insert_bounded(
                    &mut self.pending_truth,
                    stamp_ns,
                    FrameTruth { actors, is_vehicle },
                );
                if self
                    .pending_picture
                    .as_ref()
                    .is_some_and(|p| p.stamp_ns == stamp_ns)
                {
                    self.flush_picture();
                }
                self.try_evaluate(stamp_ns);
            }
            Err(e) => warn!("ground truth at {stamp_ns} ns skipped: {e}"),
        }
    }
}

impl ReplaySink for Harness<'_> {
    fn sweep(&mut self, message: &BagMessage, outputs: SweepOutputs<'_>, elapsed: Duration) {
        self.summary.frames += 1;
        self.bar.inc(1);
        let frame = outputs.frame;
        let prediction = match outputs.prediction {
            Some(Ok(prediction)) => prediction,
            Some(Err(e)) => {
                self.summary.prediction_errors += 1;
                warn!("frame at {} ns: {e}", frame.stamp_ns);
                return;
            }
            None => return,
        };
        self.latencies_s.push(elapsed.as_secs_f64());
        if prediction.cameras_fused > 0 {
            self.summary.frames_fused += 1;
        } else {
            self.summary.frames_lidar_only += 1;
        }
        let messages = &prediction.messages;
        self.summary.actors_published += messages.actors.actors.len() as u64;
        for actor in &messages.actors.actors {
            let class = usize::from(actor.classification.value);
            if let Some(count) = self.summary.actors_by_class.get_mut(class) {
                *count += 1;
            }
        }
        let log_time_ns = message.log_time_ns;
        self.record(ACTORS_TOPIC, log_time_ns, &messages.actors);
        self.record(OBJECTS_TOPIC, log_time_ns, &messages.objects);
        self.record(
            TRACKED_OBJECTS_TOPIC,
            log_time_ns,
            &messages.tracked_objects,
        );
        self.record(MARKERS_TOPIC, log_time_ns, &messages.markers);
        self.render(&frame, &prediction.forecasts);
        if self.options.evaluate {
            let track_ids = messages.actors.actors.iter().map(|a| a.track_id).collect();
            insert_bounded(
                &mut self.pending_frames,
                frame.stamp_ns,
                PendingFrame {
                    forecasts: prediction.forecasts,
                    track_ids,
                    sweep_points: frame.newest_sweep_points,
                },
            );
            self.try_evaluate(frame.stamp_ns);
        }
    }

    fn message(&mut self, pipeline: &Pipeline, message: &BagMessage) {
        if self.options.record_inputs {
            if let Some(recorder) = self.recorder.as_mut() {
                if self.latched_inputs.iter().any(|t| **t == *message.topic) {
                    recorder.set_latched(&message.topic);
                }
                if let Err(e) = recorder.write_raw(
                    &message.topic,
                    &message.type_name,
                    message.log_time_ns,
                    &message.data,
                ) {
                    self.error.get_or_insert(e.into());
                }
            }
        }
        let wants_truth = self.options.evaluate || self.options.render_dir.is_some();
        if wants_truth
            && *message.topic == *GROUND_TRUTH
            && *message.type_name == *GroundTruthActors::TYPE_NAME
        {
            self.on_ground_truth(pipeline, message);
        }
    }
}

/// One frame's forecasts and the track id each was published with (0: none).
struct PendingFrame {
    forecasts: Vec<ActorForecast>,
    track_ids: Vec<u32>,
    sweep_points: usize,
}

/// One frame's labelled objects, and which of them are vehicles (the detector's classes).
struct FrameTruth {
    actors: Vec<EvalActor>,
    is_vehicle: Vec<bool>,
}

/// A frame to draw once its ground truth is in.
struct PendingPicture {
    stamp_ns: i64,
    bev: BevTensor,
    forecasts: Vec<ActorForecast>,
}

/// Inserts, dropping the oldest entries beyond [`MAX_PENDING_FRAMES`].
fn insert_bounded<T>(map: &mut BTreeMap<i64, T>, stamp_ns: i64, value: T) {
    map.insert(stamp_ns, value);
    while map.len() > MAX_PENDING_FRAMES {
        map.pop_first();
    }
}

fn frame_png(dir: &Path, bag_index: usize, stamp_ns: i64) -> PathBuf {
    dir.join(format!("bag{bag_index}_{stamp_ns}.png"))
}

fn progress_bar(visible: bool, sweeps: u64) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(sweeps);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:30} {pos}/{len} sweeps [{elapsed_precise}<{eta_precise}] {per_sec}",
    ) {
        bar.set_style(style);
    }
    bar
}

impl fmt::Display for HarnessSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} bag(s), {} messages, {} frames, {} actors published, {} prediction errors",
            self.bags,
            self.messages_read,
            self.frames,
            self.actors_published,
            self.prediction_errors
        )?;
        let [unknown, car, van, truck, bus] = self.actors_by_class;
        writeln!(
            f,
            "actors by class: {car} car, {van} van, {truck} truck, {bus} bus, {unknown} unknown"
        )?;
        writeln!(
            f,
            "cameras: {} frames fused, {} LiDAR and map only",
            self.frames_fused, self.frames_lidar_only
        )?;
        if let Some(p) = self.latency {
            writeln!(
                f,
                "frame latency (front end + model): p50 {:.1} ms, p90 {:.1} ms, p99 {:.1} ms",
                p.p50_ms, p.p90_ms, p.p99_ms
            )?;
        }
        writeln!(f, "{}", self.counters)?;
        if let Some(path) = &self.recorded {
            writeln!(f, "recorded {}", path.display())?;
        }
        if !self.rendered.is_empty() {
            writeln!(f, "rendered {} PNG(s)", self.rendered.len())?;
        }
        if let Some(report) = &self.report {
            writeln!(
                f,
                "evaluated {} frames ({} ground-truth messages without a frame)",
                self.evaluated_frames, self.unmatched_ground_truth
            )?;
            write!(f, "{report}")?;
            if let Some(breakdown) = &self.breakdown {
                write!(f, "\n{}", breakdown.to_markdown())?;
            }
            if let Some(tracking) = &self.tracking {
                write!(f, "\n{tracking}")?;
            }
            if let Some(sensor) = &self.sensor {
                write!(f, "\n{sensor}")?;
            }
        }
        if self.stopped_early {
            writeln!(f, "stopped early (signal)")?;
        }
        Ok(())
    }
}
