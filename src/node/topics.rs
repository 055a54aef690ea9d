//! The node's topics, their types and QoS.
//!
//! | Topic (before remapping)               | Type                                            | Dir | QoS                                   |
//! |----------------------------------------|-------------------------------------------------|-----|---------------------------------------|
//! | `~/input/pointcloud`                   | `sensor_msgs/msg/PointCloud2`                   | in  | best effort, volatile, keep last 5    |
//! | `~/input/camera/<name>/image`          | `sensor_msgs/msg/Image` (`camera_transport: raw`) | in | best effort, volatile, keep last 5    |
//! | `~/input/camera/<name>/image/compressed` | `sensor_msgs/msg/CompressedImage`             | in  | best effort, volatile, keep last 5    |
//! | `~/input/camera/<name>/camera_info`    | `sensor_msgs/msg/CameraInfo`                    | in  | best effort, volatile, keep last 5    |
//! | `~/input/map`                          | `grid_map_msgs/msg/GridMap`                     | in  | reliable, transient local, keep last 1 |
//! | `~/input/map/road`, `~/input/map/lane` | `nav_msgs/msg/OccupancyGrid` (one layer each; with `map.occupancy_grids`) | in | reliable, transient local, keep last 1 |
//! | `/tf`                                  | `tf2_msgs/msg/TFMessage`                        | in  | reliable, volatile, keep last 100     |
//! | `/tf_static`                           | `tf2_msgs/msg/TFMessage`                        | in  | reliable, transient local, keep last 100 |
//! | `~/output/actors`                      | `interaction_transformer_msgs/msg/PredictedActors` | out | reliable, volatile, keep last 1   |
//! | `~/output/objects`                     | `autoware_perception_msgs/msg/PredictedObjects` | out | reliable, volatile, keep last 1       |
//! | `~/output/tracked_objects`             | `autoware_perception_msgs/msg/TrackedObjects`   | out | reliable, volatile, keep last 1       |
//! | `~/output/markers`                     | `visualization_msgs/msg/MarkerArray`            | out | reliable, volatile, keep last 1       |
//! | `~/debug/processing_time_ms`           | `autoware_internal_debug_msgs/msg/Float64Stamped` | out | reliable, volatile, keep last 1     |
//! | `~/debug/pipeline_latency_ms`          | `autoware_internal_debug_msgs/msg/Float64Stamped` | out | reliable, volatile, keep last 1     |
//! | `/diagnostics`                         | `diagnostic_msgs/msg/DiagnosticArray`           | out | reliable, volatile, keep last 10      |
//!
//! Frames: sweeps arrive in their sensor frame and are motion-compensated into
//! `sweeps.base_frame` (`base_link`) through TF and `sweeps.fixed_frame` (`map`); outputs are in
//! `base_link`, stamped with the sweep's stamp. The map arrives in its own frame and is placed
//! with TF. `~/output/*` are published only with a model (never invented outputs), all four
//! for every frame with the same header; `~/output/objects` carries the actors as Autoware
//! `PredictedObjects` (mapping: [`crate::pipeline::predicted_objects`]), each with its track's
//! id ([`crate::tracking`]), and `~/output/tracked_objects` the confirmed tracks
//! ([`crate::pipeline::tracked_objects`]). Inference runs only while at least one of them has a
//! subscriber.
//!
//! A best-effort input matches reliable and best-effort publishers alike; the reliable inputs
//! (TF, map) need reliable publishers, as `tf2` and map servers are. Transient local: RustDDS
//! keeps the last `depth` samples of a transient-local writer and sends them to a reader that
//! matches later (the reader must ask for transient local too), so a node started after the
//! map and `/tf_static` were published still receives them, from RustDDS and from Cyclone DDS
//! publishers alike (tested).

use ros2_client::{
    qos::{Durability, History, WhenFull},
    QosProfile,
};

use crate::pipeline::{CAMERA_COMPRESSED_SUFFIX, CAMERA_IMAGE_SUFFIX, CAMERA_INFO_SUFFIX};

/// The private names the node subscribes and publishes (remappable).
pub const POINTCLOUD: &str = "~/input/pointcloud";
pub const MAP: &str = "~/input/map";
/// The map's road and lane layers as one `nav_msgs/OccupancyGrid` each (0–100), for stacks
/// whose map server publishes occupancy grids; the newest map message of any kind is used.
pub const MAP_ROAD: &str = "~/input/map/road";
pub const MAP_LANE: &str = "~/input/map/lane";
pub const TF: &str = "/tf";
pub const TF_STATIC: &str = "/tf_static";
pub use crate::pipeline::{
    ACTORS_TOPIC as ACTORS, MARKERS_TOPIC as MARKERS, OBJECTS_TOPIC as OBJECTS,
    TRACKED_OBJECTS_TOPIC as TRACKED_OBJECTS,
};
pub const PROCESSING_TIME: &str = "~/debug/processing_time_ms";
pub const PIPELINE_LATENCY: &str = "~/debug/pipeline_latency_ms";
pub const DIAGNOSTICS: &str = "/diagnostics";

/// The private names of camera `name`'s topics: (raw image, compressed image, camera info).
pub fn camera_topics(name: &str) -> (String, String, String) {
    let base = format!("~/input/camera/{name}");
    (
        format!("{base}{CAMERA_IMAGE_SUFFIX}"),
        format!("{base}{CAMERA_COMPRESSED_SUFFIX}"),
        format!("{base}{CAMERA_INFO_SUFFIX}"),
    )
}

/// Sensor data: best effort, the newest few samples.
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 5 })
}

/// Latched data (map, static transforms): reliable, transient local.
pub fn latched_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth })
}

/// Streams that must not be lost (TF, outputs): reliable, volatile.
pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .history(History::KeepLast { depth })
}
