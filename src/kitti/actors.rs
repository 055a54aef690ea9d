//! A frame's vehicle labels as `interaction_transformer_msgs/GroundTruthActors`: boxes taken
//! from the rectified camera frame into the LiDAR frame with the frame's calibration, then
//! into `base_link` with the mounting; `num_lidar_points` counted in the frame's own sweep.
//!
//! KITTI labels one snapshot: no track across frames, no velocity, no past or future. So each
//! box gets an id of its own within the bag, zero velocity, `parked: false`, and empty `past`
//! and `future` (evaluation finds no future state and scores detection only).

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::calib::Calibration;
use super::labels::VehicleLabel;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::geometry_msgs::{Point, Pose, Vector3 as RosVector3};
use crate::ros::msgs::interaction_transformer_msgs::{
    ActorClass, GroundTruthActor, GroundTruthActors,
};
use crate::ros::msgs::std_msgs::Header;

/// One frame's boxes in `base_link`, in the header frame `frame_id` (`map`, which is
/// `base_link` for a static ego at the origin); ids count up from `first_track_id`.
pub(crate) fn ground_truth(
    labels: &[VehicleLabel],
    calib: &Calibration,
    base_from_lidar: &Isometry3<f64>,
    points_lidar: &[[f32; 4]],
    stamp_ns: i64,
    frame_id: &str,
    first_track_id: u32,
) -> GroundTruthActors {
    let points_rect: Vec<Point3<f64>> = points_lidar
        .iter()
        .map(|p| calib.rect_from_lidar(&Point3::new(p[0].into(), p[1].into(), p[2].into())))
        .collect();
    let actors = labels
        .iter()
        .zip(first_track_id..)
        .map(|(label, track_id)| {
            let [x, y, z] = label.centre_rect_m;
            let centre_base = base_from_lidar * calib.lidar_from_rect(&Point3::new(x, y, z));
            let yaw_rad = yaw_in_base(label.rotation_y_rad, calib, base_from_lidar);
            GroundTruthActor {
                track_id,
                classification: ActorClass { value: label.class },
                pose: Pose {
                    position: Point {
                        x: centre_base.x,
                        y: centre_base.y,
                        z: centre_base.z,
                    },
                    orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad)
                        .into(),
                },
                length: label.length_m,
                width: label.width_m,
                height: label.height_m,
                velocity: RosVector3::default(),
                num_lidar_points: points_inside(label, &points_rect),
                parked: false,
                past: Vec::new(),
                future: Vec::new(),
            }
        })
        .collect();
    GroundTruthActors {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame_id.into(),
        },
        actors,
    }
}

/// The label's forward direction — `(cos ry, 0, −sin ry)` in the rectified frame, KITTI's
/// `roty(ry)` applied to the box's length axis — as a heading about `base_link` z [rad].
fn yaw_in_base(rotation_y_rad: f64, calib: &Calibration, base_from_lidar: &Isometry3<f64>) -> f64 {
    let (sin, cos) = rotation_y_rad.sin_cos();
    let forward_rect = Vector3::new(cos, 0.0, -sin);
    let forward_base = base_from_lidar.rotation * calib.lidar_from_rect_direction(&forward_rect);
    forward_base.y.atan2(forward_base.x)
}

/// Points of the sweep inside the label's box, tested in the rectified frame where the box is
/// upright (it turns about the camera's y axis only).
fn points_inside(label: &VehicleLabel, points_rect: &[Point3<f64>]) -> u32 {
    let [cx, cy, cz] = label.centre_rect_m;
    let (sin, cos) = label.rotation_y_rad.sin_cos();
    let inside = points_rect
        .iter()
        .filter(|p| {
            let (dx, dy, dz) = (p.x - cx, p.y - cy, p.z - cz);
            let along = dx * cos - dz * sin;
            let across = dx * sin + dz * cos;
            along.abs() <= label.length_m / 2.0
                && across.abs() <= label.width_m / 2.0
                && dy.abs() <= label.height_m / 2.0
        })
        .count();
    u32::try_from(inside).unwrap_or(u32::MAX)
}
