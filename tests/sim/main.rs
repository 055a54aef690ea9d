//! The traffic and sensor simulator: determinism, labels, LiDAR geometry and realism.

mod determinism;
mod labels;
mod lanelet2;
mod lidar;
mod realism;
