//! Keeps the Rust message types and the `.msg` definitions from drifting apart: every
//! registered `.msg` (ours in `msg/msg/`, the standard ones in `src/ros/msgs/idl/`) must match
//! the serde layout of its Rust type field for field, in order, with matching types.

use interaction_transformer::ros::msgs::definition::{
    message_definition, parse_msg, registered_types, ElementType, Multiplicity,
};
use interaction_transformer::ros::msgs::{
    autoware_internal_debug_msgs::*, autoware_perception_msgs::*, builtin_interfaces::*,
    diagnostic_msgs::*, geometry_msgs::*, grid_map_msgs::*, interaction_transformer_msgs::*,
    nav_msgs::*, rosgraph_msgs::*, sensor_msgs::*, std_msgs::*, tf2_msgs::*,
    unique_identifier_msgs::*, visualization_msgs::*, RosMessage,
};
use serde_reflection::{ContainerFormat, Format, Tracer, TracerConfig};

/// Calls `$f::<T>($arg)` for every message type this crate defines.
macro_rules! for_every_message_type {
    ($f:ident, $arg:expr) => {
        $f::<Time>($arg);
        $f::<Duration>($arg);
        $f::<Header>($arg);
        $f::<MultiArrayDimension>($arg);
        $f::<MultiArrayLayout>($arg);
        $f::<Float32MultiArray>($arg);
        $f::<ColorRGBA>($arg);
        $f::<Point>($arg);
        $f::<Vector3>($arg);
        $f::<Quaternion>($arg);
        $f::<Pose>($arg);
        $f::<Transform>($arg);
        $f::<TransformStamped>($arg);
        $f::<Point32>($arg);
        $f::<Polygon>($arg);
        $f::<PoseWithCovariance>($arg);
        $f::<Twist>($arg);
        $f::<TwistWithCovariance>($arg);
        $f::<Accel>($arg);
        $f::<AccelWithCovariance>($arg);
        $f::<PointField>($arg);
        $f::<PointCloud2>($arg);
        $f::<Image>($arg);
        $f::<CompressedImage>($arg);
        $f::<RegionOfInterest>($arg);
        $f::<CameraInfo>($arg);
        $f::<TFMessage>($arg);
        $f::<MapMetaData>($arg);
        $f::<OccupancyGrid>($arg);
        $f::<GridMapInfo>($arg);
        $f::<GridMap>($arg);
        $f::<UVCoordinate>($arg);
        $f::<MeshFile>($arg);
        $f::<Marker>($arg);
        $f::<MarkerArray>($arg);
        $f::<ActorClass>($arg);
        $f::<Waypoint>($arg);
        $f::<PredictedActor>($arg);
        $f::<PredictedActors>($arg);
        $f::<ActorState>($arg);
        $f::<GroundTruthActor>($arg);
        $f::<GroundTruthActors>($arg);
        $f::<KeyValue>($arg);
        $f::<DiagnosticStatus>($arg);
        $f::<DiagnosticArray>($arg);
        $f::<Clock>($arg);
        $f::<Float64Stamped>($arg);
        $f::<Uuid>($arg);
        $f::<ObjectClassification>($arg);
        $f::<Shape>($arg);
        $f::<PredictedPath>($arg);
        $f::<PredictedObjectKinematics>($arg);
        $f::<PredictedObject>($arg);
        $f::<PredictedObjects>($arg);
        $f::<TrackedObjectKinematics>($arg);
        $f::<TrackedObject>($arg);
        $f::<TrackedObjects>($arg);
    };
}

/// The serde format a `.msg` primitive must have.
fn primitive_format(name: &str) -> Format {
    match name {
        "bool" => Format::Bool,
        "byte" | "char" | "uint8" => Format::U8,
        "int8" => Format::I8,
        "int16" => Format::I16,
        "uint16" => Format::U16,
        "int32" => Format::I32,
        "uint32" => Format::U32,
        "int64" => Format::I64,
        "uint64" => Format::U64,
        "float32" => Format::F32,
        "float64" => Format::F64,
        "string" | "wstring" => Format::Str,
        other => panic!("unexpected primitive {other}"),
    }
}

