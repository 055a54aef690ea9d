//! The detector half of the model (paper §III-B, §III-E) on the Flex CPU backend: block shapes,
//! the box and heading parameterization, decoding and oriented NMS, targets, losses.

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use crate::support::actors::label;
use burn::tensor::{Device, Tensor, TensorData};
use interaction_transformer::bev::BevGeometry;
use interaction_transformer::boxes::BevBox;
use interaction_transformer::inference::default_device;
use interaction_transformer::model::bev_backbone::{BevBackboneConfig, InceptionBlockConfig};
use interaction_transformer::model::detection::{
    decode_box, decode_yaw, encode_box, encode_yaw, vote_box, wrap_angle_rad, DecodeError,
};
use interaction_transformer::model::detection_head::DetectionHeadConfig;
use interaction_transformer::model::detection_loss::{
    bce_with_logits, sum_of_largest, DetectionLossConfig,
};
use interaction_transformer::model::detection_targets::{TargetConfig, TargetError};
use interaction_transformer::model::image_stream::ImageStreamConfig;
use interaction_transformer::model::{
    decode_detections, oriented_nms, DecodeConfig, Detection, DetectionTargets, DetectorConfig,
};

fn values(t: Tensor<1>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 data")
}

fn scalar(t: Tensor<1>) -> f32 {
    values(t)[0]
}

/// An 8 m × 8 m grid at 0.5 m: 16 × 16 cells.
fn grid_8m() -> BevGeometry {
    BevGeometry {
        x_min_m: 0.0,
        x_max_m: 8.0,
        y_min_m: 0.0,
        y_max_m: 8.0,
        resolution_m: 0.5,
    }
}

#[test]
fn every_block_has_the_documented_output_shape() {
    let device = default_device();
    let block = InceptionBlockConfig::new(6).init(&device);
    assert_eq!(
        block.forward(Tensor::zeros([2, 6, 5, 7], &device)).dims(),
        [2, 6, 5, 7]
    );

    let backbone = BevBackboneConfig::new(4, 8, 2, vec![8, 16, 24], vec![1, 2, 1], 4, 12);
    let features = backbone
        .init(&device)
        .forward(Tensor::ones([2, 4, 32, 48], &device));
    assert_eq!(features.dims(), [2, 12, 8, 12]);
    // Output at the stem's own stride, fusing all three stages.
    let fine = BevBackboneConfig::new(4, 8, 2, vec![8, 16, 24], vec![1, 1, 1], 2, 6);
    let out = fine
        .init(&device)
        .forward(Tensor::ones([1, 4, 16, 16], &device));
    assert_eq!(out.dims(), [1, 6, 8, 8]);

    let image = ImageStreamConfig::new()
        .with_base_width(4)
        .with_output_channels(10)
        .init(&device);
    let rgb = Tensor::ones([3, 3, 64, 96], &device);
    let levels = image.resnet().forward(rgb.clone());
    let dims: Vec<[usize; 4]> = levels.iter().map(|l| l.dims()).collect();
    assert_eq!(
        dims,
        [[3, 4, 16, 24], [3, 8, 8, 12], [3, 16, 4, 6], [3, 32, 2, 3]]
    );
    assert_eq!(image.forward(rgb).dims(), [3, 10, 16, 24]);

    let head = DetectionHeadConfig::new(12, 16)
        .with_hidden_layers(2)
        .init(&device);
    let out = head.forward(features);
    assert_eq!(out.dims(), [2, 8, 8, 12]);
    // The score starts at the 1 % prior: without hidden layers, zero features give the bias.
    let linear = DetectionHeadConfig::new(12, 16)
        .with_hidden_layers(0)
        .init(&device);
    let zeros = linear.forward(Tensor::zeros([1, 12, 2, 2], &device));
    let score = zeros.narrow(1, 0, 1).reshape([4]);
    for logit in values(score) {
        assert!((logit - (0.01f32 / 0.99).ln()).abs() < 1e-5, "{logit}");
    }

    let detector = DetectorConfig::new(backbone, 16)
        .init(&device)
        .expect("valid");
    let out = detector.forward(Tensor::ones([2, 4, 32, 48], &device), None);
    assert_eq!(out.features.dims(), [2, 12, 8, 12]);
    assert_eq!(out.head.dims(), [2, 8, 8, 12]);
    assert_eq!(detector.output_stride(), 4);
}

