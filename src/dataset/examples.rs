//! Training examples from the simulator: each [`TrainingSample`] goes through the same
//! [`Frontend`] the node runs (its `/tf_static`, `/tf`, `/map` and sweeps, in that order), and
//! its ground truth (in `map`) is moved into `base_link` at the sample's stamp
//! ([`ground_truth_in_base`], which evaluation scores against). Training labels leave out actors with
//! no LiDAR return, as the paper does, and those centred outside the BEV grid (the detector
//! cannot see them).

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};
use nalgebra::{Isometry3, Point3, Quaternion as NaQuaternion, UnitQuaternion, Vector3};
use rand::{rngs::StdRng, Rng, SeedableRng};
use rayon::prelude::*;
use thiserror::Error;

use super::selection::{FrameSelection, FrameSelector};
use crate::bev::{BevGeometry, BevTensor};
use crate::boxes::BevBox;
use crate::camera::{decode_compressed_image, CameraImage, CameraIntrinsics, ImageLimits};
use crate::config::PerceptionConfig;
use crate::frontend::{Frontend, FrontendError, MapSource};
use crate::metrics::EvalActor;
use crate::model::labels::{FUTURE_STEPS, FUTURE_STEP_S};
use crate::model::network::{InteractionTransformerNet, NetError};
use crate::model::{ActorLabel, CameraFrame, FrameCameras, InputFormat, PlannedCameras};
use crate::ros::msgs::geometry_msgs::Quaternion;
use crate::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage};
use crate::sim::{SceneDraw, SimConfig, SimError, TrainingSample, TrainingSamples};
use crate::tf::{TfBuffer, TfConfig, TfError};

/// A future state counts for a waypoint when stamped within this of it [ns].
const STAMP_TOLERANCE_NS: i64 = 1_000_000;

/// Why a sample could not become an example.
#[derive(Debug, Error)]
pub enum DataError {
    #[error("simulating seed {seed}: {source}")]
    Sim { seed: u64, source: Box<SimError> },
    #[error("front end: {0}")]
    Frontend(Box<FrontendError>),
    #[error("bad front-end config: {0}")]
    Config(String),
    #[error("sample at {stamp_ns} ns holds no sweep")]
    NoSweep { stamp_ns: i64 },
    #[error("no `{fixed}` → `{base}` transform at the sample stamp: {source}")]
    Transform {
        fixed: String,
        base: String,
        source: Box<TfError>,
    },
    #[error("label {track_id}: non-finite or non-positive box")]
    BadLabel { track_id: u32 },
    #[error("a BEV tensor of {len} values is too large for 32-bit indices")]
    TooLarge { len: usize },
    #[error("the sample's camera: {0}")]
    Camera(String),
    #[error("{got} examples of {channels}×{rows}×{cols} BEV values expected, one has {len}")]
    BatchShape {
        got: usize,
        channels: usize,
        rows: usize,
        cols: usize,
        len: usize,
    },
}

impl From<FrontendError> for DataError {
    fn from(e: FrontendError) -> Self {
        Self::Frontend(Box::new(e))
    }
}

impl DataError {
    pub(crate) fn sim(seed: u64, source: SimError) -> Self {
        Self::Sim {
            seed,
            source: Box::new(source),
        }
    }
}

/// A sample as the model sees it, with the whole ground truth beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleFrame {
    /// The front end's tensor of the sample's newest sweep.
    pub bev: BevTensor,
    /// The newest sweep's returns as the front end kept them ([`crate::frontend::BevFrame::returns`]).
    pub returns: Vec<[f32; 3]>,
    /// The newest sweep's sensor, x and y in `base_link` [m].
    pub sensor_xy_m: [f32; 2],
    /// Every labelled actor, in `base_link` of the sample's stamp ([`ground_truth_in_base`]).
    pub ground_truth: Vec<EvalActor>,
    /// Pose of that `base_link` in `map`.
    pub map_from_base: Isometry3<f64>,
    /// The sample's camera, when the builder was asked for it and the sample has one.
    pub camera: Option<ExampleCamera>,
}

/// A sample's camera as the image stream takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ExampleCamera {
    /// At the image stream's input size.
    pub image: CameraImage,
    /// Calibrated for `image`.
    pub intrinsics: CameraIntrinsics,
    /// Maps the sample's `base_link` points into the camera's optical frame (TF at the
    /// image's stamp, as the node places it; the image may be up to a camera period older
    /// than the sweep).
    pub camera_from_base: Isometry3<f64>,
}

