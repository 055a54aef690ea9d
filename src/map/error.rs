//! Why a map message could not be decoded.

use thiserror::Error;

/// A map message or file that cannot be decoded; each variant names the offending field,
/// layer or element.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapError {
    #[error("map message has an empty frame id")]
    MissingFrameId,
    #[error("map {field} is {value}; it must be finite and > 0")]
    InvalidGeometry { field: &'static str, value: f64 },
    #[error("map {field} of {length_m} m is not a whole number of {resolution_m} m cells")]
    LengthNotMultiple {
        field: &'static str,
        length_m: f64,
        resolution_m: f64,
    },
    #[error("map of {rows} × {cols} cells exceeds the limit of {max_cells} cells")]
    TooManyCells {
        rows: u64,
        cols: u64,
        max_cells: u64,
    },
    #[error("map pose is unusable: {reason}")]
    BadPose { reason: &'static str },
    #[error("grid map has {layers} layer names but {arrays} data arrays")]
    LayerCountMismatch { layers: usize, arrays: usize },
    #[error("grid map layer `{layer}` appears more than once")]
    DuplicateLayer { layer: String },
    #[error("grid map start index ({outer}, {inner}) is outside its {rows} × {cols} cells")]
    StartIndexOutOfRange {
        outer: u16,
        inner: u16,
        rows: usize,
        cols: usize,
    },
    #[error("map layer `{layer}`: {reason}")]
    BadLayout { layer: String, reason: String },
    #[error("map layer `{layer}`: value {value} at data index {index} is outside {allowed}")]
    ValueOutOfRange {
        layer: String,
        value: f64,
        index: usize,
        allowed: &'static str,
    },
    #[error("road and lane grids are in different frames (`{road}` and `{lane}`)")]
    FrameMismatch { road: String, lane: String },
    #[error("map has none of the layers `elevation`, `road`, `lane` (found: {found:?})")]
    NoKnownLayers { found: Vec<String> },
    #[error("cannot read Lanelet2 map {path}: {reason}")]
    Lanelet2Io { path: String, reason: String },
    #[error("Lanelet2 map {path} has {bytes} bytes, more than the {max_bytes} read")]
    Lanelet2TooLarge {
        path: String,
        bytes: u64,
        max_bytes: u64,
    },
    #[error("Lanelet2 map: {0}")]
    Lanelet2Syntax(String),
    #[error(
        "Lanelet2 map: node {node} has lat/lon but no local_x/local_y, and no origin is set \
         to project it from (map.lanelet2_origin_deg)"
    )]
    Lanelet2NoOrigin { node: i64 },
    #[error(
        "Lanelet2 map spans {:.0} × {:.0} m: at {resolution_m} m that is more than the \
         {max_cells} cells rasterized; set map.lanelet2_resolution_m to at least \
         {resolution_that_fits_m:.2}",
        size_m[0],
        size_m[1]
    )]
    Lanelet2TooManyCells {
        size_m: [f64; 2],
        resolution_m: f64,
        max_cells: u64,
        resolution_that_fits_m: f64,
    },
    #[error(
        "Lanelet2 map needs {work:.3e} edge crossings to rasterize, more than the {max_work:.3e} \
         allowed (ways that run back and forth over the map?)"
    )]
    Lanelet2TooComplex { work: f64, max_work: f64 },
    #[error("Lanelet2 origin ({lat}, {lon}) is not a latitude and longitude in degrees")]
    Lanelet2BadOrigin { lat: f64, lon: f64 },
    #[error(
        "Lanelet2 map has no drivable lanelet or area ({skipped} elements skipped: \
         {first_reasons:?})"
    )]
    Lanelet2NothingDrivable {
        skipped: usize,
        first_reasons: Vec<String>,
    },
}
