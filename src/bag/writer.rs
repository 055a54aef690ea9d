//! Writing a rosbag2 directory with one zstd-chunked MCAP file, laid out as `ros2 bag record`
//! writes it (profile `ros2`, `ros2msg` schemas, `cdr` messages, QoS in channel metadata, a
//! version 9 `metadata.yaml`), so `ros2 bag`, Foxglove and rosbags read it.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};

use super::mcap_reader::QOS_METADATA_KEY;
use super::metadata::{BagMetadata, StorageFileContents};
use super::{BagError, StorageId, TopicInfo, MAX_MESSAGE_BYTES};
use crate::ros::msgs::definition::full_definition;
use crate::ros::msgs::RosMessage;

/// The QoS our publishers offer (rclcpp's default: reliable, volatile, keep last 10, no
/// deadline), in rosbag2's version 9 form; `ros2 bag play` republishes with it.
/// The QoS rclcpp publishers offer by default (reliable, volatile, keep last 10), as
/// `ros2 bag record` stores it: `{durability}` and `{depth}` are filled in per topic.
const OFFERED_QOS_TEMPLATE: &str = "\
- history: keep_last
  depth: {depth}
  reliability: reliable
  durability: {durability}
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";

/// The offered QoS of a topic: latched topics (`/tf_static`, maps) are transient local with
/// depth 1, as tf2's static broadcaster and map servers offer them, so a player republishes
/// them to late joiners.
fn offered_qos(latched: bool) -> String {
    let (durability, depth) = if latched {
        ("transient_local", "1")
    } else {
        ("volatile", "10")
    };
    OFFERED_QOS_TEMPLATE
        .replace("{durability}", durability)
        .replace("{depth}", depth)
}

/// The ROS distribution whose bag format and message definitions we follow.
const ROS_DISTRO: &str = "jazzy";

/// A bag being written. Call [`BagWriter::finish`]; dropping an unfinished writer finishes it
/// too, logging any error.
pub struct BagWriter {
    open: Option<OpenBag>,
}

struct OpenBag {
    dir: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    /// Topics in the order first written.
    topics: Vec<WrittenTopic>,
    by_name: HashMap<String, usize>,
    /// Topics to record as latched (transient local) once they are first written.
    latched: HashSet<String>,
    time_range_ns: Option<(i64, i64)>,
}

struct WrittenTopic {
    name: String,
    type_name: String,
    offered_qos: String,
    channel_id: u16,
    count: u64,
}

/// How this crate writes MCAP: the rosbag2 profile, zstd chunks at `level`, compressed on the
/// calling thread (the node has its own work for the other cores).
pub(crate) fn mcap_write_options(level: u32) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!(
            "interaction-transformer/",
            env!("CARGO_PKG_VERSION")
        ))
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(level)
        .compression_threads(0)
}

/// zstd's own default level.
pub(crate) const DEFAULT_ZSTD_LEVEL: u32 = 3;

