//! The sweep ring buffer (paper §III-A): the last N LiDAR sweeps, each kept in its own sensor
//! frame together with its pose in a fixed frame (`map` or `odom`), so that on every new sweep
//! all of them can be motion-compensated into the newest sweep's `base_link` with one
//! transform per sweep ("registered to the current frame by ego-motion compensation").

use std::collections::VecDeque;

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::bev::SweepInput;
use crate::pointcloud::Points;
use crate::tf::{TfBuffer, TfError};

/// Settings of the sweep buffer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepConfig {
    /// The world-fixed frame the ego motion is measured in.
    pub fixed_frame: String,
    /// The vehicle frame the sweeps are compensated into.
    pub base_frame: String,
    /// Returns from the ego vehicle itself, removed from each sweep when it arrives.
    pub ego_crop: EgoCrop,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            fixed_frame: "map".into(),
            base_frame: "base_link".into(),
            ego_crop: EgoCrop::default(),
        }
    }
}

/// A box in `base_link` whose points are dropped, as Autoware's crop-box filter removes the
/// vehicle's own body (roof rack, mirrors, a trailer) before they read as an obstacle. Applied
/// to each sweep in `base_link` at that sweep's stamp, before motion compensation, so the
/// body is removed from the older sweeps too, wherever the ego has moved since. Empty (all
/// zero, the default) keeps every point. [m]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoCrop {
    pub min_x_m: f64,
    pub max_x_m: f64,
    pub min_y_m: f64,
    pub max_y_m: f64,
    pub min_z_m: f64,
    pub max_z_m: f64,
}

impl EgoCrop {
    fn is_empty(&self) -> bool {
        !(self.min_x_m < self.max_x_m && self.min_y_m < self.max_y_m && self.min_z_m < self.max_z_m)
    }

    /// Drops the points of `points` (in the sensor frame, `base_from_sensor` placing them)
    /// that fall inside the box, with their per-point fields.
    fn apply(&self, points: &mut Points, base_from_sensor: &Isometry3<f64>) {
        if self.is_empty() {
            return;
        }
        let base_from_sensor: Isometry3<f32> = base_from_sensor.cast();
        let inside = |p: &[f32; 3]| {
            let q = base_from_sensor * Point3::from(*p);
            (self.min_x_m as f32..=self.max_x_m as f32).contains(&q.x)
                && (self.min_y_m as f32..=self.max_y_m as f32).contains(&q.y)
                && (self.min_z_m as f32..=self.max_z_m as f32).contains(&q.z)
        };
        points.retain(|p| !inside(p));
    }
}

/// Why a sweep could not be added.
#[derive(Debug, Error)]
pub enum SweepError {
    #[error("no transform for the sweep at {stamp_ns} ns from `{sensor_frame}`: {source}")]
    Transform {
        stamp_ns: i64,
        sensor_frame: String,
        source: TfError,
    },
    #[error("sweep at {stamp_ns} ns repeats the newest sweep's stamp")]
    DuplicateStamp { stamp_ns: i64 },
}

/// What [`SweepBuffer::push`] did besides adding the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PushOutcome {
    Added,
    /// Time went backwards (e.g. a looped bag): older sweeps were dropped first.
    ClearedAfterTimeJump {
        previous_stamp_ns: i64,
    },
}

struct StoredSweep {
    points: Points,
    fixed_from_sensor: Isometry3<f64>,
}

/// The last `capacity` sweeps, newest first.
pub struct SweepBuffer {
    config: SweepConfig,
    capacity: usize,
    sweeps: VecDeque<StoredSweep>,
    /// Pose of the fixed frame in the newest sweep's `base_link`.
    base_from_fixed: Isometry3<f64>,
}

impl SweepBuffer {
    /// A buffer keeping `capacity` sweeps: the voxelizer's `max_sweeps`, since each kept sweep
    /// has its own channel block in the BEV tensor (nuScenes-like: 10 sweeps = 0.5 s at 20 Hz).
    pub fn new(config: SweepConfig, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            sweeps: VecDeque::with_capacity(capacity),
            capacity,
            config,
            base_from_fixed: Isometry3::identity(),
        }
    }

    /// Stamp of the newest sweep [ns].
    fn newest_stamp_ns(&self) -> Option<i64> {
        self.sweeps.front().map(|s| s.points.stamp_ns)
    }

    /// Adds the newest sweep, looking up its pose at its own stamp. On a transform error the
    /// buffer is left as it was.
    pub fn push(&mut self, mut points: Points, tf: &TfBuffer) -> Result<PushOutcome, SweepError> {
        let stamp_ns = points.stamp_ns;
        let transform_error = |source| SweepError::Transform {
            stamp_ns,
            sensor_frame: points.frame_id.clone(),
            source,
        };
        let fixed_from_sensor = tf
            .lookup(&self.config.fixed_frame, &points.frame_id, stamp_ns)
            .map_err(transform_error)?;
        let base_from_fixed = tf
            .lookup(&self.config.base_frame, &self.config.fixed_frame, stamp_ns)
            .map_err(transform_error)?;
        self.config
            .ego_crop
            .apply(&mut points, &(base_from_fixed * fixed_from_sensor));
        let outcome = match self.newest_stamp_ns() {
            Some(previous) if stamp_ns == previous => {
                return Err(SweepError::DuplicateStamp { stamp_ns })
            }
            Some(previous) if stamp_ns < previous => {
                self.sweeps.clear();
                PushOutcome::ClearedAfterTimeJump {
                    previous_stamp_ns: previous,
                }
            }
            _ => PushOutcome::Added,
        };
        self.sweeps.truncate(self.capacity - 1);
        self.sweeps.push_front(StoredSweep {
            points,
            fixed_from_sensor,
        });
        self.base_from_fixed = base_from_fixed;
        Ok(outcome)
    }

    /// Pose of the newest sweep's `base_link` in the fixed frame.
    pub fn fixed_from_base(&self) -> Isometry3<f64> {
        self.base_from_fixed.inverse()
    }

    /// Drops every sweep (e.g. when the TF tree was reset).
    pub fn clear(&mut self) {
        self.sweeps.clear();
    }

    /// The kept sweeps, newest first, each with the transform that takes its points into the
    /// newest sweep's `base_link`.
    pub fn compensated(&self) -> Vec<SweepInput<'_>> {
        self.sweeps
            .iter()
            .map(|s| SweepInput {
                base_from_sensor: self.base_from_fixed * s.fixed_from_sensor,
                xyz_m: &s.points.xyz_m,
            })
            .collect()
    }
}
