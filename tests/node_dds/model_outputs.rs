//! The node with the committed weights over DDS: fed the bundled bag sweep by sweep, a
//! Cyclone DDS subscriber (an independent DDS implementation, the one rclpy uses) receives
//! `~/output/actors` for every sweep, equal to what the offline replay harness computes from
//! the same bag; and played by `itx replay --publish`'s player at the recorded rate, every
//! sweep is either answered or counted as superseded, RustDDS and Cyclone DDS subscribers
//! receive the same predictions, and the end-to-end latency is printed.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use interaction_transformer::bag::BagReader;
use interaction_transformer::node::topics::{latched_qos, reliable_qos};
use interaction_transformer::pipeline::{Pipeline, PipelineConfig};
use interaction_transformer::player::{play_bag, PlayOptions};
use interaction_transformer::replay::harness::{self, HarnessOptions};
use interaction_transformer::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::grid_map_msgs::GridMap;
use interaction_transformer::ros::msgs::interaction_transformer_msgs::PredictedActors;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;

use crate::fixtures::{committed_model, repo, Probe, RunningNode};
use crate::netns::netns_test;
use crate::support::python;

const BAG: &str = "bags/sim_test_20001";
const ACTORS_TOPIC: &str = "/interaction_transformer/output/actors";

fn sweep_stamps() -> Vec<Time> {
    BagReader::open(repo(BAG))
        .unwrap()
        .messages(Some(&["/lidar/points"]))
        .map(|m| m.unwrap().decode::<PointCloud2>().unwrap().header.stamp)
        .collect()
}

/// What the offline harness publishes for each sweep stamp.
fn offline_outputs() -> BTreeMap<(i32, u32), PredictedActors> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("offline");
    let model = committed_model();
    let config = PipelineConfig::lidar_only(model.config().perception.clone());
    let mut pipeline = Pipeline::new(config, Some(Box::new(model))).unwrap();
    let options = HarnessOptions {
        record: Some(out.clone()),
        ..HarnessOptions::default()
    };
    harness::run(&[repo(BAG).into()], &mut pipeline, &options, None).unwrap();
    BagReader::open(&out)
        .unwrap()
        .messages(Some(&[ACTORS_TOPIC]))
        .map(|m| {
            let msg: PredictedActors = m.unwrap().decode().unwrap();
            ((msg.header.stamp.sec, msg.header.stamp.nanosec), msg)
        })
        .collect()
}

fn node_args() -> [&'static str; 4] {
    [
        "-r",
        "~/input/pointcloud:=/lidar/points",
        "-r",
        "~/input/map:=/map",
    ]
}

