//! Training the vehicle classification head ([`crate::model::classification_head`]) on a
//! trained model's frozen detector.
//!
//! The detector runs once per training frame, in inference mode; of its output only the rows
//! under the labels are kept — for every feature cell the detection targets call positive
//! (§III-E: centre closer than `positive_radius_m` to the label's), its `C_f` features and the
//! log width and length its head regresses there (what a detection decoded from that cell
//! carries), with the label's class. The head then trains on those rows alone, with Adam and a cross-entropy
//! whose class weights are `1/√(share)` (normalised to a mean of 1), so that the rare trucks
//! and buses count without drowning the cars. Every other chunk of scenes is built without its
//! map, as the node runs on a stack with none; with an image stream in the base, every other
//! frame fuses its front camera and the rest run LiDAR + map only, as the node does with and
//! without one. The saved model is the base with the head added: boxes,
//! scores and trajectories are exactly the base's.

use std::path::Path;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::{first_seeds, progress_bar, TrainConfig, TrainError, TrainParams};
use crate::boxes::VehicleClass;
use crate::dataset::{stack_fused, Example, ExampleBuilder, FrameSelection};
use crate::inference::{TrainedModel, CONFIG_FILE, WEIGHTS_FILE};
use crate::model::classification_head::{
    ClassificationHead, ClassificationHeadConfig, CLASSES, SIZE_INPUTS,
};
use crate::model::detection::LOG_SIZE_RANGE;
use crate::model::detection_head::{channel, HEAD_CHANNELS};
use crate::model::detection_targets::cells_within;
use crate::model::{init_seeded, ActorLabel, PlannedCameras};
use crate::sim::{SceneDraw, Split};

/// Largest number of feature rows kept (compact: 66 f32 each, about 1 GiB in all).
pub const MAX_ROWS: usize = 1 << 22;
/// Training scenes simulated and run through the detector together.
const SCENES_PER_CHUNK: u64 = 4;

/// How the head is trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassifierOptions {
    /// The first this many scenes of the train split.
    pub train_scenes: u64,
    /// The first this many scenes of the val split, for the report.
    pub val_scenes: u64,
    pub frames_per_scene: usize,
    pub steps: usize,
    /// Feature rows per step.
    pub batch_rows: usize,
    pub learning_rate: f64,
    pub seed: u64,
    pub hidden_channels: usize,
    pub min_confidence: f32,
}

impl Default for ClassifierOptions {
    fn default() -> Self {
        Self {
            train_scenes: 384,
            val_scenes: 32,
            frames_per_scene: 4,
            steps: 6000,
            batch_rows: 512,
            learning_rate: 3e-3,
            seed: 0,
            hidden_channels: 64,
            min_confidence: 0.5,
        }
    }
}

/// What training saw and how the head does on the validation rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassifierReport {
    pub options: ClassifierOptions,
    /// Training rows per class, in [`VehicleClass::ALL`] order.
    pub train_rows: [usize; CLASSES],
    pub class_weights: [f32; CLASSES],
    /// Mean loss of the last 100 steps.
    pub final_loss: f32,
    /// Validation rows: `confusion[true][predicted]`.
    pub val_confusion: [[usize; CLASSES]; CLASSES],
}

impl ClassifierReport {
    /// Share of the validation rows of `class` predicted as it; `None` without any.
    pub fn val_recall(&self, class: VehicleClass) -> Option<f64> {
        let row = &self.val_confusion[class.index()];
        let total: usize = row.iter().sum();
        (total > 0).then(|| row[class.index()] as f64 / total as f64)
    }

    /// Share of all validation rows classified correctly.
    pub fn val_accuracy(&self) -> Option<f64> {
        let total: usize = self.val_confusion.iter().flatten().sum();
        let right: usize = (0..CLASSES).map(|c| self.val_confusion[c][c]).sum();
        (total > 0).then(|| right as f64 / total as f64)
    }
}

