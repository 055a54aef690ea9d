//! The in-memory training path: one [`TrainingSample`] per labelled frame, holding the very
//! messages the bag stream carries (same sweeps, TF, camera frame, map and labels), so that a
//! model trained here sees exactly what it would read back from a recorded bag.
//!
//! A sample is only made once `SimConfig::sample_sweeps` sweeps are in hand, like a node that
//! has been running for a while: the recording starts with no sweep history, and labelled
//! frames before the buffer is full would teach the model on inputs with missing past sweeps
//! (empty channels, no motion to read) that it never sees in operation.

use std::collections::VecDeque;

use super::config::SimConfig;
use super::simulator::Simulator;
use super::SimError;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, PointCloud2};
use crate::ros::msgs::tf2_msgs::TFMessage;

/// Everything about one labelled frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSample {
    /// Stamp of the labelled sweep [ns].
    pub stamp_ns: i64,
    /// The newest `SimConfig::sample_sweeps` sweeps, oldest first; the last is at `stamp_ns`.
    pub sweeps: Vec<PointCloud2>,
    /// For each sweep, the `/tf` message (`map → base_link`) at its stamp.
    pub tf: Vec<TFMessage>,
    /// `/tf_static` (`base_link → lidar`, `base_link → camera_front`).
    pub tf_static: TFMessage,
    /// The newest camera frame at or before `stamp_ns`, with its calibration.
    pub camera: Option<(CameraInfo, CompressedImage)>,
    /// The newest `/map` at or before `stamp_ns`.
    pub map: GridMap,
    pub labels: GroundTruthActors,
    /// Track ids of the labelled actors that are blocked (the interact selector), ascending.
    pub blocked: Vec<u32>,
}

/// Iterator over the training samples of one scenario.
pub struct TrainingSamples {
    sim: Simulator,
    sweeps: VecDeque<(PointCloud2, TFMessage)>,
    /// `/tf` messages of the last two sweep periods, oldest first.
    recent_tf: VecDeque<TFMessage>,
    tf_static: Option<TFMessage>,
    camera: Option<(CameraInfo, CompressedImage)>,
    map: Option<GridMap>,
}

impl TrainingSamples {
    /// Samples of `config`'s scenario; `with_camera: false` skips rendering the camera.
    pub fn new(config: SimConfig, with_camera: bool) -> Result<Self, SimError> {
        let mut sim = Simulator::new(config)?;
        sim.set_render_camera(with_camera);
        Ok(Self {
            sim,
            sweeps: VecDeque::new(),
            recent_tf: VecDeque::new(),
            tf_static: None,
            camera: None,
            map: None,
        })
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The newest remembered `/tf` stamped at or before `stamp`.
    fn tf_at(&self, stamp: Time) -> Option<TFMessage> {
        self.recent_tf
            .iter()
            .rev()
            .find(|tf| tf.transforms[0].header.stamp <= stamp)
            .cloned()
    }
}

impl Iterator for TrainingSamples {
    type Item = Result<TrainingSample, SimError>;

    fn next(&mut self) -> Option<Self::Item> {
        let config = self.sim.config();
        let keep = config.sample_sweeps;
        let tf_span = 2 * (config.tf_hz / config.lidar.rate_hz).ceil() as usize + 2;
        loop {
            let tick = match self.sim.tick()? {
                Ok(t) => t,
                Err(e) => return Some(Err(e)),
            };
            if tick.tf_static.is_some() {
                self.tf_static = tick.tf_static;
            }
            if tick.map.is_some() {
                self.map = tick.map;
            }
            if tick.camera.is_some() {
                self.camera = tick.camera;
            }
            // A sweep completes a period after its stamp; pair it with the /tf at its stamp.
            if let Some(sweep) = tick.sweep {
                let tf = self
                    .tf_at(sweep.cloud.header.stamp)
                    .expect("a /tf precedes every sweep");
                self.sweeps.push_back((sweep.cloud, tf));
                while self.sweeps.len() > keep {
                    self.sweeps.pop_front();
                }
            }
            if let Some(tf) = tick.tf {
                self.recent_tf.push_back(tf);
                while self.recent_tf.len() > tf_span {
                    self.recent_tf.pop_front();
                }
            }
            if let Some(labels) = tick.labels.filter(|_| self.sweeps.len() >= keep) {
                let stamp = labels.header.stamp;
                let camera = self
                    .camera
                    .clone()
                    .filter(|(_, img)| img.header.stamp <= stamp);
                return Some(Ok(TrainingSample {
                    stamp_ns: stamp.as_nanos(),
                    sweeps: self.sweeps.iter().map(|(c, _)| c.clone()).collect(),
                    tf: self.sweeps.iter().map(|(_, t)| t.clone()).collect(),
                    tf_static: self.tf_static.clone().expect("sent at the first tick"),
                    camera,
                    map: self.map.clone().expect("sent at the first tick"),
                    labels,
                    blocked: tick.blocked,
                }));
            }
        }
    }
}
