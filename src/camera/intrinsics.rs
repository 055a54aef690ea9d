//! `sensor_msgs/CameraInfo` → validated intrinsics, and projection of points in the camera's
//! optical frame (REP-103 optical: z forward, x right, y down) to pixels.
//!
//! Pixel convention (ROS/OpenCV): pixel centres sit at integer coordinates, so an image of
//! `width × height` covers u ∈ [−0.5, width − 0.5), v ∈ [−0.5, height − 0.5), and rounding a
//! projection gives the column and row of the pixel it lands in.

use nalgebra::{Matrix3, Matrix3x4, Point2, Point3, Rotation3};

use crate::ros::msgs::sensor_msgs::CameraInfo;

/// Lens distortion of the raw image, applied to normalized coordinates (x/z, y/z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distortion {
    /// `""` or `none` (or coefficients all zero without a model): an ideal pinhole.
    None,
    /// `plumb_bob`, D = (k1, k2, p1, p2, k3): radial `1 + k1r² + k2r⁴ + k3r⁶` and tangential
    /// p1, p2 (OpenCV's 5-coefficient model).
    PlumbBob { k: [f64; 3], p: [f64; 2] },
    /// `rational_polynomial`, D = (k1, k2, p1, p2, k3, k4, k5, k6): radial
    /// `(1 + k1r² + k2r⁴ + k3r⁶) / (1 + k4r² + k5r⁴ + k6r⁶)` and tangential p1, p2.
    RationalPolynomial { k: [f64; 6], p: [f64; 2] },
    /// `equidistant`, D = (k1, k2, k3, k4): OpenCV's fisheye model, θ = atan(r),
    /// `θd = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸)`, distorted radius θd.
    Equidistant { k: [f64; 4] },
}

impl Distortion {
    fn from_model(model: &str, d: &[f64]) -> Result<Self, CameraInfoError> {
        let coefficients = |expected: usize| {
            if d.len() == expected {
                Ok(d)
            } else {
                Err(CameraInfoError::DistortionCount {
                    model: model.to_owned(),
                    expected,
                    actual: d.len(),
                })
            }
        };
        Ok(match model {
            "" | "none" => {
                if d.iter().any(|&c| c != 0.0) {
                    return Err(CameraInfoError::CoefficientsWithoutModel { count: d.len() });
                }
                Self::None
            }
            "plumb_bob" => {
                let d = coefficients(5)?;
                Self::PlumbBob {
                    k: [d[0], d[1], d[4]],
                    p: [d[2], d[3]],
                }
            }
            "rational_polynomial" => {
                let d = coefficients(8)?;
                Self::RationalPolynomial {
                    k: [d[0], d[1], d[4], d[5], d[6], d[7]],
                    p: [d[2], d[3]],
                }
            }
            "equidistant" => {
                let d = coefficients(4)?;
                Self::Equidistant {
                    k: [d[0], d[1], d[2], d[3]],
                }
            }
            _ => {
                return Err(CameraInfoError::UnknownDistortionModel {
                    model: model.to_owned(),
                })
            }
        })
    }

    /// Radial and tangential coefficients of the polynomial models, zero-padded.
    fn polynomial(&self) -> Option<([f64; 6], [f64; 2])> {
        match *self {
            Self::PlumbBob { k, p } => Some(([k[0], k[1], k[2], 0.0, 0.0, 0.0], p)),
            Self::RationalPolynomial { k, p } => Some((k, p)),
            Self::None | Self::Equidistant { .. } => None,
        }
    }

    /// The distorted radius of an undistorted normalized radius `r`, tangential terms left out.
    fn distorted_radius(&self, r: f64) -> f64 {
        match (self, self.polynomial()) {
            (_, Some((k, _))) => r * radial_factor(&k, r * r),
            (Self::Equidistant { k }, None) => equidistant_radius(k, r),
            _ => r,
        }
    }

