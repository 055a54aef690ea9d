//! The ROS 2 command line of the node (`--ros-args -r from:=to -p name:=value --params-file
//! FILE`), and ROS 2 name resolution: `~/x` is private to the node, `x` is relative to its
//! namespace, `/x` is absolute; remapping rules are expanded the same way and matched on the
//! fully qualified name, first rule wins (as rcl does).

use std::path::PathBuf;

use thiserror::Error;

/// The node's name when `__node:=` does not rename it.
pub const DEFAULT_NODE_NAME: &str = "interaction_transformer";

/// A bad command line or an invalid ROS name.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum RosArgsError {
    #[error("unexpected argument `{0}` (node arguments go after --ros-args)")]
    Unexpected(String),
    #[error("`{0}` needs a value")]
    MissingValue(String),
    #[error(
        "unknown ROS argument `{0}` (expected -r, -p, --params-file, --log-level or --enclave)"
    )]
    UnknownFlag(String),
    #[error("remapping `{0}` is not of the form from:=to")]
    BadRemap(String),
    #[error(
        "remapping `{rule}` starts with your home directory {home}: the shell expanded `~`; \
         quote the rule, e.g. -r '~/input/pointcloud:=/lidar/points'"
    )]
    TildeExpanded { rule: String, home: String },
    #[error("only one --params-file is supported, got `{first}` and `{second}`")]
    SeveralParamFiles { first: PathBuf, second: PathBuf },
    #[error("invalid ROS name `{name}`: {reason}")]
    BadName { name: String, reason: &'static str },
}

/// What the ROS arguments say about the node: its name, namespace, remappings and parameters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeArgs {
    /// Absolute namespace, `/` by default (`-r __ns:=/perception`).
    pub namespace: String,
    /// Base name (`-r __node:=name`).
    pub node_name: String,
    /// Topic remappings in command-line order, unexpanded (`~/input/pointcloud`, `/lidar`).
    pub remaps: Vec<(String, String)>,
    pub params_file: Option<PathBuf>,
    /// `name:=value` parameter overrides in command-line order (later ones win).
    pub param_overrides: Vec<String>,
    /// `--log-level` as given (applied by the caller's logger).
    pub log_level: Option<String>,
    /// `-e` / `--enclave`: the SROS2 enclave of the node's participant, used when
    /// `ROS_SECURITY_ENABLE=true` (see [`crate::ros::security`]).
    pub enclave: Option<String>,
}

impl Default for NodeArgs {
    fn default() -> Self {
        Self {
            namespace: "/".into(),
            node_name: DEFAULT_NODE_NAME.into(),
            remaps: vec![],
            params_file: None,
            param_overrides: vec![],
            log_level: None,
            enclave: None,
        }
    }
}

impl NodeArgs {
    /// Parses the node's arguments: any number of `--ros-args ... [--]` sections; nothing
    /// outside them is accepted.
    pub fn parse<S: AsRef<str>>(args: impl IntoIterator<Item = S>) -> Result<Self, RosArgsError> {
        Self::parse_with_home(args, std::env::var("HOME").ok().as_deref())
    }

