//! The ground's height estimated from the LiDAR returns, for frames without a map.
//!
//! Paper §III-A measures the voxels' Z above the map's ground elevation "to remove the
//! variation caused by the ground slope". Without a map the voxelizer would have to assume a
//! flat ground at `base_link` z = 0, and real ground is not flat in `base_link`: a road rising
//! 2 % or a mounting pitched 1° puts the ground 0.7 m off at 40 m, a whole Z bin, so the road
//! surface itself reads as a low obstacle and vehicles at range sit in the wrong bins. The
//! same trained weights saw the map's ground subtracted in every example.
//!
//! The estimate is the classic lowest-return ground model (as in grid-based ground filters):
//! 1. on a coarse grid (`cell_m`), each cell's third-lowest return (so one or two stray
//!    points below the road do not count) is its candidate ground height;
//! 2. grown outward from the ego's own cell (seeded at the default ground), a candidate that
//!    leaves its accepted neighbours by more than `max_slope` allows is rejected: a cell that
//!    holds only a vehicle's side, a hedge or a wall top, or a few stray returns below the road;
//! 3. a least-squares plane through the accepted cells carries the trend (pitch, roll, a
//!    steady grade) into cells no ring reaches, and the accepted cells' residuals from it are
//!    spread into their unknown neighbours;
//! 4. the coarse surface is interpolated bilinearly at every BEV cell centre.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::BevGeometry;

/// Settings of the ground estimate used where the map gives no elevation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundEstimateConfig {
    /// Estimate the ground from the returns where the map has no elevation; when off, the
    /// ground is `default_ground_z_m` there.
    pub enabled: bool,
    /// Edge of the coarse cells whose lowest returns give the ground [m].
    pub cell_m: f32,
    /// Steepest rise between neighbouring cells still taken as ground (rise over run).
    pub max_slope: f32,
    /// Returns further than this above or below `default_ground_z_m` are not ground
    /// candidates, and the estimate is clamped to this band [m].
    pub max_offset_m: f32,
}

impl Default for GroundEstimateConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cell_m: 2.0,
            max_slope: 0.06,
            max_offset_m: 3.0,
        }
    }
}

impl GroundEstimateConfig {
    /// The first invalid key (relative to `bev.ground`), its value and what it should be.
    pub fn invalid(&self) -> Option<(&'static str, f32, &'static str)> {
        if !(self.cell_m.is_finite() && (0.1..=20.0).contains(&self.cell_m)) {
            return Some(("ground.cell_m", self.cell_m, "a value in [0.1, 20] m"));
        }
        if !(self.max_slope.is_finite() && (0.0..=1.0).contains(&self.max_slope)) {
            return Some(("ground.max_slope", self.max_slope, "a value in [0, 1]"));
        }
        if !(self.max_offset_m.is_finite() && self.max_offset_m > 0.0) {
            return Some((
                "ground.max_offset_m",
                self.max_offset_m,
                "a finite value > 0 m",
            ));
        }
        None
    }
}

/// Returns counted per coarse cell before its lowest becomes a candidate.
const LOWEST: usize = 3;

/// The coarse grid's three lowest heights per cell, ascending (+∞ where fewer returns).
#[derive(Debug, Clone)]
pub(super) struct LowestReturns {
    coarse: Coarse,
    /// Heights kept: `default_ground_z_m ± max_offset_m` [m].
    band_m: (f32, f32),
    default_ground_z_m: f32,
    max_slope: f32,
    lowest: Vec<[f32; LOWEST]>,
}

/// The coarse grid over the BEV extent.
#[derive(Debug, Clone, Copy)]
struct Coarse {
    rows: usize,
    cols: usize,
    cell_m: f32,
    /// 1 / `cell_m`, so that placing a return takes no division.
    inv_cell_m: f32,
    x_min_m: f32,
    y_min_m: f32,
}