fn element_matches(element: &ElementType, format: &Format) -> bool {
    match element {
        ElementType::Primitive(p) => *format == primitive_format(p),
        ElementType::Message(full) => {
            let short = full.rsplit('/').next().unwrap();
            matches!(format, Format::TypeName(n) if n == short)
        }
    }
}

fn field_matches(element: &ElementType, multiplicity: Multiplicity, format: &Format) -> bool {
    match (multiplicity, format) {
        (Multiplicity::Single, f) => element_matches(element, f),
        (Multiplicity::Unbounded | Multiplicity::Bounded(_), Format::Seq(inner)) => {
            element_matches(element, inner)
        }
        // uint8[] travels as serde bytes (same CDR encoding as a u8 sequence, much faster).
        (Multiplicity::Unbounded | Multiplicity::Bounded(_), Format::Bytes) => {
            *element == ElementType::Primitive("uint8".into())
        }
        (Multiplicity::Fixed(n), Format::TupleArray { content, size }) => {
            *size == n && element_matches(element, content)
        }
        _ => false,
    }
}

fn check<T: RosMessage>(checked: &mut Vec<&'static str>) {
    let mut tracer = Tracer::new(TracerConfig::default());
    tracer
        .trace_simple_type::<T>()
        .unwrap_or_else(|e| panic!("trace {}: {e}", T::TYPE_NAME));
    let registry = tracer.registry().unwrap();
    let short = T::TYPE_NAME.rsplit('/').next().unwrap();
    let Some(ContainerFormat::Struct(rust_fields)) = registry.get(short) else {
        panic!("{}: Rust type is not a struct named {short}", T::TYPE_NAME)
    };
    let text =
        message_definition(T::TYPE_NAME).unwrap_or_else(|| panic!("{} has no .msg", T::TYPE_NAME));
    assert_eq!(T::definition(), text);
    let spec = parse_msg(T::TYPE_NAME, text).unwrap();
    let msg_names: Vec<_> = spec.fields.iter().map(|f| f.name.as_str()).collect();
    let rust_names: Vec<_> = rust_fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        rust_names,
        msg_names,
        "{}: field names or order differ",
        T::TYPE_NAME
    );
    for (field, rust) in spec.fields.iter().zip(rust_fields) {
        assert!(
            field_matches(&field.element, field.multiplicity, &rust.value),
            "{}.{}: .msg says {:?} {:?}, Rust has {:?}",
            T::TYPE_NAME,
            field.name,
            field.element,
            field.multiplicity,
            rust.value
        );
    }
    checked.push(T::TYPE_NAME);
}

#[test]
fn rust_types_match_msg_definitions() {
    let mut checked = vec![];
    let c = &mut checked;
    for_every_message_type!(check, c);
    let mut registered: Vec<_> = registered_types().collect();
    registered.sort();
    checked.sort();
    assert_eq!(
        checked, registered,
        "every registered .msg has a Rust type and vice versa"
    );
}

#[test]
fn the_ros_package_lists_every_message_file() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    let cmake = std::fs::read_to_string(root.join("CMakeLists.txt")).unwrap();
    let mut on_disk: Vec<String> = std::fs::read_dir(root.join("msg"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    on_disk.sort();
    for file in &on_disk {
        assert!(
            cmake.contains(&format!("\"msg/{file}\"")),
            "CMakeLists.txt misses msg/{file}"
        );
        let type_name = format!(
            "interaction_transformer_msgs/msg/{}",
            file.trim_end_matches(".msg")
        );
        let text = std::fs::read_to_string(root.join("msg").join(file)).unwrap();
        assert_eq!(
            message_definition(&type_name),
            Some(text.as_str()),
            "{type_name} not registered"
        );
    }
    assert_eq!(on_disk.len(), 7);
}