impl ExampleCamera {
    /// A sample's camera as the node holds it: the image decoded, its calibration read, and
    /// placed by `tf` (`base_frame` → the image's frame at its stamp).
    pub fn decode(
        info: &CameraInfo,
        compressed: &CompressedImage,
        tf: &TfBuffer,
        base_frame: &str,
    ) -> Result<Self, DataError> {
        let error = |e: &dyn std::fmt::Display| DataError::Camera(e.to_string());
        let image =
            decode_compressed_image(compressed, &ImageLimits::default()).map_err(|e| error(&e))?;
        let intrinsics = CameraIntrinsics::from_camera_info(info).map_err(|e| error(&e))?;
        let camera_from_base = tf
            .lookup(&image.frame_id, base_frame, image.stamp_ns)
            .map_err(|e| error(&e))?;
        Ok(Self {
            image,
            intrinsics,
            camera_from_base,
        })
    }

    /// This camera with its image resized to `input_px` `[width, height]`, and its
    /// calibration with it.
    pub fn resized(&self, input_px: [u32; 2]) -> Result<Self, DataError> {
        let intrinsics = self
            .intrinsics
            .resized(input_px)
            .ok_or_else(|| DataError::Camera("a zero input size".into()))?;
        Ok(Self {
            image: self.image.resized(input_px),
            intrinsics,
            camera_from_base: self.camera_from_base,
        })
    }

    /// The camera as the model takes it.
    pub fn frame(&self) -> CameraFrame<'_> {
        CameraFrame {
            image: &self.image,
            intrinsics: &self.intrinsics,
            camera_from_base: self.camera_from_base,
        }
    }
}

/// One model input and its labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// `[C, H, W]` row-major BEV values, as the front end built them.
    pub bev: SparseBev,
    /// In `base_link` of the sample's stamp.
    pub labels: Vec<ActorLabel>,
    pub camera: Option<ExampleCamera>,
}

/// A BEV tensor's non-zero values and their flat indices, exactly.
///
/// Training holds every example in memory, and most of a LiDAR occupancy grid is empty: the
/// compact input (42 × 256 × 256 f32, 11 MiB dense) takes about 2 MiB this way (2 048 training
/// frames in 4 GiB), so the same memory holds five times the distinct frames. Densified per
/// batch ([`stack`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SparseBev {
    len: usize,
    indices: Vec<u32>,
    values: Vec<f32>,
}

impl SparseBev {
    /// `None` when `dense` is too long for 32-bit indices.
    pub fn from_dense(dense: &[f32]) -> Option<Self> {
        u32::try_from(dense.len()).ok()?;
        let (indices, values) = dense
            .iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(i, v)| (i as u32, *v))
            .unzip();
        Some(Self {
            len: dense.len(),
            indices,
            values,
        })
    }

    /// Values of the dense tensor, zeros included.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Values that are not zero.
    pub fn nonzero_count(&self) -> usize {
        self.values.len()
    }

    /// The dense tensor, appended to `out`.
    pub fn extend_dense(&self, out: &mut Vec<f32>) {
        let start = out.len();
        out.resize(start + self.len, 0.0);
        let dense = &mut out[start..];
        for (&i, &v) in self.indices.iter().zip(&self.values) {
            dense[i as usize] = v;
        }
    }

    pub fn to_dense(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.len);
        self.extend_dense(&mut out);
        out
    }
}

/// Turns simulator samples into examples through the node's front end.
#[derive(Debug, Clone)]
pub struct ExampleBuilder {
    perception: PerceptionConfig,
    /// Where each frame's map comes from (default: the sample's GridMap).
    map: MapSource,
    /// The image stream's input size `[width, height]` [px]: build the samples' cameras too.
    camera_input_px: Option<[u32; 2]>,
    /// Share of [`Self::examples`]' frames built with no map, and the seed of that draw.
    map_free: Option<(f64, u64)>,
}

impl ExampleBuilder {
    pub fn new(perception: PerceptionConfig) -> Result<Self, DataError> {
        perception
            .bev
            .validate()
            .map_err(|e| DataError::Config(e.to_string()))?;
        Ok(Self {
            perception,
            map: MapSource::Messages,
            camera_input_px: None,
            map_free: None,
        })
    }

