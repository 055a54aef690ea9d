//! Ground-truth labels of one training sample (paper §III-E), in `base_link` of the sample's
//! frame.

use crate::boxes::{BevBox, VehicleClass};

/// Future steps per label (paper: T = 6 waypoints, 3 s at 0.5 s).
pub const FUTURE_STEPS: usize = 6;
/// Time between future waypoints [s].
pub const FUTURE_STEP_S: f32 = 0.5;

/// One labelled actor: its box now, and where it will be.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorLabel {
    /// The box at the sample's time [m, rad].
    pub bbox: BevBox,
    /// `None` where the ground truth names no vehicle class.
    pub class: Option<VehicleClass>,
    /// (x_m, y_m, yaw_rad) at t = 0.5 s, 1.0 s, … ([`FUTURE_STEPS`] of them), in the same
    /// `base_link` as `bbox`.
    pub future: Vec<[f32; 3]>,
    /// Whether each future waypoint was observed (the actor may leave the labelled area).
    pub future_valid: Vec<bool>,
}
