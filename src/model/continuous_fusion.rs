//! Continuous fusion of image features into the BEV feature map (paper §III-B, after ContFuse,
//! Liang et al. 2018): "image features are first back-projected to BEV space according to the
//! existing LiDAR observation. At BEV locations with no LiDAR points, the image features are
//! interpolated from nearby occupied locations via an MLP. The image and BEV features are then
//! fused by element-wise addition."
//!
//! As in ContFuse, every feature cell gathers from its K nearest *occupied* cells (an occupied
//! cell finds itself first, at offset 0): each neighbour's point — the cell centre at the mean
//! height of the newest sweep's points in it — is projected through `camera_from_base` and the
//! camera intrinsics, the image feature map is sampled bilinearly there, and an MLP over
//! [feature, offset] gives the neighbour's contribution; contributions are summed. Cells with no
//! occupied neighbour within `max_neighbour_distance_m` (or none visible in a camera) get
//! nothing. The geometry (which cells, which pixels, which weights) depends only on the LiDAR
//! occupancy and the calibration, so it is computed on the CPU once per frame
//! ([`FusionGeometry`]); the sampling is a gather on the device (not `grid_sample_2d`, whose
//! gradient is wrong on wgpu).

use burn::config::Config;
use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Int, Tensor, TensorData};
use nalgebra::{Isometry3, Point3};
use thiserror::Error;

use super::feature_cell_centre;
use super::image_stream::IMAGE_FEATURE_STRIDE;
use crate::bev::{BevGeometry, BevTensor, VoxelizerConfig};
use crate::camera::CameraIntrinsics;

/// Most neighbours per cell and cameras per sample the geometry accepts.
const MAX_NEIGHBOURS: usize = 16;
pub const MAX_CAMERAS: usize = 16;
/// Largest neighbour search window radius [feature cells].
const MAX_SEARCH_RADIUS_CELLS: usize = 64;

/// Widths of the fusion MLP and the neighbour search.
#[derive(Config, Debug, PartialEq)]
pub struct ContinuousFusionConfig {
    /// Channels of the image feature map.
    pub image_channels: usize,
    /// Channels of the BEV feature map (the MLP's output).
    pub bev_channels: usize,
    #[config(default = 64)]
    pub hidden_channels: usize,
    /// Occupied cells each cell gathers from.
    #[config(default = 3)]
    pub neighbours: usize,
    /// Farthest an occupied cell may be from the cell it feeds [m] (BEV plane).
    #[config(default = 2.5)]
    pub max_neighbour_distance_m: f32,
}

/// The fusion MLP: [image feature, (dx, dy) / max distance, point height] → BEV feature.
#[derive(Module, Debug)]
pub struct ContinuousFusion {
    hidden: Linear,
    output: Linear,
}

impl ContinuousFusionConfig {
    pub fn init(&self, device: &Device) -> ContinuousFusion {
        ContinuousFusion {
            hidden: LinearConfig::new(self.image_channels + 3, self.hidden_channels).init(device),
            output: LinearConfig::new(self.hidden_channels, self.bev_channels).init(device),
        }
    }

    /// FLOPs of the MLP over `cells` feature cells (the gather is not counted).
    pub fn flops(&self, cells: usize) -> u64 {
        let per_neighbour = (self.image_channels + 3) * self.hidden_channels
            + self.hidden_channels * self.bev_channels;
        2 * (per_neighbour * self.neighbours * cells) as u64
    }

    /// Whether the widths and the search are usable.
    pub fn is_valid(&self) -> bool {
        self.image_channels > 0
            && self.bev_channels > 0
            && self.hidden_channels > 0
            && (1..=MAX_NEIGHBOURS).contains(&self.neighbours)
            && self.max_neighbour_distance_m.is_finite()
            && self.max_neighbour_distance_m > 0.0
    }
}

