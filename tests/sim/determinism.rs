//! The same seed gives the same bytes, another seed other bytes, and the in-memory training
//! path carries exactly the messages of the bag stream.

use std::collections::BTreeMap;

use interaction_transformer::ros::cdr;
use interaction_transformer::sim::{topics, SimConfig, SimMessage, Simulator, TrainingSamples};

fn short(seed: u64) -> SimConfig {
    SimConfig {
        seed,
        duration_s: 0.6,
        warmup_s: 3.0,
        ..Default::default()
    }
}

/// (topic, log time, CDR bytes) of every message.
fn stream(config: SimConfig) -> Vec<(&'static str, i64, Vec<u8>)> {
    Simulator::new(config)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.topic, m.log_time_ns, m.message.encode().unwrap())
        })
        .collect()
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let a = stream(short(5));
    let b = stream(short(5));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(
            x == y,
            "{} at {} differs between two runs of one seed",
            x.0,
            x.1
        );
    }
    let topics_seen: std::collections::BTreeSet<&str> = a.iter().map(|m| m.0).collect();
    for t in [
        topics::LIDAR,
        topics::CAMERA_IMAGE,
        topics::CAMERA_INFO,
        topics::TF,
        topics::TF_STATIC,
        topics::MAP,
        topics::GROUND_TRUTH,
    ] {
        assert!(topics_seen.contains(t), "{t} missing from the stream");
    }
    assert!(
        a.windows(2).all(|w| w[0].1 <= w[1].1),
        "log times are ordered"
    );
    let c = stream(short(6));
    let lidar =
        |s: &[(&str, i64, Vec<u8>)]| s.iter().find(|m| m.0 == topics::LIDAR).unwrap().2.clone();
    assert_ne!(lidar(&a), lidar(&c), "another seed, another sweep");
    let gt = |s: &[(&str, i64, Vec<u8>)]| {
        s.iter()
            .find(|m| m.0 == topics::GROUND_TRUTH)
            .unwrap()
            .2
            .clone()
    };
    assert_ne!(gt(&a), gt(&c));
}

#[test]
fn training_samples_carry_the_stream_messages_byte_for_byte() {
    let config = SimConfig {
        sample_sweeps: 4,
        ..short(9)
    };
    // Stream messages keyed by (topic, header stamp).
    let mut by_stamp: BTreeMap<(&str, i64), Vec<u8>> = BTreeMap::new();
    for m in Simulator::new(config.clone()).unwrap() {
        let m = m.unwrap();
        let stamp = match &m.message {
            SimMessage::PointCloud(c) => c.header.stamp,
            SimMessage::Image(c) => c.header.stamp,
            SimMessage::CameraInfo(c) => c.header.stamp,
            SimMessage::Tf(c) => c.transforms[0].header.stamp,
            SimMessage::Map(c) => c.header.stamp,
            SimMessage::GroundTruth(c) => c.header.stamp,
        };
        by_stamp.insert((m.topic, stamp.as_nanos()), m.message.encode().unwrap());
    }
    let samples: Vec<_> = TrainingSamples::new(config.clone(), true)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    // Sweeps every 50 ms from 0 to 0.55 s, labelled every other (stamps 0, 0.1, …, 0.5 s);
    // the 4th sweep is at 0.15 s, so samples start with the label at 0.2 s.
    assert_eq!(samples.len(), 4);
    assert_eq!(samples[0].stamp_ns - config.start_stamp_ns, 200_000_000);
    let start = config.start_stamp_ns;
    let mut compared = 0;
    for s in &samples {
        let stamp = s.labels.header.stamp.as_nanos();
        assert_eq!(stamp, s.stamp_ns);
        assert_eq!(
            by_stamp[&(topics::GROUND_TRUTH, stamp)],
            cdr::encode(&s.labels).unwrap()
        );
        assert_eq!(
            s.sweeps.last().unwrap().header.stamp.as_nanos(),
            stamp,
            "newest sweep is the labelled one"
        );
        assert!(s.sweeps.len() == 4 && s.sweeps.len() == s.tf.len());
        for (cloud, tf) in s.sweeps.iter().zip(&s.tf) {
            let t = cloud.header.stamp.as_nanos();
            assert_eq!(by_stamp[&(topics::LIDAR, t)], cdr::encode(cloud).unwrap());
            assert_eq!(
                tf.transforms[0].header.stamp.as_nanos(),
                t,
                "/tf at the sweep stamp"
            );
            assert_eq!(by_stamp[&(topics::TF, t)], cdr::encode(tf).unwrap());
            compared += 1;
        }
        let (info, image) = s
            .camera
            .as_ref()
            .expect("camera at 10 Hz, aligned with labels");
        assert_eq!(image.header.stamp.as_nanos(), stamp);
        assert_eq!(
            by_stamp[&(topics::CAMERA_IMAGE, stamp)],
            cdr::encode(image).unwrap()
        );
        assert_eq!(
            by_stamp[&(topics::CAMERA_INFO, stamp)],
            cdr::encode(info).unwrap()
        );
        assert_eq!(
            by_stamp[&(topics::MAP, start)],
            cdr::encode(&s.map).unwrap()
        );
        assert_eq!(
            by_stamp[&(topics::TF_STATIC, start)],
            cdr::encode(&s.tf_static).unwrap()
        );
    }
    assert!(compared >= 15);
}
