//! The traffic rule behind the "interact" frames (Li et al., IROS 2020, §IV): an actor is
//! *blocked* when it is not parked, moves slower than 0.2 m/s, and another vehicle is less than
//! 5 m ahead of it (bumper to bumper, along the lane) in the same lane. The simulator records
//! each frame's blocked set; the dataset's frame selection
//! ([`crate::dataset::interact_frames`]) picks the frames around changes of it.

use super::road::LaneId;

/// Speed below which an actor counts as stopped [m/s].
pub const BLOCKED_SPEED_MPS: f64 = 0.2;
/// Largest bumper-to-bumper gap to the vehicle ahead of a blocked actor [m].
pub const BLOCKED_GAP_M: f64 = 5.0;

/// An actor's place in its lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneOccupant {
    pub track_id: u32,
    /// `None` off the lanes (shoulder parking).
    pub lane: Option<LaneId>,
    /// Station of the box centre along the lane [m].
    pub s_m: f64,
    pub length_m: f64,
    pub speed_mps: f64,
    pub parked: bool,
}

/// Track ids of the blocked actors among `occupants`, ascending.
pub fn blocked(occupants: &[LaneOccupant]) -> Vec<u32> {
    let mut out: Vec<u32> = occupants
        .iter()
        .filter(|a| !a.parked && a.speed_mps < BLOCKED_SPEED_MPS && a.lane.is_some())
        .filter(|a| {
            occupants.iter().any(|b| {
                b.track_id != a.track_id && b.lane == a.lane && b.s_m > a.s_m && {
                    let gap = (b.s_m - b.length_m / 2.0) - (a.s_m + a.length_m / 2.0);
                    gap < BLOCKED_GAP_M
                }
            })
        })
        .map(|a| a.track_id)
        .collect();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn occ(
        track_id: u32,
        lane: Option<LaneId>,
        s_m: f64,
        speed_mps: f64,
        parked: bool,
    ) -> LaneOccupant {
        LaneOccupant {
            track_id,
            lane,
            s_m,
            length_m: 4.0,
            speed_mps,
            parked,
        }
    }

    #[test]
    fn selects_exactly_the_blocked_actors() {
        let actors = [
            occ(1, Some(0), 50.0, 0.0, false), // head of a queue: nothing ahead
            occ(2, Some(0), 42.0, 0.1, false), // gap 4 m → blocked
            occ(3, Some(0), 33.0, 0.0, false), // gap 5 m exactly → not (< 5 m required)
            occ(4, Some(0), 28.5, 0.3, false), // gap 0.5 m but moving 0.3 m/s → not
            occ(5, Some(1), 44.0, 0.0, false), // other lane, beside 1 → not
            occ(6, Some(2), 20.0, 0.0, true),  // double-parked: never selected itself …
            occ(7, Some(2), 14.0, 0.0, false), // … but blocks the one behind it (gap 2 m)
            occ(8, None, 14.0, 0.0, false),    // off the lanes
            occ(9, Some(3), 10.0, 0.0, false), // vehicle *behind* it at 1 m does not count
            occ(10, Some(3), 5.0, 0.0, false), // gap 1 m to 9 → blocked
        ];
        assert_eq!(blocked(&actors), vec![2, 7, 10]);
    }
}
