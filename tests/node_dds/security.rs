//! DDS Security with an SROS2 keystore (`scripts/keystore.sh`, `docs/security.md`): enrolled
//! participants feed the node and hear it; an unsecured participant does neither; an enclave
//! whose permissions leave out the sweeps' topic cannot publish them.
#![cfg(feature = "security")]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use interaction_transformer::node::topics::reliable_qos;
use interaction_transformer::player::{play_bag, PlayOptions};
use interaction_transformer::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use interaction_transformer::ros::msgs::diagnostic_msgs::DiagnosticArray;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;

use crate::fixtures::{
    base_from_lidar, cloud, map_from_base, repo, tf, Probe, Received, RunningNode, SIM_REMAPS,
};
use crate::netns::netns_test;

const NODE: &str = "/perception/itx";
const PLAYER: &str = "/sensors/player";
const LISTENER: &str = "/tools/listener";
/// Permitted every topic of the bundled bags but the sweeps.
const INTRUDER: &str = "/sensors/intruder";

const PROCESSING: &str = "/perception/interaction_transformer/debug/processing_time_ms";

/// A keystore with the four enclaves, each granted only what its role needs.
fn keystore() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let script = repo("scripts/keystore.sh");
    let run = |args: &[&str]| {
        let out = Command::new("bash")
            .arg(&script)
            .args(args)
            .output()
            .expect("run scripts/keystore.sh");
        assert!(
            out.status.success(),
            "keystore.sh {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let ks = dir.path().to_str().unwrap();
    run(&["create", ks]);
    run(&[
        "enclave",
        ks,
        NODE,
        // Its topics, `/diagnostics` and the replies of its parameter services ...
        "rt/perception/* rt/diagnostics rr/perception/interaction_transformer/*",
        // ... its inputs and the requests to those services.
        "rt/lidar/points rt/map rt/tf rt/tf_static rt/clock rq/perception/interaction_transformer/*",
    ]);
    run(&["enclave", ks, PLAYER, "rt/*", ""]);
    run(&[
        "enclave",
        ks,
        LISTENER,
        "",
        "rt/perception/* rt/diagnostics",
    ]);
    run(&[
        "enclave",
        ks,
        INTRUDER,
        "rt/map rt/tf rt/tf_static rt/clock rt/ground_truth/*",
        "",
    ]);
    dir
}

/// Security enforced for every participant this process creates from the environment.
fn enforce_security(keystore: &Path) {
    // Set before any participant or thread exists (the netns body runs alone).
    std::env::set_var("ROS_SECURITY_ENABLE", "true");
    std::env::set_var("ROS_SECURITY_STRATEGY", "Enforce");
    std::env::set_var("ROS_SECURITY_KEYSTORE", keystore);
}

fn secured_node() -> RunningNode {
    let mut args = SIM_REMAPS.to_vec();
    args.extend(["--enclave", NODE]);
    RunningNode::start(&args)
}

fn play(enclave: &str) -> Result<u64, String> {
    let options = PlayOptions {
        rate: 0.5,
        // Authentication and key exchange take longer than plain discovery.
        delay_s: 4.0,
        enclave: Some(enclave.into()),
        ..Default::default()
    };
    play_bag(crate::support::synthetic_bag(), &options, || false)
        .map(|summary| summary.messages_published)
        .map_err(|e| e.to_string())
}

/// What a raw-socket sniffer on loopback saw in plaintext (`tests/py/sniff_rtps.py`).
struct Sniffer(Child);

#[derive(serde::Deserialize)]
struct Sniffed {
    packets: u64,
    plaintext: BTreeMap<String, u64>,
}

impl Sniffer {
    /// Listening once this returns, for the RTPS packets carrying each of `markers`.
    fn start(markers: &[&str]) -> Self {
        let mut child = Command::new(crate::support::python())
            .arg(repo("tests/py/sniff_rtps.py"))
            .args(markers)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the sniffer");
        let mut ready = String::new();
        BufReader::new(child.stdout.as_mut().unwrap())
            .read_line(&mut ready)
            .unwrap();
        assert_eq!(ready.trim(), "ready", "the sniffer did not start");
        Self(child)
    }

    fn finish(mut self) -> Sniffed {
        drop(self.0.stdin.take());
        let mut out = String::new();
        self.0
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        assert!(self.0.wait().unwrap().success(), "sniffer failed");
        serde_json::from_str(out.trim()).expect("the sniffer's JSON")
    }
}

fn processing_topic(probe: &mut Probe) -> Received<Float64Stamped> {
    probe.subscribe(PROCESSING, reliable_qos(50))
}

netns_test!(enrolled_player_feeds_the_secured_node_and_an_enrolled_listener_hears_it, domain 51, {
    let keystore = keystore();
    enforce_security(keystore.path());
    let node = secured_node();
    let mut listener = Probe::in_enclave("listener", LISTENER);
    let heard = processing_topic(&mut listener);
    let mut outsider = Probe::unsecured("outsider");
    let overheard = processing_topic(&mut outsider);
    // The sweeps' field name, a TF frame, a topic the node's permissions name, the player's
    // enclave.
    let sniffer = Sniffer::start(&["intensity", "base_link", "rt/lidar/points", PLAYER]);

    assert_eq!(play(PLAYER), Ok(93));
    let heard = heard.wait_for(Duration::from_secs(10), |v| v.len() >= 20);
    let sniffed = sniffer.finish();
    let counters = node.stop();
    assert_eq!(counters.frontend.sweeps_received, 20, "{counters:?}");
    assert_eq!(counters.frames_published, 20, "{counters:?}");
    assert_eq!(heard.len(), 20, "the enrolled listener hears every frame");
    assert!(
        overheard.snapshot().is_empty(),
        "an unsecured participant heard the node"
    );
    // Samples cross the wire encrypted; identities (certificate subjects) and permissions
    // documents do not: the authentication handshake exchanges them in plaintext (what else
    // is and is not protected: docs/security.md).
    let plaintext = &sniffed.plaintext;
    assert!(sniffed.packets > 100, "{} packets seen", sniffed.packets);
    assert_eq!(plaintext["intensity"], 0, "{plaintext:?}");
    assert_eq!(plaintext["base_link"], 0, "{plaintext:?}");
    assert!(plaintext["rt/lidar/points"] > 0, "{plaintext:?}");
    assert!(plaintext[PLAYER] > 0, "{plaintext:?}");
});

netns_test!(an_unsecured_participant_neither_feeds_nor_hears_the_secured_node, domain 52, {
    let keystore = keystore();
    enforce_security(keystore.path());
    let node = secured_node();
    let mut listener = Probe::in_enclave("listener", LISTENER);
    let diagnostics = listener.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let mut outsider = Probe::unsecured("outsider");
    let overheard = outsider.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let sweeps = outsider.publisher::<PointCloud2>("/lidar/points", reliable_qos(10));
    let tf_static = outsider.publisher::<TFMessage>("/tf_static", reliable_qos(1));
    let tf_pub = outsider.publisher::<TFMessage>("/tf", reliable_qos(50));
    let sniffer = Sniffer::start(&["rt/lidar/points"]);

    std::thread::sleep(Duration::from_secs(4));
    const T0_NS: i64 = 1_000_000_000;
    const MS: i64 = 1_000_000;
    tf_static
        .publish(tf("base_link", "lidar", T0_NS, &base_from_lidar()))
        .unwrap();
    for k in 0..20 {
        let t = T0_NS + k * 100 * MS;
        tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
        sweeps.publish(cloud(t, "lidar", 1000)).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    let reports = diagnostics.wait_for(Duration::from_secs(5), |r| !r.is_empty());
    let sniffed = sniffer.finish();
    let counters = node.stop();
    assert_eq!(
        counters.frontend.sweeps_received, 0,
        "an unsecured participant fed the node: {counters:?}"
    );
    assert!(!reports.is_empty(), "the enrolled listener heard no diagnostics");
    assert!(
        overheard.snapshot().is_empty(),
        "an unsecured participant heard the node's diagnostics"
    );
    // The sniffer does see what goes unencrypted: the outsider's discovery names its topics.
    assert!(sniffed.plaintext["rt/lidar/points"] > 0, "{:?}", sniffed.plaintext);
});

netns_test!(an_enclave_without_permission_for_the_sweeps_cannot_feed_the_node, domain 53, {
    let keystore = keystore();
    enforce_security(keystore.path());
    let node = secured_node();
    let refused = play(INTRUDER).unwrap_err();
    assert!(
        refused.contains("/lidar/points") && refused.contains("not allowed by security"),
        "{refused}"
    );
    std::thread::sleep(Duration::from_secs(2));
    let counters = node.stop();
    assert_eq!(counters.frontend.sweeps_received, 0, "{counters:?}");
});
