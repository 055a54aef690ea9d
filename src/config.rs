//! Parameters in ROS 2's YAML format (`node_name: ros__parameters: {...}`), typed.
//!
//! A file may hold several node sections; `/**` applies to every node and a section named for
//! the node overrides it. Nested maps and dotted keys (`bev.resolution_m: 0.2`) are equivalent,
//! as in ROS 2, so command-line overrides (`-p bev.resolution_m:=0.2`) merge the same way.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use serde_yaml_ng::{Mapping, Value};
use thiserror::Error;

use crate::bev::{voxelizer::InvalidConfig, VoxelizerConfig};
use crate::files::{self, FileError};
use crate::sweeps::SweepConfig;

/// Largest parameter file read [bytes].
const MAX_PARAMS_FILE_BYTES: u64 = 1 << 20;
/// Most `.`-separated parts of a parameter name (ours have three): nesting a name is
/// recursive, so a name of thousands of parts must be refused, not followed.
const MAX_NAME_PARTS: usize = 16;

/// Errors reading or checking parameters.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("parameter file {path} is not valid YAML: {source}")]
    Yaml {
        path: PathBuf,
        source: serde_yaml_ng::Error,
    },
    #[error("parameter file {path}: {reason}")]
    Layout { path: PathBuf, reason: String },
    #[error("parameters: {0}")]
    Invalid(String),
    #[error(transparent)]
    OutOfRange(#[from] InvalidConfig),
}

/// Flattened parameters: dotted name → value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosParams {
    values: BTreeMap<String, Value>,
}

impl RosParams {
    /// Reads the sections of `path` that apply to `node_name` (`/**` first, then the node's own).
    pub fn from_file(path: &Path, node_name: &str) -> Result<Self, ConfigError> {
        let text = files::read_text(path, MAX_PARAMS_FILE_BYTES, "parameter file")?;
        let root: Value = serde_yaml_ng::from_str(&text).map_err(|source| ConfigError::Yaml {
            path: path.to_owned(),
            source,
        })?;
        let layout = |reason: String| ConfigError::Layout {
            path: path.to_owned(),
            reason,
        };
        let Value::Mapping(nodes) = root else {
            return Err(layout(
                "expected a map of node names at the top level".into(),
            ));
        };
        let mut params = Self::default();
        let own_names = [
            node_name.to_owned(),
            format!("/{}", node_name.trim_start_matches('/')),
        ];
        for wanted in ["/**"]
            .into_iter()
            .chain(own_names.iter().map(String::as_str))
        {
            let Some(section) = nodes.get(wanted) else {
                continue;
            };
            let body = section
                .get("ros__parameters")
                .ok_or_else(|| layout(format!("section `{wanted}` has no `ros__parameters`")))?;
            let Value::Mapping(map) = body else {
                return Err(layout(format!("`{wanted}.ros__parameters` is not a map")));
            };
            flatten("", map, &mut params.values).map_err(|e| match e {
                ConfigError::Invalid(reason) => layout(reason),
                other => other,
            })?;
        }
        Ok(params)
    }

    /// Sets one parameter from a `name:=value` override; the value is parsed as YAML.
    pub fn set_override(&mut self, assignment: &str) -> Result<(), ConfigError> {
        let (name, value) = assignment.split_once(":=").ok_or_else(|| {
            ConfigError::Invalid(format!("`{assignment}` is not of the form name:=value"))
        })?;
        check_name(name)?;
        let value = serde_yaml_ng::from_str(value)
            .map_err(|e| ConfigError::Invalid(format!("value of `{name}`: {e}")))?;
        self.values.insert(name.to_owned(), value);
        Ok(())
    }

    /// The parameters under `prefix` (e.g. `bev`) as a typed section; absent keys keep defaults.
    pub fn section<T: DeserializeOwned>(&self, prefix: &str) -> Result<T, ConfigError> {
        let mut nested = Mapping::new();
        let dotted = format!("{prefix}.");
        for (name, value) in &self.values {
            if let Some(rest) = name.strip_prefix(&dotted) {
                insert_nested(&mut nested, rest, value.clone());
            }
        }
        serde_yaml_ng::from_value(Value::Mapping(nested))
            .map_err(|e| ConfigError::Invalid(format!("section `{prefix}`: {e}")))
    }
}

fn check_name(name: &str) -> Result<(), ConfigError> {
    let parts = name.split('.').count();
    if parts > MAX_NAME_PARTS {
        let shown: String = name.chars().take(40).collect();
        return Err(ConfigError::Invalid(format!(
            "parameter name `{shown}…` has {parts} parts, more than {MAX_NAME_PARTS}"
        )));
    }
    Ok(())
}

fn flatten(
    prefix: &str,
    map: &Mapping,
    out: &mut BTreeMap<String, Value>,
) -> Result<(), ConfigError> {
    for (key, value) in map {
        let key = match key {
            Value::String(s) => s.clone(),
            other => serde_yaml_ng::to_string(other)
                .unwrap_or_default()
                .trim()
                .to_owned(),
        };
        let name = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        check_name(&name)?;
        match value {
            Value::Mapping(inner) => flatten(&name, inner, out)?,
            leaf => {
                out.insert(name, leaf.clone());
            }
        }
    }
    Ok(())
}

fn insert_nested(map: &mut Mapping, dotted: &str, value: Value) {
    match dotted.split_once('.') {
        None => {
            map.insert(Value::String(dotted.to_owned()), value);
        }
        Some((head, rest)) => {
            let entry = map
                .entry(Value::String(head.to_owned()))
                .or_insert_with(|| Value::Mapping(Mapping::new()));
            if !entry.is_mapping() {
                *entry = Value::Mapping(Mapping::new());
            }
            if let Value::Mapping(inner) = entry {
                insert_nested(inner, rest, value);
            }
        }
    }
}

