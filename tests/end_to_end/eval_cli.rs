//! `itx eval` and `itx render` on weights trained here (a tiny network, a few steps): the
//! report reaches stdout, JSON and Markdown with the paper's metrics in their ranges, the
//! interact split scores a subset of its frames, and frames come out as PNGs.

use crate::support;

use std::path::Path;
use std::process::{Command, Output};

use burn::tensor::Device;
use interaction_transformer::bev::BevGeometry;
use interaction_transformer::model::DecodeConfig;
use interaction_transformer::train::{self, RunOptions, TrainConfig, TrainParams};
use serde_json::Value;
use support::tiny::{tiny_model, tiny_perception};

/// 102.4 m square at 1.6 m cells (the metrics' 50 m circle inside), 2 sweeps of 2 Z bins, map channels; a network of a few
/// thousand weights; 12 steps on 2 scenes × 2 frames.
fn tiny_config() -> TrainConfig {
    let mut perception = tiny_perception();
    perception.bev.grid = BevGeometry {
        x_min_m: -51.2,
        x_max_m: 51.2,
        y_min_m: -51.2,
        y_max_m: 51.2,
        resolution_m: 1.6,
    };
    let mut model = tiny_model(perception.bev.clone());
    // Barely trained scores are low: keep them, so that the metrics have detections to score.
    model.detector.decode = DecodeConfig::new().with_score_threshold(1e-3);
    let train = TrainParams {
        steps: 12,
        learning_rate: 3e-3,
        warmup_steps: 2,
        train_scenes: 2,
        val_scenes: 1,
        frames_per_scene: 2,
        scene_warmup_s: 5.0,
        ground_truth_actor_steps: 6,
        checkpoint_every: 12,
        ..TrainParams::default()
    };
    TrainConfig::new(model, perception, train)
}

