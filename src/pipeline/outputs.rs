//! Every `~/output/*` message of one frame, built from the network's plain results: the node
//! publishes them and the bag replay records them, byte for byte the same.

use super::markers::actor_markers;
use super::objects::{predicted_objects, tracked_objects};
use crate::boxes::BevBox;
use crate::model::ActorForecast;
use crate::ros::msgs::autoware_perception_msgs::{PredictedObjects, TrackedObjects};
use crate::ros::msgs::builtin_interfaces::{Duration, Time};
use crate::ros::msgs::geometry_msgs::{Point, Pose, Quaternion};
use crate::ros::msgs::interaction_transformer_msgs::{
    ActorClass, PredictedActor, PredictedActors, Waypoint,
};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::visualization_msgs::MarkerArray;
use crate::tracking::TrackUpdate;

/// `interaction_transformer_msgs/PredictedActors`, before remapping.
pub const ACTORS_TOPIC: &str = "~/output/actors";
/// The same actors as Autoware `PredictedObjects`.
pub const OBJECTS_TOPIC: &str = "~/output/objects";
/// The confirmed tracks as Autoware `TrackedObjects`, for stacks that run their own prediction.
pub const TRACKED_OBJECTS_TOPIC: &str = "~/output/tracked_objects";
/// RViz markers of the actors.
pub const MARKERS_TOPIC: &str = "~/output/markers";

/// Height reported for every actor [m]: the BEV detector estimates none.
pub const NOMINAL_HEIGHT_M: f64 = 1.7;

/// Every `~/output/*` message of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelOutputs {
    /// `~/output/actors`.
    pub actors: PredictedActors,
    /// `~/output/objects`: the same actors for Autoware (see [`predicted_objects`]).
    pub objects: PredictedObjects,
    /// `~/output/tracked_objects`: the confirmed tracks (see [`tracked_objects`]).
    pub tracked_objects: TrackedObjects,
    /// `~/output/markers`.
    pub markers: MarkerArray,
}

/// The outputs of one frame's `forecasts` and the `tracks` they were joined into, stamped
/// `stamp_ns` in `base_frame`.
pub fn model_outputs(
    stamp_ns: i64,
    base_frame: &str,
    forecasts: &[ActorForecast],
    tracks: &TrackUpdate,
) -> ModelOutputs {
    let header = Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: base_frame.to_owned(),
    };
    let track_ids = tracks.detection_tracks.iter().map(|id| id.unwrap_or(0));
    let actors = PredictedActors {
        header: header.clone(),
        actors: forecasts
            .iter()
            .zip(track_ids.chain(std::iter::repeat(0)))
            .map(|(forecast, track_id)| predicted_actor(track_id, forecast))
            .collect(),
    };
    ModelOutputs {
        objects: predicted_objects(
            &actors,
            &forecasts
                .iter()
                .map(|f| f.class_probabilities)
                .collect::<Vec<_>>(),
        ),
        tracked_objects: tracked_objects(header, &tracks.tracks),
        markers: actor_markers(&actors),
        actors,
    }
}

/// A forecast as the message: f64 pose with a yaw quaternion, the box centre at half the
/// nominal height.
fn predicted_actor(track_id: u32, forecast: &ActorForecast) -> PredictedActor {
    let b = forecast.bbox;
    let trajectory = forecast
        .waypoints
        .iter()
        .map(|w| {
            let t_ns = (w.time_s * 1e9).round() as u64;
            Waypoint {
                time_from_start: Duration {
                    sec: (t_ns / 1_000_000_000) as i32,
                    nanosec: (t_ns % 1_000_000_000) as u32,
                },
                x: f64::from(w.x_m),
                y: f64::from(w.y_m),
                yaw: f64::from(w.yaw_rad),
            }
        })
        .collect();
    PredictedActor {
        track_id,
        classification: ActorClass::of(forecast.class),
        score: forecast.score,
        pose: box_pose(&b),
        length: f64::from(b.length_m),
        width: f64::from(b.width_m),
        height: NOMINAL_HEIGHT_M,
        trajectory,
    }
}

/// The pose of box `b` as the outputs give it: its centre at half the nominal height, a yaw
/// quaternion.
pub(super) fn box_pose(b: &BevBox) -> Pose {
    Pose {
        position: Point {
            x: f64::from(b.x_m),
            y: f64::from(b.y_m),
            z: 0.5 * NOMINAL_HEIGHT_M,
        },
        orientation: Quaternion::from_yaw(f64::from(b.yaw_rad)),
    }
}