impl ContinuousFusion {
    /// `bev_features` `[B, C_b, H, W]` plus the image features fused in. `image_features`:
    /// `[N_images, C_i, H_i, W_i]`, the images of all samples in the order the geometry lists
    /// them. The MLP runs only on the cells the geometry fuses; the rest get zero.
    pub fn forward(
        &self,
        bev_features: Tensor<4>,
        image_features: Tensor<4>,
        geometry: &FusionTensors,
    ) -> Tensor<4> {
        let [batch, bev_channels, rows, cols] = bev_features.dims();
        let [images, channels, image_rows, image_cols] = image_features.dims();
        let [fused_cells, neighbours, _] = geometry.corner_weight.dims();
        let device = bev_features.device();
        let pixels = image_features
            .permute([0, 2, 3, 1]) // [N_images, H_i, W_i, C_i]
            .reshape([images * image_rows * image_cols, channels]);
        let corners = pixels
            .select(0, geometry.corner_index.clone()) // [M·K·4, C_i]
            .reshape([fused_cells, neighbours, 4, channels]);
        let sampled = (corners * geometry.corner_weight.clone().unsqueeze_dim::<4>(3))
            .sum_dim(2) // [M, K, 1, C_i]
            .reshape([fused_cells, neighbours, channels]);
        let input = Tensor::cat(vec![sampled, geometry.offsets.clone()], 2); // [M, K, C_i + 3]
        let contribution = self.output.forward(relu(self.hidden.forward(input))); // [M, K, C_b]
        let per_cell = (contribution * geometry.valid.clone())
            .sum_dim(1) // [M, 1, C_b]
            .reshape([fused_cells, bev_channels]);
        let with_zero_row =
            Tensor::cat(vec![per_cell, Tensor::zeros([1, bev_channels], &device)], 0); // [M + 1, C_b]
        let fused = with_zero_row
            .select(0, geometry.row_of_cell.clone()) // [B·H·W, C_b]
            .reshape([batch, rows, cols, bev_channels])
            .permute([0, 3, 1, 2]); // [B, C_b, H, W]
        bev_features + fused
    }

    /// This fusion with its output layer zeroed, so that it adds nothing until trained: a
    /// camera stream added to trained LiDAR + map weights then starts from exactly their
    /// detections, and training moves away from them only where the images help (the "zero
    /// convolution" of ControlNet, Zhang et al. 2023). The gradient still reaches the output
    /// layer (through the hidden activations) and, after its first step, the rest.
    pub fn with_zero_output(self) -> Self {
        // A fresh tensor is a constant to autodiff: keep the parameter tracked as it was.
        fn zeroed<const D: usize>(tensor: Tensor<D>) -> Tensor<D> {
            let tracked = tensor.is_require_grad();
            tensor.zeros_like().set_require_grad(tracked)
        }
        let output = Linear {
            weight: self.output.weight.map(zeroed),
            bias: self.output.bias.map(|b| b.map(zeroed)),
        };
        Self { output, ..self }
    }
}

/// One camera of a sample: its calibration and where it sits.
#[derive(Debug, Clone, Copy)]
pub struct CameraView<'a> {
    pub intrinsics: &'a CameraIntrinsics,
    /// Maps points in `base_link` to the camera's optical frame.
    pub camera_from_base: Isometry3<f64>,
}

/// What the fusion needs from one sample: where its points are and which cameras see them.
#[derive(Debug, Clone, Copy)]
pub struct FusionSample<'a> {
    /// Per feature cell (row-major, `rows · cols` of the feature map): the mean height of the
    /// cell's points in `base_link` [m], `None` where empty (see [`occupied_cell_heights`]).
    pub cell_heights_m: &'a [Option<f32>],
    /// The sample's cameras, in the order of its images in the image batch.
    pub cameras: &'a [CameraView<'a>],
}