    /// [`Self::parse`], refusing remappings that start with `home` (a `~` the shell expanded).
    fn parse_with_home<S: AsRef<str>>(
        args: impl IntoIterator<Item = S>,
        home: Option<&str>,
    ) -> Result<Self, RosArgsError> {
        let mut parsed = Self::default();
        let mut in_ros_args = false;
        let mut args = args.into_iter().map(|a| a.as_ref().to_owned());
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--ros-args" => in_ros_args = true,
                "--" if in_ros_args => in_ros_args = false,
                _ if !in_ros_args => return Err(RosArgsError::Unexpected(arg)),
                "-r" | "--remap" => {
                    let rule = args.next().ok_or(RosArgsError::MissingValue(arg))?;
                    if let Some(home) = home.filter(|h| h.len() > 1) {
                        if rule.starts_with(&format!("{}/", home.trim_end_matches('/'))) {
                            return Err(RosArgsError::TildeExpanded {
                                rule,
                                home: home.to_owned(),
                            });
                        }
                    }
                    parsed.add_remap(&rule)?;
                }
                "-p" | "--param" => {
                    let value = args.next().ok_or(RosArgsError::MissingValue(arg))?;
                    parsed.param_overrides.push(value);
                }
                "--params-file" => {
                    let path = PathBuf::from(args.next().ok_or(RosArgsError::MissingValue(arg))?);
                    if let Some(first) = parsed.params_file.replace(path.clone()) {
                        return Err(RosArgsError::SeveralParamFiles {
                            first,
                            second: path,
                        });
                    }
                }
                "--log-level" => {
                    parsed.log_level = Some(args.next().ok_or(RosArgsError::MissingValue(arg))?);
                }
                "-e" | "--enclave" => {
                    parsed.enclave = Some(args.next().ok_or(RosArgsError::MissingValue(arg))?);
                }
                _ => return Err(RosArgsError::UnknownFlag(arg)),
            }
        }
        validate_absolute(&parsed.namespace, true)?;
        validate_token(&parsed.node_name, &parsed.node_name)?;
        for (from, to) in &parsed.remaps {
            parsed.expand(from)?;
            parsed.expand(to)?;
        }
        Ok(parsed)
    }

    fn add_remap(&mut self, rule: &str) -> Result<(), RosArgsError> {
        let (from, to) = rule
            .split_once(":=")
            .ok_or_else(|| RosArgsError::BadRemap(rule.to_owned()))?;
        // `node:from:=to` applies to the named node only.
        let from = match from.split_once(':') {
            Some((node, rest)) if node == self.node_name => rest,
            Some(_) => return Ok(()),
            None => from,
        };
        match from {
            "__ns" => {
                self.namespace = if to.len() > 1 {
                    to.trim_end_matches('/').to_owned()
                } else {
                    to.to_owned()
                }
            }
            "__node" | "__name" => self.node_name = to.to_owned(),
            _ if from.is_empty() || to.is_empty() => {
                return Err(RosArgsError::BadRemap(rule.to_owned()))
            }
            _ => self.remaps.push((from.to_owned(), to.to_owned())),
        }
        Ok(())
    }

    /// The node's fully qualified name, e.g. `/perception/interaction_transformer`.
    pub fn fully_qualified_name(&self) -> String {
        join(&self.namespace, &self.node_name)
    }

    /// The fully qualified topic a name in the code resolves to, remappings applied.
    pub fn resolve(&self, name: &str) -> Result<String, RosArgsError> {
        let expanded = self.expand(name)?;
        for (from, to) in &self.remaps {
            if self.expand(from)? == expanded {
                return self.expand(to);
            }
        }
        Ok(expanded)
    }

    /// Expands `~`, relative and absolute names to a fully qualified name.
    fn expand(&self, name: &str) -> Result<String, RosArgsError> {
        let full = if name == "~" {
            self.fully_qualified_name()
        } else if let Some(private) = name.strip_prefix("~/") {
            join(&self.fully_qualified_name(), private)
        } else if name.starts_with('/') {
            name.to_owned()
        } else {
            join(&self.namespace, name)
        };
        validate_absolute(&full, false)?;
        Ok(full)
    }
}

fn join(namespace: &str, name: &str) -> String {
    format!("{}/{name}", namespace.trim_end_matches('/'))
}

/// An absolute name: `/` and tokens separated by single slashes (`/` alone only as a namespace).
fn validate_absolute(name: &str, is_namespace: bool) -> Result<(), RosArgsError> {
    let bad = |reason| RosArgsError::BadName {
        name: name.to_owned(),
        reason,
    };
    let rest = name.strip_prefix('/').ok_or(bad("must start with `/`"))?;
    if rest.is_empty() {
        return if is_namespace {
            Ok(())
        } else {
            Err(bad("is empty"))
        };
    }
    rest.split('/')
        .try_for_each(|token| validate_token(name, token))
}

