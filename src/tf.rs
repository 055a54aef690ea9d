//! The transform buffer: the frame tree fed from `/tf` and `/tf_static`, answering "pose of
//! frame A in frame B at time t" the way tf2 does.
//!
//! Each `TransformStamped` is one link of the tree, `parent_from_child`: the pose of
//! `child_frame_id` in `header.frame_id`. A child has exactly one parent; the newest message
//! decides it (a re-parented child, or one switching between static and dynamic, starts a fresh
//! link and its old history is dropped). Dynamic links keep a bounded, time-sorted history that
//! is interpolated (lerp for translation, slerp for rotation); static links hold one transform
//! valid at all times and survive [`TfBuffer::clear`], as in tf2 (`/tf_static` is latched and
//! never repeated, so dropping it on a time jump would lose it for good).

use std::collections::{HashMap, VecDeque};
use std::time::Duration;

use nalgebra::{Isometry3, Translation3};
use thiserror::Error;

use crate::ros::msgs::geometry_msgs::TransformStamped;
use crate::ros::msgs::tf2_msgs::TFMessage;

/// Quaternions whose norm is further than this from 1 are rejected, not normalized: like tf2,
/// such a rotation signals a bug upstream rather than rounding.
const MAX_QUATERNION_NORM_ERROR: f64 = 1e-3;
/// Longest frame id accepted [bytes]: real ones are a few dozen, and every stored sample keeps
/// its frames' names.
pub const MAX_FRAME_ID_BYTES: usize = 256;

/// Bounds of the buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct TfConfig {
    /// Dynamic samples older than a link's newest sample by more than this are dropped.
    pub max_age: Duration,
    /// At most this many samples are kept per dynamic link (at least one is always kept).
    pub max_samples_per_link: usize,
    /// A lookup up to this far outside a link's available time range returns that range's end
    /// sample (held, not extrapolated); further out it fails with [`TfError::Extrapolation`].
    pub extrapolation_tolerance: Duration,
    /// At most this many links (child frames); bounds memory against a runaway publisher.
    pub max_frames: usize,
}

impl Default for TfConfig {
    /// tf2's 10 s history; 1000 samples per link (100 Hz odometry over the full history); 50 ms
    /// tolerance, about half a LiDAR sweep, for stamps slightly past the newest odometry.
    fn default() -> Self {
        Self {
            max_age: Duration::from_secs(10),
            max_samples_per_link: 1000,
            extrapolation_tolerance: Duration::from_millis(50),
            max_frames: 4096,
        }
    }
}

/// Why a transform could not be stored or looked up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TfError {
    #[error("unknown frame `{frame}`")]
    UnknownFrame { frame: String },
    #[error("frames `{target_frame}` and `{source_frame}` are not connected in the tf tree")]
    NotConnected {
        target_frame: String,
        source_frame: String,
    },
    #[error(
        "lookup of `{parent}` -> `{child}` at {requested_ns} ns would extrapolate: data covers \
         [{earliest_ns}, {latest_ns}] ns, tolerance {tolerance_ns} ns"
    )]
    Extrapolation {
        parent: String,
        child: String,
        requested_ns: i64,
        earliest_ns: i64,
        latest_ns: i64,
        tolerance_ns: i64,
    },
    #[error("invalid transform `{parent}` -> `{child}` at {stamp_ns} ns: {reason}")]
    InvalidTransform {
        parent: String,
        child: String,
        stamp_ns: i64,
        reason: &'static str,
    },
    #[error("transform `{parent}` -> `{child}` would close a loop in the tf tree")]
    Cycle { parent: String, child: String },
    #[error("the tf tree would exceed its limit of {limit} frames")]
    TooManyFrames { limit: usize },
}

/// One pose of a dynamic link.
#[derive(Debug, Clone, Copy)]
struct Sample {
    stamp_ns: i64,
    parent_from_child: Isometry3<f64>,
}

#[derive(Debug, Clone)]
enum History {
    Static(Isometry3<f64>),
    /// Sorted by stamp, never empty, unique stamps.
    Dynamic(VecDeque<Sample>),
}

#[derive(Debug, Clone)]
struct Link {
    parent: String,
    history: History,
}

/// The child frames whose links lead from two frames up to their common ancestor.
struct Chains<'a> {
    target: Vec<&'a str>,
    source: Vec<&'a str>,
}