/// A sample or calibration the fusion geometry cannot use.
#[derive(Debug, Error, PartialEq)]
pub enum FusionError {
    #[error(
        "sample {sample}: {actual} cell heights, the {rows}×{cols} feature map needs {expected}"
    )]
    CellCount {
        sample: usize,
        rows: usize,
        cols: usize,
        expected: usize,
        actual: usize,
    },
    #[error("sample {sample} has {count} cameras (at most {MAX_CAMERAS} supported)")]
    CameraCount { sample: usize, count: usize },
    #[error(
        "sample {sample}, camera {camera}: calibrated for {calibrated:?} px, images are {image:?} px"
    )]
    ImageSize {
        sample: usize,
        camera: usize,
        calibrated: [usize; 2],
        image: [usize; 2],
    },
    #[error("sample {sample}: cell height {value} is not finite")]
    NonFiniteHeight { sample: usize, value: f32 },
    #[error("image batch {actual:?} is not the {expected:?} the fusion geometry was built for")]
    ImageBatch {
        expected: [usize; 4],
        actual: [usize; 4],
    },
    #[error("the {rows}×{cols} BEV grid is not a multiple of stride {stride}")]
    Stride {
        rows: usize,
        cols: usize,
        stride: usize,
    },
    #[error("invalid fusion config {0:?}")]
    Config(ContinuousFusionConfig),
    #[error(
        "BEV tensor {actual:?} does not match the voxelizer's {expected:?} or stride {stride}"
    )]
    BevShape {
        actual: [usize; 3],
        expected: [usize; 3],
        stride: usize,
    },
}

/// Per feature cell (`stride` × `stride` BEV cells, row-major), the mean height in `base_link`
/// [m] of the newest sweep's points: the occupancy-weighted mean of its Z-bin centres above
/// the ground plus `default_ground_z_m` (the ground the voxelizer subtracted, the map's or its
/// estimate, is not kept in the tensor),
/// `None` where the newest sweep has no point.
pub fn occupied_cell_heights(
    bev: &BevTensor,
    voxelizer: &VoxelizerConfig,
    stride: usize,
) -> Result<Vec<Option<f32>>, FusionError> {
    let grid = &voxelizer.grid;
    let expected = [voxelizer.channels(), grid.rows(), grid.cols()];
    let actual = [bev.channels, bev.rows, bev.cols];
    if actual != expected
        || stride == 0
        || !bev.rows.is_multiple_of(stride)
        || !bev.cols.is_multiple_of(stride)
    {
        return Err(FusionError::BevShape {
            actual,
            expected,
            stride,
        });
    }
    let (rows, cols) = (bev.rows / stride, bev.cols / stride);
    let mut weight = vec![0.0f32; rows * cols];
    let mut weighted_height = vec![0.0f32; rows * cols];
    for k in 0..voxelizer.z_bins() {
        let height_m = voxelizer.z_min_m + (k as f32 + 0.5) * voxelizer.z_bin_m;
        for (r, row) in bev.channel(k).chunks_exact(bev.cols).enumerate() {
            let out_row = r / stride * cols;
            for (c, &value) in row.iter().enumerate() {
                weight[out_row + c / stride] += value;
                weighted_height[out_row + c / stride] += value * height_m;
            }
        }
    }
    Ok(weight
        .iter()
        .zip(&weighted_height)
        .map(|(&w, &wh)| (w > 0.0).then(|| voxelizer.default_ground_z_m + wh / w))
        .collect())
}