/// One name token: `[A-Za-z_][A-Za-z0-9_]*`, no `__`.
fn validate_token(name: &str, token: &str) -> Result<(), RosArgsError> {
    let bad = |reason| RosArgsError::BadName {
        name: name.to_owned(),
        reason,
    };
    let first = token.chars().next().ok_or(bad("has an empty token"))?;
    if !(first.is_ascii_alphabetic() || first == '_') {
        return Err(bad("a token starts with a digit or symbol"));
    }
    if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(bad("only letters, digits, `_` and `/` are allowed"));
    }
    if token.contains("__") {
        return Err(bad("`__` is reserved"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(line: &str) -> Result<NodeArgs, RosArgsError> {
        NodeArgs::parse_with_home(line.split_whitespace(), Some("/home/ada"))
    }

    #[test]
    fn a_tilde_the_shell_expanded_is_refused_with_the_fix() {
        // bash turns `-r ~/input/pointcloud:=/lidar` into this.
        let err = parse("--ros-args -r /home/ada/input/pointcloud:=/lidar").unwrap_err();
        assert!(matches!(err, RosArgsError::TildeExpanded { .. }), "{err}");
        assert!(err.to_string().contains("quote the rule"), "{err}");
        // Quoted, the node's private name resolves as meant.
        let args = parse("--ros-args -r ~/input/pointcloud:=/lidar").unwrap();
        assert_eq!(args.resolve("~/input/pointcloud").unwrap(), "/lidar");
        // A home of `/` (some service users) refuses nothing.
        let args = NodeArgs::parse_with_home(["--ros-args", "-r", "/a:=/b"], Some("/")).unwrap();
        assert_eq!(args.resolve("/a").unwrap(), "/b");
    }

    #[test]
    fn namespace_private_relative_and_absolute_names() {
        let args = parse("--ros-args -r __ns:=/perception").unwrap();
        assert_eq!(
            args.fully_qualified_name(),
            "/perception/interaction_transformer"
        );
        assert_eq!(
            args.resolve("~/input/pointcloud").unwrap(),
            "/perception/interaction_transformer/input/pointcloud"
        );
        assert_eq!(args.resolve("objects").unwrap(), "/perception/objects");
        assert_eq!(args.resolve("/tf").unwrap(), "/tf");
        let root = parse("").unwrap();
        assert_eq!(
            root.resolve("~/debug/x").unwrap(),
            "/interaction_transformer/debug/x"
        );
        assert_eq!(root.resolve("map").unwrap(), "/map");
    }

    #[test]
    fn remaps_match_expanded_names_first_rule_wins() {
        let args = parse(
            "--ros-args -r __ns:=/perception/ -r ~/input/pointcloud:=/lidar/top \
             -r /perception/interaction_transformer/input/pointcloud:=/ignored \
             -r other_node:~/input/map:=/nope -r interaction_transformer:~/input/map:=hd_map \
             -p node.cameras:=[front] --params-file params/node.yaml --log-level debug \
             --enclave /perception/itx",
        )
        .unwrap();
        assert_eq!(args.namespace, "/perception");
        assert_eq!(args.resolve("~/input/pointcloud").unwrap(), "/lidar/top");
        assert_eq!(args.resolve("~/input/map").unwrap(), "/perception/hd_map");
        assert_eq!(args.resolve("/tf").unwrap(), "/tf");
        assert_eq!(args.param_overrides, vec!["node.cameras:=[front]"]);
        assert_eq!(args.params_file, Some(PathBuf::from("params/node.yaml")));
        assert_eq!(args.log_level.as_deref(), Some("debug"));
        assert_eq!(args.enclave.as_deref(), Some("/perception/itx"));
        assert_eq!(
            parse("--ros-args -e /a").unwrap().enclave.as_deref(),
            Some("/a")
        );
        let renamed = parse("--ros-args -r __node:=itx -r ~/out:=/x").unwrap();
        assert_eq!(renamed.resolve("~/out").unwrap(), "/x");
        assert_eq!(renamed.resolve("~/in").unwrap(), "/itx/in");
    }

    #[test]
    fn malformed_command_lines_are_typed_errors() {
        assert_eq!(parse("-r a:=b"), Err(RosArgsError::Unexpected("-r".into())));
        assert_eq!(
            parse("--ros-args -r"),
            Err(RosArgsError::MissingValue("-r".into()))
        );
        assert_eq!(
            parse("--ros-args -x"),
            Err(RosArgsError::UnknownFlag("-x".into()))
        );
        assert_eq!(
            parse("--ros-args -r a=b"),
            Err(RosArgsError::BadRemap("a=b".into()))
        );
        assert!(matches!(
            parse("--ros-args --params-file a --params-file b"),
            Err(RosArgsError::SeveralParamFiles { .. })
        ));
        assert!(matches!(
            parse("--ros-args -r __ns:=perception"),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse("--ros-args -r a:=/x//y"),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse("--ros-args -r a:=/9lives"),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(matches!(
            parse("--ros-args -r __node:=it-x"),
            Err(RosArgsError::BadName { .. })
        ));
        assert!(parse("--ros-args -- --ros-args -p a:=1").is_ok());
        assert_eq!(
            parse("--ros-args -- extra"),
            Err(RosArgsError::Unexpected("extra".into()))
        );
    }
}
