//! Resampling the map into the BEV grid of the current `base_link` (per frame, hot path).
//!
//! Every BEV cell centre (x, y, 0) in `base_link` maps affinely to the map plane, and from there
//! to each layer's grid, so a cell costs a few multiply-adds plus a bilinear lookup per layer.
//! All layers are sampled bilinearly (road and lane too: smoother than nearest when the map and
//! BEV resolutions differ, and thin lane lines do not alias away).

use nalgebra::{Isometry3, Point2, Point3, Vector2, Vector3};
use rayon::prelude::*;

use super::raster::RasterLayer;
use super::MapRaster;
use crate::bev::BevGeometry;

/// Below this z component of base_link's up axis (in the map frame: ~84° of tilt) the vertical
/// through a BEV cell no longer meets the ground meaningfully and there is no ground height.
const MIN_UP_Z: f64 = 0.1;

/// Map layers in the BEV grid: each `rows * cols`, row-major in the [`BevGeometry`] convention
/// (index = row · cols + col).
#[derive(Debug, Clone, PartialEq)]
pub struct BevMapLayers {
    /// Drivable area, 0–1; 0 outside the map.
    pub road: Vec<f32>,
    /// Lane markings / centre lines, 0–1; 0 outside the map.
    pub lane: Vec<f32>,
    /// Height of the ground surface as base_link z [m] where the cell centre's vertical (along
    /// base_link z) meets it; NaN where the map has no elevation.
    pub ground_z_m: Vec<f32>,
}

/// An affine map from BEV (row, col) to a 2-D coordinate: `at(r, c) = origin + r·per_row +
/// c·per_col`.
#[derive(Debug, Clone, Copy)]
struct Affine {
    origin: Vector2<f64>,
    per_row: Vector2<f64>,
    per_col: Vector2<f64>,
}

/// A layer with the affine from BEV (row, col) to its grid coordinates [cells].
struct LayerSampler<'a> {
    layer: &'a RasterLayer,
    cells_from_bev: Affine,
}

impl<'a> LayerSampler<'a> {
    /// `map_xy_from_bev` gives map-frame (x, y) [m] of BEV cell centres.
    fn new(layer: &'a RasterLayer, map_xy_from_bev: &Affine) -> Self {
        let scale = 1.0 / layer.resolution_m;
        let to_grid = &layer.grid_from_map;
        let cells_from_bev = Affine {
            origin: (to_grid * Point2::from(map_xy_from_bev.origin)).coords * scale,
            per_row: to_grid.rotation * map_xy_from_bev.per_row * scale,
            per_col: to_grid.rotation * map_xy_from_bev.per_col * scale,
        };
        Self {
            layer,
            cells_from_bev,
        }
    }

    #[inline]
    fn sample(&self, row_start: &Vector2<f64>, col: f64) -> Option<f32> {
        let at = row_start + self.cells_from_bev.per_col * col;
        self.layer.sample(at.x, at.y)
    }

    fn row_start(&self, row: f64) -> Vector2<f64> {
        self.cells_from_bev.origin + self.cells_from_bev.per_row * row
    }
}

impl MapRaster {
    /// Road, lane and ground height resampled into the BEV grid of a base_link frame whose pose
    /// in the map frame is `map_from_base`.
    pub fn rasterize(
        &self,
        map_from_base: &Isometry3<f64>,
        geometry: &BevGeometry,
    ) -> BevMapLayers {
        let (rows, cols) = (geometry.rows(), geometry.cols());
        let cells = rows * cols;
        let mut out = BevMapLayers {
            road: vec![0.0; cells],
            lane: vec![0.0; cells],
            ground_z_m: vec![f32::NAN; cells],
        };
        if cells == 0 {
            return out;
        }
        let res_m = f64::from(geometry.resolution_m);
        let first_centre = Point3::new(
            f64::from(geometry.x_min_m) + 0.5 * res_m,
            f64::from(geometry.y_min_m) + 0.5 * res_m,
            0.0,
        );
        // Map-frame position of BEV cell centres (at base_link z = 0): origin + r·dr + c·dc.
        let origin = map_from_base * first_centre;
        let per_row = map_from_base.rotation * Vector3::new(res_m, 0.0, 0.0);
        let per_col = map_from_base.rotation * Vector3::new(0.0, res_m, 0.0);
        let map_xy = Affine {
            origin: origin.coords.xy(),
            per_row: per_row.xy(),
            per_col: per_col.xy(),
        };
        let up_z = (map_from_base.rotation * Vector3::z()).z;

        let road = self.road.as_ref().map(|l| LayerSampler::new(l, &map_xy));
        let lane = self.lane.as_ref().map(|l| LayerSampler::new(l, &map_xy));
        let elevation = self
            .elevation
            .as_ref()
            .filter(|_| up_z >= MIN_UP_Z)
            .map(|l| LayerSampler::new(l, &map_xy));

        out.road
            .par_chunks_mut(cols)
            .zip(out.lane.par_chunks_mut(cols))
            .zip(out.ground_z_m.par_chunks_mut(cols))
            .enumerate()
            .for_each(|(row, ((road_row, lane_row), ground_row))| {
                let r = row as f64;
                for (sampler, out_row) in [(&road, road_row), (&lane, lane_row)] {
                    if let Some(sampler) = sampler {
                        let start = sampler.row_start(r);
                        for (c, value) in out_row.iter_mut().enumerate() {
                            *value = sampler.sample(&start, c as f64).unwrap_or(0.0);
                        }
                    }
                }
                if let Some(sampler) = &elevation {
                    let start = sampler.row_start(r);
                    // Map z of the cell centre, and the ground's distance above it along
                    // base_link z: (h − z) / up_z.
                    let row_z_m = origin.z + per_row.z * r;
                    for (c, value) in ground_row.iter_mut().enumerate() {
                        if let Some(height_m) = sampler.sample(&start, c as f64) {
                            let centre_z_m = row_z_m + per_col.z * c as f64;
                            let ground_m = ((f64::from(height_m) - centre_z_m) / up_z) as f32;
                            // A pose far above the map leaves no ground in f32's range.
                            if ground_m.is_finite() {
                                *value = ground_m;
                            }
                        }
                    }
                }
            });
        out
    }
}
