//! What can go wrong reading a nuScenes dataroot or converting one of its scenes.

use std::path::PathBuf;

use thiserror::Error;

use crate::bag::BagError;
use crate::files::FileError;

/// Errors of the loader and the converter; each names the table, file or token at fault.
#[derive(Debug, Error)]
pub enum NuScenesError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is {size} bytes, more than the {limit} allowed")]
    TooLarge {
        path: PathBuf,
        size: u64,
        limit: u64,
    },
    #[error("table `{table}` ({path}) is not valid nuScenes JSON: {source}")]
    Json {
        table: &'static str,
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("table `{table}` lists token `{token}` twice")]
    DuplicateToken { table: &'static str, token: String },
    #[error(
        "`{table}` record `{token}`: `{field}` points to `{missing}`, which is not in `{target}`"
    )]
    BrokenReference {
        table: &'static str,
        token: String,
        field: &'static str,
        target: &'static str,
        missing: String,
    },
    #[error("`{table}` record `{token}`: the `{field}` chain does not end (a cycle)")]
    Cycle {
        table: &'static str,
        token: String,
        field: &'static str,
    },
    #[error("`{table}` record `{token}`: `{field}` {reason}")]
    InvalidValue {
        table: &'static str,
        token: String,
        field: &'static str,
        reason: String,
    },
    #[error(
        "point file {path} is {len} bytes, not a whole number of 20-byte points \
         (x, y, z, intensity, ring_index as float32)"
    )]
    PointFileSize { path: PathBuf, len: u64 },
    #[error("point file {path}, point {index}: ring_index {value} is not a laser channel")]
    InvalidRing {
        path: PathBuf,
        index: usize,
        value: f32,
    },
    #[error("{path} is not a JPEG image")]
    NotJpeg { path: PathBuf },
    #[error("no scene `{name}`; the scenes are: {}", available.join(", "))]
    UnknownScene {
        name: String,
        available: Vec<String>,
    },
    #[error("scene `{scene}` has no {channel} data at its first sample")]
    MissingChannel { scene: String, channel: String },
    #[error("scene `{scene}`: the {channel} calibration changes within the scene")]
    CalibrationChanged { scene: String, channel: String },
    #[error("invalid conversion settings: {0}")]
    InvalidConfig(String),
    #[error("writing the bag: {0}")]
    Bag(#[from] BagError),
}

impl From<FileError> for NuScenesError {
    fn from(e: FileError) -> Self {
        match e {
            FileError::Io { path, source } => Self::Read { path, source },
            FileError::TooLarge {
                path, size, limit, ..
            } => Self::TooLarge { path, size, limit },
            FileError::NotText { path, .. } => Self::Read {
                path,
                source: std::io::Error::from(std::io::ErrorKind::InvalidData),
            },
        }
    }
}
