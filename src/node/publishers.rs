//! The node's publishers, and publishing what the worker produced. `~/output/*` exist only
//! with a model, so a node without one never advertises (let alone publishes) invented outputs.

use std::time::{SystemTime, UNIX_EPOCH};

use ros2_client::{Node, Publisher, QosProfile};
use tracing::warn;

use super::topics;
use super::worker::{FrameOutput, Output};
use crate::ros::args::NodeArgs;
use crate::ros::dds::{create_topic, DdsError};
use crate::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use crate::ros::msgs::autoware_perception_msgs::{PredictedObjects, TrackedObjects};
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::interaction_transformer_msgs::PredictedActors;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::ros::msgs::RosMessage;

struct ModelPublishers {
    actors: ModelOutput<PredictedActors>,
    objects: ModelOutput<PredictedObjects>,
    tracked_objects: ModelOutput<TrackedObjects>,
    markers: ModelOutput<MarkerArray>,
}

impl ModelPublishers {
    /// Whether any output has a matched subscriber; asked per sweep, so it stops at the first.
    fn any_subscribed(&self, node: &Node) -> bool {
        self.actors.is_subscribed(node)
            || self.objects.is_subscribed(node)
            || self.tracked_objects.is_subscribed(node)
            || self.markers.is_subscribed(node)
    }
}

/// A model output's publisher and the fully qualified topic it publishes on.
struct ModelOutput<T: RosMessage> {
    publisher: Publisher<T>,
    topic: String,
}

impl<T: RosMessage> ModelOutput<T> {
    fn advertise(node: &mut Node, args: &NodeArgs, name: &str) -> Result<Self, DdsError> {
        let topic = resolve(args, name)?;
        let publisher = advertise_on(node, &topic, topics::reliable_qos(1))?;
        Ok(Self { publisher, topic })
    }

    /// Whether a subscription is matched to the publisher. ros2-client logs an error for every
    /// count asked of a publisher that no reader has matched yet, which an output nobody
    /// subscribes to would do on every sweep; a topic without any discovered reader is
    /// answered without asking.
    fn is_subscribed(&self, node: &Node) -> bool {
        node.subscription_count(&self.topic) > 0 && self.publisher.get_subscription_count(node) > 0
    }
}

/// The node's publishers.
pub struct Publishers {
    model: Option<ModelPublishers>,
    processing_time: Publisher<Float64Stamped>,
    pipeline_latency: Publisher<Float64Stamped>,
    diagnostics: Publisher<DiagnosticArray>,
}

fn advertise<T: RosMessage>(
    node: &mut Node,
    args: &NodeArgs,
    name: &str,
    qos: QosProfile,
) -> Result<Publisher<T>, DdsError> {
    advertise_on(node, &resolve(args, name)?, qos)
}

fn resolve(args: &NodeArgs, name: &str) -> Result<String, DdsError> {
    args.resolve(name)
        .map_err(|e| DdsError::create(format!("publisher `{name}`"), e))
}

/// A publisher on the fully qualified topic `fqn`.
fn advertise_on<T: RosMessage>(
    node: &mut Node,
    fqn: &str,
    qos: QosProfile,
) -> Result<Publisher<T>, DdsError> {
    let topic = create_topic(node, fqn, T::TYPE_NAME, &qos)?;
    node.create_publisher::<T>(&topic, Some(qos))
        .map_err(|e| DdsError::create(format!("publisher on `{fqn}`"), e))
}

/// Pipeline latency [ms]: from the sweep publisher's DDS source timestamp (same clock on one
/// host, or synchronized ones) to the moment the outputs are published; from the sweep's
/// reception when the publisher sent no timestamp.
fn pipeline_latency_ms(output: &FrameOutput) -> f64 {
    let now_ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    match output.source_time_ns {
        Some(source_ns) => (now_ns - source_ns) as f64 * 1e-6,
        None => output.received_at.elapsed().as_secs_f64() * 1e3,
    }
}

impl Publishers {
    pub fn create(node: &mut Node, args: &NodeArgs, with_model: bool) -> Result<Self, DdsError> {
        let model = if with_model {
            Some(ModelPublishers {
                actors: ModelOutput::advertise(node, args, topics::ACTORS)?,
                objects: ModelOutput::advertise(node, args, topics::OBJECTS)?,
                tracked_objects: ModelOutput::advertise(node, args, topics::TRACKED_OBJECTS)?,
                markers: ModelOutput::advertise(node, args, topics::MARKERS)?,
            })
        } else {
            None
        };
        Ok(Self {
            model,
            processing_time: advertise(
                node,
                args,
                topics::PROCESSING_TIME,
                topics::reliable_qos(1),
            )?,
            pipeline_latency: advertise(
                node,
                args,
                topics::PIPELINE_LATENCY,
                topics::reliable_qos(1),
            )?,
            diagnostics: advertise(node, args, topics::DIAGNOSTICS, topics::reliable_qos(10))?,
        })
    }

    /// Whether any model output has a matched subscriber (inference is skipped otherwise).
    pub fn model_outputs_subscribed(&self, node: &Node) -> bool {
        self.model.as_ref().is_some_and(|m| m.any_subscribed(node))
    }

    /// Publishes one output; a failed write is logged (the next frame tries again).
    pub fn publish(&self, output: Output) {
        let result = match output {
            Output::Diagnostics(report) => {
                self.diagnostics.publish(report).map_err(|e| e.to_string())
            }
            Output::Frame(frame) => self.publish_frame(frame),
        };
        if let Err(e) = result {
            warn!("publishing failed: {e}");
        }
    }

    fn publish_frame(&self, frame: FrameOutput) -> Result<(), String> {
        let latency_ms = pipeline_latency_ms(&frame);
        if let (Some(model), Some(outputs)) = (&self.model, frame.predictions) {
            model
                .actors
                .publisher
                .publish(outputs.actors)
                .map_err(|e| e.to_string())?;
            model
                .objects
                .publisher
                .publish(outputs.objects)
                .map_err(|e| e.to_string())?;
            model
                .tracked_objects
                .publisher
                .publish(outputs.tracked_objects)
                .map_err(|e| e.to_string())?;
            model
                .markers
                .publisher
                .publish(outputs.markers)
                .map_err(|e| e.to_string())?;
        }
        let stamped = |data| Float64Stamped {
            stamp: frame.stamp,
            data,
        };
        self.processing_time
            .publish(stamped(frame.processing_time_ms))
            .map_err(|e| e.to_string())?;
        self.pipeline_latency
            .publish(stamped(latency_ms))
            .map_err(|e| e.to_string())
    }
}