    /// Renders the simulator's front camera too and keeps it, resized to `input_px`
    /// `[width, height]`, for an image stream of that input size.
    pub fn with_camera(self, input_px: [u32; 2]) -> Self {
        Self {
            camera_input_px: Some(input_px),
            ..self
        }
    }

    /// Builds every frame as the node does with no map (zero map channels).
    pub fn without_map(self) -> Self {
        self.with_map_source(MapSource::Without)
    }

    /// Builds a `share` of [`Self::examples`]' frames with no map (the draw seeded by `seed`
    /// and the scene's seed, so the same frames each time): how training meets the node's
    /// map-free frames, whose ground is estimated rather than the map's.
    pub fn with_map_free_share(self, share: f64, seed: u64) -> Self {
        Self {
            map_free: (share > 0.0).then_some((share, seed)),
            ..self
        }
    }

    /// Builds every frame with the map from `map` instead of the sample's GridMap.
    pub fn with_map_source(self, map: MapSource) -> Self {
        Self { map, ..self }
    }

    pub fn perception(&self) -> &PerceptionConfig {
        &self.perception
    }

    /// The BEV tensor of the sample's newest sweep and every labelled actor in `base_link`.
    pub fn frame(&self, sample: &TrainingSample) -> Result<SampleFrame, DataError> {
        let mut frontend = Frontend::new(self.perception.clone())
            .map_err(|e| DataError::Config(e.to_string()))?
            .with_map_source(self.map.clone());
        let mut tf = TfBuffer::new(TfConfig::default());
        frontend.on_tf(&sample.tf_static, true)?;
        for msg in &sample.tf {
            frontend.on_tf(msg, false)?;
            tf.insert_message(msg, false)
                .map_err(|e| DataError::from(FrontendError::from(e)))?;
        }
        frontend.on_grid_map(&sample.map)?;
        let camera = match (self.camera_input_px, &sample.camera) {
            (Some(input_px), Some((info, compressed))) => {
                let base_frame = &self.perception.sweeps.base_frame;
                Some(
                    ExampleCamera::decode(info, compressed, frontend.tf(), base_frame)?
                        .resized(input_px)?,
                )
            }
            _ => None,
        };
        let (last, earlier) = sample.sweeps.split_last().ok_or(DataError::NoSweep {
            stamp_ns: sample.stamp_ns,
        })?;
        for sweep in earlier {
            frontend.on_point_cloud(sweep)?;
        }
        let newest = frontend.on_point_cloud(last)?;
        let (bev, returns, sensor_xy_m) = (
            newest.tensor.clone(),
            newest.returns.to_vec(),
            newest.sensor_xy_m,
        );
        let (fixed, base) = (
            &self.perception.sweeps.fixed_frame,
            &self.perception.sweeps.base_frame,
        );
        let map_from_base =
            tf.lookup(fixed, base, sample.stamp_ns)
                .map_err(|source| DataError::Transform {
                    fixed: fixed.clone(),
                    base: base.clone(),
                    source: Box::new(source),
                })?;
        let ground_truth =
            ground_truth_in_base(&sample.labels, &map_from_base.inverse(), sample.stamp_ns)?;
        Ok(SampleFrame {
            bev,
            returns,
            sensor_xy_m,
            ground_truth,
            map_from_base,
            camera,
        })
    }

    /// The BEV tensor of the sample's newest sweep and its labels.
    pub fn example(&self, sample: &TrainingSample) -> Result<Example, DataError> {
        let frame = self.frame(sample)?;
        let bev = SparseBev::from_dense(&frame.bev.data).ok_or(DataError::TooLarge {
            len: frame.bev.data.len(),
        })?;
        Ok(Example {
            bev,
            labels: training_labels(frame.ground_truth, &self.perception.bev.grid),
            camera: frame.camera,
        })
    }

