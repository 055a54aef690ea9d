//! ROS 2 message types the node reads and writes, laid out field for field as the ROS 2 IDL so
//! that their CDR encoding (see [`crate::ros::cdr`]) is byte-identical to what rclcpp/rclpy send.
//!
//! Every type implements [`RosMessage`], which names its ROS type and gives its `.msg` text, and
//! `ros2_client::Message`, so it can be published and subscribed over DDS unchanged.

pub mod autoware_internal_debug_msgs;
pub mod autoware_perception_msgs;
pub mod builtin_interfaces;
pub mod definition;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod interaction_transformer_msgs;
pub mod nav_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod unique_identifier_msgs;
pub mod visualization_msgs;

use serde::{de::DeserializeOwned, Serialize};

/// A ROS 2 message type with its fully qualified name (`pkg/msg/Type`).
pub trait RosMessage: Serialize + DeserializeOwned + ros2_client::Message {
    /// The ROS 2 type name, e.g. `sensor_msgs/msg/PointCloud2`.
    const TYPE_NAME: &'static str;

    /// The `.msg` text of this type, without its dependencies.
    fn definition() -> &'static str {
        definition::message_definition(Self::TYPE_NAME)
            .expect("every RosMessage has a registered definition (checked by tests)")
    }
}

/// Implements [`RosMessage`] and `ros2_client::Message` for a type.
macro_rules! ros_message {
    ($ty:ty, $name:literal) => {
        impl ros2_client::Message for $ty {}
        impl $crate::ros::msgs::RosMessage for $ty {
            const TYPE_NAME: &'static str = $name;
        }
    };
}
pub(crate) use ros_message;

/// Serde for fixed arrays longer than serde's 32-element limit (`float64[36]` covariances):
/// a tuple, which CDR writes as the elements alone, without a length, as the IDL's `T[N]`.
pub(crate) mod fixed_array {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};
    use serde::ser::{Serialize, SerializeTuple, Serializer};

    pub fn serialize<S, T, const N: usize>(array: &[T; N], serializer: S) -> Result<S::Ok, S::Error>
    where
        S: Serializer,
        T: Serialize,
    {
        let mut tuple = serializer.serialize_tuple(N)?;
        for element in array {
            tuple.serialize_element(element)?;
        }
        tuple.end()
    }

    pub fn deserialize<'de, D, T, const N: usize>(deserializer: D) -> Result<[T; N], D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de> + Copy + Default,
    {
        struct ArrayVisitor<T, const N: usize>(PhantomData<T>);

        impl<'de, T, const N: usize> Visitor<'de> for ArrayVisitor<T, N>
        where
            T: Deserialize<'de> + Copy + Default,
        {
            type Value = [T; N];

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an array of {N} elements")
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
                let mut out = [T::default(); N];
                for (index, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(index, &self))?;
                }
                Ok(out)
            }
        }

        deserializer.deserialize_tuple(N, ArrayVisitor::<T, N>(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::geometry_msgs::{Pose, PoseWithCovariance};
    use crate::ros::cdr::{self, CdrError};

    #[test]
    fn a_36_element_covariance_is_36_doubles_without_a_length() {
        let mut covariance = [0.0; 36];
        covariance[35] = 2.5;
        let message = PoseWithCovariance {
            pose: Pose::default(),
            covariance,
        };
        let bytes = cdr::encode(&message).unwrap();
        // Header 4 + pose 7 × 8 + covariance 36 × 8: no sequence length in between.
        assert_eq!(bytes.len(), 4 + 7 * 8 + 36 * 8);
        assert_eq!(bytes[bytes.len() - 8..], 2.5f64.to_le_bytes());
        assert_eq!(cdr::decode::<PoseWithCovariance>(&bytes).unwrap(), message);
        let truncated = &bytes[..bytes.len() - 3];
        assert!(matches!(
            cdr::decode::<PoseWithCovariance>(truncated),
            Err(CdrError::Body(_))
        ));
    }
}
