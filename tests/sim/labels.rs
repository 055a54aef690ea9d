//! Ground truth agrees with the simulated motion, the interact selector with its definition,
//! and the map with the grid_map conventions.

use std::collections::BTreeMap;

use interaction_transformer::dataset::interact_frames;
use interaction_transformer::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use interaction_transformer::sim::interact::{BLOCKED_GAP_M, BLOCKED_SPEED_MPS};
use interaction_transformer::sim::{Owner, SimConfig, SimMessage, Simulator, Surface};

#[test]
fn futures_and_pasts_match_the_simulated_motion_and_counts_match_the_sweep() {
    let config = SimConfig {
        seed: 1,
        duration_s: 4.1,
        warmup_s: 15.0,
        ..Default::default()
    };
    let mut sim = Simulator::new(config).unwrap();
    let mut frames: BTreeMap<i64, GroundTruthActors> = BTreeMap::new();
    let mut blocked_checked = 0;
    while let Some(tick) = sim.tick() {
        let tick = tick.unwrap();
        let (Some(labels), Some(sweep)) = (&tick.labels, &tick.sweep) else {
            continue;
        };
        let stamp = labels.header.stamp.as_nanos();
        assert_eq!(labels.header.frame_id, "map");
        for a in &labels.actors {
            let hits = sweep
                .points
                .iter()
                .filter(|p| p.owner == Owner::Actor(a.track_id))
                .count();
            assert_eq!(a.num_lidar_points as usize, hits);
            assert_eq!(a.future.len(), 6);
            assert_eq!(a.past.len(), 4);
            for (k, s) in a.future.iter().enumerate() {
                assert_eq!(s.stamp.as_nanos(), stamp + (k as i64 + 1) * 500_000_000);
                assert!(s.valid);
            }
            assert!(a.track_id != 0, "the ego is not labelled");
        }
        // The interact selector, recomputed from its definition over every vehicle (ego too).
        let n = sim.specs().len();
        let everyone: Vec<_> = (0..n).map(|i| sim.actor_at(i, stamp).unwrap()).collect();
        let expected: Vec<u32> = labels
            .actors
            .iter()
            .filter(|a| {
                let f = &everyone[a.track_id as usize];
                let me_len = sim.specs()[a.track_id as usize].size_m.x;
                !a.parked
                    && a.velocity.x.hypot(a.velocity.y) < BLOCKED_SPEED_MPS
                    && f.lane.is_some()
                    && everyone.iter().enumerate().any(|(j, b)| {
                        j != a.track_id as usize
                            && b.lane == f.lane
                            && b.s_m > f.s_m
                            && (b.s_m - sim.specs()[j].size_m.x / 2.0) - (f.s_m + me_len / 2.0)
                                < BLOCKED_GAP_M
                    })
            })
            .map(|a| a.track_id)
            .collect();
        let mut expected = expected;
        expected.sort_unstable();
        assert_eq!(tick.blocked, expected);
        blocked_checked += expected.len();
        frames.insert(stamp, labels.clone());
    }
    assert!(
        blocked_checked > 0,
        "some actor is blocked in a 4 s urban scene"
    );
    // Futures: the state 0.5·k s ahead is the actor's labelled pose at that later frame.
    let mut matched = 0;
    for (stamp, labels) in &frames {
        for a in &labels.actors {
            for s in &a.future {
                let Some(later) = frames.get(&s.stamp.as_nanos()) else {
                    continue;
                };
                let Some(b) = later.actors.iter().find(|b| b.track_id == a.track_id) else {
                    continue;
                };
                assert_eq!(
                    (s.x, s.y, s.z),
                    (b.pose.position.x, b.pose.position.y, b.pose.position.z),
                    "track {} at {stamp}",
                    a.track_id
                );
                assert_eq!((s.vx, s.vy), (b.velocity.x, b.velocity.y));
                let yaw_b = 2.0 * b.pose.orientation.z.atan2(b.pose.orientation.w);
                assert!((s.yaw - yaw_b).sin().abs() < 1e-9);
                matched += 1;
            }
            for s in &a.past {
                let Some(earlier) = frames.get(&s.stamp.as_nanos()) else {
                    continue;
                };
                let Some(b) = earlier.actors.iter().find(|b| b.track_id == a.track_id) else {
                    continue;
                };
                assert_eq!((s.x, s.y), (b.pose.position.x, b.pose.position.y));
                matched += 1;
            }
            // Velocity agrees with the motion over the next half second (within what
            // 0.5 s of braking or accelerating can change).
            let f = &a.future[0];
            let (dx, dy) = (f.x - a.pose.position.x, f.y - a.pose.position.y);
            let predicted = (a.velocity.x * 0.5, a.velocity.y * 0.5);
            assert!(
                (dx - predicted.0).hypot(dy - predicted.1) < 0.5 * 0.5 * 8.0 * 0.5 + 0.3,
                "track {}",
                a.track_id
            );
        }
    }
    assert!(matched > 1000, "{matched} states compared");
}

