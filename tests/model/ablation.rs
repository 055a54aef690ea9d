//! The ablation protocol on tiny configs (Flex CPU backend): a base model trained with
//! `train::run`, its detector frozen and cached, every variant of the paper's tables trained a
//! step on it, checkpoints resumed, the folders loaded like any model, and the variants scored
//! and tabulated.

use crate::support;

use std::path::Path;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use interaction_transformer::ablation::{
    self, AblationError, AblationEval, AblationOptions, PaperTable, TrainData, Variant,
};
use interaction_transformer::dataset::FrameSelection;
use interaction_transformer::dataset::{stack, Example, ExampleBuilder};
use interaction_transformer::evaluation::{
    evaluate_shared_detector, evaluate_split, EvalError, SplitEval,
};
use interaction_transformer::inference::TrainedModel;
use interaction_transformer::metrics::EvalConfig;
use interaction_transformer::model::network::{ActorSource, InteractionTransformerNet};
use interaction_transformer::model::prediction::PredictorConfig;
use interaction_transformer::sim::{SceneDraw, SimConfig, Split};
use interaction_transformer::train::{
    self, checkpoint_step, FrozenDetector, RunOptions, TrainConfig, TrainParams,
};
use support::tiny::{tiny_model, tiny_perception};

/// Base settings: 4 steps, ground-truth boxes for the first 2, two one-frame scenes.
fn tiny_train() -> TrainParams {
    support::tiny::tiny_train(4, 2, 2)
}

/// A base model trained end to end for a few steps into `dir`, loaded back.
fn trained_base(dir: &Path) -> TrainedModel {
    trained_base_keeping(dir, None)
}

/// [`trained_base`], keeping detections down to `score_threshold` (a few steps leave every
/// score near the head's 0.01 prior).
fn trained_base_keeping(dir: &Path, score_threshold: Option<f32>) -> TrainedModel {
    let perception = tiny_perception();
    let mut config = TrainConfig::new(tiny_model(perception.bev.clone()), perception, tiny_train());
    if let Some(threshold) = score_threshold {
        config.description.model.detector.decode.score_threshold = threshold;
    }
    train::run(&config, &Device::flex(), dir, RunOptions::default()).unwrap();
    TrainedModel::load(dir, &Device::flex()).unwrap()
}

fn example() -> Example {
    let scene = SimConfig {
        warmup_s: 2.0,
        ..SimConfig::default()
    }
    .scene_for_samples(tiny_perception().bev.max_sweeps, 1);
    let builder = ExampleBuilder::new(tiny_perception()).unwrap();
    builder
        .examples(&SceneDraw::fixed(scene), 0..1, 1, FrameSelection::All)
        .unwrap()
        .remove(0)
}

/// Feature map and head of `net` on `example`, as raw bits.
fn detector_bits(net: &InteractionTransformerNet, example: &Example) -> Vec<u32> {
    let device = Device::flex();
    let batch = stack(&[example], &net.input_format(), &device).unwrap();
    let (output, _) = net.detect(batch.bev).unwrap();
    let mut bits = Vec::new();
    for t in [output.features, output.head] {
        let values: Vec<f32> = t.into_data().try_into_vec().unwrap();
        bits.extend(values.iter().map(|v| v.to_bits()));
    }
    bits
}

/// The recipe `model` was trained with.
fn recipe(model: &TrainedModel) -> TrainConfig {
    TrainConfig::of_model(model).unwrap()
}

fn frozen_settings(base: &TrainedModel, steps: usize) -> TrainParams {
    ablation::settings(&recipe(base).train, steps, TrainData::default())
}

