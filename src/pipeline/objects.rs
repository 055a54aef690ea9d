//! `~/output/objects`: the predicted actors as Autoware's
//! `autoware_perception_msgs/PredictedObjects`, so Autoware's planning stack can take the node's
//! output where it takes `map_based_prediction`'s. Same header (stamp of the sweep, frame
//! `base_link`), one object per actor, in order:
//!
//! - `object_id`: the actor's track id in a fixed version-8 UUID (RFC 9562),
//!   `69747800-0000-8000-8000-` then the id as 12 hex digits (big-endian in the last 4 bytes):
//!   `…-000000000007` is track 7, the same in every frame while the actor is tracked.
//! - `existence_probability`: the detection score.
//! - `classification`: with a classification head, `CAR` (car and van), `TRUCK` and `BUS`, each
//!   with its probability, the most probable first; without one, a single entry of probability
//!   1.0: `TRUCK` and `BUS` actors keep their class, every other is `CAR` (the detector finds
//!   vehicles only).
//! - `shape`: `BOUNDING_BOX` with dimensions (length, width, height) [m].
//! - `initial_pose_with_covariance`: the actor's pose; `initial_twist_with_covariance`: the
//!   velocity to the first waypoint in the object's own frame (x forward) [m/s], and yaw rate
//!   [rad/s]; acceleration zero. No uncertainty is estimated: every covariance is all zeros, as
//!   Autoware's detectors without a variance head publish.
//! - one `predicted_paths` entry of confidence 1.0: the current pose, then every waypoint (z at
//!   the box centre, orientation from its yaw), `time_step` apart (the first waypoint's time,
//!   0.5 s), at most 100 poses (the message's bound).
//!
//! `~/output/tracked_objects` (`autoware_perception_msgs/TrackedObjects`, same header): the
//! confirmed tracks ([`crate::tracking`]), coasting ones included, for stacks that run their own
//! prediction: the same `object_id` and shape, the classification of the track's mean class
//! probabilities, the track's pose, its smoothed
//! velocity and yaw rate (object frame), `orientation_availability = AVAILABLE` (the detector
//! tells front from back), `is_stationary` below 0.5 m/s; covariances all zeros, as above.

use nalgebra::{Rotation2, Vector2};

use crate::boxes::{ClassProbabilities, VehicleClass};

use super::outputs::{box_pose, NOMINAL_HEIGHT_M};
use crate::ros::msgs::autoware_perception_msgs::{
    ObjectClassification, PredictedObject, PredictedObjectKinematics, PredictedObjects,
    PredictedPath, Shape, TrackedObject, TrackedObjectKinematics, TrackedObjects,
};
use crate::ros::msgs::geometry_msgs::{
    AccelWithCovariance, Point, Pose, PoseWithCovariance, Quaternion, Twist, TwistWithCovariance,
    Vector3,
};
use crate::ros::msgs::interaction_transformer_msgs::{ActorClass, PredictedActor, PredictedActors};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::unique_identifier_msgs::Uuid;
use crate::tracking::TrackedActor;

/// Most poses in a `PredictedPath` (`geometry_msgs/Pose[<=100] path`).
pub const MAX_PATH_POSES: usize = 100;

/// Bytes 0–11 of every object id: "itx", version 8 (byte 6), RFC 4122 variant (byte 8).
const UUID_PREFIX: [u8; 12] = [b'i', b't', b'x', 0, 0, 0, 0x80, 0, 0x80, 0, 0, 0];

/// Slower than this a track is `is_stationary` [m/s].
const STATIONARY_BELOW_MPS: f64 = 0.5;

/// The object id of track `track_id` (see the module docs).
pub fn object_uuid(track_id: u32) -> Uuid {
    let mut uuid = [0; 16];
    uuid[..12].copy_from_slice(&UUID_PREFIX);
    uuid[12..].copy_from_slice(&track_id.to_be_bytes());
    Uuid { uuid }
}

/// The confirmed `tracks` as Autoware tracked objects under `header`.
pub fn tracked_objects(header: Header, tracks: &[TrackedActor]) -> TrackedObjects {
    TrackedObjects {
        header,
        objects: tracks
            .iter()
            .filter(|t| t.confirmed)
            .map(tracked_object)
            .collect(),
    }
}

