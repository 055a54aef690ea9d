//! The ROS 2 node `interaction_transformer` (`itx node --ros-args ...`): a thin driver that
//! wires DDS topics to the [`Pipeline`] (front end, cameras and an [`ActorPredictor`]), over
//! `ros2-client` (no ROS installation needed), in the domain `ROS_DOMAIN_ID` names.
//!
//! Two threads: the DDS task receives every input and publishes every output; the worker owns
//! the pipeline. Sweeps cross in a newest-wins slot, so when a frame takes
//! longer than the sweep period the waiting sweep is replaced (and counted) instead of queued.
//! Topics, types, QoS and frames are listed in [`topics`].
//!
//! It degrades instead of dying: no camera → LiDAR only; no map → zero map channels and a
//! rate-limited warning; a sweep TF cannot place (missing, extrapolating) → skipped and
//! counted; malformed or undecodable messages → logged (rate-limited) and counted. Every
//! counter is on `/diagnostics`.

mod diagnostics;
mod inbox;
mod inputs;
mod params;
mod publishers;
mod rate_limit;
mod silence;
pub mod topics;
mod worker;

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::{NodeName, NodeOptions};
use thiserror::Error;
use tokio::sync::mpsc;
use tracing::{info, warn};

use crate::config::ConfigError;
use crate::frontend::MapSource;
use crate::inference::{default_device, ModelError, TrainedModel};
use crate::map::MapRaster;
use crate::pipeline::{ActorPredictor, Pipeline, PipelineConfig, PipelineConfigError};
use crate::ros::args::{NodeArgs, RosArgsError};
use crate::ros::dds::{context_from_env, DdsError};
use crate::shutdown::ShutdownSignal;

pub use diagnostics::NodeCounters;
pub use params::{CameraTransport, DetectionParams, MapParams, NodeConfig, NodeSettings};

use inbox::{Inbox, InboxLimits};
use inputs::{Input, Subscriptions};
use publishers::Publishers;
use rate_limit::RateLimit;
use silence::SweepWatch;
use worker::{SweepJob, Worker};

/// How often the DDS task checks for a shutdown request.
const STOP_POLL_PERIOD: Duration = Duration::from_millis(50);

/// How long a stopping node waits for its spinner to end.
const SPINNER_STOP_TIMEOUT: Duration = Duration::from_secs(2);