/// The perception front end's settings: BEV representation and sweep buffer.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PerceptionConfig {
    pub bev: VoxelizerConfig,
    pub sweeps: SweepConfig,
}

impl PerceptionConfig {
    /// The node name whose sections a parameter file is read for.
    pub const NODE_NAME: &'static str = "interaction_transformer";

    /// Reads and validates the `bev` and `sweeps` sections.
    pub fn from_params(params: &RosParams) -> Result<Self, ConfigError> {
        let config = Self {
            bev: params.section("bev")?,
            sweeps: params.section("sweeps")?,
        };
        config.bev.validate()?;
        Ok(config)
    }

    /// Reads a parameter file (see [`RosParams::from_file`]).
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_params(&RosParams::from_file(path, Self::NODE_NAME)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> tempfile::NamedTempFile {
        let file = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(file.path(), text).unwrap();
        file
    }

    #[test]
    fn node_section_overrides_wildcard_and_dotted_keys_equal_nested() {
        let file = write(
            "/**:\n  ros__parameters:\n    bev:\n      grid:\n        resolution_m: 0.5\n      max_sweeps: 3\n\
             interaction_transformer:\n  ros__parameters:\n    bev.max_sweeps: 5\n    sweeps:\n      fixed_frame: odom\n",
        );
        let config = PerceptionConfig::from_file(file.path()).unwrap();
        assert_eq!(config.bev.grid.resolution_m, 0.5);
        assert_eq!(config.bev.max_sweeps, 5);
        assert_eq!(config.sweeps.fixed_frame, "odom");
        assert_eq!(
            config.bev.z_bin_m,
            VoxelizerConfig::default().z_bin_m,
            "absent keys keep defaults"
        );
    }

    #[test]
    fn overrides_unknown_keys_and_ranges_are_reported_by_name() {
        let file =
            write("/**:\n  ros__parameters:\n    bev:\n      grid:\n        resolution_mm: 0.5\n");
        let err = PerceptionConfig::from_file(file.path())
            .unwrap_err()
            .to_string();
        assert!(err.contains("resolution_mm"), "{err}");

        let mut params = RosParams::default();
        params.set_override("bev.z_bin_m:=-1").unwrap();
        let err = PerceptionConfig::from_params(&params)
            .unwrap_err()
            .to_string();
        assert!(err.contains("bev.z_bin_m") && err.contains("> 0"), "{err}");
        assert!(params.set_override("bev.z_bin_m=1").is_err());
    }

    #[test]
    fn a_parameter_name_of_half_a_million_parts_is_refused() {
        let deep = format!("bev{}:=1", ".a".repeat(500_000));
        let err = RosParams::default().set_override(&deep).unwrap_err();
        assert!(err.to_string().contains("more than 16"), "{err}");
        // YAML's explicit-key form takes a key of any length.
        let key = &deep[..deep.len() - 3];
        let file = write(&format!(
            "/**:\n  ros__parameters:\n    ? \"{key}\"\n    : 1\n"
        ));
        let err = RosParams::from_file(file.path(), "n").unwrap_err();
        assert!(err.to_string().contains("more than 16"), "{err}");
        // Sixteen parts still nest.
        let mut params = RosParams::default();
        params
            .set_override(&format!("bev{}:=1", ".a".repeat(15)))
            .unwrap();
        assert!(params.section::<serde_yaml_ng::Value>("bev").is_ok());
    }

    #[test]
    fn an_alias_bomb_is_refused_not_expanded() {
        // "Billion laughs": ten levels of ten aliases each would expand to 10^10 strings. The
        // YAML parser caps alias jumps at 100 per event of the document (a few kB here).
        let mut text = String::from("a0: &a0 [lol]\n");
        for i in 1..=10 {
            let aliases = vec![format!("*a{}", i - 1); 10].join(", ");
            text += &format!("a{i}: &a{i} [{aliases}]\n");
        }
        text += "/**:\n  ros__parameters:\n    node:\n      cameras: *a10\n";
        let err = RosParams::from_file(write(&text).path(), "n").unwrap_err();
        assert!(matches!(err, ConfigError::Yaml { .. }), "{err}");
        assert!(err.to_string().contains("repetition limit"), "{err}");
    }

    #[test]
    fn malformed_files_are_errors() {
        assert!(matches!(
            PerceptionConfig::from_file(write("[1, 2]").path()),
            Err(ConfigError::Layout { .. })
        ));
        assert!(matches!(
            PerceptionConfig::from_file(write("a: [").path()),
            Err(ConfigError::Yaml { .. })
        ));
        assert!(matches!(
            PerceptionConfig::from_file(write("/**:\n  params: {}\n").path()),
            Err(ConfigError::Layout { .. })
        ));
        assert!(matches!(
            PerceptionConfig::from_file(Path::new("/nonexistent/x.yaml")),
            Err(ConfigError::File(FileError::Io { .. }))
        ));
    }

    #[test]
    fn shipped_parameter_files_are_valid() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("params");
        let compact = PerceptionConfig::from_file(&root.join("compact.param.yaml")).unwrap();
        let paper = PerceptionConfig::from_file(&root.join("paper.param.yaml")).unwrap();
        assert_eq!((paper.bev.grid.rows(), paper.bev.grid.cols()), (640, 640));
        assert_eq!(paper.bev.grid.resolution_m, 0.15625);
        assert_eq!(paper.bev.max_sweeps, 10);
        assert!(compact.bev.grid.rows() < paper.bev.grid.rows());
    }
}
