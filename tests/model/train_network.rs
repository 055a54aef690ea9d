//! The whole network on simulated frames (Flex CPU backend, tiny configs): labels moved from
//! `map` into `base_link`, forward/backward, the loss falling on a tiny batch, save → load,
//! checkpoint → resume, and the benchmark.

use crate::support;

use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::store::ModuleSnapshot;
use burn::tensor::Device;
use interaction_transformer::bench::BenchConfig;
use interaction_transformer::bev::{BevGeometry, BevTensor, VoxelizerConfig};
use interaction_transformer::dataset::{
    labels_in_base, scene_samples, stack, stack_fused, Example, ExampleBuilder,
};
use interaction_transformer::dataset::{FrameSelection, InteractTrace};
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::model::classification_head::ClassificationHeadConfig;
use interaction_transformer::model::network::{
    ActorSource, InteractionTransformerNet, ModelConfig,
};
use interaction_transformer::model::try_init_seeded;
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::geometry_msgs::{Point, Pose, Quaternion};
use interaction_transformer::ros::msgs::interaction_transformer_msgs::{
    ActorState, GroundTruthActor, GroundTruthActors,
};
use interaction_transformer::sim::{SceneDraw, SimConfig};
use interaction_transformer::train::classifier::{train_classifier, ClassifierOptions};
use interaction_transformer::train::{self, RunOptions, TrainConfig, TrainParams};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use support::tiny::{tiny_camera_model, tiny_model, tiny_perception};

fn scene() -> SimConfig {
    SimConfig {
        warmup_s: 2.0,
        ..SimConfig::default()
    }
    .scene_for_samples(tiny_perception().bev.max_sweeps, 2)
}

/// Two simulated frames of seed 0 through the front end.
fn examples() -> Vec<Example> {
    let builder = ExampleBuilder::new(tiny_perception()).unwrap();
    let started = Instant::now();
    let examples = builder
        .examples(&SceneDraw::fixed(scene()), 0..1, 2, FrameSelection::All)
        .unwrap();
    println!("2 examples in {:.2} s", started.elapsed().as_secs_f64());
    assert_eq!(examples.len(), 2);
    examples
}

fn state(stamp_ns: i64, x: f64, y: f64, yaw: f64) -> ActorState {
    ActorState {
        stamp: Time {
            sec: (stamp_ns / 1_000_000_000) as i32,
            nanosec: (stamp_ns % 1_000_000_000) as u32,
        },
        valid: true,
        x,
        y,
        z: 0.8,
        yaw,
        vx: 0.0,
        vy: 0.0,
    }
}

#[test]
fn map_free_training_frames_are_built_as_the_node_builds_frames_without_a_map() {
    let builder = ExampleBuilder::new(tiny_perception()).unwrap();
    let draw = SceneDraw::fixed(scene());
    let bevs = |b: ExampleBuilder| -> Vec<Vec<f32>> {
        b.examples(&draw, 0..1, 2, FrameSelection::All)
            .unwrap()
            .iter()
            .map(|e| e.bev.to_dense())
            .collect()
    };
    let with_map = bevs(builder.clone());
    let without_map = bevs(builder.clone().without_map());
    assert_ne!(with_map, without_map, "the scene's map shows in its frames");
    assert_eq!(bevs(builder.with_map_free_share(1.0, 7)), without_map);
}

#[test]
fn the_interact_selection_trains_on_exactly_the_frames_around_blocking_events() {
    // 20 s of traffic: seed 9 has a blocking event among its first ten frames, seed 8 none.
    let template = SimConfig::default().scene_for_samples(tiny_perception().bev.max_sweeps, 10);
    let mut trace = InteractTrace::default();
    for sample in scene_samples(&template, 9, 10, false).unwrap() {
        trace.push(&sample.unwrap());
    }
    let kept = trace.kept();
    assert!(
        !kept.is_empty() && kept.len() < 10,
        "seed 9 should keep some but not all of its frames: {kept:?}"
    );
    let builder = ExampleBuilder::new(tiny_perception()).unwrap();
    let all = builder
        .examples(
            &SceneDraw::fixed(template.clone()),
            9..10,
            10,
            FrameSelection::All,
        )
        .unwrap();
    let selected = builder
        .examples(
            &SceneDraw::fixed(template.clone()),
            8..10,
            10,
            FrameSelection::Interact,
        )
        .unwrap();
    let expected: Vec<&Example> = kept.iter().map(|&k| &all[k]).collect();
    assert_eq!(selected.iter().collect::<Vec<_>>(), expected);
}

