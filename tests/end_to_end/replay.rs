//! The bag-replay harness on the bundled simulator bags with the committed weights: an answer
//! for every sweep, boxes where the ground truth is (metrics above a floor), a recorded bag
//! that reads back with one message per frame on each output topic, vehicle classes and their
//! AP, vehicles that keep their track id, the scene's Lanelet2 map scoring as its GridMap, two runs that record the same
//! bytes, and weights with a camera stream fusing the bag's camera.

use crate::support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use interaction_transformer::bag::BagReader;
use interaction_transformer::boxes::VehicleClass;
use interaction_transformer::frontend::MapSource;
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::map::{Lanelet2Options, MapRaster};
use interaction_transformer::metrics::AtRecall;
use interaction_transformer::pipeline::object_uuid;
use interaction_transformer::pipeline::{Pipeline, PipelineConfig};
use interaction_transformer::replay::cameras_of_bags;
use interaction_transformer::replay::harness::{self, HarnessOptions, HarnessSummary};
use interaction_transformer::ros::msgs::autoware_perception_msgs::{
    PredictedObjects, TrackedObjects,
};
use interaction_transformer::ros::msgs::interaction_transformer_msgs::{
    ActorClass, PredictedActors,
};
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer::sim::{lanelet2_xml, World};
use support::repo_root;

/// The floor the committed weights must keep on `bags/sim_test_20001` (its frames include the
/// first ones, whose sweep history is still filling up): at the Table I association IoU of
/// 0.1, the detections find 70 % of the observable vehicles. The compact model's boxes are
/// still poor at IoU 0.5 (see `docs/results.md`), so that is all a floor can ask of it today.
const RECALL_FLOOR: f32 = 0.7;

/// The most AP@0.5 stripping the camera from `bags/sim_test_20001` may cost the committed
/// weights: the 0.7 points that dropping it cost against a LiDAR + map model of the same
/// training on the test split (`docs/results.md`, *The camera stream*).
const CAMERA_STRIPPED_MAX_AP_LOSS: f32 = 0.007;

fn bag(name: &str) -> PathBuf {
    repo_root().join("bags").join(name)
}

fn model() -> TrainedModel {
    TrainedModel::load(&repo_root().join("weights/compact"), &default_device())
        .expect("load the committed weights")
}

/// The pipeline `itx replay` runs `bag` through with `model`: fusing the bag's cameras.
fn replay_config(bag: &Path, model: &TrainedModel) -> PipelineConfig {
    PipelineConfig {
        cameras: cameras_of_bags(&[bag.to_owned()]).unwrap(),
        ..PipelineConfig::lidar_only(model.config().perception.clone())
    }
}

fn replay(bag: &Path, options: &HarnessOptions) -> HarnessSummary {
    let model = model();
    let config = replay_config(bag, &model);
    let mut pipeline = Pipeline::new(config, Some(Box::new(model))).unwrap();
    harness::run(&[bag.to_owned()], &mut pipeline, options, None).expect("replay")
}

/// Output messages of a recorded bag, by topic, as raw bytes in log-time order.
fn recorded(dir: &Path) -> BTreeMap<String, Vec<(i64, Vec<u8>)>> {
    let reader = BagReader::open(dir).expect("open the recorded bag");
    let mut topics: BTreeMap<String, Vec<(i64, Vec<u8>)>> = BTreeMap::new();
    for message in reader.messages(None) {
        let message = message.expect("read a recorded message");
        topics
            .entry(message.topic.to_string())
            .or_default()
            .push((message.log_time_ns, message.data));
    }
    topics
}

