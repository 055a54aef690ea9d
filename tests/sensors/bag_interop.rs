//! Bags written by rosbags (an independent Python implementation) read by our reader, and
//! bags we write read back by rosbags, with topics, counts, times and content compared.

use crate::support;

use std::path::Path;

use interaction_transformer::bag::{BagError, BagMessage, BagReader, BagWriter, StorageId};
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::definition::full_definition;
use interaction_transformer::ros::msgs::geometry_msgs::{
    Quaternion, Transform, TransformStamped, Vector3,
};
use interaction_transformer::ros::msgs::sensor_msgs::{PointCloud2, PointField};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use serde_json::{json, Value};

/// FNV-1a 64 as hex, as `tests/py/bag_common.py` computes it.
fn fnv1a64(data: &[u8]) -> String {
    let hash = data.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    format!("{hash:016x}")
}

fn stamp(t: &Time) -> Value {
    json!([t.sec, t.nanosec])
}

fn header_fields(h: &Header) -> Value {
    json!({"frame_id": h.frame_id, "stamp": stamp(&h.stamp)})
}

fn cloud_fields(c: &PointCloud2) -> Value {
    json!({
        "frame_id": c.header.frame_id, "stamp": stamp(&c.header.stamp),
        "height": c.height, "width": c.width,
        "fields": c.fields.iter().map(|f| json!([f.name, f.offset, f.datatype, f.count])).collect::<Vec<_>>(),
        "is_bigendian": c.is_bigendian, "point_step": c.point_step, "row_step": c.row_step,
        "data_fnv": fnv1a64(&c.data), "is_dense": c.is_dense,
    })
}

fn tf_fields(tf: &TFMessage) -> Value {
    let transforms: Vec<_> = tf
        .transforms
        .iter()
        .map(|t| {
            let (v, q) = (&t.transform.translation, &t.transform.rotation);
            json!({
                "frame_id": t.header.frame_id, "stamp": stamp(&t.header.stamp),
                "child_frame_id": t.child_frame_id,
                "translation": [v.x, v.y, v.z], "rotation": [q.x, q.y, q.z, q.w],
            })
        })
        .collect();
    json!({ "transforms": transforms })
}

/// The fields `bag_common.summarize` prints, from our decoding of the message.
fn fields(m: &BagMessage) -> Value {
    match &*m.type_name {
        "std_msgs/msg/Header" => header_fields(&m.decode().unwrap()),
        "sensor_msgs/msg/PointCloud2" => cloud_fields(&m.decode().unwrap()),
        "tf2_msgs/msg/TFMessage" => tf_fields(&m.decode().unwrap()),
        "std_msgs/msg/String" => {
            // Not one of our types: a CDR string is a u32 length (with NUL), then the bytes.
            let len = u32::from_le_bytes(m.data[4..8].try_into().unwrap()) as usize;
            json!({"data": std::str::from_utf8(&m.data[8..8 + len - 1]).unwrap()})
        }
        other => panic!("unexpected type {other}"),
    }
}

/// A message as the Python scripts print it.
fn as_json(m: &BagMessage) -> Value {
    json!({
        "topic": &*m.topic, "type": &*m.type_name, "log_time_ns": m.log_time_ns,
        "cdr_fnv": fnv1a64(&m.data), "fields": fields(m),
    })
}

fn read_all(reader: &BagReader, topics: Option<&[&str]>) -> Vec<Value> {
    reader
        .messages(topics)
        .map(|m| as_json(&m.unwrap()))
        .collect()
}

/// The written messages in the order a reader must deliver them: by log time.
fn by_time(written: &[Value]) -> Vec<Value> {
    let mut sorted = written.to_vec();
    sorted.sort_by_key(|m| m["log_time_ns"].as_i64().unwrap());
    sorted
}

/// (topic, type, count), sorted, of the reader's topics.
fn topic_table(reader: &BagReader) -> Vec<(String, String, u64)> {
    let mut t: Vec<_> = reader
        .topics()
        .iter()
        .map(|t| (t.name.clone(), t.type_name.clone(), t.message_count))
        .collect();
    t.sort();
    t
}