#[test]
fn interactions_occur_and_the_selector_keeps_frames_around_them() {
    let config = SimConfig {
        seed: 20_001,
        duration_s: 6.0,
        warmup_s: 20.0,
        ..Default::default()
    };
    let mut sim = Simulator::new(config).unwrap();
    let (mut stamps, mut blocked, mut present) = (Vec::new(), Vec::new(), Vec::new());
    let mut parked = 0;
    while let Some(tick) = sim.tick() {
        let tick = tick.unwrap();
        if let Some(l) = tick.labels {
            stamps.push(l.header.stamp.as_nanos());
            let mut ids: Vec<u32> = l.actors.iter().map(|a| a.track_id).collect();
            ids.sort_unstable();
            present.push(ids);
            blocked.push(tick.blocked);
            parked += l.actors.iter().filter(|a| a.parked).count();
        }
    }
    let kept = interact_frames(&stamps, &blocked, &present);
    println!(
        "{} labelled frames, {} kept by the interact selector, {} parked labels",
        stamps.len(),
        kept.len(),
        parked
    );
    assert_eq!(stamps.len(), 60);
    assert!(
        !kept.is_empty(),
        "no actor entered or left a blocked state in 6 s"
    );
    // Every kept frame is within 5 s of a change of some actor's blocked state (before an
    // entry or after a release; the unit tests pin down which side).
    let changes: Vec<i64> = (1..stamps.len())
        .filter(|&k| blocked[k] != blocked[k - 1])
        .map(|k| stamps[k])
        .collect();
    assert!(kept.iter().all(|&k| changes
        .iter()
        .any(|&c| (stamps[k] - c).abs() <= 5_000_000_000)));
    assert!(parked > 0, "parked vehicles are labelled as parked");
}

#[test]
fn map_follows_the_grid_map_layout() {
    let config = SimConfig {
        seed: 2,
        duration_s: 0.05,
        warmup_s: 3.0,
        ..Default::default()
    };
    let mut sim = Simulator::new(config.clone()).unwrap();
    let map = std::iter::from_fn(|| sim.next())
        .map(Result::unwrap)
        .find_map(|m| match m.message {
            SimMessage::Map(g) => Some(g),
            _ => None,
        })
        .unwrap();
    let world = sim.world();
    let res = map.info.resolution;
    let n = (map.info.length_x / res).round() as usize;
    assert_eq!(n, config.map.cells());
    assert_eq!(map.layers, ["elevation", "road", "lane"]);
    assert_eq!(map.header.frame_id, "map");
    for layer in &map.data {
        assert_eq!(layer.data.len(), n * n);
        assert_eq!(layer.layout.dim[0].label, "column_index");
        assert_eq!(layer.layout.dim[0].size as usize, n);
        assert_eq!(layer.layout.dim[0].stride as usize, n * n);
        assert_eq!(layer.layout.dim[1].label, "row_index");
        assert_eq!(layer.layout.dim[1].stride as usize, n);
    }
    let centre = |i: usize, j: usize| {
        let p = &map.info.pose.position;
        (
            p.x + map.info.length_x / 2.0 - (i as f64 + 0.5) * res,
            p.y + map.info.length_y / 2.0 - (j as f64 + 0.5) * res,
        )
    };
    let at = |layer: usize, i: usize, j: usize| map.data[layer].data[j * n + i];
    // Elevation is the ground under the documented cell centre, everywhere.
    for (i, j) in [(0, 0), (n - 1, 0), (0, n - 1), (17, 301), (n / 2, n / 3)] {
        let (x, y) = centre(i, j);
        assert!(
            (at(0, i, j) as f64 - world.ground_z_m(x, y)).abs() < 1e-4,
            "cell ({i}, {j})"
        );
    }
    // (0, 0) is the +x/+y corner.
    let (x0, y0) = centre(0, 0);
    assert!(x0 > map.info.pose.position.x && y0 > map.info.pose.position.y);
    // Road and paint layers agree with the ground materials at cell centres.
    let (mut road, mut off, mut paint) = (0, 0, 0);
    for j in (0..n).step_by(7) {
        for i in (0..n).step_by(7) {
            let (x, y) = centre(i, j);
            let around = [
                (-0.1, -0.1),
                (0.1, 0.1),
                (-0.1, 0.1),
                (0.1, -0.1),
                (0.0, 0.0),
            ]
            .map(|(dx, dy)| world.surface.at(x + dx, y + dy));
            if around.iter().all(|s| s.is_drivable()) {
                assert_eq!(at(1, i, j), 1.0);
                road += 1;
            }
            if around.iter().all(|s| !s.is_drivable()) {
                assert_eq!(at(1, i, j), 0.0);
                assert_eq!(at(2, i, j), 0.0);
                off += 1;
            }
            if around.iter().all(|&s| s == Surface::Marking) {
                assert!(at(2, i, j) > 0.5);
                paint += 1;
            }
        }
    }
    assert!(
        road > 100 && off > 100,
        "{road} road cells, {off} off-road cells"
    );
    let _ = paint;
}
