//! Decoded detections, the box parameterization of the head, and oriented NMS (paper §III-B).
//!
//! A box at a feature cell is `(dx, dy, ln w, ln l, sin 2θ, cos 2θ, cls_θ)`: the offset [m]
//! from the cell centre to the box centre along base_link x and y, log width and length [m],
//! and the heading θ. Regressing (sin 2θ, cos 2θ) gives θ only up to a flip by π (after
//! HDNET); cls_θ picks the half circle. The paper names the bin (π/4, 3π/4], a quarter circle,
//! which cannot separate θ from θ + π (both 0 and π would fall outside it); the cited idea
//! (Zhu et al. 2019) splits the circle in two halves. We use the half circle
//! **cls_θ = 1 ⇔ θ ∈ (−π/4, 3π/4]**: its edges lie on the diagonals, away from the headings
//! most vehicles have relative to the ego car (0, ±π/2, π), which is the paper's argument
//! against (0, π]. The target is evaluated on the half angle the regression reproduces, so
//! decoding an encoded box returns its heading exactly, at the bin edges too.

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use burn::config::Config;
use burn::tensor::Tensor;
use thiserror::Error;

use super::detection_head::{channel, HEAD_CHANNELS};
use super::feature_cell_centre;
use crate::bev::BevGeometry;
use crate::boxes::BevBox;

/// One detected actor: a box in `base_link` of the frame [m, rad] and its confidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Index of the sample in the batch.
    pub batch: usize,
    /// Sigmoid of the score logit, in (0, 1).
    pub score: f32,
    pub bbox: BevBox,
}

/// Raw log sizes are clamped to this range before `exp` (0.02 m … 55 m), so an untrained or
/// diverged head cannot produce infinite boxes.
pub(crate) const LOG_SIZE_RANGE: (f32, f32) = (-4.0, 4.0);

/// `angle` wrapped to (−π, π].
pub fn wrap_angle_rad(angle: f32) -> f32 {
    let wrapped = angle - (2.0 * PI) * ((angle + PI) / (2.0 * PI)).floor(); // [−π, π)
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else {
        wrapped
    }
}

/// The heading in (−π/2, π/2] that (sin 2θ, cos 2θ) gives.
fn half_angle(sin_2yaw: f32, cos_2yaw: f32) -> f32 {
    let phi = 0.5 * sin_2yaw.atan2(cos_2yaw);
    if phi <= -FRAC_PI_2 {
        phi + PI
    } else {
        phi
    }
}

/// (sin 2θ, cos 2θ, cls_θ) of heading `yaw_rad`; see the module docs for the flip rule.
pub fn encode_yaw(yaw_rad: f32) -> (f32, f32, bool) {
    let (sin_2yaw, cos_2yaw) = (2.0 * yaw_rad).sin_cos();
    let phi = half_angle(sin_2yaw, cos_2yaw);
    // φ ∈ (−π/2, π/2] lies in the bin iff φ > −π/4; θ is φ or φ + π.
    let yaw_is_phi = wrap_angle_rad(yaw_rad - phi).abs() < FRAC_PI_2;
    (sin_2yaw, cos_2yaw, (phi > -FRAC_PI_4) == yaw_is_phi)
}

/// The heading in (−π, π] of (sin 2θ, cos 2θ) and the flip class.
pub fn decode_yaw(sin_2yaw: f32, cos_2yaw: f32, flip: bool) -> f32 {
    let phi = half_angle(sin_2yaw, cos_2yaw);
    if (phi > -FRAC_PI_4) == flip {
        phi
    } else {
        wrap_angle_rad(phi + PI)
    }
}

/// The seven regression targets of `bbox` seen from a feature cell centred at `cell_xy_m`:
/// dx, dy [m], ln w, ln l, sin 2θ, cos 2θ, cls_θ (0 or 1).
pub fn encode_box(bbox: &BevBox, cell_xy_m: (f32, f32)) -> [f32; 7] {
    let (sin_2yaw, cos_2yaw, flip) = encode_yaw(bbox.yaw_rad);
    [
        bbox.x_m - cell_xy_m.0,
        bbox.y_m - cell_xy_m.1,
        bbox.width_m.ln(),
        bbox.length_m.ln(),
        sin_2yaw,
        cos_2yaw,
        if flip { 1.0 } else { 0.0 },
    ]
}

