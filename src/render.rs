//! Pictures of a scored frame like the paper's Fig. 4: the BEV input ([`render_bev`]: forward
//! up, left left), ground-truth boxes in green, detections in blue with their predicted
//! centres as a line of dots, and in red every detection whose predicted future collides with
//! another's (the TCR test of [`crate::metrics`], IoU above [`RenderConfig::collision_iou`]).
//! [`side_by_side`] puts models next to each other; [`render_scene`] writes a scene's frames.

use std::path::{Path, PathBuf};

use image::imageops::{self, FilterType};
use image::{Rgb, RgbImage};
use thiserror::Error;

use crate::bev::{render_bev, BevGeometry, BevTensor, VoxelizerConfig};
use crate::boxes::BevBox;
use crate::evaluation::{evaluate_sample, frame_eval, EvalError};
use crate::inference::TrainedModel;
use crate::metrics::{worst_future_iou, EvalActor, EvalDetection, FrameEval};
use crate::ros::msgs::interaction_transformer_msgs::PredictedActor;
use crate::sim::Split;
use crate::train::data::{scene_samples, DataError};

pub const TRUTH: Rgb<u8> = Rgb([60, 220, 90]);
pub const DETECTION: Rgb<u8> = Rgb([70, 140, 255]);
pub const COLLISION: Rgb<u8> = Rgb([255, 40, 40]);
/// Between images of [`side_by_side`].
const SEPARATOR: Rgb<u8> = Rgb([255, 255, 255]);
const SEPARATOR_PX: u32 = 4;
/// Most frames [`render_scene`] writes.
pub const MAX_RENDER_FRAMES: usize = 1000;
/// Largest upscaling of the BEV grid.
pub const MAX_SCALE: u32 = 8;

/// Why a picture could not be made.
#[derive(Debug, Error)]
pub enum RenderError {
    #[error("BEV tensor {got:?} does not have the [C, H, W] = {expected:?} of its configuration")]
    Shape {
        got: [usize; 3],
        expected: [usize; 3],
    },
    #[error("render options: {0}")]
    Options(String),
    #[error("data: {0}")]
    Data(#[from] DataError),
    #[error("{0}")]
    Eval(#[from] EvalError),
    #[error("{path}: {source}")]
    Write {
        path: PathBuf,
        source: image::ImageError,
    },
}

/// What is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderConfig {
    /// Pixels per BEV cell, in 1..=[`MAX_SCALE`].
    pub scale: u32,
    /// Detections scoring below this are left out (and out of the collision test).
    pub min_score: f32,
    /// A detection collides when its future box overlaps another's by more than this IoU at
    /// some future step (paper: 0.05).
    pub collision_iou: f32,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            scale: 2,
            min_score: 0.5,
            collision_iou: 0.05,
        }
    }
}

/// What is drawn over one BEV frame: its scored detections and ground truth (in `base_link`)
/// and how.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOverlay {
    pub frame: FrameEval,
    pub style: RenderConfig,
}

impl FrameOverlay {
    /// The model's `actors` and the frame's `truth`, drawn in the default style.
    pub fn new(actors: &[PredictedActor], truth: &[EvalActor]) -> Self {
        Self {
            frame: frame_eval(actors, truth.to_vec()),
            style: RenderConfig::default(),
        }
    }
}

/// Draws `overlay` over the BEV input `bev`, laid out as `config` describes. Ground truth
/// without LiDAR points is left out, as the metrics ignore it.
pub fn render_frame(
    bev: &BevTensor,
    config: &VoxelizerConfig,
    overlay: &FrameOverlay,
) -> Result<RgbImage, RenderError> {
    let (frame, style) = (&overlay.frame, &overlay.style);
    let grid = &config.grid;
    let expected = [config.channels(), grid.rows(), grid.cols()];
    let got = [bev.channels, bev.rows, bev.cols];
    if got != expected || bev.data.len() != expected.iter().product::<usize>() {
        return Err(RenderError::Shape { got, expected });
    }
    if !(1..=MAX_SCALE).contains(&style.scale) {
        return Err(RenderError::Options(format!(
            "scale {} is outside 1..={MAX_SCALE}",
            style.scale
        )));
    }
    let base = render_bev(bev, config);
    let (width, height) = (base.width() * style.scale, base.height() * style.scale);
    let mut image = imageops::resize(&base, width, height, FilterType::Nearest);
    let canvas = Canvas {
        grid,
        scale: style.scale as f32,
    };
    for actor in frame.ground_truth.iter().filter(|a| a.num_lidar_points > 0) {
        canvas.draw_box(&mut image, &actor.bbox, TRUTH);
    }
    let shown: Vec<&EvalDetection> = frame
        .detections
        .iter()
        .filter(|d| d.score >= style.min_score)
        .collect();
    for (detection, worst_iou) in shown.iter().zip(worst_future_iou(&shown)) {
        let colour = if worst_iou > style.collision_iou {
            COLLISION
        } else {
            DETECTION
        };
        canvas.draw_box(&mut image, &detection.bbox, colour);
        let mut from = [detection.bbox.x_m, detection.bbox.y_m];
        for &[x_m, y_m, _] in &detection.future {
            canvas.draw_line(&mut image, from, [x_m, y_m], colour);
            canvas.draw_dot(&mut image, [x_m, y_m], colour);
            from = [x_m, y_m];
        }
    }
    Ok(image)
}

