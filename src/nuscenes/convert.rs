//! One scene → one bag. Everything is resolved and checked first (tables, calibrations, every
//! blob's presence and size), so a broken dataroot fails before the bag exists; a failure
//! while writing removes the half-written bag.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use super::blobs::{check_image_file, check_point_file, read_jpeg, read_point_cloud};
use super::database::NuScenes;
use super::labels::{ground_truth, LabelConfig};
use super::pose::Origin;
use super::schema::{CalibratedSensor, SampleData, Scene};
use super::track::{vehicle_tracks, Track};
use super::{NuScenesError, MAP_FRAME};
use crate::bag::BagWriter;
use crate::ros::msgs::geometry_msgs::TransformStamped;
use crate::ros::msgs::sensor_msgs::{CameraInfo, RegionOfInterest};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::tf2_msgs::TFMessage;

const LIDAR_CHANNEL: &str = "LIDAR_TOP";
const CAMERA_CHANNEL: &str = "CAM_FRONT";

// The simulator's topics, so node, replay and training treat both sources alike.
use crate::sim::topics::{
    CAMERA_IMAGE as CAMERA_IMAGE_TOPIC, CAMERA_INFO as CAMERA_INFO_TOPIC,
    GROUND_TRUTH as GROUND_TRUTH_TOPIC, LIDAR as LIDAR_TOPIC, TF as TF_TOPIC,
    TF_STATIC as TF_STATIC_TOPIC,
};

const BASE_FRAME: &str = "base_link";
const LIDAR_FRAME: &str = "lidar";
const CAMERA_FRAME: &str = "camera_front";

/// Largest image side accepted from `sample_data` [px].
const MAX_IMAGE_SIDE_PX: u32 = 1 << 16;

/// What to convert.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvertConfig {
    /// Write CAM_FRONT (images and camera info); off for a dataroot without camera blobs.
    pub camera: bool,
    pub labels: LabelConfig,
}

impl Default for ConvertConfig {
    fn default() -> Self {
        Self {
            camera: true,
            labels: LabelConfig::default(),
        }
    }
}

/// What a conversion wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvertSummary {
    pub scene: String,
    /// The log's location, e.g. `singapore-onenorth`.
    pub location: String,
    /// The bag directory written.
    pub bag_dir: PathBuf,
    /// LIDAR_TOP sweeps written (one ground-truth message each).
    pub lidar_sweeps: u64,
    /// Of those, the annotated keyframes.
    pub lidar_keyframes: u64,
    pub camera_images: u64,
    /// Vehicle instances of the scene.
    pub vehicle_tracks: u64,
    /// Boxes over all ground-truth messages.
    pub labelled_boxes: u64,
}

/// Loads the release `version` of `dataroot` and writes scene `scene_name` as the bag
/// directory `out` (which must not exist); `progress(done, total)` follows the sweeps.
pub fn convert_scene(
    dataroot: &Path,
    version: &str,
    scene_name: &str,
    out: &Path,
    config: &ConvertConfig,
    progress: impl FnMut(u64, u64),
) -> Result<ConvertSummary, NuScenesError> {
    NuScenes::load(dataroot, version)?.convert_scene(scene_name, out, config, progress)
}

impl NuScenes {
    /// Writes scene `scene_name` as the bag directory `out`; see [`convert_scene`].
    pub fn convert_scene(
        &self,
        scene_name: &str,
        out: &Path,
        config: &ConvertConfig,
        progress: impl FnMut(u64, u64),
    ) -> Result<ConvertSummary, NuScenesError> {
        config.labels.validate()?;
        let plan = Plan::new(self, scene_name, config)?;
        let (mut summary, bag_dir) = BagWriter::write_whole(out, |writer| {
            writer.set_latched(TF_STATIC_TOPIC);
            plan.write(writer, &config.labels, progress)
        })?;
        summary.bag_dir = bag_dir;
        Ok(summary)
    }
}

/// A reading of the scene, resolved.
struct Reading<'a> {
    data: &'a SampleData,
    stamp_ns: i64,
    path: PathBuf,
}

/// CAM_FRONT's fixed part.
struct Camera<'a> {
    readings: Vec<Reading<'a>>,
    base_from_camera: Isometry3<f64>,
    info: CameraInfo,
}

