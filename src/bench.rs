//! Whole-frame latency on a simulated frame: voxelization (the node's front end on the
//! frame's newest sweep), detector with decoding and NMS, and the Interaction Transformer, each as p50/p99
//! over `frames` runs, with the analytic FLOPs of one frame. The prediction stage runs on
//! exactly `actors` boxes (the best decoded detections, topped up with the frame's labels and
//! then with boxes on a ring), so its cost does not depend on how trained the weights are.
//! The network runs as the node runs it (batch norms folded, input encoded on the host). A
//! model with an image stream fuses the scene's front camera as the node would (the JPEG
//! decoded and the camera placed by TF before each frame's timing starts, as the node does on
//! arrival; resizing and planning the fusion are timed in the detector stage).
//!
//! Efficiency is a ratio, not a guess: after each timed frame, on the same cores and backend, a
//! large single-precision matrix product ([`PEAK_MATMUL_SIZE`]²) measures what the machine
//! reaches on the best-shaped work there is, and each stage's GFLOP/s is printed beside it.

use std::fmt;
use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};

use crate::boxes::BevBox;
use crate::config::PerceptionConfig;
use crate::dataset::{DataError, ExampleBuilder, ExampleCamera};
use crate::frontend::Frontend;
use crate::model::network::{ModelConfig, NetError};
use crate::model::prediction::{InteractionConfig, PredictorConfig, WAYPOINT_PARAMS};
use crate::model::{try_init_seeded, Detection};
use crate::sim::{SimConfig, TrainingSamples};

/// Side of the square f32 matrices whose product measures the backend's peak.
pub const PEAK_MATMUL_SIZE: usize = 2048;

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    pub model: ModelConfig,
    pub perception: PerceptionConfig,
    /// Timed frames (after one untimed warm-up frame).
    pub frames: usize,
    /// Actors the prediction stage runs on.
    pub actors: usize,
    /// The simulated scene the frame comes from.
    pub scene: SimConfig,
}

impl BenchConfig {
    pub fn new(model: ModelConfig, perception: PerceptionConfig) -> Self {
        let sweeps = perception.bev.max_sweeps;
        Self {
            model,
            perception,
            frames: 20,
            actors: 32,
            scene: SimConfig {
                warmup_s: 10.0,
                ..SimConfig::default()
            }
            .scene_for_samples(sweeps, 1),
        }
    }
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("model: {0}")]
    Net(#[from] NetError),
    #[error("data: {0}")]
    Data(#[from] DataError),
    #[error("{0}")]
    Invalid(String),
}

/// p50, p90 and p99 of one stage [ms] (nearest rank).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Percentiles {
    pub p50_ms: f64,
    pub p90_ms: f64,
    pub p99_ms: f64,
}

impl Percentiles {
    /// Of durations in seconds; `None` without samples.
    pub fn of(samples_s: Vec<f64>) -> Option<Self> {
        Self::of_ms(samples_s.into_iter().map(|s| s * 1e3).collect())
    }

    /// Of durations in milliseconds; `None` without samples.
    pub fn of_ms(mut samples_ms: Vec<f64>) -> Option<Self> {
        if samples_ms.is_empty() {
            return None;
        }
        samples_ms.sort_by(f64::total_cmp);
        Some(Self {
            p50_ms: nearest_rank(&samples_ms, 0.5),
            p90_ms: nearest_rank(&samples_ms, 0.9),
            p99_ms: nearest_rank(&samples_ms, 0.99),
        })
    }
}

/// Latency per stage and per frame, FLOPs per frame, and the backend's measured peak.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    pub frames: usize,
    pub actors: usize,
    /// Points of the sweeps voxelized into one frame.
    pub points: usize,
    pub voxelize: Percentiles,
    /// Backbone, head, score threshold and NMS (the head is read to the host to decode).
    pub detect: Percentiles,
    pub prediction: Percentiles,
    pub frame: Percentiles,
    /// Of it the image stream's, on every camera fused.
    pub image_flops: u64,
    /// Cameras the detector fused into the frame (0 without an image stream).
    pub cameras_fused: usize,
    /// Of the detect stage: resizing the camera images and planning their fusion.
    pub camera_planning: Percentiles,
    pub detector_flops: u64,
    pub prediction_flops: u64,
    /// GFLOP/s of a [`PEAK_MATMUL_SIZE`]² f32 matrix product on the same device, one after
    /// each timed frame, p50: the peak under the conditions the frames ran in (a shared
    /// machine's speed drifts by tens of percent within a minute).
    pub peak_gflops: f64,
}