#[test]
fn a_frozen_detector_stays_bit_identical_through_end_to_end_steps() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(dir.path());
    let example = example();
    let before = detector_bits(base.net(), &example);
    let train_device = Device::flex().autodiff();
    let variant = Variant::find("two_stage").unwrap();
    let config = &base.config().model;

    // The whole L_total (detection term included) backpropagated for three Adam steps: only
    // the freeze keeps the detector (weights and batch-norm statistics) where it was.
    let steps = |freeze: bool| {
        let mut net = base
            .net()
            .clone()
            .fork(&train_device)
            .with_predictor(
                variant.predictor(&config.predictor),
                variant.prediction_loss(&config.prediction_loss, None),
                &train_device,
            )
            .unwrap();
        if freeze {
            net = net.freeze_detector();
        }
        let mut optimizer = AdamConfig::new().init();
        let batch = stack(&[&example], &net.input_format(), &train_device).unwrap();
        let mut losses = Vec::new();
        for _ in 0..3 {
            let loss = net
                .forward_train(batch.bev.clone(), &batch.labels, ActorSource::GroundTruth)
                .unwrap();
            losses.push(loss.prediction.total.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(loss.total.backward(), &net);
            net = optimizer.step(1e-2, net, grads);
        }
        (net.valid(), losses)
    };
    let (frozen, losses) = steps(true);
    assert_eq!(detector_bits(&frozen, &example), before);
    assert_ne!(
        losses[0], losses[2],
        "the new predictor trained: {losses:?}"
    );
    let (unfrozen, _) = steps(false);
    assert_ne!(
        detector_bits(&unfrozen, &example),
        before,
        "without the freeze the same steps move the detector"
    );
}

#[test]
fn every_variant_builds_and_trains_a_step_on_the_frozen_detector_and_loads() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(&dir.path().join("base"));
    let example = example();
    let frozen = FrozenDetector::new(&base, frozen_settings(&base, 4)).unwrap();
    // 3 examples of 16 × 8 × 8 features.
    assert_eq!(frozen.cache_bytes(), 3 * 16 * 8 * 8 * 4);
    let one_step = RunOptions {
        max_steps: Some(1),
        ..RunOptions::default()
    };
    let model = &base.config().model;
    let mut predictors = Vec::new();
    for variant in ablation::VARIANTS {
        let folder = dir.path().join(variant.name);
        let predictor = variant.predictor(&model.predictor);
        predictor.validate().unwrap();
        let summary = frozen
            .train(
                predictor.clone(),
                variant.prediction_loss(&model.prediction_loss, None),
                &folder,
                one_step,
            )
            .unwrap_or_else(|e| panic!("{}: {e}", variant.name));
        assert_eq!(summary.steps.len(), 1, "{}", variant.name);
        assert!(summary.steps[0].prediction.is_finite() && summary.steps[0].prediction > 0.0);
        assert_eq!(checkpoint_step(&folder).unwrap(), Some(1));

        let loaded = TrainedModel::load(&folder, &Device::flex()).unwrap();
        let saved = &loaded.config().model;
        assert_eq!(format!("{:?}", saved.predictor), format!("{predictor:?}"));
        assert_eq!(saved.prediction_loss.collision_loss, variant.collision_loss);
        assert_eq!(saved.detector.bev, model.detector.bev);
        assert_eq!(recipe(&loaded).train, *frozen.settings());
        assert_eq!(
            detector_bits(loaded.net(), &example),
            detector_bits(base.net(), &example),
            "{}: detector changed",
            variant.name
        );
        predictors.push(format!("{predictor:?}|{}", variant.collision_loss));
    }
    predictors.sort();
    predictors.dedup();
    assert_eq!(
        predictors.len(),
        ablation::VARIANTS.len(),
        "two variants train the same thing"
    );
}

