//! Joining DDS the ROS 2 way: the domain from `ROS_DOMAIN_ID`, topics named by their fully
//! qualified ROS name (DDS `rt/...`) and typed by their ROS type (`pkg::msg::dds_::Type_`).
//! Shared by the node and the bag player.

use ros2_client::dds::rustdds::Topic;
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, QosProfile, Subscription};
use thiserror::Error;

use crate::ros::msgs::RosMessage;
use crate::ros::security::{SecurityError, SecuritySettings};

/// The largest domain id ROS 2 supports (the DDS port formula overflows above it).
const MAX_DOMAIN_ID: u16 = 232;

/// A DDS participant, topic or endpoint could not be created.
#[derive(Debug, Error)]
pub enum DdsError {
    #[error("ROS_DOMAIN_ID `{0}` is not a domain id (expected 0 ..= {MAX_DOMAIN_ID})")]
    DomainId(String),
    #[error("cannot create {what}: {reason}")]
    Create { what: String, reason: String },
    #[error("`{0}` is not a ROS type name of the form pkg/msg/Type")]
    TypeName(String),
    #[error(transparent)]
    Security(#[from] SecurityError),
}

impl DdsError {
    pub(crate) fn create(what: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Self::Create {
            what: what.into(),
            reason: reason.to_string(),
        }
    }
}

/// A participant in the domain `ROS_DOMAIN_ID` names (0 when unset, as in ROS 2), secured by
/// the SROS2 enclave the environment and `enclave` (`--enclave`) select when
/// `ROS_SECURITY_ENABLE=true` (see [`crate::ros::security`]).
pub fn context_from_env(enclave: Option<&str>) -> Result<Context, DdsError> {
    let domain_id = match std::env::var("ROS_DOMAIN_ID") {
        Ok(text) if !text.trim().is_empty() => text
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= MAX_DOMAIN_ID)
            .ok_or(DdsError::DomainId(text))?,
        _ => 0,
    };
    let options = ContextOptions::new().domain_id(domain_id);
    let what = format!("a participant in domain {domain_id}");
    match SecuritySettings::from_env(enclave).resolve()? {
        None => Context::with_options(options).map_err(|e| DdsError::create(what, e)),
        #[cfg(feature = "security")]
        Some(folder) => secured_context(options, folder),
        #[cfg(not(feature = "security"))]
        Some(_) => unreachable!("without the security feature no enclave is resolved"),
    }
}

/// A participant authenticated, access-controlled and encrypted with the enclave in `folder`
/// (SROS2 writes unencrypted private keys, so no password).
#[cfg(feature = "security")]
fn secured_context(
    options: ContextOptions,
    folder: std::path::PathBuf,
) -> Result<Context, DdsError> {
    let context =
        Context::with_options(options.enable_security(&folder, String::new())).map_err(|e| {
            SecurityError::Refused {
                folder: folder.clone(),
                reason: e.to_string(),
            }
        })?;
    tracing::info!("DDS Security on: enclave {}", folder.display());
    Ok(context)
}

/// `pkg/msg/Type` as the DDS type name ros2-client derives from it.
pub fn message_type_name(type_name: &str) -> Result<MessageTypeName, DdsError> {
    match type_name.split('/').collect::<Vec<_>>().as_slice() {
        [package, "msg", name] if !package.is_empty() && !name.is_empty() => {
            Ok(MessageTypeName::new(package, name))
        }
        _ => Err(DdsError::TypeName(type_name.to_owned())),
    }
}

/// The topic with fully qualified ROS name `fqn` (`/a/b`) and ROS type `type_name`.
pub fn create_topic(
    node: &Node,
    fqn: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<Topic, DdsError> {
    let name = Name::parse(fqn).map_err(|e| DdsError::create(format!("topic `{fqn}`"), e))?;
    node.create_topic(&name, message_type_name(type_name)?, qos)
        .map_err(|e| DdsError::create(format!("topic `{fqn}`"), e))
}

/// A subscription of `T` to the topic with fully qualified ROS name `fqn`.
pub fn create_subscription<T: RosMessage + 'static>(
    node: &mut Node,
    fqn: &str,
    qos: QosProfile,
) -> Result<Subscription<T>, DdsError> {
    let topic = create_topic(node, fqn, T::TYPE_NAME, &qos)?;
    node.create_subscription::<T>(&topic, Some(qos))
        .map_err(|e| DdsError::create(format!("subscription to `{fqn}`"), e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_map_to_dds_names() {
        let t = message_type_name("sensor_msgs/msg/PointCloud2").unwrap();
        assert_eq!(t.dds_msg_type(), "sensor_msgs::msg::dds_::PointCloud2_");
        for bad in [
            "PointCloud2",
            "sensor_msgs/PointCloud2",
            "a/srv/B",
            "/msg/X",
        ] {
            assert!(message_type_name(bad).is_err(), "{bad}");
        }
    }
}
