//! `arbitrary`-derived inputs that become the crate's messages. Names the decoders look for
//! (point fields, frames, encodings) are drawn from short lists, with an escape to any string:
//! libFuzzer does not see inside string comparisons, so it would seldom guess them itself.

use arbitrary::Arbitrary;
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::geometry_msgs::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3,
};
use interaction_transformer::ros::msgs::nav_msgs::{MapMetaData, OccupancyGrid};
use interaction_transformer::ros::msgs::sensor_msgs::{Image, PointCloud2, PointField};
use interaction_transformer::ros::msgs::std_msgs::Header;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// A name from `known`, or any string.
#[derive(Debug, Arbitrary)]
pub enum Name {
    Known(u8),
    Other(String),
}

impl Name {
    pub fn pick(&self, known: &[&str]) -> String {
        match self {
            Name::Known(i) => known[usize::from(*i) % known.len()].to_owned(),
            Name::Other(s) => s.clone(),
        }
    }
}

/// Frames of a small tf tree (leading `/` included: tf2 strips it, so must we).
pub const FRAMES: [&str; 8] = [
    "map",
    "odom",
    "base_link",
    "lidar",
    "camera_optical",
    "/base_link",
    "",
    "odom ",
];

#[derive(Debug, Arbitrary)]
pub struct ArbHeader {
    pub sec: i32,
    pub nanosec: u32,
    pub frame: Name,
}

impl ArbHeader {
    pub fn header(&self) -> Header {
        Header {
            stamp: Time {
                sec: self.sec,
                nanosec: self.nanosec,
            },
            frame_id: self.frame.pick(&FRAMES),
        }
    }
}

/// Field names `decode_point_cloud` reads, and a few it must ignore.
const FIELD_NAMES: [&str; 12] = [
    "x",
    "y",
    "z",
    "intensity",
    "ring",
    "time",
    "t",
    "timestamp",
    "i",
    "rgb",
    "X",
    "",
];

#[derive(Debug, Arbitrary)]
pub struct ArbField {
    pub name: Name,
    pub offset: u32,
    /// Any byte: 1–8 are the defined datatypes, the rest must be refused (if read).
    pub datatype: u8,
    pub count: u32,
}

/// A PointCloud2 whose layout is drawn field by field; the point data is the input's rest.
#[derive(Debug, Arbitrary)]
pub struct ArbCloud {
    pub header: ArbHeader,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<ArbField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    pub is_dense: bool,
    pub data: Vec<u8>,
}

impl ArbCloud {
    pub fn message(&self) -> PointCloud2 {
        PointCloud2 {
            header: self.header.header(),
            height: self.height,
            width: self.width,
            fields: self
                .fields
                .iter()
                .map(|f| PointField {
                    name: f.name.pick(&FIELD_NAMES),
                    offset: f.offset,
                    datatype: f.datatype,
                    count: f.count,
                })
                .collect(),
            is_bigendian: self.is_bigendian,
            point_step: self.point_step,
            row_step: self.row_step,
            data: self.data.clone(),
            is_dense: self.is_dense,
        }
    }
}

const ENCODINGS: [&str; 8] = [
    "rgb8", "bgr8", "rgba8", "bgra8", "mono8", "mono16", "yuv422", "RGB8",
];

/// A raw `sensor_msgs/Image`.
#[derive(Debug, Arbitrary)]
pub struct ArbImage {
    pub header: ArbHeader,
    pub height: u32,
    pub width: u32,
    pub encoding: Name,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Vec<u8>,
}

impl ArbImage {
    pub fn message(&self) -> Image {
        Image {
            header: self.header.header(),
            height: self.height,
            width: self.width,
            encoding: self.encoding.pick(&ENCODINGS),
            is_bigendian: self.is_bigendian,
            step: self.step,
            data: self.data.clone(),
        }
    }
}

#[derive(Debug, Arbitrary)]
pub struct ArbPose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

impl ArbPose {
    /// The pose as an isometry, when it is one (finite, with a rotation): what TF hands out.
    pub fn isometry(&self) -> Option<Isometry3<f64>> {
        let [x, y, z] = self.position;
        let [qx, qy, qz, qw] = self.orientation;
        let q = nalgebra::Quaternion::new(qw, qx, qy, qz);
        let finite = self
            .position
            .iter()
            .chain(&self.orientation)
            .all(|v| v.is_finite());
        (finite && q.norm() > 1e-6).then(|| {
            Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_quaternion(q),
            )
        })
    }

    pub fn pose(&self) -> Pose {
        let [x, y, z] = self.position;
        let [qx, qy, qz, qw] = self.orientation;
        Pose {
            position: Point { x, y, z },
            orientation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        }
    }
}

#[derive(Debug, Arbitrary)]
pub struct ArbTransform {
    pub header: ArbHeader,
    pub child: Name,
    pub pose: ArbPose,
}

impl ArbTransform {
    pub fn message(&self) -> TransformStamped {
        let pose = self.pose.pose();
        TransformStamped {
            header: self.header.header(),
            child_frame_id: self.child.pick(&FRAMES),
            transform: Transform {
                translation: Vector3 {
                    x: pose.position.x,
                    y: pose.position.y,
                    z: pose.position.z,
                },
                rotation: pose.orientation,
            },
        }
    }
}

/// An OccupancyGrid; `data` is usually not `width × height` long unless the fuzzer makes it.
#[derive(Debug, Arbitrary)]
pub struct ArbOccupancyGrid {
    pub header: ArbHeader,
    pub resolution: f32,
    pub width: u16,
    pub height: u16,
    pub origin: ArbPose,
    pub data: Vec<i8>,
}

impl ArbOccupancyGrid {
    pub fn message(&self) -> OccupancyGrid {
        OccupancyGrid {
            header: self.header.header(),
            info: MapMetaData {
                map_load_time: Time::default(),
                resolution: self.resolution,
                width: self.width.into(),
                height: self.height.into(),
                origin: self.origin.pose(),
            },
            data: self.data.clone(),
        }
    }
}