impl std::fmt::Display for ClassifierReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = VehicleClass::ALL.iter().map(|c| c.name()).collect();
        writeln!(
            f,
            "training rows ({}): {:?}",
            names.join(", "),
            self.train_rows
        )?;
        writeln!(f, "final loss {:.4}", self.final_loss)?;
        writeln!(
            f,
            "validation confusion (rows: truth; columns: predicted {names:?}):"
        )?;
        for (class, row) in VehicleClass::ALL.iter().zip(&self.val_confusion) {
            let recall = self
                .val_recall(*class)
                .map_or("n/a".into(), |r| format!("{:.1} %", 100.0 * r));
            writeln!(f, "  {:>5}: {row:?}  recall {recall}", class.name())?;
        }
        match self.val_accuracy() {
            Some(a) => write!(f, "validation accuracy {:.1} %", 100.0 * a),
            None => write!(f, "no validation rows"),
        }
    }
}

/// Feature rows `[N, C_f]` row-major and their classes.
#[derive(Default)]
struct Rows {
    features: Vec<f32>,
    classes: Vec<VehicleClass>,
}

/// Trains a head for `base` and saves `base` with it into `out_dir` (`model.bpk`,
/// `config.json`, `classifier.json`).
pub fn train_classifier(
    base: &TrainedModel,
    options: &ClassifierOptions,
    out_dir: &Path,
    progress: bool,
) -> Result<ClassifierReport, TrainError> {
    let mismatch = |what: String| TrainError::Mismatch(what);
    if options.steps == 0 || options.batch_rows == 0 || options.frames_per_scene == 0 {
        return Err(mismatch(format!(
            "steps, batch_rows and frames_per_scene must be positive: {options:?}"
        )));
    }
    let mut saved = TrainConfig::of_model(base)?;
    saved.train.frames_per_scene = options.frames_per_scene;
    let model = &saved.description.model;
    let head_config = ClassificationHeadConfig::new(model.detector.bev.output_channels)
        .with_hidden_channels(options.hidden_channels)
        .with_min_confidence(options.min_confidence);
    head_config.validate().map_err(mismatch)?;

    let frames = options.frames_per_scene;
    let rows = |scenes: SceneDraw, split: Split, count: u64| {
        rows_of(base, &saved, &scenes, first_seeds(split, count), frames)
    };
    let train = rows(
        saved.training_scenes(frames),
        Split::Train,
        options.train_scenes,
    )?;
    let val = rows(
        saved.validation_scenes(frames),
        Split::Val,
        options.val_scenes,
    )?;
    let mut train_rows = [0usize; CLASSES];
    for class in &train.classes {
        train_rows[class.index()] += 1;
    }
    if train_rows.contains(&0) {
        return Err(mismatch(format!(
            "a class has no training row: {train_rows:?}"
        )));
    }
    let class_weights = balanced_weights(&train_rows);

    let device = base.device();
    let train_device = device.clone().autodiff();
    let channels = head_config.input_channels + SIZE_INPUTS;
    let mut head: ClassificationHead = init_seeded(&train_device, options.seed, || {
        head_config.init(&train_device)
    });
    let mut optimizer = AdamConfig::new().init();
    let mut order: Vec<usize> = (0..train.classes.len()).collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(options.seed);
    let bar = progress_bar(progress, options.steps, 0);
    // Cosine decay to 5 % of the rate, no warm-up.
    let schedule = TrainParams {
        steps: options.steps,
        learning_rate: options.learning_rate,
        warmup_steps: 0,
        final_lr_fraction: 0.05,
        ..TrainParams::default()
    };
    let (mut losses, mut position) = (Vec::with_capacity(options.steps), order.len());
    for step in 0..options.steps {
        if position + options.batch_rows > order.len() {
            order.shuffle(&mut rng);
            position = 0;
        }
        let batch = &order[position..(position + options.batch_rows).min(order.len())];
        position += batch.len();
        let mut values = Vec::with_capacity(batch.len() * channels);
        for &i in batch {
            values.extend_from_slice(&train.features[i * channels..(i + 1) * channels]);
        }
        let classes: Vec<VehicleClass> = batch.iter().map(|&i| train.classes[i]).collect();
        let features = Tensor::<2>::from_data(
            TensorData::new(values, [batch.len(), channels]),
            &train_device,
        );
        let loss = head.loss(head.forward(features), &classes, class_weights);
        let value = loss.clone().into_scalar::<f32>();
        if !value.is_finite() {
            return Err(TrainError::NonFiniteLoss { step, value });
        }
        let grads = GradientsParams::from_grads(loss.backward(), &head);
        head = optimizer.step(schedule.learning_rate_at(step), head, grads);
        losses.push(value);
        bar.set_message(format!("loss {value:.4}"));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let head = head.valid();

    let mut val_confusion = [[0usize; CLASSES]; CLASSES];
    for (chunk, classes) in val
        .features
        .chunks(4096 * channels)
        .zip(val.classes.chunks(4096))
    {
        let features = Tensor::<2>::from_data(
            TensorData::new(chunk.to_vec(), [classes.len(), channels]),
            device,
        );
        let logits: Vec<f32> = head
            .forward(features)
            .into_data()
            .try_to_vec()
            .map_err(|e| mismatch(format!("reading logits: {e:?}")))?;
        for (row, truth) in logits.chunks_exact(CLASSES).zip(classes) {
            let predicted =
                (0..CLASSES).fold(0, |best, c| if row[c] > row[best] { c } else { best });
            val_confusion[truth.index()][predicted] += 1;
        }
    }
    let report = ClassifierReport {
        options: options.clone(),
        train_rows,
        class_weights,
        final_loss: {
            let last = &losses[losses.len().saturating_sub(100)..];
            last.iter().sum::<f32>() / last.len().max(1) as f32
        },
        val_confusion,
    };

    std::fs::create_dir_all(out_dir).map_err(|source| TrainError::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let net = base.net().clone().with_classifier(head, head_config)?;
    saved.description.model = net.config().clone();
    let weights = out_dir.join(WEIGHTS_FILE);
    net.save_file(&weights)
        .map_err(|e| super::checkpoint_error(&weights, format!("{e:?}")))?;
    saved.save(&out_dir.join(CONFIG_FILE))?;
    let report_path = out_dir.join("classifier.json");
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| super::checkpoint_error(&report_path, e))?;
    std::fs::write(&report_path, text).map_err(|source| TrainError::Io {
        path: report_path,
        source,
    })?;
    Ok(report)
}

/// `1/√(share)` per class, scaled to a mean of 1.
fn balanced_weights(rows: &[usize; CLASSES]) -> [f32; CLASSES] {
    let total: usize = rows.iter().sum();
    let raw: [f64; CLASSES] =
        std::array::from_fn(|c| (total as f64 / rows[c].max(1) as f64).sqrt());
    let mean = raw.iter().sum::<f64>() / CLASSES as f64;
    std::array::from_fn(|c| (raw[c] / mean) as f32)
}

/// The positive cells' feature rows of every labelled vehicle in the frames of `seeds`,
/// chunk by chunk, every other chunk without its map.
fn rows_of(
    base: &TrainedModel,
    config: &TrainConfig,
    scenes: &SceneDraw,
    seeds: std::ops::Range<u64>,
    frames_per_scene: usize,
) -> Result<Rows, TrainError> {
    let mut with_map = ExampleBuilder::new(config.description.perception.clone())?;
    if let Some(stream) = &base.inference_net().config().detector.image {
        with_map = with_map.with_camera([stream.input_width_px, stream.input_height_px]);
    }
    let without_map = with_map.clone().without_map();
    let mut rows = Rows::default();
    let mut first = seeds.start;
    let mut chunk_index = 0usize;
    while first < seeds.end {
        let last = (first + SCENES_PER_CHUNK).min(seeds.end);
        let builder = if chunk_index.is_multiple_of(2) {
            &with_map
        } else {
            &without_map
        };
        let examples =
            builder.examples(scenes, first..last, frames_per_scene, FrameSelection::All)?;
        add_rows(base, config, &examples, &mut rows)?;
        if rows.classes.len() > MAX_ROWS {
            return Err(TrainError::Mismatch(format!(
                "more than {MAX_ROWS} feature rows; train on fewer scenes"
            )));
        }
        first = last;
        chunk_index += 1;
    }
    Ok(rows)
}

fn add_rows(
    base: &TrainedModel,
    config: &TrainConfig,
    examples: &[Example],
    rows: &mut Rows,
) -> Result<(), TrainError> {
    let net = base.inference_net();
    let model = &config.description.model;
    let grid = model.bev.grid;
    let radius_m = model.detector.targets.positive_radius_m;
    let refs: Vec<&Example> = examples.iter().collect();
    for chunk in refs.chunks(config.train.batch_size.max(1)) {
        let mut frame = 0usize;
        let (batch, planned) = stack_fused(chunk, net, base.device(), |_, _, camera| {
            if frame % 2 == 1 {
                *camera = None; // LiDAR + map only, as without a camera
            }
            frame += 1;
        })?;
        let (output, _) =
            net.detect_fused(batch.bev, planned.as_ref().map(PlannedCameras::batch))?;
        let [_, c, h, w] = output.features.dims();
        let stride = grid.rows() / h;
        let read = |t: Tensor<4>, what: &str| -> Result<Vec<f32>, TrainError> {
            t.into_data()
                .try_to_vec()
                .map_err(|e| TrainError::Mismatch(format!("reading {what}: {e:?}")))
        };
        let features = read(output.features, "features")?;
        let head = read(output.head, "head output")?;
        let plane = h * w;
        for (b, example) in chunk.iter().enumerate() {
            let sample = &features[b * c * plane..(b + 1) * c * plane];
            let regressed = &head[b * HEAD_CHANNELS * plane..(b + 1) * HEAD_CHANNELS * plane];
            for label in &example.labels {
                let Some(class) = label.class else { continue };
                for cell in positive_cells(label, &grid, stride, [h, w], radius_m) {
                    rows.features
                        .extend((0..c).map(|k| sample[k * plane + cell]));
                    let size = |k: usize| {
                        regressed[k * plane + cell].clamp(LOG_SIZE_RANGE.0, LOG_SIZE_RANGE.1)
                    };
                    rows.features
                        .extend([size(channel::LOG_WIDTH), size(channel::LOG_LENGTH)]);
                    rows.classes.push(class);
                }
            }
        }
    }
    Ok(())
}

/// Row-major feature cells whose centres lie within `radius_m` of `label`'s centre.
fn positive_cells(
    label: &ActorLabel,
    grid: &crate::bev::BevGeometry,
    stride: usize,
    [h, w]: [usize; 2],
    radius_m: f32,
) -> Vec<usize> {
    let centre_m = (label.bbox.x_m, label.bbox.y_m);
    cells_within(grid, stride, [h, w], centre_m, radius_m)
        .map(|(r, q, _)| r * w + q)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boxes::BevBox;

    #[test]
    fn balanced_weights_favour_rare_classes_with_a_mean_of_one() {
        let w = balanced_weights(&[700, 150, 90, 60]);
        assert!((w.iter().sum::<f32>() / 4.0 - 1.0).abs() < 1e-5);
        assert!(w[0] < w[1] && w[1] < w[2] && w[2] < w[3], "{w:?}");
        assert!((w[3] / w[0] - (700.0f32 / 60.0).sqrt()).abs() < 1e-3);
    }

    #[test]
    fn positive_cells_are_those_within_the_radius() {
        let grid = crate::bev::BevGeometry {
            x_min_m: -8.0,
            x_max_m: 8.0,
            y_min_m: -8.0,
            y_max_m: 8.0,
            resolution_m: 0.5,
        };
        let label = ActorLabel {
            bbox: BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0),
            class: Some(VehicleClass::Van),
            future: vec![],
            future_valid: vec![],
        };
        // 1 m cells: the four around the origin are 0.71 m away, the next ring 1.58 m.
        assert_eq!(positive_cells(&label, &grid, 2, [16, 16], 1.0).len(), 4);
        assert_eq!(positive_cells(&label, &grid, 2, [16, 16], 2.0).len(), 12);
        let corner = ActorLabel {
            bbox: BevBox::new(-7.9, -7.9, 4.0, 2.0, 0.0),
            ..label
        };
        assert_eq!(positive_cells(&corner, &grid, 2, [16, 16], 1.0), vec![0]);
    }
}