/// The gather plan of one batch, on the CPU. Only the (sample, cell) pairs with a neighbour
/// seen by a camera are *fused* (with a front camera, a fraction of the grid); for each, K
/// neighbour slots of four corner indices into the flattened image features, their bilinear
/// weights, the offset input of the MLP, and whether the neighbour exists.
#[derive(Debug, Clone, PartialEq)]
pub struct FusionGeometry {
    batch: usize,
    /// Images of the whole batch, and their size [px].
    images: usize,
    image_hw: [usize; 2],
    cells: usize,
    neighbours: usize,
    /// `[B·N]`: each (sample, cell)'s row among the fused cells, or the number of fused cells
    /// M (a row of zeros) for one that gets nothing.
    row_of_cell: Vec<i64>,
    /// `[M·K·4]` rows of the `[N_images·H_i·W_i, C_i]` image pixel matrix.
    corner_index: Vec<i64>,
    /// `[M, K, 4]`.
    corner_weight: Vec<f32>,
    /// `[M, K, 3]`: dx, dy to the neighbour's centre over the search distance, and the
    /// height of the neighbour's point in `base_link` [m].
    offsets: Vec<f32>,
    /// `[M, K, 1]`: 1 for a neighbour that exists and is seen by a camera.
    valid: Vec<f32>,
}

/// [`FusionGeometry`] on a device, ready for [`ContinuousFusion::forward`].
#[derive(Debug, Clone)]
pub struct FusionTensors {
    batch: usize,
    cells: usize,
    images: usize,
    image_hw: [usize; 2],
    row_of_cell: Tensor<1, Int>,
    corner_index: Tensor<1, Int>,
    corner_weight: Tensor<3>,
    offsets: Tensor<3>,
    valid: Tensor<3>,
}

impl FusionTensors {
    /// Samples the plan is for.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Feature cells per sample the plan is for.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// Checks that `images` is the `[N_images, 3, H, W]` batch the plan was made for.
    pub fn check_images(&self, images: &Tensor<4>) -> Result<(), FusionError> {
        let expected = [self.images, 3, self.image_hw[0], self.image_hw[1]];
        let actual = images.dims();
        if actual != expected {
            return Err(FusionError::ImageBatch { expected, actual });
        }
        Ok(())
    }
}

/// An occupied cell visible in a camera: where to sample and where it is.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    /// Rows of the four bilinear corners in the flattened image pixel matrix, and their weights.
    corners: [i64; 4],
    weights: [f32; 4],
    height_m: f32,
}