#[test]
fn invalid_configs_are_typed_errors() {
    let device = default_device();
    let good = BevBackboneConfig::new(4, 8, 2, vec![8, 16], vec![1, 1], 4, 8);
    let mut no_stage_at_stride = good.clone();
    no_stage_at_stride.output_stride = 8;
    let mut mismatched = good.clone();
    mismatched.stage_blocks = vec![1];
    for bev in [no_stage_at_stride, mismatched] {
        assert!(DetectorConfig::new(bev, 8).init(&device).is_err());
    }
    let no_head = DetectorConfig::new(good.clone(), 0);
    assert!(no_head.validate().is_err());
    let mut bad_fusion = DetectorConfig::new(good, 8).with_image(Some(ImageStreamConfig::new()));
    bad_fusion.fusion_neighbours = 0;
    assert!(bad_fusion.validate().is_err());
}

#[test]
fn flops_of_the_presets() {
    let compact = DetectorConfig::compact(42);
    let flops = compact.flops([256, 256]);
    println!(
        "compact BEV backbone + head on [42, 256, 256]: {:.3} GFLOP",
        flops as f64 * 1e-9
    );
    assert!(flops > 1_000_000_000 && flops < 2_500_000_000, "{flops}");
    assert_eq!(compact.image_flops([480, 640]), 0);

    let paper = DetectorConfig::paper(82);
    let bev = paper.flops([640, 640]);
    let image = paper.image_flops([480, 640]);
    println!(
        "paper BEV backbone + fusion + head on [82, 640, 640]: {:.1} GFLOP; image stream on \
         480 × 640: {:.1} GFLOP",
        bev as f64 * 1e-9,
        image as f64 * 1e-9
    );
    assert!(bev > 10 * flops);
    // ResNet-18 convolutions at 224 × 224 are 1.8 G multiply–adds (3.6 GFLOP); the FPN adds.
    let resnet_224 = ImageStreamConfig::new()
        .with_output_channels(1)
        .flops([224, 224]);
    assert!(
        (3.5e9..3.8e9).contains(&(resnet_224 as f64)),
        "{resnet_224}"
    );
}

#[test]
fn heading_round_trips_all_around_the_circle() {
    let mut yaws: Vec<f32> = (0..20_000)
        .map(|i| -PI + (i as f32 + 0.5) * (2.0 * PI / 20_000.0))
        .collect();
    yaws.extend([
        0.0,
        PI,
        -PI,
        FRAC_PI_2,
        -FRAC_PI_2,
        FRAC_PI_4,
        -FRAC_PI_4,
        3.0 * FRAC_PI_4,
        -3.0 * FRAC_PI_4,
        2.5 * PI,
        -7.0,
    ]);
    for yaw in yaws {
        let (s, c, flip) = encode_yaw(yaw);
        let decoded = decode_yaw(s, c, flip);
        assert!(decoded > -PI && decoded <= PI, "{yaw} → {decoded}");
        let error = wrap_angle_rad(decoded - yaw).abs();
        assert!(error < 1e-4, "{yaw} → {decoded}");
        // The other class gives the flipped heading.
        let flipped = wrap_angle_rad(decode_yaw(s, c, !flip) - yaw - PI).abs();
        assert!(flipped < 1e-4, "{yaw} flipped → {flipped}");
    }
    // cls_θ = 1 on (−π/4, 3π/4].
    for (yaw, class) in [
        (0.0, true),
        (FRAC_PI_2, true),
        (0.7, true),
        (2.3, true),
        (-0.7, true),
        (2.4, false),
        (PI, false),
        (-FRAC_PI_2, false),
        (-0.9, false),
    ] {
        assert_eq!(encode_yaw(yaw).2, class, "{yaw}");
    }
}

