//! The sensor files: LiDAR `.pcd.bin` sweeps as `sensor_msgs/PointCloud2`, camera JPEGs as
//! `sensor_msgs/CompressedImage` (bytes unchanged).
//!
//! A `.pcd.bin` is little-endian float32 × 5 per point: x, y, z [m] in the LiDAR frame,
//! intensity, and the laser's ring index. The cloud carries x, y, z, intensity (float32) and
//! ring (uint16) at the simulator's offsets; there is no per-point `time` field, since the
//! file holds none (the stamp is the end of the sweep, nuScenes' convention).

use std::path::Path;

use super::database::{blob_size, read_bounded};
use super::NuScenesError;
use crate::ros::msgs::sensor_msgs::{CompressedImage, PointCloud2, PointField};
use crate::ros::msgs::std_msgs::Header;

/// Bytes per point in a `.pcd.bin`.
const FILE_POINT_BYTES: u64 = 20;
/// Largest point file read [bytes] (a LIDAR_TOP sweep is about 35 k points, 0.7 MB).
const MAX_POINT_FILE_BYTES: u64 = 64 << 20;
/// Largest image read [bytes] (a 1600 × 900 JPEG is a few hundred kB).
const MAX_IMAGE_BYTES: u64 = 32 << 20;
/// Bytes per point in the cloud: x, y, z, intensity, ring, 2 bytes padding.
const CLOUD_POINT_STEP: usize = 20;
/// Bytes per point in a cloud without rings: x, y, z, intensity.
const CLOUD_XYZI_BYTES: usize = 16;

/// Checks a point file before anything is written: present, bounded, whole points.
pub(crate) fn check_point_file(path: &Path) -> Result<(), NuScenesError> {
    let len = blob_size(path, MAX_POINT_FILE_BYTES)?;
    if !len.is_multiple_of(FILE_POINT_BYTES) {
        return Err(NuScenesError::PointFileSize {
            path: path.to_owned(),
            len,
        });
    }
    Ok(())
}

/// Checks an image before anything is written: present and bounded.
pub(crate) fn check_image_file(path: &Path) -> Result<(), NuScenesError> {
    blob_size(path, MAX_IMAGE_BYTES).map(|_| ())
}

/// The sweep in `path` as a cloud with `header`.
pub(crate) fn read_point_cloud(path: &Path, header: Header) -> Result<PointCloud2, NuScenesError> {
    let bytes = read_bounded(path, MAX_POINT_FILE_BYTES)?;
    if !(bytes.len() as u64).is_multiple_of(FILE_POINT_BYTES) {
        return Err(NuScenesError::PointFileSize {
            path: path.to_owned(),
            len: bytes.len() as u64,
        });
    }
    let points = bytes.len() / FILE_POINT_BYTES as usize;
    let mut xyzi = Vec::with_capacity(points);
    let mut rings = Vec::with_capacity(points);
    for (index, point) in bytes.chunks_exact(FILE_POINT_BYTES as usize).enumerate() {
        let float = |i: usize| f32::from_le_bytes(point[4 * i..4 * i + 4].try_into().unwrap());
        let ring = float(4);
        if !(ring.is_finite() && (0.0..=f32::from(u16::MAX)).contains(&ring)) {
            return Err(NuScenesError::InvalidRing {
                path: path.to_owned(),
                index,
                value: ring,
            });
        }
        xyzi.push([float(0), float(1), float(2), float(3)]);
        rings.push(ring.round() as u16);
    }
    Ok(point_cloud(header, &xyzi, Some(&rings)))
}

