//! Decoding `grid_map_msgs/GridMap` (ANYbotics grid_map conventions).
//!
//! - Geometry: `rows = length_x / resolution` cells along x, `cols = length_y / resolution`
//!   along y, centred on `info.pose.position`; cell (i, j) (unwrapped index) is centred at
//!   `position + (length_x/2 − (i+0.5)·res, length_y/2 − (j+0.5)·res)`: index (0, 0) is the
//!   +x/+y corner, i grows towards −x and j towards −y.
//! - Storage: each layer a column-major `Float32MultiArray` (`dim[0]` = `column_index`, size
//!   cols, stride rows·cols; `dim[1]` = `row_index`, size rows, stride rows), buffer element
//!   (row b_r, column b_c) at `data_offset + b_c·rows + b_r`. The buffer is circular: unwrapped
//!   index (i, j) lives at buffer index ((i + outer_start_index) mod rows,
//!   (j + inner_start_index) mod cols).
//! - grid_map ignores the pose's orientation and z (its converter always writes identity and
//!   0, and elevation values are z in the header frame); a rotated pose is refused rather than
//!   silently ignored. Row-major layouts are refused, as grid_map's own converter does.

use std::f64::consts::PI;

use nalgebra::{Isometry2, Vector2};

use super::raster::{cell_count, frame_id_of, positive, RasterLayer, ELEVATION, LANE, ROAD};
use super::{MapError, MapRaster};
use crate::ros::msgs::geometry_msgs::Quaternion;
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::std_msgs::Float32MultiArray;

const COLUMN_INDEX: &str = "column_index";
const ROW_INDEX: &str = "row_index";

/// A length may miss a whole number of cells by this much (rounding in the publisher).
const CELL_COUNT_TOLERANCE: f64 = 1e-3;

/// Orientations closer than this to identity [rad] count as identity.
const IDENTITY_TOLERANCE_RAD: f64 = 1e-6;

impl MapRaster {
    /// Decodes the `elevation`, `road` and `lane` layers of a GridMap; see the module docs for
    /// the conventions. `road` and `lane` must lie in [0, 1] (NaN, no data, reads as 0);
    /// `elevation` must be within ±100 km or NaN (no ground).
    pub fn from_grid_map(msg: &GridMap) -> Result<Self, MapError> {
        let frame_id = frame_id_of(&msg.header)?;
        let info = &msg.info;
        let resolution_m = positive("resolution", info.resolution)?;
        let rows = whole_cells("length_x", info.length_x, resolution_m)?;
        let cols = whole_cells("length_y", info.length_y, resolution_m)?;
        let cells = cell_count(rows, cols)?;
        let (rows, cols) = (rows as usize, cols as usize);
        check_unrotated(&info.pose.orientation)?;
        let (x_m, y_m) = (info.pose.position.x, info.pose.position.y);
        if !(x_m.is_finite() && y_m.is_finite()) {
            return Err(MapError::BadPose {
                reason: "non-finite position",
            });
        }
        if msg.layers.len() != msg.data.len() {
            return Err(MapError::LayerCountMismatch {
                layers: msg.layers.len(),
                arrays: msg.data.len(),
            });
        }
        let (outer, inner) = (msg.outer_start_index, msg.inner_start_index);
        if usize::from(outer) >= rows || usize::from(inner) >= cols {
            return Err(MapError::StartIndexOutOfRange {
                outer,
                inner,
                rows,
                cols,
            });
        }
        // Grid coordinates run from the +x/+y corner towards −x/−y: the map frame turned by π.
        let corner = Vector2::new(
            x_m + 0.5 * rows as f64 * resolution_m,
            y_m + 0.5 * cols as f64 * resolution_m,
        );
        let grid_from_map = Isometry2::new(corner, PI).inverse();

        let mut raster = MapRaster {
            frame_id,
            road: None,
            lane: None,
            elevation: None,
        };
        for (name, array) in msg.layers.iter().zip(&msg.data) {
            let slot = match name.as_str() {
                ELEVATION => &mut raster.elevation,
                ROAD => &mut raster.road,
                LANE => &mut raster.lane,
                _ => continue,
            };
            if slot.is_some() {
                return Err(MapError::DuplicateLayer {
                    layer: name.clone(),
                });
            }
            let buffer = Buffer {
                rows,
                cols,
                cells,
                outer: outer.into(),
                inner: inner.into(),
            };
            let values = buffer.unwrap(name, array)?;
            *slot = Some(RasterLayer {
                grid_from_map,
                resolution_m,
                rows,
                cols,
                values,
            });
        }
        if raster.road.is_none() && raster.lane.is_none() && raster.elevation.is_none() {
            return Err(MapError::NoKnownLayers {
                found: msg.layers.clone(),
            });
        }
        Ok(raster)
    }
}