#[test]
fn boxes_round_trip_through_the_head_parameters() {
    for (i, yaw) in [-3.0f32, -2.0, -0.5, 0.0, 0.9, 1.6, 2.5, PI]
        .into_iter()
        .enumerate()
    {
        let bbox = BevBox::new(10.0 + i as f32, -3.0, 4.5, 1.9, yaw);
        let centre = (10.3, -2.2);
        let params = encode_box(&bbox, centre);
        assert!((params[0] - (bbox.x_m - 10.3)).abs() < 1e-6);
        assert!((params[1] + 0.8).abs() < 1e-6);
        assert!((params[2] - 1.9f32.ln()).abs() < 1e-6);
        assert!((params[3] - 4.5f32.ln()).abs() < 1e-6);
        // The flip target 0/1 decodes as a logit (0 → class 0, 1 → class 1).
        let decoded = decode_box(params, centre);
        assert!((decoded.x_m - bbox.x_m).abs() < 1e-5 && (decoded.y_m - bbox.y_m).abs() < 1e-5);
        assert!((decoded.length_m - 4.5).abs() < 1e-5 && (decoded.width_m - 1.9).abs() < 1e-5);
        assert!(
            wrap_angle_rad(decoded.yaw_rad - yaw).abs() < 1e-5,
            "{yaw} {decoded:?}"
        );
    }
    // A diverged log size is clamped, not infinite.
    let huge = decode_box([0.0, 0.0, 80.0, -80.0, 0.0, 1.0, 1.0], (0.0, 0.0));
    assert!(huge.width_m.is_finite() && huge.width_m < 60.0 && huge.length_m > 0.0);
}

fn det(batch: usize, score: f32, bbox: BevBox) -> Detection {
    Detection { batch, score, bbox }
}

#[test]
fn oriented_nms_on_hand_built_boxes() {
    // No two boxes share a collinear edge: `BevBox::iou` gives 0 for such pairs (a clipping
    // degeneracy in boxes.rs, reported).
    let a = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0);
    // Shifted (0.5, 0.1) m: overlap 3.5 × 1.9, IoU 0.71 → the lower score goes.
    let a_dup = BevBox::new(0.5, 0.1, 4.0, 2.0, 0.0);
    // Overlap 0.2 × 1.9 m: IoU 0.024 ≤ 0.05, kept; overlap 0.5 × 1.9 m: IoU 0.063, suppressed.
    let light_overlap = BevBox::new(3.8, 0.1, 2.0, 4.0, FRAC_PI_2);
    let over_threshold = BevBox::new(-3.5, 0.1, 4.0, 2.0, PI);
    let far = BevBox::new(30.0, 30.0, 4.0, 2.0, 1.0);
    let iou = |b: &BevBox, overlap: f32| (a.iou(b) - overlap / (16.0 - overlap)).abs() < 1e-4;
    assert!(iou(&a_dup, 6.65) && iou(&light_overlap, 0.38) && iou(&over_threshold, 0.95));
    let input = vec![
        det(0, 0.6, a_dup),
        det(0, 0.3, light_overlap),
        det(1, 0.2, a_dup), // another sample: never suppressed by sample 0
        det(0, 0.9, a),
        det(0, 0.4, over_threshold),
        det(0, 0.1, far),
    ];
    let kept = oriented_nms(input, 0.05);
    let summary: Vec<(usize, f32)> = kept.iter().map(|d| (d.batch, d.score)).collect();
    assert_eq!(summary, [(0, 0.9), (0, 0.3), (0, 0.1), (1, 0.2)]);
    assert_eq!(kept[0].bbox, a);
    // A looser threshold keeps the moderate overlap too.
    let kept = oriented_nms(
        vec![
            det(0, 0.9, a),
            det(0, 0.4, over_threshold),
            det(0, 0.8, a_dup),
        ],
        0.1,
    );
    assert_eq!(kept.len(), 2);
    assert_eq!(kept[1].score, 0.4);
}

#[test]
fn box_voting_averages_the_overlapping_candidates_by_score() {
    let winner = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.1);
    // The same vehicle 0.4 m ahead, longer, its heading read from the other end and 0.2 rad off.
    let ahead = BevBox::new(0.4, 0.0, 4.4, 2.0, wrap_angle_rad(0.3 - PI));
    let beside = BevBox::new(0.0, 3.0, 4.0, 2.0, 0.1); // no overlap: no vote
    assert!(ahead.iou(&winner) > 0.5 && beside.iou(&winner) == 0.0);
    let candidates = [det(0, 0.8, winner), det(0, 0.2, ahead), det(0, 0.5, beside)];

    let voted = vote_box(&winner, &candidates, 0.3);
    assert!((voted.x_m - 0.08).abs() < 1e-5 && voted.y_m.abs() < 1e-6);
    let length_m = (0.8 * 4.0f32.ln() + 0.2 * 4.4f32.ln()).exp();
    assert!((voted.length_m - length_m).abs() < 1e-5 && (voted.width_m - 2.0).abs() < 1e-5);
    // Headings average as (sin 2θ, cos 2θ): 2θ is 0.2 for the winner and 0.6 for the voter.
    let yaw_rad = 0.5
        * (0.8 * 0.2f32.sin() + 0.2 * 0.6f32.sin()).atan2(0.8 * 0.2f32.cos() + 0.2 * 0.6f32.cos());
    assert!((voted.yaw_rad - yaw_rad).abs() < 1e-5, "{voted:?}");
    // The winner's direction picks the half circle.
    let reversed = BevBox {
        yaw_rad: wrap_angle_rad(0.1 + PI),
        ..winner
    };
    let voted_reversed = vote_box(&reversed, &[det(0, 0.8, reversed), det(0, 0.2, ahead)], 0.3);
    assert!(wrap_angle_rad(voted_reversed.yaw_rad - yaw_rad - PI).abs() < 1e-5);

    // A threshold above the voter's IoU leaves the winner alone.
    let alone = vote_box(&winner, &candidates, 0.99);
    assert!((alone.x_m - winner.x_m).abs() < 1e-6 && (alone.length_m - 4.0).abs() < 1e-5);
    assert!((alone.yaw_rad - winner.yaw_rad).abs() < 1e-5);
}

