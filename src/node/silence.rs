//! Inputs that say when they are silent: a node whose sweep topic is misspelled or unremapped
//! receives nothing and would otherwise say nothing. After [`SILENCE_AFTER`] without a sweep
//! it warns once, naming the topic it listens on and the `PointCloud2` topics discovery has
//! seen, and `/diagnostics` says so until sweeps arrive.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tracing::{info, warn};

/// How long without a sweep counts as silence.
pub const SILENCE_AFTER: Duration = Duration::from_secs(5);

/// The DDS type name of `sensor_msgs/msg/PointCloud2`.
const POINTCLOUD2_DDS_TYPE: &str = "sensor_msgs::msg::dds_::PointCloud2_";

/// Watches when the last sweep arrived.
pub struct SweepWatch {
    topic: String,
    last_sweep: Instant,
    silent: Arc<AtomicBool>,
}

impl SweepWatch {
    /// Watches `topic` (the fully qualified name the node subscribes), from now.
    pub fn new(topic: String) -> Self {
        Self {
            topic,
            last_sweep: Instant::now(),
            silent: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Set while the input is silent, for the diagnostics.
    pub fn silent_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.silent)
    }

    pub fn sweep_arrived(&mut self) {
        self.last_sweep = Instant::now();
        if self.silent.swap(false, Ordering::Relaxed) {
            info!(topic = self.topic, "sweeps arrive again");
        }
    }

    /// Warns once silence begins; `discovered` lists the topics discovery has seen as
    /// (name, DDS type name).
    pub fn check(&mut self, discovered: impl FnOnce() -> Vec<(String, String)>) {
        if self.silent.load(Ordering::Relaxed) || self.last_sweep.elapsed() < SILENCE_AFTER {
            return;
        }
        self.silent.store(true, Ordering::Relaxed);
        let clouds = pointcloud_topics(discovered());
        warn!(
            "no sweep for {} s on {}; PointCloud2 topics seen: {} (remap with -r \
             '~/input/pointcloud:=/topic')",
            SILENCE_AFTER.as_secs(),
            self.topic,
            if clouds.is_empty() {
                "none".to_owned()
            } else {
                clouds.join(", ")
            }
        );
    }
}

/// The ROS names of the `PointCloud2` topics among `discovered`, sorted.
fn pointcloud_topics(discovered: Vec<(String, String)>) -> Vec<String> {
    let mut names: Vec<String> = discovered
        .into_iter()
        .filter(|(_, type_name)| type_name == POINTCLOUD2_DDS_TYPE)
        .map(|(name, _)| name.strip_prefix("rt").unwrap_or(&name).to_owned())
        .collect();
    names.sort();
    names.dedup();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_point_cloud_topics_are_named_by_their_ros_names() {
        let seen = vec![
            ("rt/lidar/points".into(), POINTCLOUD2_DDS_TYPE.into()),
            ("rt/tf".into(), "tf2_msgs::msg::dds_::TFMessage_".into()),
            ("rt/lidar/points".into(), POINTCLOUD2_DDS_TYPE.into()),
            ("rt/a/cloud".into(), POINTCLOUD2_DDS_TYPE.into()),
        ];
        assert_eq!(pointcloud_topics(seen), vec!["/a/cloud", "/lidar/points"]);
    }
}
