//! `~/output/objects` from a node running a real model (tiny, trained for two steps here): a
//! subscriber to the objects alone makes the node infer, and every `PredictedObjects` is the
//! Autoware form of the `PredictedActors` published with it.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::support::tiny::tiny_perception;
use burn::tensor::Device;
use interaction_transformer::inference::TrainedModel;
use interaction_transformer::model::bev_backbone::BevBackboneConfig;
use interaction_transformer::model::network::ModelConfig;
use interaction_transformer::model::prediction::PredictorConfig;
use interaction_transformer::model::DetectorConfig;
use interaction_transformer::node::topics::{latched_qos, reliable_qos};
use interaction_transformer::pipeline::{object_uuid, predicted_objects};
use interaction_transformer::ros::msgs::autoware_perception_msgs::{
    ObjectClassification, PredictedObjects, Shape,
};
use interaction_transformer::ros::msgs::diagnostic_msgs::DiagnosticArray;
use interaction_transformer::ros::msgs::interaction_transformer_msgs::PredictedActors;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::train::{self, RunOptions, TrainConfig, TrainParams};

use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

use crate::fixtures::{base_from_lidar, cloud, map_from_base, tf, Probe, RunningNode};
use crate::netns::netns_test;

const T0_NS: i64 = 1_700_000_000_000_000_000;
const MS: i64 = 1_000_000;
const NODE: &str = "/interaction_transformer";

/// A 32 × 32-cell BEV, a two-level single-stage network, decoding every box (score threshold
/// 0, at most 4), so even barely trained weights give actors to convert.
fn tiny_config() -> TrainConfig {
    let perception = tiny_perception();
    let bev = perception.bev.clone();
    let mut detector = DetectorConfig::new(
        BevBackboneConfig::new(bev.channels(), 8, 2, vec![8, 16], vec![1, 1], 4, 16),
        16,
    );
    detector.decode.score_threshold = 0.0;
    detector.decode.max_detections = 4;
    let model = ModelConfig::new(bev, detector, PredictorConfig::new(16).with_d_hidden(16));
    let train = TrainParams {
        steps: 2,
        batch_size: 1,
        warmup_steps: 1,
        train_scenes: 1,
        val_scenes: 0,
        frames_per_scene: 1,
        scene_warmup_s: 2.0,
        checkpoint_every: 2,
        ..TrainParams::default()
    };
    TrainConfig::new(model, perception, train)
}

/// Counts the error events logged in this process.
struct ErrorCount(Arc<AtomicUsize>);

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for ErrorCount {
    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        if *event.metadata().level() == tracing::Level::ERROR {
            self.0.fetch_add(1, Ordering::SeqCst);
        }
    }
}