#[test]
fn labels_move_from_map_into_base_link_at_the_sample_stamp() {
    let stamp_ns = 1_700_000_000_000_000_000;
    // Ego at (100, 50) in map, heading +90°: map +y is base_link +x.
    let map_from_base = Isometry3::from_parts(
        Translation3::new(100.0, 50.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
    );
    let (s, c) = (0.25f64.sin(), 0.25f64.cos()); // actor yaw 0.5 rad in map
    let actor = |num_lidar_points, x: f64, y: f64| GroundTruthActor {
        track_id: 7,
        pose: Pose {
            position: Point { x, y, z: 0.8 },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: s,
                w: c,
            },
        },
        length: 4.5,
        width: 1.9,
        height: 1.6,
        num_lidar_points,
        future: vec![
            state(stamp_ns + 500_000_000, 99.0, 62.0, 0.6),
            // no state at 1.0 s: that waypoint is invalid
            state(stamp_ns + 1_500_000_000, 98.0, 64.0, 0.7),
        ],
        ..Default::default()
    };
    let truth = GroundTruthActors {
        actors: vec![
            actor(12, 98.0, 60.0),
            actor(0, 99.0, 55.0),    // no LiDAR return: dropped
            actor(30, 100.0, 120.0), // 70 m ahead: outside the grid
        ],
        ..Default::default()
    };
    let grid = BevGeometry {
        x_min_m: -40.0,
        x_max_m: 40.0,
        y_min_m: -40.0,
        y_max_m: 40.0,
        resolution_m: 0.5,
    };
    let labels = labels_in_base(&truth, &map_from_base.inverse(), stamp_ns, &grid).unwrap();
    assert_eq!(labels.len(), 1);
    let label = &labels[0];
    // (98, 60) − (100, 50) = (−2, 10) in map axes; rotated by −90°: (10, 2).
    let b = label.bbox;
    assert!(
        (b.x_m - 10.0).abs() < 1e-4 && (b.y_m - 2.0).abs() < 1e-4,
        "{b:?}"
    );
    assert!((b.yaw_rad - (0.5 - std::f32::consts::FRAC_PI_2)).abs() < 1e-5);
    assert_eq!((b.length_m, b.width_m), (4.5, 1.9));
    assert_eq!(
        label.future_valid,
        vec![true, false, true, false, false, false]
    );
    // (99, 62) → (−1, 12) → (12, 1); (98, 64) → (−2, 14) → (14, 2).
    let close = |p: [f32; 3], q: [f32; 3]| p.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-4);
    let quarter = std::f32::consts::FRAC_PI_2;
    assert!(
        close(label.future[0], [12.0, 1.0, 0.6 - quarter]),
        "{:?}",
        label.future
    );
    assert!(
        close(label.future[2], [14.0, 2.0, 0.7 - quarter]),
        "{:?}",
        label.future
    );
}