    /// Normalized undistorted (x/z, y/z) → normalized distorted coordinates.
    fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        if let Some((k, p)) = self.polynomial() {
            let r2 = x * x + y * y;
            let radial = radial_factor(&k, r2);
            return (
                x * radial + 2.0 * p[0] * x * y + p[1] * (r2 + 2.0 * x * x),
                y * radial + p[0] * (r2 + 2.0 * y * y) + 2.0 * p[1] * x * y,
            );
        }
        let r = x.hypot(y);
        if r < 1e-12 {
            return (x, y);
        }
        let scale = self.distorted_radius(r) / r;
        (x * scale, y * scale)
    }
}

/// `(1 + k1r² + k2r⁴ + k3r⁶) / (1 + k4r² + k5r⁴ + k6r⁶)` at `r2` = r².
fn radial_factor(k: &[f64; 6], r2: f64) -> f64 {
    let (r4, r6) = (r2 * r2, r2 * r2 * r2);
    (1.0 + k[0] * r2 + k[1] * r4 + k[2] * r6) / (1.0 + k[3] * r2 + k[4] * r4 + k[5] * r6)
}

/// θd of the fisheye model at normalized radius `r`.
fn equidistant_radius(k: &[f64; 4], r: f64) -> f64 {
    let theta = r.atan();
    let t2 = theta * theta;
    theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
}

/// Angular step of the scan for where a distortion model folds back [rad].
const FOLD_SCAN_STEP_RAD: f64 = 1e-4;

/// The largest undistorted normalized radius up to which the distorted radius keeps growing.
///
/// Fitted polynomials turn over beyond the calibrated field of view; past that radius a point
/// far outside the view would project back into the image as a ghost, so it is refused.
fn monotonic_radius(distortion: &Distortion) -> f64 {
    let steps = (std::f64::consts::FRAC_PI_2 / FOLD_SCAN_STEP_RAD) as usize;
    let mut previous = 0.0;
    for i in 1..steps {
        let distorted = distortion.distorted_radius((i as f64 * FOLD_SCAN_STEP_RAD).tan());
        // Also stops at NaN (a vanishing rational denominator).
        let growing = distorted > previous;
        if !growing {
            return ((i - 1) as f64 * FOLD_SCAN_STEP_RAD).tan();
        }
        previous = distorted;
    }
    f64::INFINITY
}

/// Validated calibration of one camera, from `sensor_msgs/CameraInfo`.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraIntrinsics {
    frame_id: String,
    width_px: u32,
    height_px: u32,
    k: Matrix3<f64>,
    distortion: Distortion,
    rect_from_optical: Rotation3<f64>,
    p: Matrix3x4<f64>,
    max_radius: f64,
}