/// `length_m / resolution_m` as a whole number of cells (≥ 1).
fn whole_cells(field: &'static str, length_m: f64, resolution_m: f64) -> Result<u64, MapError> {
    let length_m = positive(field, length_m)?;
    let cells = length_m / resolution_m;
    let whole = cells.round();
    if (cells - whole).abs() > CELL_COUNT_TOLERANCE || whole < 1.0 {
        return Err(MapError::LengthNotMultiple {
            field,
            length_m,
            resolution_m,
        });
    }
    // Saturates for absurd sizes, which `cell_count` then refuses.
    Ok(whole as u64)
}

fn check_unrotated(q: &Quaternion) -> Result<(), MapError> {
    // All zeros is the "unset" value some publishers leave; grid_map ignores it like any other.
    if [q.x, q.y, q.z, q.w] == [0.0; 4] {
        return Ok(());
    }
    let rotation = q.to_unit().ok_or(MapError::BadPose {
        reason: "non-finite orientation",
    })?;
    if rotation.angle() > IDENTITY_TOLERANCE_RAD {
        return Err(MapError::BadPose {
            reason: "grid_map maps are axis-aligned in their frame (grid_map ignores orientation)",
        });
    }
    Ok(())
}

/// The circular storage of one layer.
struct Buffer {
    rows: usize,
    cols: usize,
    cells: usize,
    outer: usize,
    inner: usize,
}

impl Buffer {
    /// Checks the layout and returns the values in unwrapped, row-major order, validated.
    fn unwrap(&self, layer: &str, array: &Float32MultiArray) -> Result<Vec<f32>, MapError> {
        let (rows, cols) = (self.rows, self.cols);
        let bad = |reason: String| MapError::BadLayout {
            layer: layer.to_owned(),
            reason,
        };
        let dims = &array.layout.dim;
        if dims.len() != 2 {
            return Err(bad(format!("{} layout dimensions, expected 2", dims.len())));
        }
        let (outer, inner) = (&dims[0], &dims[1]);
        if outer.label != COLUMN_INDEX || inner.label != ROW_INDEX {
            return Err(bad(format!(
                "layout labels ({:?}, {:?}); grid_map stores column-major ({COLUMN_INDEX:?}, \
                 {ROW_INDEX:?})",
                outer.label, inner.label
            )));
        }
        let expected = [cols, self.cells, rows, rows];
        let actual = [outer.size, outer.stride, inner.size, inner.stride].map(|n| n as usize);
        if actual != expected {
            return Err(bad(format!(
                "layout (size, stride) = ({}, {}) × ({}, {}); length/resolution give \
                 {rows} rows × {cols} columns, i.e. ({cols}, {}) × ({rows}, {rows})",
                actual[0], actual[1], actual[2], actual[3], self.cells
            )));
        }
        let offset = array.layout.data_offset as usize;
        let data = array
            .data
            .get(offset..)
            .filter(|data| data.len() == self.cells)
            .ok_or_else(|| {
                bad(format!(
                    "{} values after data_offset {offset}, expected {}",
                    array.data.len().saturating_sub(offset),
                    self.cells
                ))
            })?;
        let is_elevation = layer == ELEVATION;
        let mut values = vec![0.0f32; self.cells];
        for j in 0..cols {
            let column = &data[((j + self.inner) % cols) * rows..][..rows];
            for i in 0..rows {
                let buffer_row = (i + self.outer) % rows;
                let value = column[buffer_row];
                values[i * cols + j] = checked_value(is_elevation, value).ok_or_else(|| {
                    MapError::ValueOutOfRange {
                        layer: layer.to_owned(),
                        value: value.into(),
                        index: offset + ((j + self.inner) % cols) * rows + buffer_row,
                        allowed: if is_elevation {
                            "heights within ±100 km or NaN"
                        } else {
                            "[0, 1] or NaN"
                        },
                    }
                })?;
            }
        }
        Ok(values)
    }
}

/// Highest elevation taken, either way [m]: far past any road on Earth, and small enough that
/// interpolating between two cells can never overflow (a fuzzer found ±3e38 turning into ∞).
const MAX_ELEVATION_M: f32 = 1e5;

/// A stored cell value: elevation within ±[`MAX_ELEVATION_M`] or NaN; road/lane in [0, 1], NaN
/// read as 0.
fn checked_value(is_elevation: bool, value: f32) -> Option<f32> {
    match (is_elevation, value) {
        (true, v) if v.is_nan() || v.abs() <= MAX_ELEVATION_M => Some(v),
        (false, v) if v.is_nan() => Some(0.0),
        (false, v) if (0.0..=1.0).contains(&v) => Some(v),
        _ => None,
    }
}
