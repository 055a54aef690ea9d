//! The vehicle classification head: car, van, truck or bus for each detection.
//!
//! The paper's detector scores one class, "vehicle" (§III-B; its §III-E classification loss is
//! that score's). A planner treats a bus differently from a car, so the model adds a small head
//! on the same BEV feature map: a two-layer MLP on the `C_f` features of the feature cell under
//! each detection's centre and the detection's log width and length (a bus is twice a car's
//! length, which one cell's receptive field does not see whole), giving a softmax over
//! [`VehicleClass::ALL`]. It is trained on the
//! trained detector's frozen features ([`crate::train::classifier`]), on the cells the
//! detection targets call positive (§III-E: closer than `positive_radius_m` to a label's
//! centre), so adding it leaves every box and score as it was.

use burn::config::Config;
use burn::module::Module;
use burn::nn::loss::CrossEntropyLossConfig;
use burn::tensor::activation::softmax;
use burn::tensor::{Int, Tensor, TensorData};

use super::detection::LOG_SIZE_RANGE;
use super::prediction::{Mlp, MlpConfig};
use crate::bev::BevGeometry;
use crate::boxes::{BevBox, ClassProbabilities, VehicleClass};

/// Classes the head tells apart.
pub const CLASSES: usize = VehicleClass::ALL.len();
/// Inputs beside the features: ln(width [m]) and ln(length [m]) of the box.
pub const SIZE_INPUTS: usize = 2;

#[derive(Config, Debug, PartialEq)]
pub struct ClassificationHeadConfig {
    /// Channels of the BEV feature map (the detector's `output_channels`).
    pub input_channels: usize,
    /// Width of the MLP's hidden layer.
    #[config(default = 32)]
    pub hidden_channels: usize,
    /// A detection whose best class is less likely than this is published as unknown.
    #[config(default = 0.5)]
    pub min_confidence: f32,
}

/// The head's weights (see the module docs).
#[derive(Module, Debug)]
pub struct ClassificationHead {
    mlp: Mlp,
}

impl ClassificationHeadConfig {
    pub fn validate(&self) -> Result<(), String> {
        if self.input_channels == 0 || self.hidden_channels == 0 {
            return Err(format!(
                "classification head widths must be positive: {self:?}"
            ));
        }
        if !(0.0..=1.0).contains(&self.min_confidence) {
            return Err(format!(
                "classification min_confidence = {} outside [0, 1]",
                self.min_confidence
            ));
        }
        Ok(())
    }

    pub fn init(&self, device: &burn::tensor::Device) -> ClassificationHead {
        ClassificationHead {
            mlp: MlpConfig::new(
                self.input_channels + SIZE_INPUTS,
                self.hidden_channels,
                CLASSES,
            )
            .init(device),
        }
    }
}

impl ClassificationHead {
    /// Class logits `[N, 4]` of rows `[N, C_f + 2]`: a cell's features, then its box's
    /// [`log_size`].
    pub fn forward(&self, rows: Tensor<2>) -> Tensor<2> {
        self.mlp.forward(rows)
    }

    /// Cross-entropy of `logits` `[N, 4]` against `classes`, each class weighted by
    /// `class_weights` (to balance the rare buses and trucks against cars).
    pub fn loss(
        &self,
        logits: Tensor<2>,
        classes: &[VehicleClass],
        class_weights: [f32; CLASSES],
    ) -> Tensor<1> {
        let device = logits.device();
        let targets: Vec<i64> = classes.iter().map(|c| c.index() as i64).collect();
        let targets =
            Tensor::<1, Int>::from_data(TensorData::new(targets, [classes.len()]), &device);
        CrossEntropyLossConfig::new()
            .with_weights(Some(class_weights.to_vec()))
            .init(&device)
            .forward(logits, targets)
    }

    /// The class probabilities of each box, read from `features` `[1, C_f, H/s, W/s]` (one
    /// frame) at the feature cell under its centre.
    pub fn classify(
        &self,
        features: Tensor<4>,
        grid: &BevGeometry,
        stride: usize,
        boxes: &[BevBox],
    ) -> Vec<ClassProbabilities> {
        if boxes.is_empty() {
            return Vec::new();
        }
        let [_, c, h, w] = features.dims();
        let device = features.device();
        let cells: Vec<i64> = boxes
            .iter()
            .map(|b| feature_cell_of(grid, stride, [h, w], b) as i64)
            .collect();
        let index = Tensor::<1, Int>::from_data(TensorData::new(cells, [boxes.len()]), &device);
        let sizes: Vec<f32> = boxes.iter().flat_map(log_size).collect();
        let sizes =
            Tensor::<2>::from_data(TensorData::new(sizes, [boxes.len(), SIZE_INPUTS]), &device);
        let cell_features = features
            .reshape([c, h * w])
            .select(1, index) // [C_f, N]
            .swap_dims(0, 1); // [N, C_f]
        let rows = Tensor::cat(vec![cell_features, sizes], 1); // [N, C_f + 2]
        let probabilities: Vec<f32> = softmax(self.forward(rows), 1)
            .into_data()
            .try_to_vec()
            .unwrap_or_default();
        probabilities
            .chunks_exact(CLASSES)
            .map(|p| ClassProbabilities([p[0], p[1], p[2], p[3]]))
            .collect()
    }
}

