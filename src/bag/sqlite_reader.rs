//! One sqlite3 (`.db3`) file of a bag. Messages are fetched in batches by keyset pagination on
//! `(timestamp, id)`, so memory stays bounded and the order is rosbag2's; a damaged database
//! ends the stream with an error naming the last message id delivered.

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rusqlite::{Connection, OpenFlags, OptionalExtension};

use super::metadata::MAX_TOPICS;
use super::{BagError, BagMessage, TopicInfo, MAX_MESSAGE_BYTES};

/// Rows fetched per query, and the bytes of message data at which a batch stops early.
const BATCH_ROWS: i64 = 1024;
const BATCH_BYTES: usize = 64 * 1024 * 1024;

/// An open `.db3` with its topics table.
pub(crate) struct SqliteFile {
    path: PathBuf,
    conn: Connection,
    /// Topic id → (name, type name), for labelling messages.
    names: HashMap<i64, (Arc<str>, Arc<str>)>,
    /// Topics in id order, message counts not yet filled in.
    topics: Vec<(i64, TopicInfo)>,
}

/// What a `.db3` holds, counted from its tables.
pub(crate) struct SqliteContents {
    pub topics: Vec<TopicInfo>,
    pub time_range_ns: Option<(i64, i64)>,
}

impl SqliteFile {
    /// Opens `path` read-only and loads its topics table (with or without the
    /// `offered_qos_profiles` and `type_description_hash` columns of later rosbag2 schemas).
    pub fn open(path: &Path) -> Result<Self, BagError> {
        let sqlite = |source| BagError::Sqlite {
            path: path.to_owned(),
            after_message_id: None,
            source,
        };
        // `immutable`: a finished bag needs no locks, and its directory may be read-only.
        let uri = format!("file:{}?immutable=1", uri_path(path));
        let conn = Connection::open_with_flags(
            uri,
            OpenFlags::SQLITE_OPEN_READ_ONLY
                | OpenFlags::SQLITE_OPEN_URI
                | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sqlite)?;
        // A bag cut short (a crash while recording) is shorter than its header says, which
        // SQLite rejects outright unless this is on; with it, every intact row stays readable
        // and the damage is reported when a query reaches it. The connection is read-only.
        conn.pragma_update(None, "writable_schema", true)
            .map_err(sqlite)?;
        // SQLite's defensive mode would undo the above; short of it, a hostile file's schema
        // (views, triggers, defaults) may not call functions with side effects.
        conn.pragma_update(None, "trusted_schema", false)
            .map_err(sqlite)?;
        let tables: i64 = conn
            .query_row(
                "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN ('messages', 'topics')",
                [],
                |row| row.get(0),
            )
            .map_err(sqlite)?;
        if tables != 2 {
            return Err(BagError::Metadata {
                path: path.to_owned(),
                reason: "not a rosbag2 database: tables `messages` and `topics` missing".into(),
            });
        }
        let count: i64 = conn
            .query_row("SELECT count(*) FROM topics", [], |row| row.get(0))
            .map_err(sqlite)?;
        if count as u64 > MAX_TOPICS as u64 {
            return Err(BagError::TooLarge {
                path: path.to_owned(),
                what: "topic count",
                size: count as u64,
                limit: MAX_TOPICS as u64,
            });
        }
        let has_qos = conn
            .prepare(
                "SELECT 1 FROM pragma_table_info('topics') WHERE name = 'offered_qos_profiles'",
            )
            .and_then(|mut s| s.query_row([], |_| Ok(())).optional())
            .map_err(sqlite)?
            .is_some();
        let qos = if has_qos {
            "offered_qos_profiles"
        } else {
            "''"
        };
        let mut statement = conn
            .prepare(&format!(
                "SELECT id, name, type, serialization_format, {qos} FROM topics ORDER BY id"
            ))
            .map_err(sqlite)?;
        let topics = statement
            .query_map([], |row| {
                Ok((
                    row.get::<_, i64>(0)?,
                    TopicInfo {
                        name: row.get(1)?,
                        type_name: row.get(2)?,
                        serialization_format: row.get(3)?,
                        offered_qos_profiles: row.get(4)?,
                        message_count: 0,
                    },
                ))
            })
            .and_then(|rows| rows.collect::<Result<Vec<_>, _>>())
            .map_err(sqlite)?;
        drop(statement);
        let names = topics
            .iter()
            .map(|(id, t)| {
                (
                    *id,
                    (Arc::from(t.name.as_str()), Arc::from(t.type_name.as_str())),
                )
            })
            .collect();
        Ok(Self {
            path: path.to_owned(),
            conn,
            names,
            topics,
        })
    }