#[test]
fn fine_tuning_starts_from_the_base_prediction_stage_under_the_new_loss_and_keeps_the_detector() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(&dir.path().join("base"));
    let settings = frozen_settings(&base, 2);
    let frozen = FrozenDetector::new(&base, settings.clone()).unwrap();
    let loss = base
        .config()
        .model
        .prediction_loss
        .clone()
        .with_collision_weight(64.0);
    let out = dir.path().join("fine_tuned");
    let summary = frozen
        .fine_tune(loss.clone(), &out, RunOptions::default())
        .unwrap();
    assert_eq!(summary.steps.len(), 2);

    // Step 0 (ground-truth actors) sees both training frames with the base's own weights:
    // its loss is the base net's prediction loss on them under the weight of 64.
    let config = TrainConfig::new(
        base.config().model.clone(),
        base.config().perception.clone(),
        settings,
    );
    let seeds = Split::Train.seeds().start..Split::Train.seeds().start + 2;
    let frames = ExampleBuilder::new(config.description.perception.clone())
        .unwrap()
        .examples(&config.validation_scenes(1), seeds, 1, FrameSelection::All)
        .unwrap();
    let refs: Vec<&Example> = frames.iter().collect();
    let batch = stack(&refs, &base.net().input_format(), &Device::flex()).unwrap();
    let loss_of = |net: InteractionTransformerNet| {
        net.forward_train(batch.bev.clone(), &batch.labels, ActorSource::GroundTruth)
            .unwrap()
            .prediction
            .total
            .into_scalar::<f32>()
    };
    let expected = loss_of(base.net().clone().with_prediction_loss(loss).unwrap());
    let first = summary.steps[0].prediction;
    assert!(
        (first - expected).abs() <= 1e-4 * expected.abs(),
        "first step {first}, the base's loss {expected}"
    );
    assert_ne!(
        expected,
        loss_of(base.net().clone()),
        "the weight of 64 changes the loss on these frames"
    );

    let tuned = TrainedModel::load(&out, &Device::flex()).unwrap();
    assert_eq!(tuned.config().model.prediction_loss.collision_weight, 64.0);
    assert_eq!(
        format!("{:?}", tuned.config().model.predictor),
        format!("{:?}", base.config().model.predictor)
    );
    let example = example();
    assert_eq!(
        detector_bits(tuned.net(), &example),
        detector_bits(base.net(), &example)
    );
    assert_ne!(
        loss_of(tuned.net().clone()),
        loss_of(base.net().clone()),
        "the prediction stage trained"
    );
}

