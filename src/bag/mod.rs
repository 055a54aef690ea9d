//! rosbag2 input and output: reading MCAP and sqlite3 bags (a bag directory with its
//! `metadata.yaml`, or a single `.mcap` / `.db3` file) as one time-ordered message stream,
//! and writing MCAP bags that `ros2 bag`, Foxglove and rosbags open.
//!
//! Everything read from a file is bounded before it is allocated ([`MAX_MESSAGE_BYTES`] and the
//! limits in [`metadata`]); damage ends the stream with an error that names the file and the
//! byte offset (MCAP) or message id (sqlite), after every message before it was delivered.

mod info;
mod mcap_lengths;
mod mcap_reader;
mod merge;
mod metadata;
mod reader;
mod reindex;
mod sqlite_reader;
mod writer;

use std::path::PathBuf;
use std::sync::Arc;

use thiserror::Error;

use crate::ros::cdr::CdrError;
use crate::ros::msgs::definition::DefinitionError;
use crate::ros::msgs::RosMessage;

pub use info::BagInfo;
pub use merge::Messages;
pub use reader::BagReader;
pub use reindex::{reindex, ReindexedFile};
pub use writer::BagWriter;

/// The largest message (and MCAP record or chunk) we accept, read or written.
pub const MAX_MESSAGE_BYTES: u64 = 512 * 1024 * 1024;

/// Errors reading or writing a bag.
#[derive(Debug, Error)]
pub enum BagError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a rosbag2 bag: expected a directory with metadata.yaml, or a .mcap or .db3 file (a recording cut short has no metadata.yaml: `itx bag reindex DIR` rebuilds it)")]
    NotABag { path: PathBuf },
    #[error("{path}: invalid metadata: {reason}")]
    Metadata { path: PathBuf, reason: String },
    #[error("{path}: {what} of {size} exceeds the limit of {limit}")]
    TooLarge {
        path: PathBuf,
        what: &'static str,
        size: u64,
        limit: u64,
    },
    #[error("{path}: {what} is not supported")]
    Unsupported { path: PathBuf, what: String },
    #[error("{path}: at byte offset {offset}: {reason}")]
    Corrupt {
        path: PathBuf,
        offset: u64,
        reason: String,
    },
    #[error("{path}: at byte offset {offset}: {source}")]
    Mcap {
        path: PathBuf,
        offset: u64,
        source: mcap::McapError,
    },
    #[error("{path}: {}: {source}", after_message_id.map_or("before the first message".to_owned(), |id| format!("after message id {id}")))]
    Sqlite {
        path: PathBuf,
        after_message_id: Option<i64>,
        source: rusqlite::Error,
    },
    #[error("{path}: message id {message_id}: {reason}")]
    CorruptRow {
        path: PathBuf,
        message_id: i64,
        reason: String,
    },
    #[error("topic `{0}` is not in the bag")]
    UnknownTopic(String),
    #[error("topic `{topic}` carries `{actual}`, not `{expected}`")]
    TypeMismatch {
        topic: String,
        expected: &'static str,
        actual: String,
    },
    #[error("topic `{topic}`, message at {log_time_ns} ns: {source}")]
    Cdr {
        topic: String,
        log_time_ns: i64,
        source: CdrError,
    },
    #[error("{path} already exists; a bag is only written into a new directory")]
    AlreadyExists { path: PathBuf },
    #[error("topic `{topic}` was first written as `{first}`, now as `{now}`")]
    TopicTypeChanged {
        topic: String,
        first: String,
        now: String,
    },
    #[error("message type definition: {0}")]
    Definition(#[from] DefinitionError),
}

/// A topic as the bag records it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// `cdr` for ROS 2.
    pub serialization_format: String,
    /// The publishers' offered QoS profiles as rosbag2 stores them (YAML text; may be empty).
    pub offered_qos_profiles: String,
    pub message_count: u64,
}

/// One serialized message read from a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    pub topic: Arc<str>,
    /// `pkg/msg/Type`.
    pub type_name: Arc<str>,
    /// When the recorder received it, nanoseconds since the epoch.
    pub log_time_ns: i64,
    /// The CDR bytes, encapsulation header included.
    pub data: Vec<u8>,
}

impl BagMessage {
    /// Decodes the message as `T`, after checking that the bag recorded it as `T`.
    pub fn decode<T: RosMessage>(&self) -> Result<T, BagError> {
        if &*self.type_name != T::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                topic: self.topic.to_string(),
                expected: T::TYPE_NAME,
                actual: self.type_name.to_string(),
            });
        }
        crate::ros::cdr::decode(&self.data).map_err(|source| BagError::Cdr {
            topic: self.topic.to_string(),
            log_time_ns: self.log_time_ns,
            source,
        })
    }
}

/// The storage format of a bag's files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageId {
    Mcap,
    Sqlite3,
}

impl StorageId {
    /// The name rosbag2 uses in `metadata.yaml` (`storage_identifier`).
    pub fn as_str(self) -> &'static str {
        match self {
            StorageId::Mcap => "mcap",
            StorageId::Sqlite3 => "sqlite3",
        }
    }
}

impl std::fmt::Display for StorageId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::std_msgs::Header;
    use crate::ros::msgs::tf2_msgs::TFMessage;

    fn message(type_name: &str, data: Vec<u8>) -> BagMessage {
        BagMessage {
            topic: "/t".into(),
            type_name: type_name.into(),
            log_time_ns: 7,
            data,
        }
    }

    #[test]
    fn decode_checks_the_type_then_the_bytes() {
        let header = Header {
            frame_id: "base_link".into(),
            ..Default::default()
        };
        let bytes = crate::ros::cdr::encode(&header).unwrap();
        assert_eq!(
            message("std_msgs/msg/Header", bytes.clone())
                .decode::<Header>()
                .unwrap(),
            header
        );
        let err = message("std_msgs/msg/Header", bytes)
            .decode::<TFMessage>()
            .unwrap_err();
        assert!(
            matches!(
                err,
                BagError::TypeMismatch {
                    expected: "tf2_msgs/msg/TFMessage",
                    ..
                }
            ),
            "{err}"
        );
        let err = message("std_msgs/msg/Header", vec![0, 1, 0, 0, 9])
            .decode::<Header>()
            .unwrap_err();
        assert!(matches!(err, BagError::Cdr { log_time_ns: 7, .. }), "{err}");
    }
}
