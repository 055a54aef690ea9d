//! The node's deployment parameters (the `node` section). The model-tied `bev` and `sweeps`
//! settings come with the weights (their `config.json`), so the BEV layout they were trained on
//! cannot drift; `node.perception_params` may name a parameter file with those sections, which
//! must then match the weights (Autoware keeps `*.param.yaml` and the ML package apart the same
//! way).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::box_fit::BoxFitConfig;
use crate::config::{ConfigError, PerceptionConfig, RosParams};
use crate::map::Lanelet2Options;
use crate::ros::args::{NodeArgs, DEFAULT_NODE_NAME};
use crate::tracking::TrackerConfig;

/// Which image message the cameras publish.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraTransport {
    /// `sensor_msgs/Image` on `~/input/camera/<name>/image`.
    #[default]
    Raw,
    /// `sensor_msgs/CompressedImage` on `~/input/camera/<name>/image/compressed`.
    Compressed,
}

/// The `node` parameter section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    /// Model weights; when the file is absent the node runs the front end only.
    pub weights: PathBuf,
    /// A parameter file with `bev` and `sweeps` sections; empty: the weights' own. With weights
    /// it must match them; without, it configures the front end alone.
    pub perception_params: Option<PathBuf>,
    /// Camera names; each subscribes `~/input/camera/<name>/{image,camera_info}`. Empty:
    /// LiDAR only.
    pub cameras: Vec<String>,
    pub camera_transport: CameraTransport,
    /// A camera image is given to the model only if its stamp is this close to the sweep's [s].
    pub camera_tolerance_s: f64,
    /// How often `/diagnostics` is published [s].
    pub diagnostics_period_s: f64,
    /// At most one log line per kind of problem per this period [s].
    pub warn_period_s: f64,
    /// TF, map and camera messages waiting for the worker; beyond this the oldest that is not
    /// latched (static TF, the map) is dropped.
    pub input_queue_depth: usize,
    /// The same queue's bound in memory [MiB].
    pub input_queue_max_mib: usize,
    /// Largest DDS sample taken [MiB]: a larger one is dropped while its fragments arrive,
    /// before any memory is set aside for it.
    pub max_sample_mib: usize,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            weights: "weights/compact/model.bpk".into(),
            perception_params: None,
            cameras: vec![],
            camera_transport: CameraTransport::Raw,
            camera_tolerance_s: 0.05,
            diagnostics_period_s: 1.0,
            warn_period_s: 5.0,
            input_queue_depth: 1024,
            input_queue_max_mib: 256,
            max_sample_mib: 128,
        }
    }
}

impl NodeConfig {
    /// Checks every value against its range; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let range = |key: &str, value: f64, low: f64, high: f64| {
            if value.is_finite() && value > low && value <= high {
                Ok(())
            } else {
                Err(ConfigError::Invalid(format!(
                    "node.{key} = {value}: expected {low} < value <= {high}"
                )))
            }
        };
        range("diagnostics_period_s", self.diagnostics_period_s, 0.0, 60.0)?;
        range("warn_period_s", self.warn_period_s, 0.0, 3600.0)?;
        if !(self.camera_tolerance_s.is_finite() && (0.0..=1.0).contains(&self.camera_tolerance_s))
        {
            return Err(ConfigError::Invalid(format!(
                "node.camera_tolerance_s = {}: expected 0 <= value <= 1",
                self.camera_tolerance_s
            )));
        }
        let count = |key: &str, value: usize, high: usize| {
            if (1..=high).contains(&value) {
                Ok(())
            } else {
                Err(ConfigError::Invalid(format!(
                    "node.{key} = {value}: expected 1 <= value <= {high}"
                )))
            }
        };
        count("input_queue_depth", self.input_queue_depth, 100_000)?;
        count("input_queue_max_mib", self.input_queue_max_mib, 65_536)?;
        count("max_sample_mib", self.max_sample_mib, 4095)?;
        if self.cameras.len() > 16 {
            return Err(ConfigError::Invalid(format!(
                "node.cameras has {} entries: expected at most 16",
                self.cameras.len()
            )));
        }
        for name in &self.cameras {
            let valid = name.starts_with(|c: char| c.is_ascii_alphabetic())
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !valid {
                return Err(ConfigError::Invalid(format!(
                    "node.cameras entry `{name}`: expected a name of letters, digits and `_`"
                )));
            }
        }
        Ok(())
    }
}

