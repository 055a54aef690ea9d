//! Properties over generated inputs (proptest): CDR encode then decode is the identity for every
//! message type; a point cloud that decodes has the size its header claims, whatever its field
//! layout. (The TF buffer's property, bounded and loop-free under any inserts, is in `tf.rs`.)

use std::fmt::Debug;

use interaction_transformer::pointcloud::{decode_point_cloud, PointCloudLimits};
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::{
    autoware_internal_debug_msgs::*, autoware_perception_msgs::*, builtin_interfaces::*,
    diagnostic_msgs::*, geometry_msgs::*, grid_map_msgs::*, interaction_transformer_msgs::*,
    nav_msgs::*, rosgraph_msgs::*, sensor_msgs::*, std_msgs::*, tf2_msgs::*,
    unique_identifier_msgs::*, visualization_msgs::*, RosMessage,
};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::de::IntoDeserializer;
use serde_reflection::{ContainerFormat, Format, Registry, Tracer, TracerConfig, Value};

/// A random value of `format`: finite floats, printable strings, short sequences.
fn value(format: &Format, registry: &Registry, rng: &mut StdRng) -> Value {
    match format {
        Format::TypeName(name) => match &registry[name] {
            ContainerFormat::Struct(fields) => Value::Seq(
                fields
                    .iter()
                    .map(|f| value(&f.value, registry, rng))
                    .collect(),
            ),
            ContainerFormat::NewTypeStruct(inner) => value(inner, registry, rng),
            ContainerFormat::TupleStruct(items) => {
                Value::Seq(items.iter().map(|f| value(f, registry, rng)).collect())
            }
            ContainerFormat::UnitStruct => Value::Unit,
            ContainerFormat::Enum(_) => panic!("{name}: ROS messages have no enums"),
        },
        Format::Unit => Value::Unit,
        Format::Bool => Value::Bool(rng.random()),
        Format::I8 => Value::I8(rng.random()),
        Format::I16 => Value::I16(rng.random()),
        Format::I32 => Value::I32(rng.random()),
        Format::I64 => Value::I64(rng.random()),
        Format::U8 => Value::U8(rng.random()),
        Format::U16 => Value::U16(rng.random()),
        Format::U32 => Value::U32(rng.random()),
        Format::U64 => Value::U64(rng.random()),
        Format::F32 => Value::F32(rng.random_range(-1e6..1e6)),
        Format::F64 => Value::F64(rng.random_range(-1e12..1e12)),
        Format::Str => {
            let len = rng.random_range(0..12);
            Value::Str((0..len).map(|_| rng.random_range(' '..='~')).collect())
        }
        Format::Bytes => {
            let len = rng.random_range(0..64);
            Value::Bytes((0..len).map(|_| rng.random()).collect())
        }
        Format::Seq(item) => {
            let len = rng.random_range(0..4);
            Value::Seq((0..len).map(|_| value(item, registry, rng)).collect())
        }
        Format::TupleArray { content, size } => {
            Value::Seq((0..*size).map(|_| value(content, registry, rng)).collect())
        }
        Format::Tuple(items) => Value::Seq(items.iter().map(|f| value(f, registry, rng)).collect()),
        other => panic!("no ROS message field has the serde format {other:?}"),
    }
}

/// A message of type `T` drawn from `seed`, encoded and decoded: the same message comes back.
fn round_trips<T: RosMessage + PartialEq + Debug>(seed: u64) {
    let mut tracer = Tracer::new(TracerConfig::default());
    let (format, _) = tracer.trace_simple_type::<T>().unwrap();
    let registry = tracer.registry().unwrap();
    let drawn = value(&format, &registry, &mut StdRng::seed_from_u64(seed));
    let message = T::deserialize(drawn.into_deserializer())
        .unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
    let bytes = cdr::encode(&message).unwrap();
    let decoded: T = cdr::decode(&bytes).unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
    assert_eq!(decoded, message, "{}", T::TYPE_NAME);
}

fn field(name: &str, offset: u32, datatype: u8, count: u32) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype,
        count,
    }
}

/// Any layout of the fields the decoder reads (and one it skips), at any offsets and steps,
/// over data of any length.
fn clouds() -> impl Strategy<Value = PointCloud2> {
    let datatype = 1u8..=9; // 9 is no datatype
    (
        (0u32..64, datatype.clone(), 0u32..64, datatype.clone()),
        (0u32..64, datatype.clone(), 0u32..64, datatype),
        (0u32..40, 0u32..6, 0u32..200, 0u32..2),
        (
            any::<bool>(),
            proptest::collection::vec(any::<u8>(), 0..4096),
        ),
    )
        .prop_map(
            |((x, tx, y, ty), (z, tz, i, ti), (point_step, width, row_pad, height), (be, data))| {
                let mut fields = vec![
                    field("x", x, tx, 1),
                    field("y", y, ty, 1),
                    field("z", z, tz, 1),
                    field("intensity", i, ti, 1),
                ];
                fields.push(field("rgb", 0, PointField::FLOAT32, 1));
                PointCloud2 {
                    header: Default::default(),
                    height,
                    width,
                    fields,
                    is_bigendian: be,
                    point_step,
                    row_step: point_step * width + row_pad,
                    data,
                    is_dense: false,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn cdr_encode_then_decode_is_the_identity_for_every_message_type(seed in any::<u64>()) {
        for_every_message_type!(round_trips, seed);
    }

    #[test]
    fn a_cloud_that_decodes_has_the_size_its_header_claims(cloud in clouds()) {
        if let Ok(decoded) = decode_point_cloud(&cloud, &PointCloudLimits::default()) {
            let claimed = cloud.width as usize * cloud.height as usize;
            let p = &decoded.points;
            prop_assert_eq!(decoded.stats.total, claimed);
            prop_assert_eq!(p.xyz_m.len() + decoded.stats.dropped_non_finite, claimed);
            prop_assert!(p.xyz_m.iter().flatten().all(|v| v.is_finite()));
            for channel in [p.intensity.as_ref().map(Vec::len), p.time_offset_s.as_ref().map(Vec::len)] {
                prop_assert!(channel.is_none_or(|n| n == p.xyz_m.len()));
            }
            prop_assert!(p.ring.as_ref().is_none_or(|r| r.len() == p.xyz_m.len()));
        }
    }
}