impl BagWriter {
    /// Creates the bag directory `dir` (which must not exist yet) and its MCAP file
    /// `<dir name>_0.mcap`, with zstd's default compression level (fast, for recording).
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::create_with_zstd_level(dir, DEFAULT_ZSTD_LEVEL)
    }

    /// As [`BagWriter::create`], with chunks compressed at zstd `level` (1–22; 19 makes bags
    /// about 15 % smaller than the default at a tenth of the speed: for bags to ship).
    pub fn create_with_zstd_level(dir: impl AsRef<Path>, level: u32) -> Result<Self, BagError> {
        let dir = dir.as_ref();
        if !(1..=22).contains(&level) {
            return Err(BagError::Unsupported {
                path: dir.to_owned(),
                what: format!("zstd level {level} (1–22)"),
            });
        }
        let name =
            dir.file_name()
                .and_then(|n| n.to_str())
                .ok_or_else(|| BagError::Unsupported {
                    path: dir.to_owned(),
                    what: "a bag path without a UTF-8 directory name".into(),
                })?;
        let file_name = format!("{name}_0.mcap");
        if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|source| BagError::Io {
                path: parent.to_owned(),
                source,
            })?;
        }
        match std::fs::create_dir(dir) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                return Err(BagError::AlreadyExists {
                    path: dir.to_owned(),
                })
            }
            Err(source) => {
                return Err(BagError::Io {
                    path: dir.to_owned(),
                    source,
                })
            }
        }
        let path = dir.join(&file_name);
        let file = File::create_new(&path).map_err(|source| BagError::Io {
            path: path.clone(),
            source,
        })?;
        let mcap = mcap_write_options(level)
            .create(BufWriter::new(file))
            .map_err(|source| BagError::Mcap {
                path,
                offset: 0,
                source,
            })?;
        Ok(Self {
            open: Some(OpenBag {
                dir: dir.to_owned(),
                file_name,
                mcap,
                topics: Vec::new(),
                by_name: HashMap::new(),
                latched: HashSet::new(),
                time_range_ns: None,
            }),
        })
    }

    /// Writes `message` on `topic`, received at `log_time_ns` (nanoseconds since the epoch).
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: i64,
        message: &T,
    ) -> Result<(), BagError> {
        let data = crate::ros::cdr::encode(message).map_err(|source| BagError::Cdr {
            topic: topic.to_owned(),
            log_time_ns,
            source,
        })?;
        self.write_raw(topic, T::TYPE_NAME, log_time_ns, &data)
    }

    /// Creates a bag in `dir`, has `fill` write it and finishes it; when `fill` fails, the
    /// half-written bag is removed, so a failed conversion leaves nothing behind. Returns what
    /// `fill` returned and the finished bag's directory.
    pub fn write_whole<T, E: From<BagError>>(
        dir: &Path,
        fill: impl FnOnce(&mut BagWriter) -> Result<T, E>,
    ) -> Result<(T, PathBuf), E> {
        let mut writer = Self::create(dir)?;
        match fill(&mut writer) {
            Ok(value) => Ok((value, writer.finish()?)),
            Err(e) => {
                drop(writer);
                if let Err(remove) = std::fs::remove_dir_all(dir) {
                    tracing::warn!(bag = %dir.display(), "could not remove partial bag: {remove}");
                }
                Err(e)
            }
        }
    }

    /// Records `topic` as latched (transient local, depth 1), like `/tf_static` and maps, so
    /// that players republish it to late joiners. Call before its first message.
    pub fn set_latched(&mut self, topic: &str) {
        if let Some(open) = self.open.as_mut() {
            open.latched.insert(topic.to_owned());
        }
    }

    /// Writes CDR bytes (with their encapsulation header) of a registered message type.
    pub fn write_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let open = self
            .open
            .as_mut()
            .expect("only finish() takes the bag, and it consumes the writer");
        open.write(topic, type_name, log_time_ns, data)
    }

    /// Completes the MCAP file (summary, footer) and writes `metadata.yaml`; returns the bag
    /// directory.
    pub fn finish(mut self) -> Result<PathBuf, BagError> {
        let open = self.open.take().expect("finish() consumes the writer");
        open.finish()
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if let Some(open) = self.open.take() {
            let dir = open.dir.clone();
            match open.finish() {
                Ok(_) => tracing::debug!(bag = %dir.display(), "finished bag on drop"),
                Err(e) => tracing::error!(bag = %dir.display(), "could not finish bag: {e}"),
            }
        }
    }
}

impl OpenBag {
    fn path(&self) -> PathBuf {
        self.dir.join(&self.file_name)
    }