impl BenchReport {
    /// GFLOP/s of the detector at its p50.
    pub fn detector_gflops(&self) -> f64 {
        self.detector_flops as f64 * 1e-6 / self.detect.p50_ms
    }

    /// GFLOP/s of the prediction stage at its p50.
    pub fn prediction_gflops(&self) -> f64 {
        self.prediction_flops as f64 * 1e-6 / self.prediction.p50_ms
    }

    /// Points voxelized per second [millions] at the front end's p50.
    pub fn voxelize_mpoints_per_s(&self) -> f64 {
        self.points as f64 * 1e-3 / self.voxelize.p50_ms
    }
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} frames, {} actors", self.frames, self.actors)?;
        let rate = |gflops: f64| {
            format!(
                "{gflops:6.1} GFLOP/s = {:4.1} % of peak",
                100.0 * gflops / self.peak_gflops
            )
        };
        for (name, p, rate) in [
            (
                "voxelize",
                self.voxelize,
                format!(
                    "{:6.1} M points/s ({} points)",
                    self.voxelize_mpoints_per_s(),
                    self.points
                ),
            ),
            ("detect", self.detect, rate(self.detector_gflops())),
            (
                "prediction",
                self.prediction,
                rate(self.prediction_gflops()),
            ),
            ("frame", self.frame, String::new()),
        ] {
            writeln!(
                f,
                "{name:>10}: p50 {:8.2} ms  p99 {:8.2} ms  {rate}",
                p.p50_ms, p.p99_ms
            )?;
        }
        writeln!(
            f,
            "     FLOPs: detector {:.3} G + prediction {:.3} G = {:.3} G per frame",
            self.detector_flops as f64 * 1e-9,
            self.prediction_flops as f64 * 1e-9,
            (self.detector_flops + self.prediction_flops) as f64 * 1e-9
        )?;
        writeln!(
            f,
            "   cameras: {} fused; image stream {:.3} G of the detector's FLOPs; resizing and \
             planning p50 {:.2} ms, p99 {:.2} ms of the detect stage",
            self.cameras_fused,
            self.image_flops as f64 * 1e-9,
            self.camera_planning.p50_ms,
            self.camera_planning.p99_ms
        )?;
        write!(
            f,
            "      peak: {:.1} GFLOP/s ({n} × {n} f32 matmul after each frame, p50; same backend and cores)",
            self.peak_gflops,
            n = PEAK_MATMUL_SIZE
        )
    }
}

/// The `q` quantile (0–1) of non-empty ascending `sorted` values, by nearest rank.
fn nearest_rank(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The p50 of `values` (as [`Percentiles`] ranks them); NaN without values.
fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    nearest_rank(&values, 0.5)
}

/// Two random `n × n` f32 matrices on a device, whose product measures the backend's peak.
struct PeakProbe {
    a: Tensor<2>,
    b: Tensor<2>,
    n: usize,
}

impl PeakProbe {
    fn new(device: &Device, n: usize) -> Self {
        let draw = || Tensor::<2>::random([n, n], Distribution::Uniform(-1.0, 1.0), device);
        Self {
            a: draw(),
            b: draw(),
            n,
        }
    }

    /// GFLOP/s of one product.
    fn gflops(&self) -> f64 {
        let started = Instant::now();
        let _ = self.a.clone().matmul(self.b.clone()).into_data(); // waits for the device
        2.0 * (self.n as f64).powi(3) / started.elapsed().as_secs_f64() * 1e-9
    }
}

