//! The worker thread: hands TF, map and camera updates and the newest sweep to the
//! [`Pipeline`] (the model runs only when someone listens), and the results to the DDS side
//! for publishing. It runs off the DDS thread so a slow frame never stalls reception.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use tokio::sync::mpsc;
use tracing::{info, warn};

use super::diagnostics::{diagnostic_array, Health, NodeCounters};
use super::inbox::{Inbox, Queued};
use super::params::NodeConfig;
use super::rate_limit::RateLimit;
use crate::map::OccupancyLayer;
use crate::pipeline::{CameraMessage, ModelOutputs, Pipeline};
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;

/// A TF, map or camera message for the front end, in arrival order.
#[derive(Debug)]
pub enum StateUpdate {
    Tf {
        msg: TFMessage,
        is_static: bool,
    },
    Map(GridMap),
    /// One layer of the map as a `nav_msgs/OccupancyGrid`.
    Occupancy {
        layer: OccupancyLayer,
        grid: OccupancyGrid,
    },
    Camera {
        index: usize,
        message: CameraMessage,
    },
}

/// Which older update a new one replaces in the inbox: only a camera's newest image and
/// info, and the newest map, are worth applying.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateKey {
    Map,
    Occupancy(OccupancyLayer),
    CameraImage(usize),
    CameraInfo(usize),
}

impl Queued for StateUpdate {
    type Key = UpdateKey;

    fn key(&self) -> Option<UpdateKey> {
        match self {
            Self::Tf { .. } => None,
            Self::Map(_) => Some(UpdateKey::Map),
            Self::Occupancy { layer, .. } => Some(UpdateKey::Occupancy(*layer)),
            Self::Camera {
                index,
                message: CameraMessage::Info(_),
            } => Some(UpdateKey::CameraInfo(*index)),
            Self::Camera { index, .. } => Some(UpdateKey::CameraImage(*index)),
        }
    }

    fn is_latched(&self) -> bool {
        matches!(
            self,
            Self::Tf {
                is_static: true,
                ..
            } | Self::Map(_)
                | Self::Occupancy { .. }
        )
    }

    fn size_bytes(&self) -> usize {
        /// Headers, numbers and allocation overhead of one message or element, roughly.
        const FIXED: usize = 128;
        let strings = |s: &[String]| s.iter().map(|s| FIXED + s.len()).sum::<usize>();
        FIXED
            + match self {
                Self::Tf { msg, .. } => msg
                    .transforms
                    .iter()
                    .map(|t| FIXED + t.header.frame_id.len() + t.child_frame_id.len())
                    .sum(),
                Self::Map(map) => {
                    let layers = map
                        .data
                        .iter()
                        .map(|layer| FIXED + 4 * layer.data.len() + layer.layout.dim.len() * FIXED);
                    layers.sum::<usize>() + strings(&map.layers) + strings(&map.basic_layers)
                }
                Self::Occupancy { grid, .. } => grid.data.len() + grid.header.frame_id.len(),
                Self::Camera { message, .. } => match message {
                    CameraMessage::Image(image) => image.data.len() + image.encoding.len(),
                    CameraMessage::Compressed(image) => image.data.len() + image.format.len(),
                    CameraMessage::Info(info) => FIXED + 8 * info.d.len(),
                },
            }
    }
}

/// A sweep waiting for the worker.
#[derive(Debug)]
pub struct SweepJob {
    pub msg: PointCloud2,
    pub received_at: Instant,
    /// The publisher's DDS source timestamp [ns since the epoch], when it sent one.
    pub source_time_ns: Option<i64>,
    /// Whether any `~/output/*` had a matched subscriber when the sweep arrived.
    pub outputs_subscribed: bool,
}

/// What one frame publishes.
#[derive(Debug)]
pub struct FrameOutput {
    /// The sweep's stamp.
    pub stamp: Time,
    pub processing_time_ms: f64,
    pub received_at: Instant,
    pub source_time_ns: Option<i64>,
    /// With a model only.
    pub predictions: Option<ModelOutputs>,
}

/// What the worker hands to the DDS side.
#[derive(Debug)]
pub enum Output {
    Frame(FrameOutput),
    Diagnostics(DiagnosticArray),
}

/// The worker's state.
pub struct Worker {
    pub pipeline: Pipeline,
    /// Set while no sweep arrives on the named topic.
    pub silent_input: (Arc<AtomicBool>, String),
    pub config: NodeConfig,
    pub node_fqn: String,
    pub inbox: Arc<Inbox<StateUpdate, SweepJob>>,
    pub undecodable_samples: Arc<AtomicU64>,
    pub outputs: mpsc::Sender<Output>,
}

struct Run {
    counters: NodeCounters,
    warnings: HashMap<&'static str, RateLimit>,
    warn_period: Duration,
    last_processing_time_ms: Option<f64>,
}

impl Run {
    fn warn(&mut self, kind: &'static str, message: impl std::fmt::Display) {
        let period = self.warn_period;
        let limit = self
            .warnings
            .entry(kind)
            .or_insert_with(|| RateLimit::new(period));
        if let Some(suppressed) = limit.allow() {
            if suppressed > 0 {
                warn!("{kind}: {message} ({suppressed} more since the last report)");
            } else {
                warn!("{kind}: {message}");
            }
        }
    }
}

