//! Ground truth per labelled frame as `interaction_transformer_msgs/GroundTruthActors` in
//! `map`: every vehicle (not the ego) within range, with its box, velocity, LiDAR return count,
//! past states and true future (the traffic is simulated past the last frame, so futures are
//! always complete).

use super::history::History;
use super::interact::LaneOccupant;
use super::traffic::{ActorFrame, VehicleSpec};
use super::world::World;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::ros::msgs::interaction_transformer_msgs::{
    ActorClass, ActorState, GroundTruthActor, GroundTruthActors,
};
use crate::ros::msgs::std_msgs::Header;

/// Which actors are labelled and how much of their motion.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelConfig {
    /// Actors farther than this from the ego are not labelled [m].
    pub range_m: f64,
    /// Spacing of past and future states [s] (the paper: 0.5 s).
    pub step_s: f64,
    pub past_steps: usize,
    /// The paper: 6 × 0.5 s = 3 s.
    pub future_steps: usize,
}

impl Default for LabelConfig {
    fn default() -> Self {
        Self {
            range_m: 75.0,
            step_s: 0.5,
            past_steps: 4,
            future_steps: 6,
        }
    }
}

impl LabelConfig {
    /// Time the traffic must run beyond a labelled frame [s].
    pub fn lookahead_s(&self) -> f64 {
        self.step_s * self.future_steps as f64
    }

    pub fn lookbehind_s(&self) -> f64 {
        self.step_s * self.past_steps as f64
    }
}

/// Everything [`LabelConfig::labels`] needs about time and the actors.
pub struct LabelInput<'a> {
    pub world: &'a World,
    pub history: &'a History,
    pub specs: &'a [VehicleSpec],
    pub ego: usize,
    pub tick: u64,
    pub ticks_per_s: f64,
    /// Stamp of `tick` [ns] (stamps of other ticks follow from `ticks_per_s`).
    pub stamp_ns: i64,
    /// LiDAR returns per actor index in the sweep at this stamp.
    pub lidar_points: &'a [u32],
}

impl LabelConfig {
    /// The labels at `input.tick`; `None` if the history does not cover the past and future.
    pub fn labels(&self, input: &LabelInput) -> Option<GroundTruthActors> {
        let now = input.history.at(input.tick)?;
        let ego = now[input.ego];
        let step_ticks = (self.step_s * input.ticks_per_s).round() as i64;
        let state_at = |i: usize, k: i64| -> Option<ActorState> {
            let tick = u64::try_from(input.tick as i64 + k * step_ticks).ok()?;
            let f = input.history.at(tick)?.get(i)?;
            let stamp =
                Time::from_nanos(input.stamp_ns + (k as f64 * self.step_s * 1e9).round() as i64);
            Some(self.state(input, f, input.specs[i].size_m.z, stamp))
        };
        let mut actors = Vec::new();
        for (i, f) in now.iter().enumerate() {
            if i == input.ego || (f.x_m - ego.x_m).hypot(f.y_m - ego.y_m) > self.range_m {
                continue;
            }
            let spec = &input.specs[i];
            let past = (1..=self.past_steps as i64)
                .rev()
                .map(|k| state_at(i, -k))
                .collect::<Option<Vec<_>>>()?;
            let future = (1..=self.future_steps as i64)
                .map(|k| state_at(i, k))
                .collect::<Option<Vec<_>>>()?;
            let z = input.world.ground_z_m(f.x_m, f.y_m) + spec.size_m.z / 2.0;
            actors.push(GroundTruthActor {
                track_id: i as u32,
                classification: ActorClass::of(Some(spec.class)),
                pose: Pose {
                    position: Point {
                        x: f.x_m,
                        y: f.y_m,
                        z,
                    },
                    orientation: Quaternion::from_yaw(f.yaw_rad),
                },
                length: spec.size_m.x,
                width: spec.size_m.y,
                height: spec.size_m.z,
                velocity: Vector3 {
                    x: f.vx_mps,
                    y: f.vy_mps,
                    z: 0.0,
                },
                num_lidar_points: input.lidar_points.get(i).copied().unwrap_or(0),
                parked: f.parked,
                past,
                future,
            });
        }
        Some(GroundTruthActors {
            header: Header {
                stamp: Time::from_nanos(input.stamp_ns),
                frame_id: "map".into(),
            },
            actors,
        })
    }

    fn state(&self, input: &LabelInput, f: &ActorFrame, height_m: f64, stamp: Time) -> ActorState {
        ActorState {
            stamp,
            valid: true,
            x: f.x_m,
            y: f.y_m,
            z: input.world.ground_z_m(f.x_m, f.y_m) + height_m / 2.0,
            yaw: f.yaw_rad,
            vx: f.vx_mps,
            vy: f.vy_mps,
        }
    }
}

/// The lane places of all actors at one tick (for the interact selector).
pub fn lane_occupants(frames: &[ActorFrame], specs: &[VehicleSpec]) -> Vec<LaneOccupant> {
    frames
        .iter()
        .zip(specs)
        .enumerate()
        .map(|(i, (f, spec))| LaneOccupant {
            track_id: i as u32,
            lane: f.lane,
            s_m: f.s_m,
            length_m: spec.size_m.x,
            speed_mps: f.vx_mps.hypot(f.vy_mps),
            parked: f.parked,
        })
        .collect()
}