/// Head output `[2, 8, 4, 4]` with every score at −10 and the given cells set.
fn head_output(cells: &[(usize, usize, usize, f32, [f32; 7])], device: &Device) -> Tensor<4> {
    let mut data = vec![0.0f32; 2 * 8 * 16];
    let at = |b: usize, ch: usize, r: usize, c: usize| ((b * 8 + ch) * 4 + r) * 4 + c;
    for b in 0..2 {
        for cell in 0..16 {
            data[at(b, 0, cell / 4, cell % 4)] = -10.0;
        }
    }
    for &(b, r, c, logit, params) in cells {
        data[at(b, 0, r, c)] = logit;
        for (k, v) in params.into_iter().enumerate() {
            data[at(b, 1 + k, r, c)] = v;
        }
    }
    Tensor::from_data(TensorData::new(data, [2, 8, 4, 4]), device)
}

#[test]
fn decoding_thresholds_offsets_and_suppresses() {
    let device = default_device();
    let grid = grid_8m(); // stride 4 → 4 × 4 cells of 2 m, centres at 1, 3, 5, 7 m
    let target = BevBox::new(3.3, 4.6, 4.0, 2.0, 0.5);
    let flipped = BevBox::new(1.2, 0.9, 3.0, 1.5, 2.8);
    let head = head_output(
        &[
            (0, 1, 2, 2.0, encode_box(&target, (3.0, 5.0))),
            // A near duplicate (0.2 m off, IoU 0.82). Exactly coincident boxes are not used:
            // `BevBox::iou` returns 0 for some of them (a clipping degeneracy in boxes.rs).
            (
                0,
                1,
                3,
                1.0,
                encode_box(&BevBox::new(3.5, 4.6, 4.0, 2.0, 0.5), (3.0, 7.0)),
            ),
            (
                0,
                3,
                0,
                -3.0,
                encode_box(&BevBox::new(7.0, 1.0, 4.0, 2.0, 0.0), (7.0, 1.0)),
            ), // 0.047
            (1, 0, 0, 0.0, encode_box(&flipped, (1.0, 1.0))),
        ],
        &device,
    );
    let plain_nms = DecodeConfig::new().with_vote_iou_threshold(None);
    let detections = decode_detections(head.clone(), &grid, 4, &plain_nms).unwrap();
    assert_eq!(detections.len(), 2, "{detections:?}");
    let (first, second) = (detections[0], detections[1]);
    assert_eq!((first.batch, second.batch), (0, 1));
    assert!((first.score - 1.0 / (1.0 + (-2.0f32).exp())).abs() < 1e-6);
    assert!((second.score - 0.5).abs() < 1e-6);
    for (got, want) in [(first.bbox, target), (second.bbox, flipped)] {
        assert!((got.x_m - want.x_m).abs() < 1e-5 && (got.y_m - want.y_m).abs() < 1e-5);
        assert!((got.length_m - want.length_m).abs() < 1e-5);
        assert!((got.width_m - want.width_m).abs() < 1e-5);
        assert!(wrap_angle_rad(got.yaw_rad - want.yaw_rad).abs() < 1e-5);
    }

    // By default the suppressed duplicate votes: x is the score-weighted mean of 3.3 and 3.5.
    let voted = decode_detections(head.clone(), &grid, 4, &DecodeConfig::new()).unwrap();
    let (s_first, s_dup) = (first.score, 1.0 / (1.0 + (-1.0f32).exp()));
    let x_m = (s_first * 3.3 + s_dup * 3.5) / (s_first + s_dup);
    assert_eq!(voted.len(), 2);
    assert!((voted[0].bbox.x_m - x_m).abs() < 1e-5, "{voted:?}");
    assert!((voted[0].bbox.y_m - 4.6).abs() < 1e-5);
    assert!(
        (voted[1].bbox.x_m - flipped.x_m).abs() < 1e-5,
        "a lone box stays where it is"
    );

    // Without NMS the duplicate survives; a candidate cap of 1 keeps only the best per sample.
    let no_nms = plain_nms.clone().with_nms_iou_threshold(1.0);
    assert_eq!(
        decode_detections(head.clone(), &grid, 4, &no_nms)
            .unwrap()
            .len(),
        3
    );
    let capped = no_nms.clone().with_max_candidates(1);
    let best = decode_detections(head.clone(), &grid, 4, &capped).unwrap();
    assert_eq!(best.iter().map(|d| d.score).collect::<Vec<_>>().len(), 2);
    assert!((best[0].score - first.score).abs() < 1e-6);
    // A lower threshold lets the 0.047 box through.
    let low = DecodeConfig::new().with_score_threshold(0.04);
    assert_eq!(
        decode_detections(head.clone(), &grid, 4, &low)
            .unwrap()
            .len(),
        3
    );

    assert_eq!(
        decode_detections(head.clone().narrow(1, 0, 7), &grid, 4, &DecodeConfig::new()),
        Err(DecodeError::Channels { channels: 7 })
    );
    assert!(matches!(
        decode_detections(head, &grid, 2, &DecodeConfig::new()),
        Err(DecodeError::GridMismatch { .. })
    ));
}