#[test]
fn fine_tuning_refuses_parameters_of_another_model() {
    let dir = tempfile::tempdir().unwrap();
    let base_dir = dir.path().join("base");
    let base = trained_base(&base_dir);
    let mut config = recipe(&base);
    config.train = frozen_settings(&base, 2);
    config.description.model.prediction_loss.collision_weight = 64.0;
    config.description.model.prediction_weight *= 2.0;
    let refused = train::fine_tune_prediction(
        &config,
        &Device::flex(),
        &dir.path().join("out"),
        &base_dir,
        RunOptions::default(),
    );
    assert!(
        matches!(&refused, Err(train::TrainError::Mismatch(m)) if m.contains("another model")),
        "{refused:?}"
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn an_interrupted_variant_resumes_at_its_checkpoint_and_a_finished_one_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(&dir.path().join("base"));
    let out = dir.path().join("ablation");
    let variant = Variant::find("transformer_recurrent_refine").unwrap();
    let model = &base.config().model;
    let frozen = FrozenDetector::new(&base, frozen_settings(&base, 4)).unwrap();
    let train = |folder: &Path, options| {
        frozen
            .train(
                variant.predictor(&model.predictor),
                variant.prediction_loss(&model.prediction_loss, None),
                folder,
                options,
            )
            .unwrap()
    };
    let straight = train(&dir.path().join("straight"), RunOptions::default());
    assert_eq!(straight.next_step, 4);

    // Interrupted after the checkpoint at step 2.
    let folder = out.join(variant.name);
    let part = train(
        &folder,
        RunOptions {
            max_steps: Some(2),
            ..RunOptions::default()
        },
    );
    let rest = train(
        &folder,
        RunOptions {
            resume: true,
            ..RunOptions::default()
        },
    );
    assert_eq!(rest.steps.first().map(|s| s.step), Some(2));
    let whole = support::assert_resumed_losses(&part, &rest, &straight);
    assert!((whole[3] - whole[0]).abs() > 1e-4, "{whole:?}");

    // `ablation::run` resumes a partial folder and skips a finished one.
    let partial = out.join("transformer");
    let transformer = Variant::find("transformer").unwrap();
    frozen
        .train(
            transformer.predictor(&model.predictor),
            transformer.prediction_loss(&model.prediction_loss, None),
            &partial,
            RunOptions {
                max_steps: Some(2),
                ..RunOptions::default()
            },
        )
        .unwrap();
    let options = |only: &str| AblationOptions {
        steps: 4,
        train_data: TrainData::default(),
        only: vec![only.into()],
        collision_weight: None,
        eval: None,
        progress: false,
    };
    let ablation = ablation::run(&base, &out, &options("transformer")).unwrap();
    assert!(ablation.results.is_none());
    let runs = ablation.runs;
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].started_at, 2);
    assert_eq!(checkpoint_step(&partial).unwrap(), Some(4));
    let runs = ablation::run(&base, &out, &options(variant.name))
        .unwrap()
        .runs;
    assert_eq!(
        (runs[0].started_at, runs[0].folder.clone()),
        (4, folder.clone())
    );

    // Another collision weight changes only the variants with the collision loss: this one
    // (without it) is still finished, and the weight reaches a variant that has it.
    let heavier = AblationOptions {
        collision_weight: Some(4.0),
        ..options(variant.name)
    };
    let runs = ablation::run(&base, &out, &heavier).unwrap().runs;
    assert_eq!(runs[0].started_at, 4);
    let full_collision = Variant::find("full_collision").unwrap();
    for (v, weight) in [
        (variant, model.prediction_loss.collision_weight),
        (full_collision, 4.0),
    ] {
        let loss = v.prediction_loss(&model.prediction_loss, Some(4.0));
        assert_eq!(loss.collision_weight, weight, "{}", v.name);
    }
    // Nor does a base trained with another weight retrain a variant without the loss: it
    // saves the default weight of the term it does not have.
    let heavy_base = model.prediction_loss.clone().with_collision_weight(64.0);
    assert_eq!(
        variant.prediction_loss(&heavy_base, None).collision_weight,
        model.prediction_loss.collision_weight
    );
    assert_eq!(
        full_collision
            .prediction_loss(&heavy_base, None)
            .collision_weight,
        64.0
    );

    // Other settings on a folder that holds a run are refused, not silently mixed.
    let longer = AblationOptions {
        steps: 6,
        ..options(variant.name)
    };
    assert!(matches!(
        ablation::run(&base, &out, &longer),
        Err(AblationError::ConfigChanged { .. })
    ));
    let other_data = [
        TrainData {
            scenes: Some(recipe(&base).train.train_scenes + 1),
            ..TrainData::default()
        },
        TrainData {
            selection: Some(FrameSelection::Interact),
            ..TrainData::default()
        },
        TrainData {
            learning_rate: Some(recipe(&base).train.learning_rate / 3.0),
            ..TrainData::default()
        },
    ];
    // The base's own learning rate, given explicitly, is the same run.
    let same_rate = AblationOptions {
        train_data: TrainData {
            learning_rate: Some(recipe(&base).train.learning_rate),
            ..TrainData::default()
        },
        ..options(variant.name)
    };
    assert_eq!(
        ablation::run(&base, &out, &same_rate).unwrap().runs[0].started_at,
        4
    );
    for train_data in other_data {
        let other = AblationOptions {
            train_data,
            ..options(variant.name)
        };
        assert!(matches!(
            ablation::run(&base, &out, &other),
            Err(AblationError::ConfigChanged { .. })
        ));
    }
    assert!(matches!(
        ablation::run(&base, &out, &options("no_such_variant")),
        Err(AblationError::UnknownVariant { .. })
    ));
}

