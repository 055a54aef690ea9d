//! Dense detection targets from ground-truth labels (paper §III-E): "we use the distance between
//! BEV voxels and their closest ground-truth box center to determine positive and negative
//! samples. Samples whose distance is smaller than a threshold are considered as positive, and
//! negative otherwise." A positive feature cell regresses the box of its closest label.
//!
//! Data preparation, on the CPU: a loop over each label's neighbourhood of cells.

use burn::config::Config;
use burn::tensor::{Device, Tensor, TensorData};
use thiserror::Error;

use super::detection::encode_box;
use super::feature_cell_centre;
use super::labels::ActorLabel;
use crate::bev::BevGeometry;

/// Box regression targets per cell: dx, dy, ln w, ln l, sin 2θ, cos 2θ, cls_θ.
pub const BOX_TARGETS: usize = 7;
/// Most labels one sample may hold.
pub const MAX_LABELS_PER_SAMPLE: usize = 4096;

#[derive(Config, Debug, PartialEq)]
pub struct TargetConfig {
    /// A feature cell whose centre is closer than this to a label's centre is positive [m].
    #[config(default = 1.0)]
    pub positive_radius_m: f32,
}

/// Labels or settings targets cannot be built from.
#[derive(Debug, Error, PartialEq)]
pub enum TargetError {
    #[error("sample {sample} has {count} labels, more than {MAX_LABELS_PER_SAMPLE}")]
    TooManyLabels { sample: usize, count: usize },
    #[error("sample {sample}, label {label}: box {bbox} is not finite with positive size")]
    BadBox {
        sample: usize,
        label: usize,
        bbox: String,
    },
    #[error("positive_radius_m = {0} must be finite and positive")]
    Radius(f32),
    #[error("the {rows}×{cols} BEV grid is not a multiple of stride {stride}")]
    Stride {
        rows: usize,
        cols: usize,
        stride: usize,
    },
}

/// The feature cells (row, col) of an `[rows, cols]` feature map at `stride` over `grid` whose
/// centres lie closer than `radius_m` to `centre_m`, with that distance [m]: the cells a label
/// centred there makes positive.
pub(crate) fn cells_within(
    grid: &BevGeometry,
    stride: usize,
    [rows, cols]: [usize; 2],
    centre_m: (f32, f32),
    radius_m: f32,
) -> impl Iterator<Item = (usize, usize, f32)> + '_ {
    let cell_m = stride as f32 * grid.resolution_m;
    // Cells whose centres can be within the radius.
    let span = move |centre_m: f32, min_m: f32, n: usize| {
        let first = ((centre_m - radius_m - min_m) / cell_m - 0.5).ceil();
        let last = ((centre_m + radius_m - min_m) / cell_m - 0.5).floor();
        let clamp = |v: f32| v.clamp(0.0, n as f32) as usize;
        clamp(first)..clamp(last + 1.0)
    };
    let (x_m, y_m) = centre_m;
    span(x_m, grid.x_min_m, rows)
        .flat_map(move |r| span(y_m, grid.y_min_m, cols).map(move |c| (r, c)))
        .filter_map(move |(r, c)| {
            let (x, y) = feature_cell_centre(grid, stride, r, c);
            let d = (x - x_m).hypot(y - y_m);
            (d < radius_m).then_some((r, c, d))
        })
}

/// Dense targets of a batch on the feature map, host side.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionTargets {
    batch: usize,
    rows: usize,
    cols: usize,
    /// `[B, 1, H, W]`: 1 at positive cells.
    positive: Vec<f32>,
    /// `[B, 7, H, W]`: the box of the closest label at positives, 0 elsewhere.
    boxes: Vec<f32>,
    positives: usize,
}

/// [`DetectionTargets`] on a device, for [`super::detection_loss`].
#[derive(Debug, Clone)]
pub struct TargetTensors {
    /// `[B, 1, H, W]`, 1 at positives.
    pub positive: Tensor<4>,
    /// `[B, 7, H, W]`.
    pub boxes: Tensor<4>,
    /// Number of positive cells in the batch.
    pub positives: usize,
}

