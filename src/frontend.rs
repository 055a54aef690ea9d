//! The perception front end: decoded sensor messages in, the BEV tensor of the newest sweep
//! out. The node and the bag-replay harness drive this one object, so there is one code path
//! from messages to model input.
//!
//! Bad input never stops it: each handler returns a typed error, counts it in
//! [`FrontendCounters`], and leaves the state as it was, so the caller logs and carries on.

use std::sync::Arc;

use nalgebra::Isometry3;
use thiserror::Error;

use crate::bev::voxelizer::{InvalidConfig, VoxelizeStats};
use crate::bev::{BevTensor, MapChannels, Voxelizer};
use crate::config::PerceptionConfig;
use crate::map::{MapError, MapRaster, OccupancyLayer};
use crate::pointcloud::{decode_point_cloud, PointCloudError, PointCloudLimits};
use crate::ros::cdr::{self, CdrError};
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;
use crate::sweeps::{PushOutcome, SweepBuffer, SweepError};
use crate::tf::{TfBuffer, TfConfig, TfError};

/// A `/tf` stamp this far behind the newest one means time jumped backwards (a looped bag, a
/// restarted simulator): history is dropped, as tf2 does on a ROS time jump [ns].
const TIME_JUMP_BACK_NS: i64 = 1_000_000_000;

/// Why a message was not used.
#[derive(Debug, Error)]
pub enum FrontendError {
    #[error("malformed message: {0}")]
    Cdr(#[from] CdrError),
    #[error("point cloud: {0}")]
    PointCloud(#[from] PointCloudError),
    #[error("sweep: {0}")]
    Sweep(#[from] SweepError),
    #[error("tf: {0}")]
    Tf(#[from] TfError),
    #[error("map: {0}")]
    Map(#[from] MapError),
}

/// What happened to the input so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrontendCounters {
    pub sweeps_received: u64,
    pub frames_built: u64,
    /// Frames built with zero map channels: no map yet, or no transform to the map's frame.
    pub frames_without_map: u64,
    pub malformed_messages: u64,
    pub point_cloud_errors: u64,
    /// Sweeps skipped because TF could not place them (missing, or extrapolating too far).
    pub sweeps_without_transform: u64,
    pub tf_errors: u64,
    pub map_errors: u64,
    pub time_jumps_back: u64,
}

impl std::ops::AddAssign for FrontendCounters {
    /// Sums the counters of two runs (e.g. of two bags).
    fn add_assign(&mut self, other: Self) {
        self.sweeps_received += other.sweeps_received;
        self.frames_built += other.frames_built;
        self.frames_without_map += other.frames_without_map;
        self.malformed_messages += other.malformed_messages;
        self.point_cloud_errors += other.point_cloud_errors;
        self.sweeps_without_transform += other.sweeps_without_transform;
        self.tf_errors += other.tf_errors;
        self.map_errors += other.map_errors;
        self.time_jumps_back += other.time_jumps_back;
    }
}

impl std::fmt::Display for FrontendCounters {
    /// What was skipped, in one line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "skipped: {} malformed, {} point-cloud errors, {} sweeps without transform; \
             {} frames without map; {} TF errors, {} map errors, {} time jumps back",
            self.malformed_messages,
            self.point_cloud_errors,
            self.sweeps_without_transform,
            self.frames_without_map,
            self.tf_errors,
            self.map_errors,
            self.time_jumps_back
        )
    }
}

/// The model input built from the newest sweep.
#[derive(Debug)]
pub struct BevFrame<'a> {
    /// Stamp of the newest sweep [ns]; the tensor is in its `base_link`.
    pub stamp_ns: i64,
    pub tensor: &'a BevTensor,
    /// The newest sweep's returns in the grid and its height range: `[x, y, height]`, x and y
    /// in `base_link` [m], the height above the ground the tensor subtracted [m].
    pub returns: &'a [[f32; 3]],
    /// Where the newest sweep's sensor was, x and y in `base_link` [m]: what its returns were
    /// seen from.
    pub sensor_xy_m: [f32; 2],
    pub stats: VoxelizeStats,
    /// Points of the newest sweep as decoded.
    pub newest_sweep_points: usize,
    pub sweeps_used: usize,
    pub map_used: bool,
    /// Pose of `base_link` at `stamp_ns` in the sweeps' fixed frame (`map`): where the tracker
    /// keeps its tracks.
    pub fixed_from_base: Isometry3<f64>,
}

/// Where the frames' map comes from.
#[derive(Clone, Default, PartialEq)]
pub enum MapSource {
    /// The newest map message (`grid_map_msgs/GridMap`).
    #[default]
    Messages,
    /// No map: map messages are dropped unread and every frame is built without one (zero map
    /// channels), as for a stack that has none (`itx eval --no-map`).
    Without,
    /// A map read once, from a file (a Lanelet2 map): map messages are dropped unread.
    Fixed(Arc<MapRaster>),
}

impl std::fmt::Debug for MapSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MapSource::Messages => f.write_str("Messages"),
            MapSource::Without => f.write_str("Without"),
            MapSource::Fixed(map) => write!(f, "Fixed(map in `{}`)", map.frame_id()),
        }
    }
}

