//! Bounded file reads: every size is checked before a byte is read or a buffer allocated.

use std::io::Read;
use std::path::Path;

use super::KittiError;

/// The size of the file at `path`, which must exist and hold at most `limit` bytes.
pub(crate) fn file_size(path: &Path, limit: u64) -> Result<u64, KittiError> {
    let size = std::fs::metadata(path)
        .map_err(|source| KittiError::Read {
            path: path.to_owned(),
            source,
        })?
        .len();
    if size > limit {
        return Err(KittiError::TooLarge {
            path: path.to_owned(),
            size,
            limit,
        });
    }
    Ok(size)
}

/// The bytes of `path`, at most `limit` of them (a file that grew after the size check is
/// still refused).
pub(crate) fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, KittiError> {
    let read_error = |source| KittiError::Read {
        path: path.to_owned(),
        source,
    };
    let size = file_size(path, limit)?;
    let mut bytes = Vec::with_capacity(size as usize);
    std::fs::File::open(path)
        .map_err(read_error)?
        .take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > limit {
        return Err(KittiError::TooLarge {
            path: path.to_owned(),
            size: bytes.len() as u64,
            limit,
        });
    }
    Ok(bytes)
}

/// The text of `path`, at most `limit` bytes.
pub(crate) fn read_text(path: &Path, limit: u64) -> Result<String, KittiError> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|_| KittiError::NotText {
        path: path.to_owned(),
    })
}
