//! Damaged bags: every message before the damage is delivered, then one error that names the
//! file and where (byte offset, or sqlite message id), then the stream ends.

use std::path::{Path, PathBuf};

use interaction_transformer::bag::{BagError, BagMessage, BagReader, BagWriter};
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;

const T0_NS: i64 = 1_700_000_000_000_000_000;
const CLOUDS: usize = 10;

/// A bag of 10 clouds of ~400 KiB of noise (incompressible): zstd chunks of 1 MiB hold a few
/// clouds each, so the file has several chunks.
fn cloud_bag(dir: &Path) -> PathBuf {
    let bag = dir.join("clouds");
    let mut writer = BagWriter::create(&bag).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    for i in 0..CLOUDS {
        let data = (0..400 * 1024)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                state as u8
            })
            .collect();
        let cloud = PointCloud2 {
            width: i as u32,
            data,
            ..Default::default()
        };
        writer.write("/points", T0_NS + i as i64, &cloud).unwrap();
    }
    writer.finish().unwrap()
}

fn mcap_path(bag: &Path) -> PathBuf {
    bag.join("clouds_0.mcap")
}

/// (chunk start offset, log times of its messages), in file order.
fn chunks(bytes: &[u8]) -> Vec<(u64, Vec<i64>)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut chunks: Vec<_> = summary
        .chunk_indexes
        .iter()
        .map(|index| {
            let times = summary
                .stream_chunk(bytes, index)
                .unwrap()
                .map(|m| m.unwrap().log_time as i64)
                .collect();
            (index.chunk_start_offset, times)
        })
        .collect();
    chunks.sort();
    chunks
}

/// Drains the stream: the messages, then the error, asserting that nothing follows it.
fn drain(reader: &BagReader) -> (Vec<BagMessage>, Option<BagError>) {
    let mut stream = reader.messages(None);
    let mut messages = Vec::new();
    for item in stream.by_ref() {
        match item {
            Ok(m) => messages.push(m),
            Err(e) => {
                assert!(
                    stream.next().is_none(),
                    "the stream must end after its error"
                );
                return (messages, Some(e));
            }
        }
    }
    (messages, None)
}

fn times(messages: &[BagMessage]) -> Vec<i64> {
    messages.iter().map(|m| m.log_time_ns).collect()
}

fn all_times() -> Vec<i64> {
    (0..CLOUDS as i64).map(|i| T0_NS + i).collect()
}

#[test]
fn mcap_cut_inside_a_chunk_delivers_the_chunks_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    let bytes = std::fs::read(mcap_path(&bag)).unwrap();
    let chunks = chunks(&bytes);
    assert!(
        chunks.len() >= 3,
        "want several chunks, got {}",
        chunks.len()
    );
    let (damaged_offset, _) = chunks[2];
    std::fs::write(mcap_path(&bag), &bytes[..damaged_offset as usize + 1000]).unwrap();
    let before: Vec<i64> = chunks[..2].iter().flat_map(|(_, t)| t.clone()).collect();

    // Through metadata.yaml (which still lists all messages), and as a lone file.
    for path in [bag.clone(), mcap_path(&bag)] {
        let reader = BagReader::open(&path).unwrap();
        let (messages, error) = drain(&reader);
        assert_eq!(times(&messages), before, "{}", path.display());
        match error {
            Some(BagError::Corrupt {
                path: p,
                offset,
                reason,
            }) => {
                assert_eq!(p, mcap_path(&bag));
                assert_eq!(offset, damaged_offset);
                assert!(reason.contains("claims"), "{reason}");
            }
            other => panic!("expected a corrupt-file error, got {other:?}"),
        }
    }
    // The lone file has no summary now: its counts come from what could be read.
    let lone = BagReader::open(mcap_path(&bag)).unwrap();
    assert_eq!(lone.topics()[0].message_count, before.len() as u64);
}

#[test]
fn mcap_cut_inside_the_summary_delivers_every_message() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    let bytes = std::fs::read(mcap_path(&bag)).unwrap();
    let footer = mcap::read::footer(&bytes).unwrap();
    let cut = (footer.summary_start as usize + bytes.len()) / 2;
    std::fs::write(mcap_path(&bag), &bytes[..cut]).unwrap();
    for path in [bag.clone(), mcap_path(&bag)] {
        let (messages, error) = drain(&BagReader::open(&path).unwrap());
        assert_eq!(times(&messages), all_times());
        match error {
            Some(BagError::Corrupt {
                path: p, offset, ..
            }) => {
                assert_eq!(p, mcap_path(&bag));
                assert!(
                    offset >= footer.summary_start && offset < cut as u64,
                    "offset {offset}"
                );
            }
            other => panic!("expected a corrupt-file error, got {other:?}"),
        }
    }
}

