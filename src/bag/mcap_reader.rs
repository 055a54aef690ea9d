//! One MCAP file of a bag, memory-mapped and walked record by record, so that every error can
//! name its byte offset and every message before the damage is still delivered.
//!
//! Chunks are decompressed one at a time (their CRC checked before any message is taken) and
//! their messages yielded in log-time order; when the summary's chunk index is intact, chunks
//! whose time ranges overlap are merged too, otherwise chunks follow file order.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use memmap2::Mmap;

use super::mcap_lengths::{check_field_lengths, check_summary};
use super::{BagError, BagMessage, TopicInfo, MAX_MESSAGE_BYTES};

/// Opcode (1 byte) and length (8 bytes) before every record body.
const RECORD_PREFIX_LEN: usize = 9;
/// Message bytes held back at most to put overlapping chunks in log-time order. Past it the
/// earliest buffered message is yielded anyway: a damaged or hostile chunk index (one claiming
/// that a chunk at the end of the file starts at time 0) would otherwise hold the whole bag in
/// memory. Ordinary bags hold back a chunk or two (a few MiB).
const MAX_REORDER_BYTES: usize = 256 << 20;
/// What one buffered message costs beyond its data [bytes], roughly.
const PENDING_OVERHEAD_BYTES: usize = 96;
/// The channel metadata key under which rosbag2 stores the offered QoS profiles.
pub(crate) const QOS_METADATA_KEY: &str = "offered_qos_profiles";

/// A memory-mapped MCAP file.
pub(crate) struct McapFile {
    path: PathBuf,
    map: Arc<Mmap>,
}

/// What an MCAP file holds, from its summary or, when that is damaged, from a full scan.
pub(crate) struct McapContents {
    pub topics: Vec<TopicInfo>,
    pub time_range_ns: Option<(i64, i64)>,
}

impl McapFile {
    /// Maps `path` and checks its leading magic.
    pub fn open(path: &Path) -> Result<Self, BagError> {
        let io = |source| BagError::Io {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        // SAFETY: the map is only read. A bag must not be modified while it is read; if it is
        // truncated underneath us, reads fault (SIGBUS) rather than return stale data.
        let map = unsafe { Mmap::map(&file) }.map_err(io)?;
        if !map.starts_with(mcap::MAGIC) {
            return Err(BagError::Corrupt {
                path: path.to_owned(),
                offset: 0,
                reason: "missing MCAP magic: not an MCAP file".into(),
            });
        }
        Ok(Self {
            path: path.to_owned(),
            map: Arc::new(map),
        })
    }

    /// The summary section, its records' field lengths checked before it is parsed.
    pub fn summary(&self) -> Result<Option<mcap::Summary>, String> {
        check_summary(&self.map)?;
        mcap::Summary::read(&self.map).map_err(|e| e.to_string())
    }

    /// The whole file.
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }

    /// Topics, counts and time range: from the summary, or by reading the whole file when the
    /// summary is missing or damaged (a file cut short by a crash).
    pub fn contents(&self) -> McapContents {
        match self.summary() {
            Ok(Some(summary)) if summary.stats.is_some() => contents_of_summary(&summary),
            Ok(_) => self.scan(),
            Err(e) => {
                tracing::warn!(path = %self.path.display(), "MCAP summary unreadable ({e}); scanning the file");
                self.scan()
            }
        }
    }

    fn scan(&self) -> McapContents {
        let mut walk = self.messages(Some(Arc::new(HashSet::new())));
        if let Some(Err(e)) = walk.next() {
            tracing::warn!(
                "{e}; the topics of {} are those before the damage",
                self.path.display()
            );
        }
        let mut ids: Vec<_> = walk.channels.keys().copied().collect();
        ids.sort_unstable();
        let topics = ids
            .iter()
            .map(|id| {
                let channel = &walk.channels[id];
                TopicInfo {
                    message_count: walk.counts.get(id).copied().unwrap_or(0),
                    ..channel.info.clone()
                }
            })
            .collect();
        McapContents {
            topics,
            time_range_ns: walk.time_range_ns,
        }
    }