/// A validated `TransformStamped`, frame ids stripped.
struct Validated<'a> {
    parent: &'a str,
    child: &'a str,
    stamp_ns: i64,
    parent_from_child: Isometry3<f64>,
}

/// The frame tree with bounded history; see the module docs.
#[derive(Debug, Clone)]
pub struct TfBuffer {
    config: TfConfig,
    /// Keyed by child frame id.
    links: HashMap<String, Link>,
}

/// A frame id as tf2 compares it: one leading `/` stripped.
fn strip_slash(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

fn saturating_ns(duration: Duration) -> i64 {
    i64::try_from(duration.as_nanos()).unwrap_or(i64::MAX)
}

fn validate(transform: &TransformStamped) -> Result<Validated<'_>, TfError> {
    let parent = strip_slash(&transform.header.frame_id);
    let child = strip_slash(&transform.child_frame_id);
    let stamp_ns = transform.header.stamp.as_nanos();
    // Names in errors are cut, so that an oversized one is not copied into every log line.
    let shown = |frame: &str| frame.chars().take(64).collect::<String>();
    let invalid = |reason| TfError::InvalidTransform {
        parent: shown(parent),
        child: shown(child),
        stamp_ns,
        reason,
    };
    if parent.len() > MAX_FRAME_ID_BYTES || child.len() > MAX_FRAME_ID_BYTES {
        return Err(invalid("frame id longer than 256 bytes"));
    }
    if parent.is_empty() || child.is_empty() {
        return Err(invalid("empty frame id"));
    }
    if parent == child {
        return Err(invalid("a frame cannot be its own parent"));
    }
    let t = &transform.transform.translation;
    if !(t.x.is_finite() && t.y.is_finite() && t.z.is_finite()) {
        return Err(invalid("non-finite translation"));
    }
    let r = &transform.transform.rotation;
    let norm = (r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w).sqrt();
    if !norm.is_finite() {
        return Err(invalid("non-finite rotation"));
    }
    if (norm - 1.0).abs() > MAX_QUATERNION_NORM_ERROR {
        return Err(invalid(
            "rotation quaternion is not of unit norm (zero or unnormalized)",
        ));
    }
    let rotation = r.to_unit().ok_or_else(|| invalid("degenerate rotation"))?;
    Ok(Validated {
        parent,
        child,
        stamp_ns,
        parent_from_child: Isometry3::from_parts(Translation3::new(t.x, t.y, t.z), rotation),
    })
}

/// Adds `sample` to a sorted history (replacing one of the same stamp) and prunes it to the
/// configured age and count; false when the sample is already too old to keep.
fn push_sample(samples: &mut VecDeque<Sample>, sample: Sample, config: &TfConfig) -> bool {
    let max_age_ns = saturating_ns(config.max_age);
    let newest_ns = samples
        .back()
        .map_or(sample.stamp_ns, |s| s.stamp_ns.max(sample.stamp_ns));
    let oldest_kept_ns = newest_ns.saturating_sub(max_age_ns);
    if sample.stamp_ns < oldest_kept_ns {
        return false;
    }
    let at = samples.partition_point(|s| s.stamp_ns < sample.stamp_ns);
    match samples.get_mut(at) {
        Some(existing) if existing.stamp_ns == sample.stamp_ns => *existing = sample,
        _ => samples.insert(at, sample),
    }
    // The newest sample is never older than `oldest_kept_ns`, so the history stays non-empty.
    while samples.len() > config.max_samples_per_link.max(1)
        || samples.front().is_some_and(|s| s.stamp_ns < oldest_kept_ns)
    {
        samples.pop_front();
    }
    true
}

