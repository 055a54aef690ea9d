//! A node running on a thread of the test process, a probe participant that publishes and
//! subscribes like any other ROS 2 node would, and the messages the tests send.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::node::{run_node_with, NodeCounters, NodeError, NodeSettings};
use interaction_transformer::pipeline::ActorPredictor;
use interaction_transformer::ros::args::NodeArgs;
use interaction_transformer::ros::dds::{context_from_env, create_topic};
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::geometry_msgs::{Transform, TransformStamped};
use interaction_transformer::ros::msgs::sensor_msgs::{PointCloud2, PointField};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::ros::msgs::RosMessage;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use ros2_client::{Context, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription};

pub fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(path)
        .to_str()
        .expect("UTF-8 path")
        .to_owned()
}

/// The node in `/perception`, reading the bundled bags' sweep and map topics.
pub const SIM_REMAPS: [&str; 6] = [
    "-r",
    "__ns:=/perception",
    "-r",
    "~/input/pointcloud:=/lidar/points",
    "-r",
    "~/input/map:=/map",
];

/// The node, started on a thread with the compact BEV configuration and `extra` ROS arguments.
pub struct RunningNode {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<NodeCounters, NodeError>>,
}

/// The committed weights, as `itx node` loads them by default.
pub fn committed_model() -> TrainedModel {
    TrainedModel::load(Path::new(&repo("weights/compact")), &default_device())
        .expect("load the committed weights")
}

impl RunningNode {
    /// Without a model: the front end, the debug topics and `/diagnostics`.
    pub fn start(extra: &[&str]) -> Self {
        Self::start_with(extra, None)
    }

    /// The node running `model`, its front end configured with the BEV input the weights were
    /// trained on (as `itx node` requires).
    pub fn start_with_model(extra: &[&str], model: TrainedModel) -> Self {
        Self::start_with(extra, Some(model))
    }

    fn start_with(extra: &[&str], model: Option<TrainedModel>) -> Self {
        let perception = model.as_ref().map(|m| m.config().perception.clone());
        let predictor = model.map(|m| Box::new(m) as Box<dyn ActorPredictor>);
        Self::start_with_predictor(extra, predictor, perception)
    }

    /// The node running `predictor` (if any) on `perception`, by default the compact BEV input.
    pub fn start_with_predictor(
        extra: &[&str],
        predictor: Option<Box<dyn ActorPredictor>>,
        perception: Option<PerceptionConfig>,
    ) -> Self {
        let compact = format!(
            "node.perception_params:={}",
            repo("params/compact.param.yaml")
        );
        let mut line = vec!["--ros-args", "-p", compact.as_str()];
        line.extend_from_slice(extra);
        let args = NodeArgs::parse(line).expect("valid ROS arguments");
        let mut settings = NodeSettings::load(&args).expect("valid parameters");
        if perception.is_some() {
            settings.perception = perception;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            run_node_with(&args, settings, predictor, move || {
                flag.load(Ordering::SeqCst)
            })
        });
        Self { stop, thread }
    }

    /// Whether the node has stopped by itself.
    pub fn has_stopped(&self) -> bool {
        self.thread.is_finished()
    }

    /// Stops the node and returns how it ended.
    pub fn finish(self) -> Result<NodeCounters, NodeError> {
        self.stop.store(true, Ordering::SeqCst);
        self.thread.join().expect("node thread")
    }

    /// Stops the node and returns its final counters.
    pub fn stop(self) -> NodeCounters {
        self.stop.store(true, Ordering::SeqCst);
        self.thread
            .join()
            .expect("node thread")
            .expect("node ran without error")
    }
}

/// Everything a subscription received so far.
pub struct Received<T>(Arc<Mutex<Vec<T>>>);

impl<T: Clone> Received<T> {
    pub fn snapshot(&self) -> Vec<T> {
        self.0.lock().unwrap().clone()
    }

