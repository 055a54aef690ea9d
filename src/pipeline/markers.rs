//! RViz / Foxglove markers of the predicted actors: a box per actor and a line strip through
//! its predicted trajectory, replacing the previous frame's markers (`DELETEALL` first).

use crate::ros::msgs::geometry_msgs::{Point, Pose, Vector3};
use crate::ros::msgs::interaction_transformer_msgs::{ActorClass, PredictedActors};
use crate::ros::msgs::std_msgs::ColorRGBA;
use crate::ros::msgs::visualization_msgs::{Marker, MarkerArray};

/// Width of the trajectory lines [m].
const TRAJECTORY_LINE_WIDTH_M: f64 = 0.2;

fn class_color(class: ActorClass) -> ColorRGBA {
    let (r, g, b) = match class.value {
        ActorClass::CAR => (0.2, 0.6, 1.0),
        ActorClass::VAN => (0.2, 0.9, 0.6),
        ActorClass::TRUCK => (1.0, 0.6, 0.1),
        ActorClass::BUS => (0.9, 0.3, 0.9),
        _ => (0.7, 0.7, 0.7),
    };
    ColorRGBA { r, g, b, a: 0.6 }
}

/// Boxes (namespace `actors`) and trajectories (`trajectories`), both with the actor's track id.
pub fn actor_markers(actors: &PredictedActors) -> MarkerArray {
    let clear = Marker {
        header: actors.header.clone(),
        action: Marker::DELETEALL,
        ..Default::default()
    };
    let mut markers = vec![clear];
    for actor in &actors.actors {
        let color = class_color(actor.classification);
        let id = actor.track_id as i32;
        markers.push(Marker {
            header: actors.header.clone(),
            ns: "actors".into(),
            id,
            marker_type: Marker::CUBE,
            action: Marker::ADD,
            pose: actor.pose,
            scale: Vector3 {
                x: actor.length,
                y: actor.width,
                z: actor.height,
            },
            color,
            ..Default::default()
        });
        if actor.trajectory.is_empty() {
            continue;
        }
        let z_m = actor.pose.position.z;
        let start = Point {
            x: actor.pose.position.x,
            y: actor.pose.position.y,
            z: z_m,
        };
        let points = std::iter::once(start)
            .chain(actor.trajectory.iter().map(|w| Point {
                x: w.x,
                y: w.y,
                z: z_m,
            }))
            .collect();
        markers.push(Marker {
            header: actors.header.clone(),
            ns: "trajectories".into(),
            id,
            marker_type: Marker::LINE_STRIP,
            action: Marker::ADD,
            pose: Pose::default(),
            scale: Vector3 {
                x: TRAJECTORY_LINE_WIDTH_M,
                ..Default::default()
            },
            color: ColorRGBA { a: 1.0, ..color },
            points,
            ..Default::default()
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::geometry_msgs::Quaternion;
    use crate::ros::msgs::interaction_transformer_msgs::{PredictedActor, Waypoint};
    use crate::ros::msgs::std_msgs::Header;

    #[test]
    fn one_box_and_one_line_per_actor_after_a_clear() {
        let mut pose = Pose {
            orientation: Quaternion::from_yaw(0.3),
            ..Default::default()
        };
        pose.position.x = 4.0;
        pose.position.z = 0.8;
        let actors = PredictedActors {
            header: Header {
                frame_id: "base_link".into(),
                ..Default::default()
            },
            actors: vec![
                PredictedActor {
                    track_id: 3,
                    classification: ActorClass {
                        value: ActorClass::CAR,
                    },
                    pose,
                    length: 4.5,
                    width: 1.8,
                    height: 1.5,
                    trajectory: vec![
                        Waypoint {
                            x: 5.0,
                            y: 0.5,
                            ..Default::default()
                        },
                        Waypoint {
                            x: 6.0,
                            y: 1.0,
                            ..Default::default()
                        },
                    ],
                    ..Default::default()
                },
                PredictedActor {
                    track_id: 4,
                    ..Default::default()
                },
            ],
        };
        let array = actor_markers(&actors);
        let kinds: Vec<_> = array
            .markers
            .iter()
            .map(|m| (m.marker_type, m.action, m.id))
            .collect();
        assert_eq!(
            kinds,
            vec![
                (Marker::ARROW, Marker::DELETEALL, 0),
                (Marker::CUBE, Marker::ADD, 3),
                (Marker::LINE_STRIP, Marker::ADD, 3),
                (Marker::CUBE, Marker::ADD, 4),
            ]
        );
        let cube = &array.markers[1];
        assert_eq!((cube.scale.x, cube.scale.y, cube.scale.z), (4.5, 1.8, 1.5));
        assert_eq!(cube.pose, pose);
        let line: Vec<_> = array.markers[2]
            .points
            .iter()
            .map(|p| (p.x, p.y, p.z))
            .collect();
        assert_eq!(
            line,
            vec![(4.0, 0.0, 0.8), (5.0, 0.5, 0.8), (6.0, 1.0, 0.8)]
        );
        assert!(array
            .markers
            .iter()
            .all(|m| m.header.frame_id == "base_link"));
    }
}
