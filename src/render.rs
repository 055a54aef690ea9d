//! Pictures of a scored frame like the paper's Fig. 4: the BEV input ([`render_bev`]: forward
//! up, left left), ground-truth boxes in green, detections in blue with their predicted
//! centres as a line of dots, and in red every detection whose predicted future collides with
//! another's (the TCR test of [`crate::metrics`], IoU above [`RenderConfig::collision_iou`]);
//! the ego (`base_link`) as a white arrow, and on pictures wide enough for them a legend and a
//! 10 m scale bar. [`side_by_side`] puts models next to each other; [`render_scene`] writes a
//! scene's frames.

use std::path::{Path, PathBuf};

use image::imageops::{self, FilterType};
use image::{Rgb, RgbImage};
use thiserror::Error;

use crate::bev::{render_bev, BevGeometry, BevTensor, VoxelizerConfig};
use crate::boxes::BevBox;
use crate::dataset::{scene_samples, DataError};
use crate::evaluation::{evaluate_sample, frame_eval, EvalError};
use crate::inference::TrainedModel;
use crate::metrics::{worst_future_iou, EvalActor, EvalDetection, FrameEval};
use crate::model::ActorForecast;
use crate::sim::Split;
use crate::train::TrainConfig;

pub const TRUTH: Rgb<u8> = Rgb([60, 220, 90]);
pub const DETECTION: Rgb<u8> = Rgb([70, 140, 255]);
pub const COLLISION: Rgb<u8> = Rgb([255, 40, 40]);
pub const EGO: Rgb<u8> = Rgb([255, 255, 255]);
/// Legend and scale bar: text and the panel behind it.
const LABEL: Rgb<u8> = Rgb([235, 235, 235]);
const PANEL: Rgb<u8> = Rgb([40, 40, 40]);
/// Pictures narrower than this get no legend or scale bar [px].
const MIN_ANNOTATED_WIDTH_PX: u32 = 320;
/// Length of the scale bar [m].
const SCALE_BAR_M: f32 = 10.0;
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
            scale: 3,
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
    pub fn new(actors: &[ActorForecast], truth: &[EvalActor]) -> Self {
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
        line_px: style.scale.div_ceil(2),
    };
    canvas.draw_ego(&mut image);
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
    if image.width() >= MIN_ANNOTATED_WIDTH_PX {
        canvas.draw_scale_bar(&mut image);
        draw_legend(&mut image);
    }
    Ok(image)
}

/// The colours' meaning, in a panel at the top left.
fn draw_legend(image: &mut RgbImage) {
    let entries = [
        (TRUTH, "ground truth"),
        (DETECTION, "detection, 3 s forecast"),
        (COLLISION, "colliding forecast"),
        (EGO, "ego (base_link)"),
    ];
    let (line_h, pad) = (12, 6);
    let width = 2 * pad
        + 14
        + 8 * entries
            .iter()
            .map(|(_, t)| t.len() as u32)
            .max()
            .unwrap_or(0);
    fill(
        image,
        0,
        0,
        width,
        2 * pad + line_h * entries.len() as u32,
        PANEL,
    );
    for (k, (colour, text)) in entries.iter().enumerate() {
        let top = pad + line_h * k as u32;
        fill(image, pad, top + 1, 8, 6, *colour);
        draw_text(image, pad + 14, top, text, LABEL);
    }
}

/// `text` in the 8 × 8 pixel font with its top left at (u, v); characters it lacks are blank.
fn draw_text(image: &mut RgbImage, u: u32, v: u32, text: &str, colour: Rgb<u8>) {
    for (k, c) in text.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY
            .get(c as usize)
            .copied()
            .unwrap_or_default();
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    put(
                        image,
                        (u + 8 * k as u32 + col) as f32,
                        (v + row as u32) as f32,
                        colour,
                    );
                }
            }
        }
    }
}

/// A filled rectangle, clipped to the picture.
fn fill(image: &mut RgbImage, u: u32, v: u32, width: u32, height: u32, colour: Rgb<u8>) {
    for y in v..(v + height).min(image.height()) {
        for x in u..(u + width).min(image.width()) {
            image.put_pixel(x, y, colour);
        }
    }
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
    let template = TrainConfig::of_model(first)
        .map_err(|e| RenderError::Options(e.to_string()))?
        .scene_template(options.frames);
    let mut written = Vec::new();
    for (index, sample) in scene_samples(&template, seed, options.frames, false)?.enumerate() {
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
    /// Width of the lines [px].
    line_px: u32,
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

    /// An arrow along +x from the `base_link` origin: where the ego is and where it faces.
    fn draw_ego(&self, image: &mut RgbImage) {
        let tip = [3.0, 0.0];
        self.draw_line(image, [-1.5, 0.0], tip, EGO);
        self.draw_line(image, tip, [1.8, 1.0], EGO);
        self.draw_line(image, tip, [1.8, -1.0], EGO);
    }

    /// [`SCALE_BAR_M`] with end ticks and its length, at the bottom left.
    fn draw_scale_bar(&self, image: &mut RgbImage) {
        let length_px = SCALE_BAR_M / self.grid.resolution_m * self.scale;
        let (left, bottom) = (10.0, image.height() as f32 - 10.0);
        fill(
            image,
            4,
            (bottom - 20.0) as u32,
            length_px as u32 + 14,
            26,
            PANEL,
        );
        for i in 0..=length_px as u32 {
            put(image, left + i as f32, bottom, LABEL);
            put(image, left + i as f32, bottom - 1.0, LABEL);
        }
        for tick in [left, left + length_px] {
            for dv in 0..6 {
                put(image, tick, bottom - dv as f32, LABEL);
            }
        }
        let label = format!("{SCALE_BAR_M:.0} m");
        draw_text(
            image,
            left as u32 + 2,
            (bottom - 16.0) as u32,
            &label,
            LABEL,
        );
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

    /// A line [`Self::line_px`] wide; parts outside the picture are skipped.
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
        let width = self.line_px as i32;
        for i in 0..=steps as u32 {
            let t = i as f32 / steps;
            let (u, v) = (u0 + (u1 - u0) * t, v0 + (v1 - v0) * t);
            for du in 0..width {
                for dv in 0..width {
                    put(
                        image,
                        u + (du - width / 2) as f32,
                        v + (dv - width / 2) as f32,
                        colour,
                    );
                }
            }
        }
    }
}

fn put(image: &mut RgbImage, u: f32, v: f32, colour: Rgb<u8>) {
    let (u, v) = (u.floor(), v.floor());
    if u >= 0.0 && v >= 0.0 && u < image.width() as f32 && v < image.height() as f32 {
        image.put_pixel(u as u32, v as u32, colour);
    }
}