fn expected_topic_table(written: &[Value]) -> Vec<(String, String, u64)> {
    let mut t: Vec<(String, String, u64)> = Vec::new();
    for m in written {
        let (topic, ty) = (m["topic"].as_str().unwrap(), m["type"].as_str().unwrap());
        match t.iter_mut().find(|e| e.0 == topic) {
            Some(e) => e.2 += 1,
            None => t.push((topic.into(), ty.into(), 1)),
        }
    }
    t.sort();
    t
}

fn check_bag(reader: &BagReader, written: &[Value], label: &str) {
    let expected = by_time(written);
    assert_eq!(
        topic_table(reader),
        expected_topic_table(written),
        "{label}: topics"
    );
    let first = expected[0]["log_time_ns"].as_i64().unwrap();
    let last = expected.last().unwrap()["log_time_ns"].as_i64().unwrap();
    assert_eq!(
        reader.time_range_ns(),
        Some((first, last)),
        "{label}: time range"
    );
    let got = read_all(reader, None);
    assert_eq!(got.len(), expected.len(), "{label}: message count");
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g, e, "{label}: message {i}");
    }
    let filtered = read_all(reader, Some(&["/tf", "/header"]));
    let expected_filtered: Vec<_> = expected
        .iter()
        .filter(|m| m["topic"] == "/tf" || m["topic"] == "/header")
        .cloned()
        .collect();
    assert_eq!(filtered, expected_filtered, "{label}: topic filter");
}

#[test]
fn reads_bags_written_by_rosbags() {
    let dir = tempfile::tempdir().unwrap();
    let out = support::run_python("bag_write_rosbags.py", &[dir.path().as_os_str()]);
    let bags: Value = serde_json::from_str(&out).unwrap();
    for (kind, storage, file_ext) in [
        ("mcap_plain", StorageId::Mcap, "mcap"),
        ("mcap_zstd", StorageId::Mcap, "mcap"),
        ("sqlite_v9", StorageId::Sqlite3, "db3"),
        ("sqlite_v8", StorageId::Sqlite3, "db3"),
    ] {
        let bag = Path::new(bags[kind]["path"].as_str().unwrap());
        let written = bags[kind]["messages"].as_array().unwrap();
        let reader = BagReader::open(bag).unwrap();
        assert_eq!(reader.storage_id(), storage);
        check_bag(&reader, written, kind);
        // The same storage file opened alone, without metadata.yaml.
        let file = bag.join(format!("{kind}.{file_ext}"));
        check_bag(
            &BagReader::open(&file).unwrap(),
            written,
            &format!("{kind} file"),
        );

        let qos = &reader.topics()[0].offered_qos_profiles;
        let reliable = if kind == "sqlite_v8" {
            "reliability: 1"
        } else {
            "reliability: reliable"
        };
        assert!(
            qos.contains(reliable) && qos.contains("depth: 1"),
            "{kind}: qos {qos}"
        );

        let info = reader.info().to_string();
        assert!(
            info.contains(&format!("Storage id:        {storage}\n")),
            "{info}"
        );
        assert!(info.contains("Messages:          14\n"), "{info}");
        assert!(
            info.contains(
                "Start:             2023-11-14T22:13:20.000000001Z (1700000000.000000001)\n"
            ),
            "{info}"
        );
        assert!(info.contains("Topic: /points | Type: sensor_msgs/msg/PointCloud2 | Count: 3 | Serialization Format: cdr\n"));
    }
    let split = Path::new(bags["split"]["path"].as_str().unwrap());
    let reader = BagReader::open(split).unwrap();
    check_bag(
        &reader,
        bags["split"]["messages"].as_array().unwrap(),
        "split",
    );
    assert_eq!(reader.info().files.len(), 2);

    // Typed access checks what the bag says the type is.
    let chatter = reader
        .messages(Some(&["/chatter"]))
        .next()
        .unwrap()
        .unwrap();
    assert!(matches!(
        chatter.decode::<Header>(),
        Err(BagError::TypeMismatch { .. })
    ));
    let err = reader
        .messages(Some(&["/header", "/nope"]))
        .next()
        .unwrap()
        .unwrap_err();
    assert!(
        matches!(&err, BagError::UnknownTopic(t) if t == "/nope"),
        "{err}"
    );
}

