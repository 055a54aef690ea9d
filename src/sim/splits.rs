//! Fixed benchmark splits by seed range, so results are comparable across runs and machines.
//!
//! | split          | seeds          | frames                                          |
//! |----------------|----------------|-------------------------------------------------|
//! | `train`        | 0 ‥ 9 999      | every labelled frame                            |
//! | `val`          | 10 000 ‥ 10 499 | every labelled frame                            |
//! | `val-interact` | 10 000 ‥ 10 499 | frames picked by [`crate::dataset::interact_frames`] |
//! | `test`         | 20 000 ‥ 20 499 | every labelled frame                            |
//! | `test-interact`| 20 000 ‥ 20 499 | frames picked by [`crate::dataset::interact_frames`] |
//!
//! Scenarios use [`super::SimConfig`]'s defaults apart from the seed (20 s recorded after 20 s
//! of warm-up, labels at 10 Hz). The gaps between ranges leave room to grow each split.

use std::ops::Range;

/// A benchmark split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    Train,
    Val,
    /// The validation scenarios, restricted to frames around blocking events: where settings
    /// scored on test-interact are chosen.
    ValInteract,
    Test,
    /// The test scenarios, restricted to frames around blocking events.
    TestInteract,
}

impl Split {
    /// The scenario seeds of the split.
    pub fn seeds(self) -> Range<u64> {
        match self {
            Self::Train => 0..10_000,
            Self::Val | Self::ValInteract => 10_000..10_500,
            Self::Test | Self::TestInteract => 20_000..20_500,
        }
    }

    /// Whether only the interact selector's frames count.
    pub fn interact_only(self) -> bool {
        matches!(self, Self::ValInteract | Self::TestInteract)
    }

    /// The split named `name` (`train`, `val`, `val-interact`, `test`, `test-interact`).
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::Train,
            Self::Val,
            Self::ValInteract,
            Self::Test,
            Self::TestInteract,
        ]
        .into_iter()
        .find(|split| split.name() == name)
    }

    /// The split's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Train => "train",
            Self::Val => "val",
            Self::ValInteract => "val-interact",
            Self::Test => "test",
            Self::TestInteract => "test-interact",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_do_not_overlap_and_names_round_trip() {
        let (t, v, s) = (
            Split::Train.seeds(),
            Split::Val.seeds(),
            Split::Test.seeds(),
        );
        assert!(t.end <= v.start && v.end <= s.start);
        assert_eq!(Split::TestInteract.seeds(), s);
        assert_eq!(Split::ValInteract.seeds(), v);
        assert!(Split::TestInteract.interact_only() && !Split::Test.interact_only());
        assert!(Split::ValInteract.interact_only() && !Split::Val.interact_only());
        for name in ["train", "val", "val-interact", "test", "test-interact"] {
            assert_eq!(Split::from_name(name).map(Split::name), Some(name));
        }
        assert_eq!(Split::from_name("testing"), None);
    }
}
