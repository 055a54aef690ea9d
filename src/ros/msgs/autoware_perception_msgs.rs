//! `autoware_perception_msgs` (Autoware's `autoware_msgs` repository, 1.x): the predicted
//! and tracked objects Autoware's planning and prediction consume. Only the types
//! `PredictedObjects` and `TrackedObjects` need.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Duration;
use super::geometry_msgs::{
    AccelWithCovariance, Polygon, Pose, PoseWithCovariance, TwistWithCovariance, Vector3,
};
use super::ros_message;
use super::std_msgs::Header;
use super::unique_identifier_msgs::Uuid;

/// `autoware_perception_msgs/msg/ObjectClassification`: one class hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectClassification {
    /// One of the class constants (`ObjectClassification::CAR`, …).
    pub label: u8,
    /// In [0, 1].
    pub probability: f32,
}
ros_message!(
    ObjectClassification,
    "autoware_perception_msgs/msg/ObjectClassification"
);

impl ObjectClassification {
    pub const UNKNOWN: u8 = 0;
    pub const CAR: u8 = 1;
    pub const TRUCK: u8 = 2;
    pub const BUS: u8 = 3;
    pub const TRAILER: u8 = 4;
    pub const MOTORCYCLE: u8 = 5;
    pub const BICYCLE: u8 = 6;
    pub const PEDESTRIAN: u8 = 7;
}

/// `autoware_perception_msgs/msg/Shape`: the object's extent about its pose.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Shape {
    /// `Shape::BOUNDING_BOX`, `CYLINDER` or `POLYGON`.
    #[serde(rename = "type")]
    pub shape_type: u8,
    /// Used by `POLYGON` only [m], in the object's frame.
    pub footprint: Polygon,
    /// `BOUNDING_BOX`: (length, width, height) [m]; `CYLINDER`: (diameter, diameter, height).
    pub dimensions: Vector3,
}
ros_message!(Shape, "autoware_perception_msgs/msg/Shape");

impl Shape {
    pub const BOUNDING_BOX: u8 = 0;
    pub const CYLINDER: u8 = 1;
    pub const POLYGON: u8 = 2;
}

/// `autoware_perception_msgs/msg/PredictedPath`: poses `time_step` apart, the first at the
/// message's stamp.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedPath {
    /// At most 100 poses (`Pose[<=100]`).
    pub path: Vec<Pose>,
    pub time_step: Duration,
    /// In [0, 1].
    pub confidence: f32,
}
ros_message!(PredictedPath, "autoware_perception_msgs/msg/PredictedPath");

/// `autoware_perception_msgs/msg/PredictedObjectKinematics`: the current state and the
/// predicted futures.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedObjectKinematics {
    /// In the header's frame.
    pub initial_pose_with_covariance: PoseWithCovariance,
    /// In the object's own frame (x forward) [m/s, rad/s].
    pub initial_twist_with_covariance: TwistWithCovariance,
    /// In the object's own frame [m/s², rad/s²].
    pub initial_acceleration_with_covariance: AccelWithCovariance,
    /// At most 10 (`PredictedPath[<=10]`).
    pub predicted_paths: Vec<PredictedPath>,
}
ros_message!(
    PredictedObjectKinematics,
    "autoware_perception_msgs/msg/PredictedObjectKinematics"
);

/// `autoware_perception_msgs/msg/PredictedObject`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedObject {
    pub object_id: Uuid,
    /// In [0, 1].
    pub existence_probability: f32,
    pub classification: Vec<ObjectClassification>,
    pub kinematics: PredictedObjectKinematics,
    pub shape: Shape,
}
ros_message!(
    PredictedObject,
    "autoware_perception_msgs/msg/PredictedObject"
);

/// `autoware_perception_msgs/msg/PredictedObjects`: every object of one frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedObjects {
    pub header: Header,
    pub objects: Vec<PredictedObject>,
}
ros_message!(
    PredictedObjects,
    "autoware_perception_msgs/msg/PredictedObjects"
);

/// `autoware_perception_msgs/msg/TrackedObjectKinematics`: a track's current state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObjectKinematics {
    /// In the header's frame.
    pub pose_with_covariance: PoseWithCovariance,
    /// In the object's own frame (x forward) [m/s, rad/s].
    pub twist_with_covariance: TwistWithCovariance,
    /// In the object's own frame [m/s², rad/s²].
    pub acceleration_with_covariance: AccelWithCovariance,
    /// [`Self::UNAVAILABLE`], [`Self::SIGN_UNKNOWN`] or [`Self::AVAILABLE`].
    pub orientation_availability: u8,
    pub is_stationary: bool,
}
ros_message!(
    TrackedObjectKinematics,
    "autoware_perception_msgs/msg/TrackedObjectKinematics"
);

impl TrackedObjectKinematics {
    pub const UNAVAILABLE: u8 = 0;
    pub const SIGN_UNKNOWN: u8 = 1;
    pub const AVAILABLE: u8 = 2;
}

/// `autoware_perception_msgs/msg/TrackedObject`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObject {
    pub object_id: Uuid,
    /// In [0, 1].
    pub existence_probability: f32,
    pub classification: Vec<ObjectClassification>,
    pub kinematics: TrackedObjectKinematics,
    pub shape: Shape,
}
ros_message!(TrackedObject, "autoware_perception_msgs/msg/TrackedObject");

/// `autoware_perception_msgs/msg/TrackedObjects`: every track of one frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObjects {
    pub header: Header,
    pub objects: Vec<TrackedObject>,
}
ros_message!(
    TrackedObjects,
    "autoware_perception_msgs/msg/TrackedObjects"
);