impl Coarse {
    fn of(grid: &BevGeometry, config: &GroundEstimateConfig) -> Self {
        let cells = |extent: f32| ((extent / config.cell_m).ceil() as usize).max(1);
        Self {
            rows: cells(grid.x_max_m - grid.x_min_m),
            cols: cells(grid.y_max_m - grid.y_min_m),
            cell_m: config.cell_m,
            inv_cell_m: 1.0 / config.cell_m,
            x_min_m: grid.x_min_m,
            y_min_m: grid.y_min_m,
        }
    }

    /// The cell holding (`x_m`, `y_m`). Once per return, so no `floor` (a libm call on
    /// baseline x86-64) and no division: coordinates ≥ 0 truncate to their floor.
    #[inline]
    fn cell(&self, x_m: f32, y_m: f32) -> Option<usize> {
        let inv = self.inv_cell_m;
        let (u, v) = ((x_m - self.x_min_m) * inv, (y_m - self.y_min_m) * inv);
        (u >= 0.0 && v >= 0.0 && u < self.rows as f32 && v < self.cols as f32)
            .then(|| u as usize * self.cols + v as usize)
    }

    /// Centre of coarse cell `i` in `base_link` [m].
    fn centre(&self, i: usize) -> (f32, f32) {
        let (r, c) = (i / self.cols, i % self.cols);
        (
            self.x_min_m + (r as f32 + 0.5) * self.cell_m,
            self.y_min_m + (c as f32 + 0.5) * self.cell_m,
        )
    }
}

impl LowestReturns {
    pub(super) fn new(
        grid: &BevGeometry,
        config: &GroundEstimateConfig,
        default_ground_z_m: f32,
    ) -> Self {
        let coarse = Coarse::of(grid, config);
        Self {
            coarse,
            band_m: (
                default_ground_z_m - config.max_offset_m,
                default_ground_z_m + config.max_offset_m,
            ),
            default_ground_z_m,
            max_slope: config.max_slope,
            lowest: vec![[f32::INFINITY; LOWEST]; coarse.rows * coarse.cols],
        }
    }

    /// Counts one return at `base_link` (`x_m`, `y_m`, `z_m`).
    pub(super) fn add(&mut self, [x_m, y_m, z_m]: [f32; 3]) {
        if !(z_m >= self.band_m.0 && z_m <= self.band_m.1) {
            return; // also drops NaN
        }
        if let Some(i) = self.coarse.cell(x_m, y_m) {
            insert(&mut self.lowest[i], z_m);
        }
    }

    /// Both cells' returns together (for sweeps counted in parallel).
    pub(super) fn merge(mut self, other: Self) -> Self {
        for (mine, theirs) in self.lowest.iter_mut().zip(&other.lowest) {
            for &z in theirs.iter().take_while(|z| z.is_finite()) {
                insert(mine, z);
            }
        }
        self
    }

    /// The ground height in `base_link` [m] at every BEV cell centre (row-major), finite.
    pub(super) fn estimate(&self, grid: &BevGeometry) -> Vec<f32> {
        let (coarse, default_ground_z_m) = (self.coarse, self.default_ground_z_m);
        let mut candidate: Vec<f32> = self.lowest.iter().map(|l| l[LOWEST - 1]).collect();
        // base_link stands on the ground; a grid away from the ego has no estimate.
        let accepted = match coarse.cell(0.0, 0.0) {
            Some(ego) => {
                candidate[ego] = default_ground_z_m;
                grow_from_ego(&candidate, &coarse, self.max_slope, ego)
            }
            None => vec![f32::NAN; candidate.len()],
        };
        let surface = fill(&accepted, &coarse, default_ground_z_m);
        let (low, high) = self.band_m;
        // Bilinear between coarse cell centres is separable: each BEV row's (and column's)
        // two coarse neighbours and weight are computed once.
        let rows = axis_weights(
            grid.rows(),
            coarse.rows,
            |r| grid.cell_centre(r, 0).0,
            |x| (x - coarse.x_min_m) / coarse.cell_m,
        );
        let cols = axis_weights(
            grid.cols(),
            coarse.cols,
            |c| grid.cell_centre(0, c).1,
            |y| (y - coarse.y_min_m) / coarse.cell_m,
        );
        let mut out = Vec::with_capacity(rows.len() * cols.len());
        for &(r0, r1, fu) in &rows {
            let (near, far) = (
                &surface[r0 * coarse.cols..(r0 + 1) * coarse.cols],
                &surface[r1 * coarse.cols..(r1 + 1) * coarse.cols],
            );
            out.extend(cols.iter().map(|&(c0, c1, fv)| {
                let z = (1.0 - fu) * ((1.0 - fv) * near[c0] + fv * near[c1])
                    + fu * ((1.0 - fv) * far[c0] + fv * far[c1]);
                z.clamp(low, high)
            }));
        }
        out
    }
}