    /// The examples of the frames `selection` keeps of the first `frames_per_scene` of each
    /// seed of `seeds` (the scenario `scenes` gives that seed), in seed order; scenes are
    /// simulated in parallel.
    pub fn examples(
        &self,
        scenes: &SceneDraw,
        seeds: Range<u64>,
        frames_per_scene: usize,
        selection: FrameSelection,
    ) -> Result<Vec<Example>, DataError> {
        let map_free = self.clone().without_map();
        let scenes: Vec<Result<Vec<Example>, DataError>> = seeds
            .into_par_iter()
            .map(|seed| {
                let mut selector = FrameSelector::new(selection);
                let mut examples = Vec::new();
                let with_camera = self.camera_input_px.is_some();
                let mut draw = self
                    .map_free
                    .map(|(share, draw_seed)| (share, StdRng::seed_from_u64(draw_seed ^ seed)));
                let mut example = |kept: &TrainingSample| {
                    let without_map = draw
                        .as_mut()
                        .is_some_and(|(share, rng)| rng.random_bool(*share));
                    if without_map {
                        map_free.example(kept)
                    } else {
                        self.example(kept)
                    }
                };
                let samples =
                    scene_samples(&scenes.scene(seed), seed, frames_per_scene, with_camera)?;
                for sample in samples {
                    for (_, kept) in selector.push(sample?) {
                        examples.push(example(&kept)?);
                    }
                }
                for (_, kept) in selector.finish() {
                    examples.push(example(&kept)?);
                }
                Ok(examples)
            })
            .collect();
        let mut examples = Vec::new();
        for scene in scenes {
            examples.extend(scene?);
        }
        Ok(examples)
    }
}

/// The first `frames` samples of scenario `template` with its seed replaced by `seed`, with the
/// front camera rendered when `with_camera`.
pub fn scene_samples(
    template: &SimConfig,
    seed: u64,
    frames: usize,
    with_camera: bool,
) -> Result<impl Iterator<Item = Result<TrainingSample, DataError>>, DataError> {
    let config = SimConfig {
        seed,
        ..template.clone()
    };
    let samples = TrainingSamples::new(config, with_camera).map_err(|e| DataError::sim(seed, e))?;
    Ok(samples
        .take(frames)
        .map(move |sample| sample.map_err(|e| DataError::sim(seed, e))))
}

/// Heading about `base_link` z [rad] of the `map` heading `yaw_map_rad`, as seen through
/// `base_from_map` (the ego may be pitched or rolled on sloped ground).
fn yaw_in_base(base_from_map: &Isometry3<f64>, rotation_map: &UnitQuaternion<f64>) -> f64 {
    let forward = base_from_map.rotation * (rotation_map * Vector3::x());
    forward.y.atan2(forward.x)
}

fn rotation(q: &Quaternion) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(NaQuaternion::new(q.w, q.x, q.y, q.z))
}

/// Every actor of one frame's ground truth (in `map`) in `base_link` at `stamp_ns`, seen or
/// not, wherever it is: waypoint k (k = 1..6) is the future state stamped
/// `stamp_ns + k · 0.5 s`, `None` where there is none. Errors on a non-finite or empty box.
pub fn ground_truth_in_base(
    truth: &GroundTruthActors,
    base_from_map: &Isometry3<f64>,
    stamp_ns: i64,
) -> Result<Vec<EvalActor>, DataError> {
    truth
        .actors
        .iter()
        .map(|actor| {
            let p = &actor.pose.position;
            let centre = base_from_map * Point3::new(p.x, p.y, p.z);
            let bbox = BevBox {
                x_m: centre.x as f32,
                y_m: centre.y as f32,
                length_m: actor.length as f32,
                width_m: actor.width as f32,
                yaw_rad: yaw_in_base(base_from_map, &rotation(&actor.pose.orientation)) as f32,
            };
            let finite = [
                bbox.x_m,
                bbox.y_m,
                bbox.length_m,
                bbox.width_m,
                bbox.yaw_rad,
            ]
            .iter()
            .all(|v| v.is_finite());
            if !(finite && bbox.length_m > 0.0 && bbox.width_m > 0.0) {
                return Err(DataError::BadLabel {
                    track_id: actor.track_id,
                });
            }
            let future = (0..FUTURE_STEPS)
                .map(|step| {
                    let wanted_ns = stamp_ns
                        + ((step + 1) as f64 * f64::from(FUTURE_STEP_S) * 1e9).round() as i64;
                    let state = actor.future.iter().find(|s| {
                        s.valid && (s.stamp.as_nanos() - wanted_ns).abs() <= STAMP_TOLERANCE_NS
                    })?;
                    let at = base_from_map * Point3::new(state.x, state.y, state.z);
                    let yaw = yaw_in_base(
                        base_from_map,
                        &UnitQuaternion::from_axis_angle(&Vector3::z_axis(), state.yaw),
                    );
                    let pose = [at.x as f32, at.y as f32, yaw as f32];
                    pose.iter().all(|v| v.is_finite()).then_some(pose)
                })
                .collect();
            Ok(EvalActor {
                track_id: actor.track_id,
                bbox,
                class: actor.classification.vehicle_class(),
                num_lidar_points: actor.num_lidar_points,
                future,
            })
        })
        .collect()
}