/// `a` and `b` blended at `ratio` ∈ [0, 1]: lerp for translation, shortest-path slerp for
/// rotation.
fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, ratio: f64) -> Isometry3<f64> {
    let translation = a.translation.vector.lerp(&b.translation.vector, ratio);
    // `try_slerp` flips to the shortest path itself; it declines only for (numerically)
    // identical rotations, where `a`'s is the answer.
    let rotation = a
        .rotation
        .try_slerp(&b.rotation, ratio, 1e-12)
        .unwrap_or(a.rotation);
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

impl TfBuffer {
    pub fn new(config: TfConfig) -> Self {
        Self {
            config,
            links: HashMap::new(),
        }
    }

    /// Stores every transform of a `/tf` (`is_static` false) or `/tf_static` message and returns
    /// how many samples were kept (samples already older than the history window are skipped).
    ///
    /// The message is checked whole first (values, loops, frame limit), so a bad one is rejected
    /// without storing any of it and the tree is never left half-updated.
    pub fn insert_message(&mut self, msg: &TFMessage, is_static: bool) -> Result<usize, TfError> {
        let validated = msg
            .transforms
            .iter()
            .map(validate)
            .collect::<Result<Vec<_>, TfError>>()?;
        self.check_topology(&validated)?;
        Ok(validated
            .iter()
            .filter(|v| self.store(v, is_static))
            .count())
    }

    /// Pose of `source` in `target` at `stamp_ns`: maps points from source coordinates to target
    /// coordinates (`target_from_source`).
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        stamp_ns: i64,
    ) -> Result<Isometry3<f64>, TfError> {
        let (target, source) = (strip_slash(target), strip_slash(source));
        let chains = self.chains(target, source)?;
        let common_from_source = self.compose(&chains.source, stamp_ns)?;
        let common_from_target = self.compose(&chains.target, stamp_ns)?;
        Ok(common_from_target.inverse() * common_from_source)
    }

    /// Time travel: maps points from `source` at `source_ns` to `target` at `target_ns`, through
    /// `fixed`, a frame assumed not to move between the two times (`odom` for ego-motion
    /// compensation of past sweeps).
    pub fn lookup_between(
        &self,
        target: &str,
        target_ns: i64,
        source: &str,
        source_ns: i64,
        fixed: &str,
    ) -> Result<Isometry3<f64>, TfError> {
        let fixed_from_source = self.lookup(fixed, source, source_ns)?;
        let fixed_from_target = self.lookup(fixed, target, target_ns)?;
        Ok(fixed_from_target.inverse() * fixed_from_source)
    }

    /// The newest time `lookup(target, source, t)` can answer without holding a sample past its
    /// stamp: the oldest of the newest samples along the chain (tf2's answer for time 0);
    /// `None` when the chain is static and any time works.
    pub fn latest_common_time(&self, target: &str, source: &str) -> Result<Option<i64>, TfError> {
        let (target, source) = (strip_slash(target), strip_slash(source));
        let chains = self.chains(target, source)?;
        let mut latest_ns = None;
        for child in chains.target.iter().chain(&chains.source) {
            if let History::Dynamic(samples) = &self.link(child)?.history {
                if let Some(newest) = samples.back() {
                    let newest_ns = newest.stamp_ns;
                    latest_ns = Some(latest_ns.map_or(newest_ns, |l: i64| l.min(newest_ns)));
                }
            }
        }
        Ok(latest_ns)
    }

    /// Drops all dynamic history (call on a time jump backwards, e.g. a bag replayed in a loop);
    /// static links are kept.
    pub fn clear(&mut self) {
        self.links
            .retain(|_, link| matches!(link.history, History::Static(_)));
    }

    /// Rejects a batch that would close a loop or exceed the frame limit, judged on the tree as
    /// it will be after the whole batch (later transforms of a child override earlier ones).
    fn check_topology(&self, batch: &[Validated<'_>]) -> Result<(), TfError> {
        let mut new_parents: HashMap<&str, &str> = HashMap::new();
        for v in batch {
            new_parents.insert(v.child, v.parent);
        }
        let added = new_parents
            .keys()
            .filter(|c| !self.links.contains_key(**c))
            .count();
        if self.links.len() + added > self.config.max_frames {
            return Err(TfError::TooManyFrames {
                limit: self.config.max_frames,
            });
        }
        let parent_of = |frame: &str| -> Option<&str> {
            new_parents
                .get(frame)
                .copied()
                .or_else(|| self.links.get(frame).map(|l| l.parent.as_str()))
        };
        // Every walk up a loop-free tree ends within this many steps.
        let max_depth = self.links.len() + new_parents.len();
        for (&child, &parent) in &new_parents {
            let mut frame = parent;
            for _ in 0..=max_depth {
                if frame == child {
                    return Err(TfError::Cycle {
                        parent: parent.to_owned(),
                        child: child.to_owned(),
                    });
                }
                match parent_of(frame) {
                    Some(up) => frame = up,
                    None => break,
                }
            }
        }
        Ok(())
    }

    /// Stores one validated transform; false when it was too old to keep.
    fn store(&mut self, v: &Validated<'_>, is_static: bool) -> bool {
        let sample = Sample {
            stamp_ns: v.stamp_ns,
            parent_from_child: v.parent_from_child,
        };
        if !is_static {
            if let Some(Link {
                parent,
                history: History::Dynamic(samples),
            }) = self.links.get_mut(v.child)
            {
                if parent == v.parent {
                    return push_sample(samples, sample, &self.config);
                }
            }
        }
        let history = if is_static {
            History::Static(v.parent_from_child)
        } else {
            History::Dynamic(VecDeque::from([sample]))
        };
        self.links.insert(
            v.child.to_owned(),
            Link {
                parent: v.parent.to_owned(),
                history,
            },
        );
        true
    }

    /// The frames from `frame` up to its root, `frame` first; `UnknownFrame` when `frame` is
    /// neither a child nor a parent of any link.
    fn path_to_root<'a>(&'a self, frame: &'a str) -> Result<Vec<&'a str>, TfError> {
        if !self.links.contains_key(frame) && !self.links.values().any(|l| l.parent == frame) {
            return Err(TfError::UnknownFrame {
                frame: frame.to_owned(),
            });
        }
        let mut path = vec![frame];
        let mut current = frame;
        // Insertion keeps the tree loop-free, so this ends at a root.
        while let Some(link) = self.links.get(current) {
            current = &link.parent;
            path.push(current);
        }
        Ok(path)
    }

    /// The child frames from `target` and from `source` up to (not including) their first
    /// common ancestor: the links to compose, tf2's "common parent" walk.
    fn chains<'a>(&'a self, target: &'a str, source: &'a str) -> Result<Chains<'a>, TfError> {
        let mut target_path = self.path_to_root(target)?;
        let mut source_path = self.path_to_root(source)?;
        let (in_target, in_source) = target_path
            .iter()
            .enumerate()
            .find_map(|(t, frame)| source_path.iter().position(|s| s == frame).map(|s| (t, s)))
            .ok_or_else(|| TfError::NotConnected {
                target_frame: target.to_owned(),
                source_frame: source.to_owned(),
            })?;
        target_path.truncate(in_target);
        source_path.truncate(in_source);
        Ok(Chains {
            target: target_path,
            source: source_path,
        })
    }

    /// `top_from_bottom` for a path of child frames `[bottom, .., below_top]`, each link
    /// evaluated at `stamp_ns`.
    fn compose(&self, children: &[&str], stamp_ns: i64) -> Result<Isometry3<f64>, TfError> {
        children
            .iter()
            .try_fold(Isometry3::identity(), |acc, child| {
                Ok(self.link_at(child, self.link(child)?, stamp_ns)? * acc)
            })
    }

    /// The link of a child frame met on a path to the root.
    fn link(&self, child: &str) -> Result<&Link, TfError> {
        self.links.get(child).ok_or_else(|| TfError::UnknownFrame {
            frame: child.to_owned(),
        })
    }

    /// `parent_from_child` of one link at `stamp_ns`.
    fn link_at(&self, child: &str, link: &Link, stamp_ns: i64) -> Result<Isometry3<f64>, TfError> {
        let samples = match &link.history {
            History::Static(parent_from_child) => return Ok(*parent_from_child),
            History::Dynamic(samples) => samples,
        };
        let (Some(first), Some(last)) = (samples.front(), samples.back()) else {
            // Histories are never left empty; if one were, the frame has no data.
            return Err(TfError::UnknownFrame {
                frame: child.to_owned(),
            });
        };
        let tolerance_ns = saturating_ns(self.config.extrapolation_tolerance);
        if stamp_ns <= first.stamp_ns || stamp_ns >= last.stamp_ns {
            let outside_ns = if stamp_ns <= first.stamp_ns {
                first.stamp_ns.saturating_sub(stamp_ns)
            } else {
                stamp_ns.saturating_sub(last.stamp_ns)
            };
            if outside_ns > tolerance_ns {
                return Err(TfError::Extrapolation {
                    parent: link.parent.clone(),
                    child: child.to_owned(),
                    requested_ns: stamp_ns,
                    earliest_ns: first.stamp_ns,
                    latest_ns: last.stamp_ns,
                    tolerance_ns,
                });
            }
            let held = if stamp_ns <= first.stamp_ns {
                first
            } else {
                last
            };
            return Ok(held.parent_from_child);
        }
        // first < stamp < last, so both neighbours exist.
        let after = samples.partition_point(|s| s.stamp_ns <= stamp_ns);
        let (a, b) = (&samples[after - 1], &samples[after]);
        let ratio = (stamp_ns - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
        Ok(interpolate(
            &a.parent_from_child,
            &b.parent_from_child,
            ratio,
        ))
    }
}

