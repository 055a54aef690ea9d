//! KITTI object frames → one bag. Every frame's files are found and size-checked first, so a
//! broken folder fails before the bag exists; a failure while writing removes the half-written
//! bag.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3};

use super::actors::ground_truth;
use super::calib::Calibration;
use super::labels::{read_labels, LabelOrigin};
use super::points::{check_point_file, read_points};
use super::{KittiError, BASE_FRAME, LIDAR_FRAME, MAP_FRAME};
use crate::bag::BagWriter;
use crate::files;
use crate::pointcloud::encode::{encode_point_cloud, CloudFields, PointRecord};
use crate::ros::msgs::geometry_msgs::TransformStamped;
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::sim::topics::{GROUND_TRUTH, LIDAR, TF, TF_STATIC};

/// Stamp of the first frame [ns]: one second after the epoch, clear of the zero stamp.
const FIRST_STAMP_NS: i64 = 1_000_000_000;
/// Frames are independent snapshots, stamped this far apart [ns] (a 10 Hz LiDAR's period).
const FRAME_PERIOD_NS: i64 = 100_000_000;
/// KITTI's Velodyne HDL-64E above the road [m] (the dataset's sensor setup page).
pub const KITTI_LIDAR_HEIGHT_M: f64 = 1.73;
/// Most frames converted into one bag.
const MAX_FRAMES: usize = 100_000;
/// Largest frame-id length accepted (KITTI's are six digits).
const MAX_ID_LEN: usize = 64;

/// What to convert and how the sensor sits.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvertConfig {
    /// Frame ids (file stems, e.g. `000042`) in bag order; `None`: every `velodyne/*.bin`, in
    /// id order.
    pub frames: Option<Vec<String>>,
    /// Height of the point cloud's origin above the road [m]: `base_link` is the road point
    /// under it, so the BEV's ground sits at `base_link` z = 0 as in the simulator.
    pub lidar_height_m: f64,
    /// Which point of a box the labels' `x y z` names.
    pub label_origin: LabelOrigin,
}

impl Default for ConvertConfig {
    fn default() -> Self {
        Self {
            frames: None,
            lidar_height_m: KITTI_LIDAR_HEIGHT_M,
            label_origin: LabelOrigin::BottomCentre,
        }
    }
}

impl ConvertConfig {
    fn validate(&self) -> Result<(), KittiError> {
        if self.lidar_height_m.is_finite() && (-10.0..=10.0).contains(&self.lidar_height_m) {
            Ok(())
        } else {
            Err(KittiError::InvalidConfig(format!(
                "LiDAR height {} m is not within ±10 m",
                self.lidar_height_m
            )))
        }
    }
}

/// What a conversion wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvertSummary {
    /// The bag directory written.
    pub bag_dir: PathBuf,
    /// Frames written (one sweep and one ground-truth message each).
    pub frames: u64,
    /// Points over all sweeps.
    pub points: u64,
    /// Vehicle boxes over all frames.
    pub vehicles: u64,
    /// Of those, boxes with at least one LiDAR point inside (what evaluation scores).
    pub observable_vehicles: u64,
    /// Pedestrians and cyclists (kept, with their classes).
    pub people: u64,
    /// Labelled objects of other kinds (animals, obstacles: dropped).
    pub dropped_objects: u64,
}

/// One frame's files.
struct Frame {
    points: PathBuf,
    label: PathBuf,
    calib: PathBuf,
}

/// Writes the frames of the KITTI object folder `root` (holding `velodyne/`, `label_2/`,
/// `calib/`) as the bag directory `out` (which must not exist); `progress(done, total)`
/// follows the frames.
pub fn convert_kitti(
    root: &Path,
    out: &Path,
    config: &ConvertConfig,
    progress: impl FnMut(u64, u64),
) -> Result<ConvertSummary, KittiError> {
    config.validate()?;
    let frames = frames(root, config.frames.as_deref())?;
    let (mut summary, bag_dir) = BagWriter::write_whole(out, |writer| {
        writer.set_latched(TF_STATIC);
        write(writer, &frames, config, progress)
    })?;
    summary.bag_dir = bag_dir;
    Ok(summary)
}

