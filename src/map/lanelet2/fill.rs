//! Coverage of map cells by polygons: each cell is split into `SUB × SUB` samples, polygons
//! set the samples whose centres they contain (even-odd rule, so holes and a ring split over
//! several ways need no ordering), and a cell's value is the share of its samples set — the
//! fraction of the cell covered by the union of everything filled, as the simulator's map
//! layers hold it.

use nalgebra::{Isometry2, Translation2, Vector2};

use crate::map::raster::RasterLayer;

/// Samples per cell side (the simulator's map supersamples 3 × 3 too).
pub const SUB: usize = 3;

/// A grid of square cells in the map frame: rows along x from `min_m.x`, columns along y from
/// `min_m.y` (the [`RasterLayer`] convention with an axis-aligned grid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub min_m: Vector2<f64>,
    pub resolution_m: f64,
    pub rows: usize,
    pub cols: usize,
}

impl Grid {
    pub fn grid_from_map(&self) -> Isometry2<f64> {
        Translation2::from(-self.min_m).into()
    }
}

/// An edge of a polygon, from `.0` to `.1` [m, map frame].
pub type Edge = (Vector2<f64>, Vector2<f64>);

/// Sample flags over a [`Grid`], one bit each.
pub struct Coverage {
    grid: Grid,
    /// Samples per row (along y).
    sample_cols: usize,
    bits: Vec<u64>,
}

impl Coverage {
    pub fn new(grid: Grid) -> Self {
        let samples = grid.rows * SUB * grid.cols * SUB;
        Self {
            grid,
            sample_cols: grid.cols * SUB,
            bits: vec![0; samples.div_ceil(64)],
        }
    }

    fn sample_m(&self) -> f64 {
        self.grid.resolution_m / SUB as f64
    }

    /// Sets the samples inside the closed polygon(s) made of `edges` (even-odd).
    pub fn fill(&mut self, edges: &[Edge]) {
        let Some((lo, hi)) =
            edges
                .iter()
                .flat_map(|(a, b)| [a.x, b.x])
                .fold(None, |acc: Option<(f64, f64)>, x| {
                    Some(acc.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))))
                })
        else {
            return;
        };
        let step = self.sample_m();
        let sample_rows = self.grid.rows * SUB;
        // Sample row i lies at x = min.x + (i + 0.5)·step.
        let first = ((lo - self.grid.min_m.x) / step - 0.5).ceil().max(0.0) as usize;
        let last = (((hi - self.grid.min_m.x) / step - 0.5).floor() + 1.0).max(0.0) as usize;
        let mut crossings = Vec::new();
        for i in first..last.min(sample_rows) {
            let x = self.grid.min_m.x + (i as f64 + 0.5) * step;
            crossings.clear();
            for (a, b) in edges {
                if (a.x <= x) != (b.x <= x) {
                    crossings.push(a.y + (x - a.x) * (b.y - a.y) / (b.x - a.x));
                }
            }
            crossings.sort_by(f64::total_cmp);
            for span in crossings.chunks_exact(2) {
                let to_sample = |y: f64| {
                    ((y - self.grid.min_m.y) / step - 0.5)
                        .ceil()
                        .clamp(0.0, self.sample_cols as f64) as usize
                };
                let row = i * self.sample_cols;
                for j in to_sample(span[0])..to_sample(span[1]) {
                    let at = row + j;
                    self.bits[at / 64] |= 1 << (at % 64);
                }
            }
        }
    }

    /// The covered fraction of each cell, 0–1.
    pub fn into_layer(self) -> RasterLayer {
        let Grid { rows, cols, .. } = self.grid;
        let is_set = |i: usize, j: usize| {
            let at = i * self.sample_cols + j;
            (self.bits[at / 64] >> (at % 64)) & 1 == 1
        };
        let mut values = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let set = (0..SUB)
                    .flat_map(|a| (0..SUB).map(move |b| (r * SUB + a, c * SUB + b)))
                    .filter(|&(i, j)| is_set(i, j))
                    .count();
                values.push(set as f32 / (SUB * SUB) as f32);
            }
        }
        RasterLayer {
            grid_from_map: self.grid.grid_from_map(),
            resolution_m: self.grid.resolution_m,
            rows,
            cols,
            values,
        }
    }
}

/// The closed ring through `points` as edges.
pub fn ring(points: &[Vector2<f64>]) -> Vec<Edge> {
    points
        .iter()
        .zip(points.iter().cycle().skip(1))
        .map(|(a, b)| (*a, *b))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            min_m: Vector2::new(-2.0, -2.0),
            resolution_m: 1.0,
            rows: 4,
            cols: 4,
        }
    }

    fn square(lo: f64, hi: f64) -> Vec<Edge> {
        ring(&[
            Vector2::new(lo, lo),
            Vector2::new(hi, lo),
            Vector2::new(hi, hi),
            Vector2::new(lo, hi),
        ])
    }

    #[test]
    fn a_square_on_cell_borders_covers_its_cells_exactly() {
        let mut coverage = Coverage::new(grid());
        coverage.fill(&square(-1.0, 1.0));
        let layer = coverage.into_layer();
        #[rustfmt::skip]
        let expected = [
            0.0, 0.0, 0.0, 0.0,
            0.0, 1.0, 1.0, 0.0,
            0.0, 1.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 0.0,
        ];
        assert_eq!(layer.values, expected);
    }

    #[test]
    fn partial_cells_hold_their_covered_fraction_and_overlaps_count_once() {
        let mut coverage = Coverage::new(grid());
        // A third of cell (0, 0) along each axis, filled twice.
        coverage.fill(&square(-2.0, -2.0 + 1.0 / 3.0));
        coverage.fill(&square(-2.0, -2.0 + 1.0 / 3.0));
        let layer = coverage.into_layer();
        assert!(
            (layer.values[0] - 1.0 / 9.0).abs() < 1e-6,
            "{}",
            layer.values[0]
        );
        assert_eq!(layer.values.iter().filter(|&&v| v > 0.0).count(), 1);
    }

    #[test]
    fn an_inner_ring_is_a_hole() {
        let mut coverage = Coverage::new(grid());
        let mut edges = square(-2.0, 2.0);
        edges.extend(square(-1.0, 1.0));
        coverage.fill(&edges);
        let layer = coverage.into_layer();
        assert_eq!(layer.values.iter().sum::<f32>(), 12.0);
        assert_eq!(layer.values[5], 0.0);
    }

    #[test]
    fn polygons_beyond_the_grid_are_clipped() {
        let mut coverage = Coverage::new(grid());
        coverage.fill(&square(-50.0, 50.0));
        coverage.fill(&square(10.0, 20.0));
        assert!(coverage.into_layer().values.iter().all(|&v| v == 1.0));
    }
}
