//! `.msg` definitions of every message type we know, a parser for the `.msg` format, and the
//! concatenated "full definition" that rosbag2 stores as an MCAP schema (the type's own text,
//! then each dependency once, each under a `MSG: pkg/Type` banner).

use std::collections::HashSet;

use thiserror::Error;

/// Errors in a `.msg` definition or a type lookup.
#[derive(Debug, Error, PartialEq)]
pub enum DefinitionError {
    #[error("unknown message type `{0}`")]
    UnknownType(String),
    #[error("{type_name}: line {line}: {reason}: `{text}`")]
    Syntax {
        type_name: String,
        line: usize,
        reason: &'static str,
        text: String,
    },
}

/// (`pkg/msg/Type`, `.msg` text) of every type in the registry.
const DEFINITIONS: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        include_str!("idl/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "builtin_interfaces/msg/Duration",
        include_str!("idl/builtin_interfaces/msg/Duration.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("idl/std_msgs/msg/Header.msg"),
    ),
    (
        "std_msgs/msg/MultiArrayDimension",
        include_str!("idl/std_msgs/msg/MultiArrayDimension.msg"),
    ),
    (
        "std_msgs/msg/MultiArrayLayout",
        include_str!("idl/std_msgs/msg/MultiArrayLayout.msg"),
    ),
    (
        "std_msgs/msg/Float32MultiArray",
        include_str!("idl/std_msgs/msg/Float32MultiArray.msg"),
    ),
    (
        "std_msgs/msg/ColorRGBA",
        include_str!("idl/std_msgs/msg/ColorRGBA.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("idl/geometry_msgs/msg/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("idl/geometry_msgs/msg/Vector3.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("idl/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("idl/geometry_msgs/msg/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Transform",
        include_str!("idl/geometry_msgs/msg/Transform.msg"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("idl/geometry_msgs/msg/TransformStamped.msg"),
    ),
    (
        "geometry_msgs/msg/Point32",
        include_str!("idl/geometry_msgs/msg/Point32.msg"),
    ),
    (
        "geometry_msgs/msg/Polygon",
        include_str!("idl/geometry_msgs/msg/Polygon.msg"),
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        include_str!("idl/geometry_msgs/msg/PoseWithCovariance.msg"),
    ),
    (
        "geometry_msgs/msg/Twist",
        include_str!("idl/geometry_msgs/msg/Twist.msg"),
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        include_str!("idl/geometry_msgs/msg/TwistWithCovariance.msg"),
    ),
    (
        "geometry_msgs/msg/Accel",
        include_str!("idl/geometry_msgs/msg/Accel.msg"),
    ),
    (
        "geometry_msgs/msg/AccelWithCovariance",
        include_str!("idl/geometry_msgs/msg/AccelWithCovariance.msg"),
    ),
    (
        "sensor_msgs/msg/PointField",
        include_str!("idl/sensor_msgs/msg/PointField.msg"),
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        include_str!("idl/sensor_msgs/msg/PointCloud2.msg"),
    ),
    (
        "sensor_msgs/msg/Image",
        include_str!("idl/sensor_msgs/msg/Image.msg"),
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        include_str!("idl/sensor_msgs/msg/CompressedImage.msg"),
    ),
    (
        "sensor_msgs/msg/RegionOfInterest",
        include_str!("idl/sensor_msgs/msg/RegionOfInterest.msg"),
    ),
    (
        "sensor_msgs/msg/CameraInfo",
        include_str!("idl/sensor_msgs/msg/CameraInfo.msg"),
    ),
    (
        "tf2_msgs/msg/TFMessage",
        include_str!("idl/tf2_msgs/msg/TFMessage.msg"),
    ),
    (
        "nav_msgs/msg/MapMetaData",
        include_str!("idl/nav_msgs/msg/MapMetaData.msg"),
    ),
    (
        "nav_msgs/msg/OccupancyGrid",
        include_str!("idl/nav_msgs/msg/OccupancyGrid.msg"),
    ),
    (
        "grid_map_msgs/msg/GridMapInfo",
        include_str!("idl/grid_map_msgs/msg/GridMapInfo.msg"),
    ),
    (
        "grid_map_msgs/msg/GridMap",
        include_str!("idl/grid_map_msgs/msg/GridMap.msg"),
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        include_str!("idl/visualization_msgs/msg/UVCoordinate.msg"),
    ),
    (
        "visualization_msgs/msg/MeshFile",
        include_str!("idl/visualization_msgs/msg/MeshFile.msg"),
    ),
    (
        "visualization_msgs/msg/Marker",
        include_str!("idl/visualization_msgs/msg/Marker.msg"),
    ),
    (
        "visualization_msgs/msg/MarkerArray",
        include_str!("idl/visualization_msgs/msg/MarkerArray.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/ActorClass",
        include_str!("../../../msg/msg/ActorClass.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/Waypoint",
        include_str!("../../../msg/msg/Waypoint.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/PredictedActor",
        include_str!("../../../msg/msg/PredictedActor.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/PredictedActors",
        include_str!("../../../msg/msg/PredictedActors.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/ActorState",
        include_str!("../../../msg/msg/ActorState.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/GroundTruthActor",
        include_str!("../../../msg/msg/GroundTruthActor.msg"),
    ),
    (
        "interaction_transformer_msgs/msg/GroundTruthActors",
        include_str!("../../../msg/msg/GroundTruthActors.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("idl/diagnostic_msgs/msg/KeyValue.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("idl/diagnostic_msgs/msg/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("idl/diagnostic_msgs/msg/DiagnosticArray.msg"),
    ),
    (
        "rosgraph_msgs/msg/Clock",
        include_str!("idl/rosgraph_msgs/msg/Clock.msg"),
    ),
    (
        "autoware_internal_debug_msgs/msg/Float64Stamped",
        include_str!("idl/autoware_internal_debug_msgs/msg/Float64Stamped.msg"),
    ),
    (
        "unique_identifier_msgs/msg/UUID",
        include_str!("idl/unique_identifier_msgs/msg/UUID.msg"),
    ),
    (
        "autoware_perception_msgs/msg/ObjectClassification",
        include_str!("idl/autoware_perception_msgs/msg/ObjectClassification.msg"),
    ),
    (
        "autoware_perception_msgs/msg/Shape",
        include_str!("idl/autoware_perception_msgs/msg/Shape.msg"),
    ),
    (
        "autoware_perception_msgs/msg/PredictedPath",
        include_str!("idl/autoware_perception_msgs/msg/PredictedPath.msg"),
    ),
    (
        "autoware_perception_msgs/msg/PredictedObjectKinematics",
        include_str!("idl/autoware_perception_msgs/msg/PredictedObjectKinematics.msg"),
    ),
    (
        "autoware_perception_msgs/msg/PredictedObject",
        include_str!("idl/autoware_perception_msgs/msg/PredictedObject.msg"),
    ),
    (
        "autoware_perception_msgs/msg/PredictedObjects",
        include_str!("idl/autoware_perception_msgs/msg/PredictedObjects.msg"),
    ),
    (
        "autoware_perception_msgs/msg/TrackedObjectKinematics",
        include_str!("idl/autoware_perception_msgs/msg/TrackedObjectKinematics.msg"),
    ),
    (
        "autoware_perception_msgs/msg/TrackedObject",
        include_str!("idl/autoware_perception_msgs/msg/TrackedObject.msg"),
    ),
    (
        "autoware_perception_msgs/msg/TrackedObjects",
        include_str!("idl/autoware_perception_msgs/msg/TrackedObjects.msg"),
    ),
];

/// Every registered type name (`pkg/msg/Type`).
pub fn registered_types() -> impl Iterator<Item = &'static str> {
    DEFINITIONS.iter().map(|(name, _)| *name)
}

/// The `.msg` text of a registered type.
pub fn message_definition(type_name: &str) -> Option<&'static str> {
    DEFINITIONS
        .iter()
        .find(|(name, _)| *name == type_name)
        .map(|(_, text)| *text)
}

/// The primitive types of the `.msg` format.
pub const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// How many elements a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Multiplicity {
    Single,
    /// `T[N]`
    Fixed(usize),
    /// `T[]`
    Unbounded,
    /// `T[<=N]`
    Bounded(usize),
}

/// The element type of a field: a primitive (`float64`, `string`) or a message (`pkg/msg/Type`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ElementType {
    Primitive(String),
    Message(String),
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldSpec {
    pub name: String,
    pub element: ElementType,
    pub multiplicity: Multiplicity,
}

/// A parsed `.msg` file: its fields in order (constants are not part of the wire format).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageSpec {
    pub type_name: String,
    pub fields: Vec<FieldSpec>,
    pub constant_names: Vec<String>,
}

/// Parses the `.msg` text of `type_name` (`pkg/msg/Type`; bare type names resolve in `pkg`).
pub fn parse_msg(type_name: &str, text: &str) -> Result<MessageSpec, DefinitionError> {
    let package = type_name.split('/').next().unwrap_or_default();
    let mut spec = MessageSpec {
        type_name: type_name.to_owned(),
        fields: vec![],
        constant_names: vec![],
    };
    for (index, raw) in text.lines().enumerate() {
        let syntax = |reason| DefinitionError::Syntax {
            type_name: type_name.to_owned(),
            line: index + 1,
            reason,
            text: raw.to_owned(),
        };
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let (type_token, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| syntax("expected `type name`"))?;
        let rest = rest.trim();
        if let Some((name, _value)) = rest.split_once('=') {
            spec.constant_names.push(name.trim().to_owned());
            continue;
        }
        let name = rest
            .split_whitespace()
            .next()
            .ok_or_else(|| syntax("missing field name"))?;
        let (base, multiplicity) = match type_token.split_once('[') {
            None => (type_token, Multiplicity::Single),
            Some((base, bracket)) => {
                let inner = bracket
                    .strip_suffix(']')
                    .ok_or_else(|| syntax("unclosed `[`"))?;
                let multiplicity = if inner.is_empty() {
                    Multiplicity::Unbounded
                } else if let Some(bound) = inner.strip_prefix("<=") {
                    Multiplicity::Bounded(bound.parse().map_err(|_| syntax("bad array bound"))?)
                } else {
                    Multiplicity::Fixed(inner.parse().map_err(|_| syntax("bad array size"))?)
                };
                (base, multiplicity)
            }
        };
        // `string<=N` is a bounded string: same wire format as `string`.
        let base = base.split("<=").next().unwrap_or(base);
        let element = if PRIMITIVES.contains(&base) {
            ElementType::Primitive(base.to_owned())
        } else {
            ElementType::Message(qualify(package, base))
        };
        spec.fields.push(FieldSpec {
            name: name.to_owned(),
            element,
            multiplicity,
        });
    }
    Ok(spec)
}

/// `Point` in `geometry_msgs` → `geometry_msgs/msg/Point`; `std_msgs/Header` → `std_msgs/msg/Header`.
fn qualify(package: &str, name: &str) -> String {
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", ty] | [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => format!("{package}/msg/{name}"),
    }
}

/// The concatenated definition of `type_name` and all its dependencies, as rosbag2 writes it
/// into MCAP schemas (`ros2msg` encoding) and Foxglove / `ros2 bag` parse it.
pub fn full_definition(type_name: &str) -> Result<String, DefinitionError> {
    let root = message_definition(type_name)
        .ok_or_else(|| DefinitionError::UnknownType(type_name.to_owned()))?;
    let mut out = root.trim_end().to_owned();
    let mut seen = HashSet::from([type_name.to_owned()]);
    // Depth-first in field order, each dependency once (the order rosbag2 uses).
    let mut stack: Vec<String> = dependencies(type_name, root)?.into_iter().rev().collect();
    while let Some(dep) = stack.pop() {
        if !seen.insert(dep.clone()) {
            continue;
        }
        let text =
            message_definition(&dep).ok_or_else(|| DefinitionError::UnknownType(dep.clone()))?;
        out.push_str(
            "\n================================================================================\n",
        );
        out.push_str(&format!("MSG: {}\n", dep.replace("/msg/", "/")));
        out.push_str(text.trim_end());
        stack.extend(dependencies(&dep, text)?.into_iter().rev());
    }
    out.push('\n');
    Ok(out)
}

fn dependencies(type_name: &str, text: &str) -> Result<Vec<String>, DefinitionError> {
    Ok(parse_msg(type_name, text)?
        .fields
        .into_iter()
        .filter_map(|f| match f.element {
            ElementType::Message(name) => Some(name),
            ElementType::Primitive(_) => None,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_arrays_constants_and_defaults() {
        let spec = parse_msg(
            "pkg/msg/T",
            "uint8 A = 1 # c\nfloat64[9] k\nPoint[] pts\nstring<=8 s\nint32[<=3] b\nfloat64 w 1\n",
        )
        .unwrap();
        assert_eq!(spec.constant_names, vec!["A"]);
        let got: Vec<_> = spec
            .fields
            .iter()
            .map(|f| (f.name.as_str(), f.multiplicity))
            .collect();
        assert_eq!(
            got,
            vec![
                ("k", Multiplicity::Fixed(9)),
                ("pts", Multiplicity::Unbounded),
                ("s", Multiplicity::Single),
                ("b", Multiplicity::Bounded(3)),
                ("w", Multiplicity::Single)
            ]
        );
        assert_eq!(
            spec.fields[1].element,
            ElementType::Message("pkg/msg/Point".into())
        );
        assert_eq!(
            spec.fields[2].element,
            ElementType::Primitive("string".into())
        );
    }

    #[test]
    fn rejects_malformed_lines() {
        assert!(matches!(
            parse_msg("p/msg/T", "float64[x] k"),
            Err(DefinitionError::Syntax { line: 1, .. })
        ));
        assert!(matches!(
            parse_msg("p/msg/T", "\nfloat64"),
            Err(DefinitionError::Syntax { line: 2, .. })
        ));
    }

    #[test]
    fn full_definition_lists_each_dependency_once_depth_first() {
        let text = full_definition("geometry_msgs/msg/TransformStamped").unwrap();
        let banners: Vec<_> = text
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            banners,
            vec![
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/Transform",
                "geometry_msgs/Vector3",
                "geometry_msgs/Quaternion"
            ]
        );
        assert!(text.starts_with("std_msgs/Header header\n"));
    }

    #[test]
    fn predicted_objects_schema_names_every_autoware_and_geometry_dependency() {
        let text = full_definition("autoware_perception_msgs/msg/PredictedObjects").unwrap();
        let banners: Vec<_> = text
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            banners,
            vec![
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "autoware_perception_msgs/PredictedObject",
                "unique_identifier_msgs/UUID",
                "autoware_perception_msgs/ObjectClassification",
                "autoware_perception_msgs/PredictedObjectKinematics",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
                "geometry_msgs/AccelWithCovariance",
                "geometry_msgs/Accel",
                "autoware_perception_msgs/PredictedPath",
                "builtin_interfaces/Duration",
                "autoware_perception_msgs/Shape",
                "geometry_msgs/Polygon",
                "geometry_msgs/Point32",
            ]
        );
        let kinematics = "autoware_perception_msgs/msg/PredictedObjectKinematics";
        let spec = parse_msg(kinematics, message_definition(kinematics).unwrap()).unwrap();
        assert_eq!(spec.fields[3].multiplicity, Multiplicity::Bounded(10));
    }

    #[test]
    fn every_dependency_is_registered() {
        for name in registered_types() {
            full_definition(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}
