//! A frame's `calib/<id>.txt`: the two matrices that take LiDAR points into the rectified
//! camera frame the labels are in, `x_rect = R0_rect · (R · x_lidar + t)` with
//! `Tr_velo_to_cam = [R | t]` (KITTI's object devkit, `readme.txt`). Labels come back the other
//! way, as the devkit does it: `R0_rect` inverted, `Tr_velo_to_cam` inverted as a rigid motion.
//!
//! The other keys (`P0`–`P3`, `Tr_imu_to_velo`) are not needed for boxes and are not read; the
//! Argoverse frames in KITTI layout fill them with zeros.

use std::path::Path;

use nalgebra::{Matrix3, Point3, Vector3};

use super::KittiError;
use crate::files;

/// Largest calibration file read [bytes] (KITTI's are 1.6 kB).
const MAX_CALIB_BYTES: u64 = 64 << 10;
/// How far a rotation's `M·Mᵀ` may be from the identity (entry-wise): the files print nine or
/// more significant digits, so anything beyond this is damage, not rounding.
const ORTHONORMAL_TOLERANCE: f64 = 1e-3;

/// The LiDAR ↔ rectified-camera transforms of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// `R0_rect`: reference camera → rectified camera.
    rect_from_cam: Matrix3<f64>,
    cam_from_rect: Matrix3<f64>,
    /// `Tr_velo_to_cam`: LiDAR → reference camera.
    cam_from_lidar_rotation: Matrix3<f64>,
    cam_from_lidar_translation_m: Vector3<f64>,
}

impl Calibration {
    /// Reads and checks `path`.
    pub fn read(path: &Path) -> Result<Self, KittiError> {
        Self::parse(
            path,
            &files::read_text(path, MAX_CALIB_BYTES, "KITTI file")?,
        )
    }

    /// Parses the text of `path` (named in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, KittiError> {
        let values = |key: &'static str, len: usize| -> Result<Vec<f64>, KittiError> {
            let invalid = |reason: String| KittiError::InvalidCalibration {
                path: path.to_owned(),
                key: key.to_owned(),
                reason,
            };
            let line = text
                .lines()
                .find_map(|line| line.strip_prefix(key)?.strip_prefix(':'))
                .ok_or(KittiError::MissingCalibration {
                    path: path.to_owned(),
                    key,
                })?;
            let values = line
                .split_whitespace()
                .map(|v| v.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| invalid(format!("`{}` holds a non-number", line.trim())))?;
            if values.len() != len {
                return Err(invalid(format!("has {} values, not {len}", values.len())));
            }
            Ok(values)
        };
        let r0 = values("R0_rect", 9)?;
        let tr = values("Tr_velo_to_cam", 12)?;
        let rect_from_cam = Matrix3::from_row_slice(&r0);
        let cam_from_lidar_rotation = Matrix3::new(
            tr[0], tr[1], tr[2], tr[4], tr[5], tr[6], tr[8], tr[9], tr[10],
        );
        for (key, m) in [
            ("R0_rect", &rect_from_cam),
            ("Tr_velo_to_cam", &cam_from_lidar_rotation),
        ] {
            let off = (m * m.transpose() - Matrix3::identity()).abs().max();
            if !(off <= ORTHONORMAL_TOLERANCE && m.determinant() > 0.0) {
                return Err(KittiError::InvalidCalibration {
                    path: path.to_owned(),
                    key: key.to_owned(),
                    reason: format!("is not a rotation (|M·Mᵀ − I| = {off:.2e})"),
                });
            }
        }
        let cam_from_rect = rect_from_cam
            .try_inverse()
            .expect("a rotation has an inverse");
        Ok(Self {
            rect_from_cam,
            cam_from_rect,
            cam_from_lidar_rotation,
            cam_from_lidar_translation_m: Vector3::new(tr[3], tr[7], tr[11]),
        })
    }

    /// A LiDAR point [m] in the rectified camera frame.
    pub fn rect_from_lidar(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(
            self.rect_from_cam
                * (self.cam_from_lidar_rotation * p.coords + self.cam_from_lidar_translation_m),
        )
    }

    /// A rectified-camera point [m] in the LiDAR frame.
    pub fn lidar_from_rect(&self, p: &Point3<f64>) -> Point3<f64> {
        let cam = self.cam_from_rect * p.coords;
        Point3::from(
            self.cam_from_lidar_rotation.transpose() * (cam - self.cam_from_lidar_translation_m),
        )
    }

    /// A rectified-camera direction in the LiDAR frame.
    pub fn lidar_from_rect_direction(&self, d: &Vector3<f64>) -> Vector3<f64> {
        self.cam_from_lidar_rotation.transpose() * (self.cam_from_rect * d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// KITTI training frame 000001's calibration (the two keys read).
    const KITTI: &str = "\
P2: 7.215377e+02 0 6.095593e+02 4.485728e+01 0 7.215377e+02 1.728540e+02 2.163791e-01 0 0 1 2.745884e-03
R0_rect: 9.999239e-01 9.837760e-03 -7.445048e-03 -9.869795e-03 9.999421e-01 -4.278459e-03 7.402527e-03 4.351614e-03 9.999631e-01
Tr_velo_to_cam: 7.533745e-03 -9.999714e-01 -6.166020e-04 -4.069766e-03 1.480249e-02 7.280733e-04 -9.998902e-01 -7.631618e-02 9.998621e-01 7.523790e-03 1.480755e-02 -2.717806e-01
";

    #[test]
    fn round_trip_and_axes() {
        let calib = Calibration::parse(Path::new("calib.txt"), KITTI).unwrap();
        let p = Point3::new(12.0, -3.5, 0.75);
        let back = calib.lidar_from_rect(&calib.rect_from_lidar(&p));
        // `Tr_velo_to_cam` is inverted by its transpose, as the devkit does: its printed
        // rotation is orthonormal to ~1e-6, so the round trip is exact to ~10 µm at 12 m.
        assert!((back - p).norm() < 1e-4);
        // LiDAR x forward is about camera z; LiDAR z up is about camera −y.
        let forward = calib.rect_from_lidar(&Point3::new(10.0, 0.0, 0.0))
            - calib.rect_from_lidar(&Point3::origin());
        assert!((forward.normalize() - Vector3::z()).norm() < 0.03);
        let up = calib.lidar_from_rect_direction(&-Vector3::y());
        assert!((up - Vector3::z()).norm() < 0.03);
    }

    #[test]
    fn damaged_files_are_typed_errors() {
        let path = Path::new("calib.txt");
        let missing = KITTI.replace("R0_rect", "R_rect");
        assert!(matches!(
            Calibration::parse(path, &missing),
            Err(KittiError::MissingCalibration { key: "R0_rect", .. })
        ));
        let short = KITTI.replace(" -2.717806e-01", "");
        assert!(matches!(
            Calibration::parse(path, &short),
            Err(KittiError::InvalidCalibration { .. })
        ));
        let nan = KITTI.replace("9.999631e-01", "nan");
        assert!(matches!(
            Calibration::parse(path, &nan),
            Err(KittiError::InvalidCalibration { .. })
        ));
        let scaled = KITTI.replace("R0_rect: 9.999239e-01", "R0_rect: 2.0");
        assert!(matches!(
            Calibration::parse(path, &scaled),
            Err(KittiError::InvalidCalibration { .. })
        ));
    }
}
