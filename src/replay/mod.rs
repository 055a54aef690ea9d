//! Feeding a recorded bag through the [`Pipeline`], message by message in log-time order,
//! deterministically and as fast as the machine goes ([`replay_bag`]), and the harness that
//! runs it with the node's model and records, scores and draws what comes out ([`harness`]).

pub mod harness;
pub mod sources;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use tracing::warn;

use crate::bag::{BagError, BagMessage, BagReader};
use crate::frontend::{BevFrame, FrontendCounters};
use crate::pipeline::{
    Pipeline, SweepOutputs, CAMERA_COMPRESSED_SUFFIX, CAMERA_IMAGE_SUFFIX, CAMERA_INFO_SUFFIX,
};
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image, PointCloud2};
use crate::ros::msgs::RosMessage;
use crate::shutdown::ShutdownSignal;

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReplaySummary {
    pub messages_read: u64,
    pub frames: u64,
    /// The point-cloud topic that drove the frames.
    pub pointcloud_topic: String,
    pub counters: FrontendCounters,
    /// The replay stopped early: a frame limit was reached or SIGINT/SIGTERM arrived.
    pub stopped_early: bool,
}

/// Errors that end a replay (bad messages only skip a message).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("the bag has no sensor_msgs/msg/PointCloud2 topic")]
    NoPointCloudTopic,
    #[error("topic `{topic}` is {actual}, not a point cloud")]
    NotAPointCloud { topic: String, actual: String },
}

/// What a replay hands on: what every sweep produced, and every message (the ones the
/// pipeline uses too, after it has used them).
pub trait ReplaySink {
    /// What [`Pipeline::on_sweep`] made of the sweep `message` of the driving point-cloud
    /// topic, `elapsed` after handing it its CDR bytes.
    fn sweep(&mut self, message: &BagMessage, outputs: SweepOutputs<'_>, elapsed: Duration);

    /// Any message, after the pipeline has seen it (and after [`ReplaySink::sweep`] for a
    /// sweep); `pipeline` gives the TF state as of this message.
    fn message(&mut self, _pipeline: &Pipeline, _message: &BagMessage) {}
}

/// A sink that only wants the frames.
struct FrameSink<F>(F);

impl<F: FnMut(&BevFrame<'_>)> ReplaySink for FrameSink<F> {
    fn sweep(&mut self, _message: &BagMessage, outputs: SweepOutputs<'_>, _elapsed: Duration) {
        (self.0)(&outputs.frame);
    }
}

/// The cameras `reader` holds, named as [`crate::pipeline::PipelineConfig::cameras`] names a
/// bag's cameras: the prefix of every image topic (raw or compressed) that has a
/// `sensor_msgs/CameraInfo` topic beside it, in topic order.
pub fn bag_cameras(reader: &BagReader) -> Vec<String> {
    let topics = reader.topics();
    let has_topic = |name: &str, type_name: &str| {
        topics
            .iter()
            .any(|t| t.name == name && t.type_name == type_name)
    };
    let mut cameras: Vec<String> = Vec::new();
    for topic in topics {
        let prefix = match topic.type_name.as_str() {
            Image::TYPE_NAME => topic.name.strip_suffix(CAMERA_IMAGE_SUFFIX),
            CompressedImage::TYPE_NAME => topic.name.strip_suffix(CAMERA_COMPRESSED_SUFFIX),
            _ => None,
        };
        if let Some(prefix) = prefix.filter(|p| !p.is_empty()) {
            let info = format!("{prefix}{CAMERA_INFO_SUFFIX}");
            let calibrated = has_topic(&info, CameraInfo::TYPE_NAME);
            if calibrated && !cameras.iter().any(|c| c == prefix) {
                cameras.push(prefix.to_owned());
            }
        }
    }
    cameras
}

/// [`bag_cameras`] of every bag in `bags`, each camera once, in the bags' order.
pub fn cameras_of_bags(bags: &[PathBuf]) -> Result<Vec<String>, BagError> {
    let mut cameras: Vec<String> = Vec::new();
    for bag in bags {
        for camera in bag_cameras(&BagReader::open(bag)?) {
            if !cameras.contains(&camera) {
                cameras.push(camera);
            }
        }
    }
    Ok(cameras)
}

/// The first point-cloud topic of `reader`, or `requested` after checking its type.
pub fn pointcloud_topic(
    reader: &BagReader,
    requested: Option<&str>,
) -> Result<String, ReplayError> {
    match requested {
        Some(name) => {
            let info = reader.topics().iter().find(|t| t.name == name);
            match info {
                Some(t) if t.type_name == PointCloud2::TYPE_NAME => Ok(name.to_owned()),
                Some(t) => Err(ReplayError::NotAPointCloud {
                    topic: name.into(),
                    actual: t.type_name.clone(),
                }),
                None => Err(BagError::UnknownTopic(name.into()).into()),
            }
        }
        None => reader
            .topics()
            .iter()
            .find(|t| t.type_name == PointCloud2::TYPE_NAME)
            .map(|t| t.name.clone())
            .ok_or(ReplayError::NoPointCloudTopic),
    }
}

/// Replays `reader` into `pipeline` (which predicts if it has a model), handing `sink` what
/// every sweep of `pointcloud_topic` (default: the bag's first PointCloud2 topic) produced, up
/// to `max_frames`, and every message.
pub fn replay_bag(
    reader: &BagReader,
    pipeline: &mut Pipeline,
    pointcloud_topic: Option<&str>,
    max_frames: Option<u64>,
    shutdown: Option<&ShutdownSignal>,
    sink: &mut impl ReplaySink,
) -> Result<ReplaySummary, ReplayError> {
    let topic = self::pointcloud_topic(reader, pointcloud_topic)?;
    let mut summary = ReplaySummary {
        pointcloud_topic: topic.clone(),
        ..Default::default()
    };
    for message in reader.messages(None) {
        if shutdown.is_some_and(ShutdownSignal::is_requested)
            || max_frames.is_some_and(|m| summary.frames >= m)
        {
            summary.stopped_early = true;
            break;
        }
        let message = message?;
        summary.messages_read += 1;
        let is_sweep = *message.topic == *topic;
        if !is_sweep && &*message.type_name == PointCloud2::TYPE_NAME {
            // Another LiDAR: not the one this replay drives.
            sink.message(pipeline, &message);
            continue;
        }
        let started = Instant::now();
        match pipeline.on_cdr(&message.topic, &message.type_name, &message.data, true) {
            Ok(Some(outputs)) => {
                summary.frames += 1;
                sink.sweep(&message, outputs, started.elapsed());
            }
            Ok(None) => {}
            Err(e) => warn!(
                topic = &*message.topic,
                log_time_ns = message.log_time_ns,
                "skipped: {e}"
            ),
        }
        sink.message(pipeline, &message);
    }
    summary.counters = pipeline.frontend().counters();
    Ok(summary)
}

/// [`replay_bag`] for a caller that only wants the frames.
pub fn replay_frames(
    reader: &BagReader,
    pipeline: &mut Pipeline,
    pointcloud_topic: Option<&str>,
    max_frames: Option<u64>,
    shutdown: Option<&ShutdownSignal>,
    on_frame: impl FnMut(&BevFrame<'_>),
) -> Result<ReplaySummary, ReplayError> {
    let mut sink = FrameSink(on_frame);
    replay_bag(
        reader,
        pipeline,
        pointcloud_topic,
        max_frames,
        shutdown,
        &mut sink,
    )
}