/// Everything the bag is written from, checked.
struct Plan<'a> {
    scene: &'a Scene,
    location: &'a str,
    lidar: Vec<Reading<'a>>,
    base_from_lidar: Isometry3<f64>,
    camera: Option<Camera<'a>>,
    /// `map_from_base` at each reading's stamp [ns].
    ego: BTreeMap<i64, Isometry3<f64>>,
    tracks: Vec<Track>,
}

/// Write order at one stamp: the pose first (TF must cover a sweep before it arrives).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Event {
    Tf,
    Image(usize),
    Sweep(usize),
}

impl<'a> Plan<'a> {
    fn new(
        db: &'a NuScenes,
        scene_name: &str,
        config: &ConvertConfig,
    ) -> Result<Self, NuScenesError> {
        let scene = db.scene_named(scene_name)?;
        let log = db.log.resolve(scene, "log_token", &scene.log_token)?;
        let samples = db.samples_of(scene)?;
        let lidar = readings(db, db.channel_in_scene(scene, samples[0], LIDAR_CHANNEL)?)?;
        for reading in &lidar {
            check_point_file(&reading.path)?;
        }
        let lidar_calibration = fixed_calibration(db, scene, LIDAR_CHANNEL, &lidar)?;
        let base_from_lidar = Origin::of(lidar_calibration)
            .isometry(lidar_calibration.translation, lidar_calibration.rotation)?;
        let camera = if config.camera {
            let chain = db.channel_in_scene(scene, samples[0], CAMERA_CHANNEL)?;
            Some(camera(db, scene, readings(db, chain)?)?)
        } else {
            None
        };
        let mut ego = BTreeMap::new();
        let camera_readings = camera.iter().flat_map(|c| &c.readings);
        for reading in lidar.iter().chain(camera_readings) {
            let d = reading.data;
            let pose = db
                .ego_pose
                .resolve(d, "ego_pose_token", &d.ego_pose_token)?;
            let map_from_base = Origin::of(pose).isometry(pose.translation, pose.rotation)?;
            ego.entry(reading.stamp_ns).or_insert(map_from_base);
        }
        Ok(Self {
            scene,
            location: &log.location,
            base_from_lidar,
            camera,
            ego,
            tracks: vehicle_tracks(db, &samples)?,
            lidar,
        })
    }

    fn write(
        &self,
        writer: &mut BagWriter,
        labels: &LabelConfig,
        mut progress: impl FnMut(u64, u64),
    ) -> Result<ConvertSummary, NuScenesError> {
        let images = self.camera.as_ref().map_or(&[][..], |c| &c.readings[..]);
        let mut events: Vec<(i64, Event)> = self.ego.keys().map(|&t| (t, Event::Tf)).collect();
        events.extend(
            images
                .iter()
                .enumerate()
                .map(|(i, r)| (r.stamp_ns, Event::Image(i))),
        );
        events.extend(
            self.lidar
                .iter()
                .enumerate()
                .map(|(i, r)| (r.stamp_ns, Event::Sweep(i))),
        );
        events.sort_unstable();
        let mut summary = ConvertSummary {
            scene: self.scene.name.clone(),
            location: self.location.to_owned(),
            bag_dir: PathBuf::new(),
            lidar_sweeps: 0,
            lidar_keyframes: 0,
            camera_images: 0,
            vehicle_tracks: self.tracks.len() as u64,
            labelled_boxes: 0,
        };
        let Some(&(start_ns, _)) = events.first() else {
            return Ok(summary);
        };
        let mut statics = vec![TransformStamped::at(
            start_ns,
            BASE_FRAME,
            LIDAR_FRAME,
            &self.base_from_lidar,
        )];
        if let Some(camera) = &self.camera {
            statics.push(TransformStamped::at(
                start_ns,
                BASE_FRAME,
                CAMERA_FRAME,
                &camera.base_from_camera,
            ));
        }
        writer.write(
            TF_STATIC_TOPIC,
            start_ns,
            &TFMessage {
                transforms: statics,
            },
        )?;
        let total = self.lidar.len() as u64;
        for (stamp_ns, event) in events {
            match event {
                Event::Tf => {
                    let map_from_base = &self.ego[&stamp_ns];
                    let tf = TransformStamped::at(stamp_ns, MAP_FRAME, BASE_FRAME, map_from_base);
                    writer.write(
                        TF_TOPIC,
                        stamp_ns,
                        &TFMessage {
                            transforms: vec![tf],
                        },
                    )?;
                }
                Event::Image(i) => {
                    let camera = self.camera.as_ref().expect("images come from the camera");
                    let reading = &camera.readings[i];
                    let info = CameraInfo {
                        header: Header::at(stamp_ns, CAMERA_FRAME),
                        ..camera.info.clone()
                    };
                    writer.write(CAMERA_INFO_TOPIC, stamp_ns, &info)?;
                    let image = read_jpeg(&reading.path, Header::at(stamp_ns, CAMERA_FRAME))?;
                    writer.write(CAMERA_IMAGE_TOPIC, stamp_ns, &image)?;
                    summary.camera_images += 1;
                }
                Event::Sweep(i) => {
                    let reading = &self.lidar[i];
                    let cloud = read_point_cloud(&reading.path, Header::at(stamp_ns, LIDAR_FRAME))?;
                    writer.write(LIDAR_TOPIC, stamp_ns, &cloud)?;
                    let truth = ground_truth(&self.tracks, stamp_ns, labels);
                    summary.labelled_boxes += truth.actors.len() as u64;
                    writer.write(GROUND_TRUTH_TOPIC, stamp_ns, &truth)?;
                    summary.lidar_sweeps += 1;
                    summary.lidar_keyframes += u64::from(reading.data.is_key_frame);
                    progress(summary.lidar_sweeps, total);
                }
            }
        }
        Ok(summary)
    }
}