#[test]
fn boxes_pulled_together_by_the_vote_are_suppressed_again() {
    // Two boxes 0.1 m apart, both kept by NMS, and a weaker candidate between them that
    // overlaps each by IoU 0.31 and so votes for both: A moves to y 2.43 m and B to 3.62 m,
    // IoU 0.26. The second NMS drops B; A keeps its voted place.
    let device = default_device();
    let (a, between, b) = (
        BevBox::new(3.0, 2.0, 4.0, 2.0, 0.0),
        BevBox::new(3.0, 3.05, 4.0, 2.0, 0.0),
        BevBox::new(3.0, 4.1, 4.0, 2.0, 0.0),
    );
    let head = head_output(
        &[
            (0, 1, 0, 2.0, encode_box(&a, (3.0, 1.0))),
            (0, 1, 1, 0.5, encode_box(&between, (3.0, 3.0))),
            (0, 1, 2, 1.0, encode_box(&b, (3.0, 5.0))),
        ],
        &device,
    );
    let plain_nms = DecodeConfig::new().with_vote_iou_threshold(None);
    let plain = decode_detections(head.clone(), &grid_8m(), 4, &plain_nms).unwrap();
    assert_eq!(plain.len(), 2, "{plain:?}");

    let voted = decode_detections(head, &grid_8m(), 4, &DecodeConfig::new()).unwrap();
    assert_eq!(voted.len(), 1, "{voted:?}");
    let score = |logit: f32| 1.0 / (1.0 + (-logit).exp());
    let (s_a, s_between) = (score(2.0), score(0.5));
    let y_m = (s_a * 2.0 + s_between * 3.05) / (s_a + s_between);
    assert!((voted[0].bbox.y_m - y_m).abs() < 1e-4, "{voted:?}");
}

#[test]
fn nan_head_outputs_decode_to_nothing() {
    let device = default_device();
    let nan = [f32::NAN; 7];
    let head = head_output(
        &[(0, 0, 0, f32::NAN, [0.0; 7]), (0, 1, 1, 3.0, nan)],
        &device,
    );
    let detections = decode_detections(head, &grid_8m(), 4, &DecodeConfig::new()).unwrap();
    assert!(detections.is_empty(), "{detections:?}");
}

