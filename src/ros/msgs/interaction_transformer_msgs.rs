//! `interaction_transformer_msgs`: the node's own outputs and the ground truth in labelled bags.
//! The ROS 2 package is `msg/` at the repository root; a test keeps these types and its `.msg`
//! files identical field for field.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::{Duration, Time};
use super::geometry_msgs::{Pose, Vector3};
use super::ros_message;
use super::std_msgs::Header;
use crate::boxes::VehicleClass;

/// `interaction_transformer_msgs/msg/ActorClass`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct ActorClass {
    pub value: u8,
}
ros_message!(ActorClass, "interaction_transformer_msgs/msg/ActorClass");

impl ActorClass {
    pub const UNKNOWN: u8 = 0;
    pub const CAR: u8 = 1;
    pub const VAN: u8 = 2;
    pub const TRUCK: u8 = 3;
    pub const BUS: u8 = 4;
    pub const PEDESTRIAN: u8 = 5;
    pub const CYCLIST: u8 = 6;

    /// Whether this is one of the detector's classes: a vehicle, of a known type or not.
    /// People and cyclists appear only in ground truth.
    pub fn is_vehicle(&self) -> bool {
        self.value <= Self::BUS
    }

    /// The vehicle class of this message; `None` for `UNKNOWN` and non-vehicles.
    pub fn vehicle_class(&self) -> Option<VehicleClass> {
        VehicleClass::ALL
            .into_iter()
            .find(|&c| Self::of(Some(c)).value == self.value)
    }

    /// The message of a class; `None` (not classified) is `UNKNOWN`.
    pub fn of(class: Option<VehicleClass>) -> Self {
        let value = match class {
            None => Self::UNKNOWN,
            Some(VehicleClass::Car) => Self::CAR,
            Some(VehicleClass::Van) => Self::VAN,
            Some(VehicleClass::Truck) => Self::TRUCK,
            Some(VehicleClass::Bus) => Self::BUS,
        };
        Self { value }
    }
}

/// `interaction_transformer_msgs/msg/Waypoint`: one predicted future state.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Waypoint {
    pub time_from_start: Duration,
    /// Box centre [m] in the header's frame.
    pub x: f64,
    pub y: f64,
    /// Heading about +z [rad].
    pub yaw: f64,
}
ros_message!(Waypoint, "interaction_transformer_msgs/msg/Waypoint");

/// `interaction_transformer_msgs/msg/PredictedActor`: a tracked detection and its predicted
/// future.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedActor {
    /// The actor's track, stable across frames while tracked; 0: in no track.
    pub track_id: u32,
    pub classification: ActorClass,
    /// Confidence in [0, 1].
    pub score: f32,
    pub pose: Pose,
    /// Box size [m].
    pub length: f64,
    pub width: f64,
    pub height: f64,
    pub trajectory: Vec<Waypoint>,
}
ros_message!(
    PredictedActor,
    "interaction_transformer_msgs/msg/PredictedActor"
);

/// `interaction_transformer_msgs/msg/PredictedActors`: all actors of one sweep.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedActors {
    pub header: Header,
    pub actors: Vec<PredictedActor>,
}
ros_message!(
    PredictedActors,
    "interaction_transformer_msgs/msg/PredictedActors"
);

/// `interaction_transformer_msgs/msg/ActorState`: a ground-truth state at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActorState {
    pub stamp: Time,
    /// False where the actor does not exist at `stamp`.
    pub valid: bool,
    /// Box centre [m] and heading [rad].
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
    /// Velocity [m/s].
    pub vx: f64,
    pub vy: f64,
}
ros_message!(ActorState, "interaction_transformer_msgs/msg/ActorState");

/// `interaction_transformer_msgs/msg/GroundTruthActor`: one labelled actor.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GroundTruthActor {
    pub track_id: u32,
    pub classification: ActorClass,
    pub pose: Pose,
    /// Box size [m].
    pub length: f64,
    pub width: f64,
    pub height: f64,
    /// [m/s]
    pub velocity: Vector3,
    pub num_lidar_points: u32,
    pub parked: bool,
    pub past: Vec<ActorState>,
    pub future: Vec<ActorState>,
}
ros_message!(
    GroundTruthActor,
    "interaction_transformer_msgs/msg/GroundTruthActor"
);

/// `interaction_transformer_msgs/msg/GroundTruthActors`: every labelled actor of one frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GroundTruthActors {
    pub header: Header,
    pub actors: Vec<GroundTruthActor>,
}
ros_message!(
    GroundTruthActors,
    "interaction_transformer_msgs/msg/GroundTruthActors"
);