fn tracked_object(track: &TrackedActor) -> TrackedObject {
    let b = track.bbox;
    let [vx_mps, vy_mps] = track.velocity_mps;
    TrackedObject {
        object_id: object_uuid(track.track_id),
        existence_probability: track.score,
        classification: classification(ActorClass::of(track.class), track.class_probabilities),
        kinematics: TrackedObjectKinematics {
            pose_with_covariance: PoseWithCovariance {
                pose: box_pose(&b),
                ..Default::default()
            },
            twist_with_covariance: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 {
                        x: vx_mps,
                        y: vy_mps,
                        z: 0.0,
                    },
                    angular: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: track.yaw_rate_radps,
                    },
                },
                ..Default::default()
            },
            acceleration_with_covariance: AccelWithCovariance::default(),
            orientation_availability: TrackedObjectKinematics::AVAILABLE,
            is_stationary: vx_mps.hypot(vy_mps) < STATIONARY_BELOW_MPS,
        },
        shape: bounding_box(
            f64::from(b.length_m),
            f64::from(b.width_m),
            NOMINAL_HEIGHT_M,
        ),
    }
}

/// Autoware's classes for ours (see the module docs): from the head's `probabilities` when
/// there are some, else `class` alone.
fn classification(
    class: ActorClass,
    probabilities: Option<ClassProbabilities>,
) -> Vec<ObjectClassification> {
    let Some(p) = probabilities else {
        let label = match class.value {
            ActorClass::TRUCK => ObjectClassification::TRUCK,
            ActorClass::BUS => ObjectClassification::BUS,
            _ => ObjectClassification::CAR,
        };
        return vec![ObjectClassification {
            label,
            probability: 1.0,
        }];
    };
    let mut entries = vec![
        ObjectClassification {
            label: ObjectClassification::CAR,
            probability: p.of(VehicleClass::Car) + p.of(VehicleClass::Van),
        },
        ObjectClassification {
            label: ObjectClassification::TRUCK,
            probability: p.of(VehicleClass::Truck),
        },
        ObjectClassification {
            label: ObjectClassification::BUS,
            probability: p.of(VehicleClass::Bus),
        },
    ];
    entries.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    entries
}

fn bounding_box(length_m: f64, width_m: f64, height_m: f64) -> Shape {
    Shape {
        shape_type: Shape::BOUNDING_BOX,
        footprint: Default::default(),
        dimensions: Vector3 {
            x: length_m,
            y: width_m,
            z: height_m,
        },
    }
}

/// The Autoware objects of one frame of actors, with each actor's class probabilities (in
/// order; missing ones are `None`).
pub fn predicted_objects(
    actors: &PredictedActors,
    class_probabilities: &[Option<ClassProbabilities>],
) -> PredictedObjects {
    let probabilities = class_probabilities
        .iter()
        .copied()
        .chain(std::iter::repeat(None));
    PredictedObjects {
        header: actors.header.clone(),
        objects: actors
            .actors
            .iter()
            .zip(probabilities)
            .map(|(actor, p)| predicted_object(actor, p))
            .collect(),
    }
}

fn predicted_object(
    actor: &PredictedActor,
    class_probabilities: Option<ClassProbabilities>,
) -> PredictedObject {
    PredictedObject {
        object_id: object_uuid(actor.track_id),
        existence_probability: actor.score,
        classification: classification(actor.classification, class_probabilities),
        kinematics: PredictedObjectKinematics {
            initial_pose_with_covariance: PoseWithCovariance {
                pose: actor.pose,
                ..Default::default()
            },
            initial_twist_with_covariance: TwistWithCovariance {
                twist: initial_twist(actor),
                ..Default::default()
            },
            initial_acceleration_with_covariance: AccelWithCovariance::default(),
            predicted_paths: predicted_path(actor).into_iter().collect(),
        },
        shape: bounding_box(actor.length, actor.width, actor.height),
    }
}

/// The actor's heading about +z in the header's frame [rad] (0 for a degenerate quaternion).
fn yaw_rad(pose: &Pose) -> f64 {
    pose.orientation
        .to_unit()
        .map_or(0.0, |q| q.euler_angles().2)
}

/// Mean velocity from the current pose to the first waypoint, in the object's frame; zero
/// without a waypoint at a positive time.
fn initial_twist(actor: &PredictedActor) -> Twist {
    let Some(first) = actor.trajectory.first() else {
        return Twist::default();
    };
    let dt_s = first.time_from_start.as_secs_f64();
    if dt_s <= 0.0 {
        return Twist::default();
    }
    let yaw = yaw_rad(&actor.pose);
    let p = &actor.pose.position;
    let displacement_m = Vector2::new(first.x - p.x, first.y - p.y);
    let object_from_header = Rotation2::new(-yaw);
    let velocity_mps = object_from_header * displacement_m / dt_s;
    let turn_rad = Rotation2::new(first.yaw - yaw).angle(); // wrapped to (-π, π]
    Twist {
        linear: Vector3 {
            x: velocity_mps.x,
            y: velocity_mps.y,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: turn_rad / dt_s,
        },
    }
}