    /// Topics with their message counts, and the time range, counted in one pass over the
    /// rows (their small leading columns only). In a damaged file the count stops at the
    /// damage, with a warning: the stream will report it.
    pub fn contents(&self) -> Result<SqliteContents, BagError> {
        let sqlite = |source| BagError::Sqlite {
            path: self.path.clone(),
            after_message_id: None,
            source,
        };
        let mut counts: HashMap<i64, u64> = HashMap::new();
        let mut time_range_ns: Option<(i64, i64)> = None;
        let mut statement = self
            .conn
            .prepare("SELECT topic_id, timestamp FROM messages")
            .map_err(sqlite)?;
        let mut rows = statement.query([]).map_err(sqlite)?;
        loop {
            let row = match rows.next() {
                Ok(Some(row)) => row,
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(path = %self.path.display(), "counting stopped at damage: {e}");
                    break;
                }
            };
            let (topic_id, timestamp): (i64, i64) =
                (row.get(0).map_err(sqlite)?, row.get(1).map_err(sqlite)?);
            *counts.entry(topic_id).or_insert(0) += 1;
            time_range_ns = Some(match time_range_ns {
                None => (timestamp, timestamp),
                Some((start, end)) => (start.min(timestamp), end.max(timestamp)),
            });
        }
        let topics = self
            .topics
            .iter()
            .map(|(id, t)| TopicInfo {
                message_count: counts.get(id).copied().unwrap_or(0),
                ..t.clone()
            })
            .collect();
        Ok(SqliteContents {
            topics,
            time_range_ns,
        })
    }

    /// Messages of the topics in `filter` (all when `None`), by (timestamp, id).
    pub fn messages(self, filter: Option<&HashSet<String>>) -> SqliteMessages {
        let topic_clause = filter.map(|names| {
            let ids: Vec<String> = self
                .topics
                .iter()
                .filter(|(_, t)| names.contains(&t.name))
                .map(|(id, _)| id.to_string())
                .collect();
            format!("AND topic_id IN ({})", ids.join(", "))
        });
        let topic_clause = topic_clause.unwrap_or_default();
        let select = "SELECT id, topic_id, timestamp, length(data), \
                      CASE WHEN length(data) <= ?1 THEN data END FROM messages";
        SqliteMessages {
            first_query: format!(
                "{select} WHERE 1 {topic_clause} ORDER BY timestamp, id LIMIT ?2"
            ),
            next_query: format!(
                "{select} WHERE (timestamp, id) > (?3, ?4) {topic_clause} ORDER BY timestamp, id LIMIT ?2"
            ),
            file: self,
            last: None,
            batch: VecDeque::new(),
            exhausted: false,
            error: None,
        }
    }
}

/// `path` escaped for an SQLite `file:` URI.
fn uri_path(path: &Path) -> String {
    let mut out = String::new();
    for c in path.to_string_lossy().chars() {
        match c {
            '%' | '?' | '#' => out.push_str(&format!("%{:02X}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// The messages of one `.db3`; see the module doc.
pub(crate) struct SqliteMessages {
    file: SqliteFile,
    first_query: String,
    next_query: String,
    /// (timestamp, id) of the last message taken.
    last: Option<(i64, i64)>,
    batch: VecDeque<BagMessage>,
    exhausted: bool,
    error: Option<BagError>,
}

impl Iterator for SqliteMessages {
    type Item = Result<BagMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.batch.is_empty() && !self.exhausted {
            if let Err(e) = self.fetch() {
                self.exhausted = true;
                self.error = Some(e);
            }
        }
        match self.batch.pop_front() {
            Some(message) => Some(Ok(message)),
            None => self.error.take().map(Err),
        }
    }
}

impl SqliteMessages {
    /// Fetches the next batch after `self.last`; rows taken before an error stay in the batch.
    fn fetch(&mut self) -> Result<(), BagError> {
        let path = &self.file.path;
        let after = self.last.map(|(_, id)| id);
        let sqlite = |source| BagError::Sqlite {
            path: path.clone(),
            after_message_id: after,
            source,
        };
        let (sql, params) = match self.last {
            None => (
                &self.first_query,
                vec![MAX_MESSAGE_BYTES as i64, BATCH_ROWS],
            ),
            Some((timestamp, id)) => (
                &self.next_query,
                vec![MAX_MESSAGE_BYTES as i64, BATCH_ROWS, timestamp, id],
            ),
        };
        let mut statement = self.file.conn.prepare_cached(sql).map_err(sqlite)?;
        let mut rows = statement
            .query(rusqlite::params_from_iter(params))
            .map_err(sqlite)?;
        let (mut taken, mut bytes) = (0, 0);
        loop {
            let after = self.last.map(|(_, id)| id);
            let sqlite = |source| BagError::Sqlite {
                path: path.clone(),
                after_message_id: after,
                source,
            };
            let Some(row) = rows.next().map_err(sqlite)? else {
                break;
            };
            let (id, topic_id, timestamp): (i64, i64, i64) = (
                row.get(0).map_err(sqlite)?,
                row.get(1).map_err(sqlite)?,
                row.get(2).map_err(sqlite)?,
            );
            let length: u64 = row.get(3).map_err(sqlite)?;
            let corrupt = |reason: String| BagError::CorruptRow {
                path: path.clone(),
                message_id: id,
                reason,
            };
            if length > MAX_MESSAGE_BYTES {
                return Err(corrupt(format!(
                    "data of {length} bytes exceeds the limit of {MAX_MESSAGE_BYTES}"
                )));
            }
            let data: Vec<u8> = row
                .get::<_, Option<Vec<u8>>>(4)
                .map_err(sqlite)?
                .unwrap_or_default();
            let (topic, type_name) = self
                .file
                .names
                .get(&topic_id)
                .ok_or_else(|| corrupt(format!("unknown topic id {topic_id}")))?;
            bytes += data.len();
            taken += 1;
            self.batch.push_back(BagMessage {
                topic: Arc::clone(topic),
                type_name: Arc::clone(type_name),
                log_time_ns: timestamp,
                data,
            });
            self.last = Some((timestamp, id));
            if bytes >= BATCH_BYTES {
                break;
            }
        }
        self.exhausted = taken < BATCH_ROWS && bytes < BATCH_BYTES;
        Ok(())
    }
}
