//! An interactive traffic and sensor simulator: labelled multi-sensor data with real
//! interactions (queues, yielding, merging, double parking) for training and testing the
//! detector and the Interaction Transformer without a downloadable dataset.
//!
//! A [`Simulator`] built from a [`SimConfig`] generates a road network and traffic from the
//! seed, steps the traffic at a fixed 10 ms, and yields a time-ordered stream of
//! [`StampedMessage`]s — LiDAR sweeps, camera frames, TF, the local map, ground truth — ready to
//! be written to a bag. [`TrainingSamples`] produces the same messages grouped per labelled
//! frame, in memory. Everything is deterministic per seed. Benchmark splits: [`Split`].
//!
//! Modelled: a jittered-grid network of straight and curved one- and two-lane-per-direction
//! roads with signalised four-way and priority T intersections, markings, sidewalks and
//! rolling terrain; façades, poles, trees, barriers and parked cars (with [`WorldConfig`] also
//! hedges, bushes, low walls and fences, and foliage, fences and car windows that rays enter
//! and pass through); cars, vans, trucks and
//! buses (multi-box shapes) driving by IDM with stop lines, gap acceptance, first-come right of
//! way, lane changes, turns, double parking and pulling out; rolling-shutter LiDARs
//! from the common sensors' beam tables (HDL-32E by default); a rasterised pinhole camera. Not modelled: pedestrians and cyclists, weather, sensor
//! multipath, vehicle pitch and roll (only the ego tilts with the ground), overtaking through
//! the opposite lane.

mod camera;
mod config;
mod history;
mod idm;
pub mod interact;
mod labels;
mod lanelet2;
mod lidar;
mod localization;
mod map_raster;
mod noise;
mod polyline;
mod record;
pub mod road;
mod sample;
mod scene;
mod sensors;
mod shape;
mod simulator;
mod splits;
mod surface;
mod terrain;
mod traffic;
mod world;

pub use camera::CameraConfig;
pub use config::SimConfig;
pub use labels::LabelConfig;
pub use lanelet2::{lanelet2_xml, ORIGIN_DEG as LANELET2_ORIGIN_DEG};
pub use lidar::{LidarConfig, LidarPoint};
pub use map_raster::MapConfig;
pub use record::{record_scenario, RecordError, RecordSummary};
pub use sample::{TrainingSample, TrainingSamples};
pub use scene::{Owner, Primitive, Scene};
pub use sensors::{LidarModel, SceneDraw, SensorDraw};
pub use shape::{vehicle_parts, OrientedBox, VehicleClass};
pub use simulator::{topics, SimMessage, Simulator, StampedMessage, SweepRecord, Tick};
pub use splits::Split;
pub use surface::Surface;
pub use terrain::Terrain;
pub use traffic::{ActorFrame, TrafficConfig, VehicleSizes, VehicleSpec};
pub use world::{StaticKind, World, WorldConfig};

use thiserror::Error;

/// Errors of the simulator.
#[derive(Debug, Error)]
pub enum SimError {
    #[error("invalid simulator configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("cannot encode camera frame as JPEG: {0}")]
    Jpeg(#[source] image::ImageError),
}