/// The `map` parameter section: a map the node reads from a file at start, instead of the
/// map messages on `~/input/map`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapParams {
    /// A Lanelet2 `.osm` map in the `map` frame, rasterized once at start; unset or empty: the
    /// map comes from `~/input/map`.
    pub lanelet2_path: Option<PathBuf>,
    /// `[latitude, longitude]` [deg] of the `map` frame's origin, for maps whose nodes have
    /// lat/lon but no `local_x`/`local_y`.
    pub lanelet2_origin_deg: Option<Vec<f64>>,
    /// Cell side of the rasterized road and lane layers [m], [0.05, 2].
    pub lanelet2_resolution_m: f64,
    /// Also subscribe `~/input/map/road` and `~/input/map/lane` (`nav_msgs/OccupancyGrid`,
    /// one layer each), for map servers that publish occupancy grids. Off by default, so a
    /// DDS Security policy need not grant topics a stack does not use.
    pub occupancy_grids: bool,
}

impl Default for MapParams {
    fn default() -> Self {
        Self {
            lanelet2_path: None,
            lanelet2_origin_deg: None,
            lanelet2_resolution_m: Lanelet2Options::default().resolution_m,
            occupancy_grids: false,
        }
    }
}

impl MapParams {
    /// The Lanelet2 file and how to read it, if one is set; the error names the key.
    pub fn lanelet2(&self) -> Result<Option<(PathBuf, Lanelet2Options)>, ConfigError> {
        let Some(path) = self
            .lanelet2_path
            .as_ref()
            .filter(|p| !p.as_os_str().is_empty())
        else {
            return Ok(None);
        };
        let resolution_m = self.lanelet2_resolution_m;
        if !(resolution_m.is_finite() && (0.05..=2.0).contains(&resolution_m)) {
            return Err(ConfigError::Invalid(format!(
                "map.lanelet2_resolution_m = {resolution_m}: expected 0.05 <= value <= 2"
            )));
        }
        let origin_deg = match self.lanelet2_origin_deg.as_deref() {
            None | Some([]) => None,
            Some(&[lat, lon])
                if (-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon) =>
            {
                Some([lat, lon])
            }
            Some(other) => {
                return Err(ConfigError::Invalid(format!(
                    "map.lanelet2_origin_deg = {other:?}: expected [latitude, longitude] in \
                     degrees"
                )))
            }
        };
        let options = Lanelet2Options {
            origin_deg,
            resolution_m,
            ..Lanelet2Options::default()
        };
        Ok(Some((path.clone(), options)))
    }
}

/// Everything the node is configured with.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    pub node: NodeConfig,
    /// `box_fit:` and `tracker:` sections: the detections' boxes fitted to the returns, and
    /// how actors keep their ids across frames.
    pub detections: DetectionParams,
    /// `map:` section: a map file instead of map messages.
    pub map: MapParams,
    /// From `node.perception_params`; `None`: the weights' own (the default front end
    /// without weights).
    pub perception: Option<PerceptionConfig>,
}

impl NodeSettings {
    /// Reads the `--params-file` (if any) and `-p` overrides, then the perception file the
    /// `node` section names, if any (with the same overrides on top), and validates both.
    pub fn load(args: &NodeArgs) -> Result<Self, ConfigError> {
        let mut params = match &args.params_file {
            Some(path) => RosParams::from_file(path, &args.node_name)?,
            None => RosParams::default(),
        };
        apply_overrides(&mut params, &args.param_overrides)?;
        let node: NodeConfig = params.section("node")?;
        node.validate()?;
        let detections = DetectionParams::from_params(&params)?;
        let map: MapParams = params.section("map")?;
        map.lanelet2()?;
        let perception = match &node.perception_params {
            Some(path) => {
                let mut params = RosParams::from_file(path, PerceptionConfig::NODE_NAME)?;
                apply_overrides(&mut params, &args.param_overrides)?;
                Some(PerceptionConfig::from_params(&params)?)
            }
            None => {
                // Without a file they would apply to nothing: the BEV input is the weights'.
                let perception_override = args
                    .param_overrides
                    .iter()
                    .find(|o| o.starts_with("bev.") || o.starts_with("sweeps."));
                if let Some(o) = perception_override {
                    return Err(ConfigError::Invalid(format!(
                        "`-p {o}`: the BEV input comes with the weights; to change it, name a \
                         parameter file with `-p node.perception_params:=FILE` (it must match \
                         the weights)"
                    )));
                }
                None
            }
        };
        Ok(Self {
            node,
            detections,
            map,
            perception,
        })
    }

    /// The weights file, if it exists.
    pub fn existing_weights(&self) -> Option<&Path> {
        Some(self.node.weights.as_path()).filter(|p| p.is_file())
    }
}

/// What the node does with the model's detections: the `box_fit` and `tracker` sections.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DetectionParams {
    pub box_fit: BoxFitConfig,
    pub tracker: TrackerConfig,
}