#[test]
fn mcap_garbage_in_a_chunk_fails_its_checks() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    let mut bytes = std::fs::read(mcap_path(&bag)).unwrap();
    let chunks = chunks(&bytes);
    let (damaged_offset, _) = chunks[1];
    let middle = damaged_offset as usize + 200_000;
    bytes[middle..middle + 64].iter_mut().for_each(|b| *b = !*b);
    std::fs::write(mcap_path(&bag), &bytes).unwrap();
    let (messages, error) = drain(&BagReader::open(&bag).unwrap());
    assert_eq!(times(&messages), chunks[0].1);
    match error {
        Some(e @ BagError::Mcap { .. }) => {
            let BagError::Mcap {
                offset, ref path, ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!((offset, path.clone()), (damaged_offset, mcap_path(&bag)));
            let text = e.to_string();
            assert!(
                text.contains("clouds_0.mcap")
                    && text.contains(&format!("byte offset {damaged_offset}")),
                "{text}"
            );
        }
        other => panic!("expected an MCAP error, got {other:?}"),
    }
}

#[test]
fn absurd_record_lengths_are_errors_not_allocations() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    let original = std::fs::read(mcap_path(&bag)).unwrap();
    let (first_chunk, _) = chunks(&original)[0];

    // A chunk record claiming 2^62 bytes.
    let mut bytes = original.clone();
    let at = first_chunk as usize + 1;
    bytes[at..at + 8].copy_from_slice(&(1u64 << 62).to_le_bytes());
    std::fs::write(mcap_path(&bag), &bytes).unwrap();
    let (messages, error) = drain(&BagReader::open(&bag).unwrap());
    assert!(messages.is_empty());
    assert!(
        matches!(error, Some(BagError::Corrupt { offset, .. }) if offset == first_chunk),
        "{error:?}"
    );

    // A chunk claiming 2^40 uncompressed bytes (its header: start, end, uncompressed size).
    let mut bytes = original;
    let at = first_chunk as usize + 9 + 16;
    bytes[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
    std::fs::write(mcap_path(&bag), &bytes).unwrap();
    let (messages, error) = drain(&BagReader::open(&bag).unwrap());
    assert!(messages.is_empty());
    assert!(
        matches!(error, Some(BagError::Mcap { offset, .. }) if offset == first_chunk),
        "{error:?}"
    );
}

/// The offset of the first record with `opcode` in the summary section (found by fuzzing:
/// the `mcap` parser reserved what a summary record's inner lengths claimed).
fn summary_record(bytes: &[u8], opcode: u8) -> usize {
    let footer = bytes.len() - mcap::MAGIC.len() - 29;
    let mut at = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize;
    while bytes[at] != opcode {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        assert!(at < footer, "no record {opcode:#04x} in the summary");
    }
    at
}

#[test]
fn lengths_claimed_inside_summary_records_are_checked_before_parsing() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    let original = std::fs::read(mcap_path(&bag)).unwrap();
    // A schema whose name claims 4 GiB; a channel whose topic claims 3 GiB.
    for (opcode, field_at) in [(0x03u8, 2usize), (0x04, 4)] {
        let mut bytes = original.clone();
        let record = summary_record(&bytes, opcode);
        let at = record + 9 + field_at;
        bytes[at..at + 4].copy_from_slice(&(u32::MAX - (opcode as u32) * (1 << 28)).to_le_bytes());
        std::fs::write(mcap_path(&bag), &bytes).unwrap();
        // The summary is taken for damaged and the file read whole: every message, then the
        // damaged record, by its offset.
        let file = bag.join("clouds_0.mcap");
        let reader = BagReader::open(&file).unwrap();
        assert_eq!(reader.topics()[0].message_count, CLOUDS as u64);
        let (messages, error) = drain(&reader);
        assert_eq!(times(&messages), all_times());
        assert!(
            matches!(error, Some(BagError::Corrupt { offset, .. }) if offset == record as u64),
            "{error:?}"
        );
    }
}

/// The tables of a rosbag2 sqlite3 file (storage schema 4, as Jazzy and rosbags write it).
const ROSBAG2_SQLITE_SCHEMA: &str = "
    CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
    CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
    CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
        serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
        type_description_hash TEXT NOT NULL);
    CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
        timestamp INTEGER NOT NULL, data BLOB NOT NULL);
    CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    INSERT INTO schema VALUES (4, 'jazzy');
    INSERT INTO topics VALUES (1, '/points', 'sensor_msgs/msg/PointCloud2', 'cdr', '', '');
";
const DB3_MESSAGES: i64 = 30;

