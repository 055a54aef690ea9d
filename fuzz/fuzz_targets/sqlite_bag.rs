//! A rosbag2 sqlite3 file built from fuzzed `topics` and `messages` rows, read back through
//! `BagReader`. Every cell may hold any SQLite type (columns are only declared, as rosbag2
//! declares them; SQLite stores what it is given), so wrong-typed and NULL cells reach the
//! reader too.
#![no_main]

use arbitrary::Arbitrary;
use interaction_transformer_fuzz::{check, scratch::Scratch};
use libfuzzer_sys::fuzz_target;
use rusqlite::types::{ToSqlOutput, Value};
use rusqlite::{params_from_iter, Connection, ToSql};

/// The `topics` table of rosbag2's schema versions: before QoS was stored (Foxy), with it,
/// and with the type description hash (Jazzy).
const TOPICS_TABLES: [&str; 3] = [
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
     serialization_format TEXT NOT NULL)",
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
     serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)",
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
     serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, \
     type_description_hash TEXT NOT NULL)",
];
const MESSAGES_TABLE: &str = "CREATE TABLE messages(id INTEGER PRIMARY KEY, \
     topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL); \
     CREATE INDEX timestamp_idx ON messages (timestamp ASC);";

/// One cell. `TypeName` is one of the input types, which the reader then decodes.
#[derive(Debug, Arbitrary)]
enum Cell {
    Null,
    Integer(i64),
    Real(f64),
    Text(String),
    Blob(Vec<u8>),
    TypeName(u8),
}

impl ToSql for Cell {
    fn to_sql(&self) -> rusqlite::Result<ToSqlOutput<'_>> {
        Ok(ToSqlOutput::Owned(match self {
            Cell::Null => Value::Null,
            Cell::Integer(i) => Value::Integer(*i),
            Cell::Real(r) => Value::Real(*r),
            Cell::Text(t) => Value::Text(t.clone()),
            Cell::Blob(b) => Value::Blob(b.clone()),
            Cell::TypeName(i) => Value::Text(
                check::INPUT_TYPES[usize::from(*i) % check::INPUT_TYPES.len()].to_owned(),
            ),
        }))
    }
}

#[derive(Debug, Arbitrary)]
struct Bag {
    schema: u8,
    /// Leave out the `messages` table: not a bag.
    without_messages: bool,
    /// id, name, type, serialization_format and, where the schema has them, the rest.
    topics: Vec<[Cell; 6]>,
    /// id, topic_id, timestamp, data.
    messages: Vec<[Cell; 4]>,
}

/// Writes `bag` as a database at `path`; rows SQLite refuses (a duplicate or non-integer id,
/// a NULL in a NOT NULL column) are left out.
fn write(bag: &Bag, path: &std::path::Path) -> rusqlite::Result<()> {
    let conn = Connection::open(path)?;
    conn.execute_batch("PRAGMA journal_mode = OFF; PRAGMA synchronous = OFF; BEGIN;")?;
    let topics_table = TOPICS_TABLES[usize::from(bag.schema) % TOPICS_TABLES.len()];
    conn.execute_batch(topics_table)?;
    let columns = topics_table.matches(" NOT NULL").count() + 1;
    let placeholders = vec!["?"; columns].join(", ");
    // Each statement is compiled once: compiling SQL per row was most of an input's time.
    let mut insert_topic = conn.prepare(&format!("INSERT INTO topics VALUES ({placeholders})"))?;
    for row in &bag.topics {
        let _ = insert_topic.execute(params_from_iter(&row[..columns]));
    }
    if !bag.without_messages {
        conn.execute_batch(MESSAGES_TABLE)?;
        let mut insert_message = conn.prepare("INSERT INTO messages VALUES (?, ?, ?, ?)")?;
        for row in &bag.messages {
            let _ = insert_message.execute(params_from_iter(row));
        }
    }
    conn.execute_batch("COMMIT;")
}

fuzz_target!(|bag: Bag| {
    let scratch = Scratch::new();
    let path = scratch.path().join("fuzz.db3");
    if write(&bag, &path).is_ok() {
        check::bag(&path);
    }
});
