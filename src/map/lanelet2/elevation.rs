//! Ground height from the map's points: the `ele` of the points along the drivable area's
//! bounds, averaged on a coarse grid and spread outwards into empty cells, so the BEV's ground
//! follows the road surface as with a GridMap's `elevation` layer. Urban roads slope by a few
//! percent over hundreds of metres, so a 2 m grid sampled bilinearly loses centimetres.

use nalgebra::Vector2;

use super::fill::Grid;
use crate::map::raster::RasterLayer;

/// Side of an elevation cell [m].
pub const CELL_M: f64 = 2.0;
/// Empty cells take their filled neighbours' mean, this many rings out (40 m).
const SPREAD_RINGS: usize = 20;
/// Heights are taken along each edge at least this often [m].
const STEP_M: f64 = 1.0;

/// A ring's points [m, map frame] and their heights [m], if any.
pub type HeightRing = Vec<(Vector2<f64>, Option<f64>)>;

/// Steps [`elevation_layer`] takes along `rings` (for the reader's work bound, checked before
/// it walks them).
pub fn walk_work(rings: &[HeightRing]) -> f64 {
    rings
        .iter()
        .flat_map(|ring| ring.iter().zip(ring.iter().cycle().skip(1)))
        .map(|((a, _), (b, _))| (b - a).norm() / STEP_M + 1.0)
        .sum()
}

/// Heights [m] along the edges of `rings` whose both ends have one (linear between them),
/// averaged on a grid of [`CELL_M`] cells over `extent`'s area: `None` without any; NaN (no
/// ground) beyond the spread.
pub fn elevation_layer(rings: &[HeightRing], extent: &Grid) -> Option<RasterLayer> {
    let size_m = Vector2::new(
        extent.rows as f64 * extent.resolution_m,
        extent.cols as f64 * extent.resolution_m,
    );
    let grid = Grid {
        min_m: extent.min_m,
        resolution_m: CELL_M,
        rows: (size_m.x / CELL_M).ceil() as usize,
        cols: (size_m.y / CELL_M).ceil() as usize,
    };
    let (rows, cols) = (grid.rows, grid.cols);
    let mut sum = vec![0.0f64; rows * cols];
    let mut count = vec![0u32; rows * cols];
    let mut any = false;
    for ring in rings {
        for (a, b) in ring.iter().zip(ring.iter().cycle().skip(1)) {
            let ((pa, Some(za)), (pb, Some(zb))) = (a, b) else {
                continue;
            };
            let steps = ((pb - pa).norm() / STEP_M).ceil().max(1.0) as usize;
            for k in 0..steps {
                let t = k as f64 / steps as f64;
                let p = pa + (pb - pa) * t;
                let r = ((p.x - grid.min_m.x) / CELL_M).floor();
                let c = ((p.y - grid.min_m.y) / CELL_M).floor();
                if r >= 0.0 && c >= 0.0 && (r as usize) < rows && (c as usize) < cols {
                    let at = r as usize * cols + c as usize;
                    sum[at] += za + (zb - za) * t;
                    count[at] += 1;
                    any = true;
                }
            }
        }
    }
    if !any {
        return None;
    }
    let mut values: Vec<f32> = sum
        .iter()
        .zip(&count)
        .map(|(&s, &n)| {
            if n > 0 {
                (s / n as f64) as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    for _ in 0..SPREAD_RINGS {
        let before = values.clone();
        let mut changed = false;
        for r in 0..rows {
            for c in 0..cols {
                if !before[r * cols + c].is_nan() {
                    continue;
                }
                let (mut s, mut n) = (0.0f32, 0u32);
                for dr in -1i64..=1 {
                    for dc in -1i64..=1 {
                        let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                        if rr >= 0 && cc >= 0 && (rr as usize) < rows && (cc as usize) < cols {
                            let v = before[rr as usize * cols + cc as usize];
                            if !v.is_nan() {
                                s += v;
                                n += 1;
                            }
                        }
                    }
                }
                if n > 0 {
                    values[r * cols + c] = s / n as f32;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    Some(RasterLayer {
        grid_from_map: grid.grid_from_map(),
        resolution_m: CELL_M,
        rows,
        cols,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sampled_slope_is_recovered_between_and_beyond_the_samples() {
        let extent = Grid {
            min_m: Vector2::new(0.0, 0.0),
            resolution_m: 0.25,
            rows: 400,
            cols: 600,
        };
        // Two lines of points 20 m apart on the plane z = 0.03·x + 1, each a ring that runs
        // back along itself.
        let z = |x: f64| 0.03 * x + 1.0;
        let line = |y: f64| -> HeightRing {
            [0.0, 99.0]
                .into_iter()
                .map(|x| (Vector2::new(x, y), Some(z(x))))
                .collect()
        };
        let samples = [line(40.0), line(60.0)];
        let layer = elevation_layer(&samples, &extent).unwrap();
        assert!(walk_work(&samples) > 2.0 * 2.0 * 99.0);
        for (x, y) in [(50.0, 50.0), (20.5, 45.0), (70.0, 75.0)] {
            let at = layer.sample(x / CELL_M, y / CELL_M).unwrap();
            assert!((at as f64 - z(x)).abs() < 0.05, "({x}, {y}): {at}");
        }
        // Beyond the 40 m spread there is no ground.
        assert_eq!(layer.sample(50.0 / CELL_M, 140.0 / CELL_M), None);
        assert!(elevation_layer(&[], &extent).is_none());
        let no_heights = [vec![
            (Vector2::new(1.0, 1.0), None),
            (Vector2::new(9.0, 1.0), None),
        ]];
        assert!(elevation_layer(&no_heights, &extent).is_none());
    }
}
