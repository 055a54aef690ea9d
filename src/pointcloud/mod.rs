//! `sensor_msgs/PointCloud2` → [`Points`]: any scalar field layout, either byte order,
//! organized or not, with malformed and oversized clouds rejected before anything is allocated.
//!
//! Fields read (by name; every other field is ignored and not validated):
//! - `x`, `y`, `z` (required): position in the sensor frame `header.frame_id` [m].
//! - `intensity`: the sensor's return strength, unscaled. Only this exact name is read: a
//!   one-letter `i` is too ambiguous to claim silently.
//! - `ring`: laser channel index; converted to u16, saturating (negative → 0).
//! - per-point time, the first present of:
//!   `time` = seconds relative to the stamp (Velodyne), `t` = nanoseconds relative to the stamp
//!   (Ouster), `timestamp` = absolute seconds since the epoch (Hesai). All become
//!   [`Points::time_offset_s`], seconds relative to [`Points::stamp_ns`].
//!
//! Each may have any numeric datatype but must be a scalar (`count == 1`). A point whose
//! position, intensity or time is NaN or infinite is dropped and counted in [`DecodeStats`].

pub mod encode;
mod error;
mod layout;

use byteorder::{BigEndian, ByteOrder, LittleEndian};

pub use error::PointCloudError;
use layout::{PointLayout, TimeConvention};

use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::sensor_msgs::PointCloud2;

/// One decoded sweep, in the sensor frame `frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Points {
    pub frame_id: String,
    /// Header stamp [ns since the epoch].
    pub stamp_ns: i64,
    pub xyz_m: Vec<[f32; 3]>,
    pub intensity: Option<Vec<f32>>,
    pub ring: Option<Vec<u16>>,
    /// Per-point time relative to `stamp_ns` [s].
    pub time_offset_s: Option<Vec<f32>>,
}

impl Points {
    /// Keeps the points whose position `keep` accepts, with their intensity, ring and time.
    pub fn retain(&mut self, keep: impl Fn(&[f32; 3]) -> bool) {
        let kept: Vec<bool> = self.xyz_m.iter().map(keep).collect();
        fn filter<T>(values: &mut Vec<T>, kept: &[bool]) {
            let mut k = kept.iter();
            values.retain(|_| *k.next().unwrap_or(&true));
        }
        filter(&mut self.xyz_m, &kept);
        if let Some(v) = self.intensity.as_mut() {
            filter(v, &kept);
        }
        if let Some(v) = self.ring.as_mut() {
            filter(v, &kept);
        }
        if let Some(v) = self.time_offset_s.as_mut() {
            filter(v, &kept);
        }
    }
}

/// Upper bounds on what a single cloud may claim, checked before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointCloudLimits {
    /// Most points (`width × height`) accepted.
    pub max_points: usize,
    /// Most bytes of `data` accepted.
    pub max_data_bytes: usize,
}

impl Default for PointCloudLimits {
    /// 4 Mi points and 512 MiB: several times a 128-beam lidar sweep.
    fn default() -> Self {
        Self {
            max_points: 4 << 20,
            max_data_bytes: 512 << 20,
        }
    }
}

/// What decoding found, for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecodeStats {
    /// Points in the message (`width × height`).
    pub total: usize,
    /// Points dropped because a read value was NaN or infinite.
    pub dropped_non_finite: usize,
    /// The cloud claimed `is_dense` yet contained non-finite points.
    pub dense_violation: bool,
}

/// A decoded sweep and its statistics.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DecodedPoints {
    pub points: Points,
    pub stats: DecodeStats,
}

/// Decodes `msg` into finite points; see the module doc for the fields read.
pub fn decode_point_cloud(
    msg: &PointCloud2,
    limits: &PointCloudLimits,
) -> Result<DecodedPoints, PointCloudError> {
    let shape = Shape::checked(msg, limits)?;
    let layout = PointLayout::new(&msg.fields, msg.point_step)?;
    let n = shape.points;
    let mut points = Points {
        frame_id: msg.header.frame_id.clone(),
        stamp_ns: msg.header.stamp.as_nanos(),
        xyz_m: Vec::with_capacity(n),
        intensity: layout.intensity.map(|_| Vec::with_capacity(n)),
        ring: layout.ring.map(|_| Vec::with_capacity(n)),
        time_offset_s: layout.time.map(|_| Vec::with_capacity(n)),
    };
    let stamp = StampSplit::new(msg.header.stamp);
    // An empty cloud reads no row: `width = 0` with `height = u32::MAX` passes every size
    // check and would otherwise loop over four billion empty rows.
    let dropped_non_finite = if n == 0 {
        0
    } else if msg.is_bigendian {
        decode_rows::<BigEndian>(&msg.data, &shape, &layout, stamp, &mut points)
    } else {
        decode_rows::<LittleEndian>(&msg.data, &shape, &layout, stamp, &mut points)
    };
    let stats = DecodeStats {
        total: shape.points,
        dropped_non_finite,
        dense_violation: msg.is_dense && dropped_non_finite > 0,
    };
    Ok(DecodedPoints { points, stats })
}

