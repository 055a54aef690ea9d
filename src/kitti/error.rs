//! What can go wrong reading a KITTI object folder or converting its frames.

use std::path::PathBuf;

use thiserror::Error;

use crate::bag::BagError;
use crate::files::FileError;

/// Errors of the reader and the converter; each names the file (and line) at fault.
#[derive(Debug, Error)]
pub enum KittiError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("cannot list {path}: {source}")]
    List {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "point file {path} is {len} bytes, not a whole number of 16-byte points \
         (x, y, z, reflectance as float32)"
    )]
    PointFileSize { path: PathBuf, len: u64 },
    #[error("{path}: calibration `{key}` is missing")]
    MissingCalibration { path: PathBuf, key: &'static str },
    #[error("{path}: calibration `{key}` {reason}")]
    InvalidCalibration {
        path: PathBuf,
        key: String,
        reason: String,
    },
    #[error("{path}, line {line}: {reason}")]
    InvalidLabel {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("{path}, line {line}: `{name}` is not a KITTI or Argoverse class")]
    UnknownClass {
        path: PathBuf,
        line: usize,
        name: String,
    },
    #[error("no frame `{id}` in {dir}")]
    UnknownFrame { id: String, dir: PathBuf },
    #[error("{dir} holds no frames (no `*.bin` file)")]
    NoFrames { dir: PathBuf },
    #[error("invalid conversion settings: {0}")]
    InvalidConfig(String),
    #[error("writing the bag: {0}")]
    Bag(#[from] BagError),
}
