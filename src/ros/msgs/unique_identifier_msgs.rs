//! `unique_identifier_msgs`: RFC 4122 UUIDs, how Autoware names objects.

use serde::{Deserialize, Serialize};

use super::ros_message;

/// `unique_identifier_msgs/msg/UUID`: 16 bytes, most significant first (RFC 4122 byte order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename = "UUID")]
pub struct Uuid {
    pub uuid: [u8; 16],
}
ros_message!(Uuid, "unique_identifier_msgs/msg/UUID");