impl DetectionTargets {
    /// Targets of `labels` (one list per sample) on the feature map at `stride` over `grid`.
    pub fn build(
        labels: &[Vec<ActorLabel>],
        grid: &BevGeometry,
        stride: usize,
        config: &TargetConfig,
    ) -> Result<Self, TargetError> {
        let radius_m = config.positive_radius_m;
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(TargetError::Radius(radius_m));
        }
        let (grid_rows, grid_cols) = (grid.rows(), grid.cols());
        if stride == 0 || grid_rows % stride != 0 || grid_cols % stride != 0 {
            return Err(TargetError::Stride {
                rows: grid_rows,
                cols: grid_cols,
                stride,
            });
        }
        let (rows, cols) = (grid_rows / stride, grid_cols / stride);
        let plane = rows * cols;
        let mut targets = Self {
            batch: labels.len(),
            rows,
            cols,
            positive: vec![0.0; labels.len() * plane],
            boxes: vec![0.0; labels.len() * BOX_TARGETS * plane],
            positives: 0,
        };
        for (s, sample) in labels.iter().enumerate() {
            if sample.len() > MAX_LABELS_PER_SAMPLE {
                return Err(TargetError::TooManyLabels {
                    sample: s,
                    count: sample.len(),
                });
            }
            // Closest label (distance [m], index) of each cell.
            let mut closest: Vec<Option<(f32, usize)>> = vec![None; plane];
            for (l, label) in sample.iter().enumerate() {
                let b = &label.bbox;
                let finite = [b.x_m, b.y_m, b.length_m, b.width_m, b.yaw_rad]
                    .iter()
                    .all(|v| v.is_finite());
                if !(finite && b.length_m > 0.0 && b.width_m > 0.0) {
                    return Err(TargetError::BadBox {
                        sample: s,
                        label: l,
                        bbox: format!("{b:?}"),
                    });
                }
                for (r, c, d) in cells_within(grid, stride, [rows, cols], (b.x_m, b.y_m), radius_m)
                {
                    let slot = &mut closest[r * cols + c];
                    if slot.is_none_or(|(best, _)| d < best) {
                        *slot = Some((d, l));
                    }
                }
            }
            for (cell, slot) in closest.iter().enumerate() {
                let Some((_, l)) = *slot else { continue };
                let centre = feature_cell_centre(grid, stride, cell / cols, cell % cols);
                let encoded = encode_box(&sample[l].bbox, centre);
                targets.positive[s * plane + cell] = 1.0;
                for (k, v) in encoded.into_iter().enumerate() {
                    targets.boxes[(s * BOX_TARGETS + k) * plane + cell] = v;
                }
                targets.positives += 1;
            }
        }
        Ok(targets)
    }

    /// Number of positive cells in the batch.
    pub fn positive_count(&self) -> usize {
        self.positives
    }

    /// Whether cell (`row`, `col`) of sample `b` is positive.
    pub fn is_positive(&self, b: usize, row: usize, col: usize) -> bool {
        self.positive[(b * self.rows + row) * self.cols + col] > 0.0
    }

    /// The box targets of cell (`row`, `col`) of sample `b`.
    pub fn box_target(&self, b: usize, row: usize, col: usize) -> [f32; BOX_TARGETS] {
        let plane = self.rows * self.cols;
        std::array::from_fn(|k| self.boxes[(b * BOX_TARGETS + k) * plane + row * self.cols + col])
    }

    pub fn to_tensors(&self, device: &Device) -> TargetTensors {
        let (b, h, w) = (self.batch, self.rows, self.cols);
        TargetTensors {
            positive: Tensor::from_data(
                TensorData::new(self.positive.clone(), [b, 1, h, w]),
                device,
            ),
            boxes: Tensor::from_data(
                TensorData::new(self.boxes.clone(), [b, BOX_TARGETS, h, w]),
                device,
            ),
            positives: self.positives,
        }
    }
}
