//! nuScenes as a bag of the simulator's topics, so that the node, the replay and training
//! treat both sources alike.
//!
//! [`NuScenes::load`] reads the JSON tables of a release (`<dataroot>/<version>/*.json`);
//! [`convert_scene`] writes one scene as a rosbag2 MCAP bag:
//!
//! - `/lidar/points` (`sensor_msgs/PointCloud2`, frame `lidar`): every LIDAR_TOP sweep of the
//!   scene (20 Hz, keyframes and the sweeps between them), in time order.
//! - `/tf` (`tf2_msgs/TFMessage`): `map → base_link` from `ego_pose`, at each sweep and image.
//! - `/tf_static`: `base_link → lidar` and `base_link → camera_front` from `calibrated_sensor`.
//! - `/camera_front/image/compressed` (`sensor_msgs/CompressedImage`, frame `camera_front`):
//!   the CAM_FRONT JPEGs, bytes as they are.
//! - `/camera_front/camera_info` (`sensor_msgs/CameraInfo`): `camera_intrinsic`, no
//!   distortion (nuScenes images come undistorted).
//! - `/ground_truth/actors` (`interaction_transformer_msgs/GroundTruthActors`, frame `map`):
//!   at every sweep. No map topic: nuScenes' maps are not part of the converted data.
//!
//! Frames: nuScenes' global frame is `map`; its ego body frame (x forward, y left, z up) is
//! `base_link`. `calibrated_sensor` gives each sensor's own frame in the ego frame, and the
//! data are in those frames: LIDAR_TOP points are in the LiDAR's frame as mounted (x right,
//! y forward), images in the camera's optical frame (z forward, x right, y down), which is
//! what `camera_front` means here. So the static transforms are `calibrated_sensor` as is, and
//! the points are copied without rotation.
//!
//! Labels: vehicle categories only, as [`ActorClass`]: car and police → CAR, ambulance → VAN,
//! truck, trailer and construction → TRUCK, bus → BUS; everything else is dropped.
//! nuScenes labels keyframes at 2 Hz; the box at a sweep between them, and every past and
//! future state, is interpolated along the instance's annotations (see [`LabelConfig`]).
//! `size` is `[width, length, height]`; `num_lidar_points` and `parked` come from the nearest
//! annotation (0 points: kept, for evaluation to ignore).
//!
//! [`ActorClass`]: crate::ros::msgs::interaction_transformer_msgs::ActorClass

mod blobs;
mod convert;
mod database;
mod error;
mod labels;
mod pose;
mod schema;
mod track;

pub(crate) use blobs::point_cloud;
pub use convert::{convert_scene, ConvertConfig, ConvertSummary};
pub use database::NuScenes;
pub use error::NuScenesError;
pub use labels::LabelConfig;

/// The log's global frame.
const MAP_FRAME: &str = "map";