/// Ground truth of one frame (in `map`) as [`ActorLabel`]s in `base_link` at `stamp_ns`:
/// [`ground_truth_in_base`], keeping the actors seen by at least one LiDAR point and centred inside
/// `grid`.
pub fn labels_in_base(
    truth: &GroundTruthActors,
    base_from_map: &Isometry3<f64>,
    stamp_ns: i64,
    grid: &BevGeometry,
) -> Result<Vec<ActorLabel>, DataError> {
    Ok(training_labels(
        ground_truth_in_base(truth, base_from_map, stamp_ns)?,
        grid,
    ))
}

/// The actors training learns from: seen by the LiDAR and centred inside `grid`.
fn training_labels(actors: Vec<EvalActor>, grid: &BevGeometry) -> Vec<ActorLabel> {
    actors
        .into_iter()
        .filter(|a| a.num_lidar_points > 0 && grid.cell_of(a.bbox.x_m, a.bbox.y_m).is_some())
        .map(|a| ActorLabel {
            bbox: a.bbox,
            class: a.class,
            future_valid: a.future.iter().map(Option::is_some).collect(),
            future: a.future.iter().map(|w| w.unwrap_or([0.0; 3])).collect(),
        })
        .collect()
}

/// A batch on the device: `bev` `[B, C, H, W]` and the labels of each sample.
#[derive(Debug, Clone)]
pub struct Batch {
    pub bev: Tensor<4>,
    pub labels: Vec<Vec<ActorLabel>>,
}

/// Stacks `examples` into one batch on `device`, in the network's `input` shape and encoding.
pub fn stack(
    examples: &[&Example],
    input: &InputFormat,
    device: &Device,
) -> Result<Batch, DataError> {
    stack_with(examples, input, device, |_, _| {})
}

/// [`stack`], with `edit` applied to each example's dense tensor (before the encoding) and
/// labels first (training's augmentation).
pub fn stack_with(
    examples: &[&Example],
    input: &InputFormat,
    device: &Device,
    mut edit: impl FnMut(&mut [f32], &mut Vec<ActorLabel>),
) -> Result<Batch, DataError> {
    stack_each(examples, input, device, |_, values, labels| {
        edit(values, labels);
        Ok(())
    })
}

/// [`stack_with`] for `net`: `edit` may also drop or move each example's camera, and, when its
/// detector has a camera stream, the cameras left are planned for fusion
/// ([`InteractionTransformerNet::plan_cameras`]; `None` when none is left or without a
/// stream).
pub fn stack_fused(
    examples: &[&Example],
    net: &InteractionTransformerNet,
    device: &Device,
    mut edit: impl FnMut(&mut [f32], &mut Vec<ActorLabel>, &mut Option<ExampleCamera>),
) -> Result<(Batch, Option<PlannedCameras>), DataError> {
    let input = net.input_format();
    let [channels, rows, cols] = input.shape;
    let fusion_error = |e: NetError| DataError::Camera(e.to_string());
    let fuses = net.has_image_stream();
    let (mut cameras, mut heights) = (Vec::new(), Vec::new());
    let batch = stack_each(examples, &input, device, |example, values, labels| {
        let mut camera = example.camera.clone();
        edit(values, labels, &mut camera);
        if !fuses {
            return Ok(());
        }
        let frame = BevTensor {
            channels,
            rows,
            cols,
            data: values.to_vec(),
        };
        heights.push(net.cell_heights(&frame).map_err(fusion_error)?);
        cameras.push(camera);
        Ok(())
    })?;
    if !fuses {
        return Ok((batch, None));
    }
    let views: Vec<Vec<CameraFrame<'_>>> = cameras
        .iter()
        .map(|camera| camera.iter().map(ExampleCamera::frame).collect())
        .collect();
    let frames: Vec<FrameCameras<'_>> = heights
        .iter()
        .zip(&views)
        .map(|(cell_heights_m, cameras)| FrameCameras {
            cell_heights_m,
            cameras,
        })
        .collect();
    let planned = net.plan_cameras(&frames, device).map_err(fusion_error)?;
    Ok((batch, planned))
}

