//! Faults for a soak run: `itx replay --publish BAG --loop --faults SEED` plays the bag with
//! what networks and vehicle stacks do to a node now and then, on a fixed schedule (seconds
//! of playback) and a seeded draw, so a run can be repeated:
//! camera topics silent for a few seconds at a time, maps dropped, TF jumping far ahead and
//! far back, malformed samples (cut short, or noise behind a CDR header) on every topic, and
//! samples larger than a node should ever take on the point-cloud topic.

use rand::rngs::StdRng;
use rand::{Rng, RngCore, SeedableRng};
use serde::Serialize;

use crate::ros::cdr;
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image, PointCloud2};
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;

/// When and how often each fault happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultPlan {
    pub seed: u64,
    /// Camera messages are dropped for `camera_dropout_s` out of every this many seconds.
    pub camera_dropout_every_s: f64,
    pub camera_dropout_s: f64,
    /// Each map message is dropped with this probability.
    pub map_drop_probability: f64,
    /// A copy of a `/tf` message shifted by ±`tf_jump_s` (alternately ahead and back) goes out
    /// this often [s].
    pub tf_jump_every_s: f64,
    pub tf_jump_s: f64,
    /// A malformed copy of the current message goes out this often [s].
    pub malformed_every_s: f64,
    /// A sample of `oversized_bytes` goes out on the point-cloud topic this often [s].
    pub oversized_every_s: f64,
    pub oversized_bytes: usize,
}

impl FaultPlan {
    /// The soak run's plan (`scripts/soak.sh`): every fault at least once a minute.
    pub fn soak(seed: u64) -> Self {
        Self {
            seed,
            camera_dropout_every_s: 20.0,
            camera_dropout_s: 4.0,
            map_drop_probability: 0.5,
            tf_jump_every_s: 15.0,
            tf_jump_s: 60.0,
            malformed_every_s: 2.0,
            oversized_every_s: 60.0,
            oversized_bytes: 24 << 20,
        }
    }
}

/// What the injector did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FaultCounts {
    pub dropped: u64,
    pub malformed: u64,
    pub tf_jumps: u64,
    pub oversized: u64,
}

/// Applies a [`FaultPlan`] to the messages of one playback.
pub(crate) struct FaultInjector {
    plan: FaultPlan,
    rng: StdRng,
    next_tf_jump_s: f64,
    next_malformed_s: f64,
    next_oversized_s: f64,
    jump_ahead: bool,
    counts: FaultCounts,
}

impl FaultInjector {
    pub fn new(plan: FaultPlan) -> Self {
        Self {
            rng: StdRng::seed_from_u64(plan.seed),
            next_tf_jump_s: plan.tf_jump_every_s,
            next_malformed_s: plan.malformed_every_s,
            next_oversized_s: plan.oversized_every_s,
            jump_ahead: true,
            counts: FaultCounts::default(),
            plan,
        }
    }

    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    /// The samples (CDR, encapsulation header included) to publish on the topic of a message
    /// of `type_name` with body `data`, `elapsed_s` into the playback: none, the message, or
    /// the message and faults.
    pub fn apply(&mut self, type_name: &str, data: Vec<u8>, elapsed_s: f64) -> Vec<Vec<u8>> {
        let plan = self.plan;
        let is_camera = [
            Image::TYPE_NAME,
            CompressedImage::TYPE_NAME,
            CameraInfo::TYPE_NAME,
        ]
        .contains(&type_name);
        let is_map = [GridMap::TYPE_NAME, OccupancyGrid::TYPE_NAME].contains(&type_name);
        let camera_silent =
            is_camera && elapsed_s % plan.camera_dropout_every_s < plan.camera_dropout_s;
        let map_dropped = is_map && self.rng.random_bool(plan.map_drop_probability);
        let mut out = Vec::new();
        if camera_silent || map_dropped {
            self.counts.dropped += 1;
        } else {
            out.push(data.clone());
        }
        if type_name == TFMessage::TYPE_NAME && elapsed_s >= self.next_tf_jump_s {
            self.next_tf_jump_s += plan.tf_jump_every_s;
            let shift_s = if self.jump_ahead {
                plan.tf_jump_s
            } else {
                -plan.tf_jump_s
            };
            if let Ok(mut tf) = cdr::decode::<TFMessage>(&data) {
                for t in &mut tf.transforms {
                    let ns = t.header.stamp.as_nanos() + (shift_s * 1e9) as i64;
                    t.header.stamp = Time::from_nanos(ns);
                }
                if let Ok(bytes) = cdr::encode(&tf) {
                    out.push(bytes);
                    self.jump_ahead = !self.jump_ahead;
                    self.counts.tf_jumps += 1;
                }
            }
        }
        if elapsed_s >= self.next_malformed_s {
            self.next_malformed_s += plan.malformed_every_s;
            out.push(self.malformed(&data));
            self.counts.malformed += 1;
        }
        if type_name == PointCloud2::TYPE_NAME && elapsed_s >= self.next_oversized_s {
            self.next_oversized_s += plan.oversized_every_s;
            let mut huge = data.get(..4).unwrap_or(&[0, 1, 0, 0]).to_vec();
            huge.resize(plan.oversized_bytes, 0xA5);
            out.push(huge);
            self.counts.oversized += 1;
        }
        out
    }

