//! Association and the prediction losses (§III-E) on hand-built boxes and hand-computed
//! values.

use burn::tensor::{Device, Tensor, TensorData};
use interaction_transformer::boxes::BevBox;
use interaction_transformer::inference::default_device;
use interaction_transformer::model::prediction::{
    associate, ActorBatch, ActorLimits, PredictionError, PredictionLossConfig, PredictionTargets,
    TrajectoryOutput,
};
use interaction_transformer::model::{ActorLabel, Detection};
use std::f32::consts::{FRAC_PI_2, LN_2};

fn bx(x_m: f32, y_m: f32, yaw_rad: f32) -> BevBox {
    BevBox {
        x_m,
        y_m,
        length_m: 4.0,
        width_m: 2.0,
        yaw_rad,
    }
}

fn value(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

#[test]
fn association_keeps_the_best_detection_per_ground_truth() {
    let truth = [bx(0.0, 0.0, 0.0), bx(10.0, 0.0, 0.0)];
    let detections = [
        bx(0.5, 0.0, 0.0),        // IoU 7/9 with truth 0
        bx(1.0, 0.0, 0.0),        // IoU 6/10 with truth 0: loses to detection 0
        bx(10.0, 0.2, 0.0),       // IoU 7.2/8.8 with truth 1
        bx(30.0, 30.0, 0.0),      // overlaps nothing
        bx(10.0, 0.0, FRAC_PI_2), // IoU 4/12 with truth 1: loses to detection 2
    ];
    assert_eq!(
        associate(&detections, &truth, 0.0),
        [Some(0), None, Some(1), None, None]
    );
    // Without detection 0, detection 1 takes truth 0; a threshold above its IoU drops it.
    assert_eq!(associate(&detections[1..2], &truth, 0.0), [Some(0)]);
    assert_eq!(associate(&detections[1..2], &truth, 0.65), [None]);
    // Each detection takes its own best ground truth even when another overlaps too.
    let between = [bx(3.5, 0.0, 0.0)];
    let near_truths = [bx(0.0, 0.0, 0.0), bx(5.0, 0.0, 0.0)];
    assert_eq!(associate(&between, &near_truths, 0.0), [Some(1)]);
    assert_eq!(associate(&[], &truth, 0.0), Vec::<Option<usize>>::new());
}

/// A ground-truth box near `detection` but, as real labels are, not identical to it.
fn offset(detection: BevBox) -> BevBox {
    BevBox {
        x_m: detection.x_m + 0.1,
        y_m: detection.y_m + 0.05,
        yaw_rad: detection.yaw_rad + 0.02,
        ..detection
    }
}

fn label(bbox: BevBox, future: Vec<[f32; 3]>, future_valid: Vec<bool>) -> ActorLabel {
    ActorLabel {
        class: None,
        bbox,
        future,
        future_valid,
    }
}

/// Two detections matching two labels; horizon T = 2.
fn scene(device: &Device) -> (ActorBatch, Vec<Vec<ActorLabel>>) {
    let (a, b) = (bx(0.0, 0.0, 0.0), bx(20.0, 0.0, FRAC_PI_2));
    let detections = [a, b].map(|bbox| Detection {
        batch: 0,
        score: 1.0,
        bbox,
    });
    let actors =
        ActorBatch::from_detections(&detections, 1, ActorLimits::default(), device).unwrap();
    // Label boxes sit slightly off their detections (the targets depend only on the futures).
    let labels = vec![vec![
        label(
            offset(a),
            vec![[1.0, 0.0, 0.0], [2.0, 0.5, 0.1]],
            vec![true, true],
        ),
        // Step 2 unobserved (and NaN, which must not matter).
        label(
            offset(b),
            vec![[20.0, 1.0, FRAC_PI_2], [f32::NAN; 3]],
            vec![true, false],
        ),
    ]];
    (actors, labels)
}

fn config() -> PredictionLossConfig {
    PredictionLossConfig::new().with_horizon_steps(2)
}

fn output(values: Vec<f32>, refine: bool, device: &Device) -> TrajectoryOutput {
    let params = Tensor::<4>::from_data(TensorData::new(values, [1, 2, 2, 5]), device);
    TrajectoryOutput {
        refine: refine.then(|| params.clone()),
        proposal: params,
        attention: vec![],
    }
}

#[test]
fn targets_are_encoded_in_each_detection_frame() {
    let device = default_device();
    let (actors, labels) = scene(&device);
    let targets = PredictionTargets::new(&actors, &labels, &config(), &device).unwrap();
    assert_eq!(targets.associated_count(), 2);
    assert_eq!(targets.assignment, [Some(0), Some(1)]);
    let t: Vec<f32> = targets.targets.into_data().try_into_vec().unwrap();
    let expected = [
        1.0,
        0.0,
        0.0,
        1.0,
        1.0, // A, step 1 (headings near 0 are flip class 1)
        2.0,
        0.5,
        0.2f32.sin(),
        0.2f32.cos(),
        1.0, // A, step 2
        1.0,
        0.0,
        0.0,
        1.0,
        1.0, // B (heading +y): 1 m along +y is 1 m straight ahead
        0.0,
        0.0,
        0.0,
        0.0,
        0.0, // B, step 2: unobserved
    ];
    for (g, e) in t.iter().zip(expected) {
        assert!((g - e).abs() < 1e-5, "{t:?}");
    }
    let w: Vec<f32> = targets.weights.into_data().try_into_vec().unwrap();
    assert_eq!(w, [1.0, 1.0, 1.0, 0.0]);
}

#[test]
fn regression_heading_and_flip_terms_match_hand_values() {
    let device = default_device();
    let (actors, labels) = scene(&device);
    let targets = PredictionTargets::new(&actors, &labels, &config(), &device).unwrap();

    // All-zero outputs: stay at the detection, (sin, cos) = (0, 0), flip logit 0.
    let loss = config()
        .loss(&output(vec![0.0; 20], false, &device), &targets, &actors)
        .unwrap();
    // Trajectory: (1 + 4.25 + 1) / 3 observed steps; heading: (1 + 1 + 1) / 3; flip: ln 2.
    assert!((value(loss.proposal.trajectory.clone()) - 6.25 / 3.0).abs() < 1e-5);
    assert!((value(loss.proposal.heading.clone()) - 1.0).abs() < 1e-5);
    assert!((value(loss.proposal.flip.clone()) - LN_2).abs() < 1e-5);
    assert_eq!(
        value(loss.proposal.collision.clone()),
        0.0,
        "actors 20 m apart do not collide"
    );
    let single = 6.25 / 3.0 + 1.0 + LN_2;
    assert!((value(loss.total) - single).abs() < 1e-5);
    assert!(loss.refine.is_none());

    // Refinement adds its own identical terms; weights scale the heading and flip terms.
    let both = config().with_heading_weight(2.0).with_flip_weight(0.5);
    let loss = both
        .loss(&output(vec![0.0; 20], true, &device), &targets, &actors)
        .unwrap();
    assert!((value(loss.total) - 2.0 * (6.25 / 3.0 + 2.0 + 0.5 * LN_2)).abs() < 1e-4);

    // Exact outputs give zero regression error, and huge flip logits stay finite (stable BCE).
    let mut exact: Vec<f32> = PredictionTargets::new(&actors, &labels, &config(), &device)
        .unwrap()
        .targets
        .into_data()
        .try_into_vec()
        .unwrap();
    for step in exact.chunks_mut(5) {
        step[4] = 100.0; // all observed flip targets are 1: loss ≈ 0
    }
    let loss = config()
        .loss(&output(exact.clone(), false, &device), &targets, &actors)
        .unwrap();
    assert!(value(loss.proposal.trajectory) < 1e-10 && value(loss.proposal.heading) < 1e-10);
    assert!(value(loss.proposal.flip.clone()) < 1e-6);
    for step in exact.chunks_mut(5) {
        step[4] = -100.0; // confidently wrong: 100 per step
    }
    let loss = config()
        .loss(&output(exact, false, &device), &targets, &actors)
        .unwrap();
    assert!((value(loss.proposal.flip) - 100.0).abs() < 1e-3);
}

#[test]
fn collision_loss_pushes_overlapping_forecasts_apart_and_vanishes_when_apart() {
    let device = default_device().autodiff();
    // A at (0, 0) and B at (3, 0), both heading +x, 4 m long: boxes overlap by 1 m.
    // C sits on top of A without a label of its own: it must not count.
    let boxes = [bx(0.0, 0.0, 0.0), bx(3.0, 0.0, 0.0), bx(0.5, 0.0, 0.0)];
    let detections = boxes.map(|bbox| Detection {
        batch: 0,
        score: 1.0,
        bbox,
    });
    let actors =
        ActorBatch::from_detections(&detections, 1, ActorLimits::default(), &device).unwrap();
    let still = vec![[0.0, 0.0, 0.0]; 2];
    let labels = vec![vec![
        label(offset(boxes[0]), still.clone(), vec![true; 2]),
        label(offset(boxes[1]), still.clone(), vec![true; 2]),
    ]];
    let targets = PredictionTargets::new(&actors, &labels, &config(), &device).unwrap();
    assert_eq!(targets.assignment, [Some(0), Some(1), None]);

    // Everyone predicted to stay put (cos 2θ = 1, flip logit 5: heading 0).
    let stay: Vec<f32> = (0..3 * 2).flat_map(|_| [0.0, 0.0, 0.0, 1.0, 5.0]).collect();
    let params =
        Tensor::<4>::from_data(TensorData::new(stay.clone(), [1, 3, 2, 5]), &device).require_grad();
    let out = TrajectoryOutput {
        proposal: params.clone(),
        refine: None,
        attention: vec![],
    };
    let loss = config().loss(&out, &targets, &actors).unwrap();
    // A–B overlap at both steps, 3 m apart: −(3 + 3) / 2 associated detections.
    let collision = loss.proposal.collision.clone();
    assert!((value(collision.clone()) + 3.0).abs() < 1e-4);
    // The gradient moves B forward (+x) and A back: descent separates them.
    let grads = collision.backward();
    let grad: Vec<f32> = params
        .grad(&grads)
        .unwrap()
        .into_data()
        .try_into_vec()
        .unwrap();
    for step in 0..2 {
        assert!(
            (grad[step * 5] - 0.5).abs() < 1e-4,
            "A dx gradient {grad:?}"
        );
        assert!(
            (grad[(2 + step) * 5] + 0.5).abs() < 1e-4,
            "B dx gradient {grad:?}"
        );
        assert_eq!(grad[(4 + step) * 5], 0.0, "C is not associated");
    }

    // B forecast 10 m ahead: no overlap, no collision term.
    let mut apart = stay.clone();
    for step in 0..2 {
        apart[(2 + step) * 5] = 10.0;
    }
    let out = TrajectoryOutput {
        proposal: Tensor::from_data(TensorData::new(apart, [1, 3, 2, 5]), &device),
        refine: None,
        attention: vec![],
    };
    assert_eq!(
        value(
            config()
                .loss(&out, &targets, &actors)
                .unwrap()
                .proposal
                .collision
        ),
        0.0
    );
    // Switched off, even overlapping forecasts cost nothing.
    let out = TrajectoryOutput {
        proposal: Tensor::from_data(TensorData::new(stay, [1, 3, 2, 5]), &device),
        refine: None,
        attention: vec![],
    };
    let off = config()
        .with_collision_loss(false)
        .loss(&out, &targets, &actors)
        .unwrap();
    assert_eq!(value(off.proposal.collision), 0.0);
}

#[test]
fn bad_labels_are_typed_errors() {
    let device = default_device();
    let (actors, labels) = scene(&device);
    let build =
        |labels: &[Vec<ActorLabel>]| PredictionTargets::new(&actors, labels, &config(), &device);
    assert_eq!(
        build(&[]).unwrap_err(),
        PredictionError::LabelBatchMismatch {
            expected: 1,
            got: 0
        }
    );
    let mut short = labels.clone();
    short[0][1].future.pop();
    assert!(matches!(
        build(&short),
        Err(PredictionError::InvalidLabel {
            batch: 0,
            label: 1,
            ..
        })
    ));
    let mut nan = labels.clone();
    nan[0][0].future[1][0] = f32::NAN;
    assert!(matches!(
        build(&nan),
        Err(PredictionError::InvalidLabel {
            batch: 0,
            label: 0,
            ..
        })
    ));
    let mut flat = labels.clone();
    flat[0][0].bbox.width_m = 0.0;
    assert!(matches!(
        build(&flat),
        Err(PredictionError::InvalidLabel { .. })
    ));
    let crowd = vec![labels[0].iter().cycle().take(600).cloned().collect()];
    assert!(matches!(
        build(&crowd),
        Err(PredictionError::InvalidLabel { .. })
    ));
    // Outputs of the wrong horizon are refused, not broadcast.
    let targets = build(&labels).unwrap();
    let wrong = TrajectoryOutput {
        proposal: Tensor::zeros([1, 2, 3, 5], &device),
        refine: None,
        attention: vec![],
    };
    assert!(matches!(
        config().loss(&wrong, &targets, &actors),
        Err(PredictionError::ShapeMismatch { .. })
    ));
}