/// The front end's state: TF, map, sweep history and the reused output tensor.
pub struct Frontend {
    config: PerceptionConfig,
    tf: TfBuffer,
    map: Option<Arc<MapRaster>>,
    sweeps: SweepBuffer,
    voxelizer: Voxelizer,
    tensor: BevTensor,
    /// The newest sweep's binned returns ([`BevFrame::returns`]), replaced each frame.
    newest_returns: Vec<[f32; 3]>,
    limits: PointCloudLimits,
    newest_tf_stamp_ns: Option<i64>,
    counters: FrontendCounters,
    map_source: MapSource,
    /// The newest `nav_msgs/OccupancyGrid` of the road and the lane layer, joined into the
    /// map whenever either changes.
    occupancy: [Option<OccupancyGrid>; 2],
}

impl Frontend {
    pub fn new(config: PerceptionConfig) -> Result<Self, InvalidConfig> {
        let voxelizer = Voxelizer::new(config.bev.clone())?;
        Ok(Self {
            tf: TfBuffer::new(TfConfig::default()),
            map: None,
            sweeps: SweepBuffer::new(config.sweeps.clone(), config.bev.max_sweeps),
            tensor: voxelizer.new_tensor(),
            newest_returns: Vec::new(),
            voxelizer,
            limits: PointCloudLimits::default(),
            newest_tf_stamp_ns: None,
            counters: FrontendCounters::default(),
            config,
            map_source: MapSource::Messages,
            occupancy: [None, None],
        })
    }

    /// Takes the map from `source` instead of from map messages.
    pub fn with_map_source(self, source: MapSource) -> Self {
        let map = match &source {
            MapSource::Fixed(map) => Some(map.clone()),
            MapSource::Messages | MapSource::Without => None,
        };
        Self {
            map,
            map_source: source,
            ..self
        }
    }

    pub fn map_source(&self) -> &MapSource {
        &self.map_source
    }

    fn reads_map_messages(&self) -> bool {
        self.map_source == MapSource::Messages
    }

    pub fn config(&self) -> &PerceptionConfig {
        &self.config
    }

    pub fn counters(&self) -> FrontendCounters {
        self.counters
    }

    /// The transforms received so far.
    pub fn tf(&self) -> &TfBuffer {
        &self.tf
    }

    /// Whether a map has been received (or was given).
    pub fn has_map(&self) -> bool {
        self.map.is_some()
    }

    /// A `/tf` (`is_static` false) or `/tf_static` message; returns the transforms stored.
    /// Only a valid message moves the newest stamp, so a rejected one stamped in the future
    /// cannot make the next valid one look like a jump back in time.
    pub fn on_tf(&mut self, msg: &TFMessage, is_static: bool) -> Result<usize, FrontendError> {
        let stored = self.tf.insert_message(msg, is_static).map_err(|e| {
            self.counters.tf_errors += 1;
            FrontendError::from(e)
        })?;
        if !is_static && self.jumped_back(msg) {
            // The history was cleared with the message in it: store it again.
            return self
                .tf
                .insert_message(msg, false)
                .map_err(FrontendError::from);
        }
        Ok(stored)
    }