    /// Messages of the topics in `filter` (all when `None`), in log-time order.
    pub fn messages(&self, filter: Option<Arc<HashSet<String>>>) -> McapMessages {
        let horizon = match self.summary() {
            Ok(Some(summary)) => ChunkHorizon::from_summary(&summary),
            _ => ChunkHorizon::default(),
        };
        McapMessages {
            path: self.path.clone(),
            map: Arc::clone(&self.map),
            offset: mcap::MAGIC.len(),
            filter,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            counts: HashMap::new(),
            time_range_ns: None,
            horizon,
            ready: BinaryHeap::new(),
            ready_bytes: 0,
            max_ready_bytes: MAX_REORDER_BYTES,
            order_given_up: false,
            loaded: 0,
            reading: true,
            error: None,
        }
    }
}

fn contents_of_summary(summary: &mcap::Summary) -> McapContents {
    let stats = summary.stats.as_ref().expect("checked by the caller");
    let mut ids: Vec<_> = summary.channels.keys().copied().collect();
    ids.sort_unstable();
    let topics = ids
        .iter()
        .map(|id| {
            let channel = &summary.channels[id];
            TopicInfo {
                name: channel.topic.clone(),
                type_name: channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                serialization_format: channel.message_encoding.clone(),
                offered_qos_profiles: channel
                    .metadata
                    .get(QOS_METADATA_KEY)
                    .cloned()
                    .unwrap_or_default(),
                message_count: stats.channel_message_counts.get(id).copied().unwrap_or(0),
            }
        })
        .collect();
    let time_range_ns = match (
        i64::try_from(stats.message_start_time),
        i64::try_from(stats.message_end_time),
    ) {
        (Ok(start), Ok(end)) if stats.message_count > 0 => Some((start, end)),
        _ => None,
    };
    McapContents {
        topics,
        time_range_ns,
    }
}

/// When it is safe to yield a buffered message: no chunk not yet read starts earlier.
#[derive(Default)]
struct ChunkHorizon {
    /// (chunk offset, earliest start time of this and every later chunk), by offset.
    chunks: Vec<(u64, u64)>,
}

impl ChunkHorizon {
    fn from_summary(summary: &mcap::Summary) -> Self {
        let mut chunks: Vec<_> = summary
            .chunk_indexes
            .iter()
            .map(|c| (c.chunk_start_offset, c.message_start_time))
            .collect();
        chunks.sort_unstable();
        let mut earliest = u64::MAX;
        for chunk in chunks.iter_mut().rev() {
            earliest = earliest.min(chunk.1);
            chunk.1 = earliest;
        }
        Self { chunks }
    }

    /// The earliest log time still to come from chunks after byte `offset`; without an index,
    /// nothing is known to come, so everything read so far may be yielded.
    fn after(&self, offset: u64) -> u64 {
        let i = self.chunks.partition_point(|&(chunk, _)| chunk < offset);
        self.chunks
            .get(i)
            .map_or(u64::MAX, |&(_, earliest)| earliest)
    }
}

#[derive(Clone)]
struct ChannelEntry {
    info: TopicInfo,
    topic: Arc<str>,
    type_name: Arc<str>,
    selected: bool,
}

/// A message waiting in the reorder buffer, ordered by (log time, position in the file).
struct Pending {
    log_time: u64,
    position: u64,
    message: BagMessage,
}

impl Pending {
    fn cost_bytes(&self) -> usize {
        PENDING_OVERHEAD_BYTES + self.message.data.len()
    }
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        (self.log_time, self.position) == (other.log_time, other.position)
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.log_time, self.position).cmp(&(other.log_time, other.position))
    }
}

/// The messages of one MCAP file, in log-time order; see the module doc.
pub(crate) struct McapMessages {
    path: PathBuf,
    map: Arc<Mmap>,
    /// Byte offset of the next top-level record.
    offset: usize,
    filter: Option<Arc<HashSet<String>>>,
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, ChannelEntry>,
    /// Messages seen per channel, selected or not.
    counts: HashMap<u16, u64>,
    time_range_ns: Option<(i64, i64)>,
    horizon: ChunkHorizon,
    ready: BinaryHeap<Reverse<Pending>>,
    /// Bytes held in `ready`, and the most it may hold before order gives way.
    ready_bytes: usize,
    max_ready_bytes: usize,
    order_given_up: bool,
    /// Messages buffered so far, for their file-order tie-break.
    loaded: u64,
    /// False once the footer or the damage has been reached.
    reading: bool,
    /// The damage, reported after the messages buffered before it.
    error: Option<BagError>,
}

