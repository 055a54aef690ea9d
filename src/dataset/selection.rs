//! Which of a scene's frames a split uses: every frame, or ATG4D-interact's (Li et al., IROS
//! 2020, §IV): "We extend each keyframe temporally by 5 seconds from the past or into the
//! future depending on whether the actor is entering or leaving the blocking status" — the 5 s
//! before an actor becomes blocked ([`crate::sim::interact::blocked`]), the 5 s after it is
//! released.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::sim::TrainingSample;

/// Length of the snippet kept before an entering event or after a leaving one [s].
pub const EVENT_WINDOW_S: f64 = 5.0;

/// Indices of the frames to keep, given each frame's stamp [ns] (ascending) and blocked set
/// (ascending ids, from [`crate::sim::interact::blocked`]): the frames up to 5 s before a frame where some actor
/// became blocked, and up to 5 s after a frame where one was released (both ends included).
/// An actor seen in only one of two consecutive frames does not make an event.
pub fn interact_frames(
    stamps_ns: &[i64],
    blocked_sets: &[Vec<u32>],
    present: &[Vec<u32>],
) -> Vec<usize> {
    let mut windows = Vec::new();
    for k in 1..stamps_ns.len().min(blocked_sets.len()).min(present.len()) {
        let changed = |a: &[u32], b: &[u32], seen: &[u32]| {
            a.iter()
                .any(|id| b.binary_search(id).is_err() && seen.binary_search(id).is_ok())
        };
        let (prev, now) = (&blocked_sets[k - 1], &blocked_sets[k]);
        let entered = changed(now, prev, &present[k - 1]);
        let left = changed(prev, now, &present[k]);
        let window_ns = (EVENT_WINDOW_S * 1e9) as i64;
        if entered {
            windows.push((stamps_ns[k] - window_ns, stamps_ns[k]));
        }
        if left {
            windows.push((stamps_ns[k], stamps_ns[k] + window_ns));
        }
    }
    (0..stamps_ns.len())
        .filter(|&k| {
            windows
                .iter()
                .any(|&(start, end)| (start..=end).contains(&stamps_ns[k]))
        })
        .collect()
}

/// Which of a scene's labelled frames are used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameSelection {
    /// Every frame.
    #[default]
    All,
    /// Only the frames [`interact_frames`] keeps (ATG4D-interact's rule).
    Interact,
}

/// What [`interact_frames`] needs of each frame of a scene, gathered frame by frame.
#[derive(Debug, Default)]
pub struct InteractTrace {
    stamps_ns: Vec<i64>,
    blocked: Vec<Vec<u32>>,
    present: Vec<Vec<u32>>,
}

impl InteractTrace {
    /// Records the scene's next frame.
    pub fn push(&mut self, sample: &TrainingSample) {
        let mut present: Vec<u32> = sample.labels.actors.iter().map(|a| a.track_id).collect();
        present.sort_unstable();
        self.stamps_ns.push(sample.stamp_ns);
        self.blocked.push(sample.blocked.clone());
        self.present.push(present);
    }

    /// Indices of the recorded frames the interact selector keeps.
    pub fn kept(&self) -> Vec<usize> {
        interact_frames(&self.stamps_ns, &self.blocked, &self.present)
    }
}

/// A scene's samples, pushed in order, handed back with their frame index as `selection` keeps
/// them. [`FrameSelection::Interact`] decides on a frame only once the scene has run
/// [`EVENT_WINDOW_S`] past it (no later event can reach back further), so it holds at most
/// that much of the scene — about 50 samples at 10 Hz — whatever the scene's length.
#[derive(Debug)]
pub struct FrameSelector {
    selection: FrameSelection,
    trace: InteractTrace,
    /// Frames not yet decided on, oldest first.
    pending: VecDeque<(usize, TrainingSample)>,
}

impl FrameSelector {
    pub fn new(selection: FrameSelection) -> Self {
        Self {
            selection,
            trace: InteractTrace::default(),
            pending: VecDeque::new(),
        }
    }

    /// Records the scene's next sample; returns the earlier ones (and this one) now known to be
    /// kept, in frame order.
    pub fn push(&mut self, sample: TrainingSample) -> Vec<(usize, TrainingSample)> {
        let index = self.trace.stamps_ns.len();
        self.trace.push(&sample);
        if self.selection == FrameSelection::All {
            return vec![(index, sample)];
        }
        self.pending.push_back((index, sample));
        self.release(false)
    }