fn itx(args: &[&str]) -> Output {
    let output = Command::new(env!("CARGO_BIN_EXE_itx"))
        .args(args)
        .output()
        .expect("run itx");
    println!(
        "itx {}\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn unit(value: &Value) -> bool {
    value.as_f64().is_some_and(|v| (0.0..=1.0).contains(&v))
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn eval_and_render_run_tiny_trained_weights() {
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("weights");
    train::run(
        &tiny_config(),
        &Device::flex(),
        &weights,
        RunOptions::default(),
    )
    .unwrap();
    let weights = weights.to_str().unwrap();
    let (json, markdown) = (dir.path().join("test.json"), dir.path().join("test.md"));

    let output = itx(&[
        "eval",
        "--weights",
        weights,
        "--split",
        "test",
        "--scenes",
        "2",
        "--frames-per-scene",
        "2",
        "--json",
        json.to_str().unwrap(),
        "--markdown",
        markdown.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let stdout = String::from_utf8_lossy(&output.stdout);
    for cell in [
        "scenes 20000..20002",
        "AP (%)",
        "ADE (cm)",
        "FDE (cm)",
        "TCR IoU0.05 (%)",
    ] {
        assert!(stdout.contains(cell), "{cell} missing");
    }

    let result = read_json(&json);
    assert_eq!(result["seeds"], serde_json::json!([20_000, 20_002]));
    assert_eq!(result["frames_simulated"], 4);
    assert_eq!(result["frames_evaluated"], 4);
    assert_eq!(result["inference"]["frames"], 4);
    assert!(result["inference"]["detector_s"].as_f64().unwrap() > 0.0);
    let report = &result["report"];
    assert_eq!(report["frames"], 4);
    assert!(report["detections"].as_u64().unwrap() > 0);
    assert!(
        report["labels"].as_u64().unwrap() > 0,
        "the scenes hold vehicles"
    );
    let ap = report["average_precision"].as_array().unwrap();
    assert_eq!(ap.len(), 2);
    assert!(ap.iter().all(|a| unit(&a["ap"])), "{ap:?}");
    let protocols = report["protocols"].as_array().unwrap();
    assert_eq!(protocols.len(), 2);
    assert_eq!(
        protocols[0]["displacements"],
        serde_json::json!(["Ade", "Fde"])
    );
    assert_eq!(
        protocols[0]["collision_ious"],
        serde_json::json!([0.05, 0.1])
    );
    for recall in protocols
        .iter()
        .flat_map(|p| p["recalls"].as_array().unwrap())
    {
        let result = &recall["result"];
        match result["status"].as_str().unwrap() {
            "reached" => {
                assert!(unit(&result["recall"]));
                for d in result["displacement"].as_array().unwrap() {
                    assert!(d["cm"].is_null() || d["cm"].as_f64().unwrap() >= 0.0, "{d}");
                }
                let tcr = result["collision"].as_array().unwrap();
                assert!(tcr.iter().all(|c| unit(&c["rate"])), "{tcr:?}");
            }
            "unreachable" => assert!(unit(&result["max_recall"])),
            other => panic!("status {other} with labels present"),
        }
    }
    // Some labels are found at the loose association IoU (a box 1 m off still overlaps).
    let loose = &protocols[0]["recalls"][0]["result"];
    assert!(loose["status"] == "reached" || loose["max_recall"].as_f64().unwrap() > 0.0);
    let markdown = std::fs::read_to_string(&markdown).unwrap();
    assert!(markdown.contains("| AP (%) IoU0.5 | AP (%) IoU0.7 | ADE (cm) recall0.7 |"));

    // The interact split: the same scenes, only frames near blocking events are scored; here
    // in the ATG4D region.
    let interact = dir.path().join("interact.json");
    let output = itx(&[
        "eval",
        "--weights",
        weights,
        "--split",
        "test-interact",
        "--region",
        "atg4d",
        "--scenes",
        "1",
        "--frames-per-scene",
        "3",
        "--json",
        interact.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let result = read_json(&interact);
    assert_eq!(result["interact_only"], true);
    assert_eq!(result["report"]["region"]["Front"]["range_m"], 100.0);
    assert_eq!(result["frames_simulated"], 3);
    let evaluated = result["frames_evaluated"].as_u64().unwrap();
    assert!(evaluated <= 3);
    assert_eq!(result["report"]["frames"], evaluated);
    assert_eq!(
        result["inference"]["frames"], evaluated,
        "the model runs only on the frames the selector keeps"
    );

    // Two frames of scene 1 drawn for the model beside itself as a "baseline".
    let pictures = dir.path().join("render");
    let output = itx(&[
        "render",
        "--weights",
        weights,
        "--baseline",
        weights,
        "--split",
        "test",
        "--scene",
        "1",
        "--frames",
        "2",
        "--out",
        pictures.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    for frame in ["frame_0000.png", "frame_0001.png"] {
        let image = image::open(pictures.join(frame)).unwrap().to_rgb8();
        // 64 × 64 cells at 3 px each, twice, with a 4 px bar between.
        assert_eq!(image.dimensions(), (2 * 192 + 4, 192));
        assert_eq!(image.get_pixel(193, 100), &image::Rgb([255, 255, 255]));
    }
    assert!(!pictures.join("frame_0002.png").exists());

    // Bad requests fail with a message, not a panic.
    for (args, message) in [
        (&["--split", "test", "--scenes", "0"][..], "0 scenes"),
        (&["--split", "test", "--scenes", "501"][..], "501 scenes"),
        (&["--split", "nowhere"][..], "not a split"),
        (&["--split", "test", "--region", "mars"][..], "not a region"),
    ] {
        let mut all = vec!["eval", "--weights", weights];
        all.extend_from_slice(args);
        let output = itx(&all);
        assert!(!output.status.success());
        assert!(String::from_utf8_lossy(&output.stderr).contains(message));
    }
    let output = itx(&[
        "eval",
        "--weights",
        dir.path().to_str().unwrap(),
        "--split",
        "test",
    ]);
    assert!(!output.status.success(), "a folder without weights");
}