/// Multiply–adds of one pass per pair and per actor of the Interaction Transformer (see its
/// evaluation order in [`crate::model::prediction::InteractionTransformer`]); other interaction
/// modules count their heads only.
fn pass_macs(config: &PredictorConfig) -> (u64, u64) {
    let Some(stage) = &config.second_stage else {
        return (0, 0);
    };
    let InteractionConfig::Transformer(t) = &stage.interaction else {
        return (0, 0);
    };
    let (d_f, d_k, d_fb, d_rb, d_h, d_e) = (
        t.d_feature,
        t.d_key,
        t.d_feature_branch,
        t.d_relative_branch,
        t.d_hidden,
        t.d_embedding,
    );
    // Embedding MLP (7 → d_e → d_e), W_K2 and its hidden block, the logit against Q W_outᵀ,
    // and the attention-weighted sums of both value branches.
    let per_pair = 7 * d_e + d_e * d_e + d_e * d_rb + d_rb * d_h + d_h + d_e + d_fb;
    // W_Q, W_K1 with its hidden block, Q W_outᵀ, W_V1, W_V2, output MLP and ResBlock.
    let per_actor = d_f * d_k
        + d_f * d_fb
        + d_fb * d_h
        + d_k * d_h
        + d_f * d_fb
        + d_e * d_rb
        + (d_fb + d_rb) * d_h
        + d_h * d_f
        + 2 * d_f * d_h;
    (per_pair as u64, per_actor as u64)
}

/// Analytic FLOPs (2 per multiply–add) of the prediction stage on `actors` actors.
pub fn prediction_flops(config: &PredictorConfig, actors: usize) -> u64 {
    let t = config.horizon_steps as u64;
    let n = actors as u64;
    let stage = config.second_stage.as_ref();
    let recurrent = stage.is_some_and(|s| s.recurrent);
    let refine = stage.is_some_and(|s| s.refine);
    let passes = match (stage.is_some(), recurrent, refine) {
        (false, _, _) => 0,
        (true, false, _) => 1,
        (true, true, false) => t,
        (true, true, true) => t + 1,
    };
    let (per_pair, per_actor) = pass_macs(config);
    let head = |outputs: u64| {
        (config.d_feature * config.d_hidden) as u64 + config.d_hidden as u64 * outputs
    };
    let heads = if recurrent {
        t * head(WAYPOINT_PARAMS as u64)
            + if refine {
                t * head(WAYPOINT_PARAMS as u64)
            } else {
                0
            }
    } else {
        head(t * WAYPOINT_PARAMS as u64)
    };
    2 * (passes * (n * n * per_pair + n * per_actor) + n * heads)
}

/// `wanted` boxes: the best `detections`, then `labels`, then boxes on a 20 m ring.
fn actor_boxes(detections: &[Detection], labels: &[BevBox], wanted: usize) -> Vec<Detection> {
    let ring = (0..wanted).map(|i| {
        let angle = i as f32 * std::f32::consts::TAU / wanted.max(1) as f32;
        BevBox {
            x_m: 20.0 * angle.cos(),
            y_m: 20.0 * angle.sin(),
            length_m: 4.5,
            width_m: 1.9,
            yaw_rad: angle,
        }
    });
    detections
        .iter()
        .map(|d| d.bbox)
        .chain(labels.iter().copied())
        .chain(ring)
        .take(wanted)
        .map(|bbox| Detection {
            batch: 0,
            score: 1.0,
            bbox,
        })
        .collect()
}

