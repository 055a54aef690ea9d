//! `itx replay --publish BAG`: plays a rosbag2 bag onto DDS like `ros2 bag play`, so that any
//! separately started node (ours or another) receives it: messages at their recorded pace
//! (scaled by `rate`), optionally looped, optionally with `/clock` (`rosgraph_msgs/Clock`).
//!
//! Messages go out as the bytes the bag holds, whatever their type, so types this crate does
//! not know are played too. Each topic's QoS follows the publishers' offered QoS the bag
//! recorded; without one, `/tf_static` and maps are latched (reliable, transient local, deep
//! enough for every message of the topic) and everything else is reliable and volatile.

mod faults;

use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};

use ros2_client::{
    qos::{Durability, History, WhenFull},
    NodeName, NodeOptions, Publisher, QosProfile,
};
use serde::ser::{Serialize, SerializeTuple, Serializer};
use serde_yaml_ng::Value;
use thiserror::Error;
use tracing::{info, warn};

pub use faults::{FaultCounts, FaultPlan};

use crate::bag::{BagError, BagReader, TopicInfo};
use crate::ros::dds::{context_from_env, create_topic, DdsError};
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::rosgraph_msgs::Clock;
use crate::ros::msgs::RosMessage;

/// Encapsulation header of little-endian plain CDR, the only one a passed-through body can
/// keep (RustDDS writes this header itself).
const CDR_LE_HEADER: [u8; 2] = [0x00, 0x01];
/// Most samples a latched topic keeps for late joiners.
const MAX_LATCHED_DEPTH: usize = 100;
/// History depth of volatile topics without recorded QoS.
const DEFAULT_DEPTH: usize = 10;

/// How to play.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayOptions {
    /// Playback speed: 2.0 plays twice as fast as recorded.
    pub rate: f64,
    /// Start over at the end, until stopped.
    pub loop_playback: bool,
    /// Publish the bag's time on `/clock`.
    pub clock: bool,
    /// How often `/clock` is published while waiting between messages [Hz].
    pub clock_rate_hz: f64,
    /// Wait this long after creating the publishers, so subscribers can discover them [s].
    pub delay_s: f64,
    /// The SROS2 enclave of the player's participant, used when `ROS_SECURITY_ENABLE=true`
    /// (`ROS_SECURITY_ENCLAVE_OVERRIDE` wins, as in ROS 2; `/` when neither is given).
    pub enclave: Option<String>,
    /// Inject these faults (a soak run).
    pub faults: Option<FaultPlan>,
}

impl Default for PlayOptions {
    fn default() -> Self {
        Self {
            rate: 1.0,
            loop_playback: false,
            clock: false,
            clock_rate_hz: 40.0,
            delay_s: 0.0,
            enclave: None,
            faults: None,
        }
    }
}

/// What a playback did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlaySummary {
    pub messages_published: u64,
    /// Messages not published (not little-endian CDR, or the write failed).
    pub messages_skipped: u64,
    /// Times the bag was played to its end.
    pub passes: u64,
    pub stopped_early: bool,
    /// Faults injected ([`PlayOptions::faults`]).
    pub faults: FaultCounts,
}

/// Errors that prevent or end playback.
#[derive(Debug, Error)]
pub enum PlayError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error(transparent)]
    Dds(#[from] DdsError),
    #[error("rate {0} is not a positive finite number")]
    Rate(f64),
    #[error("{what} {value} must be finite and {range}")]
    Option {
        what: &'static str,
        value: f64,
        range: &'static str,
    },
}

/// A recorded message, encapsulation header included, whose body is passed through unchanged:
/// serialized as a fixed-size array of bytes, which CDR writes with no length and no padding,
/// so the bytes on the wire are the bag's bytes.
struct RawCdr(Vec<u8>);

impl Serialize for RawCdr {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let body = self.0.get(4..).unwrap_or_default();
        let mut tuple = serializer.serialize_tuple(body.len())?;
        for byte in body {
            tuple.serialize_element(byte)?;
        }
        tuple.end()
    }
}

/// A profile from rosbag2's `offered_qos_profiles` (a YAML list, numeric enums up to Iron,
/// names from Jazzy on): best effort if any publisher offered it, transient local only if all
/// did; `None` when nothing was recorded.
fn offered_qos(yaml: &str) -> Option<QosProfile> {
    let Ok(Value::Sequence(profiles)) = serde_yaml_ng::from_str::<Value>(yaml) else {
        return None;
    };
    if profiles.is_empty() {
        return None;
    }
    let is = |profile: &Value, key: &str, number: u64, name: &str| match profile.get(key) {
        Some(Value::Number(n)) => n.as_u64() == Some(number),
        Some(Value::String(s)) => s.eq_ignore_ascii_case(name),
        _ => false,
    };
    let best_effort = profiles
        .iter()
        .any(|p| is(p, "reliability", 2, "best_effort"));
    let transient_local = profiles
        .iter()
        .all(|p| is(p, "durability", 1, "transient_local"));
    let depth = profiles
        .iter()
        .filter_map(|p| p.get("depth").and_then(Value::as_u64))
        .max()
        .filter(|d| *d > 0)
        .map_or(DEFAULT_DEPTH, |d| (d as usize).min(MAX_LATCHED_DEPTH));
    let mut qos = QosProfile::publisher_default().history(History::KeepLast { depth });
    if best_effort {
        qos = qos.reliability_best_effort();
    } else {
        qos = qos.reliability_reliable(WhenFull::DEFAULT);
    }
    if transient_local {
        qos = qos.durability(Durability::TransientLocal);
    }
    Some(qos)
}