impl Iterator for McapMessages {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let horizon = if self.reading {
                self.horizon.after(self.offset as u64)
            } else {
                u64::MAX
            };
            let (due, out_of_order) = match self.ready.peek() {
                Some(Reverse(first)) => {
                    let over_budget = self.ready_bytes > self.max_ready_bytes;
                    let in_order = first.log_time <= horizon;
                    (in_order || over_budget, !in_order && over_budget)
                }
                None => (false, false),
            };
            if out_of_order {
                self.warn_order_given_up();
            }
            if due {
                return self.ready.pop().map(|Reverse(p)| {
                    self.ready_bytes -= p.cost_bytes();
                    Ok(p.message)
                });
            }
            if !self.reading {
                return self.error.take().map(Err);
            }
            if let Err(e) = self.read_record() {
                self.reading = false;
                self.error = Some(e);
            }
        }
    }
}

impl McapMessages {
    /// Reads the top-level record at `self.offset` and moves past it.
    fn read_record(&mut self) -> Result<(), BagError> {
        let map = Arc::clone(&self.map);
        let offset = self.offset;
        let rest = &map[offset..];
        if rest.len() < RECORD_PREFIX_LEN {
            return Err(self.corrupt(
                offset,
                format!(
                    "file ends {} bytes into a record header (no footer)",
                    rest.len()
                ),
            ));
        }
        let opcode = rest[0];
        let claimed = u64::from_le_bytes(rest[1..RECORD_PREFIX_LEN].try_into().expect("8 bytes"));
        let available = (rest.len() - RECORD_PREFIX_LEN) as u64;
        if claimed > available {
            return Err(self.corrupt(
                offset,
                format!("record (opcode {opcode:#04x}) claims {claimed} bytes, the file has {available} left"),
            ));
        }
        let end = RECORD_PREFIX_LEN + claimed as usize;
        let body = &rest[RECORD_PREFIX_LEN..end];
        self.offset += end;
        match opcode {
            op::CHUNK => {
                check_field_lengths(opcode, body).map_err(|reason| self.corrupt(offset, reason))?;
                self.read_chunk(offset, &rest[..end])
            }
            op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                if claimed > MAX_MESSAGE_BYTES {
                    return Err(self.too_large(claimed));
                }
                check_field_lengths(opcode, body).map_err(|reason| self.corrupt(offset, reason))?;
                let record = mcap::parse_record(opcode, body).map_err(|e| self.mcap(offset, e))?;
                self.take(record)
                    .map_err(|reason| self.corrupt(offset, reason))
            }
            op::FOOTER => {
                self.reading = false;
                if !map[self.offset..].starts_with(mcap::MAGIC) {
                    return Err(self.corrupt(
                        self.offset,
                        "file ends without the closing MCAP magic".into(),
                    ));
                }
                Ok(())
            }
            // Indexes, statistics, metadata and attachments: not needed to stream messages.
            _ => Ok(()),
        }
    }

    /// Decompresses the chunk record `bytes` (at `offset`) and takes the records inside.
    fn read_chunk(&mut self, offset: usize, bytes: &[u8]) -> Result<(), BagError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(MAX_MESSAGE_BYTES as usize),
        );
        let mut unread = bytes;
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| self.mcap(offset, e))? {
                LinearReadEvent::ReadRequest(n) => {
                    let n = n.min(unread.len());
                    reader.insert(n).copy_from_slice(&unread[..n]);
                    reader.notify_read(n);
                    unread = &unread[n..];
                }
                // A chunk holds schemas, channels and messages (MCAP specification); anything
                // else in one is skipped unparsed, as at the top level.
                LinearReadEvent::Record { opcode, .. }
                    if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) => {}
                LinearReadEvent::Record { data, opcode } => {
                    check_field_lengths(opcode, data)
                        .map_err(|reason| self.corrupt(offset, format!("in chunk: {reason}")))?;
                    let record =
                        mcap::parse_record(opcode, data).map_err(|e| self.mcap(offset, e))?;
                    self.take(record)
                        .map_err(|reason| self.corrupt(offset, format!("in chunk: {reason}")))?;
                }
            }
        }
        Ok(())
    }

    /// Registers a schema or channel, or buffers a message of a selected channel.
    fn take(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(channel) => {
                let type_name = match channel.schema_id {
                    0 => String::new(),
                    id => self.schemas.get(&id).cloned().ok_or_else(|| {
                        format!("channel `{}` names unknown schema {id}", channel.topic)
                    })?,
                };
                let selected = self
                    .filter
                    .as_ref()
                    .is_none_or(|f| f.contains(&channel.topic));
                let entry = ChannelEntry {
                    topic: channel.topic.as_str().into(),
                    type_name: type_name.as_str().into(),
                    info: TopicInfo {
                        name: channel.topic,
                        type_name,
                        serialization_format: channel.message_encoding,
                        offered_qos_profiles: channel
                            .metadata
                            .get(QOS_METADATA_KEY)
                            .cloned()
                            .unwrap_or_default(),
                        message_count: 0,
                    },
                    selected,
                };
                self.channels.insert(channel.id, entry);
            }
            Record::Message { header, data } => {
                let channel = self
                    .channels
                    .get(&header.channel_id)
                    .ok_or_else(|| format!("message on unknown channel {}", header.channel_id))?;
                let log_time_ns = i64::try_from(header.log_time)
                    .map_err(|_| format!("log time {} ns is out of range", header.log_time))?;
                *self.counts.entry(header.channel_id).or_insert(0) += 1;
                self.time_range_ns = Some(match self.time_range_ns {
                    None => (log_time_ns, log_time_ns),
                    Some((start, end)) => (start.min(log_time_ns), end.max(log_time_ns)),
                });
                if channel.selected {
                    let message = BagMessage {
                        topic: Arc::clone(&channel.topic),
                        type_name: Arc::clone(&channel.type_name),
                        log_time_ns,
                        data: data.into_owned(),
                    };
                    self.loaded += 1;
                    let pending = Pending {
                        log_time: header.log_time,
                        position: self.loaded,
                        message,
                    };
                    self.ready_bytes += pending.cost_bytes();
                    self.ready.push(Reverse(pending));
                }
            }
            // Chunk-local indexes and the like carry nothing the stream needs.
            _ => {}
        }
        Ok(())
    }

    /// Logged once per file: messages may now come out of log-time order.
    fn warn_order_given_up(&mut self) {
        if !self.order_given_up {
            self.order_given_up = true;
            tracing::warn!(
                path = %self.path.display(),
                "more than {} MiB held back for log-time order (the chunk index claims an \
                 earlier chunk still to come); yielding messages in file order from here",
                self.max_ready_bytes >> 20
            );
        }
    }

    fn corrupt(&self, offset: usize, reason: String) -> BagError {
        BagError::Corrupt {
            path: self.path.clone(),
            offset: offset as u64,
            reason,
        }
    }

    fn mcap(&self, offset: usize, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.path.clone(),
            offset: offset as u64,
            source,
        }
    }

    fn too_large(&self, size: u64) -> BagError {
        BagError::TooLarge {
            path: self.path.clone(),
            what: "MCAP record size in bytes",
            size,
            limit: MAX_MESSAGE_BYTES,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::BagWriter;
    use crate::ros::msgs::builtin_interfaces::Time;
    use crate::ros::msgs::std_msgs::Header;

    /// An index claiming that a chunk still to come starts at time 0 holds every message back
    /// until the end of the file, unless the reorder budget lets them go.
    #[test]
    fn the_reorder_buffer_gives_way_past_its_budget() {
        let dir = tempfile::tempdir().unwrap();
        let bag = dir.path().join("ordered");
        let mut writer = BagWriter::create(&bag).unwrap();
        for i in 0..100i64 {
            let header = Header {
                stamp: Time::from_nanos(i),
                frame_id: "f".into(),
            };
            writer.write("/header", 1_000 + i, &header).unwrap();
        }
        writer.finish().unwrap();
        let file = McapFile::open(&bag.join("ordered_0.mcap")).unwrap();
        let first_while_reading = |max_ready_bytes: usize| {
            let mut walk = file.messages(None);
            walk.horizon = ChunkHorizon {
                chunks: vec![(u64::MAX, 0)],
            };
            walk.max_ready_bytes = max_ready_bytes;
            let first = walk.next().unwrap().unwrap();
            let still_reading = walk.reading;
            let times: Vec<i64> = std::iter::once(first)
                .chain(walk.map(|m| m.unwrap()))
                .map(|m| m.log_time_ns)
                .collect();
            assert_eq!(times, (1_000..1_100).collect::<Vec<_>>());
            still_reading
        };
        assert!(
            !first_while_reading(MAX_REORDER_BYTES),
            "held back to the end"
        );
        assert!(first_while_reading(1_000), "let go past 1000 bytes");
    }
}