/// The current pose followed by the waypoints; `None` without waypoints.
fn predicted_path(actor: &PredictedActor) -> Option<PredictedPath> {
    let time_step = actor.trajectory.first()?.time_from_start;
    let z_m = actor.pose.position.z;
    let waypoints = actor.trajectory.iter().map(|w| Pose {
        position: Point {
            x: w.x,
            y: w.y,
            z: z_m,
        },
        orientation: Quaternion::from_yaw(w.yaw),
    });
    Some(PredictedPath {
        path: std::iter::once(actor.pose)
            .chain(waypoints)
            .take(MAX_PATH_POSES)
            .collect(),
        time_step,
        confidence: 1.0,
    })
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;
    use crate::ros::msgs::builtin_interfaces::{Duration, Time};
    use crate::ros::msgs::interaction_transformer_msgs::Waypoint;
    use crate::ros::msgs::std_msgs::Header;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// An actor at (10, 5) facing +y, moving 1 m along +y and turning 0.1 rad per 0.5 s.
    fn actor(id: u32, class: u8, waypoints: usize) -> PredictedActor {
        PredictedActor {
            track_id: id,
            classification: ActorClass { value: class },
            score: 0.8,
            pose: Pose {
                position: Point {
                    x: 10.0,
                    y: 5.0,
                    z: 0.75,
                },
                orientation: Quaternion::from_yaw(FRAC_PI_2),
            },
            length: 4.5,
            width: 1.9,
            height: 1.5,
            trajectory: (1..=waypoints)
                .map(|k| Waypoint {
                    time_from_start: Duration::from_nanos(k as i64 * 500_000_000),
                    x: 10.0,
                    y: 5.0 + k as f64,
                    yaw: FRAC_PI_2 + 0.1 * k as f64,
                })
                .collect(),
        }
    }

    fn frame(actors: Vec<PredictedActor>) -> PredictedActors {
        PredictedActors {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 300,
                },
                frame_id: "base_link".into(),
            },
            actors,
        }
    }

    #[test]
    fn uuid_is_the_fixed_prefix_then_the_big_endian_id() {
        let hex: String = object_uuid(0x0102_0304)
            .uuid
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(hex, "69747800000080008000000001020304");
        assert_eq!(object_uuid(7).uuid[15], 7);
        assert_eq!(object_uuid(7).uuid[6] >> 4, 8, "version 8");
        assert_eq!(object_uuid(7).uuid[8] >> 6, 0b10, "RFC 4122 variant");
        assert_ne!(object_uuid(1), object_uuid(256));
    }

    #[test]
    fn class_probabilities_become_car_truck_and_bus_most_probable_first() {
        let actors = frame(vec![
            actor(1, ActorClass::VAN, 6),
            actor(2, ActorClass::UNKNOWN, 6),
            actor(3, ActorClass::BUS, 6),
        ]);
        let probabilities = [
            Some(ClassProbabilities([0.25, 0.5, 0.125, 0.125])),
            Some(ClassProbabilities([0.125, 0.125, 0.5, 0.25])),
        ];
        let objects = predicted_objects(&actors, &probabilities);
        let entries = |i: usize| -> Vec<(u8, f32)> {
            objects.objects[i]
                .classification
                .iter()
                .map(|c| (c.label, c.probability))
                .collect()
        };
        assert_eq!(
            entries(0),
            vec![
                (ObjectClassification::CAR, 0.75),
                (ObjectClassification::TRUCK, 0.125),
                (ObjectClassification::BUS, 0.125)
            ]
        );
        assert_eq!(
            entries(1),
            vec![
                (ObjectClassification::TRUCK, 0.5),
                (ObjectClassification::CAR, 0.25),
                (ObjectClassification::BUS, 0.25)
            ]
        );
        // No probabilities (a model without the head): the message's class alone.
        assert_eq!(entries(2), vec![(ObjectClassification::BUS, 1.0)]);
    }

    #[test]
    fn header_order_score_class_and_box_carry_over() {
        let actors = frame(vec![
            actor(3, ActorClass::UNKNOWN, 6),
            actor(4, ActorClass::TRUCK, 6),
            actor(5, ActorClass::VAN, 6),
        ]);
        let objects = predicted_objects(&actors, &[]);
        assert_eq!(objects.header, actors.header);
        let ids: Vec<_> = objects.objects.iter().map(|o| o.object_id).collect();
        assert_eq!(ids, vec![object_uuid(3), object_uuid(4), object_uuid(5)]);
        let labels: Vec<_> = objects
            .objects
            .iter()
            .map(|o| (o.classification[0].label, o.classification[0].probability))
            .collect();
        assert_eq!(
            labels,
            vec![
                (ObjectClassification::CAR, 1.0),
                (ObjectClassification::TRUCK, 1.0),
                (ObjectClassification::CAR, 1.0)
            ]
        );
        let first = &objects.objects[0];
        assert_eq!(first.existence_probability, 0.8);
        assert_eq!(first.shape.shape_type, Shape::BOUNDING_BOX);
        assert_eq!(
            (
                first.shape.dimensions.x,
                first.shape.dimensions.y,
                first.shape.dimensions.z
            ),
            (4.5, 1.9, 1.5)
        );
        let kinematics = &first.kinematics;
        assert_eq!(
            kinematics.initial_pose_with_covariance.pose,
            actors.actors[0].pose
        );
        assert_eq!(
            kinematics.initial_pose_with_covariance.covariance,
            [0.0; 36]
        );
        assert_eq!(
            kinematics.initial_twist_with_covariance.covariance,
            [0.0; 36]
        );
        assert_eq!(
            kinematics.initial_acceleration_with_covariance,
            Default::default()
        );
    }

    #[test]
    fn twist_is_the_velocity_to_the_first_waypoint_in_the_object_frame() {
        // Facing +y and moving 1 m along +y in 0.5 s: 2 m/s straight ahead, 0.1 rad / 0.5 s.
        let objects = predicted_objects(&frame(vec![actor(0, ActorClass::CAR, 6)]), &[]);
        let twist = objects.objects[0]
            .kinematics
            .initial_twist_with_covariance
            .twist;
        assert!(close(twist.linear.x, 2.0), "{twist:?}");
        assert!(close(twist.linear.y, 0.0), "{twist:?}");
        assert!(close(twist.angular.z, 0.2), "{twist:?}");

        // Sideways: moving +x while facing +y is 2 m/s to the object's right (−y).
        let mut sideways = actor(0, ActorClass::CAR, 1);
        sideways.trajectory[0].x = 11.0;
        sideways.trajectory[0].y = 5.0;
        // A heading across ±π still turns the short way: from π/2 to −3π/2 + 0.05 is +0.05.
        sideways.trajectory[0].yaw = FRAC_PI_2 - 2.0 * std::f64::consts::PI + 0.05;
        let twist = initial_twist(&sideways);
        assert!(
            close(twist.linear.x, 0.0) && close(twist.linear.y, -2.0),
            "{twist:?}"
        );
        assert!((twist.angular.z - 0.1).abs() < 1e-9, "{twist:?}");

        assert_eq!(
            initial_twist(&actor(0, ActorClass::CAR, 0)),
            Twist::default()
        );
    }

    #[test]
    fn path_starts_at_the_current_pose_then_the_waypoints_every_half_second() {
        let source = actor(0, ActorClass::CAR, 6);
        let objects = predicted_objects(&frame(vec![source.clone()]), &[]);
        let paths = &objects.objects[0].kinematics.predicted_paths;
        assert_eq!(paths.len(), 1);
        let path = &paths[0];
        assert_eq!(path.confidence, 1.0);
        assert_eq!(path.time_step, Duration::from_nanos(500_000_000));
        assert_eq!(path.path.len(), 7);
        assert_eq!(path.path[0], source.pose);
        let last = path.path[6];
        assert_eq!(
            (last.position.x, last.position.y, last.position.z),
            (10.0, 11.0, 0.75)
        );
        // yaw π/2 + 0.6: q = (0, 0, sin(yaw/2), cos(yaw/2)).
        let half = 0.5 * (FRAC_PI_2 + 0.6);
        let q = last.orientation;
        assert!(close(q.x, 0.0) && close(q.y, 0.0), "{q:?}");
        assert!(close(q.z, half.sin()) && close(q.w, half.cos()), "{q:?}");
    }

    #[test]
    fn no_waypoints_no_path_and_long_trajectories_are_cut_to_the_bound() {
        let none = predicted_objects(&frame(vec![actor(0, ActorClass::CAR, 0)]), &[]);
        assert!(none.objects[0].kinematics.predicted_paths.is_empty());
        let long = predicted_objects(&frame(vec![actor(0, ActorClass::CAR, 150)]), &[]);
        let path = &long.objects[0].kinematics.predicted_paths[0].path;
        assert_eq!(path.len(), MAX_PATH_POSES);
        assert_eq!(path[MAX_PATH_POSES - 1].position.y, 5.0 + 99.0);
        assert!(predicted_objects(&frame(vec![]), &[]).objects.is_empty());
    }
}