impl CameraIntrinsics {
    /// Validates `info`: finite K, D, R, P; K and P of pinhole form (positive focal lengths,
    /// last row (0, 0, 1 [, 0])); R a rotation (all zero, as some drivers send for monocular
    /// cameras, is read as identity); D matching the model; no binning or ROI.
    pub fn from_camera_info(info: &CameraInfo) -> Result<Self, CameraInfoError> {
        if info.width == 0 || info.height == 0 {
            return Err(CameraInfoError::ZeroSize {
                width: info.width,
                height: info.height,
            });
        }
        for (matrix, values) in [
            ("K", &info.k[..]),
            ("D", &info.d),
            ("R", &info.r),
            ("P", &info.p),
        ] {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(CameraInfoError::NonFinite { matrix });
            }
        }
        if info.k.iter().all(|&v| v == 0.0) {
            return Err(CameraInfoError::Uncalibrated);
        }
        let k = Matrix3::from_row_slice(&info.k);
        if !is_pinhole(&k) {
            return Err(CameraInfoError::NotPinhole { matrix: "K" });
        }
        let p = Matrix3x4::from_row_slice(&info.p);
        if !is_pinhole(&p.fixed_view::<3, 3>(0, 0).into_owned()) || p[(2, 3)] != 0.0 {
            return Err(CameraInfoError::NotPinhole { matrix: "P" });
        }
        let rect_from_optical = rotation(&info.r)?;
        let roi = &info.roi;
        let full_roi = roi.x_offset == 0
            && roi.y_offset == 0
            && (roi.width == 0 || roi.width == info.width)
            && (roi.height == 0 || roi.height == info.height);
        if info.binning_x > 1 || info.binning_y > 1 || !full_roi {
            return Err(CameraInfoError::UnsupportedBinningOrRoi);
        }
        let distortion = Distortion::from_model(&info.distortion_model, &info.d)?;
        Ok(Self {
            frame_id: info.header.frame_id.clone(),
            width_px: info.width,
            height_px: info.height,
            k,
            distortion,
            rect_from_optical,
            p,
            max_radius: monotonic_radius(&distortion),
        })
    }

    /// An ideal pinhole camera (no distortion, not rectified): focal lengths and principal
    /// point [px] of a `width_px` × `height_px` image in the optical frame `frame_id`.
    pub fn pinhole(
        frame_id: &str,
        [width_px, height_px]: [u32; 2],
        [fx, fy]: [f64; 2],
        [cx, cy]: [f64; 2],
    ) -> Result<Self, CameraInfoError> {
        let mut info = CameraInfo {
            width: width_px,
            height: height_px,
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            ..CameraInfo::default()
        };
        info.header.frame_id = frame_id.to_owned();
        Self::from_camera_info(&info)
    }

    /// The calibration of this camera's images resized to `width_px` × `height_px`: K and P
    /// scaled per axis about pixel centres (u' = s·(u + ½) − ½), distortion and R unchanged
    /// (they act on normalized coordinates). `None` for a zero size.
    pub fn resized(&self, [width_px, height_px]: [u32; 2]) -> Option<Self> {
        if width_px == 0 || height_px == 0 {
            return None;
        }
        let sx = f64::from(width_px) / f64::from(self.width_px);
        let sy = f64::from(height_px) / f64::from(self.height_px);
        let scale = Matrix3::new(
            sx,
            0.0,
            0.5 * sx - 0.5,
            0.0,
            sy,
            0.5 * sy - 0.5,
            0.0,
            0.0,
            1.0,
        );
        Some(Self {
            width_px,
            height_px,
            k: scale * self.k,
            p: scale * self.p,
            ..self.clone()
        })
    }

    /// The calibration of this camera's images mirrored left to right (u' = W − 1 − u), for an
    /// optical frame whose x axis is mirrored with them: cx moves, the focal lengths stay.
    /// `None` for a distorted or rectified (R ≠ I) camera, which the mirror does not keep in
    /// its model's form.
    pub fn mirrored(&self) -> Option<Self> {
        if self.distortion != Distortion::None || self.rect_from_optical != Rotation3::identity() {
            return None;
        }
        let right = f64::from(self.width_px) - 1.0;
        let (mut k, mut p) = (self.k, self.p);
        k[(0, 2)] = right - k[(0, 2)];
        p[(0, 2)] = right - p[(0, 2)];
        p[(0, 3)] = -p[(0, 3)];
        Some(Self {
            k,
            p,
            ..self.clone()
        })
    }

    /// The camera's optical frame.
    pub fn frame_id(&self) -> &str {
        &self.frame_id
    }

    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// Intrinsic matrix of the raw (distorted) image.
    pub fn k(&self) -> &Matrix3<f64> {
        &self.k
    }

    pub fn distortion(&self) -> &Distortion {
        &self.distortion
    }

    /// R: rotates points from the optical frame into the rectified frame P applies to.
    pub fn rect_from_optical(&self) -> &Rotation3<f64> {
        &self.rect_from_optical
    }

    /// Projection matrix of the rectified image.
    pub fn p(&self) -> &Matrix3x4<f64> {
        &self.p
    }

    /// Pixel (u, v) in the raw image of `point_optical` (optical frame [m]), through K and the
    /// distortion model; `None` behind the camera (z ≤ 0), beyond where the distortion model
    /// folds back, or outside the image.
    pub fn project_raw(&self, point_optical: &Point3<f64>) -> Option<Point2<f64>> {
        let in_front = point_optical.z > 0.0; // false for NaN too
        if !in_front {
            return None;
        }
        let (x, y) = (
            point_optical.x / point_optical.z,
            point_optical.y / point_optical.z,
        );
        let before_fold = x * x + y * y <= self.max_radius * self.max_radius;
        if !before_fold {
            return None;
        }
        let (xd, yd) = self.distortion.distort(x, y);
        let k = &self.k;
        let u = k[(0, 0)] * xd + k[(0, 1)] * yd + k[(0, 2)];
        let v = k[(1, 1)] * yd + k[(1, 2)];
        self.inside(u, v)
    }

    /// Pixel (u, v) in the rectified image of `point_rect`, a point in the rectified frame P
    /// applies to (for a monocular camera R = I and this is the optical frame [m]; for the
    /// second camera of a stereo pair, the first camera's rectified frame); `None` behind the
    /// camera or outside the image.
    pub fn project_rectified(&self, point_rect: &Point3<f64>) -> Option<Point2<f64>> {
        let uvw = self.p * point_rect.to_homogeneous();
        let in_front = uvw.z > 0.0;
        if !in_front {
            return None;
        }
        self.inside(uvw.x / uvw.z, uvw.y / uvw.z)
    }

    fn inside(&self, u: f64, v: f64) -> Option<Point2<f64>> {
        let in_range = |value: f64, size: u32| value >= -0.5 && value < f64::from(size) - 0.5;
        (in_range(u, self.width_px) && in_range(v, self.height_px)).then(|| Point2::new(u, v))
    }
}