    /// A new map; replaces the previous one (dropped unread unless the maps come from
    /// messages).
    pub fn on_grid_map(&mut self, msg: &GridMap) -> Result<(), FrontendError> {
        if !self.reads_map_messages() {
            return Ok(());
        }
        match MapRaster::from_grid_map(msg) {
            Ok(map) => {
                self.map = Some(Arc::new(map));
                Ok(())
            }
            Err(e) => {
                self.counters.map_errors += 1;
                Err(e.into())
            }
        }
    }

    /// A new `nav_msgs/OccupancyGrid` of one layer: with the newest grid of the other layer (if
    /// any), it replaces the map, as a GridMap does (dropped unread unless the maps come from
    /// messages). A grid that does not decode, or whose frame differs from the other layer's,
    /// is refused and the map stays as it was.
    pub fn on_occupancy_grid(
        &mut self,
        layer: OccupancyLayer,
        msg: OccupancyGrid,
    ) -> Result<(), FrontendError> {
        if !self.reads_map_messages() {
            return Ok(());
        }
        let slot = match layer {
            OccupancyLayer::Road => 0,
            OccupancyLayer::Lane => 1,
        };
        let previous = self.occupancy[slot].replace(msg);
        let [road, lane] = &self.occupancy;
        match MapRaster::from_occupancy_grids(road.as_ref(), lane.as_ref()) {
            Ok(map) => {
                self.map = Some(Arc::new(map));
                Ok(())
            }
            Err(e) => {
                self.occupancy[slot] = previous;
                self.counters.map_errors += 1;
                Err(e.into())
            }
        }
    }