fn cloud(i: u32, stamp_ns: i64) -> PointCloud2 {
    let width = 1000 + i;
    let fields = ["x", "y", "z", "intensity"]
        .iter()
        .enumerate()
        .map(|(k, n)| PointField {
            name: (*n).into(),
            offset: 4 * k as u32,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    PointCloud2 {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: "lidar_top".into(),
        },
        height: 1,
        width,
        fields,
        is_bigendian: false,
        point_step: 16,
        row_step: 16 * width,
        data: (0..16 * width).map(|j| ((j * 7 + i) % 251) as u8).collect(),
        is_dense: true,
    }
}

fn tf(i: u32, stamp_ns: i64) -> TFMessage {
    let one = |child: &str, x: f64| TransformStamped {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: "map".into(),
        },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 {
                x,
                y: -0.5 * f64::from(i),
                z: 1.25,
            },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.5,
                w: 0.75,
            },
        },
    };
    TFMessage {
        transforms: vec![one("base_link", 1.5 * f64::from(i)), one("odom", 2.0)],
    }
}

#[test]
fn bags_we_write_are_read_by_rosbags_and_by_us() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("ours");
    let t0 = 1_700_000_000_000_000_000_i64;
    let mut writer = BagWriter::create(&bag).unwrap();
    let mut written = Vec::new();
    let mut record = |m: Value| written.push(m);
    for i in 0..6u32 {
        let t = t0 + i64::from(i) * 100_000_000;
        let header = Header {
            stamp: Time::from_nanos(t),
            frame_id: format!("frame_{i}"),
        };
        // One message written late, to check that readers order by log time.
        let t_header = if i == 5 { t0 + 50_000_000 } else { t };
        writer.write("/header", t_header, &header).unwrap();
        let bytes = interaction_transformer::ros::cdr::encode(&header).unwrap();
        record(
            json!({"topic": "/header", "type": "std_msgs/msg/Header", "log_time_ns": t_header,
                      "cdr_fnv": fnv1a64(&bytes), "fields": header_fields(&header)}),
        );
        let c = cloud(i, t + 1);
        writer.write("/points", t + 1, &c).unwrap();
        let bytes = interaction_transformer::ros::cdr::encode(&c).unwrap();
        record(
            json!({"topic": "/points", "type": "sensor_msgs/msg/PointCloud2", "log_time_ns": t + 1,
                      "cdr_fnv": fnv1a64(&bytes), "fields": cloud_fields(&c)}),
        );
        let m = tf(i, t + 2);
        writer.write("/tf", t + 2, &m).unwrap();
        let bytes = interaction_transformer::ros::cdr::encode(&m).unwrap();
        record(
            json!({"topic": "/tf", "type": "tf2_msgs/msg/TFMessage", "log_time_ns": t + 2,
                      "cdr_fnv": fnv1a64(&bytes), "fields": tf_fields(&m)}),
        );
    }
    let err = writer.write("/tf", t0, &Header::default()).unwrap_err();
    assert!(matches!(err, BagError::TopicTypeChanged { .. }), "{err}");
    assert_eq!(writer.finish().unwrap(), bag);

    // rosbags, decoding with only the definitions stored in our schemas.
    let out = support::run_python("bag_read_rosbags.py", &[bag.as_os_str()]);
    let theirs: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(theirs["message_count"], 18);
    assert_eq!(theirs["start_time"], t0);
    assert_eq!(
        theirs["end_time"],
        t0 + 500_000_002 + 1,
        "rosbags' end time is exclusive"
    );
    for (topic, ty) in [
        ("/header", "std_msgs/msg/Header"),
        ("/points", "sensor_msgs/msg/PointCloud2"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
    ] {
        let t = &theirs["topics"][topic];
        assert_eq!(t["type"], ty);
        assert_eq!(t["count"], 6);
        assert_eq!(t["serialization_format"], "cdr");
        assert_eq!(t["msgdef_format"], "MSG");
        assert_eq!(t["qos"], json!([["RELIABLE", "VOLATILE", "KEEP_LAST", 10]]));
    }
    let mut their_messages = theirs["messages"].as_array().unwrap().clone();
    their_messages.sort_by_key(|m| m["log_time_ns"].as_i64().unwrap());
    assert_eq!(their_messages, by_time(&written));

    // Our reader, through metadata.yaml and through the lone MCAP file.
    check_bag(&BagReader::open(&bag).unwrap(), &written, "ours");
    check_bag(
        &BagReader::open(bag.join("ours_0.mcap")).unwrap(),
        &written,
        "ours file",
    );
}