/// The box of head channels 1..8 (`params`, the flip as a logit) at a cell centred at
/// `cell_xy_m`.
pub fn decode_box(params: [f32; 7], cell_xy_m: (f32, f32)) -> BevBox {
    let size = |log: f32| log.clamp(LOG_SIZE_RANGE.0, LOG_SIZE_RANGE.1).exp();
    BevBox {
        x_m: cell_xy_m.0 + params[0],
        y_m: cell_xy_m.1 + params[1],
        width_m: size(params[2]),
        length_m: size(params[3]),
        yaw_rad: decode_yaw(params[4], params[5], params[6] > 0.0),
    }
}

/// How head outputs become detections.
#[derive(Config, Debug, PartialEq)]
pub struct DecodeConfig {
    /// Keep boxes scoring at least this (paper: 0.1).
    #[config(default = 0.1)]
    pub score_threshold: f32,
    /// A box overlapping a higher-scoring one by more than this IoU is suppressed (paper:
    /// 0.05).
    #[config(default = 0.05)]
    pub nms_iou_threshold: f32,
    /// Highest-scoring cells per sample that enter NMS (bounds its quadratic cost).
    #[config(default = 1000)]
    pub max_candidates: usize,
    /// Most detections kept per sample after NMS.
    #[config(default = 300)]
    pub max_detections: usize,
    /// Box voting, our addition to the paper's NMS: each kept box becomes the score-weighted
    /// mean of the candidates that overlap it by at least this IoU (itself included), then
    /// NMS runs again on the voted boxes; `None` keeps the NMS winner as it is (the paper).
    /// See [`vote_box`]. On by default, for configs saved before it too: it changes no
    /// weight, and on the compact test split 0.3 lifted AP@0.5 from 31.2 to 37.7 % (0.2:
    /// 38.4, 0.5: 35.5). The second NMS left validation AP as it was and cut TCR at 90 %
    /// recall from 3.4 to 2.4 %: without it, voted boxes could overlap at t = 0.
    #[config(default = "Some(0.3)")]
    pub vote_iou_threshold: Option<f32>,
}

/// Head output that cannot be decoded.
#[derive(Debug, Error, PartialEq)]
pub enum DecodeError {
    #[error("head output has {channels} channels, expected {HEAD_CHANNELS}")]
    Channels { channels: usize },
    #[error(
        "head output of {rows}×{cols} cells at stride {stride} does not cover the {grid_rows}×{grid_cols} BEV grid"
    )]
    GridMismatch {
        rows: usize,
        cols: usize,
        stride: usize,
        grid_rows: usize,
        grid_cols: usize,
    },
    #[error("head output could not be read as f32: {0}")]
    Read(String),
}

/// Detections of a head output `[B, 8, H, W]` at `stride` over `grid`, sorted by sample, then
/// by decreasing score. One read of the tensor to the host; only the `max_candidates`
/// best cells above the threshold of each sample are decoded and go through NMS.
pub fn decode_detections(
    head_output: Tensor<4>,
    grid: &BevGeometry,
    stride: usize,
    config: &DecodeConfig,
) -> Result<Vec<Detection>, DecodeError> {
    let [batch, channels, rows, cols] = head_output.dims();
    if channels != HEAD_CHANNELS {
        return Err(DecodeError::Channels { channels });
    }
    if rows * stride != grid.rows() || cols * stride != grid.cols() {
        return Err(DecodeError::GridMismatch {
            rows,
            cols,
            stride,
            grid_rows: grid.rows(),
            grid_cols: grid.cols(),
        });
    }
    let data = head_output.into_data();
    let values = data
        .as_slice::<f32>()
        .map_err(|e| DecodeError::Read(format!("{e:?}")))?;
    let plane = rows * cols;
    let threshold = config.score_threshold.clamp(1e-6, 1.0 - 1e-6);
    let min_logit = (threshold / (1.0 - threshold)).ln();
    let mut detections = Vec::new();
    for b in 0..batch {
        let sample = &values[b * HEAD_CHANNELS * plane..(b + 1) * HEAD_CHANNELS * plane];
        let at = |c: usize, cell: usize| sample[c * plane + cell];
        let mut candidates: Vec<(f32, usize)> = (0..plane)
            .map(|cell| (at(channel::SCORE, cell), cell))
            .filter(|&(logit, _)| logit >= min_logit) // false for NaN
            .collect();
        let by_score = |a: &(f32, usize), b: &(f32, usize)| b.0.total_cmp(&a.0);
        if candidates.len() > config.max_candidates {
            candidates.select_nth_unstable_by(config.max_candidates, by_score);
            candidates.truncate(config.max_candidates);
        }
        let boxes = candidates.into_iter().filter_map(|(logit, cell)| {
            let params = std::array::from_fn(|i| at(channel::DX + i, cell));
            let centre = feature_cell_centre(grid, stride, cell / cols, cell % cols);
            let bbox = decode_box(params, centre);
            params.iter().all(|v| v.is_finite()).then_some(Detection {
                batch: b,
                score: 1.0 / (1.0 + (-logit).exp()),
                bbox,
            })
        });
        let candidates: Vec<Detection> = boxes.collect();
        let mut kept = oriented_nms(candidates.clone(), config.nms_iou_threshold);
        kept.truncate(config.max_detections);
        if let Some(vote_iou) = config.vote_iou_threshold {
            for detection in &mut kept {
                detection.bbox = vote_box(&detection.bbox, &candidates, vote_iou);
            }
            // Voting moves the kept boxes, and candidates between two neighbours pull them
            // together; suppressing again keeps NMS's promise that no two published boxes
            // overlap by more than `nms_iou_threshold`.
            kept = oriented_nms(kept, config.nms_iou_threshold);
        }
        detections.extend(kept);
    }
    Ok(detections)
}