    /// A LiDAR sweep: decoded, added to the history and voxelized with the map.
    pub fn on_point_cloud(&mut self, msg: &PointCloud2) -> Result<BevFrame<'_>, FrontendError> {
        self.counters.sweeps_received += 1;
        let decoded = decode_point_cloud(msg, &self.limits).map_err(|e| {
            self.counters.point_cloud_errors += 1;
            FrontendError::from(e)
        })?;
        let stamp_ns = decoded.points.stamp_ns;
        let newest_sweep_points = decoded.points.xyz_m.len();
        match self.sweeps.push(decoded.points, &self.tf) {
            Ok(PushOutcome::Added) => {}
            Ok(PushOutcome::ClearedAfterTimeJump { .. }) => self.counters.time_jumps_back += 1,
            Err(e) => {
                self.counters.sweeps_without_transform += 1;
                return Err(e.into());
            }
        }
        let base_frame = &self.config.sweeps.base_frame;
        let map_layers = self.map.as_ref().and_then(|map| {
            let map_from_base = self.tf.lookup(map.frame_id(), base_frame, stamp_ns).ok()?;
            Some(map.rasterize(&map_from_base, &self.config.bev.grid))
        });
        if map_layers.is_none() {
            self.counters.frames_without_map += 1;
        }
        let channels = map_layers.as_ref().map(|m| MapChannels {
            road: &m.road,
            lane: &m.lane,
            ground_z_m: &m.ground_z_m,
        });
        let inputs = self.sweeps.compensated();
        let sensor = inputs
            .first()
            .map_or_else(Default::default, |s| s.base_from_sensor.translation.vector);
        let stats = self.voxelizer.voxelize_keeping_returns(
            &inputs,
            channels,
            &mut self.tensor,
            Some(&mut self.newest_returns),
        );
        self.counters.frames_built += 1;
        Ok(BevFrame {
            stamp_ns,
            tensor: &self.tensor,
            returns: &self.newest_returns,
            sensor_xy_m: [sensor.x as f32, sensor.y as f32],
            stats,
            newest_sweep_points,
            sweeps_used: inputs.len(),
            map_used: map_layers.is_some(),
            fixed_from_base: self.sweeps.fixed_from_base(),
        })
    }

    /// Routes a CDR-encoded message by its ROS type: TF, maps and point clouds are used, every
    /// other type is ignored (`Ok(None)`). `/tf_static` is recognised by its topic name.
    pub fn on_cdr(
        &mut self,
        topic: &str,
        type_name: &str,
        data: &[u8],
    ) -> Result<Option<BevFrame<'_>>, FrontendError> {
        match type_name {
            TFMessage::TYPE_NAME => {
                let msg: TFMessage = self.decode(data)?;
                self.on_tf(&msg, topic.ends_with("tf_static"))?;
                Ok(None)
            }
            GridMap::TYPE_NAME if !self.reads_map_messages() => Ok(None),
            GridMap::TYPE_NAME => {
                let msg: GridMap = self.decode(data)?;
                self.on_grid_map(&msg)?;
                Ok(None)
            }
            PointCloud2::TYPE_NAME => {
                let msg: PointCloud2 = self.decode(data)?;
                self.on_point_cloud(&msg).map(Some)
            }
            _ => Ok(None),
        }
    }

    fn decode<T: RosMessage>(&mut self, data: &[u8]) -> Result<T, FrontendError> {
        cdr::decode(data).map_err(|e| {
            self.counters.malformed_messages += 1;
            e.into()
        })
    }

    /// Records the newest stamp of a valid `/tf` message; when it lies more than
    /// [`TIME_JUMP_BACK_NS`] behind the newest so far, clears the dynamic history and the sweeps
    /// and returns true.
    fn jumped_back(&mut self, msg: &TFMessage) -> bool {
        let Some(stamp_ns) = msg
            .transforms
            .iter()
            .map(|t| t.header.stamp.as_nanos())
            .max()
        else {
            return false;
        };
        let jumped = self
            .newest_tf_stamp_ns
            .is_some_and(|newest| stamp_ns < newest - TIME_JUMP_BACK_NS);
        if jumped {
            self.tf.clear();
            self.sweeps.clear();
            self.counters.time_jumps_back += 1;
            self.newest_tf_stamp_ns = Some(stamp_ns);
        } else {
            self.newest_tf_stamp_ns = Some(
                self.newest_tf_stamp_ns
                    .map_or(stamp_ns, |n| n.max(stamp_ns)),
            );
        }
        jumped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::builtin_interfaces::Time;
    use crate::ros::msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
    use crate::ros::msgs::std_msgs::Header;

    fn tf(stamp_ns: i64, rotation_w: f64) -> TFMessage {
        TFMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp: Time::from_nanos(stamp_ns),
                    frame_id: "map".into(),
                },
                child_frame_id: "base_link".into(),
                transform: Transform {
                    translation: Vector3::default(),
                    rotation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: rotation_w,
                    },
                },
            }],
        }
    }

    #[test]
    fn a_rejected_transform_stamped_in_the_future_does_not_wipe_the_history() {
        const T0_NS: i64 = 1_700_000_000_000_000_000;
        let mut frontend = Frontend::new(PerceptionConfig::default()).unwrap();
        frontend.on_tf(&tf(T0_NS, 1.0), false).unwrap();
        // Invalid (a NaN rotation), stamped 100 s ahead: rejected, and the newest stamp stays.
        assert!(frontend
            .on_tf(&tf(T0_NS + 100_000_000_000, f64::NAN), false)
            .is_err());
        frontend
            .on_tf(&tf(T0_NS + 100_000_000, 1.0), false)
            .unwrap();
        assert_eq!(frontend.counters().time_jumps_back, 0);
        assert_eq!(frontend.counters().tf_errors, 1);
        assert!(
            frontend.tf().lookup("map", "base_link", T0_NS).is_ok(),
            "history kept"
        );
        // A real jump back (a looped bag) still resets the history, keeping the new sample.
        frontend
            .on_tf(&tf(T0_NS - 60_000_000_000, 1.0), false)
            .unwrap();
        assert_eq!(frontend.counters().time_jumps_back, 1);
        assert!(frontend
            .tf()
            .lookup("map", "base_link", T0_NS - 60_000_000_000)
            .is_ok());
        assert!(
            frontend.tf().lookup("map", "base_link", T0_NS).is_err(),
            "old history gone"
        );
    }
}
