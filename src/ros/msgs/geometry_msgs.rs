//! `geometry_msgs`: points, poses and transforms, with conversions to nalgebra.

use nalgebra::{
    Isometry3, Quaternion as NaQuaternion, Translation3, UnitQuaternion, Vector3 as NaVector3,
};
use serde::{Deserialize, Serialize};

use super::ros_message;
use super::std_msgs::Header;

/// `geometry_msgs/msg/Point` [m].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(Point, "geometry_msgs/msg/Point");

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs/msg/Vector3");

/// `geometry_msgs/msg/Quaternion`; the default is the identity rotation, as in the IDL.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs/msg/Quaternion");

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs/msg/Pose");

/// `geometry_msgs/msg/Point32` [m]: a point with 32-bit coordinates (polygon vertices).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point32 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}
ros_message!(Point32, "geometry_msgs/msg/Point32");

/// `geometry_msgs/msg/Polygon`: vertices in order, the last joined to the first.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Polygon {
    pub points: Vec<Point32>,
}
ros_message!(Polygon, "geometry_msgs/msg/Polygon");

/// A row-major 6×6 covariance over (x, y, z, rotation about x, about y, about z).
pub type Covariance6 = [f64; 36];

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    #[serde(with = "super::fixed_array")]
    pub covariance: Covariance6,
}
ros_message!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance");

/// `geometry_msgs/msg/Twist`: linear [m/s] and angular [rad/s] velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_message!(Twist, "geometry_msgs/msg/Twist");

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    #[serde(with = "super::fixed_array")]
    pub covariance: Covariance6,
}
ros_message!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance");

/// `geometry_msgs/msg/Accel`: linear [m/s²] and angular [rad/s²] acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Accel {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_message!(Accel, "geometry_msgs/msg/Accel");

/// `geometry_msgs/msg/AccelWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AccelWithCovariance {
    pub accel: Accel,
    #[serde(with = "super::fixed_array")]
    pub covariance: Covariance6,
}
ros_message!(AccelWithCovariance, "geometry_msgs/msg/AccelWithCovariance");

/// The IDL defaults: zero values and an all-zero covariance.
macro_rules! default_with_zero_covariance {
    ($($ty:ident { $field:ident }),*) => {$(
        impl Default for $ty {
            fn default() -> Self {
                Self {
                    $field: Default::default(),
                    covariance: [0.0; 36],
                }
            }
        }
    )*};
}
default_with_zero_covariance!(
    PoseWithCovariance { pose },
    TwistWithCovariance { twist },
    AccelWithCovariance { accel }
);

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_message!(Transform, "geometry_msgs/msg/Transform");

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_message!(TransformStamped, "geometry_msgs/msg/TransformStamped");

impl Quaternion {
    /// The unit quaternion (normalized; `None` when the norm is zero or not finite).
    pub fn to_unit(&self) -> Option<UnitQuaternion<f64>> {
        let q = NaQuaternion::new(self.w, self.x, self.y, self.z);
        let norm = q.norm();
        (norm.is_finite() && norm > 1e-12).then(|| UnitQuaternion::new_normalize(q))
    }

    /// A rotation of `yaw_rad` about +z.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        UnitQuaternion::from_axis_angle(&NaVector3::z_axis(), yaw_rad).into()
    }
}

impl From<UnitQuaternion<f64>> for Quaternion {
    fn from(q: UnitQuaternion<f64>) -> Self {
        Self {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

impl Transform {
    /// The transform as an isometry (`None` for a degenerate or non-finite rotation/translation).
    pub fn to_isometry(&self) -> Option<Isometry3<f64>> {
        let t = &self.translation;
        if !(t.x.is_finite() && t.y.is_finite() && t.z.is_finite()) {
            return None;
        }
        Some(Isometry3::from_parts(
            Translation3::new(t.x, t.y, t.z),
            self.rotation.to_unit()?,
        ))
    }
}

impl TransformStamped {
    /// `parent_from_child` stamped `stamp_ns`: the transform TF stores for `child` in `parent`.
    pub fn at(
        stamp_ns: i64,
        parent: &str,
        child: &str,
        parent_from_child: &Isometry3<f64>,
    ) -> Self {
        Self {
            header: Header::at(stamp_ns, parent),
            child_frame_id: child.into(),
            transform: Transform::from(parent_from_child),
        }
    }
}

impl From<&Isometry3<f64>> for Transform {
    fn from(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        Self {
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: iso.rotation.into(),
        }
    }
}

impl Pose {
    /// The pose as an isometry (`None` for a degenerate or non-finite pose).
    pub fn to_isometry(&self) -> Option<Isometry3<f64>> {
        let p = &self.position;
        Transform {
            translation: Vector3 {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            rotation: self.orientation,
        }
        .to_isometry()
    }
}

impl From<&Isometry3<f64>> for Pose {
    fn from(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        Self {
            position: Point {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            orientation: iso.rotation.into(),
        }
    }
}