/// ln(width [m]) and ln(length [m]) of `bbox`, in the detection head's range (its
/// `LOG_WIDTH`, `LOG_LENGTH` channels), 0 where not finite.
pub fn log_size(bbox: &BevBox) -> [f32; SIZE_INPUTS] {
    [bbox.width_m, bbox.length_m].map(|v| {
        let log = v.ln();
        if log.is_finite() {
            log.clamp(LOG_SIZE_RANGE.0, LOG_SIZE_RANGE.1)
        } else {
            0.0
        }
    })
}

/// Row-major index of the feature cell under `bbox`'s centre in an `[h, w]` feature map at
/// `stride` over `grid`; a centre outside the grid (or not finite) takes the nearest cell.
pub fn feature_cell_of(
    grid: &BevGeometry,
    stride: usize,
    [h, w]: [usize; 2],
    bbox: &BevBox,
) -> usize {
    let cell_m = stride as f32 * grid.resolution_m;
    let index = |v: f32, min_m: f32, n: usize| {
        let i = ((v - min_m) / cell_m).floor();
        if i.is_finite() {
            i.clamp(0.0, (n - 1) as f32) as usize
        } else {
            0
        }
    };
    index(bbox.x_m, grid.x_min_m, h) * w + index(bbox.y_m, grid.y_min_m, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::feature_cell_centre;

    fn grid() -> BevGeometry {
        BevGeometry {
            x_min_m: -8.0,
            x_max_m: 8.0,
            y_min_m: -8.0,
            y_max_m: 8.0,
            resolution_m: 0.5,
        }
    }

    #[test]
    fn a_box_reads_the_cell_whose_centre_is_nearest() {
        let grid = grid();
        let (stride, hw) = (2, [16, 16]);
        for (row, col) in [(0, 0), (3, 11), (15, 15)] {
            let (x, y) = feature_cell_centre(&grid, stride, row, col);
            let b = BevBox::new(x + 0.4, y - 0.4, 4.0, 2.0, 0.0);
            assert_eq!(feature_cell_of(&grid, stride, hw, &b), row * 16 + col);
        }
        let outside = BevBox::new(100.0, -100.0, 4.0, 2.0, 0.0);
        assert_eq!(feature_cell_of(&grid, stride, hw, &outside), 15 * 16);
        let nan = BevBox::new(f32::NAN, 0.0, 4.0, 2.0, 0.0);
        assert_eq!(feature_cell_of(&grid, stride, hw, &nan), 8);
    }

    #[test]
    fn classify_reads_each_box_at_its_own_cell() {
        let device = burn::tensor::Device::default();
        let head = ClassificationHeadConfig::new(3).init(&device);
        let grid = grid();
        let (stride, c, h, w) = (2, 3, 16, 16);
        let values: Vec<f32> = (0..c * h * w).map(|i| (i as f32 * 0.37).sin()).collect();
        let features =
            Tensor::<4>::from_data(TensorData::new(values.clone(), [1, c, h, w]), &device);
        let (x, y) = feature_cell_centre(&grid, stride, 5, 9);
        let boxes = [BevBox::new(x, y, 4.0, 2.0, 0.0)];
        let got = head.classify(features, &grid, stride, &boxes);
        let mut row: Vec<f32> = (0..c).map(|k| values[k * h * w + 5 * w + 9]).collect();
        row.extend([2.0f32.ln(), 4.0f32.ln()]);
        let logits = head.forward(Tensor::from_data(TensorData::new(row, [1, c + 2]), &device));
        let expected: Vec<f32> = softmax(logits, 1).into_data().try_to_vec().unwrap();
        assert_eq!(got.len(), 1);
        for (g, e) in got[0].0.iter().zip(&expected) {
            assert!((g - e).abs() < 1e-6, "{got:?} vs {expected:?}");
        }
        assert!((got[0].0.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
}