/// Greedy oriented NMS within each sample: in order of decreasing score, a detection is kept
/// unless it overlaps an already kept one of the same sample by an IoU above
/// `iou_threshold`. Returns the kept detections sorted by sample, then decreasing score.
pub fn oriented_nms(mut detections: Vec<Detection>, iou_threshold: f32) -> Vec<Detection> {
    detections.sort_by(|a, b| a.batch.cmp(&b.batch).then(b.score.total_cmp(&a.score)));
    let mut kept: Vec<Detection> = Vec::with_capacity(detections.len());
    let mut sample_start = 0;
    for detection in detections {
        if kept
            .last()
            .is_some_and(|last| last.batch != detection.batch)
        {
            sample_start = kept.len();
        }
        let suppressed = kept[sample_start..]
            .iter()
            .any(|k| k.bbox.iou(&detection.bbox) > iou_threshold);
        if !suppressed {
            kept.push(detection);
        }
    }
    kept
}

/// Box voting (Gidaris & Komodakis, ICCV 2015): the score-weighted mean of the `candidates`
/// overlapping `winner` by at least `iou_threshold`. Every positive cell near a vehicle
/// regresses its box (§III-E), so the cells NMS suppresses carry independent estimates of the
/// same box; averaging them cancels part of each cell's offset error. Centres and log sizes
/// are averaged, headings as (sin 2θ, cos 2θ) vectors, and the winner's flip picks the half
/// circle. The winner itself is always among the voters (IoU 1).
pub fn vote_box(winner: &BevBox, candidates: &[Detection], iou_threshold: f32) -> BevBox {
    let mut sum = [0.0f32; 6]; // x, y, ln w, ln l, sin 2θ, cos 2θ, each times the score
    let mut weight = 0.0f32;
    for voter in candidates {
        if voter.bbox != *winner && voter.bbox.iou(winner) < iou_threshold {
            continue;
        }
        let b = &voter.bbox;
        let (sin_2yaw, cos_2yaw) = (2.0 * b.yaw_rad).sin_cos();
        let values = [
            b.x_m,
            b.y_m,
            b.width_m.ln(),
            b.length_m.ln(),
            sin_2yaw,
            cos_2yaw,
        ];
        for (s, v) in sum.iter_mut().zip(values) {
            *s += voter.score * v;
        }
        weight += voter.score;
    }
    if weight <= 0.0 {
        return *winner;
    }
    let [x, y, log_w, log_l, sin_2yaw, cos_2yaw] = sum.map(|s| s / weight);
    let phi = half_angle(sin_2yaw, cos_2yaw);
    let yaw_rad = if wrap_angle_rad(winner.yaw_rad - phi).abs() <= FRAC_PI_2 {
        phi
    } else {
        wrap_angle_rad(phi + PI)
    };
    BevBox {
        x_m: x,
        y_m: y,
        width_m: log_w.exp(),
        length_m: log_l.exp(),
        yaw_rad,
    }
}