impl DetectionParams {
    /// The sections of the node's parameter file `path` (what `itx replay` and `itx eval` take
    /// to fit and track as the node does), or the defaults without a file.
    pub fn load(path: Option<&Path>) -> Result<Self, ConfigError> {
        match path {
            Some(path) => Self::from_params(&RosParams::from_file(path, DEFAULT_NODE_NAME)?),
            None => Ok(Self::default()),
        }
    }

    fn from_params(params: &RosParams) -> Result<Self, ConfigError> {
        let invalid = |e: &dyn std::fmt::Display| ConfigError::Invalid(e.to_string());
        let box_fit: BoxFitConfig = params.section("box_fit")?;
        box_fit.validate().map_err(|e| invalid(&e))?;
        let tracker: TrackerConfig = params.section("tracker")?;
        tracker.validate().map_err(|e| invalid(&e))?;
        Ok(Self { box_fit, tracker })
    }
}

fn apply_overrides(params: &mut RosParams, overrides: &[String]) -> Result<(), ConfigError> {
    overrides.iter().try_for_each(|o| params.set_override(o))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
    }

    fn load(extra: &[&str]) -> Result<NodeSettings, ConfigError> {
        let perception = format!(
            "node.perception_params:={}",
            repo("params/compact.param.yaml").display()
        );
        let mut line = vec!["--ros-args", "-p", perception.as_str()];
        line.extend_from_slice(extra);
        NodeSettings::load(&NodeArgs::parse(line).unwrap())
    }

    /// The error `load(extra)` refuses with.
    fn refusal(extra: &[&str]) -> String {
        load(extra).unwrap_err().to_string()
    }

    #[test]
    fn shipped_node_file_loads_and_overrides_reach_both_sections() {
        let file = repo("params/node.yaml");
        let file = file.to_str().unwrap();
        let settings = load(&[
            "--params-file",
            file,
            "-p",
            "node.cameras:=[front, rear]",
            "-p",
            "bev.max_sweeps:=3",
        ])
        .unwrap();
        assert_eq!(settings.node.cameras, vec!["front", "rear"]);
        assert_eq!(
            settings.node.weights,
            PathBuf::from("weights/compact/model.bpk")
        );
        assert_eq!(settings.perception.unwrap().bev.max_sweeps, 3);
        assert_eq!(
            settings.node.diagnostics_period_s,
            NodeConfig::default().diagnostics_period_s
        );
        assert_eq!(
            settings.detections,
            DetectionParams::default(),
            "the shipped box_fit and tracker sections are the defaults"
        );
    }

    #[test]
    fn out_of_range_values_name_the_key_and_range() {
        let err = refusal(&["-p", "node.diagnostics_period_s:=0"]);
        assert!(
            err.contains("node.diagnostics_period_s") && err.contains("0 < value <= 60"),
            "{err}"
        );
        let err = refusal(&["-p", "node.camera_tolerance_s:=.nan"]);
        assert!(err.contains("node.camera_tolerance_s"), "{err}");
        let err = refusal(&["-p", "node.input_queue_depth:=0"]);
        assert!(err.contains("node.input_queue_depth"), "{err}");
        let err = refusal(&["-p", "node.cameras:=[front/left]"]);
        assert!(err.contains("front/left"), "{err}");
        let err = refusal(&["-p", "node.camera_fps:=3"]);
        assert!(err.contains("camera_fps"), "{err}");
        let err = refusal(&["-p", "node.camera_transport:=h264"]);
        assert!(err.contains("h264"), "{err}");
        let err = refusal(&["-p", "bev.z_bin_m:=-1"]);
        assert!(err.contains("bev.z_bin_m"), "{err}");
        let err = refusal(&["-p", "box_fit.max_shift_m:=5"]);
        assert!(
            err.contains("box_fit") && err.contains("max_shift_m 5"),
            "{err}"
        );
    }

    #[test]
    fn perception_overrides_without_a_perception_file_are_refused() {
        let args = NodeArgs::parse(["--ros-args", "-p", "bev.max_sweeps:=3"]).unwrap();
        let err = NodeSettings::load(&args).unwrap_err().to_string();
        assert!(err.contains("comes with the weights"), "{err}");
        let args = NodeArgs::parse(["--ros-args", "-p", "node.warn_period_s:=2"]).unwrap();
        assert_eq!(NodeSettings::load(&args).unwrap().perception, None);
    }

    #[test]
    fn missing_weights_are_reported_as_absent() {
        let settings = load(&["-p", "node.weights:=/nonexistent/w.bpk"]).unwrap();
        assert_eq!(settings.existing_weights(), None);
        let this_file = repo("Cargo.toml");
        let arg = format!("node.weights:={}", this_file.display());
        let settings = load(&["-p", &arg]).unwrap();
        assert_eq!(settings.existing_weights(), Some(this_file.as_path()));
    }
}
