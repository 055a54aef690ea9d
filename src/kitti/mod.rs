//! KITTI object frames (and frames of other datasets written in KITTI's layout) as a bag of the
//! simulator's topics, so that the replay scores the model on real labelled LiDAR.
//!
//! [`convert_kitti`] reads a KITTI `training/` folder — `velodyne/<id>.bin`, `label_2/<id>.txt`,
//! `calib/<id>.txt` — and writes the chosen frames, in order, as one rosbag2 MCAP bag:
//!
//! - `/tf_static`: `base_link → lidar`, a pure translation up by the configured height of the
//!   cloud's origin above the road (`base_link` is the road point under it, so the BEV's
//!   ground is at `base_link` z = 0 as in the simulator). KITTI: 1.73 m, the Velodyne's height
//!   in the dataset's sensor setup; the road returns 3–15 m ahead of the car lie 1.63–1.70 m
//!   below it in the frames checked (the car pitches a little). The Argoverse frames in KITTI
//!   layout hold both VLP-32C sweeps already merged into Argoverse's vehicle frame (origin at
//!   the rear axle, x forward, z up: their `Tr_velo_to_cam` puts the front camera 1.62 m ahead
//!   and 1.37 m up), whose road returns lie 0.31–0.37 m below it: 0.33 m.
//! - `/tf`: `map → base_link`, the identity (a static ego), once per frame at its stamp.
//! - `/lidar/points` (`sensor_msgs/PointCloud2`, frame `lidar`): the frame's sweep, x, y, z and
//!   intensity (the file's reflectance, unscaled) as float32, no ring, no per-point time.
//! - `/ground_truth/actors` (`GroundTruthActors`, frame `map`): the frame's vehicles,
//!   pedestrians and cyclists (see `labels.rs` for the classes), boxes in `base_link` (see
//!   `actors.rs`).
//!
//! **One sweep per frame.** KITTI's object frames are independent snapshots; they are stamped
//! 0.1 s apart only to order them. Each has a single sweep and no history, while the model
//! stacks the last sweeps: converted into one bag, a frame's "history" would be the earlier,
//! unrelated frames at the same pose. To score frames alone, convert each into a bag of its own
//! (`--frames ID`) and replay them together: every bag starts a fresh front end.
//!
//! **Field of view.** KITTI labels only objects seen by the front camera (image 2): about
//! ±40° about the forward axis (image width 1242 px, `P2` focal length 721.5 px, principal
//! point 609.6 px); the box centres of the frames converted here lie within −51° … +41° (boxes
//! cut by the image edge count). The Argoverse frames in KITTI layout label a front sector too:
//! centres within −58° … +50°. Vehicles outside are unlabelled, so detections there count as
//! false positives until evaluation crops to the labelled view.

mod actors;
mod calib;
mod convert;
mod error;
mod labels;
mod points;

pub use calib::Calibration;
pub use convert::{convert_kitti, ConvertConfig, ConvertSummary, KITTI_LIDAR_HEIGHT_M};
pub use error::KittiError;
pub use labels::{parse_labels, read_labels, FrameLabels, LabelOrigin, VehicleLabel};

/// The fixed frame (a static ego: it coincides with `base_link`).
const MAP_FRAME: &str = "map";
const BASE_FRAME: &str = "base_link";
const LIDAR_FRAME: &str = "lidar";