#[test]
fn targets_of_a_hand_built_scene() {
    // 8 × 8 m at 0.5 m, stride 2: 8 × 8 feature cells of 1 m, centres at 0.5, 1.5, … m.
    let grid = grid_8m();
    let a = BevBox::new(2.0, 2.0, 4.0, 2.0, 0.3);
    let b = BevBox::new(3.3, 2.0, 3.0, 1.5, -2.0);
    let labels = vec![vec![label(a), label(b)], vec![]];
    let targets = DetectionTargets::build(&labels, &grid, 2, &TargetConfig::new()).unwrap();
    // A: the four cells around (2, 2) at 0.71 m. B: (3.5, 1.5) and (3.5, 2.5) at 0.54 m;
    // (2.5, 1.5) and (2.5, 2.5) are 0.94 m from B but 0.71 m from A, so they stay A's.
    let a_cells = [(1, 1), (1, 2), (2, 1), (2, 2)];
    let b_cells = [(3, 1), (3, 2)];
    assert_eq!(targets.positive_count(), 6);
    for r in 0..8 {
        for c in 0..8 {
            let expected = a_cells.contains(&(r, c)) || b_cells.contains(&(r, c));
            assert_eq!(targets.is_positive(0, r, c), expected, "cell ({r}, {c})");
            assert!(!targets.is_positive(1, r, c));
        }
    }
    let t = targets.box_target(0, 3, 1); // centre (3.5, 1.5) → B
    let (s, c, flip) = encode_yaw(-2.0);
    let expected = [
        -0.2,
        0.5,
        1.5f32.ln(),
        3.0f32.ln(),
        s,
        c,
        f32::from(u8::from(flip)),
    ];
    for (got, want) in t.iter().zip(expected) {
        assert!((got - want).abs() < 1e-5, "{t:?} vs {expected:?}");
    }
    let t = targets.box_target(0, 2, 2); // centre (2.5, 2.5) → A
    assert!((t[0] + 0.5).abs() < 1e-6 && (t[1] + 0.5).abs() < 1e-6);
    assert!((t[3] - 4.0f32.ln()).abs() < 1e-6);
    assert_eq!(targets.box_target(0, 6, 6), [0.0; 7]);

    let tensors = targets.to_tensors(&default_device());
    assert_eq!(tensors.positive.dims(), [2, 1, 8, 8]);
    assert_eq!(tensors.boxes.dims(), [2, 7, 8, 8]);
    assert_eq!(tensors.positives, 6);
    assert_eq!(scalar(tensors.positive.sum()), 6.0);

    let bad = vec![vec![label(BevBox::new(f32::NAN, 0.0, 4.0, 2.0, 0.0))]];
    assert!(matches!(
        DetectionTargets::build(&bad, &grid, 2, &TargetConfig::new()),
        Err(TargetError::BadBox {
            sample: 0,
            label: 0,
            ..
        })
    ));
    let flat = vec![vec![label(BevBox::new(1.0, 1.0, 4.0, 0.0, 0.0))]];
    assert!(DetectionTargets::build(&flat, &grid, 2, &TargetConfig::new()).is_err());
    assert_eq!(
        DetectionTargets::build(
            &labels,
            &grid,
            2,
            &TargetConfig::new().with_positive_radius_m(0.0)
        ),
        Err(TargetError::Radius(0.0))
    );
    assert!(matches!(
        DetectionTargets::build(&labels, &grid, 3, &TargetConfig::new()),
        Err(TargetError::Stride { stride: 3, .. })
    ));
    let crowd = vec![vec![label(a); 5000]];
    assert!(matches!(
        DetectionTargets::build(&crowd, &grid, 2, &TargetConfig::new()),
        Err(TargetError::TooManyLabels { count: 5000, .. })
    ));
}

#[test]
fn bce_and_hard_negative_mining_by_hand() {
    let device = default_device();
    let logits = Tensor::<1>::from_floats([0.0, 2.0, -3.0, 100.0, -100.0, -100.0], &device);
    let targets = Tensor::<1>::from_floats([1.0, 0.0, 1.0, 1.0, 0.0, 1.0], &device);
    let expected = [
        2f32.ln(),
        2.0 + (-2f32).exp().ln_1p(),
        3.0 + (-3f32).exp().ln_1p(),
        0.0,
        0.0,
        100.0,
    ];
    for (got, want) in values(bce_with_logits(logits, targets))
        .iter()
        .zip(expected)
    {
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    }

    let losses = Tensor::<1>::from_floats([0.1, 5.0, 2.0, 3.0, 0.5], &device);
    assert_eq!(scalar(sum_of_largest(losses.clone(), 2)), 8.0);
    assert_eq!(scalar(sum_of_largest(losses.clone(), 0)), 0.0);
    assert_eq!(scalar(sum_of_largest(losses, 9)), 10.6);

    // The gradient reaches exactly the kept negatives.
    let device = device.autodiff();
    let losses = Tensor::<1>::from_floats([0.1, 5.0, 2.0, 3.0, 0.5], &device).require_grad();
    let grads = sum_of_largest(losses.clone(), 2).backward();
    let grad = losses.grad(&grads).expect("gradient");
    assert_eq!(values(grad), [0.0, 1.0, 0.0, 1.0, 0.0]);
}