/// The frames to convert, each with its three files present and bounded.
fn frames(root: &Path, ids: Option<&[String]>) -> Result<Vec<Frame>, KittiError> {
    let velodyne = root.join("velodyne");
    let ids = match ids {
        Some(ids) => ids.to_vec(),
        None => all_ids(&velodyne)?,
    };
    if ids.is_empty() {
        return Err(KittiError::NoFrames { dir: velodyne });
    }
    if ids.len() > MAX_FRAMES {
        return Err(KittiError::InvalidConfig(format!(
            "{} frames, more than the {MAX_FRAMES} allowed in one bag",
            ids.len()
        )));
    }
    ids.iter()
        .map(|id| {
            let plain = !id.is_empty()
                && id.len() <= MAX_ID_LEN
                && id
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !plain {
                return Err(KittiError::InvalidConfig(format!(
                    "frame id `{id}` is not a plain file stem"
                )));
            }
            let frame = Frame {
                points: velodyne.join(format!("{id}.bin")),
                label: root.join("label_2").join(format!("{id}.txt")),
                calib: root.join("calib").join(format!("{id}.txt")),
            };
            if !frame.points.is_file() {
                return Err(KittiError::UnknownFrame {
                    id: id.clone(),
                    dir: velodyne.clone(),
                });
            }
            check_point_file(&frame.points)?;
            // Labels and calibrations are read whole later; here they must exist.
            files::checked_size(&frame.label, u64::MAX, "KITTI label file")?;
            files::checked_size(&frame.calib, u64::MAX, "KITTI calibration")?;
            Ok(frame)
        })
        .collect()
}

/// The stems of `velodyne/*.bin`, sorted.
fn all_ids(velodyne: &Path) -> Result<Vec<String>, KittiError> {
    let read_error = |source| KittiError::List {
        path: velodyne.to_owned(),
        source,
    };
    let mut ids = Vec::new();
    for entry in std::fs::read_dir(velodyne).map_err(read_error)? {
        let path = entry.map_err(read_error)?.path();
        if path.extension().is_some_and(|e| e == "bin") {
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                ids.push(stem.to_owned());
            }
        }
        if ids.len() > MAX_FRAMES {
            break;
        }
    }
    ids.sort();
    Ok(ids)
}

fn write(
    writer: &mut BagWriter,
    frames: &[Frame],
    config: &ConvertConfig,
    mut progress: impl FnMut(u64, u64),
) -> Result<ConvertSummary, KittiError> {
    let base_from_lidar = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, config.lidar_height_m),
        Default::default(),
    );
    writer.write(
        TF_STATIC,
        FIRST_STAMP_NS,
        &TFMessage {
            transforms: vec![TransformStamped::at(
                FIRST_STAMP_NS,
                BASE_FRAME,
                LIDAR_FRAME,
                &base_from_lidar,
            )],
        },
    )?;
    let mut summary = ConvertSummary {
        bag_dir: PathBuf::new(),
        frames: 0,
        points: 0,
        vehicles: 0,
        observable_vehicles: 0,
        people: 0,
        dropped_objects: 0,
    };
    let mut next_track_id = 1u32;
    for (index, frame) in frames.iter().enumerate() {
        let stamp_ns = FIRST_STAMP_NS + index as i64 * FRAME_PERIOD_NS;
        let calib = Calibration::read(&frame.calib)?;
        let labels = read_labels(&frame.label, config.label_origin)?;
        let points = read_points(&frame.points)?;
        // A static ego at the origin: `map` is `base_link`, stamped per frame so TF covers it.
        let tf = TransformStamped::at(stamp_ns, MAP_FRAME, BASE_FRAME, &Isometry3::identity());
        writer.write(
            TF,
            stamp_ns,
            &TFMessage {
                transforms: vec![tf],
            },
        )?;
        writer.write(
            LIDAR,
            stamp_ns,
            &encode_point_cloud(
                Header::at(stamp_ns, LIDAR_FRAME),
                points.iter().map(|&[x, y, z, intensity]| PointRecord {
                    xyz_m: [x, y, z],
                    intensity,
                    ring: 0,
                    time_s: 0.0,
                }),
                CloudFields::default(),
            ),
        )?;
        let truth = ground_truth(
            &labels.vehicles,
            &calib,
            &base_from_lidar,
            &points,
            stamp_ns,
            MAP_FRAME,
            next_track_id,
        );
        writer.write(GROUND_TRUTH, stamp_ns, &truth)?;
        next_track_id += truth.actors.len() as u32;
        summary.frames += 1;
        summary.points += points.len() as u64;
        let (vehicles, people): (Vec<_>, Vec<_>) = truth
            .actors
            .iter()
            .partition(|a| a.classification.is_vehicle());
        summary.vehicles += vehicles.len() as u64;
        summary.observable_vehicles +=
            vehicles.iter().filter(|a| a.num_lidar_points > 0).count() as u64;
        summary.people += people.len() as u64;
        summary.dropped_objects += labels.dropped as u64;
        progress(summary.frames, frames.len() as u64);
    }
    Ok(summary)
}
