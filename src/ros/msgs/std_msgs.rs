//! `std_msgs`: headers, multi-arrays and colours.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::ros_message;

/// `std_msgs/msg/Header`: the time and coordinate frame of the data.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    /// A header stamped `stamp_ns` [ns since the epoch] in `frame_id`.
    pub fn at(stamp_ns: i64, frame_id: &str) -> Self {
        Self {
            stamp: super::builtin_interfaces::Time::from_nanos(stamp_ns),
            frame_id: frame_id.into(),
        }
    }
}
ros_message!(Header, "std_msgs/msg/Header");

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}
ros_message!(MultiArrayDimension, "std_msgs/msg/MultiArrayDimension");

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}
ros_message!(MultiArrayLayout, "std_msgs/msg/MultiArrayLayout");

/// `std_msgs/msg/Float32MultiArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float32MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f32>,
}
ros_message!(Float32MultiArray, "std_msgs/msg/Float32MultiArray");

/// `std_msgs/msg/ColorRGBA`: components in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}
ros_message!(ColorRGBA, "std_msgs/msg/ColorRGBA");
