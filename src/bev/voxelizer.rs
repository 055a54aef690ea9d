//! Multi-sweep LiDAR voxelization into a BEV occupancy tensor (paper §III-A).
//!
//! "We define each LiDAR point feature to be 1, and compute the voxel feature by summing all
//! nearby point features weighted by their relative positions to the voxel center": each point
//! adds weight 1, split trilinearly over the 8 voxel centres around it, so sub-voxel position
//! survives quantization. Z is measured above the ground (the map's elevation is subtracted,
//! "to remove the variation caused by the ground slope"). Each sweep fills its own block of Z
//! channels, newest first ("concatenating their voxel representations along the Z axis"),
//! and the map's `road` and `lane` rasters follow as two more channels.
//! The detector reads the summed weights through ln(1 + v)
//! ([`BevBackboneConfig::log_input`](crate::model::bev_backbone::BevBackboneConfig)).
//!
//! Output layout: `[C, H, W]` row-major f32 with C = max_sweeps · z_bins (+ 2 map channels),
//! H and W as in [`BevGeometry`]. Channel `s · z_bins + k` is sweep `s` (0 = newest), Z bin `k`
//! (bin `k` covers `z_min_m + k·z_bin_m` … above ground).

use nalgebra::Isometry3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::ground::{GroundEstimateConfig, LowestReturns};
use super::BevGeometry;

/// Settings of the BEV input representation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VoxelizerConfig {
    /// Extent and resolution of the grid.
    pub grid: BevGeometry,
    /// Height range above the ground that is binned [m].
    pub z_min_m: f32,
    pub z_max_m: f32,
    /// Height of one Z bin [m].
    pub z_bin_m: f32,
    /// Sweeps the tensor has room for; missing (older) sweeps leave their channels at zero.
    pub max_sweeps: usize,
    /// Append the map's `road` and `lane` rasters as two channels.
    pub map_channels: bool,
    /// Ground height in `base_link` [m] assumed where the map has no elevation and no
    /// estimate is made; the ego's own cell in the estimate.
    pub default_ground_z_m: f32,
    /// The ground estimated from the returns where the map has no elevation
    /// ([`super::ground`]).
    pub ground: GroundEstimateConfig,
}

impl Default for VoxelizerConfig {
    fn default() -> Self {
        Self {
            grid: BevGeometry::default(),
            z_min_m: -0.5,
            z_max_m: 3.5,
            z_bin_m: 0.5,
            max_sweeps: 10,
            map_channels: true,
            default_ground_z_m: 0.0,
            ground: GroundEstimateConfig::default(),
        }
    }
}

/// A configuration value outside its valid range.
#[derive(Debug, Error, PartialEq)]
#[error("bev.{key} = {value} is invalid: expected {expected}")]
pub struct InvalidConfig {
    pub key: &'static str,
    pub value: String,
    pub expected: &'static str,
}

/// Largest tensor the voxelizer allocates (f32 elements, 1 GiB).
const MAX_ELEMENTS: usize = 1 << 28;