/// A cloud of x, y, z [m] and intensity (float32), with the laser's ring (uint16, then 2 bytes
/// of padding: the simulator's offsets) where the source has one; the KITTI converter shares it.
pub(crate) fn point_cloud(header: Header, xyzi: &[[f32; 4]], rings: Option<&[u16]>) -> PointCloud2 {
    let point_step = if rings.is_some() {
        CLOUD_POINT_STEP
    } else {
        CLOUD_XYZI_BYTES
    };
    let mut data = Vec::with_capacity(xyzi.len() * point_step);
    for (index, point) in xyzi.iter().enumerate() {
        for v in point {
            data.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(rings) = rings {
            data.extend_from_slice(&rings[index].to_le_bytes());
            data.extend_from_slice(&[0, 0]);
        }
    }
    let field = |name: &str, offset: u32, datatype: u8| PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    };
    let mut fields = vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
        field("intensity", 12, PointField::FLOAT32),
    ];
    if rings.is_some() {
        fields.push(field("ring", 16, PointField::UINT16));
    }
    PointCloud2 {
        header,
        height: 1,
        width: xyzi.len() as u32,
        fields,
        is_bigendian: false,
        point_step: point_step as u32,
        row_step: data.len() as u32,
        data,
        is_dense: xyzi.iter().all(|p| p.iter().all(|v| v.is_finite())),
    }
}

/// The JPEG in `path`, unchanged, with `header`.
pub(crate) fn read_jpeg(path: &Path, header: Header) -> Result<CompressedImage, NuScenesError> {
    let data = read_bounded(path, MAX_IMAGE_BYTES)?;
    // Start-of-image marker.
    if !data.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Err(NuScenesError::NotJpeg {
            path: path.to_owned(),
        });
    }
    Ok(CompressedImage {
        header,
        format: "jpeg".into(),
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pointcloud::{decode_point_cloud, PointCloudLimits};

    fn write_points(dir: &Path, values: &[f32]) -> std::path::PathBuf {
        let path = dir.join("sweep.pcd.bin");
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn sweep_decodes_to_the_file_values() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_points(
            dir.path(),
            &[1.5, -2.0, 0.25, 17.0, 3.0, -40.0, 60.5, -1.75, 255.0, 31.0],
        );
        check_point_file(&path).unwrap();
        let cloud = read_point_cloud(&path, Header::default()).unwrap();
        let decoded = decode_point_cloud(&cloud, &PointCloudLimits::default()).unwrap();
        let points = decoded.points;
        assert_eq!(points.xyz_m, vec![[1.5, -2.0, 0.25], [-40.0, 60.5, -1.75]]);
        assert_eq!(points.intensity, Some(vec![17.0, 255.0]));
        assert_eq!(points.ring, Some(vec![3, 31]));
        assert_eq!(points.time_offset_s, None);
        assert!(cloud.is_dense);
    }

    #[test]
    fn non_finite_points_make_the_cloud_sparse() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_points(dir.path(), &[f32::NAN, 0.0, 0.0, 1.0, 0.0]);
        assert!(!read_point_cloud(&path, Header::default()).unwrap().is_dense);
    }

    #[test]
    fn bad_point_files_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_points(dir.path(), &[0.0; 6]);
        assert!(matches!(
            check_point_file(&path),
            Err(NuScenesError::PointFileSize { len: 24, .. })
        ));
        assert!(matches!(
            read_point_cloud(&path, Header::default()),
            Err(NuScenesError::PointFileSize { len: 24, .. })
        ));
        let path = write_points(dir.path(), &[0.0, 0.0, 0.0, 1.0, -1.0]);
        assert!(matches!(
            read_point_cloud(&path, Header::default()),
            Err(NuScenesError::InvalidRing { index: 0, .. })
        ));
        // A sparse file: the size is refused before a byte is read.
        let huge = dir.path().join("huge.pcd.bin");
        std::fs::File::create(&huge)
            .unwrap()
            .set_len(MAX_POINT_FILE_BYTES + FILE_POINT_BYTES)
            .unwrap();
        assert!(matches!(
            check_point_file(&huge),
            Err(NuScenesError::TooLarge { .. })
        ));
        let missing = dir.path().join("missing.pcd.bin");
        assert!(matches!(
            check_point_file(&missing),
            Err(NuScenesError::Read { .. })
        ));
        let text = dir.path().join("not.jpg");
        std::fs::write(&text, b"hello").unwrap();
        assert!(matches!(
            read_jpeg(&text, Header::default()),
            Err(NuScenesError::NotJpeg { .. })
        ));
    }
}
