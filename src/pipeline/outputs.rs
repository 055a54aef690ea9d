//! Every `~/output/*` message of one frame, built from the network's plain results: the node
//! publishes them and the bag replay records them, byte for byte the same.

use super::markers::actor_markers;
use super::objects::predicted_objects;
use crate::model::ActorForecast;
use crate::ros::msgs::autoware_perception_msgs::PredictedObjects;
use crate::ros::msgs::builtin_interfaces::{Duration, Time};
use crate::ros::msgs::geometry_msgs::{Point, Pose, Quaternion};
use crate::ros::msgs::interaction_transformer_msgs::{
    ActorClass, PredictedActor, PredictedActors, Waypoint,
};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::visualization_msgs::MarkerArray;

/// `interaction_transformer_msgs/PredictedActors`, before remapping.
pub const ACTORS_TOPIC: &str = "~/output/actors";
/// The same actors as Autoware `PredictedObjects`.
pub const OBJECTS_TOPIC: &str = "~/output/objects";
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
    /// `~/output/markers`.
    pub markers: MarkerArray,
}

/// The outputs of one frame's `forecasts`, stamped `stamp_ns` in `base_frame`; actor ids are
/// the forecasts' order.
pub fn model_outputs(stamp_ns: i64, base_frame: &str, forecasts: &[ActorForecast]) -> ModelOutputs {
    let actors = PredictedActors {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: base_frame.to_owned(),
        },
        actors: forecasts
            .iter()
            .enumerate()
            .map(|(id, forecast)| predicted_actor(id as u32, forecast))
            .collect(),
    };
    ModelOutputs {
        objects: predicted_objects(&actors),
        markers: actor_markers(&actors),
        actors,
    }
}

/// A forecast as the message: f64 pose with a yaw quaternion, the box centre at half the
/// nominal height.
fn predicted_actor(id: u32, forecast: &ActorForecast) -> PredictedActor {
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
        id,
        classification: ActorClass::of(forecast.class),
        score: forecast.score,
        pose: Pose {
            position: Point {
                x: f64::from(b.x_m),
                y: f64::from(b.y_m),
                z: 0.5 * NOMINAL_HEIGHT_M,
            },
            orientation: yaw_quaternion(f64::from(b.yaw_rad)),
        },
        length: f64::from(b.length_m),
        width: f64::from(b.width_m),
        height: NOMINAL_HEIGHT_M,
        trajectory,
    }
}

fn yaw_quaternion(yaw_rad: f64) -> Quaternion {
    let (sin, cos) = (0.5 * yaw_rad).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: sin,
        w: cos,
    }
}