impl VoxelizerConfig {
    /// Checks every value, naming the first bad key and its valid range.
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        let g = &self.grid;
        let bad = |key, value: f32, expected| {
            Err(InvalidConfig {
                key,
                value: value.to_string(),
                expected,
            })
        };
        if !(g.resolution_m.is_finite() && g.resolution_m > 0.0 && g.resolution_m <= 10.0) {
            return bad(
                "grid.resolution_m",
                g.resolution_m,
                "a finite value in (0, 10] m",
            );
        }
        if !(g.x_min_m.is_finite()
            && g.x_max_m.is_finite()
            && g.x_max_m - g.x_min_m >= g.resolution_m)
        {
            return bad(
                "grid.x_max_m",
                g.x_max_m,
                "finite and at least one cell above x_min_m",
            );
        }
        if !(g.y_min_m.is_finite()
            && g.y_max_m.is_finite()
            && g.y_max_m - g.y_min_m >= g.resolution_m)
        {
            return bad(
                "grid.y_max_m",
                g.y_max_m,
                "finite and at least one cell above y_min_m",
            );
        }
        if !(self.z_bin_m.is_finite() && self.z_bin_m > 0.0) {
            return bad("z_bin_m", self.z_bin_m, "a finite value > 0 m");
        }
        if !(self.z_min_m.is_finite()
            && self.z_max_m.is_finite()
            && self.z_max_m - self.z_min_m >= self.z_bin_m)
        {
            return bad(
                "z_max_m",
                self.z_max_m,
                "finite and at least one bin above z_min_m",
            );
        }
        if !(1..=100).contains(&self.max_sweeps) {
            return bad(
                "max_sweeps",
                self.max_sweeps as f32,
                "an integer in [1, 100]",
            );
        }
        if !self.default_ground_z_m.is_finite() {
            return bad(
                "default_ground_z_m",
                self.default_ground_z_m,
                "a finite value in m",
            );
        }
        if let Some((key, value, expected)) = self.ground.invalid() {
            return bad(key, value, expected);
        }
        // Finer than the grid, the estimate's cells would outnumber the tensor's unbounded.
        if self.ground.cell_m < g.resolution_m {
            return bad(
                "ground.cell_m",
                self.ground.cell_m,
                "at least grid.resolution_m",
            );
        }
        let elements = g
            .rows()
            .checked_mul(g.cols())
            .and_then(|cells| self.channels().checked_mul(cells));
        if elements.is_none_or(|n| n > MAX_ELEMENTS) {
            return bad(
                "grid.resolution_m",
                g.resolution_m,
                "a grid of at most 2^28 elements in all channels",
            );
        }
        Ok(())
    }

    /// Number of Z bins per sweep.
    pub fn z_bins(&self) -> usize {
        ((self.z_max_m - self.z_min_m) / self.z_bin_m).round() as usize
    }

    /// Total channels C of the output tensor.
    pub fn channels(&self) -> usize {
        self.max_sweeps * self.z_bins() + if self.map_channels { 2 } else { 0 }
    }

    /// Index of the `road` channel (the `lane` channel follows), if map channels are on.
    pub fn road_channel(&self) -> Option<usize> {
        self.map_channels.then(|| self.max_sweeps * self.z_bins())
    }
}

/// One motion-compensated sweep: its points in the sensor frame and the transform that takes
/// them into the newest sweep's `base_link`.
#[derive(Debug, Clone, Copy)]
pub struct SweepInput<'a> {
    pub base_from_sensor: Isometry3<f64>,
    pub xyz_m: &'a [[f32; 3]],
}

/// Map rasters already resampled into the BEV grid (row-major, `rows · cols` each).
#[derive(Debug, Clone, Copy)]
pub struct MapChannels<'a> {
    pub road: &'a [f32],
    pub lane: &'a [f32],
    /// Ground height in `base_link` [m] at each cell centre; NaN where unknown.
    pub ground_z_m: &'a [f32],
}

/// A dense `[C, H, W]` f32 tensor in the layout described in the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct BevTensor {
    pub channels: usize,
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f32>,
}

impl BevTensor {
    /// One channel as a row-major `rows · cols` slice.
    pub fn channel(&self, c: usize) -> &[f32] {
        let plane = self.rows * self.cols;
        &self.data[c * plane..(c + 1) * plane]
    }

    /// The tensor on a burn device, shape `[C, H, W]` (the model's input).
    pub fn to_tensor(&self, device: &burn::tensor::Device) -> burn::tensor::Tensor<3> {
        let data =
            burn::tensor::TensorData::new(self.data.clone(), [self.channels, self.rows, self.cols]);
        burn::tensor::Tensor::from_data(data, device)
    }
}

/// Counts of what happened to the points of one voxelization.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VoxelizeStats {
    pub points_in: usize,
    /// Points inside the grid and the Z range.
    pub points_binned: usize,
    /// Sweeps beyond `max_sweeps` that were not used.
    pub sweeps_ignored: usize,
}

/// ⌊x⌋ of a finite `x` within `isize`. `f32::floor` is a libm call on baseline x86-64, four
/// per point here; a truncating cast and one compare give the same integer.
#[inline]
fn floor(x: f32) -> isize {
    let truncated = x as isize;
    if truncated as f32 > x {
        truncated - 1
    } else {
        truncated
    }
}