/// Keeps `lowest` the ascending three smallest values seen.
fn insert(lowest: &mut [f32; LOWEST], z: f32) {
    if z < lowest[LOWEST - 1] {
        lowest[LOWEST - 1] = z;
        let mut k = LOWEST - 1;
        while k > 0 && lowest[k] < lowest[k - 1] {
            lowest.swap(k, k - 1);
            k -= 1;
        }
    }
}

/// Reach of the neighbourhood a candidate is compared with [coarse cells].
const REACH: isize = 2;

/// Spread of a flat ground's candidates (range noise, a kerb's lip) [m].
const NOISE_M: f32 = 0.05;

/// The candidates that continue the ground already accepted around them (NaN elsewhere),
/// grown outward from the ego's cell in order of distance: a candidate is ground when it lies
/// within [`NOISE_M`] + `max_slope` · distance of the accepted cells within [`REACH`] cells
/// (their inverse-square-distance weighted mean height and distance). Raised cells (a vehicle's side, a hedge) and sunken ones (stray returns
/// below the road) both fail, and neither misleads the cells beyond them.
fn grow_from_ego(candidate: &[f32], coarse: &Coarse, max_slope: f32, ego: usize) -> Vec<f32> {
    let (rows, cols) = (coarse.rows as isize, coarse.cols as isize);
    let (ego_r, ego_c) = ((ego / coarse.cols) as isize, (ego % coarse.cols) as isize);
    let mut order: Vec<usize> = (0..candidate.len())
        .filter(|&i| i != ego && candidate[i].is_finite())
        .collect();
    let distance2 = |i: usize| {
        let (r, c) = (
            (i / coarse.cols) as isize - ego_r,
            (i % coarse.cols) as isize - ego_c,
        );
        r * r + c * c
    };
    order.sort_by_key(|&i| distance2(i));
    let mut accepted = vec![f32::NAN; candidate.len()];
    accepted[ego] = candidate[ego];
    for _pass in 0..4 {
        let mut grown = false;
        for &i in &order {
            if accepted[i].is_finite() {
                continue;
            }
            let (r, c) = ((i / coarse.cols) as isize, (i % coarse.cols) as isize);
            // Nearer accepted cells weigh more (1 / d²), so the reference is local.
            let (mut sum_w, mut sum_wz, mut sum_wd) = (0.0f32, 0.0f32, 0.0f32);
            for nr in (r - REACH).max(0)..=(r + REACH).min(rows - 1) {
                for nc in (c - REACH).max(0)..=(c + REACH).min(cols - 1) {
                    let z = accepted[(nr * cols + nc) as usize];
                    if z.is_finite() {
                        let d = ((nr - r) as f32).hypot((nc - c) as f32);
                        let w = 1.0 / (d * d);
                        sum_w += w;
                        sum_wz += w * z;
                        sum_wd += w * d;
                    }
                }
            }
            if sum_w == 0.0 {
                continue;
            }
            let tolerance = NOISE_M + max_slope * coarse.cell_m * sum_wd / sum_w;
            if (candidate[i] - sum_wz / sum_w).abs() <= tolerance {
                accepted[i] = candidate[i];
                grown = true;
            }
        }
        if !grown {
            break;
        }
    }
    accepted
}