/// Whether `m` (K, or the left block of P) is upper triangular with positive focal lengths
/// and 1 at (2, 2).
fn is_pinhole(m: &Matrix3<f64>) -> bool {
    m[(0, 0)] > 0.0
        && m[(1, 1)] > 0.0
        && [m[(1, 0)], m[(2, 0)], m[(2, 1)]] == [0.0; 3]
        && m[(2, 2)] == 1.0
}

/// R as a rotation; all zero means unset (identity).
fn rotation(r: &[f64; 9]) -> Result<Rotation3<f64>, CameraInfoError> {
    if r.iter().all(|&v| v == 0.0) {
        return Ok(Rotation3::identity());
    }
    let m = Matrix3::from_row_slice(r);
    let orthonormal = (m.transpose() * m - Matrix3::identity()).amax() < 1e-6;
    if !orthonormal || m.determinant() <= 0.0 {
        return Err(CameraInfoError::NotARotation);
    }
    Ok(Rotation3::from_matrix_unchecked(m))
}

/// A `CameraInfo` this crate cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraInfoError {
    #[error("image size {width}×{height} is empty")]
    ZeroSize { width: u32, height: u32 },
    #[error("{matrix} contains NaN or infinite values")]
    NonFinite { matrix: &'static str },
    #[error("K is all zero: the camera is not calibrated")]
    Uncalibrated,
    #[error(
        "{matrix} is not a pinhole matrix (positive fx, fy; zero below the diagonal; 1 at (2, 2))"
    )]
    NotPinhole { matrix: &'static str },
    #[error("R is not a rotation matrix")]
    NotARotation,
    #[error("unknown distortion model `{model}`")]
    UnknownDistortionModel { model: String },
    #[error("distortion model `{model}` needs {expected} coefficients, D has {actual}")]
    DistortionCount {
        model: String,
        expected: usize,
        actual: usize,
    },
    #[error("D has {count} coefficients, not all zero, but names no distortion model")]
    CoefficientsWithoutModel { count: usize },
    #[error("binned or ROI-cropped images are not supported")]
    UnsupportedBinningOrRoi,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 640 × 480, fx = fy = 500, cx = 320, cy = 240, P = [K | 0], no distortion.
    fn info(model: &str, d: &[f64]) -> CameraInfo {
        let k = [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0];
        CameraInfo {
            width: 640,
            height: 480,
            distortion_model: model.to_owned(),
            d: d.to_vec(),
            k,
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                500.0, 0.0, 320.0, 0.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            ..CameraInfo::default()
        }
    }

    fn intrinsics(model: &str, d: &[f64]) -> CameraIntrinsics {
        CameraIntrinsics::from_camera_info(&info(model, d)).expect("valid camera info")
    }

    fn assert_projects(camera: &CameraIntrinsics, point: [f64; 3], expected: [f64; 2]) {
        let uv = camera
            .project_raw(&Point3::from(point))
            .expect("inside the image");
        assert!(
            (uv.x - expected[0]).abs() < 1e-9 && (uv.y - expected[1]).abs() < 1e-9,
            "{point:?} → {uv} not {expected:?}"
        );
    }

    #[test]
    fn a_resized_calibration_projects_where_the_resized_image_shows_the_point() {
        // Radial-tangential distortion, so the resize must leave D alone and scale only K, P.
        let camera = intrinsics("plumb_bob", &[-0.2, 0.05, 0.001, -0.002, 0.0]);
        let half = camera.resized([320, 240]).expect("a non-zero size");
        assert_eq!([half.width_px(), half.height_px()], [320, 240]);
        for point in [[1.0, 0.5, 10.0], [-2.0, 1.0, 6.0], [0.0, 0.0, 3.0]] {
            let full = camera.project_raw(&Point3::from(point)).unwrap();
            // Pixel centres: full-size pixels 0 and 1 (centres 0, 1) are half-size pixel 0
            // (centre 0), so u' = (u + 0.5) / 2 - 0.5.
            assert_projects(
                &half,
                point,
                [(full.x + 0.5) / 2.0 - 0.5, (full.y + 0.5) / 2.0 - 0.5],
            );
            let rect = half.project_rectified(&Point3::from(point)).unwrap();
            let full_rect = camera.project_rectified(&Point3::from(point)).unwrap();
            assert!((rect.x - ((full_rect.x + 0.5) / 2.0 - 0.5)).abs() < 1e-9);
        }
        assert!(camera.resized([0, 240]).is_none());
    }

    #[test]
    fn a_mirrored_calibration_projects_the_mirrored_point_to_the_mirrored_pixel() {
        let camera = intrinsics("", &[]);
        let mirrored = camera.mirrored().expect("an ideal pinhole mirrors");
        for point in [[1.0, 0.5, 10.0], [-2.0, 1.0, 6.0]] {
            let uv = camera.project_raw(&Point3::from(point)).unwrap();
            let [x, y, z] = point;
            assert_projects(&mirrored, [-x, y, z], [639.0 - uv.x, uv.y]);
        }
        assert!(intrinsics("plumb_bob", &[-0.2, 0.05, 0.001, -0.002, 0.0])
            .mirrored()
            .is_none());
    }

    #[test]
    fn pinhole_projection_matches_hand_computation() {
        let camera = intrinsics("", &[]);
        assert_eq!(camera.distortion(), &Distortion::None);
        // u = 500·1/10 + 320, v = 500·0.5/10 + 240.
        assert_projects(&camera, [1.0, 0.5, 10.0], [370.0, 265.0]);
        assert_projects(&camera, [0.0, 0.0, 3.0], [320.0, 240.0]);
        // The image spans [−0.5, 639.5) × [−0.5, 479.5).
        assert_projects(&camera, [-320.25, -240.25, 500.0], [-0.25, -0.25]);
        assert_projects(&camera, [319.25, 239.25, 500.0], [639.25, 479.25]);
        for outside in [
            [-320.75, 0.0, 500.0],
            [319.75, 0.0, 500.0],
            [0.0, 239.75, 500.0],
        ] {
            assert_eq!(
                camera.project_raw(&Point3::from(outside)),
                None,
                "{outside:?}"
            );
        }
    }

    #[test]
    fn points_behind_or_beside_the_camera_do_not_project() {
        let camera = intrinsics("plumb_bob", &[0.1, 0.0, 0.0, 0.0, 0.0]);
        for point in [
            [1.0, 0.5, -10.0],
            [1.0, 0.5, 0.0],
            [10.0, 0.0, 10.0],
            [0.0, 5.0, 10.0],
        ] {
            assert_eq!(camera.project_raw(&Point3::from(point)), None, "{point:?}");
        }
        assert_eq!(camera.project_raw(&Point3::new(f64::NAN, 0.0, 1.0)), None);
        assert_eq!(
            camera.project_rectified(&Point3::new(1.0, 0.5, -10.0)),
            None
        );
    }

    #[test]
    fn plumb_bob_radial_and_tangential_by_hand() {
        // x = 0.1, y = 0.05, r² = 0.0125; k1 = 0.1 → radial 1.00125; p1 = 0.01 →
        // Δx = 2·p1·x·y = 1e-4, Δy = p1·(r² + 2y²) = 1.75e-4.
        // x'' = 0.100225, y'' = 0.0502375 → u = 370.1125, v = 265.11875.
        let camera = intrinsics("plumb_bob", &[0.1, 0.0, 0.01, 0.0, 0.0]);
        assert_eq!(
            camera.distortion(),
            &Distortion::PlumbBob {
                k: [0.1, 0.0, 0.0],
                p: [0.01, 0.0]
            }
        );
        assert_projects(&camera, [1.0, 0.5, 10.0], [370.1125, 265.11875]);
        // p2 = 0.02 alone: Δx = p2·(r² + 2x²) = 6.5e-4, Δy = 2·p2·x·y = 2e-4.
        let camera = intrinsics("plumb_bob", &[0.0, 0.0, 0.0, 0.02, 0.0]);
        assert_projects(&camera, [1.0, 0.5, 10.0], [370.325, 265.1]);
    }

    #[test]
    fn rational_polynomial_by_hand() {
        // D = (k1, k2, p1, p2, k3, k4, k5, k6); k1 = 0.1, k4 = 0.05, r² = 0.0125:
        // radial = 1.00125 / 1.000625 = 1.000624609618988.
        let camera = intrinsics(
            "rational_polynomial",
            &[0.1, 0.0, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0],
        );
        let radial = 1.000_624_609_618_988;
        assert_projects(
            &camera,
            [1.0, 0.5, 10.0],
            [320.0 + 50.0 * radial, 240.0 + 25.0 * radial],
        );
    }

    #[test]
    fn equidistant_fisheye_by_hand() {
        // (0.5, 0, 1): r = 0.5, θ = atan 0.5 = 0.4636476090008061, θ² = 0.21496910533216437,
        // θd = θ(1 + 0.1θ²) = 0.4736146001704361, x' = θd → u = 320 + 500·θd.
        let camera = intrinsics("equidistant", &[0.1, 0.0, 0.0, 0.0]);
        assert_projects(&camera, [0.5, 0.0, 1.0], [556.807_300_085_218, 240.0]);
        assert_projects(&camera, [0.0, 0.0, 1.0], [320.0, 240.0]);
    }

    #[test]
    fn points_past_the_distortion_fold_are_refused() {
        // k1 = −0.5: r(1 − 0.5r²) peaks at r = 0.816. At r = 1.5 it would map back to
        // x'' = −0.1875, u = 226.25, inside the image: a ghost.
        let camera = intrinsics("plumb_bob", &[-0.5, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(camera.project_raw(&Point3::new(1.5, 0.0, 1.0)), None);
        // r = 0.5: 0.5 · 0.875 = 0.4375 → u = 538.75.
        assert_projects(&camera, [0.5, 0.0, 1.0], [538.75, 240.0]);
        assert_projects(
            &camera,
            [0.8, 0.0, 1.0],
            [320.0 + 500.0 * 0.8 * 0.68, 240.0],
        );
    }

    #[test]
    fn rectified_projection_through_p() {
        // Right camera of a stereo pair: fx' = fy' = 400, cx' = 300, cy' = 240, Tx = −400·0.1.
        let mut msg = info("plumb_bob", &[0.1, 0.0, 0.0, 0.0, 0.0]);
        msg.p = [
            400.0, 0.0, 300.0, -40.0, 0.0, 400.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ];
        let camera = CameraIntrinsics::from_camera_info(&msg).expect("valid camera info");
        // u = (400·1 + 300·10 − 40) / 10, v = (400·0.5 + 240·10) / 10.
        assert_eq!(
            camera.project_rectified(&Point3::new(1.0, 0.5, 10.0)),
            Some(Point2::new(336.0, 260.0))
        );
        assert_eq!(
            camera.project_rectified(&Point3::new(100.0, 0.5, 10.0)),
            None
        );
    }

    #[test]
    fn rotation_r_is_kept_and_unset_r_is_identity() {
        let mut msg = info("", &[]);
        msg.r = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let camera = CameraIntrinsics::from_camera_info(&msg).expect("valid camera info");
        let rotated = camera.rect_from_optical() * Point3::new(1.0, 0.0, 0.0);
        assert!((rotated - Point3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        msg.r = [0.0; 9];
        let camera = CameraIntrinsics::from_camera_info(&msg).expect("valid camera info");
        assert_eq!(camera.rect_from_optical(), &Rotation3::identity());
    }

    #[test]
    fn invalid_camera_info_is_a_typed_error() {
        let check = |msg: CameraInfo, expected: CameraInfoError| {
            assert_eq!(CameraIntrinsics::from_camera_info(&msg), Err(expected));
        };
        let mut msg = info("", &[]);
        msg.k = [0.0; 9];
        check(msg, CameraInfoError::Uncalibrated);

        let mut msg = info("", &[]);
        msg.k[0] = -500.0;
        check(msg, CameraInfoError::NotPinhole { matrix: "K" });

        let mut msg = info("", &[]);
        msg.p = [0.0; 12];
        check(msg, CameraInfoError::NotPinhole { matrix: "P" });

        let mut msg = info("", &[]);
        msg.r[0] = 2.0;
        check(msg, CameraInfoError::NotARotation);

        let mut msg = info("", &[]);
        msg.p[2] = f64::INFINITY;
        check(msg, CameraInfoError::NonFinite { matrix: "P" });
        check(
            info("plumb_bob", &[f64::NAN, 0.0, 0.0, 0.0, 0.0]),
            CameraInfoError::NonFinite { matrix: "D" },
        );

        let mut msg = info("", &[]);
        msg.height = 0;
        check(
            msg,
            CameraInfoError::ZeroSize {
                width: 640,
                height: 0,
            },
        );

        let mut msg = info("", &[]);
        msg.binning_x = 2;
        check(msg, CameraInfoError::UnsupportedBinningOrRoi);

        let count = |model: &str, expected, actual| CameraInfoError::DistortionCount {
            model: model.to_owned(),
            expected,
            actual,
        };
        check(info("plumb_bob", &[0.1; 4]), count("plumb_bob", 5, 4));
        check(
            info("rational_polynomial", &[0.1; 5]),
            count("rational_polynomial", 8, 5),
        );
        check(info("equidistant", &[0.1; 5]), count("equidistant", 4, 5));
        check(
            info("kannala_brandt", &[0.1; 4]),
            CameraInfoError::UnknownDistortionModel {
                model: "kannala_brandt".into(),
            },
        );
        check(
            info("", &[0.1, 0.0, 0.0, 0.0, 0.0]),
            CameraInfoError::CoefficientsWithoutModel { count: 5 },
        );
        assert_eq!(
            intrinsics("none", &[0.0; 5]).distortion(),
            &Distortion::None
        );
    }
}
