//! The map input: road, lane and ground-height layers from a `grid_map_msgs/GridMap`, from
//! `nav_msgs/OccupancyGrid`s or from a Lanelet2 `.osm` file, decoded once into a
//! [`MapRaster`] in the map's own frame, then resampled each frame into the BEV grid of the
//! current `base_link` ([`MapRaster::rasterize`]).
//!
//! Layers (by name in a GridMap; one OccupancyGrid each; a Lanelet2 map's drawn as its module
//! says):
//! - `road`: drivable area, 0–1;
//! - `lane`: lane markings / centre lines, 0–1;
//! - `elevation`: ground height [m] as z in the map frame (GridMap and Lanelet2: an
//!   OccupancyGrid holds 0–100 occupancy, not heights, so with it there is no ground height).
//!
//! A missing layer reads as zeros (road, lane) or "no ground" (elevation); unknown layers are
//! ignored; a map with none of the three is an error, as it is surely misnamed.

mod error;
mod grid_map;
mod lanelet2;
mod occupancy;
mod raster;
mod rasterize;

pub use error::MapError;
pub use lanelet2::{Lanelet2Options, Lanelet2Summary, LocalCartesian};
pub use raster::MapRaster;
pub use rasterize::BevMapLayers;

/// The layer a `nav_msgs/OccupancyGrid` carries (one grid per layer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OccupancyLayer {
    Road,
    Lane,
}
