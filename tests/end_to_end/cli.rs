//! The `itx` binary as a user runs it: on the rosbags-written analytic scene, where every
//! count is known, and on the bundled simulated bag as the README's main job runs it.

use crate::support;

use std::path::Path;
use std::process::{Command, Output};

fn itx(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_itx"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run itx")
}

fn stdout(output: &Output) -> String {
    assert!(
        output.status.success(),
        "itx failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout.clone()).unwrap()
}

#[test]
fn info_lists_topics_types_and_counts() {
    let text = stdout(&itx(&["info", support::synthetic_bag().to_str().unwrap()]));
    for expected in [
        "mcap",
        "/lidar/points",
        "sensor_msgs/msg/PointCloud2",
        "/ground_truth/actors",
        "interaction_transformer_msgs/msg/GroundTruthActors",
        "grid_map_msgs/msg/GridMap",
    ] {
        assert!(
            text.contains(expected),
            "`{expected}` missing from:\n{text}"
        );
    }
    let lidar_line = text.lines().find(|l| l.contains("/lidar/points")).unwrap();
    assert!(lidar_line.contains("20"), "20 sweeps: {lidar_line}");
    assert!(text.contains("93"), "93 messages in all:\n{text}");
}

#[test]
fn voxelize_reports_every_frame_and_writes_a_picture() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("bev.png");
    let text = stdout(&itx(&[
        "voxelize",
        support::synthetic_bag().to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]));
    assert!(text.contains("[C, H, W] = [42, 256, 256]"), "{text}");
    assert!(text.contains("20 frames from /lidar/points"), "{text}");
    let frame_lines = text
        .lines()
        .filter(|l| l.trim_end().ends_with("yes"))
        .count();
    assert_eq!(frame_lines, 20, "{text}");
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (256, 256));
    assert!(Path::new(&png).metadata().unwrap().len() > 1000);
}

#[test]
fn bad_arguments_and_missing_bags_fail_with_a_message() {
    let missing = itx(&["info", "bags/no_such_bag"]);
    assert!(!missing.status.success());
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(
        err.contains("error:") && err.contains("no_such_bag"),
        "{err}"
    );
    let bad_params = itx(&[
        "voxelize",
        support::synthetic_bag().to_str().unwrap(),
        "--params",
        "Cargo.toml",
    ]);
    assert!(!bad_params.status.success());
    let out = tempfile::tempdir().unwrap();
    let no_weights = itx(&[
        "train",
        "--freeze-detector",
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(!no_weights.status.success());
    let err = String::from_utf8_lossy(&no_weights.stderr);
    assert!(err.contains("--init-weights or --resume"), "{err}");
}

#[test]
fn the_readme_main_job_runs_on_the_bundled_simulated_bag() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("bev.png");
    let text = stdout(&itx(&[
        "voxelize",
        "bags/sim_test_20001",
        "--png",
        png.to_str().unwrap(),
    ]));
    assert!(text.contains("30 frames from /lidar/points"), "{text}");
    assert!(
        text.contains("0 sweeps without transform; 0 frames without map"),
        "{text}"
    );
    let frames: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_end().ends_with("yes"))
        .collect();
    assert_eq!(frames.len(), 30, "{text}");
    // The last frame holds 10 sweeps of 25–40 k points each.
    let last: Vec<u64> = frames[29]
        .split_whitespace()
        .skip(1)
        .take(2)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last[0], 10);
    assert!((250_000..400_000).contains(&last[1]), "{}", frames[29]);
    assert!(image::open(&png).is_ok());
}

