//! ROS 2 interface: message types and their CDR encoding, the `--ros-args` command line with
//! ROS name resolution, joining DDS the ROS 2 way and securing it the SROS2 way (shared by
//! the node and the bag player).

pub mod args;
pub mod cdr;
pub mod dds;
pub mod msgs;
pub mod security;