/// The sweep's points in the newest `base_link` [m]. An f32 transform: the points are f32
/// and metre-scale offsets keep full precision.
fn base_link_points<'a>(sweep: &SweepInput<'a>) -> impl Iterator<Item = [f32; 3]> + 'a {
    let m = sweep.base_from_sensor.to_homogeneous().cast::<f32>();
    sweep.xyz_m.iter().map(move |p| {
        [
            m[(0, 0)] * p[0] + m[(0, 1)] * p[1] + m[(0, 2)] * p[2] + m[(0, 3)],
            m[(1, 0)] * p[0] + m[(1, 1)] * p[1] + m[(1, 2)] * p[2] + m[(1, 3)],
            m[(2, 0)] * p[0] + m[(2, 1)] * p[1] + m[(2, 2)] * p[2] + m[(2, 3)],
        ]
    })
}

/// Turns motion-compensated sweeps and map rasters into the BEV input tensor.
#[derive(Debug, Clone)]
pub struct Voxelizer {
    config: VoxelizerConfig,
}

impl Voxelizer {
    pub fn new(config: VoxelizerConfig) -> Result<Self, InvalidConfig> {
        config.validate()?;
        Ok(Self { config })
    }

    pub fn config(&self) -> &VoxelizerConfig {
        &self.config
    }

    /// A zeroed tensor of the configured shape, to reuse across frames.
    pub fn new_tensor(&self) -> BevTensor {
        let g = &self.config.grid;
        let (channels, rows, cols) = (self.config.channels(), g.rows(), g.cols());
        BevTensor {
            channels,
            rows,
            cols,
            data: vec![0.0; channels * rows * cols],
        }
    }