/// Why the node could not start (once running, bad input never stops it).
#[derive(Debug, Error)]
pub enum NodeError {
    #[error(transparent)]
    Args(#[from] RosArgsError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Pipeline(#[from] PipelineConfigError),
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the worker thread panicked ({0}): no output would be published any more")]
    WorkerPanicked(String),
    #[error("cannot {what}: {source}")]
    Io {
        what: &'static str,
        source: std::io::Error,
    },
}

/// Runs the node until SIGINT or SIGTERM with the weights `node.weights` names, on the BEV
/// input they were trained on; without the file the front end runs alone (debug topics and
/// `/diagnostics`, no `~/output/*`). Use [`run_node_with`] to plug in another model.
pub fn run_node(args: NodeArgs) -> Result<(), NodeError> {
    let shutdown = ShutdownSignal::install().map_err(|source| NodeError::Io {
        what: "install the signal handlers",
        source,
    })?;
    let mut settings = NodeSettings::load(&args)?;
    let weights = settings.existing_weights().map(Path::to_owned);
    let predictor: Option<Box<dyn ActorPredictor>> = match weights {
        Some(path) => {
            let model = TrainedModel::load(&path, &default_device())?;
            match &settings.perception {
                Some(configured) => model.check_perception(configured)?,
                None => settings.perception = Some(model.config().perception.clone()),
            }
            info!(weights = %path.display(), "model loaded");
            Some(Box::new(model))
        }
        None => {
            warn!(
                "no weights at {}: front end only, no ~/output/*",
                settings.node.weights.display()
            );
            None
        }
    };
    run_node_with(&args, settings, predictor, || shutdown.is_requested()).map(|_| ())
}

/// The map the pipeline starts with: the `map.lanelet2_path` file, rasterized, or map
/// messages. A file that cannot be read is logged and the node serves without it (from map
/// messages, else LiDAR only): a broken map must not keep the detector down.
fn map_source(params: &MapParams) -> MapSource {
    let Ok(Some((path, options))) = params.lanelet2() else {
        return MapSource::Messages;
    };
    match MapRaster::from_lanelet2_file(&path, &options) {
        Ok((map, summary)) => {
            info!(
                path = %path.display(),
                lanelets = summary.lanelets,
                areas = summary.areas,
                painted_lines = summary.painted_lines,
                skipped = summary.skipped,
                elevation = summary.elevation_m.is_some(),
                "Lanelet2 map rasterized; map messages are ignored"
            );
            if summary.skipped > 0 {
                warn!(first = ?summary.skipped_reasons, "Lanelet2 map: {} elements skipped", summary.skipped);
            }
            MapSource::Fixed(Arc::new(map))
        }
        Err(error) => {
            tracing::error!(
                path = %path.display(),
                "Lanelet2 map not used: {error}; the map comes from {} instead",
                topics::MAP
            );
            MapSource::Messages
        }
    }
}

/// Runs the node with `predictor` (if any) until `stop` returns true; returns the final
/// counters.
pub fn run_node_with(
    args: &NodeArgs,
    settings: NodeSettings,
    predictor: Option<Box<dyn ActorPredictor>>,
    stop: impl Fn() -> bool,
) -> Result<NodeCounters, NodeError> {
    let pipeline = Pipeline::new(
        PipelineConfig {
            perception: settings.perception.clone().unwrap_or_default(),
            cameras: settings.node.cameras.clone(),
            camera_tolerance_s: settings.node.camera_tolerance_s,
            map: map_source(&settings.map),
            box_fit: settings.detections.box_fit.clone(),
            tracker: settings.detections.tracker.clone(),
        },
        predictor,
    )?;
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
        .map_err(|source| NodeError::Io {
            what: "start the async runtime",
            source,
        })?;
    // Bounds what DDS reassembles from fragments before the node sees a sample (the patched
    // RustDDS: vendor/PATCHES.md). Process-wide: the node owns its process.
    ros2_client::dds::rustdds::set_max_fragmented_sample_bytes(settings.node.max_sample_mib << 20);
    let context = context_from_env(args.enclave.as_deref())?;
    let node_name = NodeName::new(&args.namespace, &args.node_name)
        .map_err(|e| DdsError::create(format!("node `{}`", args.fully_qualified_name()), e))?;
    let mut node = context
        .new_node(node_name, NodeOptions::new().enable_rosout(true))
        .map_err(|e| DdsError::create(format!("node `{}`", args.fully_qualified_name()), e))?;
    let subscriptions = Subscriptions::create(
        &mut node,
        args,
        &settings.node,
        settings.map.occupancy_grids,
    )?;
    let publishers = Publishers::create(&mut node, args, pipeline.has_model())?;
    let spinner = node
        .spinner()
        .map_err(|e| DdsError::create("the node's spinner", e))?;
    info!(
        node = args.fully_qualified_name(),
        domain = context.domain_id(),
        "started: {}",
        subscriptions.describe()
    );

    let inbox = Arc::new(Inbox::new(InboxLimits {
        max_updates: settings.node.input_queue_depth,
        max_bytes: settings.node.input_queue_max_mib << 20,
    }));
    let undecodable = Arc::new(AtomicU64::new(0));
    let (output_tx, mut output_rx) = mpsc::channel(16);
    let pointcloud_topic = args.resolve(topics::POINTCLOUD)?;
    let mut sweep_watch = SweepWatch::new(pointcloud_topic.clone());
    let worker = Worker {
        silent_input: (sweep_watch.silent_flag(), pointcloud_topic),
        pipeline,
        config: settings.node.clone(),
        node_fqn: args.fully_qualified_name(),
        inbox: Arc::clone(&inbox),
        undecodable_samples: Arc::clone(&undecodable),
        outputs: output_tx,
    };
    let worker = std::thread::Builder::new()
        .name("itx-worker".into())
        .spawn(move || worker.run())
        .map_err(|source| NodeError::Io {
            what: "start the worker thread",
            source,
        })?;

    let spinner = runtime.spawn(spinner.spin());
    runtime.block_on(async {
        let mut inputs = subscriptions.stream();
        let mut stop_poll = tokio::time::interval(STOP_POLL_PERIOD);
        let mut undecodable_log =
            RateLimit::new(Duration::from_secs_f64(settings.node.warn_period_s));
        while !stop() {
            tokio::select! {
                Some(input) = inputs.next() => match input {
                    Input::Sweep(msg, info) => {
                        sweep_watch.sweep_arrived();
                        inbox.put_sweep(SweepJob {
                            msg,
                            received_at: Instant::now(),
                            source_time_ns: info.source_timestamp().map(|t| t.to_nanos()),
                            outputs_subscribed: publishers.model_outputs_subscribed(&node),
                        });
                    }
                    Input::State(update) => inbox.push_state(update),
                    Input::Undecodable { topic, error } => {
                        undecodable.fetch_add(1, Ordering::Relaxed);
                        if undecodable_log.allow().is_some() {
                            warn!(topic, "undecodable sample: {error}");
                        }
                    }
                },
                output = output_rx.recv() => match output {
                    Some(output) => publishers.publish(output),
                    // The worker is gone (it panicked): stop, so the process exits with an
                    // error and a supervisor (`respawn` in the launch file) restarts it.
                    None => break,
                },
                _ = stop_poll.tick() => sweep_watch.check(|| {
                    context
                        .discovered_topics()
                        .into_iter()
                        .map(|t| (t.name, t.type_name))
                        .collect()
                }),
            }
        }
        inbox.close();
        // The worker's last outputs (its final report) are published before leaving.
        while let Some(output) = output_rx.recv().await {
            publishers.publish(output);
        }
    });
    // Dropping the node tells its spinner to stop, and the spinner then drops the node's
    // parameter services and rosout writer while the participant still lives. Dropped with
    // the runtime instead, after the participant, each of them logged an error (13 to 15 at
    // every shutdown).
    drop((publishers, subscriptions, node));
    runtime.block_on(async {
        if tokio::time::timeout(SPINNER_STOP_TIMEOUT, spinner)
            .await
            .is_err()
        {
            warn!("the node's spinner did not stop within {SPINNER_STOP_TIMEOUT:?}");
        }
    });
    let counters = worker.join().map_err(|panic| {
        let reason = panic
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".into());
        NodeError::WorkerPanicked(reason)
    })?;
    info!(?counters, "stopped");
    Ok(counters)
}
