//! Sensor inputs and file formats: rosbag2 I/O (corrupt bags, interop with `rosbags`), CDR
//! against an independent serializer, the `.msg` definitions, point-cloud decoding, TF, map
//! rasters, the front end and the nuScenes converter.

#[path = "../support/mod.rs"]
mod support;

mod bag_corrupt;
mod bag_interop;
mod cdr_interop;
mod frontend;
mod kitti_convert;
mod map_raster;
mod msg_definitions;
mod nuscenes_convert;
mod pointcloud_interop;
mod tf_buffer;