/// Wall-clock time now, for stamps of reports that belong to no sweep.
pub fn wall_clock_now() -> Time {
    let ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    Time::from_nanos(ns)
}

impl Worker {
    /// Runs until the inbox closes; returns the final counters.
    pub fn run(mut self) -> NodeCounters {
        let mut run = Run {
            counters: NodeCounters::default(),
            warnings: HashMap::new(),
            warn_period: Duration::from_secs_f64(self.config.warn_period_s),
            last_processing_time_ms: None,
        };
        if self.config.cameras.is_empty() {
            info!("no cameras configured: LiDAR only");
        }
        let period = Duration::from_secs_f64(self.config.diagnostics_period_s);
        let mut next_report = Instant::now() + period;
        loop {
            let batch = self.inbox.wait(next_report);
            for update in batch.state {
                self.apply(update, &mut run);
            }
            if let Some(job) = batch.sweep {
                if let Some(output) = self.process(job, &mut run) {
                    run.counters.frames_published += 1;
                    if self.outputs.blocking_send(Output::Frame(output)).is_err() {
                        break;
                    }
                }
            }
            if Instant::now() >= next_report || batch.closed {
                next_report = Instant::now() + period;
                let report = self.report(&mut run);
                if self
                    .outputs
                    .blocking_send(Output::Diagnostics(report))
                    .is_err()
                {
                    break;
                }
            }
            if batch.closed {
                break;
            }
        }
        self.counters(&mut run)
    }

    fn counters(&self, run: &mut Run) -> NodeCounters {
        let drops = self.inbox.drops();
        run.counters.frontend = self.pipeline.frontend().counters();
        run.counters.sweeps_superseded = drops.sweeps_superseded;
        run.counters.input_queue_overflows = drops.state_overflow;
        run.counters.inputs_superseded = drops.state_superseded;
        run.counters.undecodable_samples = self.undecodable_samples.load(Ordering::Relaxed);
        run.counters
    }

    fn report(&self, run: &mut Run) -> DiagnosticArray {
        let counters = self.counters(run);
        let health = Health {
            has_model: self.pipeline.has_model(),
            has_map: self.pipeline.frontend().has_map(),
            last_processing_time_ms: run.last_processing_time_ms,
            silent_input: self
                .silent_input
                .0
                .load(Ordering::Relaxed)
                .then_some(self.silent_input.1.as_str()),
        };
        diagnostic_array(&self.node_fqn, wall_clock_now(), &counters, health)
    }

    fn apply(&mut self, update: StateUpdate, run: &mut Run) {
        match update {
            StateUpdate::Tf { msg, is_static } => {
                if let Err(e) = self.pipeline.on_tf(&msg, is_static) {
                    run.warn("tf", e);
                }
            }
            StateUpdate::Map(msg) => match self.pipeline.on_grid_map(&msg) {
                Ok(()) => info!(frame = msg.header.frame_id, "map received"),
                Err(e) => run.warn("map", e),
            },
            StateUpdate::Occupancy { layer, grid } => {
                let frame = grid.header.frame_id.clone();
                match self.pipeline.on_occupancy_grid(layer, grid) {
                    Ok(()) => info!(frame, ?layer, "occupancy grid map received"),
                    Err(e) => run.warn("map", e),
                }
            }
            StateUpdate::Camera { index, message } => {
                if let Err(e) = self.pipeline.on_camera(index, message) {
                    run.counters.camera_errors += 1;
                    run.warn("camera", e);
                }
            }
        }
    }

    fn process(&mut self, job: SweepJob, run: &mut Run) -> Option<FrameOutput> {
        let started = Instant::now();
        let has_model = self.pipeline.has_model();
        let outputs = match self.pipeline.on_sweep(&job.msg, job.outputs_subscribed) {
            Ok(outputs) => outputs,
            Err(e) => {
                run.warn("sweep skipped", e);
                return None;
            }
        };
        if !outputs.frame.map_used {
            run.warn(
                "no map",
                "map channels are zero (no map yet, or no transform to it)",
            );
        }
        let stamp = Time::from_nanos(outputs.frame.stamp_ns);
        let predictions = match outputs.prediction {
            None => {
                if has_model {
                    run.counters.predictions_skipped_unsubscribed += 1;
                }
                None
            }
            Some(Ok(prediction)) => {
                run.counters.predictions += 1;
                if prediction.cameras_fused > 0 {
                    run.counters.frames_fused += 1;
                } else {
                    run.counters.frames_lidar_only += 1;
                }
                Some(prediction.messages)
            }
            Some(Err(e)) => {
                run.counters.prediction_errors += 1;
                run.warn("prediction", e);
                None
            }
        };
        let processing_time_ms = started.elapsed().as_secs_f64() * 1e3;
        run.last_processing_time_ms = Some(processing_time_ms);
        Some(FrameOutput {
            stamp,
            processing_time_ms,
            received_at: job.received_at,
            source_time_ns: job.source_time_ns,
            predictions,
        })
    }
}
