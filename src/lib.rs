//! interaction-transformer: a ROS 2 perception-and-prediction node implementing "End-to-end
//! Contextual Perception and Prediction with Interaction Transformer" (Li et al., IROS 2020).
//!
//! The data path runs one way, each module knowing only the ones before it:
//!
//! - sensors: bag ([`bag`]) or DDS message ([`ros`]) → decoded sensor data ([`pointcloud`],
//!   [`camera`], [`tf`], [`map`]) → sweep buffer ([`sweeps`]) → BEV tensor ([`bev`]), held
//!   together by [`frontend`];
//! - model: the detector and the Interaction Transformer ([`model`], plain Rust types in and
//!   out), trained weights loaded by [`inference`];
//! - [`tracking`]: the detections of successive frames joined into tracks with stable ids;
//! - [`pipeline`]: front end → model → tracker → output messages for one sweep, the one object that both
//!   drivers run: the ROS 2 node ([`node`], DDS in and out) and the bag replay ([`replay`],
//!   bag in; bag, metrics and pictures out);
//! - offline: the simulator ([`sim`]) and its labelled frames ([`dataset`]) for training
//!   ([`train`]), evaluation ([`evaluation`], [`metrics`]), pictures ([`render`]), the
//!   frozen-detector ablation ([`ablation`]) and the frame benchmark ([`bench`]); the nuScenes
//!   converter ([`nuscenes`]); the bag player ([`player`]) and the latency probe of a running
//!   node ([`latency`]).

pub mod ablation;
pub mod bag;
pub mod bench;
pub mod bev;
pub mod box_fit;
pub mod boxes;
pub mod camera;
pub mod config;
pub mod dataset;
pub mod evaluation;
pub mod files;
pub mod frontend;
pub mod inference;
pub mod kitti;
pub mod latency;
pub mod map;
pub mod metrics;
pub mod model;
pub mod node;
pub mod nuscenes;
pub mod pipeline;
pub mod player;
pub mod pointcloud;
pub mod render;
pub mod replay;
pub mod ros;
pub mod shutdown;
pub mod sim;
pub mod sweeps;
pub mod tf;
pub mod tracking;
pub mod train;