#[test]
fn the_variant_list_covers_tables_three_and_four_with_the_papers_numbers() {
    let rows = |table: PaperTable| {
        ablation::VARIANTS
            .iter()
            .flat_map(|v| v.paper.iter().map(move |r| (v, r)))
            .filter(move |(_, r)| r.table == table)
    };
    for variant in ablation::VARIANTS {
        assert!(!variant.paper.is_empty(), "{}", variant.name);
        for row in variant.paper {
            assert_eq!(
                row.values.len(),
                row.table.columns().len(),
                "{}",
                variant.name
            );
        }
    }
    assert_eq!(rows(PaperTable::III).count(), 7);
    assert_eq!(rows(PaperTable::IV).count(), 4);
    let mut names: Vec<&str> = ablation::VARIANTS.iter().map(|v| v.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), ablation::VARIANTS.len());

    // Table III's baseline is single-stage; its full model with collision loss has the lowest
    // ATG4D-interact TCR; Table IV's best row is the sigmoid, actor-frame one.
    let tcr = |(_, r): &(&Variant, &ablation::PaperRow)| r.values[3];
    let (baseline, _) = rows(PaperTable::III).next().unwrap();
    assert!(baseline.second_stage.is_none());
    let best = rows(PaperTable::III)
        .min_by(|a, b| tcr(a).total_cmp(&tcr(b)))
        .unwrap();
    assert_eq!((best.0.name, best.1.values[3]), ("full_collision", 0.157));
    let best = rows(PaperTable::IV)
        .min_by(|a, b| tcr(a).total_cmp(&tcr(b)))
        .unwrap();
    assert_eq!(best.0.name, "transformer_recurrent_refine");
    assert!(!best.0.collision_loss);
}

#[test]
fn a_prediction_stage_of_the_wrong_width_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(dir.path());
    let device = Device::flex();
    let wrong = PredictorConfig::paper(32);
    let loss = base.config().model.prediction_loss.clone();
    assert!(base
        .net()
        .clone()
        .with_predictor(wrong, loss, &device)
        .is_err());

    // Features of a batch of two with labels for one are an error, not a panic.
    let features = Tensor::<4>::from_data(TensorData::zeros::<f32, _>([2, 16, 8, 8]), &device);
    let result = base.net().forward_prediction_train(
        features,
        Vec::new(),
        &[Vec::new()],
        ActorSource::GroundTruth,
    );
    assert!(result.is_err());
}