#[test]
fn simulated_frames_train_end_to_end_and_reload_exactly() {
    let examples = examples();
    let labelled: usize = examples.iter().map(|e| e.labels.len()).sum();
    assert!(labelled >= 2, "the scene has labelled actors: {labelled}");
    let bev_nonzero = examples[0].bev.nonzero_count();
    assert!(
        bev_nonzero > 100,
        "the front end filled the tensor: {bev_nonzero}"
    );

    let device = default_device().autodiff();
    let config = tiny_model(tiny_perception().bev);
    let mut model = try_init_seeded(&device, 1, || config.init(&device)).unwrap();
    let refs: Vec<&Example> = examples.iter().collect();
    let batch = stack(&refs, &model.input_format(), &device).unwrap();
    let mut optimizer = AdamConfig::new().init();
    let (mut losses, started) = (Vec::new(), Instant::now());
    for step in 0..150 {
        let source = if step < 100 {
            ActorSource::GroundTruth
        } else {
            ActorSource::Detections
        };
        let loss = model
            .forward_train(batch.bev.clone(), &batch.labels, source)
            .unwrap();
        losses.push(loss.total.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        model = optimizer.step(3e-3, model, grads);
    }
    let (first, last) = (losses[0], *losses.last().unwrap());
    println!(
        "{} steps in {:.1} s: loss {first:.3} → {last:.4}; every 10th: {:?}",
        losses.len(),
        started.elapsed().as_secs_f64(),
        losses.iter().step_by(10).collect::<Vec<_>>()
    );
    assert!(first / last > 10.0, "{losses:?}");

    // Inference: the overfitted actors come back with six 0.5 s waypoints each; save → load
    // into a fresh model gives identical forecasts.
    let trained = model.valid();
    let flex = default_device();
    let [channels, rows, cols] = trained.input_shape();
    let frame = BevTensor {
        channels,
        rows,
        cols,
        data: examples[0].bev.to_dense(),
    };
    let inference = trained.infer(&frame, &[], &flex).unwrap();
    let actors = &inference.actors;
    assert!(!actors.is_empty());
    for truth in &examples[0].labels {
        let found = actors
            .iter()
            .any(|a| (a.bbox.x_m - truth.bbox.x_m).hypot(a.bbox.y_m - truth.bbox.y_m) < 2.0);
        assert!(found, "{truth:?} not among {} actors", actors.len());
    }
    let waypoints = &actors[0].waypoints;
    assert_eq!(waypoints.len(), 6);
    assert_eq!(waypoints[0].time_s, 0.5);
    assert_eq!(waypoints[5].time_s, 3.0);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("net.bpk");
    trained.clone().save_file(&path).unwrap();
    let fresh = try_init_seeded(&flex, 2, || config.init(&flex)).unwrap();
    assert_ne!(
        fresh.infer(&frame, &[], &flex).unwrap().actors,
        inference.actors
    );
    let loaded = fresh.try_load_file(&path).unwrap();
    assert_eq!(
        loaded.infer(&frame, &[], &flex).unwrap().actors,
        inference.actors
    );

    // A frame of the wrong size is an error, not a panic.
    let short = BevTensor {
        data: vec![0.0; 10],
        ..frame
    };
    assert!(trained.infer(&short, &[], &flex).is_err());
}

fn tiny_train_config(steps: usize) -> TrainConfig {
    let perception = tiny_perception();
    let train = support::tiny::tiny_train(steps, 3, 3);
    TrainConfig::new(tiny_model(perception.bev.clone()), perception, train)
}

#[test]
fn a_resumed_run_continues_at_the_same_step_with_the_same_loss() {
    let flex = default_device();
    let whole_dir = tempfile::tempdir().unwrap();
    let config = tiny_train_config(6);
    let fresh = RunOptions::default();
    let whole = train::run(&config, &flex, whole_dir.path(), fresh).unwrap();
    assert_eq!(whole.steps.len(), 6);
    assert_eq!(whole.next_step, 6);
    assert!(!whole.validations.is_empty(), "one epoch is one step here");
    let saved = TrainConfig::load(&whole_dir.path().join("config.json")).unwrap();
    assert_eq!(saved.train, tiny_train_config(6).train);

    // Stop after 3 steps (a checkpoint), then resume to 6.
    let dir = tempfile::tempdir().unwrap();
    let first_half = RunOptions {
        max_steps: Some(3),
        ..fresh
    };
    let resume = RunOptions {
        resume: true,
        ..fresh
    };
    let part = train::run(&config, &flex, dir.path(), first_half).unwrap();
    let rest = train::run(&config, &flex, dir.path(), resume).unwrap();
    assert_eq!(rest.steps.first().map(|s| s.step), Some(3));
    let straight = support::assert_resumed_losses(&part, &rest, &whole);
    // Step 3 differs from step 0: the checkpoint carried the trained weights, not fresh ones.
    assert!((straight[3] - straight[0]).abs() > 1e-3, "{straight:?}");

    // A missing checkpoint is a typed error.
    let empty = tempfile::tempdir().unwrap();
    assert!(matches!(
        train::run(&config, &flex, empty.path(), resume),
        Err(train::TrainError::Io { .. })
    ));
}

#[test]
fn a_run_from_trained_weights_starts_where_they_left_off_with_a_fresh_schedule() {
    let flex = default_device();
    let trained_dir = tempfile::tempdir().unwrap();
    let config = tiny_train_config(6);
    let trained = train::run(&config, &flex, trained_dir.path(), RunOptions::default()).unwrap();

    let dir = tempfile::tempdir().unwrap();
    let more = tiny_train_config(3);
    let options = RunOptions::default();
    let continued =
        train::run_from_weights(&more, &flex, dir.path(), trained_dir.path(), options).unwrap();
    // Step 0 sees the same batch as the first run's step 0 (same seed), through trained weights.
    let first = |s: &train::TrainSummary| s.steps[0].total;
    assert!(
        first(&continued) < 0.9 * first(&trained),
        "{:?} vs {:?}",
        continued.steps,
        trained.steps
    );
    assert_eq!(continued.steps[0].step, 0, "a fresh schedule");
    assert_eq!(continued.next_step, 3);
    let saved = TrainConfig::load(&dir.path().join("config.json")).unwrap();
    assert_eq!(saved.train, more.train);

    // Weights of another architecture are a typed error that names the file.
    let mut wider = tiny_train_config(3);
    wider.description.model.predictor.d_hidden *= 2;
    let other = tempfile::tempdir().unwrap();
    let err = train::run_from_weights(&wider, &flex, other.path(), trained_dir.path(), options)
        .unwrap_err();
    assert!(
        matches!(&err, train::TrainError::Checkpoint { path, .. } if path.ends_with("model.bpk")),
        "{err}"
    );

    // Weights with a classification head (`itx train-classifier`) start a run too. The head
    // reads the features the run changes, so the new weights leave it out.
    let base = TrainedModel::load(trained_dir.path(), &flex).unwrap();
    let head = ClassificationHeadConfig::new(base.config().model.detector.bev.output_channels);
    let net = base
        .net()
        .clone()
        .with_classifier(head.init(&flex), head)
        .unwrap();
    let with_head = tempfile::tempdir().unwrap();
    let mut described = TrainConfig::of_model(&base).unwrap();
    described.description.model = net.config().clone();
    net.save_file(with_head.path().join("model.bpk")).unwrap();
    described
        .save(&with_head.path().join("config.json"))
        .unwrap();
    let out = tempfile::tempdir().unwrap();
    let from_head =
        train::run_from_weights(&more, &flex, out.path(), with_head.path(), options).unwrap();
    assert!(
        (first(&from_head) - first(&continued)).abs() < 1e-4,
        "the same detector and prediction stage: {:?} vs {:?}",
        from_head.steps,
        continued.steps
    );
    let retrained = TrainedModel::load(out.path(), &flex).unwrap();
    assert!(retrained.config().model.classification.is_none());
}

/// The benchmark of `model` (built for [`tiny_perception`]) on `frames` frames of [`scene`],
/// 5 actors.
fn tiny_bench(model: fn(VoxelizerConfig) -> ModelConfig, frames: usize) -> BenchConfig {
    let perception = tiny_perception();
    let mut config = BenchConfig::new(model(perception.bev.clone()), perception);
    config.frames = frames;
    config.actors = 5;
    config.scene = scene();
    config
}

#[test]
fn the_benchmark_times_every_stage_of_two_frames() {
    let mut config = tiny_bench(tiny_model, 2);
    let report = interaction_transformer::bench::run(&config, &default_device()).unwrap();
    println!("{report}");
    assert_eq!((report.frames, report.actors), (2, 5));
    let stages = [report.voxelize, report.detect, report.prediction];
    for stage in stages {
        assert!(
            stage.p50_ms > 0.0 && stage.p50_ms <= stage.p99_ms,
            "{report}"
        );
    }
    let sum: f64 = stages.iter().map(|s| s.p50_ms).sum();
    assert!(report.frame.p99_ms >= 0.5 * sum, "{report}");
    assert!(report.detector_flops > 0 && report.prediction_flops > 0);
    // Pairwise terms grow with the square of the actor count.
    let predictor = &config.model.predictor;
    let flops = |n| interaction_transformer::bench::prediction_flops(predictor, n);
    assert!(flops(20) > 2 * flops(10));
    config.actors = 0;
    assert!(interaction_transformer::bench::run(&config, &default_device()).is_err());
}

#[test]
fn the_benchmark_fuses_the_scenes_camera_for_a_model_with_an_image_stream() {
    let config = tiny_bench(tiny_camera_model, 1);
    let report = interaction_transformer::bench::run(&config, &default_device()).unwrap();
    println!("{report}");
    assert_eq!(report.cameras_fused, 1, "{report}");
    let detector = &config.model.detector;
    let stream = detector.image.as_ref().unwrap();
    assert_eq!(report.image_flops, detector.image_flops(stream.input_hw()));
    let grid = &config.model.bev.grid;
    assert_eq!(
        report.detector_flops,
        detector.flops([grid.rows(), grid.cols()]) + report.image_flops
    );
}

#[test]
fn shipped_parameter_files_give_train_configs_and_unknown_keys_are_named() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params");
    let compact = TrainConfig::from_file(&root.join("compact.param.yaml")).unwrap();
    // The later stages load the first's weights, so they build the same model; from the third
    // on they weight the box regression differently.
    for (stage, box_weight) in [
        ("compact_finetune", 1.0),
        ("compact_stage3", 3.0),
        ("compact_stage4", 3.0),
        ("compact_stage5", 3.0),
        ("compact_stage6", 3.0),
    ] {
        let mut later = TrainConfig::from_file(&root.join(format!("{stage}.param.yaml"))).unwrap();
        assert_eq!(
            later.description.model.detector.loss.box_weight, box_weight,
            "{stage}"
        );
        later.description.model.detector.loss.box_weight =
            compact.description.model.detector.loss.box_weight;
        let model = |c: &TrainConfig| format!("{:?}", c.description.model);
        assert_eq!(model(&later), model(&compact), "{stage}");
        assert_eq!(
            later.description.perception, compact.description.perception,
            "{stage}"
        );
    }
    let paper = TrainConfig::from_file(&root.join("paper.param.yaml")).unwrap();
    compact.description.model.validate().unwrap();
    paper.description.model.validate().unwrap();
    assert!(
        paper.description.model.detector.image.is_some()
            && compact.description.model.detector.image.is_none()
    );
    assert_eq!(compact.train, TrainParams::default());
    let mut params = interaction_transformer::config::RosParams::default();
    params.set_override("train.stepz:=5").unwrap();
    let err = TrainConfig::from_params(&params).unwrap_err().to_string();
    assert!(err.contains("stepz"), "{err}");
    let mut params = interaction_transformer::config::RosParams::default();
    params.set_override("train.batch_size:=0").unwrap();
    let err = TrainConfig::from_params(&params).unwrap_err().to_string();
    assert!(err.contains("train.batch_size"), "{err}");
    let mut params = interaction_transformer::config::RosParams::default();
    params.set_override("model.box_weight:=-1.0").unwrap();
    let err = TrainConfig::from_params(&params).unwrap_err().to_string();
    assert!(err.contains("box") && err.contains("-1"), "{err}");
    let mut params = interaction_transformer::config::RosParams::default();
    params
        .set_override("model.collision_weight:=-64.0")
        .unwrap();
    let err = TrainConfig::from_params(&params).unwrap_err().to_string();
    assert!(err.contains("collision") && err.contains("-64"), "{err}");
    let mut params = interaction_transformer::config::RosParams::default();
    params.set_override("model.collision_weight:=64.0").unwrap();
    let config = TrainConfig::from_params(&params).unwrap();
    assert_eq!(
        config.description.model.prediction_loss.collision_weight,
        64.0
    );
}

