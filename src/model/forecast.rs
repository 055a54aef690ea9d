//! What the network says about one frame, in plain types: each detected actor's box, score and
//! class with its predicted future (paper §III-D: T waypoints at 0.5 s). Poses are in the
//! frame's `base_link`; messages are built from these at the edge (`crate::pipeline`) and the
//! metrics read them directly.

use crate::boxes::{BevBox, ClassProbabilities, VehicleClass};

/// One future state of an actor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForecastWaypoint {
    /// Time after the sweep's stamp [s].
    pub time_s: f64,
    /// Box centre [m] and heading about +z [rad], in `base_link` of the frame.
    pub x_m: f32,
    pub y_m: f32,
    pub yaw_rad: f32,
}

/// A detected actor and its predicted trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorForecast {
    /// The box now, in `base_link` of the frame.
    pub bbox: BevBox,
    /// Detection score in (0, 1).
    pub score: f32,
    /// The most probable class when it is at least the head's `min_confidence` likely;
    /// `None` (unknown) below it, or without a classification head.
    pub class: Option<VehicleClass>,
    /// Every class's probability; `None` without a classification head.
    pub class_probabilities: Option<ClassProbabilities>,
    /// The future states, in time order.
    pub waypoints: Vec<ForecastWaypoint>,
}
