//! Points → `sensor_msgs/PointCloud2`, in the one layout this crate writes (the simulator, the
//! dataset converters): little-endian float32 `x`, `y`, `z` [m] and `intensity`, then, when
//! asked for, uint16 `ring` (2 bytes of padding after it) and float32 `time` [s after the
//! stamp], unorganized (height 1).

use crate::ros::msgs::sensor_msgs::{PointCloud2, PointField};
use crate::ros::msgs::std_msgs::Header;

/// One point to encode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointRecord {
    /// In the cloud's frame [m].
    pub xyz_m: [f32; 3],
    pub intensity: f32,
    /// Laser channel; written with [`CloudFields::ring`].
    pub ring: u16,
    /// Relative to the stamp [s]; written with [`CloudFields::time`].
    pub time_s: f32,
}

/// Which optional fields the cloud carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CloudFields {
    pub ring: bool,
    pub time: bool,
}

impl CloudFields {
    /// Bytes per point.
    pub fn point_step(self) -> usize {
        16 + if self.ring { 4 } else { 0 } + if self.time { 4 } else { 0 }
    }
}

/// The cloud of `points` with `header`; `is_dense` says whether every written value is finite.
pub fn encode_point_cloud(
    header: Header,
    points: impl ExactSizeIterator<Item = PointRecord>,
    fields: CloudFields,
) -> PointCloud2 {
    let step = fields.point_step();
    let count = points.len();
    let mut data = Vec::with_capacity(count * step);
    let mut is_dense = true;
    for p in points {
        for v in p.xyz_m.iter().chain([&p.intensity]) {
            is_dense &= v.is_finite();
            data.extend_from_slice(&v.to_le_bytes());
        }
        if fields.ring {
            data.extend_from_slice(&p.ring.to_le_bytes());
            data.extend_from_slice(&[0, 0]);
        }
        if fields.time {
            is_dense &= p.time_s.is_finite();
            data.extend_from_slice(&p.time_s.to_le_bytes());
        }
    }
    let field = |name: &str, offset: usize, datatype: u8| PointField {
        name: name.into(),
        offset: offset as u32,
        datatype,
        count: 1,
    };
    let mut layout = vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
        field("intensity", 12, PointField::FLOAT32),
    ];
    if fields.ring {
        layout.push(field("ring", 16, PointField::UINT16));
    }
    if fields.time {
        layout.push(field("time", step - 4, PointField::FLOAT32));
    }
    PointCloud2 {
        header,
        height: 1,
        width: count as u32,
        fields: layout,
        is_bigendian: false,
        point_step: step as u32,
        row_step: data.len() as u32,
        data,
        is_dense,
    }
}
