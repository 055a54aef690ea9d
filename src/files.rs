//! Reading a whole file under a size limit, the one way this crate reads what it parses
//! (configs, weights, parameter files, dataset tables and blobs): the size is checked before
//! anything is allocated, and again while reading, since the file may grow in between.

use std::io::Read;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why a file could not be read.
#[derive(Debug, Error)]
pub enum FileError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {size} bytes is more than the {limit} a {what} may have")]
    TooLarge {
        path: PathBuf,
        size: u64,
        limit: u64,
        what: &'static str,
    },
    #[error("{path}: a {what} must be UTF-8 text")]
    NotText { path: PathBuf, what: &'static str },
}

impl FileError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// The size of the file at `path` [bytes], which must exist and hold at most `limit` bytes
/// (`what` names the kind of file in the error).
pub fn checked_size(path: &Path, limit: u64, what: &'static str) -> Result<u64, FileError> {
    let size = std::fs::metadata(path)
        .map_err(|e| FileError::io(path, e))?
        .len();
    if size > limit {
        return Err(FileError::TooLarge {
            path: path.to_owned(),
            size,
            limit,
            what,
        });
    }
    Ok(size)
}

/// The bytes of a file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, FileError> {
    let size = checked_size(path, limit, what)?;
    let mut bytes = Vec::with_capacity(size as usize);
    std::fs::File::open(path)
        .map_err(|e| FileError::io(path, e))?
        .take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(FileError::TooLarge {
            path: path.to_owned(),
            size: bytes.len() as u64,
            limit,
            what,
        });
    }
    Ok(bytes)
}

/// The text of a UTF-8 file of at most `limit` bytes.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, FileError> {
    String::from_utf8(read_bytes(path, limit, what)?).map_err(|_| FileError::NotText {
        path: path.to_owned(),
        what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.json");
        std::fs::write(&path, b"0123456789").unwrap();
        assert_eq!(read_text(&path, 10, "config").unwrap(), "0123456789");
        let err = read_bytes(&path, 9, "config").unwrap_err();
        assert!(
            matches!(
                err,
                FileError::TooLarge {
                    size: 10,
                    limit: 9,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("a config may have"), "{err}");
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert!(matches!(
            read_text(&path, 10, "config"),
            Err(FileError::NotText { .. })
        ));
        assert!(matches!(
            checked_size(&dir.path().join("missing"), 10, "config"),
            Err(FileError::Io { .. })
        ));
    }
}
