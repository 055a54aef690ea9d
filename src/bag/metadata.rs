//! `metadata.yaml`, the index of a rosbag2 directory: which files hold the messages, in which
//! storage format, and what topics and counts they contain. Versions up to 9 (Jazzy) are read;
//! version 9 is written.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Component, Path};

use serde::{Deserialize, Serialize};

use super::{BagError, StorageId, TopicInfo};

/// The newest metadata version we understand (rosbag2 on Jazzy).
pub(crate) const VERSION: u32 = 9;
/// The file name of the metadata inside a bag directory.
pub(crate) const FILE_NAME: &str = "metadata.yaml";
/// Bounds on what a `metadata.yaml` may claim, checked before anything is built from it.
const MAX_METADATA_BYTES: u64 = 16 * 1024 * 1024;
/// MCAP channel ids are 16-bit, so no bag has more topics.
pub(crate) const MAX_TOPICS: usize = 1 << 16;
pub(crate) const MAX_FILES: usize = 100_000;

#[derive(Debug, Serialize, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagMetadata,
}

/// The `rosbag2_bagfile_information` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct BagMetadata {
    pub version: u32,
    pub storage_identifier: String,
    pub duration: Duration,
    pub starting_time: StartingTime,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicWithMessageCount>,
    #[serde(default)]
    pub compression_format: String,
    #[serde(default)]
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    /// Per-file times and counts (version 5 on).
    #[serde(default)]
    pub files: Vec<FileInformation>,
    #[serde(default)]
    pub custom_data: Option<BTreeMap<String, String>>,
    #[serde(default)]
    pub ros_distro: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct Duration {
    pub nanoseconds: i64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct StartingTime {
    pub nanoseconds_since_epoch: i64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TopicWithMessageCount {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TopicMetadata {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub serialization_format: String,
    #[serde(default)]
    pub offered_qos_profiles: OfferedQos,
    #[serde(default)]
    pub type_description_hash: String,
}

/// Version 8 stores the QoS list as one YAML string, version 9 as a YAML sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub(crate) enum OfferedQos {
    Text(String),
    Profiles(Vec<serde_yaml_ng::Value>),
}

impl Default for OfferedQos {
    fn default() -> Self {
        OfferedQos::Text(String::new())
    }
}

impl OfferedQos {
    /// Version 9's sequence from the YAML text (as MCAP channel metadata holds it); text that
    /// is not a YAML list is kept as it is.
    pub fn from_text(text: &str) -> Self {
        if text.trim().is_empty() {
            return OfferedQos::Profiles(Vec::new());
        }
        match serde_yaml_ng::from_str(text) {
            Ok(profiles) => OfferedQos::Profiles(profiles),
            Err(_) => OfferedQos::Text(text.to_owned()),
        }
    }

    /// The profiles as YAML text, the form rosbag2 puts into MCAP channel metadata.
    pub fn to_text(&self) -> String {
        match self {
            OfferedQos::Text(text) => text.clone(),
            OfferedQos::Profiles(profiles) if profiles.is_empty() => String::new(),
            OfferedQos::Profiles(profiles) => serde_yaml_ng::to_string(profiles)
                .map(|text| text.trim_end().to_owned())
                .unwrap_or_default(),
        }
    }
}

/// What one storage file of a bag holds, for [`BagMetadata::describe`].
pub(crate) struct StorageFileContents {
    /// Relative to the bag directory.
    pub path: String,
    pub topics: Vec<TopicInfo>,
    pub time_range_ns: Option<(i64, i64)>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct FileInformation {
    pub path: String,
    pub starting_time: StartingTime,
    pub duration: Duration,
    pub message_count: u64,
}

impl BagMetadata {
    /// Reads and validates `path` (a `metadata.yaml`).
    pub fn read(path: &Path) -> Result<Self, BagError> {
        let io = |source| BagError::Io {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        if size > MAX_METADATA_BYTES {
            return Err(BagError::TooLarge {
                path: path.to_owned(),
                what: "metadata size in bytes",
                size,
                limit: MAX_METADATA_BYTES,
            });
        }
        let mut text = String::with_capacity(size as usize);
        file.take(MAX_METADATA_BYTES)
            .read_to_string(&mut text)
            .map_err(io)?;
        Self::parse(&text).map_err(|reason| BagError::Metadata {
            path: path.to_owned(),
            reason,
        })
    }

    /// Parses the text of a `metadata.yaml` and checks what the reader relies on.
    fn parse(text: &str) -> Result<Self, String> {
        let file: MetadataFile = serde_yaml_ng::from_str(text).map_err(|e| e.to_string())?;
        let metadata = file.rosbag2_bagfile_information;
        if metadata.version == 0 || metadata.version > VERSION {
            return Err(format!(
                "version {} (this reader knows 1 to {VERSION})",
                metadata.version
            ));
        }
        metadata.storage_id()?;
        if !matches!(
            metadata.compression_mode.to_ascii_lowercase().as_str(),
            "" | "none"
        ) {
            return Err(format!(
                "compression mode `{}` ({}): decompress the bag first (`ros2 bag convert`)",
                metadata.compression_mode, metadata.compression_format
            ));
        }
        if metadata.topics_with_message_count.len() > MAX_TOPICS {
            return Err(format!(
                "{} topics (at most {MAX_TOPICS})",
                metadata.topics_with_message_count.len()
            ));
        }
        if metadata.relative_file_paths.is_empty() || metadata.relative_file_paths.len() > MAX_FILES
        {
            return Err(format!(
                "{} relative_file_paths (1 to {MAX_FILES})",
                metadata.relative_file_paths.len()
            ));
        }
        for file in &metadata.relative_file_paths {
            let inside = Path::new(file)
                .components()
                .all(|c| matches!(c, Component::Normal(_)));
            if file.is_empty() || !inside {
                return Err(format!(
                    "file path `{file}` does not stay inside the bag directory"
                ));
            }
        }
        if metadata.duration.nanoseconds < 0 {
            return Err(format!(
                "negative duration {} ns",
                metadata.duration.nanoseconds
            ));
        }
        Ok(metadata)
    }

    /// The storage format named by `storage_identifier`.
    pub fn storage_id(&self) -> Result<StorageId, String> {
        match self.storage_identifier.as_str() {
            "mcap" => Ok(StorageId::Mcap),
            "sqlite3" => Ok(StorageId::Sqlite3),
            other => Err(format!("storage `{other}` (expected mcap or sqlite3)")),
        }
    }

    /// The topics with their counts, in the order the metadata lists them.
    pub fn topics(&self) -> Vec<TopicInfo> {
        self.topics_with_message_count
            .iter()
            .map(|t| TopicInfo {
                name: t.topic_metadata.name.clone(),
                type_name: t.topic_metadata.type_name.clone(),
                serialization_format: t.topic_metadata.serialization_format.clone(),
                offered_qos_profiles: t.topic_metadata.offered_qos_profiles.to_text(),
                message_count: t.message_count,
            })
            .collect()
    }

    /// The metadata of a bag whose messages are in `files` (in order, names relative to the bag
    /// directory), all of one storage format. Topics are listed in the order first seen.
    pub fn describe(
        storage: StorageId,
        files: &[StorageFileContents],
        ros_distro: Option<String>,
    ) -> Self {
        let mut topics: Vec<TopicInfo> = Vec::new();
        for topic in files.iter().flat_map(|f| &f.topics) {
            match topics.iter_mut().find(|t| t.name == topic.name) {
                Some(known) => known.message_count += topic.message_count,
                None => topics.push(topic.clone()),
            }
        }
        let span = |range: Option<(i64, i64)>| {
            let (start_ns, end_ns) = range.unwrap_or((0, 0));
            let starting_time = StartingTime {
                nanoseconds_since_epoch: start_ns,
            };
            let duration = Duration {
                nanoseconds: end_ns - start_ns,
            };
            (starting_time, duration)
        };
        let whole_range = files
            .iter()
            .filter_map(|f| f.time_range_ns)
            .reduce(|(s0, e0), (s1, e1)| (s0.min(s1), e0.max(e1)));
        let (starting_time, duration) = span(whole_range);
        BagMetadata {
            version: VERSION,
            storage_identifier: storage.as_str().to_owned(),
            duration,
            starting_time,
            message_count: topics.iter().map(|t| t.message_count).sum(),
            topics_with_message_count: topics
                .iter()
                .map(|t| TopicWithMessageCount {
                    topic_metadata: TopicMetadata {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: t.serialization_format.clone(),
                        offered_qos_profiles: OfferedQos::from_text(&t.offered_qos_profiles),
                        type_description_hash: String::new(),
                    },
                    message_count: t.message_count,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files: files
                .iter()
                .map(|f| {
                    let (starting_time, duration) = span(f.time_range_ns);
                    FileInformation {
                        path: f.path.clone(),
                        starting_time,
                        duration,
                        message_count: f.topics.iter().map(|t| t.message_count).sum(),
                    }
                })
                .collect(),
            custom_data: None,
            ros_distro,
        }
    }

    /// Writes `metadata.yaml` into the bag directory `dir`: written whole, then renamed, so a
    /// reader never sees half of one.
    pub fn write_to(&self, dir: &Path) -> Result<(), BagError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| BagError::Io { path, source }
        };
        let staging = dir.join(format!("{FILE_NAME}.partial"));
        std::fs::write(&staging, self.to_yaml()).map_err(io(&staging))?;
        let final_path = dir.join(FILE_NAME);
        std::fs::rename(&staging, &final_path).map_err(io(&final_path))
    }

    /// The YAML text of the whole `metadata.yaml`.
    pub fn to_yaml(&self) -> String {
        let file = MetadataFile {
            rosbag2_bagfile_information: self.clone(),
        };
        serde_yaml_ng::to_string(&file).expect("metadata has only string keys and plain values")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// As `ros2 bag record` on Humble writes it (version 5 layout fields plus v8 QoS string).
    const V8: &str = r#"
rosbag2_bagfile_information:
  version: 8
  storage_identifier: sqlite3
  duration:
    nanoseconds: 2000
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 3
  topics_with_message_count:
    - topic_metadata:
        name: /chatter
        type: std_msgs/msg/String
        serialization_format: cdr
        offered_qos_profiles: "- history: 3\n  depth: 0\n  reliability: 1"
        type_description_hash: RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
      message_count: 3
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - bag_0.db3
  files:
    - path: bag_0.db3
      starting_time:
        nanoseconds_since_epoch: 1700000000000000000
      duration:
        nanoseconds: 2000
      message_count: 3
  custom_data: ~
  ros_distro: humble
"#;

    #[test]
    fn parses_version_8_with_qos_as_text() {
        let m = BagMetadata::parse(V8).unwrap();
        assert_eq!(m.storage_id(), Ok(StorageId::Sqlite3));
        let topics = m.topics();
        assert_eq!(topics.len(), 1);
        assert_eq!(topics[0].type_name, "std_msgs/msg/String");
        assert_eq!(topics[0].message_count, 3);
        assert_eq!(
            topics[0].offered_qos_profiles,
            "- history: 3\n  depth: 0\n  reliability: 1"
        );
        assert_eq!(m.files[0].path, "bag_0.db3");
    }

    #[test]
    fn parses_version_9_with_qos_as_a_list_and_round_trips() {
        let v9 = V8
            .replace("version: 8", "version: 9")
            .replace("storage_identifier: sqlite3", "storage_identifier: mcap")
            .replace(
                "offered_qos_profiles: \"- history: 3\\n  depth: 0\\n  reliability: 1\"",
                "offered_qos_profiles:\n          - history: keep_last\n            depth: 10",
            );
        let m = BagMetadata::parse(&v9).unwrap();
        assert_eq!(m.storage_id(), Ok(StorageId::Mcap));
        assert_eq!(
            m.topics()[0].offered_qos_profiles,
            "- history: keep_last\n  depth: 10"
        );
        assert_eq!(BagMetadata::parse(&m.to_yaml()).unwrap(), m);
    }

    #[test]
    fn rejects_what_the_reader_cannot_honour() {
        let cases = [
            ("version: 8", "version: 10", "version 10"),
            (
                "storage_identifier: sqlite3",
                "storage_identifier: rosbag_v2",
                "storage `rosbag_v2`",
            ),
            (
                "compression_mode: \"\"",
                "compression_mode: FILE",
                "compression mode `FILE`",
            ),
            (
                "- bag_0.db3\n  files",
                "- ../../secret.db3\n  files",
                "does not stay inside",
            ),
            (
                "- bag_0.db3\n  files",
                "- /abs/bag_0.db3\n  files",
                "does not stay inside",
            ),
            (
                "message_count: 3\n  topics",
                "message_count: -3\n  topics",
                "invalid type",
            ),
            (
                "  relative_file_paths:\n    - bag_0.db3\n",
                "",
                "missing field `relative_file_paths`",
            ),
        ];
        for (from, to, expected) in cases {
            let text = V8.replacen(from, to, 1);
            assert_ne!(text, V8, "case {to} did not apply");
            let err = BagMetadata::parse(&text).unwrap_err();
            assert!(err.contains(expected), "{to}: {err}");
        }
    }

    #[test]
    fn an_oversized_file_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(FILE_NAME);
        let file = std::fs::File::create(&path).unwrap();
        file.set_len(MAX_METADATA_BYTES + 1).unwrap();
        let err = BagMetadata::read(&path).unwrap_err();
        assert!(
            matches!(err, BagError::TooLarge { size, .. } if size == MAX_METADATA_BYTES + 1),
            "{err}"
        );
    }
}