    /// The scene has ended: the held samples that are kept, in frame order.
    pub fn finish(mut self) -> Vec<(usize, TrainingSample)> {
        self.release(true)
    }

    fn release(&mut self, scene_ended: bool) -> Vec<(usize, TrainingSample)> {
        let window_ns = (EVENT_WINDOW_S * 1e9) as i64;
        let newest_ns = self.trace.stamps_ns.last().copied().unwrap_or(i64::MIN);
        let decided =
            |sample: &TrainingSample| scene_ended || newest_ns - sample.stamp_ns > window_ns;
        if !self
            .pending
            .front()
            .is_some_and(|(_, sample)| decided(sample))
        {
            return Vec::new();
        }
        let kept = self.trace.kept();
        let mut out = Vec::new();
        while let Some((index, sample)) = self.pending.pop_front() {
            if !decided(&sample) {
                self.pending.push_front((index, sample));
                break;
            }
            if kept.binary_search(&index).is_ok() {
                out.push((index, sample));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_selector_streams_the_kept_frames_holding_at_most_the_event_window() {
        use crate::ros::msgs::interaction_transformer_msgs::{GroundTruthActor, GroundTruthActors};
        // 20 s at 10 Hz; actor 3 is blocked from 8.0 s to 11.9 s.
        let sample = |k: i64| TrainingSample {
            stamp_ns: k * 100_000_000,
            sweeps: Vec::new(),
            tf: Vec::new(),
            tf_static: Default::default(),
            camera: None,
            map: Default::default(),
            labels: GroundTruthActors {
                actors: vec![GroundTruthActor {
                    track_id: 3,
                    ..Default::default()
                }],
                ..Default::default()
            },
            blocked: if (80..120).contains(&k) {
                vec![3]
            } else {
                vec![]
            },
        };
        let expected: Vec<usize> = (30..=80).chain(120..=170).collect();
        let mut selector = FrameSelector::new(FrameSelection::Interact);
        let (mut kept, mut most_held) = (Vec::new(), 0);
        for k in 0..200 {
            for (index, sample) in selector.push(sample(k)) {
                assert_eq!(sample.stamp_ns, index as i64 * 100_000_000);
                kept.push(index);
            }
            most_held = most_held.max(selector.pending.len());
        }
        assert!(
            kept.len() > 50,
            "frames are handed back before the scene ends"
        );
        kept.extend(selector.finish().into_iter().map(|(index, _)| index));
        assert_eq!(kept, expected);
        assert_eq!(most_held, 51, "5 s of frames ahead, both ends included");

        let mut all = FrameSelector::new(FrameSelection::All);
        assert_eq!(all.push(sample(0)).len(), 1, "every frame, at once");
        assert!(all.finish().is_empty());
    }

    #[test]
    fn keeps_five_seconds_before_an_entry_and_after_a_release() {
        let stamps: Vec<i64> = (0..100).map(|k| k * 100_000_000).collect(); // 10 Hz, 10 s
        let mut sets = vec![Vec::new(); 100];
        for s in sets.iter_mut().take(60).skip(40) {
            *s = vec![3]; // actor 3 blocked from 4.0 s to 5.9 s
        }
        let present = vec![vec![3, 4]; 100];
        let kept = interact_frames(&stamps, &sets, &present);
        // Entering at 4.0 s keeps 0 … 4.0 s; leaving at 6.0 s keeps 6.0 … 9.9 s (the end).
        let expected: Vec<usize> = (0..=40).chain(60..100).collect();
        assert_eq!(kept, expected);
        // An actor that merely appears blocked (not present before) is no event.
        let mut appearing = vec![Vec::new(); 10];
        appearing[5] = vec![9];
        let present: Vec<Vec<u32>> = (0..10)
            .map(|k| if k >= 5 { vec![9] } else { vec![] })
            .collect();
        let slow: Vec<i64> = (0..10).map(|k| k * 1_000_000_000).collect(); // 1 Hz
        let kept = interact_frames(&slow, &appearing, &present);
        assert_eq!(
            kept,
            vec![6, 7, 8, 9],
            "only leaving at frame 6 is an event"
        );
    }
}
