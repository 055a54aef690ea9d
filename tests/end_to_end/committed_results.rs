//! The numbers in `docs/results.md` come from the committed code and weights: `itx eval` on the
//! small test split it quotes (`docs/eval_test_small.json`, written by
//! `itx eval --split test --scenes 2 --frames-per-scene 4 --json docs/eval_test_small.json`)
//! gives the same report again, every number within `TOLERANCE`.

use crate::support;

use interaction_transformer::evaluation::{evaluate_split, SplitEval};
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::sim::Split;
use serde_json::Value;
use support::repo_root;

/// Largest difference allowed between a committed and a recomputed number (AP and TCR are in
/// [0, 1], displacements in metres): the run is deterministic, so this only absorbs float
/// differences between machines.
const TOLERANCE: f64 = 1e-3;

/// Every difference between `committed` and `recomputed`, by JSON path.
fn differences(path: &str, committed: &Value, recomputed: &Value, out: &mut Vec<String>) {
    match (committed, recomputed) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            if (a - b).abs() > TOLERANCE {
                out.push(format!("{path}: {a} committed, {b} now"));
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            for (key, value) in a {
                match b.get(key) {
                    Some(other) => differences(&format!("{path}.{key}"), value, other, out),
                    None => out.push(format!("{path}.{key}: missing now")),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                differences(&format!("{path}[{i}]"), x, y, out);
            }
        }
        (a, b) if a == b => {}
        (a, b) => out.push(format!("{path}: {a} committed, {b} now")),
    }
}

#[test]
fn the_committed_small_split_numbers_are_reproduced() {
    let committed: Value = serde_json::from_str(
        &std::fs::read_to_string(repo_root().join("docs/eval_test_small.json"))
            .expect("docs/eval_test_small.json"),
    )
    .unwrap();
    let model = TrainedModel::load(&repo_root().join("weights/compact"), &default_device())
        .expect("the committed weights");
    let options = SplitEval {
        split: Split::Test,
        scenes: 2,
        frames_per_scene: 4,
        ..SplitEval::default()
    };
    let result = evaluate_split(&model, &options, false).expect("evaluation");
    let recomputed = serde_json::to_value(&result).unwrap();
    let mut found = Vec::new();
    differences(
        "report",
        &committed["report"],
        &recomputed["report"],
        &mut found,
    );
    assert!(found.is_empty(), "{}", found.join("\n"));
    assert_eq!(
        committed["frames_evaluated"],
        recomputed["frames_evaluated"]
    );
}
