//! Training the prediction stage for real: a tiny model overfits a tiny batch, a trained
//! model survives a save → load round trip bit for bit, and sigmoid attention learns to give
//! an actor far from everyone (weight ≈ 0) nothing to attend to.

use crate::support::actors::car_detection;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use interaction_transformer::bev::BevGeometry;
use interaction_transformer::boxes::BevBox;
use interaction_transformer::inference::default_device;
use interaction_transformer::model::prediction::{
    ActorBatch, ActorLimits, FeatureGrid, InteractionConfig, InteractionTransformerConfig,
    PredictionLossConfig, PredictionTargets, PredictorConfig, RelativeFrame, SecondStageConfig,
    TrajectoryPredictor,
};
use interaction_transformer::model::{try_init_seeded, ActorLabel, Detection};
use rand::{rngs::StdRng, Rng, SeedableRng};

const D_F: usize = 8;
const STEP_S: f32 = 0.5;

/// A label moving at `velocity_mps` (forward, left in the detection's frame) while turning
/// at `yaw_rate_rps`. Its box sits slightly off the detection, as a real label's would.
fn label_for(
    detection: &Detection,
    [forward_mps, left_mps]: [f32; 2],
    yaw_rate_rps: f32,
    steps: usize,
) -> ActorLabel {
    let b = detection.bbox;
    let (s, c) = b.yaw_rad.sin_cos();
    let future = (1..=steps)
        .map(|t| {
            let time_s = t as f32 * STEP_S;
            let (ahead_m, left_m) = (forward_mps * time_s, left_mps * time_s);
            [
                b.x_m + c * ahead_m - s * left_m,
                b.y_m + s * ahead_m + c * left_m,
                b.yaw_rad + yaw_rate_rps * time_s,
            ]
        })
        .collect();
    let bbox = BevBox {
        x_m: b.x_m + 0.1,
        y_m: b.y_m - 0.05,
        yaw_rad: b.yaw_rad + 0.01,
        ..b
    };
    ActorLabel {
        class: None,
        bbox,
        future,
        future_valid: vec![true; steps],
    }
}

fn grid() -> FeatureGrid {
    let geometry = BevGeometry {
        x_min_m: -16.0,
        x_max_m: 16.0,
        y_min_m: -16.0,
        y_max_m: 16.0,
        resolution_m: 1.0,
    };
    FeatureGrid {
        geometry,
        stride: 4,
    } // 8 × 8 feature cells of 4 m
}