#[test]
fn simulate_rejects_bad_durations_and_existing_outputs() {
    let bad = itx(&["simulate", "--duration", "0s", "--out", "unused"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("positive duration"));
    let existing = itx(&[
        "simulate",
        "--duration",
        "0.1s",
        "--out",
        "bags/sim_test_20001",
    ]);
    assert!(!existing.status.success());
    assert!(String::from_utf8_lossy(&existing.stderr).contains("error:"));
}

#[test]
fn the_node_refuses_perception_parameters_that_do_not_match_its_weights() {
    // The weights' own BEV input is the default; a file describing another one is refused
    // before the node joins DDS.
    let output = itx(&[
        "node",
        "--ros-args",
        "-p",
        "node.perception_params:=params/paper.param.yaml",
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("trained on another BEV input"), "{stderr}");
}

#[test]
fn eval_scores_labelled_bags_by_source_and_field_of_view() {
    let dir = tempfile::tempdir().unwrap();
    let run = |fov: Option<&str>| {
        let markdown = dir.path().join("real.md");
        let json = dir.path().join("real.json");
        let mut args = vec![
            "eval",
            "--bags",
            "bags/sim_test_20003",
            "--markdown",
            markdown.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ];
        if let Some(fov) = fov {
            args.extend(["--fov-deg", fov]);
        }
        let text = stdout(&itx(&args));
        assert!(text.contains("False positives within 30 m"), "{text}");
        let table = std::fs::read_to_string(&markdown).unwrap();
        assert!(
            table
                .lines()
                .any(|l| l.starts_with("| sim_test_20003 | 15 |")),
            "{table}"
        );
        let scores: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let breakdown = &scores[0]["summary"]["breakdown"];
        let near = &breakdown["recall"][0]["cells"][0];
        let (found, vehicles) = (
            near["found"].as_u64().unwrap(),
            near["vehicles"].as_u64().unwrap(),
        );
        assert!(vehicles > 0 && found <= vehicles, "{near}");
        vehicles
    };
    let all_around = run(None);
    let front = run(Some("90"));
    assert!(
        front < all_around,
        "a 90° front view judges fewer vehicles: {front} of {all_around}"
    );
    // Neither a split nor bags is an error that says so.
    let output = itx(&["eval"]);
    assert!(!output.status.success());
}

/// `ROS_SECURITY_STRATEGY=Enforce` never runs unsecured: a keystore without the enclave (or a
/// build without security) stops `itx node` and `itx replay --publish` before any participant
/// exists, with the folder or the fix named.
#[test]
fn enforced_security_without_the_enclave_refuses_to_start() {
    let keystore = tempfile::tempdir().unwrap();
    let bag = support::synthetic_bag().to_str().unwrap().to_owned();
    let commands: [&[&str]; 2] = [
        &["node", "--ros-args", "--enclave", "/perception/itx"],
        &["replay", "--publish", &bag, "--enclave", "/perception/itx"],
    ];
    for args in commands {
        // `timeout`: were the check to let it through, the command must not run on.
        let output = Command::new("timeout")
            .arg("60")
            .arg(env!("CARGO_BIN_EXE_itx"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", keystore.path())
            .output()
            .expect("run itx");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{args:?}: {stderr}");
        let expected = if cfg!(feature = "security") {
            "no enclave `/perception/itx` in keystore"
        } else {
            "--features security"
        };
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

/// SIGKILL mid-recording leaves an MCAP file with no summary, no footer and no
/// `metadata.yaml`; `itx bag reindex` makes it a bag again holding every message of its
/// complete chunks, which `itx info` and `itx replay` then read.
#[test]
fn a_recording_killed_mid_way_is_reindexed_and_read_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("killed");
    let bag_arg = bag.to_str().unwrap();
    let mut recording = Command::new(env!("CARGO_BIN_EXE_itx"))
        .args([
            "simulate",
            "--seed",
            "3",
            "--duration",
            "60s",
            "--out",
            bag_arg,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let file = bag.join("killed_0.mcap");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(300);
    while std::fs::metadata(&file).map_or(0, |m| m.len()) < 3_000_000 {
        assert!(
            std::time::Instant::now() < deadline,
            "the recording wrote no chunks"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(
        recording.try_wait().unwrap().is_none(),
        "still recording when killed"
    );
    recording.kill().unwrap(); // SIGKILL
    recording.wait().unwrap();

    let cut = std::fs::read(&file).unwrap();
    assert!(!cut.ends_with(mcap::MAGIC), "cut short: no footer");
    let complete = mcap::MessageStream::new(&cut)
        .unwrap()
        .take_while(Result::is_ok)
        .count();
    assert!(complete > 0);
    let refused = itx(&["info", bag_arg]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("itx bag reindex"));

    let reindexed = stdout(&itx(&["bag", "reindex", bag_arg]));
    assert!(
        reindexed.contains(&format!("{complete} messages (cut short")),
        "{reindexed}"
    );
    assert_eq!(
        std::fs::read(bag.join("killed_0.mcap.damaged")).unwrap(),
        cut
    );
    let info = stdout(&itx(&["info", bag_arg]));
    assert!(
        info.contains(&format!("Messages:          {complete}\n")),
        "{info}"
    );
    let reader = interaction_transformer::bag::BagReader::open(&bag).unwrap();
    let read: Vec<_> = reader.messages(None).collect::<Result<_, _>>().unwrap();
    assert_eq!(read.len(), complete);
    let sweeps = read.iter().filter(|m| &*m.topic == "/lidar/points").count();
    let replay = stdout(&itx(&["replay", bag_arg]));
    assert!(
        replay.contains(&format!("{complete} messages, {sweeps} frames")),
        "{replay}"
    );
}