#[test]
fn our_mcap_has_the_ros2_layout() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("layout");
    let mut writer = BagWriter::create(&bag).unwrap();
    for i in 0..3 {
        writer
            .write("/points", 1_000 + i, &cloud(i as u32, 1_000 + i))
            .unwrap();
    }
    drop(writer); // finishing on drop
    let bytes = std::fs::read(bag.join("layout_0.mcap")).unwrap();
    let first = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert!(matches!(first, mcap::records::Record::Header(h) if h.profile == "ros2"));
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(summary.stats.as_ref().unwrap().message_count, 3);
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));
    let channel = summary.channels.values().next().unwrap();
    assert_eq!(channel.message_encoding, "cdr");
    assert!(channel.metadata["offered_qos_profiles"].contains("reliability: reliable"));
    let schema = channel.schema.as_ref().unwrap();
    assert_eq!(
        (schema.name.as_str(), schema.encoding.as_str()),
        ("sensor_msgs/msg/PointCloud2", "ros2msg")
    );
    assert_eq!(
        &*schema.data,
        full_definition("sensor_msgs/msg/PointCloud2")
            .unwrap()
            .as_bytes()
    );
    let metadata = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    for line in [
        "version: 9",
        "storage_identifier: mcap",
        "message_count: 3",
        "- layout_0.mcap",
        "path: layout_0.mcap",
    ] {
        assert!(metadata.contains(line), "{line} missing from\n{metadata}");
    }
    // A second bag into the same directory is refused.
    assert!(matches!(
        BagWriter::create(&bag),
        Err(BagError::AlreadyExists { .. })
    ));
}

#[test]
fn latched_topics_are_recorded_transient_local() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("latched");
    let mut writer = BagWriter::create(&path).unwrap();
    writer.set_latched("/tf_static");
    let header = Header::default();
    writer.write("/tf_static", 1, &header).unwrap();
    writer.write("/chatter", 2, &header).unwrap();
    writer.finish().unwrap();
    for reader in [
        BagReader::open(&path).unwrap(),
        BagReader::open(path.join("latched_0.mcap")).unwrap(),
    ] {
        let qos = |topic: &str| {
            reader
                .topics()
                .iter()
                .find(|t| t.name == topic)
                .unwrap()
                .offered_qos_profiles
                .clone()
        };
        assert!(
            qos("/tf_static").contains("durability: transient_local"),
            "{}",
            qos("/tf_static")
        );
        assert!(
            qos("/tf_static").contains("depth: 1\n"),
            "{}",
            qos("/tf_static")
        );
        assert!(
            qos("/chatter").contains("durability: volatile"),
            "{}",
            qos("/chatter")
        );
    }
    // The bundled simulated bags latch their static transforms and map.
    let bundled = BagReader::open(support::repo_root().join("bags/sim_test_20001")).unwrap();
    for topic in bundled.topics() {
        let latched = topic.name == "/tf_static" || topic.name == "/map";
        let durability = if latched {
            "transient_local"
        } else {
            "volatile"
        };
        assert!(
            topic.offered_qos_profiles.contains(durability),
            "{}: {}",
            topic.name,
            topic.offered_qos_profiles
        );
    }
}