#[test]
fn ablate_scores_every_variant_on_one_shared_detector_and_writes_the_tables() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base_keeping(&dir.path().join("base_model"), Some(1e-3));
    let out = dir.path().join("ablation");
    // A low recall the barely trained detector reaches, so trajectories are scored.
    let mut metrics = EvalConfig::default();
    metrics.protocols[0].recalls = vec![0.2, 0.9];
    let small = |split| SplitEval {
        split,
        scenes: 1,
        frames_per_scene: 2,
        metrics: metrics.clone(),
        ..SplitEval::default()
    };
    let eval = AblationEval {
        interact: small(Split::TestInteract),
        test: small(Split::Test),
    };
    let options = |only: &str| AblationOptions {
        steps: 2,
        train_data: TrainData::default(),
        only: vec![only.into()],
        collision_weight: None,
        eval: Some(eval.clone()),
        progress: false,
    };
    ablation::run(&base, &out, &options("single_stage")).unwrap();
    let ablation = ablation::run(&base, &out, &options("transformer_recurrent_refine")).unwrap();
    let results = ablation.results.unwrap();
    let names: Vec<&str> = results.variants.iter().map(|(v, _)| v.name).collect();
    assert_eq!(names, ["single_stage", "transformer_recurrent_refine"]);

    // Sharing the detector gives what scoring each model on its own gives.
    for (variant, scores) in &results.variants {
        let alone = TrainedModel::load(&out.join(variant.name), &Device::flex()).unwrap();
        let expect = evaluate_split(&alone, &eval.test, false).unwrap();
        assert_eq!(scores.test.report, expect.report, "{}", variant.name);
        assert_eq!(scores.test.frames_evaluated, 2);
    }
    let expect = evaluate_split(&base, &eval.test, false).unwrap();
    assert_eq!(results.base.test.report, expect.report);
    assert_ne!(
        results.variants[0].1.test.report, results.variants[1].1.test.report,
        "two prediction stages predict the same"
    );

    // Models with another detector config cannot share the first one's detector.
    let other = trained_base(&dir.path().join("other_model"));
    assert!(matches!(
        evaluate_shared_detector(&[&base, &other], &eval.test, false),
        Err(EvalError::Options(_))
    ));

    // Saved results are reused, not recomputed, while the splits stay the same.
    let saved = out.join("single_stage/eval_test.json");
    let written = std::fs::metadata(&saved).unwrap().modified().unwrap();
    let again = ablation::run(&base, &out, &options("single_stage")).unwrap();
    assert_eq!(
        std::fs::metadata(&saved).unwrap().modified().unwrap(),
        written
    );
    assert_eq!(again.results.unwrap().variants.len(), 2);

    // The tables hold our cells beside the paper's, in its rows and columns.
    let markdown = results.to_markdown();
    for needle in [
        "#### Table III",
        "#### Table IV",
        "#### Table I:",
        "#### Table II:",
        "| `single_stage`: single stage |",
        "two stage, Transformer (sigmoid, actor frame), recurrent, refine",
        " (0.354) |",
        "| base model (joint training) |",
        "#### TCR with true futures",
        "collision loss weight 1)",
    ] {
        assert!(markdown.contains(needle), "{needle} not in\n{markdown}");
    }
    let row = markdown
        .lines()
        .find(|l| l.starts_with("| `single_stage`"))
        .unwrap();
    assert_eq!(row.matches(" | ").count(), 8, "{row}");
    let true_future_row = markdown
        .lines()
        .rfind(|l| l.starts_with("| `single_stage`"))
        .unwrap();
    assert_eq!(
        true_future_row.matches(" | ").count(),
        4,
        "{true_future_row}"
    );

    // The block replaces the previous one and keeps the hand-written text around it.
    let file = dir.path().join("results.md");
    std::fs::write(&file, "# Results\n\nReading.\n").unwrap();
    ablation::report::write_results(&file, "PLACEHOLDER\n").unwrap();
    ablation::report::write_results(&file, &markdown).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with("# Results\n\nReading.\n"));
    assert!(!text.contains("PLACEHOLDER") && text.contains("| `single_stage`"));
    assert_eq!(text.matches(ablation::report::BEGIN_MARKER).count(), 1);
}

#[test]
fn variants_trained_on_another_base_with_the_same_config_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = trained_base(&dir.path().join("base"));
    let out = dir.path().join("ablation");
    let options = AblationOptions {
        steps: 2,
        train_data: TrainData::default(),
        only: vec!["single_stage".into()],
        collision_weight: None,
        eval: None,
        progress: false,
    };
    ablation::run(&base, &out, &options).unwrap();

    // The same config stopped at its step-2 checkpoint: other weights, the same config.json.
    let other_dir = dir.path().join("other");
    let perception = tiny_perception();
    let config = TrainConfig::new(tiny_model(perception.bev.clone()), perception, tiny_train());
    let halfway = RunOptions {
        max_steps: Some(2),
        ..RunOptions::default()
    };
    train::run(&config, &Device::flex(), &other_dir, halfway).unwrap();
    let other = TrainedModel::load(&other_dir, &Device::flex()).unwrap();
    assert_eq!(
        format!("{:?}", other.config()),
        format!("{:?}", base.config())
    );
    assert!(!other.net().same_detector(base.net()));
    let variant = TrainedModel::load(&out.join("single_stage"), &Device::flex()).unwrap();
    assert!(variant.net().same_detector(base.net()));

    assert!(matches!(
        ablation::run(&other, &out, &options),
        Err(AblationError::OtherBase { .. })
    ));
    let again = ablation::run(&base, &out, &options).unwrap();
    assert_eq!(again.runs[0].started_at, 2, "finished, skipped");
}
