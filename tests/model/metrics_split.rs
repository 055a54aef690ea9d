//! A whole split through the public API: many frames of tens of vehicles, detections with a
//! known error, so every metric has an answer known in advance.

use interaction_transformer::boxes::BevBox;
use interaction_transformer::metrics::{
    AtRecall, EvalActor, EvalConfig, EvalDetection, EvalRegion, Evaluator, FrameEval,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::time::Instant;

const FRAMES: usize = 2000;
const STEPS: usize = 6;
/// Every predicted waypoint is this far (sideways) from the truth [m].
const OFFSET_M: f32 = 0.25;

/// Vehicles on a 10 m grid inside 50 m, driving +x at up to 1.5 m/s (3 s close at most 4.5 m
/// of the 5.5 m gaps, so no collision); detections are exact
/// now, off by `OFFSET_M` in the future. Half of the frames add a far low-score false
/// positive, a quarter of the labels after the 20th one are missed.
fn frame(rng: &mut StdRng, index: usize) -> FrameEval {
    let mut frame = FrameEval::default();
    for i in 0..30 {
        let (x_m, y_m) = (-25.0 + 10.0 * (i % 6) as f32, -20.0 + 10.0 * (i / 6) as f32);
        let bbox = BevBox {
            x_m,
            y_m,
            length_m: 4.5,
            width_m: 1.9,
            yaw_rad: 0.0,
        };
        let speed = rng.random_range(0.0..1.5f32);
        let at = |k: usize| [x_m + speed * 0.5 * (k + 1) as f32, y_m, 0.0];
        frame.ground_truth.push(EvalActor {
            class: None,
            track_id: i as u32,
            bbox,
            num_lidar_points: 10,
            future: (0..STEPS).map(|k| Some(at(k))).collect(),
        });
        if i < 20 || rng.random_bool(0.75) {
            frame.detections.push(EvalDetection {
                class: None,
                bbox,
                score: rng.random_range(0.3..1.0),
                future: (0..STEPS)
                    .map(|k| [at(k)[0], y_m + OFFSET_M, 0.0])
                    .collect(),
            });
        }
    }
    if index.is_multiple_of(2) {
        frame.detections.push(EvalDetection {
            class: None,
            bbox: BevBox {
                x_m: 5.0,
                y_m: 5.0,
                length_m: 4.5,
                width_m: 1.9,
                yaw_rad: 0.0,
            },
            score: 0.2,
            future: vec![[5.0, 5.0, 0.0]; STEPS],
        });
    }
    frame
}

#[test]
fn a_large_split_gives_the_known_answers_quickly() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut evaluator = Evaluator::default();
    for index in 0..FRAMES {
        evaluator.add(frame(&mut rng, index)).unwrap();
    }
    let started = Instant::now();
    let report = evaluator.report(&EvalConfig::default()).unwrap();
    let elapsed = started.elapsed();
    println!("{report}\nreport over {FRAMES} frames took {elapsed:?}");
    assert!(elapsed.as_secs() < 60, "{elapsed:?}");

    assert_eq!(
        (report.frames, report.labels, report.ignored_labels),
        (FRAMES, FRAMES * 30, 0)
    );
    // Recall tops out near 20/30 + 10/30 · 0.75 ≈ 0.917; detections are exact and ranked
    // above the false positives, so AP equals that maximum recall.
    let found = report.detections - FRAMES / 2;
    let max_recall = found as f32 / report.labels as f32;
    assert!((0.89..0.94).contains(&max_recall), "{max_recall}");
    for ap in &report.average_precision {
        assert!(
            (ap.ap.unwrap() - max_recall).abs() < 1e-4,
            "{ap:?} vs {max_recall}"
        );
    }
    let table_i = &report.protocols[0];
    for (recall, result) in table_i.recalls.iter().map(|r| (r.target_recall, &r.result)) {
        let AtRecall::Reached(m) = result else {
            panic!("recall {recall}: {result:?}");
        };
        assert!(m.recall >= recall && m.score_threshold > 0.3, "{m:?}");
        // Every label counts once: exactly the needed true positives, nothing but them kept.
        let needed = (recall * report.labels as f32).round() as usize;
        assert_eq!(
            (m.true_positives, m.kept_detections),
            (needed, needed),
            "{m:?}"
        );
        for d in &m.displacement {
            assert!((d.cm.unwrap() - 100.0 * OFFSET_M).abs() < 1e-2, "{d:?}");
        }
        assert!(m.collision.iter().all(|c| c.rate == 0.0), "{m:?}");
    }
    // Table II at 0 s measures the exact boxes.
    let AtRecall::Reached(m) = &report.protocols[1].recalls[1].result else {
        panic!("{:?}", report.protocols[1]);
    };
    assert_eq!(m.displacement[0].cm, Some(0.0));
    assert!((m.displacement[2].cm.unwrap() - 100.0 * OFFSET_M).abs() < 1e-2);

    // Only the front half counts in the ATG4D region: x ≥ 0 keeps columns x = 5, 15 and 25.
    let front = evaluator
        .report(&EvalConfig {
            region: EvalRegion::ATG4D,
            ..EvalConfig::default()
        })
        .unwrap();
    assert_eq!(front.labels, FRAMES * 15);
}
