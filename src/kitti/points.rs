//! A frame's `velodyne/<id>.bin`: little-endian float32 × 4 per point, x, y, z [m] in the LiDAR
//! frame (x forward, y left, z up) and reflectance (0–1 in KITTI; 1 throughout in the Argoverse
//! frames, which carry none). No ring, no per-point time: one sweep, stamped as a whole.

use std::path::Path;

use super::KittiError;
use crate::files;

/// Bytes per point in a `.bin`.
const FILE_POINT_BYTES: u64 = 16;
/// Largest point file read [bytes] (an HDL-64E sweep is about 120 k points, 2 MB).
const MAX_POINT_FILE_BYTES: u64 = 64 << 20;

/// Checks a point file before anything is written: present, bounded, whole points.
pub(crate) fn check_point_file(path: &Path) -> Result<(), KittiError> {
    let len = files::checked_size(path, MAX_POINT_FILE_BYTES, "KITTI point file")?;
    whole_points(path, len)
}

fn whole_points(path: &Path, len: u64) -> Result<(), KittiError> {
    if len.is_multiple_of(FILE_POINT_BYTES) {
        Ok(())
    } else {
        Err(KittiError::PointFileSize {
            path: path.to_owned(),
            len,
        })
    }
}

/// The points of `path`: x, y, z [m], reflectance.
pub(crate) fn read_points(path: &Path) -> Result<Vec<[f32; 4]>, KittiError> {
    let bytes = files::read_bytes(path, MAX_POINT_FILE_BYTES, "KITTI point file")?;
    whole_points(path, bytes.len() as u64)?;
    Ok(bytes
        .chunks_exact(FILE_POINT_BYTES as usize)
        .map(|point| {
            let float = |i: usize| f32::from_le_bytes(point[4 * i..4 * i + 4].try_into().unwrap());
            [float(0), float(1), float(2), float(3)]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::files::FileError;

    #[test]
    fn points_read_as_written_and_bad_files_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("000000.bin");
        let values = [1.5f32, -2.0, 0.25, 0.5, 40.0, 3.0, -1.75, 0.0];
        std::fs::write(
            &path,
            values
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<_>>(),
        )
        .unwrap();
        check_point_file(&path).unwrap();
        assert_eq!(
            read_points(&path).unwrap(),
            vec![[1.5, -2.0, 0.25, 0.5], [40.0, 3.0, -1.75, 0.0]]
        );
        std::fs::write(&path, [0u8; 20]).unwrap();
        assert!(matches!(
            check_point_file(&path),
            Err(KittiError::PointFileSize { len: 20, .. })
        ));
        // A sparse file: the size is refused before a byte is read.
        std::fs::File::create(&path)
            .unwrap()
            .set_len(MAX_POINT_FILE_BYTES + FILE_POINT_BYTES)
            .unwrap();
        assert!(matches!(
            read_points(&path),
            Err(KittiError::File(FileError::TooLarge { .. }))
        ));
        assert!(matches!(
            check_point_file(&dir.path().join("missing.bin")),
            Err(KittiError::File(FileError::Io { .. }))
        ));
    }
}