/// FNV-1a (64 bit) over the recorded output topics, in name order: each message's log time,
/// length and CDR bytes. Pins the bytes a replay records, so a refactoring cannot change them.
fn outputs_digest(topics: &BTreeMap<String, Vec<(i64, Vec<u8>)>>) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let outputs = topics
        .iter()
        .filter(|(t, _)| t.starts_with("/interaction_transformer/"));
    for (topic, messages) in outputs {
        let mut feed = |bytes: &[u8]| {
            for &b in bytes {
                hash = (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        feed(topic.as_bytes());
        for (log_time_ns, data) in messages {
            feed(&log_time_ns.to_le_bytes());
            feed(&(data.len() as u64).to_le_bytes());
            feed(data);
        }
    }
    hash
}

/// [`outputs_digest`] of `itx replay bags/sim_test_20001 --record` with the committed weights,
/// on the Flex CPU backend, with the tracker's ids and `~/output/tracked_objects`, and the
/// network as inference runs it (batch norms folded, the stem's merge as a strided conv): the
/// folding changes float rounding, so it changed the bytes (not the evaluation, which
/// `committed_results` checks), and with the classification head's classes and probabilities.
/// The CPU backend's row-band convolutions (`vendor/PATCHES.md`) add the same products in
/// another order: the bytes changed again, the evaluation `itx replay --eval` prints did not.
/// Since the thirteenth stage the weights fuse the bag's front camera; since `box_fit` the boxes
/// are fitted to the returns, and since its height check a few car-like boxes over tall returns
/// are scored down (the bag's AP, 74.5 / 39.5 %, did not change); the classification head was
/// retrained since (its classes and probabilities changed, the boxes did not).
const SIM_TEST_20001_OUTPUTS_DIGEST: u64 = 0x0c5f_8914_4ac7_d479;

#[test]
fn every_sweep_is_answered_and_the_vehicles_are_found() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("outputs");
    let png_dir = dir.path().join("png");
    let options = HarnessOptions {
        record: Some(out.clone()),
        record_inputs: true,
        evaluate: true,
        render_dir: Some(png_dir.clone()),
        render_every: 10,
        ..HarnessOptions::default()
    };
    let source = bag("sim_test_20001");
    let summary = replay(&source, &options);
    println!("{summary}");

    let sweeps = BagReader::open(&source)
        .unwrap()
        .topics()
        .iter()
        .find(|t| t.type_name == PointCloud2::TYPE_NAME)
        .unwrap()
        .message_count;
    assert_eq!(summary.frames, sweeps);
    assert_eq!(summary.prediction_errors, 0);
    assert_eq!(summary.counters.sweeps_without_transform, 0);
    assert!(summary.actors_published > 0);

    let report = summary.report.as_ref().expect("evaluated");
    assert_eq!(
        summary.evaluated_frames, 15,
        "every labelled sweep is scored"
    );
    assert_eq!(summary.unmatched_ground_truth, 0);
    let ap50 = report.average_precision[0];
    assert_eq!(ap50.iou, 0.5);
    assert!(ap50.ap.expect("the bag has observable vehicles") > 0.0);
    let table_i = &report.protocols[0];
    assert_eq!(table_i.association_iou, 0.1);
    let at_70 = &table_i.recalls[0];
    assert_eq!(at_70.target_recall, RECALL_FLOOR);
    match &at_70.result {
        AtRecall::Reached(metrics) => {
            assert!(metrics.recall >= RECALL_FLOOR);
            assert!(metrics.true_positives > 0);
        }
        other => panic!("recall {RECALL_FLOOR} at IoU 0.1 not reached: {other:?}"),
    }

    // The recorded bag: the outputs' bytes as pinned, the inputs as they were, one message per
    // frame on each output topic, stamped with the sweep it answers.
    let topics = recorded(&out);
    let digest = outputs_digest(&topics);
    assert_eq!(
        digest, SIM_TEST_20001_OUTPUTS_DIGEST,
        "the recorded outputs changed: now {digest:#018x}"
    );
    let source_topics = recorded(&source);
    for (topic, messages) in &source_topics {
        assert_eq!(
            topics.get(topic),
            Some(messages),
            "input {topic} recorded as read"
        );
    }
    let sweep_times: Vec<i64> = source_topics["/lidar/points"].iter().map(|m| m.0).collect();
    let actors = &topics["/interaction_transformer/output/actors"];
    assert_eq!(actors.iter().map(|m| m.0).collect::<Vec<_>>(), sweep_times);
    let lidar: Vec<PointCloud2> = source_topics["/lidar/points"]
        .iter()
        .map(|m| interaction_transformer::ros::cdr::decode(&m.1).unwrap())
        .collect();
    let mut classes = std::collections::BTreeMap::new();
    for ((_, bytes), sweep) in actors.iter().zip(&lidar) {
        let msg: PredictedActors = interaction_transformer::ros::cdr::decode(bytes).unwrap();
        assert_eq!(msg.header.stamp, sweep.header.stamp);
        assert_eq!(msg.header.frame_id, "base_link");
        for actor in &msg.actors {
            assert_eq!(actor.trajectory.len(), 6);
            assert!((0.0..=1.0).contains(&actor.score));
            assert!(actor.classification.value <= ActorClass::BUS);
            *classes.entry(actor.classification.value).or_insert(0) += 1;
        }
    }
    // The classification head names vehicle classes, not only UNKNOWN; per-class AP is scored.
    assert!(
        classes.keys().any(|&c| c != ActorClass::UNKNOWN),
        "every actor UNKNOWN: {classes:?}"
    );
    let per_class: Vec<_> = report.per_class.iter().map(|c| c.class).collect();
    assert_eq!(per_class, VehicleClass::ALL);
    let car = &report.per_class[0];
    assert!(
        car.labels > 0 && car.average_precision[0].ap.unwrap() > 0.0,
        "{car:?}"
    );
    let objects = &topics["/interaction_transformer/output/objects"];
    assert_eq!(objects.len(), actors.len());
    let first: PredictedObjects = interaction_transformer::ros::cdr::decode(&objects[0].1).unwrap();
    assert_eq!(
        PredictedObjects::TYPE_NAME,
        "autoware_perception_msgs/msg/PredictedObjects"
    );
    assert_eq!(first.header.stamp, lidar[0].header.stamp);
    assert_eq!(
        topics["/interaction_transformer/output/markers"].len(),
        actors.len()
    );

    // Tracks: one TrackedObjects per frame, each object a confirmed track some frame's actors
    // carried, and every well-seen vehicle keeps one id.
    let tracked = &topics["/interaction_transformer/output/tracked_objects"];
    assert_eq!(tracked.len(), actors.len());
    let mut seen_ids = std::collections::HashSet::new();
    let mut tracked_count = 0;
    for ((_, actor_bytes), (_, tracked_bytes)) in actors.iter().zip(tracked) {
        let actors: PredictedActors =
            interaction_transformer::ros::cdr::decode(actor_bytes).unwrap();
        seen_ids.extend(actors.actors.iter().map(|a| object_uuid(a.track_id)));
        let tracks: TrackedObjects =
            interaction_transformer::ros::cdr::decode(tracked_bytes).unwrap();
        assert_eq!(tracks.header, actors.header);
        for object in &tracks.objects {
            assert!(
                seen_ids.contains(&object.object_id),
                "{:?}",
                object.object_id
            );
        }
        tracked_count += tracks.objects.len();
    }
    assert!(tracked_count > 0);
    let tracking = summary.tracking.as_ref().expect("tracking scored");
    let kept = tracking.points[0]
        .lowest_id_kept_share
        .expect("vehicles matched in 10 frames or more");
    assert!(
        kept >= 0.95,
        "a vehicle seen in 10+ frames changed its id in {:.0} % of them\n{tracking}",
        100.0 * (1.0 - kept)
    );

    // Every 10th frame drawn.
    assert_eq!(summary.rendered.len(), sweeps.div_ceil(10) as usize);
    // Each with the ground truth of its sweep, which the bag holds after the sweep.
    for png in &summary.rendered {
        let image = image::open(png).expect("a PNG").to_rgb8();
        assert!(
            image
                .pixels()
                .any(|p| *p == interaction_transformer::render::TRUTH),
            "{} shows no ground truth",
            png.display()
        );
    }
}

/// The scene's roads written as Lanelet2 (`itx simulate --seed 20001 --lanelet2`) and given
/// to the pipeline as the node's `map.lanelet2_path` gives them: the detections score as with
/// the bag's own GridMap, within 2 AP points at IoU 0.5 and 0.7.
#[test]
fn the_scenes_lanelet2_map_scores_as_its_grid_map() {
    let dir = tempfile::tempdir().unwrap();
    let osm = dir.path().join("lanelet2_map.osm");
    std::fs::write(&osm, lanelet2_xml(&World::generate(20001))).unwrap();
    let (map, _) = MapRaster::from_lanelet2_file(&osm, &Lanelet2Options::default()).unwrap();
    let options = HarnessOptions {
        evaluate: true,
        ..HarnessOptions::default()
    };
    let source = bag("sim_test_20001");
    let with_grid_map = replay(&source, &options);
    let model = model();
    let config = PipelineConfig {
        map: MapSource::Fixed(std::sync::Arc::new(map)),
        ..replay_config(&source, &model)
    };
    let mut pipeline = Pipeline::new(config, Some(Box::new(model))).unwrap();
    let with_lanelet2 = harness::run(&[source], &mut pipeline, &options, None).unwrap();
    assert_eq!(with_lanelet2.counters.frames_without_map, 0);
    let ap = |summary: &HarnessSummary| -> Vec<f32> {
        let report = summary.report.as_ref().expect("evaluated");
        report
            .average_precision
            .iter()
            .map(|a| a.ap.unwrap())
            .collect()
    };
    let (grid, lanelet2) = (ap(&with_grid_map), ap(&with_lanelet2));
    for (k, (a, b)) in grid.iter().zip(&lanelet2).enumerate() {
        assert!(
            (a - b).abs() <= 0.02,
            "AP #{k}: {:.1} % with the GridMap, {:.1} % with Lanelet2",
            100.0 * a,
            100.0 * b
        );
    }
}

#[test]
fn two_replays_record_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let source = bag("sim_test_20003");
    let runs: Vec<_> = ["a", "b"]
        .iter()
        .map(|name| {
            let out = dir.path().join(name);
            let options = HarnessOptions {
                record: Some(out.clone()),
                max_frames: Some(8),
                ..HarnessOptions::default()
            };
            let summary = replay(&source, &options);
            assert_eq!(summary.frames, 8);
            recorded(&out)
        })
        .collect();
    assert_eq!(
        runs[0].len(),
        4,
        "actors, objects, tracked objects and markers"
    );
    assert_eq!(runs[0], runs[1]);
}