/// The QoS a topic is played with (see the module doc).
pub(crate) fn topic_qos(topic: &TopicInfo) -> QosProfile {
    if let Some(qos) = offered_qos(&topic.offered_qos_profiles) {
        return qos;
    }
    let latched = topic.name.ends_with("/tf_static")
        || topic.name == "/map"
        || [GridMap::TYPE_NAME, OccupancyGrid::TYPE_NAME].contains(&topic.type_name.as_str());
    let qos = QosProfile::publisher_default().reliability_reliable(WhenFull::DEFAULT);
    if latched {
        let depth = (topic.message_count as usize).clamp(1, MAX_LATCHED_DEPTH);
        qos.durability(Durability::TransientLocal)
            .history(History::KeepLast { depth })
    } else {
        qos.history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
    }
}

fn check_option(
    what: &'static str,
    value: f64,
    ok: bool,
    range: &'static str,
) -> Result<(), PlayError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(PlayError::Option { what, value, range })
    }
}

/// Plays the bag at `bag` until its end (or forever with `loop_playback`) or until `stop`
/// returns true, in the domain `ROS_DOMAIN_ID` names.
pub fn play_bag(
    bag: &Path,
    options: &PlayOptions,
    stop: impl Fn() -> bool,
) -> Result<PlaySummary, PlayError> {
    if !(options.rate.is_finite() && options.rate > 0.0) {
        return Err(PlayError::Rate(options.rate));
    }
    check_option(
        "clock rate [Hz]",
        options.clock_rate_hz,
        options.clock_rate_hz > 0.0,
        "> 0",
    )?;
    check_option("delay [s]", options.delay_s, options.delay_s >= 0.0, ">= 0")?;
    let reader = BagReader::open(bag)?;
    let context = context_from_env(options.enclave.as_deref())?;
    let node_name = NodeName::new("/", "itx_player").map_err(|e| DdsError::create("node", e))?;
    let mut node = context
        .new_node(node_name, NodeOptions::new())
        .map_err(|e| DdsError::create("node `/itx_player`", e))?;
    let mut publishers: HashMap<&str, Publisher<RawCdr>> = HashMap::new();
    for topic in reader.topics() {
        let qos = topic_qos(topic);
        let dds_topic = create_topic(&node, &topic.name, &topic.type_name, &qos)?;
        let publisher = node
            .create_publisher(&dds_topic, Some(qos))
            .map_err(|e| DdsError::create(format!("publisher on `{}`", topic.name), e))?;
        publishers.insert(topic.name.as_str(), publisher);
    }
    let clock = if options.clock {
        let qos = QosProfile::subscription_default().reliability_best_effort();
        let topic = create_topic(&node, "/clock", Clock::TYPE_NAME, &qos)?;
        Some(
            node.create_publisher::<Clock>(&topic, Some(qos))
                .map_err(|e| DdsError::create("publisher on `/clock`", e))?,
        )
    } else {
        None
    };
    info!(
        bag = %bag.display(),
        topics = publishers.len(),
        rate = options.rate,
        "playing"
    );
    let mut summary = PlaySummary::default();
    if wait_until(
        Instant::now() + Duration::from_secs_f64(options.delay_s),
        &stop,
        || {},
    ) {
        summary.stopped_early = true;
        return Ok(summary);
    }
    let Some((bag_start_ns, _)) = reader.time_range_ns() else {
        return Ok(summary);
    };
    let clock_period = Duration::from_secs_f64(1.0 / options.clock_rate_hz);
    let mut faults = options.faults.map(faults::FaultInjector::new);
    let played_since = Instant::now();
    loop {
        let wall_start = Instant::now();
        let bag_time_at = |now: Instant| {
            bag_start_ns + ((now - wall_start).as_secs_f64() * options.rate * 1e9) as i64
        };
        let publish_clock = || {
            if let Some(clock) = &clock {
                let now = Time::from_nanos(bag_time_at(Instant::now()));
                if let Err(e) = clock.publish(Clock { clock: now }) {
                    warn!("/clock: {e}");
                }
            }
        };
        for message in reader.messages(None) {
            let message = message?;
            let offset_s = (message.log_time_ns - bag_start_ns).max(0) as f64 * 1e-9;
            let due = wall_start + Duration::from_secs_f64(offset_s / options.rate);
            let mut next_clock = Instant::now();
            let stopped = wait_until(due, &stop, || {
                if Instant::now() >= next_clock {
                    publish_clock();
                    next_clock += clock_period;
                }
            });
            if stopped {
                summary.stopped_early = true;
                return Ok(summary);
            }
            publish_clock();
            let Some(publisher) = publishers.get(&*message.topic) else {
                continue;
            };
            if message.data.get(..2) != Some(&CDR_LE_HEADER[..]) {
                warn!(topic = &*message.topic, "not little-endian CDR: skipped");
                summary.messages_skipped += 1;
                continue;
            }
            let samples = match faults.as_mut() {
                Some(faults) => {
                    let elapsed_s = played_since.elapsed().as_secs_f64();
                    faults.apply(&message.type_name, message.data, elapsed_s)
                }
                None => vec![message.data],
            };
            for sample in samples {
                match publisher.publish(RawCdr(sample)) {
                    Ok(()) => summary.messages_published += 1,
                    Err(e) => {
                        warn!(topic = &*message.topic, "publish failed: {e}");
                        summary.messages_skipped += 1;
                    }
                }
            }
            if let Some(faults) = &faults {
                summary.faults = faults.counts();
            }
        }
        summary.passes += 1;
        if !options.loop_playback || stop() {
            break;
        }
    }
    Ok(summary)
}

