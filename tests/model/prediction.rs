//! The prediction stage through its public API: every ablation switch builds and gives the
//! documented shapes, the actor-frame model is invariant to moving the whole scene (and the
//! global-frame one is not), padding changes nothing, and bad input is a typed error.

use crate::support::actors::car_detection;
use burn::tensor::{Device, Tensor, TensorData};
use interaction_transformer::bev::BevGeometry;

use interaction_transformer::inference::default_device;
use interaction_transformer::model::prediction::{
    ActorBatch, ActorLimits, AttentionNormalization, ConvSocialPoolConfig, FeatureGrid,
    InteractionConfig, InteractionTransformerConfig, PredictionError, PredictorConfig,
    RelativeEmbeddingConfig, RelativeFrame, ResBlockConfig, SecondStageConfig, SocialPoolConfig,
};
use interaction_transformer::model::{init_seeded, try_init_seeded, Detection};
use rand::{rngs::StdRng, Rng, SeedableRng};

const D_F: usize = 8;
const T: usize = 6;

fn random(shape: [usize; 3], seed: u64, device: &Device) -> Tensor<3> {
    let mut rng = StdRng::seed_from_u64(seed);
    let values: Vec<f32> = (0..shape.iter().product())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec().unwrap()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

fn transformer(frame: RelativeFrame) -> InteractionConfig {
    InteractionConfig::Transformer(
        InteractionTransformerConfig::new(D_F)
            .with_d_key(8)
            .with_d_hidden(16)
            .with_relative_frame(frame),
    )
}

fn two_stage(interaction: InteractionConfig, recurrent: bool, refine: bool) -> PredictorConfig {
    PredictorConfig::new(D_F)
        .with_d_hidden(16)
        .with_second_stage(Some(
            SecondStageConfig::new(interaction)
                .with_recurrent(recurrent)
                .with_refine(refine),
        ))
}

/// A 16 m × 16 m grid at 0.5 m, stride 2: an 8 × 8 feature map.
fn grid() -> FeatureGrid {
    let geometry = BevGeometry {
        x_min_m: -8.0,
        x_max_m: 8.0,
        y_min_m: -8.0,
        y_max_m: 8.0,
        resolution_m: 0.5,
    };
    FeatureGrid {
        geometry,
        stride: 2,
    }
}

#[test]
fn every_ablation_gives_the_documented_shapes() {
    let device = default_device();
    let detections = [
        car_detection(0, 1.0, 2.0, 0.3),
        car_detection(1, -3.0, 0.5, 2.0),
        car_detection(1, 4.0, -4.0, -1.0),
        car_detection(1, 0.0, 6.0, 0.0),
    ];
    let actors =
        ActorBatch::from_detections(&detections, 2, ActorLimits::default(), &device).unwrap();
    let feature_map = Tensor::<4>::from_data(
        TensorData::new(
            (0..2 * D_F * 64)
                .map(|k| (k % 13) as f32 * 0.1)
                .collect::<Vec<f32>>(),
            [2, D_F, 8, 8],
        ),
        &device,
    );
    let independent = InteractionConfig::Independent(ResBlockConfig::new(D_F, 16));
    let social = InteractionConfig::SocialPool(SocialPoolConfig::new(D_F).with_d_hidden(16));
    let conv_social =
        InteractionConfig::ConvSocialPool(ConvSocialPoolConfig::new(D_F).with_d_conv(4));
    let softmax = InteractionConfig::Transformer(
        InteractionTransformerConfig::new(D_F).with_normalization(AttentionNormalization::Softmax),
    );
    // (config, has refine, attention passes)
    let cases = [
        (PredictorConfig::new(D_F), false, 0),
        (two_stage(independent, false, false), false, 0),
        (
            two_stage(transformer(RelativeFrame::Actor), false, false),
            false,
            1,
        ),
        (
            two_stage(transformer(RelativeFrame::Actor), true, false),
            false,
            T,
        ),
        (
            two_stage(transformer(RelativeFrame::Actor), true, true),
            true,
            T + 1,
        ),
        (
            two_stage(transformer(RelativeFrame::None), true, true),
            true,
            T + 1,
        ),
        (
            two_stage(transformer(RelativeFrame::Global), true, true),
            true,
            T + 1,
        ),
        (two_stage(softmax, true, true), true, T + 1),
        (two_stage(social, true, true), true, T + 1),
        (two_stage(conv_social, true, true), true, 0),
        (PredictorConfig::paper(D_F), true, T + 1),
    ];
    for (config, has_refine, passes) in cases {
        let model = try_init_seeded(&device, 0, || config.init(&device)).unwrap();
        let out = model
            .forward(feature_map.clone(), &grid(), &actors)
            .unwrap();
        assert_eq!(out.proposal.dims(), [2, 3, T, 5], "{config:?}");
        assert_eq!(
            out.refine.as_ref().map(|r| r.dims()),
            has_refine.then_some([2, 3, T, 5])
        );
        assert_eq!(out.attention.len(), passes, "{config:?}");
        for a in &out.attention {
            assert_eq!(a.dims(), [2, 3, 3]);
        }
        let trajectories = out.trajectories(&actors).unwrap();
        assert_eq!(trajectories.len(), detections.len());
        assert!(trajectories
            .iter()
            .all(|t| t.len() == T && t.iter().flatten().all(|v| v.is_finite())));
    }
}

#[test]
fn bad_configs_and_shapes_are_typed_errors() {
    let device = default_device();
    let reject =
        |c: PredictorConfig| matches!(c.init(&device), Err(PredictionError::InvalidConfig(_)));
    assert!(
        reject(two_stage(transformer(RelativeFrame::Actor), false, true)),
        "refine needs recurrence"
    );
    assert!(reject(PredictorConfig::new(D_F).with_horizon_steps(0)));
    assert!(reject(PredictorConfig::new(D_F).with_horizon_steps(10_000)));
    assert!(reject(
        PredictorConfig::paper(D_F + 1).with_second_stage(PredictorConfig::paper(D_F).second_stage)
    ));
    let even_grid =
        InteractionConfig::ConvSocialPool(ConvSocialPoolConfig::new(D_F).with_grid_cells(4));
    assert!(reject(two_stage(even_grid, true, true)));
    let no_radius =
        InteractionConfig::SocialPool(SocialPoolConfig::new(D_F).with_radius_m(f32::NAN));
    assert!(reject(two_stage(no_radius, true, true)));

    let model = try_init_seeded(&device, 0, || PredictorConfig::paper(D_F).init(&device)).unwrap();
    let actors = ActorBatch::from_detections(
        &[car_detection(0, 0.0, 0.0, 0.0)],
        1,
        ActorLimits::default(),
        &device,
    )
    .unwrap();
    let wrong_channels = Tensor::<4>::zeros([1, D_F + 1, 8, 8], &device);
    assert!(matches!(
        model.forward(wrong_channels, &grid(), &actors),
        Err(PredictionError::ShapeMismatch { .. })
    ));
    let wrong_batch = Tensor::<4>::zeros([2, D_F, 8, 8], &device);
    assert!(matches!(
        model.forward(wrong_batch, &grid(), &actors),
        Err(PredictionError::ShapeMismatch { .. })
    ));
    let wrong_actors = Tensor::<3>::zeros([1, 2, D_F], &device);
    assert!(matches!(
        model.forward_features(wrong_actors, &actors),
        Err(PredictionError::ShapeMismatch { .. })
    ));
}

/// Four actors in general position (no neighbour exactly on another's axis).
const SCENE: [(f32, f32, f32); 4] = [
    (3.0, 1.0, 0.2),
    (10.0, 4.0, 1.0),
    (-6.0, 8.0, -2.0),
    (2.0, -9.0, 2.8),
];

fn moved_scene(angle_rad: f32, shift_m: (f32, f32)) -> Vec<Detection> {
    let (s, c) = angle_rad.sin_cos();
    SCENE
        .iter()
        .map(|&(x, y, yaw)| {
            car_detection(
                0,
                c * x - s * y + shift_m.0,
                s * x + c * y + shift_m.1,
                yaw + angle_rad,
            )
        })
        .collect()
}

#[test]
fn actor_frame_model_is_invariant_to_moving_the_scene_and_global_frame_is_not() {
    let device = default_device();
    let (angle, shift) = (0.7, (12.0, -5.0));
    let batch = |d: &[Detection]| {
        ActorBatch::from_detections(d, 1, ActorLimits::default(), &device).unwrap()
    };
    let (original, moved) = (
        batch(&moved_scene(0.0, (0.0, 0.0))),
        batch(&moved_scene(angle, shift)),
    );
    // The same sensed features for each actor in both scenes.
    let features = random([1, 4, D_F], 3, &device);

    for frame in [RelativeFrame::Actor, RelativeFrame::Global] {
        let embedding = init_seeded(&device, 11, || {
            RelativeEmbeddingConfig::new()
                .with_actor_frame(frame == RelativeFrame::Actor)
                .init(&device)
        });
        let r = |a: &ActorBatch| to_vec(embedding.forward(a.poses(), a.sizes()));
        let r_diff = max_abs_diff(&r(&original), &r(&moved));

        let model = try_init_seeded(&device, 5, || {
            two_stage(transformer(frame), true, true).init(&device)
        })
        .unwrap();
        let run = |a: &ActorBatch| model.forward_features(features.clone(), a).unwrap();
        let (out, out_moved) = (run(&original), run(&moved));
        let proposal_diff = max_abs_diff(
            &to_vec(out.proposal.clone()),
            &to_vec(out_moved.proposal.clone()),
        );
        let refine_diff = max_abs_diff(
            &to_vec(out.refine.clone().unwrap()),
            &to_vec(out_moved.refine.clone().unwrap()),
        );
        match frame {
            RelativeFrame::Actor => {
                assert!(r_diff < 1e-4, "actor-frame embedding changed by {r_diff}");
                assert!(
                    proposal_diff < 1e-4 && refine_diff < 1e-4,
                    "{proposal_diff} {refine_diff}"
                );
                // Decoded in base_link, the forecasts move with the scene.
                let (s, c) = f32::sin_cos(angle);
                let before = out.trajectories(&original).unwrap();
                let after = out_moved.trajectories(&moved).unwrap();
                for (b, a) in before.iter().flatten().zip(after.iter().flatten()) {
                    let expected = [c * b[0] - s * b[1] + shift.0, s * b[0] + c * b[1] + shift.1];
                    assert!((a[0] - expected[0]).abs() < 1e-3 && (a[1] - expected[1]).abs() < 1e-3);
                    let yaw_error = (a[2] - b[2] - angle).sin().abs();
                    assert!(yaw_error < 1e-3, "{a:?} vs {b:?}");
                }
            }
            _ => {
                assert!(
                    r_diff > 1e-2,
                    "global-frame embedding should change, changed by {r_diff}"
                );
                assert!(
                    refine_diff > 1e-3,
                    "global-frame forecasts should change, changed by {refine_diff}"
                );
            }
        }
    }
}

#[test]
fn padded_slots_do_not_change_real_actors_through_the_recurrent_loop() {
    let device = default_device();
    let model = try_init_seeded(&device, 0, || PredictorConfig::paper(D_F).init(&device)).unwrap();
    let scene = moved_scene(0.0, (0.0, 0.0));
    let alone =
        ActorBatch::from_detections(&scene[..2], 1, ActorLimits::default(), &device).unwrap();
    let features = random([1, 2, D_F], 9, &device);
    let out_alone = model.forward_features(features.clone(), &alone).unwrap();

    // Sample 0 = the same two actors, padded to the four of sample 1; padded rows are noise.
    let mut detections = scene[..2].to_vec();
    detections.extend(scene.iter().map(|d| Detection { batch: 1, ..*d }));
    let batch =
        ActorBatch::from_detections(&detections, 2, ActorLimits::default(), &device).unwrap();
    let padding_noise = random([1, 2, D_F], 10, &device) * 50.0;
    let batched_features = Tensor::cat(
        vec![
            Tensor::cat(vec![features, padding_noise], 1),
            random([1, 4, D_F], 12, &device),
        ],
        0,
    );
    let out = model.forward_features(batched_features, &batch).unwrap();
    for (full, lone) in [
        (out.proposal, out_alone.proposal.clone()),
        (out.refine.unwrap(), out_alone.refine.clone().unwrap()),
    ] {
        let real = to_vec(full.narrow(0, 0, 1).narrow(1, 0, 2));
        assert!(max_abs_diff(&real, &to_vec(lone)) < 1e-5);
    }
    let trajectories = out_alone.trajectories(&alone).unwrap();
    assert_eq!(trajectories.len(), 2);
}