impl Default for TfBuffer {
    fn default() -> Self {
        Self::new(TfConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn yaw_rad(rotation: &UnitQuaternion<f64>) -> f64 {
        rotation.euler_angles().2
    }

    #[test]
    fn interpolation_takes_the_shortest_path_across_the_quaternion_sign() {
        let a = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 170f64.to_radians()),
        );
        // -170° written with the opposite quaternion sign: 20° away the short way.
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, -170f64.to_radians());
        let b = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::new_unchecked(-q.into_inner()),
        );
        let mid = interpolate(&a, &b, 0.5);
        assert!((yaw_rad(&mid.rotation).abs() - std::f64::consts::PI).abs() < 1e-9);
        let same = interpolate(&a, &a, 0.3);
        assert!((yaw_rad(&same.rotation) - 170f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn an_oversized_frame_id_is_refused_and_cut_in_the_error() {
        use crate::ros::msgs::geometry_msgs::TransformStamped;
        let mut transform = TransformStamped::default();
        transform.header.frame_id = "map".into();
        transform.child_frame_id = "x".repeat(MAX_FRAME_ID_BYTES + 1);
        transform.transform.rotation.w = 1.0;
        let err = validate(&transform).err().expect("refused");
        assert!(err.to_string().contains("longer than 256 bytes"), "{err}");
        assert!(err.to_string().len() < 300, "the name is cut: {err}");
        transform.child_frame_id = "x".repeat(MAX_FRAME_ID_BYTES);
        assert!(validate(&transform).is_ok());
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use crate::ros::msgs::builtin_interfaces::Time;
    use crate::ros::msgs::geometry_msgs::{Quaternion, Transform, TransformStamped};
    use crate::ros::msgs::std_msgs::Header;
    use proptest::prelude::*;

    const NAMES: [&str; 6] = ["map", "odom", "base_link", "lidar", "camera", "imu"];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Whatever is inserted (loops, re-parenting, static over dynamic, stamps in any order),
        /// the tree keeps its frame and history limits and every frame reaches a root.
        #[test]
        fn the_buffer_stays_bounded_and_loop_free(
            inserts in proptest::collection::vec((0..6usize, 0..6usize, any::<bool>(), 0i64..30), 1..60)
        ) {
            let config = TfConfig {
                max_frames: 4,
                max_samples_per_link: 5,
                ..TfConfig::default()
            };
            let mut buffer = TfBuffer::new(config);
            for (parent, child, is_static, t) in inserts {
                let transform = TransformStamped {
                    header: Header {
                        stamp: Time::from_nanos(t * 100_000_000),
                        frame_id: NAMES[parent].into(),
                    },
                    child_frame_id: NAMES[child].into(),
                    transform: Transform {
                        rotation: Quaternion { w: 1.0, ..Default::default() },
                        ..Default::default()
                    },
                };
                let message = TFMessage { transforms: vec![transform] };
                let _ = buffer.insert_message(&message, is_static);
                prop_assert!(buffer.links.len() <= 4);
                for link in buffer.links.values() {
                    if let History::Dynamic(samples) = &link.history {
                        prop_assert!(!samples.is_empty() && samples.len() <= 5);
                    }
                }
                for start in buffer.links.keys() {
                    let mut frame = start.as_str();
                    let mut steps = 0;
                    while let Some(link) = buffer.links.get(frame) {
                        frame = &link.parent;
                        steps += 1;
                        prop_assert!(steps <= buffer.links.len(), "{start} is on a loop");
                    }
                }
            }
        }
    }
}