/// Runs the benchmark on `device`.
pub fn run(config: &BenchConfig, device: &Device) -> Result<BenchReport, BenchError> {
    if config.frames == 0 || config.frames > 10_000 {
        return Err(BenchError::Invalid(format!(
            "frames = {} outside 1..=10000",
            config.frames
        )));
    }
    if config.actors == 0 || config.actors > config.model.max_actors_per_sample {
        return Err(BenchError::Invalid(format!(
            "actors = {} outside 1..={}",
            config.actors, config.model.max_actors_per_sample
        )));
    }
    if config.model.bev != config.perception.bev {
        return Err(BenchError::Invalid(
            "model and front end use different BEV inputs".into(),
        ));
    }
    let net =
        try_init_seeded(device, config.scene.seed, || config.model.init(device))?.fold_batch_norm();
    let image_stream = config.model.detector.image.as_ref();
    let sample = TrainingSamples::new(config.scene.clone(), image_stream.is_some())
        .map_err(|source| DataError::sim(config.scene.seed, source))?
        .next()
        .ok_or_else(|| BenchError::Invalid("the scene gave no frame".into()))?
        .map_err(|source| DataError::sim(config.scene.seed, source))?;
    let example = ExampleBuilder::new(config.perception.clone())?.example(&sample)?;
    let labels: Vec<BevBox> = example.labels.iter().map(|l| l.bbox).collect();
    let (newest, earlier) = sample.sweeps.split_last().ok_or(DataError::NoSweep {
        stamp_ns: sample.stamp_ns,
    })?;
    let [_, h, w] = net.input_shape();
    let mut points = 0;
    let mut cameras_fused = 0;
    let mut camera_planning_s = Vec::with_capacity(config.frames);
    let mut times: [Vec<f64>; 4] = Default::default();
    let probe = PeakProbe::new(device, PEAK_MATMUL_SIZE);
    let mut peak = Vec::with_capacity(config.frames);
    for frame in 0..=config.frames {
        // A front end primed with TF, map and the earlier sweeps; the newest sweep is timed.
        let mut frontend = Frontend::new(config.perception.clone())
            .map_err(|e| BenchError::Invalid(e.to_string()))?;
        frontend
            .on_tf(&sample.tf_static, true)
            .map_err(DataError::from)?;
        for msg in &sample.tf {
            frontend.on_tf(msg, false).map_err(DataError::from)?;
        }
        frontend.on_grid_map(&sample.map).map_err(DataError::from)?;
        for sweep in earlier {
            frontend.on_point_cloud(sweep).map_err(DataError::from)?;
        }
        let base_frame = &config.perception.sweeps.base_frame;
        let camera = match (&sample.camera, image_stream) {
            (Some((info, compressed)), Some(_)) => Some(ExampleCamera::decode(
                info,
                compressed,
                frontend.tf(),
                base_frame,
            )?),
            _ => None,
        };
        let cameras: Vec<_> = camera.iter().map(ExampleCamera::frame).collect();
        let started = Instant::now();
        let bev = frontend.on_point_cloud(newest).map_err(DataError::from)?;
        let voxelized = started.elapsed().as_secs_f64();
        points = bev.stats.points_in;
        let found = net.detect_frame(bev.tensor, &cameras, device)?;
        cameras_fused = found.cameras_fused;
        let found_cameras_s = found.times.cameras_s;
        let detected = started.elapsed().as_secs_f64();
        let boxes = actor_boxes(&found.detections, &labels, config.actors);
        net.predict(found.features, &boxes)?;
        let done = started.elapsed().as_secs_f64();
        if frame > 0 {
            camera_planning_s.push(found_cameras_s);
            let stages = [voxelized, detected - voxelized, done - detected, done];
            for (series, value) in times.iter_mut().zip(stages) {
                series.push(value);
            }
            peak.push(probe.gflops());
        }
    }
    let image_flops = image_stream.map_or(0, |stream| {
        config.model.detector.image_flops(stream.input_hw())
    });
    let [voxelize, detect, prediction, frame] = times.map(Percentiles::of);
    let timed =
        |p: Option<Percentiles>| p.ok_or_else(|| BenchError::Invalid("no timed frame".into()));
    Ok(BenchReport {
        frames: config.frames,
        actors: config.actors,
        points,
        voxelize: timed(voxelize)?,
        detect: timed(detect)?,
        prediction: timed(prediction)?,
        frame: timed(frame)?,
        image_flops: cameras_fused as u64 * image_flops,
        cameras_fused,
        camera_planning: timed(Percentiles::of(camera_planning_s))?,
        detector_flops: config.model.detector.flops([h, w]) + cameras_fused as u64 * image_flops,
        prediction_flops: prediction_flops(&config.model.predictor, config.actors),
        peak_gflops: median(peak),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_ranks_as_percentiles_p50_does() {
        for values in [vec![3.0, 1.0, 2.0], vec![4.0, 1.0, 3.0, 2.0], vec![7.0]] {
            let p50 = Percentiles::of_ms(values.clone()).unwrap().p50_ms;
            assert_eq!(median(values), p50);
        }
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median(Vec::new()).is_nan());
    }
}