/// Sleeps until `deadline` in short steps, calling `tick` at each; true when `stop` fired.
fn wait_until(deadline: Instant, stop: &impl Fn() -> bool, mut tick: impl FnMut()) -> bool {
    const STEP: Duration = Duration::from_millis(5);
    loop {
        if stop() {
            return true;
        }
        tick();
        let now = Instant::now();
        if now >= deadline {
            return false;
        }
        std::thread::sleep((deadline - now).min(STEP));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::std_msgs::Header;
    use ros2_client::qos::Reliability;

    #[test]
    fn passed_through_bodies_serialize_to_the_recorded_bytes() {
        let header = Header {
            stamp: Time::from_nanos(1_234_567_890_123),
            frame_id: "lidar_top".into(),
        };
        let recorded = crate::ros::cdr::encode(&header).unwrap();
        let mut wire = vec![];
        cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(
            &mut wire,
            &RawCdr(recorded.clone()),
        )
        .unwrap();
        assert_eq!(wire, recorded[4..]);
    }

    fn topic(name: &str, type_name: &str, qos: &str, count: u64) -> TopicInfo {
        TopicInfo {
            name: name.into(),
            type_name: type_name.into(),
            serialization_format: "cdr".into(),
            offered_qos_profiles: qos.into(),
            message_count: count,
        }
    }

    #[test]
    fn qos_follows_the_recorded_offers_or_latches_static_topics() {
        let iron = "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n";
        let qos = topic_qos(&topic("/x", "std_msgs/msg/Header", iron, 5));
        assert_eq!(qos.durability, Durability::TransientLocal);
        assert!(matches!(qos.reliability, Reliability::Reliable { .. }));
        assert_eq!(qos.history, History::KeepLast { depth: 1 });
        let jazzy = "- history: keep_last\n  depth: 5\n  reliability: best_effort\n  durability: volatile\n\
                     - history: keep_last\n  depth: 7\n  reliability: reliable\n  durability: transient_local\n";
        let qos = topic_qos(&topic("/x", "std_msgs/msg/Header", jazzy, 5));
        assert_eq!(qos.reliability, Reliability::BestEffort);
        assert_eq!(qos.durability, Durability::Volatile);
        assert_eq!(qos.history, History::KeepLast { depth: 7 });
        for unrecorded in ["", "[]"] {
            let tf_static = topic_qos(&topic(
                "/tf_static",
                "tf2_msgs/msg/TFMessage",
                unrecorded,
                3,
            ));
            assert_eq!(tf_static.durability, Durability::TransientLocal);
            assert_eq!(tf_static.history, History::KeepLast { depth: 3 });
            let map = topic_qos(&topic("/hd", GridMap::TYPE_NAME, unrecorded, 1));
            assert_eq!(map.durability, Durability::TransientLocal);
            let tf = topic_qos(&topic("/tf", "tf2_msgs/msg/TFMessage", unrecorded, 300));
            assert_eq!(tf.durability, Durability::Volatile);
            assert_eq!(
                tf.history,
                History::KeepLast {
                    depth: DEFAULT_DEPTH
                }
            );
        }
    }

    #[test]
    fn bad_options_are_rejected_before_opening_anything() {
        let missing = Path::new("/nonexistent/bag");
        let with = |rate, clock_rate_hz, delay_s| PlayOptions {
            rate,
            clock_rate_hz,
            delay_s,
            ..Default::default()
        };
        assert!(matches!(
            play_bag(missing, &with(0.0, 40.0, 0.0), || false),
            Err(PlayError::Rate(_))
        ));
        assert!(matches!(
            play_bag(missing, &with(f64::NAN, 40.0, 0.0), || false),
            Err(PlayError::Rate(_))
        ));
        assert!(matches!(
            play_bag(missing, &with(1.0, 0.0, 0.0), || false),
            Err(PlayError::Option { .. })
        ));
        assert!(matches!(
            play_bag(missing, &with(1.0, 40.0, -1.0), || false),
            Err(PlayError::Option { .. })
        ));
        assert!(matches!(
            play_bag(missing, &with(1.0, 40.0, 0.0), || false),
            Err(PlayError::Bag(_))
        ));
    }
}