/// Publishes the bag's TF, map and sweeps in recorded order like a player, but sends each
/// sweep only once the node has answered the one before: however loaded the machine, no
/// sweep is superseded, so the node's sweep history is the bag's, as in the offline replay.
fn publish_in_lockstep(sweeps: usize) {
    let mut probe = Probe::new("lockstep_player");
    let answers = probe.subscribe::<PredictedActors>(ACTORS_TOPIC, reliable_qos(100));
    let tf = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let tf_static = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let map = probe.publisher::<GridMap>("/map", latched_qos(1));
    let lidar = probe.publisher::<PointCloud2>("/lidar/points", reliable_qos(5));
    std::thread::sleep(Duration::from_secs(2)); // discovery
    let mut sent = 0;
    for message in BagReader::open(repo(BAG)).unwrap().messages(None) {
        let message = message.unwrap();
        match &*message.topic {
            "/tf" => tf.publish(message.decode().unwrap()).unwrap(),
            "/tf_static" => tf_static.publish(message.decode().unwrap()).unwrap(),
            "/map" => map.publish(message.decode().unwrap()).unwrap(),
            "/lidar/points" => {
                std::thread::sleep(Duration::from_millis(20)); // TF reaches the node first
                lidar.publish(message.decode().unwrap()).unwrap();
                sent += 1;
                let answered = answers.wait_for(Duration::from_secs(30), |a| a.len() >= sent);
                assert_eq!(answered.len(), sent, "the node answered sweep {sent}");
            }
            _ => {}
        }
    }
    assert_eq!(sent, sweeps);
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

netns_test!(cyclone_subscriber_receives_the_offline_predictions, domain 47, {
    let stamps = sweep_stamps();
    let offline = offline_outputs();
    assert_eq!(offline.len(), stamps.len());

    let node = RunningNode::start_with_model(&node_args(), committed_model());
    let mut peer = Command::new(python())
        .arg(repo("tests/py/dds_actors.py"))
        .args([ACTORS_TOPIC, &stamps.len().to_string(), "60"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS subscriber");
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    publish_in_lockstep(stamps.len());
    let received = lines.next().expect("the subscriber's report").unwrap();
    assert!(peer.wait().unwrap().success());
    let counters = node.stop();

    assert_eq!(counters.sweeps_superseded, 0, "{counters:?}");
    assert_eq!(counters.predictions, stamps.len() as u64, "{counters:?}");
    let received: Vec<serde_json::Value> = serde_json::from_str(&received).unwrap();
    assert_eq!(received.len(), stamps.len(), "one message per sweep");
    let mut actors_seen = 0;
    for (message, stamp) in received.iter().zip(&stamps) {
        let key = (stamp.sec, stamp.nanosec);
        assert_eq!(message["stamp"], serde_json::json!([key.0, key.1]));
        assert_eq!(message["frame_id"], "base_link");
        let expected = &offline[&key];
        let actors = message["actors"].as_array().unwrap();
        assert_eq!(actors.len(), expected.actors.len(), "at {key:?}");
        for (got, want) in actors.iter().zip(&expected.actors) {
            let f = |name: &str| got[name].as_f64().unwrap();
            assert_eq!(got["track_id"], want.track_id);
            assert_eq!(got["class"], want.classification.value);
            assert_eq!(f("score"), f64::from(want.score));
            let p = &want.pose.position;
            assert_eq!([f("x"), f("y"), f("z")], [p.x, p.y, p.z]);
            assert_eq!([f("qz"), f("qw")], [want.pose.orientation.z, want.pose.orientation.w]);
            assert_eq!(
                [f("length"), f("width"), f("height")],
                [want.length, want.width, want.height]
            );
            let trajectory: Vec<[f64; 5]> = want
                .trajectory
                .iter()
                .map(|w| {
                    let t = &w.time_from_start;
                    [f64::from(t.sec), f64::from(t.nanosec), w.x, w.y, w.yaw]
                })
                .collect();
            let got_trajectory: Vec<[f64; 5]> =
                serde_json::from_value(got["trajectory"].clone()).unwrap();
            assert_eq!(got_trajectory, trajectory);
            actors_seen += 1;
        }
    }
    assert!(actors_seen > 0, "the bag's vehicles were detected");
});

netns_test!(at_the_recorded_rate_every_sweep_is_answered_or_superseded, domain 48, {
    let stamps = sweep_stamps();
    let node = RunningNode::start_with_model(&node_args(), committed_model());
    let mut probe = Probe::new("probe");
    let actors = probe.subscribe::<PredictedActors>(ACTORS_TOPIC, reliable_qos(100));
    let latency = probe.subscribe::<Float64Stamped>(
        "/interaction_transformer/debug/pipeline_latency_ms",
        reliable_qos(100),
    );
    // The player, `itx replay --publish`, → the node → a Cyclone DDS subscriber too.
    let mut peer = Command::new(python())
        .arg(repo("tests/py/dds_actors.py"))
        .args([ACTORS_TOPIC, &stamps.len().to_string(), "12"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS subscriber");
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let options = PlayOptions {
        delay_s: 2.0,
        ..Default::default()
    };
    play_bag(repo(BAG).as_ref(), &options, || false).unwrap();
    let cyclone = lines.next().expect("the subscriber's report").unwrap();
    assert!(peer.wait().unwrap().success());
    let counters = node.stop();
    let published = actors.snapshot();

    assert_eq!(counters.frontend.sweeps_received + counters.sweeps_superseded, stamps.len() as u64);
    assert_eq!(counters.predictions, counters.frontend.frames_built, "{counters:?}");
    assert_eq!(published.len() as u64, counters.predictions, "{counters:?}");
    assert!(published.iter().all(|m| stamps.contains(&m.header.stamp)));
    assert!(published.windows(2).all(|w| w[0].header.stamp < w[1].header.stamp));
    // Cyclone saw the same messages as RustDDS did.
    let cyclone: Vec<serde_json::Value> = serde_json::from_str(&cyclone).unwrap();
    assert_eq!(cyclone.len(), published.len());
    for (theirs, ours) in cyclone.iter().zip(&published) {
        let stamp = ours.header.stamp;
        assert_eq!(theirs["stamp"], serde_json::json!([stamp.sec, stamp.nanosec]));
        let actors = theirs["actors"].as_array().unwrap();
        assert_eq!(actors.len(), ours.actors.len());
        for (a, b) in actors.iter().zip(&ours.actors) {
            assert_eq!(a["track_id"], b.track_id);
            assert_eq!(a["x"].as_f64().unwrap(), b.pose.position.x);
            assert_eq!(a["trajectory"].as_array().unwrap().len(), b.trajectory.len());
        }
    }

    let mut ms: Vec<f64> = latency.snapshot().iter().map(|m| m.data).collect();
    ms.sort_by(f64::total_cmp);
    assert!(!ms.is_empty());
    println!(
        "at 1x ({} sweeps at 20 Hz): {} answered, {} superseded; pipeline latency (sweep \
         published → outputs published) p50 {:.1} ms, p99 {:.1} ms",
        stamps.len(),
        counters.predictions,
        counters.sweeps_superseded,
        percentile(&ms, 0.5),
        percentile(&ms, 0.99)
    );
});