#[test]
fn detections_and_missed_labels_stay_within_the_actor_limit() {
    // An untrained head scores every cell near 0.5, so decoding finds hundreds of boxes; with
    // the labels no box found added, a sample would exceed the limit unless the weakest
    // detections give way.
    let examples = examples();
    let device = Device::flex().autodiff();
    let limit = 4;
    let config = tiny_model(tiny_perception().bev).with_max_actors_per_sample(limit);
    let model = try_init_seeded(&device, 3, || config.init(&device)).unwrap();
    let refs: Vec<&Example> = examples.iter().collect();
    let mut batch = stack(&refs, &model.input_format(), &device).unwrap();
    // More labels than the limit in the first sample: the labels themselves are capped too.
    let extra = batch.labels[0].clone();
    batch.labels[0].extend(extra.iter().cloned().cycle().take(limit + 1));
    let loss = model
        .forward_train(batch.bev, &batch.labels, ActorSource::Detections)
        .expect("within the limit");
    assert!(loss.total.into_scalar::<f32>().is_finite());
}

/// The image stream's weights, by name.
fn image_weights(net: &InteractionTransformerNet) -> Vec<(String, Vec<f32>)> {
    net.collect(None, None, false)
        .into_iter()
        .filter(|t| t.name.contains("detector.image."))
        .map(|t| {
            let values = burn::store::bridge::to_data(&t).unwrap();
            (t.name.clone(), values.try_to_vec::<f32>().unwrap())
        })
        .collect()
}