    fn mcap_error(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.path(),
            offset: 0,
            source,
        }
    }

    fn write(
        &mut self,
        topic: &str,
        type_name: &str,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let log_time = u64::try_from(log_time_ns).map_err(|_| BagError::Unsupported {
            path: self.path(),
            what: format!("a log time before the epoch ({log_time_ns} ns)"),
        })?;
        if data.len() as u64 > MAX_MESSAGE_BYTES {
            return Err(BagError::TooLarge {
                path: self.path(),
                what: "message size in bytes",
                size: data.len() as u64,
                limit: MAX_MESSAGE_BYTES,
            });
        }
        let index = match self.by_name.get(topic) {
            Some(&i) => i,
            None => self.add_topic(topic, type_name)?,
        };
        let written = &mut self.topics[index];
        if written.type_name != type_name {
            return Err(BagError::TopicTypeChanged {
                topic: topic.to_owned(),
                first: written.type_name.clone(),
                now: type_name.to_owned(),
            });
        }
        let header = MessageHeader {
            channel_id: written.channel_id,
            // rosbag2 numbers each topic's messages from 1.
            sequence: (written.count + 1) as u32,
            log_time,
            publish_time: log_time,
        };
        written.count += 1;
        self.mcap
            .write_to_known_channel(&header, data)
            .map_err(|e| self.mcap_error(e))?;
        self.time_range_ns = Some(match self.time_range_ns {
            None => (log_time_ns, log_time_ns),
            Some((start, end)) => (start.min(log_time_ns), end.max(log_time_ns)),
        });
        Ok(())
    }

    fn add_topic(&mut self, topic: &str, type_name: &str) -> Result<usize, BagError> {
        let definition = full_definition(type_name)?;
        let schema_id = self
            .mcap
            .add_schema(type_name, "ros2msg", definition.as_bytes())
            .map_err(|e| self.mcap_error(e))?;
        let offered_qos = offered_qos(self.latched.contains(topic));
        let channel_metadata = BTreeMap::from([(QOS_METADATA_KEY.to_owned(), offered_qos.clone())]);
        let channel_id = self
            .mcap
            .add_channel(schema_id, topic, "cdr", &channel_metadata)
            .map_err(|e| self.mcap_error(e))?;
        self.topics.push(WrittenTopic {
            name: topic.to_owned(),
            type_name: type_name.to_owned(),
            offered_qos,
            channel_id,
            count: 0,
        });
        self.by_name.insert(topic.to_owned(), self.topics.len() - 1);
        Ok(self.topics.len() - 1)
    }

    fn metadata(&self) -> BagMetadata {
        let topics = self
            .topics
            .iter()
            .map(|t| TopicInfo {
                name: t.name.clone(),
                type_name: t.type_name.clone(),
                serialization_format: "cdr".into(),
                offered_qos_profiles: t.offered_qos.clone(),
                message_count: t.count,
            })
            .collect();
        let file = StorageFileContents {
            path: self.file_name.clone(),
            topics,
            time_range_ns: self.time_range_ns,
        };
        BagMetadata::describe(StorageId::Mcap, &[file], Some(ROS_DISTRO.into()))
    }

    fn finish(mut self) -> Result<PathBuf, BagError> {
        let metadata = self.metadata();
        let yaml = metadata.to_yaml();
        // rosbag2 also embeds the metadata, so a lone .mcap file still describes its bag.
        let embedded = Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_owned(), yaml.clone())]),
        };
        self.mcap
            .write_metadata(&embedded)
            .map_err(|e| self.mcap_error(e))?;
        self.mcap.finish().map_err(|e| self.mcap_error(e))?;
        let path = self.path();
        let file = self
            .mcap
            .into_inner()
            .into_inner()
            .map_err(|e| io_error(&path, e.into_error()))?;
        file.sync_all().map_err(|e| io_error(&path, e))?;
        metadata.write_to(&self.dir)?;
        Ok(self.dir)
    }
}

fn io_error(path: &Path, source: std::io::Error) -> BagError {
    BagError::Io {
        path: path.to_owned(),
        source,
    }
}
