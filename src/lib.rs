//! interaction-transformer: a ROS 2 perception-and-prediction node implementing "End-to-end
//! Contextual Perception and Prediction with Interaction Transformer" (Li et al., IROS 2020).
//!
//! The data path runs one way, each module knowing only the one before it:
//! bag ([`bag`]) or DDS message ([`ros`]) → decoded sensor data ([`pointcloud`], [`camera`],
//! [`tf`], [`map`]) → sweep buffer ([`sweeps`]) → BEV tensor ([`bev`]). [`frontend`] holds that
//! path as one object that the node and the bag replay ([`replay`]) both drive. [`model`] is the
//! detector and the Interaction Transformer, [`inference`] loads trained weights for the node; [`sim`] generates labelled traffic to train them.

pub mod ablation;
pub mod bag;
pub mod bev;
pub mod boxes;
pub mod camera;
pub mod config;
pub mod evaluation;
pub mod frontend;
pub mod inference;
pub mod kitti;
pub mod map;
pub mod metrics;
pub mod model;
pub mod node;
pub mod nuscenes;
pub mod player;
pub mod pointcloud;
pub mod render;
pub mod replay;
pub mod ros;
pub mod shutdown;
pub mod sim;
pub mod sweeps;
pub mod tf;
pub mod train;