impl FusionGeometry {
    /// Plans the gather for `samples` over a BEV feature map at `stride` in `grid`, with
    /// images of `image_hw` pixels (all images of the batch share one size).
    pub fn build(
        config: &ContinuousFusionConfig,
        grid: &BevGeometry,
        stride: usize,
        image_hw: [usize; 2],
        samples: &[FusionSample<'_>],
    ) -> Result<Self, FusionError> {
        if !config.is_valid() {
            return Err(FusionError::Config(config.clone()));
        }
        let (grid_rows, grid_cols) = (grid.rows(), grid.cols());
        if stride == 0 || !grid_rows.is_multiple_of(stride) || !grid_cols.is_multiple_of(stride) {
            return Err(FusionError::Stride {
                rows: grid_rows,
                cols: grid_cols,
                stride,
            });
        }
        let (rows, cols) = (grid_rows / stride, grid_cols / stride);
        let cells = rows * cols;
        let cell_m = stride as f32 * grid.resolution_m;
        let radius_cells = ((config.max_neighbour_distance_m / cell_m).ceil() as usize)
            .min(MAX_SEARCH_RADIUS_CELLS);
        let k = config.neighbours;
        let feature_hw = image_hw.map(|n| n.div_ceil(IMAGE_FEATURE_STRIDE));
        let pixels_per_image = (feature_hw[0] * feature_hw[1]) as i64;
        let mut out = Self {
            batch: samples.len(),
            images: samples.iter().map(|s| s.cameras.len()).sum(),
            image_hw,
            cells,
            neighbours: k,
            row_of_cell: Vec::with_capacity(samples.len() * cells),
            corner_index: Vec::new(),
            corner_weight: Vec::new(),
            offsets: Vec::new(),
            valid: Vec::new(),
        };
        let mut fused_cells = 0i64;
        let mut first_image = 0i64;
        for (s, sample) in samples.iter().enumerate() {
            check_sample(s, sample, rows, cols, image_hw)?;
            let anchors: Vec<Option<Anchor>> = (0..cells)
                .map(|cell| {
                    let height_m = sample.cell_heights_m[cell]?;
                    let (x_m, y_m) = feature_cell_centre(grid, stride, cell / cols, cell % cols);
                    let point = Point3::new(f64::from(x_m), f64::from(y_m), f64::from(height_m));
                    sample.cameras.iter().enumerate().find_map(|(i, camera)| {
                        let uv = camera
                            .intrinsics
                            .project_raw(&(camera.camera_from_base * point))?;
                        let first_pixel = (first_image + i as i64) * pixels_per_image;
                        let (corners, weights) = bilinear(uv.x, uv.y, feature_hw, first_pixel);
                        Some(Anchor {
                            corners,
                            weights,
                            height_m,
                        })
                    })
                })
                .collect();
            first_image += sample.cameras.len() as i64;
            let mut candidates = Vec::new();
            for cell in 0..cells {
                let (r, c) = (cell / cols, cell % cols);
                candidates.clear();
                let (r0, r1) = (
                    r.saturating_sub(radius_cells),
                    (r + radius_cells).min(rows - 1),
                );
                let (c0, c1) = (
                    c.saturating_sub(radius_cells),
                    (c + radius_cells).min(cols - 1),
                );
                for nr in r0..=r1 {
                    for nc in c0..=c1 {
                        if let Some(anchor) = anchors[nr * cols + nc] {
                            let (dr, dc) = (nr as f32 - r as f32, nc as f32 - c as f32);
                            let dist_m = dr.hypot(dc) * cell_m;
                            if dist_m <= config.max_neighbour_distance_m {
                                candidates.push((dist_m, dr * cell_m, dc * cell_m, anchor));
                            }
                        }
                    }
                }
                if candidates.is_empty() {
                    out.row_of_cell.push(-1); // the zero row, numbered once M is known
                    continue;
                }
                out.row_of_cell.push(fused_cells);
                fused_cells += 1;
                candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
                for j in 0..k {
                    match candidates.get(j) {
                        Some(&(_, dx_m, dy_m, anchor)) => {
                            out.corner_index.extend(anchor.corners);
                            out.corner_weight.extend(anchor.weights);
                            let scale = config.max_neighbour_distance_m;
                            out.offsets
                                .extend([dx_m / scale, dy_m / scale, anchor.height_m]);
                            out.valid.push(1.0);
                        }
                        None => {
                            out.corner_index.extend([0; 4]);
                            out.corner_weight.extend([0.0; 4]);
                            out.offsets.extend([0.0; 3]);
                            out.valid.push(0.0);
                        }
                    }
                }
            }
        }
        for row in &mut out.row_of_cell {
            if *row < 0 {
                *row = fused_cells;
            }
        }
        Ok(out)
    }

    /// (sample, cell) pairs that gather from an image: the rows the MLP runs on.
    pub fn fused_cells(&self) -> usize {
        self.valid.len() / self.neighbours
    }

    pub fn to_tensors(&self, device: &Device) -> FusionTensors {
        let (m, k) = (self.fused_cells(), self.neighbours);
        let float = |data: &[f32], last: usize| {
            Tensor::from_data(TensorData::new(data.to_vec(), [m, k, last]), device)
        };
        let int =
            |data: &[i64]| Tensor::from_data(TensorData::new(data.to_vec(), [data.len()]), device);
        FusionTensors {
            batch: self.batch,
            cells: self.cells,
            images: self.images,
            image_hw: self.image_hw,
            row_of_cell: int(&self.row_of_cell),
            corner_index: int(&self.corner_index),
            corner_weight: float(&self.corner_weight, 4),
            offsets: float(&self.offsets, 3),
            valid: float(&self.valid, 1),
        }
    }
}

fn check_sample(
    s: usize,
    sample: &FusionSample<'_>,
    rows: usize,
    cols: usize,
    image_hw: [usize; 2],
) -> Result<(), FusionError> {
    if sample.cell_heights_m.len() != rows * cols {
        return Err(FusionError::CellCount {
            sample: s,
            rows,
            cols,
            expected: rows * cols,
            actual: sample.cell_heights_m.len(),
        });
    }
    if let Some(&value) = sample
        .cell_heights_m
        .iter()
        .flatten()
        .find(|h| !h.is_finite())
    {
        return Err(FusionError::NonFiniteHeight { sample: s, value });
    }
    if sample.cameras.len() > MAX_CAMERAS {
        return Err(FusionError::CameraCount {
            sample: s,
            count: sample.cameras.len(),
        });
    }
    for (i, camera) in sample.cameras.iter().enumerate() {
        let calibrated = [
            camera.intrinsics.height_px() as usize,
            camera.intrinsics.width_px() as usize,
        ];
        if calibrated != image_hw {
            return Err(FusionError::ImageSize {
                sample: s,
                camera: i,
                calibrated,
                image: image_hw,
            });
        }
    }
    Ok(())
}

/// Bilinear corners (rows of the flattened pixel matrix, offset by `first_pixel`) and weights
/// for image pixel (`u`, `v`) on a feature map of `feature_hw` at [`IMAGE_FEATURE_STRIDE`].
/// Pixel centres sit at integers, so feature pixel j's centre is image pixel 4j + 1.5; corners
/// beyond the border repeat the border.
fn bilinear(u: f64, v: f64, feature_hw: [usize; 2], first_pixel: i64) -> ([i64; 4], [f32; 4]) {
    let s = IMAGE_FEATURE_STRIDE as f64;
    let (fx, fy) = ((u + 0.5) / s - 0.5, (v + 0.5) / s - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (wx, wy) = ((fx - x0) as f32, (fy - y0) as f32);
    let clamp = |i: f64, n: usize| (i.max(0.0) as i64).min(n as i64 - 1);
    let (xa, xb) = (clamp(x0, feature_hw[1]), clamp(x0 + 1.0, feature_hw[1]));
    let (ya, yb) = (clamp(y0, feature_hw[0]), clamp(y0 + 1.0, feature_hw[0]));
    let at = |y: i64, x: i64| first_pixel + y * feature_hw[1] as i64 + x;
    (
        [at(ya, xa), at(ya, xb), at(yb, xa), at(yb, xb)],
        [
            (1.0 - wx) * (1.0 - wy),
            wx * (1.0 - wy),
            (1.0 - wx) * wy,
            wx * wy,
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

    /// 40 × 40 px pinhole camera, f = 20 px, at the base_link origin looking along +x.
    fn camera() -> (CameraIntrinsics, Isometry3<f64>) {
        let optical_from_base = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            optical_from_base,
        ));
        let camera_from_base =
            Isometry3::from_parts(Translation3::from(Vector3::zeros()), rotation);
        let intrinsics =
            CameraIntrinsics::pinhole("camera", [40, 40], [20.0, 20.0], [19.5, 19.5]).unwrap();
        (intrinsics, camera_from_base)
    }

    #[test]
    fn occupied_cells_sample_themselves_and_far_cells_get_nothing() {
        // x ∈ [0, 8), y ∈ [−4, 4) at 1 m, stride 1: 8 × 8 cells.
        let grid = BevGeometry {
            x_min_m: 0.0,
            x_max_m: 8.0,
            y_min_m: -4.0,
            y_max_m: 4.0,
            resolution_m: 1.0,
        };
        let mut heights = vec![None; 64];
        heights[5 * 8 + 4] = Some(0.5); // centre (5.5, 0.5)
        let (intrinsics, camera_from_base) = camera();
        let cameras = [CameraView {
            intrinsics: &intrinsics,
            camera_from_base,
        }];
        let sample = FusionSample {
            cell_heights_m: &heights,
            cameras: &cameras,
        };
        let config = ContinuousFusionConfig::new(4, 4)
            .with_neighbours(2)
            .with_max_neighbour_distance_m(1.5);
        let g = FusionGeometry::build(&config, &grid, 1, [40, 40], &[sample]).unwrap();
        // The occupied cell and its 8 neighbours within 1.5 m are fused, one valid slot each,
        // in cell order: (4, 3), (4, 4), (4, 5), (5, 3), (5, 4), …
        assert_eq!(g.fused_cells(), 9);
        assert_eq!(g.valid.iter().sum::<f32>(), 9.0);
        let row = |cell: usize| g.row_of_cell[cell] as usize;
        let own = row(5 * 8 + 4);
        assert_eq!(own, 4);
        // (5.5, 0.5, 0.5) → optical (−0.5, −0.5, 5.5) → pixel (19.5 − 20/11, 19.5 − 20/11).
        let uv = 19.5 - 20.0 / 11.0;
        let (corners, weights) = bilinear(uv, uv, [10, 10], 0);
        assert_eq!(&g.corner_index[own * 2 * 4..][..4], &corners);
        assert_eq!(&g.corner_weight[own * 2 * 4..][..4], &weights);
        assert_eq!(&g.offsets[own * 2 * 3..][..3], &[0.0, 0.0, 0.5]);
        // Cell (6, 5), the last fused, gathers from (5, 4): dx = −1 m, dy = −1 m, over 1.5 m.
        let corner = row(6 * 8 + 5);
        assert_eq!(corner, 8);
        assert_eq!(
            &g.offsets[corner * 2 * 3..][..3],
            &[-1.0 / 1.5, -1.0 / 1.5, 0.5]
        );
        assert_eq!(g.valid[corner * 2 + 1], 0.0);
        // A far cell gets the zero row after the fused ones.
        assert_eq!(row(0), 9);
        assert_eq!(g.row_of_cell.iter().filter(|&&r| r == 9).count(), 64 - 9);

        let short = FusionSample {
            cell_heights_m: &heights[..10],
            cameras: &cameras,
        };
        assert!(matches!(
            FusionGeometry::build(&config, &grid, 1, [40, 40], &[short]),
            Err(FusionError::CellCount { actual: 10, .. })
        ));
        assert!(matches!(
            FusionGeometry::build(&config, &grid, 1, [40, 30], &[sample]),
            Err(FusionError::ImageSize { .. })
        ));
        // A sample whose camera is missing (camera dropout in a batch): nothing to gather.
        let blind = FusionSample {
            cell_heights_m: &heights,
            cameras: &[],
        };
        let geometry = FusionGeometry::build(&config, &grid, 1, [40, 40], &[blind]).unwrap();
        assert_eq!(geometry.fused_cells(), 0);
        let crowd = vec![sample.cameras[0]; MAX_CAMERAS + 1];
        let crowded = FusionSample {
            cameras: &crowd,
            ..blind
        };
        assert!(matches!(
            FusionGeometry::build(&config, &grid, 1, [40, 40], &[crowded]),
            Err(FusionError::CameraCount { count: 17, .. })
        ));
    }

    #[test]
    fn fused_features_change_only_where_a_neighbour_is_seen() {
        let device = Device::flex();
        // Two cells; only cell 0 is fused, from pixel 3 of a 2 × 2 feature map.
        let geometry = FusionGeometry {
            batch: 1,
            images: 1,
            image_hw: [8, 8],
            cells: 2,
            neighbours: 1,
            row_of_cell: vec![0, 1],
            corner_index: vec![3, 3, 3, 3],
            corner_weight: vec![0.25; 4],
            offsets: vec![0.0; 3],
            valid: vec![1.0],
        };
        let fusion = ContinuousFusionConfig::new(2, 3).init(&device);
        let bev = Tensor::<4>::ones([1, 3, 1, 2], &device);
        let image = Tensor::<4>::ones([1, 2, 2, 2], &device);
        let tensors = geometry.to_tensors(&device);
        let out = fusion.forward(bev.clone(), image.clone(), &tensors);
        assert_eq!(out.dims(), [1, 3, 1, 2]);
        let values = out.into_data().try_to_vec::<f32>().unwrap();
        // Cell 1 (channels at odd positions) keeps its BEV feature exactly.
        assert_eq!([values[1], values[3], values[5]], [1.0; 3]);
        assert!([values[0], values[2], values[4]] != [1.0; 3]);
        // With its output zeroed the fusion adds nothing anywhere.
        let zeroed = fusion.with_zero_output().forward(bev, image, &tensors);
        assert_eq!(zeroed.into_data().try_to_vec::<f32>().unwrap(), [1.0; 6]);

        // In training the zeroed output layer still gets a gradient, so the camera can learn.
        let train = device.clone().autodiff();
        let fusion = ContinuousFusionConfig::new(2, 3)
            .init(&train)
            .with_zero_output();
        let bev = Tensor::<4>::ones([1, 3, 1, 2], &train);
        let image = Tensor::<4>::ones([1, 2, 2, 2], &train);
        let grads = fusion
            .forward(bev, image, &geometry.to_tensors(&train))
            .sum()
            .backward();
        let gradient = fusion.output.weight.grad(&grads).expect("a gradient");
        let gradient = gradient.into_data().try_to_vec::<f32>().unwrap();
        assert!(gradient.iter().any(|&g| g != 0.0), "{gradient:?}");
    }

    #[test]
    fn cell_heights_are_occupancy_weighted_bin_centres() {
        let voxelizer = VoxelizerConfig {
            grid: BevGeometry {
                x_min_m: 0.0,
                x_max_m: 2.0,
                y_min_m: 0.0,
                y_max_m: 2.0,
                resolution_m: 1.0,
            },
            max_sweeps: 1,
            map_channels: false,
            default_ground_z_m: -1.0,
            ..VoxelizerConfig::default()
        };
        let mut data = vec![0.0; voxelizer.channels() * 4];
        // Cell (0, 1): 1 in bin 2 (centre 0.75 m) and 3 in bin 4 (1.75 m) → 1.5 m above the
        // ground, at −1 m: 0.5 m.
        data[2 * 4 + 1] = 1.0;
        data[4 * 4 + 1] = 3.0;
        let bev = BevTensor {
            channels: voxelizer.channels(),
            rows: 2,
            cols: 2,
            data,
        };
        let heights = occupied_cell_heights(&bev, &voxelizer, 1).unwrap();
        assert_eq!(heights, [None, Some(0.5), None, None]);
        assert_eq!(
            occupied_cell_heights(&bev, &voxelizer, 2).unwrap(),
            [Some(0.5)]
        );
        assert!(occupied_cell_heights(&bev, &voxelizer, 3).is_err());
    }

    #[test]
    fn bilinear_weights_and_corners_by_hand() {
        // Feature map 3 × 5. Pixel (u, v) = (5.5, 2.5) → feature (1.0, 0.25): corners
        // (row 0, col 1), (0, 2), (1, 1), (1, 2) with weights 0.75, 0, 0.25, 0.
        let (corners, weights) = bilinear(5.5, 2.5, [3, 5], 100);
        assert_eq!(corners, [101, 102, 106, 107]);
        assert_eq!(weights, [0.75, 0.0, 0.25, 0.0]);
        // Top-left image corner → feature (−0.375, −0.375): border replicated.
        let (corners, weights) = bilinear(-0.5, -0.5, [3, 5], 0);
        assert_eq!(corners, [0, 0, 0, 0]);
        assert!((weights.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }
}