    /// `data` cut short at a random point, or as much noise behind its CDR header.
    fn malformed(&mut self, data: &[u8]) -> Vec<u8> {
        let header = data.get(..4).unwrap_or(&[0, 1, 0, 0]);
        let body_len = data.len().saturating_sub(4);
        let mut bytes = header.to_vec();
        if self.rng.random_bool(0.5) {
            let cut = self.rng.random_range(0..=body_len.max(1) - 1);
            bytes.extend_from_slice(&data[4.min(data.len())..][..cut.min(body_len)]);
        } else {
            let mut noise = vec![0; body_len.clamp(16, 1 << 16)];
            self.rng.fill_bytes(&mut noise);
            bytes.extend_from_slice(&noise);
        }
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::geometry_msgs::TransformStamped;
    use crate::ros::msgs::std_msgs::Header;

    fn tf_at(stamp_ns: i64) -> Vec<u8> {
        let transform = TransformStamped {
            header: Header {
                stamp: Time::from_nanos(stamp_ns),
                frame_id: "map".into(),
            },
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        cdr::encode(&TFMessage {
            transforms: vec![transform],
        })
        .unwrap()
    }

    #[test]
    fn the_plan_drops_cameras_jumps_tf_and_adds_bad_samples_on_schedule() {
        let mut faults = FaultInjector::new(FaultPlan::soak(7));
        // Cameras are silent for the first 4 s of every 20 s.
        assert!(faults
            .apply(Image::TYPE_NAME, vec![0, 1, 0, 0], 1.0)
            .is_empty());
        assert_eq!(
            faults.apply(Image::TYPE_NAME, vec![0, 1, 0, 0], 1.9).len(),
            0
        );
        // At 15 s a TF copy 60 s ahead, then (at 30 s) one 60 s back; a malformed sample too.
        let t0 = 1_000_000_000_000;
        let ahead = faults.apply(TFMessage::TYPE_NAME, tf_at(t0), 15.0);
        assert_eq!(ahead.len(), 3, "original, jump, malformed");
        let stamp = |bytes: &[u8]| {
            cdr::decode::<TFMessage>(bytes).unwrap().transforms[0]
                .header
                .stamp
        };
        assert_eq!(stamp(&ahead[1]), Time::from_nanos(t0 + 60_000_000_000));
        let back = faults.apply(TFMessage::TYPE_NAME, tf_at(t0), 30.0);
        assert_eq!(stamp(&back[1]), Time::from_nanos(t0 - 60_000_000_000));
        assert_ne!(back[2], tf_at(t0), "malformed");
        // At 60 s an oversized sample on the point-cloud topic.
        let cloud = faults.apply(PointCloud2::TYPE_NAME, vec![0, 1, 0, 0, 9], 60.0);
        assert_eq!(cloud.last().unwrap().len(), 24 << 20);
        let counts = faults.counts();
        assert_eq!(
            (counts.dropped, counts.tf_jumps, counts.oversized),
            (2, 2, 1),
            "{counts:?}"
        );
        assert!(counts.malformed >= 2);
    }
}