/// The committed weights fuse the bag's camera (`itx replay`) and run without it
/// (`--no-cameras`): the camera changes what is published, and stripping it costs at most
/// [`CAMERA_STRIPPED_MAX_AP_LOSS`] of AP@0.5.
#[test]
fn the_committed_weights_fuse_the_bags_camera_and_run_without_it() {
    let source = bag("sim_test_20001");
    assert!(model().inference_net().has_image_stream());
    let cameras = cameras_of_bags(std::slice::from_ref(&source)).unwrap();
    assert_eq!(cameras, vec!["/camera_front".to_owned()]);
    let replay_with = |cameras: Vec<String>| {
        let model = model();
        let config = PipelineConfig {
            cameras,
            ..PipelineConfig::lidar_only(model.config().perception.clone())
        };
        let mut pipeline = Pipeline::new(config, Some(Box::new(model))).unwrap();
        let out = tempfile::tempdir().unwrap();
        let options = HarnessOptions {
            record: Some(out.path().join("outputs")),
            evaluate: true,
            ..HarnessOptions::default()
        };
        let summary =
            harness::run(std::slice::from_ref(&source), &mut pipeline, &options, None).unwrap();
        let digest = outputs_digest(&recorded(&out.path().join("outputs")));
        (summary, digest)
    };
    let (fused, fused_digest) = replay_with(cameras);
    let (lidar, lidar_digest) = replay_with(Vec::new());
    println!("{fused}");
    assert_eq!(fused.prediction_errors, 0);
    // The 10 Hz camera is within the 50 ms tolerance of every 20 Hz sweep from its first image.
    assert_eq!(fused.frames_fused + fused.frames_lidar_only, fused.frames);
    assert!(
        fused.frames_fused * 10 >= fused.frames * 8,
        "{} of {} frames fused",
        fused.frames_fused,
        fused.frames
    );
    assert_eq!(
        (lidar.frames_fused, lidar.frames_lidar_only),
        (0, lidar.frames)
    );
    assert_ne!(
        fused_digest, lidar_digest,
        "the camera changed what was published"
    );
    let ap50 = |summary: &HarnessSummary| {
        summary.report.as_ref().unwrap().average_precision[0]
            .ap
            .unwrap()
    };
    assert!(
        ap50(&lidar) >= ap50(&fused) - CAMERA_STRIPPED_MAX_AP_LOSS,
        "AP@0.5 {:.3} fused, {:.3} with the camera stripped",
        ap50(&fused),
        ap50(&lidar)
    );
}