    /// Fills `out` (from [`Voxelizer::new_tensor`]) from `sweeps` (newest first) and the map.
    /// Sweeps are voxelized in parallel, each into its own block of channels.
    pub fn voxelize(
        &self,
        sweeps: &[SweepInput<'_>],
        map: Option<MapChannels<'_>>,
        out: &mut BevTensor,
    ) -> VoxelizeStats {
        self.voxelize_keeping_returns(sweeps, map, out, None)
    }

    /// [`Self::voxelize`], and the newest sweep's binned returns kept in `newest_returns`
    /// (replaced): each `[x, y, height]`, x and y in `base_link` [m], the height above the
    /// ground that was subtracted [m]. What later stages fit boxes to ([`crate::box_fit`]).
    pub fn voxelize_keeping_returns(
        &self,
        sweeps: &[SweepInput<'_>],
        map: Option<MapChannels<'_>>,
        out: &mut BevTensor,
        newest_returns: Option<&mut Vec<[f32; 3]>>,
    ) -> VoxelizeStats {
        let cfg = &self.config;
        let (rows, cols, bins) = (cfg.grid.rows(), cfg.grid.cols(), cfg.z_bins());
        assert_eq!(
            (out.channels, out.rows, out.cols),
            (cfg.channels(), rows, cols),
            "BevTensor does not come from this voxelizer's new_tensor()"
        );
        let plane = rows * cols;
        let used = sweeps.len().min(cfg.max_sweeps);
        let mapped = map.map(|m| m.ground_z_m).filter(|g| g.len() == plane);
        let estimated = (cfg.ground.enabled
            && mapped.is_none_or(|g| g.iter().any(|z| !z.is_finite())))
        .then(|| self.estimate_ground(&sweeps[..used], mapped));
        let ground = estimated.as_deref().or(mapped);
        let (lidar, map_part) = out.data.split_at_mut(cfg.max_sweeps * bins * plane);
        let keep_newest = newest_returns.is_some();
        let splatted: Vec<(usize, Vec<[f32; 3]>)> = lidar
            .par_chunks_mut(bins * plane)
            .enumerate()
            .map(|(s, block)| {
                block.fill(0.0);
                let Some(sweep) = sweeps.get(s).filter(|_| s < used) else {
                    return (0, Vec::new());
                };
                let coordinates = self.splat_sweep(sweep, ground, block);
                let kept = if s == 0 && keep_newest {
                    coordinates
                        .iter()
                        .map(|&c| self.returned_point(c))
                        .collect()
                } else {
                    Vec::new()
                };
                (coordinates.len(), kept)
            })
            .collect();
        let binned = splatted.iter().map(|(count, _)| count).sum();
        if let Some(newest_returns) = newest_returns {
            *newest_returns = splatted
                .into_iter()
                .next()
                .map(|(_, kept)| kept)
                .unwrap_or_default();
        }
        if let Some(road) = cfg.road_channel() {
            debug_assert_eq!(road * plane, cfg.max_sweeps * bins * plane);
            let (road_out, lane_out) = map_part.split_at_mut(plane);
            match map.filter(|m| m.road.len() == plane && m.lane.len() == plane) {
                Some(m) => {
                    road_out.copy_from_slice(m.road);
                    lane_out.copy_from_slice(m.lane);
                }
                None => map_part.fill(0.0),
            }
        }
        VoxelizeStats {
            points_in: sweeps[..used].iter().map(|s| s.xyz_m.len()).sum(),
            points_binned: binned,
            sweeps_ignored: sweeps.len() - used,
        }
    }

    /// The ground in `base_link` [m] at every cell: the map's elevation where it has one, the
    /// estimate from the sweeps' returns elsewhere.
    fn estimate_ground(&self, sweeps: &[SweepInput<'_>], mapped: Option<&[f32]>) -> Vec<f32> {
        let cfg = &self.config;
        let fresh = || LowestReturns::new(&cfg.grid, &cfg.ground, cfg.default_ground_z_m);
        let lowest = sweeps
            .par_iter()
            .map(|sweep| {
                let mut lowest = fresh();
                base_link_points(sweep).for_each(|p| lowest.add(p));
                lowest
            })
            .reduce(fresh, LowestReturns::merge);
        let mut ground = lowest.estimate(&cfg.grid);
        if let Some(mapped) = mapped {
            for (estimate, &map_z) in ground.iter_mut().zip(mapped) {
                if map_z.is_finite() {
                    *estimate = map_z;
                }
            }
        }
        ground
    }

    /// `[x, y, height]` [m] of a point at continuous voxel coordinates.
    fn returned_point(&self, [u, v, w]: [f32; 3]) -> [f32; 3] {
        let g = &self.config.grid;
        [
            g.x_min_m + (u + 0.5) * g.resolution_m,
            g.y_min_m + (v + 0.5) * g.resolution_m,
            self.config.z_min_m + (w + 0.5) * self.config.z_bin_m,
        ]
    }

    /// Adds one sweep's points to its `[z_bins, H, W]` block; returns the continuous voxel
    /// coordinates of those binned, in row order.
    ///
    /// Points are first turned into continuous voxel coordinates and ordered by grid row
    /// (a counting sort), so the splatting walks the block row band by row band instead of
    /// jumping across megabytes per point: in scan order or random order alike, the eight
    /// writes of consecutive points hit cache lines already in use.
    fn splat_sweep(
        &self,
        sweep: &SweepInput<'_>,
        ground: Option<&[f32]>,
        block: &mut [f32],
    ) -> Vec<[f32; 3]> {
        let rows = self.config.grid.rows();
        let coordinates = self.voxel_coordinates(sweep, ground);
        // Bucket b holds points whose lower row is b − 1 (−1 for points in the first half row).
        let bucket = |c: &[f32; 3]| (floor(c[0]) + 1) as usize;
        let mut starts = vec![0usize; rows + 2];
        for c in &coordinates {
            starts[bucket(c)] += 1;
        }
        let mut next = 0;
        for start in &mut starts {
            let count = *start;
            *start = next;
            next += count;
        }
        let mut ordered = vec![[0.0f32; 3]; coordinates.len()];
        for c in &coordinates {
            let slot = &mut starts[bucket(c)];
            ordered[*slot] = *c;
            *slot += 1;
        }
        for &[u, v, w] in &ordered {
            self.splat(u, v, w, block);
        }
        ordered
    }

    /// Continuous voxel coordinates (row, column, Z bin; voxel centres at integers) of the
    /// sweep's points that fall inside the grid and the height range.
    fn voxel_coordinates(&self, sweep: &SweepInput<'_>, ground: Option<&[f32]>) -> Vec<[f32; 3]> {
        let cfg = &self.config;
        let g = &cfg.grid;
        let (rows, cols) = (g.rows(), g.cols());
        let inv_res = 1.0 / g.resolution_m;
        let inv_bin = 1.0 / cfg.z_bin_m;
        let mut out = Vec::with_capacity(sweep.xyz_m.len());
        for [x, y, z] in base_link_points(sweep) {
            let u = (x - g.x_min_m) * inv_res - 0.5;
            let v = (y - g.y_min_m) * inv_res - 0.5;
            if !(u >= -0.5 && v >= -0.5 && u < rows as f32 - 0.5 && v < cols as f32 - 0.5) {
                continue; // outside the grid (also catches NaN)
            }
            let cell = (u + 0.5) as usize * cols + (v + 0.5) as usize;
            let ground_z = ground
                .map(|gz| gz[cell])
                .filter(|z| z.is_finite())
                .unwrap_or(cfg.default_ground_z_m);
            let height = z - ground_z;
            if height >= cfg.z_min_m && height < cfg.z_max_m {
                out.push([u, v, (height - cfg.z_min_m) * inv_bin - 0.5]);
            }
        }
        out
    }

    /// Adds weight 1 at continuous voxel coordinates (`u`, `v`, `w`), split trilinearly over
    /// the up to 8 voxel centres around it that lie inside the block.
    fn splat(&self, u: f32, v: f32, w: f32, block: &mut [f32]) {
        let g = &self.config.grid;
        let (rows, cols, bins) = (
            g.rows() as isize,
            g.cols() as isize,
            self.config.z_bins() as isize,
        );
        let (r0, c0, k0) = (floor(u), floor(v), floor(w));
        let (fr, fc, fk) = (u - r0 as f32, v - c0 as f32, w - k0 as f32);
        for (k, wk) in [(k0, 1.0 - fk), (k0 + 1, fk)] {
            if k < 0 || k >= bins {
                continue;
            }
            for (r, wr) in [(r0, 1.0 - fr), (r0 + 1, fr)] {
                if r < 0 || r >= rows {
                    continue;
                }
                let row_base = ((k * rows + r) * cols) as usize;
                for (c, wc) in [(c0, 1.0 - fc), (c0 + 1, fc)] {
                    if c >= 0 && c < cols {
                        block[row_base + c as usize] += wk * wr * wc;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    /// A 4 × 4 grid of 1 m cells (x 0…4 m, y −2…2 m), 2 sweeps × 2 Z bins of 1 m, map on.
    pub(crate) fn small_config() -> VoxelizerConfig {
        VoxelizerConfig {
            grid: BevGeometry {
                x_min_m: 0.0,
                x_max_m: 4.0,
                y_min_m: -2.0,
                y_max_m: 2.0,
                resolution_m: 1.0,
            },
            z_min_m: 0.0,
            z_max_m: 2.0,
            z_bin_m: 1.0,
            max_sweeps: 2,
            map_channels: true,
            default_ground_z_m: 0.0,
            ground: GroundEstimateConfig {
                enabled: false,
                ..GroundEstimateConfig::default()
            },
        }
    }

    fn at(t: &BevTensor, c: usize, r: usize, col: usize) -> f32 {
        t.data[(c * t.rows + r) * t.cols + col]
    }

    #[test]
    fn floor_matches_f32_floor() {
        for x in [
            -0.5, -1e-9, -0.0, 0.0, 0.25, 1.0, 1.5, 255.999, 639.5, -1.0, -1.25,
        ] {
            assert_eq!(floor(x), x.floor() as isize, "{x}");
        }
    }

    #[test]
    fn point_at_a_voxel_centre_puts_all_weight_there() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        assert_eq!((out.channels, out.rows, out.cols), (6, 4, 4));
        let pts = [[2.5, 0.5, 1.5]]; // row 2, col 2, z bin 1
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &pts,
        };
        let stats = vox.voxelize(&[sweep], None, &mut out);
        assert_eq!(stats.points_binned, 1);
        assert_eq!(at(&out, 1, 2, 2), 1.0);
        assert_eq!(out.data.iter().sum::<f32>(), 1.0);
    }

    #[test]
    fn weights_split_trilinearly_and_sum_to_one() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        // 0.25 of the way from row 1's centre to row 2's, halfway between columns 1 and 2,
        // at the centre of z bin 0.
        let pts = [[1.75, 0.0, 0.5]];
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &pts,
        };
        vox.voxelize(&[sweep], None, &mut out);
        assert!((at(&out, 0, 1, 1) - 0.375).abs() < 1e-6);
        assert!((at(&out, 0, 1, 2) - 0.375).abs() < 1e-6);
        assert!((at(&out, 0, 2, 1) - 0.125).abs() < 1e-6);
        assert!((at(&out, 0, 2, 2) - 0.125).abs() < 1e-6);
        assert!((out.data.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn sweeps_fill_their_own_channel_blocks_after_the_transform() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let pts = [[0.0, 0.0, 0.5]];
        // The older sweep's sensor sits 2.5 m ahead and 0.5 m left, yawed 90°: its point lands at
        // (2.5, 0.5) in the newest base_link.
        let older = Isometry3::from_parts(
            Translation3::new(2.5, 0.5, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let sweeps = [
            SweepInput {
                base_from_sensor: Isometry3::translation(0.5, -1.5, 0.0),
                xyz_m: &pts,
            },
            SweepInput {
                base_from_sensor: older,
                xyz_m: &pts,
            },
        ];
        vox.voxelize(&sweeps, None, &mut out);
        assert!(
            (at(&out, 0, 0, 0) - 1.0).abs() < 1e-6,
            "newest sweep in channel 0"
        );
        assert!(
            (at(&out, 2, 2, 2) - 1.0).abs() < 1e-6,
            "older sweep in channel block 1"
        );
        assert!((out.data.iter().sum::<f32>() - 2.0).abs() < 1e-5);
    }

    #[test]
    fn ground_height_is_subtracted_and_map_channels_copied() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let plane = 16;
        let road: Vec<f32> = (0..plane).map(|i| i as f32 / 16.0).collect();
        let lane = vec![0.5; plane];
        let mut ground = vec![f32::NAN; plane];
        ground[2 * 4 + 2] = 1.0; // the cell of the point below is 1 m higher than base_link
        let map = MapChannels {
            road: &road,
            lane: &lane,
            ground_z_m: &ground,
        };
        let pts = [[2.5, 0.5, 1.5], [0.5, -1.5, 1.5]];
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &pts,
        };
        vox.voxelize(&[sweep], Some(map), &mut out);
        assert_eq!(
            at(&out, 0, 2, 2),
            1.0,
            "0.5 m above a ground at 1 m → bin 0"
        );
        assert_eq!(
            at(&out, 1, 0, 0),
            1.0,
            "no elevation there: default ground 0 → bin 1"
        );
        assert_eq!(out.channel(4), road.as_slice());
        assert_eq!(out.channel(5), lane.as_slice());
    }

    #[test]
    fn the_newest_sweeps_returns_are_kept_with_their_height_above_the_ground() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let (road, lane) = (vec![0.0; 16], vec![0.0; 16]);
        let mut ground = vec![f32::NAN; 16];
        ground[2 * 4 + 2] = 1.0;
        let map = MapChannels {
            road: &road,
            lane: &lane,
            ground_z_m: &ground,
        };
        let newest = [[2.5, 0.5, 1.5], [0.7, -1.2, 0.25], [9.0, 0.0, 0.5]];
        let older = [[1.5, 0.5, 0.5]];
        let sweeps = [&newest[..], &older[..]].map(|xyz_m| SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m,
        });
        let mut returns = vec![[7.0; 3]];
        vox.voxelize_keeping_returns(&sweeps, Some(map), &mut out, Some(&mut returns));
        returns.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let expected = [[0.7, -1.2, 0.25], [2.5, 0.5, 0.5]];
        assert_eq!(
            returns.len(),
            2,
            "outside the grid and older sweeps left out"
        );
        for (got, want) in returns.iter().zip(expected) {
            assert!(
                got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-5),
                "{got:?} != {want:?}: x, y in base_link and the height above the ground"
            );
        }
    }

    #[test]
    fn without_a_map_the_ground_is_estimated_from_the_returns() {
        // A road falling 5 % ahead, and one return 1.5 m above it at x 15.5 m, y 0.5 m (a cell
        // centre): 0.725 m above base_link, where the road itself is below the Z range.
        let rise = |x: f32| -0.05 * x;
        let mut points = Vec::new();
        for i in -36..=36 {
            for j in -36..=36 {
                let (x, y) = (i as f32 * 0.5, j as f32 * 0.5);
                if (3.0..18.0).contains(&x.hypot(y)) {
                    points.push([x, y, rise(x)]);
                }
            }
        }
        points.push([15.5, 0.5, rise(15.5) + 1.5]);
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &points,
        };
        let mut config = VoxelizerConfig {
            grid: BevGeometry {
                x_min_m: -20.0,
                x_max_m: 20.0,
                y_min_m: -20.0,
                y_max_m: 20.0,
                resolution_m: 1.0,
            },
            max_sweeps: 1,
            map_channels: false,
            ..small_config()
        };
        let cell = (35, 20); // row of x 15…16 m, column of y 0…1 m
        config.ground.enabled = true;
        let vox = Voxelizer::new(config.clone()).unwrap();
        let mut out = vox.new_tensor();
        vox.voxelize(&[sweep], None, &mut out);
        assert!(
            (at(&out, 1, cell.0, cell.1) - 1.0).abs() < 0.1,
            "1.5 m above the estimated road (within 10 cm) → bin 1's centre: {}",
            at(&out, 1, cell.0, cell.1)
        );
        config.ground.enabled = false;
        let vox = Voxelizer::new(config).unwrap();
        vox.voxelize(&[sweep], None, &mut out);
        assert!(
            (at(&out, 1, cell.0, cell.1) - 0.225).abs() < 1e-4,
            "a flat ground puts it 0.725 m up, 0.225 of the way into bin 1"
        );
    }

    #[test]
    fn points_outside_the_grid_or_height_range_or_not_finite_are_dropped() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let pts = [
            [-0.1, 0.0, 0.5],
            [4.0, 0.0, 0.5],
            [1.0, 2.0, 0.5],
            [1.0, 0.0, 2.0],
            [1.0, 0.0, -0.01],
            [f32::NAN, 0.0, 0.5],
        ];
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &pts,
        };
        let stats = vox.voxelize(&[sweep, sweep, sweep], None, &mut out);
        assert_eq!(stats.points_binned, 0);
        assert_eq!(stats.sweeps_ignored, 1);
        assert!(out.data.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn reused_tensor_is_cleared_between_frames() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let pts = [[2.5, 0.5, 1.5]];
        let sweep = SweepInput {
            base_from_sensor: Isometry3::identity(),
            xyz_m: &pts,
        };
        vox.voxelize(&[sweep, sweep], None, &mut out);
        vox.voxelize(&[sweep], None, &mut out);
        assert_eq!(out.data.iter().sum::<f32>(), 1.0);
    }

    #[test]
    fn invalid_configs_name_the_key() {
        let mut c = small_config();
        c.grid.resolution_m = 0.0;
        assert_eq!(Voxelizer::new(c).unwrap_err().key, "grid.resolution_m");
        let mut c = small_config();
        c.z_max_m = c.z_min_m;
        assert_eq!(Voxelizer::new(c).unwrap_err().key, "z_max_m");
        let mut c = small_config();
        c.grid.resolution_m = 0.001;
        c.grid.x_max_m = 1000.0;
        assert!(
            Voxelizer::new(c).is_err(),
            "absurd grids are refused before allocating"
        );
        let mut c = small_config();
        c.ground.cell_m = 0.5; // finer than the 1 m grid
        assert_eq!(Voxelizer::new(c).unwrap_err().key, "ground.cell_m");
        // A fuzzer finding (`ros_params`): rows × cols overflowed before the limit was checked.
        let mut c = small_config();
        c.grid.x_min_m = -3.77e18;
        c.grid.y_min_m = -3.77e18;
        assert_eq!(Voxelizer::new(c).unwrap_err().key, "grid.resolution_m");
    }

    #[test]
    fn converts_to_a_burn_tensor_of_the_same_shape_and_values() {
        let vox = Voxelizer::new(small_config()).unwrap();
        let mut out = vox.new_tensor();
        let pts = [[2.5, 0.5, 1.5]];
        vox.voxelize(
            &[SweepInput {
                base_from_sensor: Isometry3::identity(),
                xyz_m: &pts,
            }],
            None,
            &mut out,
        );
        let tensor = out.to_tensor(&burn::tensor::Device::flex());
        assert_eq!(tensor.dims(), [6, 4, 4]);
        assert_eq!(tensor.into_data().try_to_vec::<f32>().unwrap(), out.data);
    }
}