#[test]
fn the_camera_stream_trains_with_the_network_on_the_simulators_camera() {
    let perception = tiny_perception();
    let config = tiny_camera_model(perception.bev.clone());
    let stream = config.detector.image.clone().unwrap();
    let builder = ExampleBuilder::new(perception)
        .unwrap()
        .with_camera([stream.input_width_px, stream.input_height_px]);
    let examples = builder
        .examples(&SceneDraw::fixed(scene()), 0..1, 2, FrameSelection::All)
        .unwrap();
    let camera = examples[0]
        .camera
        .as_ref()
        .expect("the front camera rendered");
    assert_eq!([camera.image.width, camera.image.height], [64, 48]);
    assert_eq!(
        [camera.intrinsics.width_px(), camera.intrinsics.height_px()],
        [64, 48]
    );

    let device = default_device().autodiff();
    let mut model = try_init_seeded(&device, 4, || config.init(&device)).unwrap();
    let before = image_weights(&model.valid());
    assert!(!before.is_empty());
    let refs: Vec<&Example> = examples.iter().collect();
    let mut optimizer = AdamConfig::new().init();
    let mut losses = Vec::new();
    for _ in 0..30 {
        let (batch, planned) = stack_fused(&refs, &model, &device, |_, _, _| {}).unwrap();
        let planned = planned.expect("both frames' cameras see occupied cells");
        assert_eq!(planned.count(), 2);
        let loss = model
            .forward_train_fused(
                batch.bev,
                &batch.labels,
                ActorSource::GroundTruth,
                Some(planned.batch()),
            )
            .unwrap();
        losses.push(loss.total.clone().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        model = optimizer.step(3e-3, model, grads);
    }
    println!(
        "losses every 5th: {:?}",
        losses.iter().step_by(5).collect::<Vec<_>>()
    );
    assert!(losses[0] / losses[29] > 2.0, "{losses:?}");
    let after = image_weights(&model.valid());
    let moved = before
        .iter()
        .zip(&after)
        .filter(|(b, a)| b.1 != a.1)
        .count();
    assert!(
        moved * 10 >= before.len() * 9,
        "the loss reached the image stream: {moved} of {} tensors changed",
        before.len()
    );

    // Every camera dropped: the batch trains LiDAR + map only.
    let (_, none) = stack_fused(&refs, &model, &device, |_, _, camera| *camera = None).unwrap();
    assert!(none.is_none());
}

#[test]
fn trained_lidar_weights_move_under_a_new_camera_stream_unchanged() {
    let device = default_device();
    let perception = tiny_perception();
    let lidar_config = tiny_model(perception.bev.clone());
    let lidar = try_init_seeded(&device, 6, || lidar_config.init(&device)).unwrap();
    let camera_config = tiny_camera_model(perception.bev.clone());
    let fresh = try_init_seeded(&device, 7, || camera_config.init(&device)).unwrap();
    let moved = fresh.clone().with_lidar_weights_of(lidar.clone()).unwrap();
    assert!(moved.has_image_stream());
    let examples = examples();
    let [channels, rows, cols] = lidar.input_shape();
    let frame = BevTensor {
        channels,
        rows,
        cols,
        data: examples[0].bev.to_dense(),
    };
    let features = |net: &InteractionTransformerNet| {
        let found = net.detect_frame(&frame, &[], &device).unwrap();
        found.features.into_data().try_to_vec::<f32>().unwrap()
    };
    assert_eq!(
        features(&moved),
        features(&lidar),
        "without a camera, the LiDAR net"
    );
    assert_ne!(features(&fresh), features(&lidar));
    // Other widths cannot be moved over.
    let mut wider = tiny_model(perception.bev);
    wider.detector.head_hidden_channels *= 2;
    let other = try_init_seeded(&device, 6, || wider.init(&device)).unwrap();
    assert!(fresh.with_lidar_weights_of(other).is_err());
}

#[test]
fn itx_train_adds_a_camera_stream_to_trained_lidar_weights() {
    let flex = default_device();
    let lidar_dir = tempfile::tempdir().unwrap();
    train::run(
        &tiny_train_config(2),
        &flex,
        lidar_dir.path(),
        RunOptions::default(),
    )
    .unwrap();

    let perception = tiny_perception();
    let mut params = support::tiny::tiny_train(2, 1, 2);
    params.augment.camera_dropout = 0.5;
    params.augment.camera_jitter_deg = 1.0;
    let config = TrainConfig::new(
        tiny_camera_model(perception.bev.clone()),
        perception,
        params,
    );
    let dir = tempfile::tempdir().unwrap();
    let summary = train::run_from_weights(
        &config,
        &flex,
        dir.path(),
        lidar_dir.path(),
        RunOptions::default(),
    )
    .unwrap();
    assert_eq!(summary.steps.len(), 2);
    assert!(
        summary.steps.iter().all(|s| s.total.is_finite()),
        "{:?}",
        summary.steps
    );
    let trained = TrainedModel::load(dir.path(), &flex).unwrap();
    assert!(trained.inference_net().has_image_stream());

    // A classification head trains on the fused features (`itx train-classifier`) and the
    // model keeps its image stream.
    let options = ClassifierOptions {
        train_scenes: 4,
        val_scenes: 1,
        frames_per_scene: 2,
        steps: 3,
        ..ClassifierOptions::default()
    };
    let headed = tempfile::tempdir().unwrap();
    let report = train_classifier(&trained, &options, headed.path(), false).unwrap();
    assert!(report.final_loss.is_finite(), "{report}");
    let with_head = TrainedModel::load(headed.path(), &flex).unwrap();
    assert!(with_head.inference_net().has_image_stream());
    assert!(with_head.config().model.classification.is_some());
}
