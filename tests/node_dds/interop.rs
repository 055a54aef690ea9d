//! Interoperation with Cyclone DDS (its Python binding, types generated from our `.msg` files by
//! `tests/py/gen_idl.py`): a Cyclone publisher's latched map and `/tf_static` reach a node
//! started later, its TF and PointCloud2 drive the node (with the committed weights), and a
//! Cyclone subscriber receives the node's predictions, its debug topic and `/diagnostics`.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};

use interaction_transformer::bag::BagReader;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;

use crate::fixtures::{committed_model, repo, RunningNode};
use crate::netns::netns_test;
use crate::support::python;

const SWEEPS: usize = 3;

netns_test!(cyclone_peer_drives_the_node_and_reads_its_outputs, domain 44, {
    let bag = crate::support::synthetic_bag().to_str().unwrap().to_owned();
    let mut peer = Command::new(python())
        .arg(repo("tests/py/dds_interop.py"))
        .args([bag.as_str(), "/interaction_transformer", &SWEEPS.to_string()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone DDS peer");
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "latched");

    let node = RunningNode::start_with_model(
        &[
        "-r",
        "~/input/map:=/hd_map",
        "-r",
        "~/input/pointcloud:=/lidar_cyclone",
        ],
        committed_model(),
    );
    writeln!(peer.stdin.take().unwrap(), "go").unwrap();
    let report = lines.next().expect("the peer's report").unwrap();
    assert!(peer.wait().unwrap().success());
    let counters = node.stop();

    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    let sent: Vec<serde_json::Value> = BagReader::open(&bag)
        .unwrap()
        .messages(Some(&["/lidar/points"]))
        .take(SWEEPS)
        .map(|m| {
            let stamp = m.unwrap().decode::<PointCloud2>().unwrap().header.stamp;
            serde_json::json!([stamp.sec, stamp.nanosec])
        })
        .collect();
    assert_eq!(report["stamps"].as_array().unwrap(), &sent, "{report} {counters:?}");
    assert_eq!(report["actor_stamps"].as_array().unwrap(), &sent, "{report} {counters:?}");
    assert_eq!(counters.predictions, SWEEPS as u64, "{counters:?}");
    let diagnostics = &report["diagnostics"];
    assert_eq!(diagnostics["frames_published"], SWEEPS.to_string(), "{report}");
    assert_eq!(diagnostics["sweeps_without_transform"], "0", "{report}");
    let f = counters.frontend;
    assert_eq!(f.frames_built, SWEEPS as u64, "{counters:?}");
    assert_eq!(f.frames_without_map, 0, "Cyclone's latched map reached the late node");
    assert_eq!(counters.undecodable_samples, 0);
});