/// Densifies each example, lets `each` edit its tensor and labels, then encodes it.
fn stack_each(
    examples: &[&Example],
    input: &InputFormat,
    device: &Device,
    mut each: impl FnMut(&Example, &mut [f32], &mut Vec<ActorLabel>) -> Result<(), DataError>,
) -> Result<Batch, DataError> {
    let [channels, rows, cols] = input.shape;
    let len = channels * rows * cols;
    if let Some(bad) = examples.iter().find(|e| e.bev.len() != len) {
        return Err(DataError::BatchShape {
            got: examples.len(),
            channels,
            rows,
            cols,
            len: bad.bev.len(),
        });
    }
    let mut values = Vec::with_capacity(examples.len() * len);
    let mut labels = Vec::with_capacity(examples.len());
    for example in examples {
        let start = values.len();
        example.bev.extend_dense(&mut values);
        let mut example_labels = example.labels.clone();
        each(example, &mut values[start..], &mut example_labels)?;
        input.encode(&mut values[start..]);
        labels.push(example_labels);
    }
    Ok(Batch {
        bev: Tensor::from_data(
            TensorData::new(values, [examples.len(), channels, rows, cols]),
            device,
        ),
        labels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_bev_densifies_to_the_same_values() {
        let dense = [0.0, 0.25, 0.0, 0.0, 3.0, -1.5, 0.0, f32::MIN_POSITIVE];
        let sparse = SparseBev::from_dense(&dense).unwrap();
        assert_eq!((sparse.len(), sparse.nonzero_count()), (8, 4));
        assert_eq!(sparse.to_dense(), dense);
        let mut appended = vec![7.0];
        sparse.extend_dense(&mut appended);
        assert_eq!(appended[0], 7.0);
        assert_eq!(appended[1..], dense);

        let zeros = SparseBev::from_dense(&[0.0; 5]).unwrap();
        assert_eq!((zeros.nonzero_count(), zeros.to_dense()), (0, vec![0.0; 5]));
        assert!(SparseBev::from_dense(&[]).unwrap().is_empty());
    }

    /// FNV-1a over every bit of `labels`, so any change in any label shows.
    fn fingerprint(labels: &[ActorLabel]) -> u64 {
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let mut eat = |word: u32| {
            for byte in word.to_le_bytes() {
                hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for label in labels {
            let b = label.bbox;
            for v in [b.x_m, b.y_m, b.length_m, b.width_m, b.yaw_rad] {
                eat(v.to_bits());
            }
            for (pose, valid) in label.future.iter().zip(&label.future_valid) {
                pose.iter().for_each(|v| eat(v.to_bits()));
                eat(u32::from(*valid));
            }
        }
        hash
    }

    /// The labels of seed 3's first sample (recorded when samples began to wait for a full
    /// sweep history). If the simulator's output changes on purpose, re-record the values; a
    /// change here alone means the labels moved.
    #[test]
    fn labels_of_a_simulated_frame_are_unchanged() {
        let config = SimConfig {
            seed: 3,
            warmup_s: 20.0,
            ..SimConfig::default()
        }
        .scene_for_samples(PerceptionConfig::default().bev.max_sweeps, 1);
        let sample = TrainingSamples::new(config, false)
            .unwrap()
            .next()
            .unwrap()
            .unwrap();
        let builder = ExampleBuilder::new(PerceptionConfig::default()).unwrap();
        let labels = builder.example(&sample).unwrap().labels;
        let valid: usize = labels
            .iter()
            .map(|l| l.future_valid.iter().filter(|&&v| v).count())
            .sum();
        let dropped = sample.labels.actors.len() - labels.len();
        println!(
            "{} labels ({dropped} dropped), {valid} valid waypoints",
            labels.len()
        );
        assert_eq!((labels.len(), valid), (10, 60));
        assert_eq!(fingerprint(&labels), 0xc7c9_67ab_be02_1fb2);
    }
}