#[test]
fn detection_loss_on_a_hand_computed_case() {
    let device = default_device();
    // One sample, 1 × 4 cells; cell 0 is positive.
    let grid = BevGeometry {
        x_min_m: 0.0,
        x_max_m: 1.0,
        y_min_m: 0.0,
        y_max_m: 4.0,
        resolution_m: 1.0,
    };
    let gt = BevBox::new(0.7, 0.4, 4.0, 2.0, 0.0); // cell 0 centre (0.5, 0.5): dx 0.2, dy −0.1
    let targets = DetectionTargets::build(
        &[vec![label(gt)]],
        &grid,
        1,
        &TargetConfig::new().with_positive_radius_m(0.5),
    )
    .unwrap();
    assert_eq!(targets.positive_count(), 1);
    let tensors = targets.to_tensors(&device);
    // Channels × cells: scores 0 (positive), 1, −1, 3; box of cell 0 = (0, 0, 1, 1, 0, 0);
    // flip logit 0 (target 1: θ = 0 lies in (−π/4, 3π/4]).
    #[rustfmt::skip]
    let head = [
        0.0, 1.0, -1.0, 3.0,
        0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
        1.0, 0.0, 0.0, 0.0,
        1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
    ];
    let head = Tensor::from_data(TensorData::new(head.to_vec(), [1, 8, 1, 4]), &device);
    let config = DetectionLossConfig::new()
        .with_negative_ratio(1.0)
        .with_min_negatives(1)
        .with_box_weight(2.0);
    let loss = config.loss(head.clone(), &tensors);
    let bce = |x: f32, t: f32| x.max(0.0) - x * t + (-x.abs()).exp().ln_1p();
    // Hard negative: the logit-3 cell; the others are ignored.
    let classification = bce(0.0, 1.0) + bce(3.0, 0.0);
    let box_l2 = 0.2f32.powi(2)
        + 0.1f32.powi(2)
        + (1.0 - 2f32.ln()).powi(2)
        + (1.0 - 4f32.ln()).powi(2)
        + 0.0 // sin 0
        + 1.0; // cos 0 = 1, predicted 0
    let flip = 2f32.ln();
    assert!((scalar(loss.classification) - classification).abs() < 1e-5);
    assert!((scalar(loss.box_regression) - box_l2).abs() < 1e-5);
    assert!((scalar(loss.orientation_flip) - flip).abs() < 1e-5);
    assert!((scalar(loss.total) - (classification + 2.0 * box_l2 + flip)).abs() < 1e-4);

    // Smooth ℓ1 at β = 0.5: the 0.2 and 0.1 offsets are quadratic (e² / 2β), the rest linear.
    let huber = |e: f32| {
        let e = e.abs();
        if e < 0.5 {
            e * e
        } else {
            e - 0.25
        }
    };
    let box_smooth_l1 =
        huber(0.2) + huber(0.1) + huber(1.0 - 2f32.ln()) + huber(1.0 - 4f32.ln()) + huber(1.0);
    let smooth = config.clone().with_box_smooth_l1_beta(Some(0.5));
    let loss = smooth.loss(head.clone(), &tensors);
    assert!((scalar(loss.box_regression) - box_smooth_l1).abs() < 1e-5);

    // Ratio 2 keeps the two hardest negatives (logits 3 and 1).
    let loss = config.with_negative_ratio(2.0).loss(head, &tensors);
    let classification = bce(0.0, 1.0) + bce(3.0, 0.0) + bce(1.0, 0.0);
    assert!((scalar(loss.classification) - classification).abs() < 1e-5);
    assert_eq!(DetectionLossConfig::new().negatives_kept(10, 20), 20);
    assert_eq!(DetectionLossConfig::new().negatives_kept(0, 100), 16);
    assert_eq!(DetectionLossConfig::new().negatives_kept(10, 1000), 30);
}