fn readings<'a>(
    db: &NuScenes,
    chain: Vec<&'a SampleData>,
) -> Result<Vec<Reading<'a>>, NuScenesError> {
    chain
        .into_iter()
        .map(|data| {
            Ok(Reading {
                stamp_ns: Origin::of(data).stamp_ns("timestamp", data.timestamp)?,
                path: db.blob_path(data)?,
                data,
            })
        })
        .collect()
}

/// The calibration shared by all `readings` of `channel` (nuScenes calibrates per log).
fn fixed_calibration<'a>(
    db: &'a NuScenes,
    scene: &Scene,
    channel: &str,
    readings: &[Reading<'_>],
) -> Result<&'a CalibratedSensor, NuScenesError> {
    let first = db.calibration_of(readings[0].data)?;
    for reading in &readings[1..] {
        let c = db.calibration_of(reading.data)?;
        let same = c.translation == first.translation
            && c.rotation == first.rotation
            && c.camera_intrinsic == first.camera_intrinsic;
        if !same {
            return Err(NuScenesError::CalibrationChanged {
                scene: scene.name.clone(),
                channel: channel.to_owned(),
            });
        }
    }
    Ok(first)
}

fn camera<'a>(
    db: &'a NuScenes,
    scene: &Scene,
    readings: Vec<Reading<'a>>,
) -> Result<Camera<'a>, NuScenesError> {
    for reading in &readings {
        check_image_file(&reading.path)?;
    }
    let calibration = fixed_calibration(db, scene, CAMERA_CHANNEL, &readings)?;
    let origin = Origin::of(calibration);
    let base_from_camera = origin.isometry(calibration.translation, calibration.rotation)?;
    let rows = &calibration.camera_intrinsic;
    let k: Vec<f64> = rows.iter().flatten().copied().collect();
    if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) || k.iter().any(|v| !v.is_finite()) {
        return Err(origin.invalid(
            "camera_intrinsic",
            format!("{rows:?} is not a finite 3 × 3 matrix"),
        ));
    }
    let first = readings[0].data;
    let size_ok = |px: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&px);
    let mismatched = readings
        .iter()
        .find(|r| r.data.width != first.width || r.data.height != first.height);
    if !size_ok(first.width) || !size_ok(first.height) || mismatched.is_some() {
        let culprit = mismatched.map_or(first, |r| r.data);
        return Err(Origin::of(culprit).invalid(
            "width",
            format!(
                "{} × {} px is not the scene's one image size (1 to {MAX_IMAGE_SIDE_PX} px)",
                culprit.width, culprit.height
            ),
        ));
    }
    let info = CameraInfo {
        header: Header::default(),
        height: first.height,
        width: first.width,
        // nuScenes images come undistorted: zero coefficients of the usual model.
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8]],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    };
    Ok(Camera {
        readings,
        base_from_camera,
        info,
    })
}