/// The cloud's dimensions, proven consistent with `data` (every row lies inside it).
struct Shape {
    width: usize,
    height: usize,
    point_step: usize,
    row_step: usize,
    points: usize,
}

impl Shape {
    fn checked(msg: &PointCloud2, limits: &PointCloudLimits) -> Result<Self, PointCloudError> {
        // u32 × u32 products cannot overflow u64.
        let points = u64::from(msg.width) * u64::from(msg.height);
        if msg.point_step == 0 {
            return Err(PointCloudError::ZeroPointStep { points });
        }
        if points > limits.max_points as u64 {
            return Err(PointCloudError::TooManyPoints {
                width: msg.width,
                height: msg.height,
                points,
                max_points: limits.max_points as u64,
            });
        }
        let actual_bytes = msg.data.len() as u64;
        if actual_bytes > limits.max_data_bytes as u64 {
            return Err(PointCloudError::DataTooLarge {
                bytes: actual_bytes,
                max_bytes: limits.max_data_bytes as u64,
            });
        }
        if u64::from(msg.row_step) < u64::from(msg.width) * u64::from(msg.point_step) {
            return Err(PointCloudError::RowStepTooSmall {
                row_step: msg.row_step,
                width: msg.width,
                point_step: msg.point_step,
            });
        }
        let expected_bytes = u64::from(msg.row_step) * u64::from(msg.height);
        if actual_bytes < expected_bytes {
            return Err(PointCloudError::DataTooShort {
                expected_bytes,
                actual_bytes,
            });
        }
        // Every size is now at most `data.len()` or a u32, so fits in usize.
        Ok(Self {
            width: msg.width as usize,
            height: msg.height as usize,
            point_step: msg.point_step as usize,
            row_step: msg.row_step as usize,
            points: points as usize,
        })
    }
}

/// The header stamp as whole seconds and a fraction, so absolute per-point times subtract
/// without losing precision to an f64 nanosecond count.
#[derive(Clone, Copy)]
struct StampSplit {
    whole_s: f64,
    fraction_s: f64,
}

impl StampSplit {
    fn new(stamp: Time) -> Self {
        Self {
            whole_s: f64::from(stamp.sec),
            fraction_s: f64::from(stamp.nanosec) * 1e-9,
        }
    }

    fn offset_s(self, value: f64, convention: TimeConvention) -> f32 {
        match convention {
            TimeConvention::RelativeS => value as f32,
            TimeConvention::RelativeNs => (value * 1e-9) as f32,
            TimeConvention::AbsoluteS => ((value - self.whole_s) - self.fraction_s) as f32,
        }
    }
}

/// Appends every finite point to `out`; returns how many were dropped as non-finite.
fn decode_rows<E: ByteOrder>(
    data: &[u8],
    shape: &Shape,
    layout: &PointLayout,
    stamp: StampSplit,
    out: &mut Points,
) -> usize {
    let row_bytes = shape.width * shape.point_step;
    let mut dropped = 0;
    for row_index in 0..shape.height {
        let row = &data[row_index * shape.row_step..][..row_bytes];
        for point in row.chunks_exact(shape.point_step) {
            let xyz_m = layout.xyz.map(|field| field.read_f32::<E>(point));
            let intensity = layout.intensity.map(|field| field.read_f32::<E>(point));
            let time_offset_s = layout
                .time
                .map(|(field, convention)| stamp.offset_s(field.read_f64::<E>(point), convention));
            let finite = xyz_m.iter().all(|v| v.is_finite())
                && intensity.is_none_or(f32::is_finite)
                && time_offset_s.is_none_or(f32::is_finite);
            if !finite {
                dropped += 1;
                continue;
            }
            out.xyz_m.push(xyz_m);
            push_some(&mut out.intensity, intensity);
            push_some(&mut out.time_offset_s, time_offset_s);
            // `as` saturates: negative rings become 0.
            let ring = layout.ring.map(|field| field.read_f64::<E>(point) as u16);
            push_some(&mut out.ring, ring);
        }
    }
    dropped
}

/// Pushes `value` onto the optional column when both exist (they exist together by layout).
#[inline]
fn push_some<T>(column: &mut Option<Vec<T>>, value: Option<T>) {
    if let (Some(column), Some(value)) = (column, value) {
        column.push(value);
    }
}

#[cfg(test)]
mod tests;