/// A surface over every coarse cell from the accepted ones (NaN elsewhere): their
/// least-squares plane, plus their residuals from it spread ring by ring into unknown cells.
fn fill(accepted: &[f32], coarse: &Coarse, default_ground_z_m: f32) -> Vec<f32> {
    let known: Vec<(f32, f32, f32)> = accepted
        .iter()
        .enumerate()
        .filter(|(_, z)| z.is_finite())
        .map(|(i, &z)| {
            let (x, y) = coarse.centre(i);
            (x, y, z)
        })
        .collect();
    let plane = fit_plane(&known).unwrap_or([default_ground_z_m, 0.0, 0.0]);
    let plane_at = |i: usize| {
        let (x, y) = coarse.centre(i);
        plane[0] + plane[1] * x + plane[2] * y
    };
    let mut residual: Vec<f32> = accepted
        .iter()
        .enumerate()
        .map(|(i, &z)| z - plane_at(i))
        .collect();
    let (rows, cols) = (coarse.rows as isize, coarse.cols as isize);
    loop {
        let mut next = residual.clone();
        let mut grown = false;
        for r in 0..rows {
            for c in 0..cols {
                let i = (r * cols + c) as usize;
                if residual[i].is_finite() {
                    continue;
                }
                let (mut sum, mut n) = (0.0, 0);
                for (dr, dc) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                    let (nr, nc) = (r + dr, c + dc);
                    if nr >= 0 && nr < rows && nc >= 0 && nc < cols {
                        let v = residual[(nr * cols + nc) as usize];
                        if v.is_finite() {
                            sum += v;
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    next[i] = sum / n as f32;
                    grown = true;
                }
            }
        }
        residual = next;
        if !grown {
            break;
        }
    }
    residual
        .iter()
        .enumerate()
        .map(|(i, &e)| plane_at(i) + if e.is_finite() { e } else { 0.0 })
        .collect()
}

/// z = a + b·x + c·y through the points by least squares, if they span a plane.
fn fit_plane(points: &[(f32, f32, f32)]) -> Option<[f32; 3]> {
    let mut normal = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for &(x, y, z) in points {
        let row = Vector3::new(1.0, f64::from(x), f64::from(y));
        normal += row * row.transpose();
        rhs += row * f64::from(z);
    }
    let solution = normal.lu().solve(&rhs)?;
    solution
        .iter()
        .all(|v| v.is_finite())
        .then(|| [solution[0] as f32, solution[1] as f32, solution[2] as f32])
}

/// For each of `n` BEV cells along one axis (centre `centre(i)` [m], `to_coarse` turning a
/// coordinate into coarse cells): the two coarse cells whose centres bracket it and the
/// weight of the second; beyond the outermost centres the edge cell's value holds.
fn axis_weights(
    n: usize,
    coarse_n: usize,
    centre: impl Fn(usize) -> f32,
    to_coarse: impl Fn(f32) -> f32,
) -> Vec<(usize, usize, f32)> {
    (0..n)
        .map(|i| {
            let u = (to_coarse(centre(i)) - 0.5).clamp(0.0, (coarse_n - 1) as f32);
            let low = u as usize;
            (low, (low + 1).min(coarse_n - 1), u - low as f32)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> BevGeometry {
        BevGeometry {
            x_min_m: -20.0,
            x_max_m: 20.0,
            y_min_m: -20.0,
            y_max_m: 20.0,
            resolution_m: 0.5,
        }
    }

    /// Returns on the ground `z_at(x, y)`, every 0.25 m out to 18 m except a blind disc of
    /// 3 m around the sensor.
    fn ground_returns(z_at: impl Fn(f32, f32) -> f32) -> Vec<[f32; 3]> {
        let mut points = Vec::new();
        for i in -72..=72 {
            for j in -72..=72 {
                let (x, y) = (i as f32 * 0.25, j as f32 * 0.25);
                let r = x.hypot(y);
                if (3.0..18.0).contains(&r) {
                    points.push([x, y, z_at(x, y)]);
                }
            }
        }
        points
    }

    fn estimate(points: &[[f32; 3]]) -> Vec<f32> {
        let (g, config) = (grid(), GroundEstimateConfig::default());
        let mut lowest = LowestReturns::new(&g, &config, 0.0);
        for &p in points {
            lowest.add(p);
        }
        lowest.estimate(&g)
    }

    fn at(ground: &[f32], x: f32, y: f32) -> f32 {
        let g = grid();
        let (r, c) = g.cell_of(x, y).unwrap();
        ground[r * g.cols() + c]
    }

    #[test]
    fn a_tilted_ground_is_recovered_beyond_its_last_return_and_under_a_vehicle() {
        let slope = |x: f32, y: f32| 0.03 * x + 0.01 * y;
        let mut points = ground_returns(slope);
        // A 4 × 4 m block (a van, a hedge) at x 8…12 m, y −2…2 m: its returns, 0.6–1.8 m above
        // the ground, fill four whole coarse cells whose own ground returns are removed.
        points.retain(|p| !(8.0..12.0).contains(&p[0]) || !(-2.0..2.0).contains(&p[1]));
        for i in 0..16 {
            for j in 0..16 {
                let (x, y) = (8.0 + i as f32 * 0.25, -2.0 + j as f32 * 0.25);
                for k in 0..5 {
                    points.push([x, y, slope(x, y) + 0.6 + k as f32 * 0.3]);
                }
            }
        }
        let ground = estimate(&points);
        for (x, y) in [
            (5.0, 5.0),
            (-10.0, 3.0),
            (10.0, 0.0),
            (19.0, -19.0),
            (0.0, 0.0),
        ] {
            let error = at(&ground, x, y) - slope(x, y);
            assert!(error.abs() < 0.08, "ground at ({x}, {y}) off by {error} m");
        }
    }

    #[test]
    fn stray_returns_below_the_road_do_not_pull_it_down() {
        let mut points = ground_returns(|_, _| 0.0);
        points.push([10.1, 10.1, -2.5]);
        points.push([10.2, 10.2, -2.4]);
        let ground = estimate(&points);
        assert!(at(&ground, 10.1, 10.1).abs() < 0.02);
        assert!(at(&ground, 12.0, 12.0).abs() < 0.02);
    }

    #[test]
    fn without_returns_the_ground_is_the_default_everywhere() {
        let (g, config) = (grid(), GroundEstimateConfig::default());
        let lowest = LowestReturns::new(&g, &config, -0.25);
        let ground = lowest.estimate(&g);
        assert_eq!(ground.len(), g.rows() * g.cols());
        assert!(ground.iter().all(|&z| z == -0.25));
    }

    #[test]
    fn merged_cells_keep_the_three_lowest_of_both() {
        let (g, config) = (grid(), GroundEstimateConfig::default());
        let (mut a, mut b) = (
            LowestReturns::new(&g, &config, 0.0),
            LowestReturns::new(&g, &config, 0.0),
        );
        for z in [0.5, 0.1, 0.9] {
            a.add([5.0, 5.0, z]);
        }
        for z in [0.3, f32::NAN, 0.05, 7.0] {
            b.add([5.0, 5.0, z]);
        }
        let i = Coarse::of(&g, &config).cell(5.0, 5.0).unwrap();
        assert_eq!(a.merge(b).lowest[i], [0.05, 0.1, 0.3]);
    }

    #[test]
    fn invalid_settings_are_named() {
        let bad = |f: fn(&mut GroundEstimateConfig)| {
            let mut c = GroundEstimateConfig::default();
            f(&mut c);
            c.invalid().map(|(key, _, _)| key)
        };
        assert_eq!(bad(|_| ()), None);
        assert_eq!(bad(|c| c.cell_m = 0.0), Some("ground.cell_m"));
        assert_eq!(bad(|c| c.max_slope = f32::NAN), Some("ground.max_slope"));
        assert_eq!(bad(|c| c.max_offset_m = -1.0), Some("ground.max_offset_m"));
    }
}