/// A lone `.db3` of 30 clouds of 100 KB, recorded in time order (as a crash would leave it).
fn db3(dir: &Path) -> PathBuf {
    let path = dir.join("rec_0.db3");
    let conn = rusqlite::Connection::open(&path).unwrap();
    conn.execute_batch(ROSBAG2_SQLITE_SCHEMA).unwrap();
    for i in 0..DB3_MESSAGES {
        let cloud = PointCloud2 {
            width: i as u32,
            data: vec![i as u8; 100_000],
            ..Default::default()
        };
        let data = interaction_transformer::ros::cdr::encode(&cloud).unwrap();
        conn.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)",
            (T0_NS + i, data),
        )
        .unwrap();
    }
    path
}

#[test]
fn truncated_db3_delivers_the_rows_before_the_cut() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = db3(dir.path());
    let intact = BagReader::open(&db3).unwrap();
    assert_eq!(intact.topics()[0].message_count, DB3_MESSAGES as u64);
    assert_eq!(drain(&intact).0.len(), DB3_MESSAGES as usize);

    let bytes = std::fs::read(&db3).unwrap();
    std::fs::write(&db3, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let (messages, error) = drain(&BagReader::open(&db3).unwrap_or_else(|e| panic!("{e}")));
    // Roughly the first 60 % of the rows, in order, each intact.
    assert!(
        (10..DB3_MESSAGES as usize - 5).contains(&messages.len()),
        "{} delivered",
        messages.len()
    );
    for (i, m) in messages.iter().enumerate() {
        assert_eq!(m.log_time_ns, T0_NS + i as i64);
        assert_eq!(
            m.decode::<PointCloud2>().unwrap().data,
            vec![i as u8; 100_000]
        );
    }
    match error {
        Some(e @ BagError::Sqlite { .. }) => {
            let text = e.to_string();
            let BagError::Sqlite {
                path,
                after_message_id,
                ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!(path, db3);
            assert_eq!(after_message_id, Some(messages.len() as i64), "{text}");
            assert!(
                text.contains("rec_0.db3")
                    && text.contains(&format!("after message id {}", messages.len())),
                "{text}"
            );
        }
        other => panic!("expected an sqlite error, got {other:?}"),
    }
}

#[test]
fn db3_with_a_garbage_header_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = db3(dir.path());
    let mut bytes = std::fs::read(&db3).unwrap();
    bytes[..16].copy_from_slice(b"not a database!\0");
    std::fs::write(&db3, &bytes).unwrap();
    let err = BagReader::open(&db3).unwrap_err();
    assert!(
        matches!(&err, BagError::Sqlite { path, after_message_id: None, .. } if *path == db3),
        "{err}"
    );
    assert!(err.to_string().contains("rec_0.db3"), "{err}");
}

#[test]
fn missing_files_and_non_bags_are_refused_at_open() {
    let dir = tempfile::tempdir().unwrap();
    let bag = cloud_bag(dir.path());
    std::fs::remove_file(mcap_path(&bag)).unwrap();
    let err = BagReader::open(&bag).unwrap_err();
    assert!(
        matches!(&err, BagError::Io { path, .. } if *path == mcap_path(&bag)),
        "{err}"
    );
    assert!(matches!(
        BagReader::open(dir.path()),
        Err(BagError::NotABag { .. })
    ));
    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "hello").unwrap();
    assert!(matches!(
        BagReader::open(&text),
        Err(BagError::NotABag { .. })
    ));
    let fake = dir.path().join("fake.mcap");
    std::fs::write(&fake, "hello").unwrap();
    assert!(matches!(
        BagReader::open(&fake),
        Err(BagError::Corrupt { offset: 0, .. })
    ));
}

/// The inputs `scripts/fuzz.sh` found (`docs/fuzzing.md`): mutated small bags whose summary
/// records claim gigabytes inside (a schema's name, a channel's metadata), one whose
/// channels claim message counts that overflow their sum, one with a header record inside
/// a chunk whose profile string claims gigabytes, and one whose uncompressed chunk holds a
/// record running past the chunk's end (the `mcap` crate's reader underflowed). Read under the
/// capped allocator of this test binary, they end in an error or a scan, not an allocation or a
/// panic.
#[test]
fn fuzzer_found_mcap_files_are_read_without_huge_allocations() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/sensors/fuzz_regressions");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 5);
    for file in files {
        if let Ok(reader) = BagReader::open(&file) {
            // `mcap_counts_*`: channels claiming message counts that overflow a u64 sum.
            let info = reader.info();
            let _ = (info.message_count(), info.bag_size_bytes());
            let _ = drain(&reader);
        }
    }
}
