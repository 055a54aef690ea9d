//! The node's counters and their `/diagnostics` report: one `DiagnosticStatus` whose values
//! are every counter, so `rqt_robot_monitor` or Foxglove show what happened to the input.

use crate::frontend::FrontendCounters;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::ros::msgs::std_msgs::Header;

/// Everything the node counts, front end included.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NodeCounters {
    pub frontend: FrontendCounters,
    /// Sweeps replaced by a newer one while the worker was busy (newest wins).
    pub sweeps_superseded: u64,
    /// TF / map / camera messages dropped because the worker's queue was over its bounds.
    pub input_queue_overflows: u64,
    /// Camera images and infos, and maps, replaced by a newer one before the worker applied them.
    pub inputs_superseded: u64,
    /// DDS samples that did not deserialize as their topic's type.
    pub undecodable_samples: u64,
    pub camera_errors: u64,
    /// Frames whose debug topics were published.
    pub frames_published: u64,
    pub predictions: u64,
    /// Of the predictions, those into which the detector fused a camera and the others.
    pub frames_fused: u64,
    pub frames_lidar_only: u64,
    /// Frames not given to the model because nobody subscribed to any `~/output/*`.
    pub predictions_skipped_unsubscribed: u64,
    pub prediction_errors: u64,
}

impl NodeCounters {
    fn key_values(&self) -> Vec<(&'static str, u64)> {
        let f = &self.frontend;
        vec![
            ("sweeps_received", f.sweeps_received),
            ("frames_built", f.frames_built),
            ("frames_published", self.frames_published),
            ("frames_without_map", f.frames_without_map),
            ("sweeps_without_transform", f.sweeps_without_transform),
            ("sweeps_superseded", self.sweeps_superseded),
            ("malformed_messages", f.malformed_messages),
            ("undecodable_samples", self.undecodable_samples),
            ("point_cloud_errors", f.point_cloud_errors),
            ("tf_errors", f.tf_errors),
            ("map_errors", f.map_errors),
            ("camera_errors", self.camera_errors),
            ("time_jumps_back", f.time_jumps_back),
            ("input_queue_overflows", self.input_queue_overflows),
            ("inputs_superseded", self.inputs_superseded),
            ("predictions", self.predictions),
            ("frames_fused", self.frames_fused),
            ("frames_lidar_only", self.frames_lidar_only),
            (
                "predictions_skipped_unsubscribed",
                self.predictions_skipped_unsubscribed,
            ),
            ("prediction_errors", self.prediction_errors),
        ]
    }
}

/// What the report says besides the counters.
#[derive(Debug, Clone, Copy)]
pub struct Health<'a> {
    pub has_model: bool,
    pub has_map: bool,
    /// Processing time of the newest frame [ms].
    pub last_processing_time_ms: Option<f64>,
    /// The sweep topic, while no sweep arrives on it.
    pub silent_input: Option<&'a str>,
}

/// The `/diagnostics` message for `node_fqn` at wall-clock time `stamp`.
pub fn diagnostic_array(
    node_fqn: &str,
    stamp: Time,
    counters: &NodeCounters,
    health: Health<'_>,
) -> DiagnosticArray {
    let mut problems = vec![];
    if let Some(topic) = health.silent_input {
        problems.push(format!(
            "no sweep for {} s on {topic}",
            super::silence::SILENCE_AFTER.as_secs()
        ));
    }
    if !health.has_model {
        problems.push("no model: front end only, no ~/output/*".to_owned());
    }
    if !health.has_map {
        problems.push("no map received: map channels are zero".to_owned());
    }
    let (level, message) = if problems.is_empty() {
        (DiagnosticStatus::OK, "running".to_owned())
    } else {
        (DiagnosticStatus::WARN, problems.join("; "))
    };
    let mut values: Vec<KeyValue> = counters
        .key_values()
        .into_iter()
        .map(|(key, value)| KeyValue {
            key: key.into(),
            value: value.to_string(),
        })
        .collect();
    values.push(KeyValue {
        key: "last_processing_time_ms".into(),
        value: health
            .last_processing_time_ms
            .map_or_else(String::new, |ms| format!("{ms:.3}")),
    });
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: pipeline", node_fqn.trim_start_matches('/')),
            message,
            hardware_id: node_fqn.to_owned(),
            values,
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_lists_every_counter_and_warns_without_model_or_map() {
        let counters = NodeCounters {
            frontend: FrontendCounters {
                sweeps_received: 7,
                sweeps_without_transform: 2,
                ..Default::default()
            },
            sweeps_superseded: 3,
            ..Default::default()
        };
        let health = Health {
            has_model: false,
            has_map: true,
            last_processing_time_ms: Some(1.25),
            silent_input: Some("/perception/itx/input/pointcloud"),
        };
        let array = diagnostic_array("/perception/itx", Time::from_nanos(5), &counters, health);
        let status = &array.status[0];
        assert_eq!(status.level, DiagnosticStatus::WARN);
        assert!(status.message.contains("no model"), "{}", status.message);
        assert!(
            status
                .message
                .contains("no sweep for 5 s on /perception/itx/input/pointcloud"),
            "{}",
            status.message
        );
        assert_eq!(status.name, "perception/itx: pipeline");
        let value = |key: &str| {
            status
                .values
                .iter()
                .find(|kv| kv.key == key)
                .map(|kv| kv.value.as_str())
        };
        assert_eq!(value("sweeps_received"), Some("7"));
        assert_eq!(value("sweeps_without_transform"), Some("2"));
        assert_eq!(value("sweeps_superseded"), Some("3"));
        assert_eq!(value("last_processing_time_ms"), Some("1.250"));
        assert_eq!(status.values.len(), counters.key_values().len() + 1);
        let healthy = Health {
            has_model: true,
            silent_input: None,
            ..health
        };
        let array = diagnostic_array("/itx", Time::default(), &counters, healthy);
        assert_eq!(array.status[0].level, DiagnosticStatus::OK);
    }
}