    /// Waits until `done` holds for what was received, or `timeout`; returns the last snapshot.
    pub fn wait_for(&self, timeout: Duration, done: impl Fn(&[T]) -> bool) -> Vec<T> {
        let deadline = Instant::now() + timeout;
        loop {
            let now = self.snapshot();
            if done(&now) || Instant::now() > deadline {
                return now;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// A separate participant with its own node, as another process on the machine would be.
pub struct Probe {
    node: Node,
    _context: Context,
}

impl Probe {
    pub fn new(name: &str) -> Self {
        Self::with_context(name, context_from_env(None).expect("participant"))
    }

    /// A probe secured with the SROS2 enclave `enclave` of the environment's keystore.
    #[cfg(feature = "security")]
    pub fn in_enclave(name: &str, enclave: &str) -> Self {
        Self::with_context(
            name,
            context_from_env(Some(enclave)).expect("secured participant"),
        )
    }

    /// A probe without DDS Security whatever the environment asks for, in the environment's
    /// domain.
    #[cfg(feature = "security")]
    pub fn unsecured(name: &str) -> Self {
        let domain_id = std::env::var("ROS_DOMAIN_ID").map_or(0, |d| d.parse().unwrap());
        let options = ros2_client::ContextOptions::new().domain_id(domain_id);
        Self::with_context(name, Context::with_options(options).expect("participant"))
    }

    fn with_context(name: &str, context: Context) -> Self {
        let node = context
            .new_node(NodeName::new("/", name).unwrap(), NodeOptions::new())
            .expect("probe node");
        Self {
            node,
            _context: context,
        }
    }

    pub fn publisher<T: RosMessage>(&mut self, fqn: &str, qos: QosProfile) -> Publisher<T> {
        self.publisher_as::<T>(fqn, T::TYPE_NAME, qos)
    }

    /// A publisher of `T` on a topic that claims type `type_name` (to send undecodable data).
    pub fn publisher_as<T: RosMessage>(
        &mut self,
        fqn: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> Publisher<T> {
        let topic = create_topic(&self.node, fqn, type_name, &qos).unwrap();
        self.node.create_publisher(&topic, Some(qos)).unwrap()
    }

    /// Collects every sample of `fqn` on a background thread.
    pub fn subscribe<T>(&mut self, fqn: &str, qos: QosProfile) -> Received<T>
    where
        T: RosMessage + Clone + Send + 'static,
    {
        let topic = create_topic(&self.node, fqn, T::TYPE_NAME, &qos).unwrap();
        let subscription: Subscription<T> =
            self.node.create_subscription(&topic, Some(qos)).unwrap();
        let store = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&store);
        std::thread::spawn(move || loop {
            match subscription.take() {
                Ok(Some((msg, _))) => sink.lock().unwrap().push(msg),
                Ok(None) => std::thread::sleep(Duration::from_millis(2)),
                Err(e) => panic!("probe subscription: {e:?}"),
            }
            if Arc::strong_count(&sink) == 1 {
                return;
            }
        });
        Received(store)
    }
}

pub fn header(stamp_ns: i64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame.into(),
    }
}

pub fn tf(parent: &str, child: &str, stamp_ns: i64, pose: &Isometry3<f64>) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(stamp_ns, parent),
            child_frame_id: child.into(),
            transform: Transform::from(pose),
        }],
    }
}

/// The ego pose in `map` at `stamp_ns`: driving along x at 10 m/s.
pub fn map_from_base(stamp_ns: i64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(10.0 * stamp_ns as f64 * 1e-9, 0.0, 0.0),
        UnitQuaternion::identity(),
    )
}

/// The LiDAR 1.8 m above `base_link`.
pub fn base_from_lidar() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, 1.8)
}

/// A ring of `n` points 10 m around the LiDAR, in frame `frame`.
pub fn cloud(stamp_ns: i64, frame: &str, n: usize) -> PointCloud2 {
    let fields = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(i, name)| PointField {
            name: (*name).into(),
            offset: 4 * i as u32,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    let data = (0..n)
        .flat_map(|i| {
            let a = i as f32 * std::f32::consts::TAU / n as f32;
            [10.0 * a.cos(), 10.0 * a.sin(), -1.0]
        })
        .flat_map(f32::to_le_bytes)
        .collect();
    PointCloud2 {
        header: header(stamp_ns, frame),
        height: 1,
        width: n as u32,
        fields,
        is_bigendian: false,
        point_step: 12,
        row_step: 12 * n as u32,
        data,
        is_dense: true,
    }
}

/// The diagnostics value `key` of the newest report, as a number.
pub fn diagnostic_value(
    reports: &[interaction_transformer::ros::msgs::diagnostic_msgs::DiagnosticArray],
    key: &str,
) -> Option<u64> {
    reports
        .last()?
        .status
        .first()?
        .values
        .iter()
        .find(|kv| kv.key == key)?
        .value
        .parse()
        .ok()
}