netns_test!(objects_are_the_actors_for_autoware_frame_by_frame, domain 45, {
    // Outputs nobody subscribes to log nothing: ros2-client logs an error for each count of
    // subscribers asked of a publisher no reader ever matched, three per sweep here before.
    let errors = Arc::new(AtomicUsize::new(0));
    // `init` also routes the `log` records of ros2-client and RustDDS to the layer.
    tracing_subscriber::registry()
        .with(ErrorCount(Arc::clone(&errors)))
        .init();
    let weights = tempfile::tempdir().unwrap();
    let (config, flex) = (tiny_config(), Device::flex());
    let summary = train::run(&config, &flex, weights.path(), RunOptions::default())
        .expect("tiny training run");
    assert_eq!(summary.next_step, 2);
    let model = TrainedModel::load(weights.path(), &flex).expect("trained weights");

    let node = RunningNode::start_with_model(&["-p", "node.diagnostics_period_s:=0.2"], model);
    let mut probe = Probe::new("autoware_probe");
    let objects =
        probe.subscribe::<PredictedObjects>(&format!("{NODE}/output/objects"), reliable_qos(50));
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let tf_static = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let sweeps =
        probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    assert!(!diagnostics.wait_for(Duration::from_secs(10), |r| !r.is_empty()).is_empty());
    std::thread::sleep(Duration::from_millis(300));
    tf_static.publish(tf("base_link", "lidar", T0_NS, &base_from_lidar())).unwrap();
    for t in (T0_NS..=T0_NS + 3_000 * MS).step_by(50 * MS as usize) {
        tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    let send = |k: i64| {
        sweeps.publish(cloud(T0_NS + k * 100 * MS, "lidar", 2000)).unwrap();
        std::thread::sleep(Duration::from_millis(400));
    };

    // 1. Only `~/output/objects` has a subscriber: the node still infers.
    (1..=2).for_each(send);
    let first = objects.wait_for(Duration::from_secs(10), |o| o.len() >= 2);
    assert_eq!(first.len(), 2, "objects alone count as a subscriber");

    // 2. With the actors subscribed too, each frame's objects are its actors converted.
    let actors =
        probe.subscribe::<PredictedActors>(&format!("{NODE}/output/actors"), reliable_qos(50));
    std::thread::sleep(Duration::from_secs(1));
    (3..=5).for_each(send);
    let got_actors = actors.wait_for(Duration::from_secs(10), |a| a.len() >= 3);
    let got_objects = objects.wait_for(Duration::from_secs(5), |o| o.len() >= 5);
    let logged_errors = errors.load(Ordering::SeqCst);
    let counters = node.stop();
    assert_eq!(counters.predictions, 5, "{counters:?}");
    assert_eq!(counters.predictions_skipped_unsubscribed, 0, "{counters:?}");
    assert_eq!(counters.prediction_errors, 0, "{counters:?}");
    assert_eq!(logged_errors, 0, "errors were logged");
    // Stopping logged errors before: RustDDS one for each entity removed after its participant
    // (the parameter services and rosout writer its spinner held), ros2-client one for the
    // spinner gone first, and RustDDS two for leaving multicast groups.
    let shutdown_errors = errors.load(Ordering::SeqCst) - logged_errors;
    assert_eq!(shutdown_errors, 0, "errors were logged while the node stopped");
    assert_eq!(got_actors.len(), 3, "{counters:?}");
    assert_eq!(got_objects.len(), 5, "{counters:?}");

    let stamps: Vec<_> = got_objects.iter().map(|o| o.header.stamp.as_nanos()).collect();
    let expected: Vec<_> = (1..=5).map(|k| T0_NS + k * 100 * MS).collect();
    assert_eq!(stamps, expected, "one objects message per sweep, stamped with the sweep");
    for frame in &got_actors {
        let objects = got_objects
            .iter()
            .find(|o| o.header == frame.header)
            .unwrap_or_else(|| panic!("no objects for the actors at {:?}", frame.header));
        assert_eq!(objects.header.frame_id, "base_link");
        assert_eq!(*objects, predicted_objects(frame, &[]));
        assert!(!frame.actors.is_empty(), "the score threshold 0 keeps boxes");
        assert_eq!(objects.objects.len(), frame.actors.len());
        for (object, actor) in objects.objects.iter().zip(&frame.actors) {
            assert_eq!(object.object_id, object_uuid(actor.track_id));
            assert_eq!(object.existence_probability, actor.score);
            assert_eq!(object.classification.len(), 1);
            assert_eq!(object.classification[0].label, ObjectClassification::CAR);
            assert_eq!(object.shape.shape_type, Shape::BOUNDING_BOX);
            assert_eq!(object.shape.dimensions.x, actor.length);
            let kinematics = &object.kinematics;
            assert_eq!(kinematics.initial_pose_with_covariance.pose, actor.pose);
            let path = &kinematics.predicted_paths[0];
            assert_eq!(path.path.len(), actor.trajectory.len() + 1);
            assert_eq!(path.time_step.as_nanos(), 500 * MS);
            assert_eq!(path.path[0], actor.pose);
            let last = (path.path.last().unwrap(), actor.trajectory.last().unwrap());
            assert_eq!((last.0.position.x, last.0.position.y), (last.1.x, last.1.y));
        }
    }
});