/// `images` left to right, top-aligned, with a white bar between them (e.g. baseline, full
/// model); an empty list gives an empty image.
pub fn side_by_side(images: &[RgbImage]) -> RgbImage {
    let gaps = SEPARATOR_PX * images.len().saturating_sub(1) as u32;
    let width = images.iter().map(RgbImage::width).sum::<u32>() + gaps;
    let height = images.iter().map(RgbImage::height).max().unwrap_or(0);
    let mut out = RgbImage::from_pixel(width, height, SEPARATOR);
    let mut left = 0;
    for image in images {
        imageops::replace(&mut out, image, i64::from(left), 0);
        left += image.width() + SEPARATOR_PX;
    }
    out
}

/// Which frames [`render_scene`] draws.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRender {
    pub split: Split,
    /// Index of the scene within the split (seed = first seed + index).
    pub scene: u64,
    /// Consecutive labelled frames (10 Hz) after the warm-up.
    pub frames: usize,
    pub style: RenderConfig,
}

/// Runs each of `models` on the frames of one scene and writes `frame_NNNN.png` into
/// `out_dir` (created if missing), the models side by side in the order given. The scenario
/// is the first model's training scenario; each model reads the frame through its own front
/// end. Returns the files written.
pub fn render_scene(
    models: &[&TrainedModel],
    options: &SceneRender,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, RenderError> {
    let first = models
        .first()
        .ok_or_else(|| RenderError::Options("no model to render".into()))?;
    let seeds = options.split.seeds();
    let seed = seeds.start.saturating_add(options.scene);
    if seed >= seeds.end {
        return Err(RenderError::Options(format!(
            "scene {} is outside the split's {} scenes",
            options.scene,
            seeds.end - seeds.start
        )));
    }
    if options.frames == 0 || options.frames > MAX_RENDER_FRAMES {
        return Err(RenderError::Options(format!(
            "{} frames: expected 1 to {MAX_RENDER_FRAMES}",
            options.frames
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| RenderError::Write {
        path: out_dir.to_owned(),
        source: image::ImageError::IoError(e),
    })?;
    let template = first.config().scene_template(options.frames);
    let mut written = Vec::new();
    for (index, sample) in scene_samples(&template, seed, options.frames)?.enumerate() {
        let sample = sample?;
        let images = models
            .iter()
            .map(|model| {
                let frame = evaluate_sample(model, &sample, seed, index)?;
                let overlay = FrameOverlay {
                    frame: frame.eval,
                    style: options.style,
                };
                render_frame(&frame.bev, &model.config().perception.bev, &overlay)
            })
            .collect::<Result<Vec<_>, RenderError>>()?;
        let path = out_dir.join(format!("frame_{index:04}.png"));
        side_by_side(&images)
            .save(&path)
            .map_err(|source| RenderError::Write {
                path: path.clone(),
                source,
            })?;
        written.push(path);
    }
    Ok(written)
}

/// Maps `base_link` positions onto the upscaled picture of the grid.
struct Canvas<'a> {
    grid: &'a BevGeometry,
    scale: f32,
}

impl Canvas<'_> {
    /// Pixel (column, row) of `base_link` (x_m, y_m): +x up, +y left, as [`render_bev`].
    fn pixel(&self, [x_m, y_m]: [f32; 2]) -> [f32; 2] {
        let g = self.grid;
        [
            (g.y_max_m - y_m) / g.resolution_m * self.scale,
            (g.x_max_m - x_m) / g.resolution_m * self.scale,
        ]
    }

    fn draw_box(&self, image: &mut RgbImage, bbox: &BevBox, colour: Rgb<u8>) {
        let corners = bbox.corners();
        for k in 0..4 {
            self.draw_line(image, corners[k], corners[(k + 1) % 4], colour);
        }
    }

    fn draw_dot(&self, image: &mut RgbImage, at_m: [f32; 2], colour: Rgb<u8>) {
        let [u, v] = self.pixel(at_m);
        for du in -1..=1 {
            for dv in -1..=1 {
                put(image, u.floor() + du as f32, v.floor() + dv as f32, colour);
            }
        }
    }

    /// A one-pixel line; parts outside the picture are skipped.
    fn draw_line(&self, image: &mut RgbImage, from_m: [f32; 2], to_m: [f32; 2], colour: Rgb<u8>) {
        let ([u0, v0], [u1, v1]) = (self.pixel(from_m), self.pixel(to_m));
        // Steps bounded by a few picture sizes, whatever the (finite or not) endpoints.
        let limit = 4.0 * (image.width() + image.height()) as f32;
        let steps = (u1 - u0)
            .abs()
            .max((v1 - v0).abs())
            .ceil()
            .clamp(1.0, limit);
        if !steps.is_finite() {
            return;
        }
        for i in 0..=steps as u32 {
            let t = i as f32 / steps;
            put(image, u0 + (u1 - u0) * t, v0 + (v1 - v0) * t, colour);
        }
    }
}

fn put(image: &mut RgbImage, u: f32, v: f32, colour: Rgb<u8>) {
    let (u, v) = (u.floor(), v.floor());
    if u >= 0.0 && v >= 0.0 && u < image.width() as f32 && v < image.height() as f32 {
        image.put_pixel(u as u32, v as u32, colour);
    }
}