fn random_tensor<const D: usize>(
    shape: [usize; D],
    rng: &mut StdRng,
    device: &Device,
) -> Tensor<D> {
    let values: Vec<f32> = (0..shape.iter().product())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

fn tiny_paper_model() -> PredictorConfig {
    let transformer = InteractionTransformerConfig::new(D_F)
        .with_d_key(8)
        .with_d_hidden(16);
    PredictorConfig::new(D_F)
        .with_d_hidden(32)
        .with_second_stage(Some(SecondStageConfig::new(
            InteractionConfig::Transformer(transformer),
        )))
}

/// Two samples (three actors and two), each driving at its own speed and yaw rate.
fn tiny_batch(device: &Device) -> (ActorBatch, Vec<Vec<ActorLabel>>) {
    let detections = [
        car_detection(0, -8.0, -8.0, 0.3),
        car_detection(0, 6.0, -2.0, 1.8),
        car_detection(0, -4.0, 9.0, -0.5),
        car_detection(1, 0.0, 0.0, 2.5),
        car_detection(1, 9.0, 9.0, -2.0),
    ];
    let motion = [(4.0, 0.1), (2.0, -0.2), (6.0, 0.0), (3.0, 0.3), (1.0, 0.0)];
    let mut labels = vec![Vec::new(), Vec::new()];
    for (d, (speed, rate)) in detections.iter().zip(motion) {
        labels[d.batch].push(label_for(d, [speed, 0.0], rate, 6));
    }
    let actors =
        ActorBatch::from_detections(&detections, 2, ActorLimits::default(), device).unwrap();
    (actors, labels)
}

#[test]
fn a_tiny_model_overfits_a_tiny_batch() {
    let device = default_device().autodiff();
    let mut rng = StdRng::seed_from_u64(2);
    let feature_map = random_tensor([2, D_F, 8, 8], &mut rng, &device);
    let (actors, labels) = tiny_batch(&device);
    let loss_config = PredictionLossConfig::new();
    let targets = PredictionTargets::new(&actors, &labels, &loss_config, &device).unwrap();
    assert_eq!(targets.associated_count(), 5);

    let mut model = try_init_seeded(&device, 1, || tiny_paper_model().init(&device)).unwrap();
    let mut optim = AdamConfig::new().init();
    let mut losses = Vec::new();
    for _ in 0..250 {
        let out = model
            .forward(feature_map.clone(), &grid(), &actors)
            .unwrap();
        let loss = loss_config.loss(&out, &targets, &actors).unwrap();
        losses.push(loss.total.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        model = optim.step(5e-3, model, grads);
    }
    let (first, last) = (losses[0], *losses.last().unwrap());
    assert!(
        last.is_finite() && last < first / 10.0,
        "loss {first} → {last}"
    );

    // The forecast decodes close to the labels in base_link.
    let out = model
        .valid()
        .forward(feature_map.valid(), &grid(), &actors)
        .unwrap();
    let trajectories = out.trajectories(&actors).unwrap();
    let truth: Vec<&ActorLabel> = labels.iter().flatten().collect();
    let order = [0usize, 1, 2, 3, 4];
    let worst_m = order
        .iter()
        .flat_map(|&k| trajectories[k].iter().zip(&truth[k].future))
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f32::max);
    assert!(
        worst_m < 1.5,
        "worst waypoint error {worst_m} m (loss {first} → {last})"
    );
}

#[test]
fn save_then_load_gives_identical_outputs() {
    let device = default_device();
    let mut rng = StdRng::seed_from_u64(4);
    let feature_map = random_tensor([2, D_F, 8, 8], &mut rng, &device);
    let (actors, _) = tiny_batch(&device);
    let model = try_init_seeded(&device, 3, || tiny_paper_model().init(&device)).unwrap();
    let before = model
        .forward(feature_map.clone(), &grid(), &actors)
        .unwrap();

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("predictor.bpk");
    model.save_file(&path).unwrap();
    let fresh: TrajectoryPredictor =
        try_init_seeded(&device, 99, || tiny_paper_model().init(&device)).unwrap();
    let fresh_out = fresh
        .forward(feature_map.clone(), &grid(), &actors)
        .unwrap();
    let loaded = fresh.load_file(&path);
    let after = loaded.forward(feature_map, &grid(), &actors).unwrap();

    let values = |t: &Tensor<4>| -> Vec<f32> { t.clone().into_data().try_into_vec().unwrap() };
    assert_eq!(values(&before.proposal), values(&after.proposal));
    assert_eq!(
        values(before.refine.as_ref().unwrap()),
        values(after.refine.as_ref().unwrap())
    );
    assert_ne!(
        values(&before.proposal),
        values(&fresh_out.proposal),
        "a fresh init differs"
    );
}

/// One training scene: a pair of actors 5 m apart and a third actor 60–80 m away. Each of the
/// pair moves with a velocity set by two features of the other (two numbers, more than one
/// attention weight can carry, so they must flow through the values); the far actor drives
/// straight at 2 m/s. Attending across the gap only adds noise.
fn interaction_scene(
    batch: usize,
    rng: &mut StdRng,
) -> (Vec<Detection>, Vec<[f32; D_F]>, Vec<[f32; 2]>) {
    let (x, y, heading) = (
        rng.random_range(-10.0..10.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(-3.1..3.1f32),
    );
    let (s, c) = heading.sin_cos();
    let far_bearing: f32 = rng.random_range(-3.1..3.1);
    let far_range: f32 = rng.random_range(60.0..80.0);
    let detections = vec![
        car_detection(batch, x, y, heading),
        car_detection(
            batch,
            x + 5.0 * c,
            y + 5.0 * s,
            heading + rng.random_range(-0.2..0.2),
        ),
        car_detection(
            batch,
            x + far_range * far_bearing.cos(),
            y + far_range * far_bearing.sin(),
            rng.random_range(-3.1..3.1),
        ),
    ];
    // The far actor's features are loud (× 3), so any attention across the gap costs.
    let features: Vec<[f32; D_F]> = (0..3)
        .map(|k| {
            std::array::from_fn(|_| rng.random_range(-1.0..1.0) * if k == 2 { 3.0 } else { 1.0 })
        })
        .collect();
    let velocity = |leader: &[f32; D_F]| [2.0 + 2.0 * leader[0], 1.5 * leader[1]];
    let velocities = vec![velocity(&features[1]), velocity(&features[0]), [2.0, 0.0]];
    (detections, features, velocities)
}

fn interaction_batch(
    scenes: usize,
    rng: &mut StdRng,
    device: &Device,
) -> (ActorBatch, Tensor<3>, Vec<Vec<ActorLabel>>) {
    let (mut detections, mut features, mut labels) = (Vec::new(), Vec::new(), Vec::new());
    for b in 0..scenes {
        let (d, f, velocities) = interaction_scene(b, rng);
        labels.push(
            d.iter()
                .zip(&velocities)
                .map(|(d, &v)| label_for(d, v, 0.0, 2))
                .collect(),
        );
        detections.extend(d);
        features.extend(f.into_iter().flatten());
    }
    let actors =
        ActorBatch::from_detections(&detections, scenes, ActorLimits::default(), device).unwrap();
    let features = Tensor::from_data(TensorData::new(features, [scenes, 3, D_F]), device);
    (actors, features, labels)
}

/// Mean attention weight of (far actor → pair, pair → far actor) and (within the pair).
fn far_and_near_attention(
    model: &TrajectoryPredictor,
    actors: &ActorBatch,
    features: Tensor<3>,
) -> (f32, f32) {
    let out = model.forward_features(features, actors).unwrap();
    let weights: Vec<f32> = out.attention[0].clone().into_data().try_into_vec().unwrap();
    let (mut far, mut near) = (Vec::new(), Vec::new());
    for w in weights.chunks(9) {
        far.extend([w[2 * 3], w[2 * 3 + 1], w[2], w[3 + 2]]);
        near.extend([w[1], w[3]]);
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    (mean(&far), mean(&near))
}

/// Trains a one-pass Transformer with the given relative embedding on fresh interaction
/// scenes; returns the (far, near) attention before and after.
fn train_interaction_model(frame: RelativeFrame) -> ((f32, f32), (f32, f32)) {
    let device = default_device().autodiff();
    let mut rng = StdRng::seed_from_u64(22);
    let transformer = InteractionTransformerConfig::new(D_F)
        .with_d_key(8)
        .with_d_hidden(32)
        .with_relative_frame(frame);
    let config = PredictorConfig::new(D_F)
        .with_horizon_steps(2)
        .with_d_hidden(32)
        .with_second_stage(Some(
            SecondStageConfig::new(InteractionConfig::Transformer(transformer))
                .with_recurrent(false)
                .with_refine(false),
        ));
    let mut model = try_init_seeded(&device, 21, || config.init(&device)).unwrap();
    let loss_config = PredictionLossConfig::new()
        .with_horizon_steps(2)
        .with_collision_loss(false);
    let (test_actors, test_features, _) = interaction_batch(64, &mut rng, &device);
    let before = far_and_near_attention(&model, &test_actors, test_features.clone());
    let mut optim = AdamConfig::new().init();
    // Fresh scenes every step, so the model cannot memorise targets from its own features.
    for _ in 0..300 {
        let (actors, features, labels) = interaction_batch(32, &mut rng, &device);
        let targets = PredictionTargets::new(&actors, &labels, &loss_config, &device).unwrap();
        let out = model.forward_features(features, &actors).unwrap();
        let loss = loss_config.loss(&out, &targets, &actors).unwrap();
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        model = optim.step(1e-2, model, grads);
    }
    (
        before,
        far_and_near_attention(&model, &test_actors, test_features),
    )
}

#[test]
fn sigmoid_attention_of_an_isolated_actor_falls_to_zero_with_training() {
    let ((far_before, _), (far, near)) = train_interaction_model(RelativeFrame::Actor);
    assert!(
        far_before > 0.2,
        "untrained sigmoid attention is ≈ 0.5, got {far_before}"
    );
    assert!(
        far < 0.02,
        "far-actor attention {far} (before training {far_before}, near {near})"
    );
    assert!(
        near > 0.5,
        "the interacting pair must keep attending to each other: {near} (far {far})"
    );

    // A model blind to geometry (no relative embedding) cannot single the far actor out.
    let (_, (blind_far, blind_near)) = train_interaction_model(RelativeFrame::None);
    assert!(
        blind_far > 0.1,
        "without geometry far attention fell to {blind_far} (near {blind_near})"
    );
}
