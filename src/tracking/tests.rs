use super::*;
use crate::model::ForecastWaypoint;
use nalgebra::{Translation3, UnitQuaternion};

const STEP_NS: i64 = 100_000_000;

/// The ego at (x, y) in `map`, heading `yaw_rad`.
fn ego(x_m: f64, y_m: f64, yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x_m, y_m, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad),
    )
}

/// A car at `map` position (x, y) heading +x at `speed_mps`, seen from `fixed_from_base`, with a
/// forecast that keeps its speed for 3 s.
fn car(fixed_from_base: &Isometry3<f64>, x_m: f64, y_m: f64, speed_mps: f64) -> ActorForecast {
    let base_from_fixed = fixed_from_base.inverse();
    let in_base = |x: f64, y: f64| base_from_fixed * Point3::new(x, y, 0.0);
    let yaw_rad = -yaw_of(fixed_from_base) as f32;
    let now = in_base(x_m, y_m);
    ActorForecast {
        bbox: BevBox::new(now.x as f32, now.y as f32, 4.5, 1.9, yaw_rad),
        score: 0.9,
        class: None,
        class_probabilities: None,
        waypoints: (1..=6)
            .map(|k| {
                let t = 0.5 * k as f64;
                let p = in_base(x_m + speed_mps * t, y_m);
                ForecastWaypoint {
                    time_s: t,
                    x_m: p.x as f32,
                    y_m: p.y as f32,
                    yaw_rad,
                }
            })
            .collect(),
    }
}

fn tracker() -> Tracker {
    Tracker::new(TrackerConfig::default()).unwrap()
}

#[test]
fn a_car_keeps_its_id_while_the_ego_drives_and_turns() {
    let mut tracker = tracker();
    let mut ids = Vec::new();
    let mut last = TrackUpdate::default();
    for k in 0..30 {
        let t = k as f64 * 0.1;
        // The ego drives at 8 m/s and turns slowly; the car ahead drives at 10 m/s.
        let pose = ego(8.0 * t, 0.0, 0.02 * t);
        last = tracker.update(
            k * STEP_NS,
            &pose,
            &[car(&pose, 20.0 + 10.0 * t, 3.0, 10.0)],
        );
        ids.push(last.detection_tracks[0].unwrap());
    }
    assert!(ids.iter().all(|&id| id == ids[0]), "{ids:?}");
    let track = &last.tracks[0];
    assert!(track.confirmed);
    assert_eq!((track.hits, track.misses), (30, 0));
    // 10 m/s along the car's own heading.
    assert!((track.velocity_mps[0] - 10.0).abs() < 0.05, "{track:?}");
    assert!(track.velocity_mps[1].abs() < 0.05, "{track:?}");
}

#[test]
fn two_cars_side_by_side_do_not_swap() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let mut first = None;
    for k in 0..20 {
        let t = k as f64 * 0.1;
        // Two cars 2.5 m apart in adjacent lanes, one faster, listed in changing order.
        let mut cars = vec![
            car(&pose, 10.0 + 6.0 * t, 0.0, 6.0),
            car(&pose, 12.0 + 4.0 * t, 2.5, 4.0),
        ];
        if k % 2 == 1 {
            cars.reverse();
        }
        let update = tracker.update(k * STEP_NS, &pose, &cars);
        let mut ids = update.detection_tracks.clone();
        if k % 2 == 1 {
            ids.reverse();
        }
        let ids = [ids[0].unwrap(), ids[1].unwrap()];
        assert_ne!(ids[0], ids[1]);
        assert_eq!(*first.get_or_insert(ids), ids, "frame {k}");
    }
}

#[test]
fn a_one_frame_false_positive_is_never_confirmed_and_a_confirmed_track_coasts() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let first = tracker.update(
        0,
        &pose,
        &[car(&pose, 10.0, 0.0, 5.0), car(&pose, -20.0, 9.0, 0.0)],
    );
    assert!(
        first.tracks.iter().all(|t| !t.confirmed),
        "tentative at birth"
    );
    let ghost = first.detection_tracks[1].unwrap();
    let by_id = |update: &TrackUpdate, id| update.tracks.iter().find(|t| t.track_id == id).cloned();
    let second = tracker.update(STEP_NS, &pose, &[car(&pose, 10.5, 0.0, 5.0)]);
    let id = second.detection_tracks[0].unwrap();
    assert!(by_id(&second, id).unwrap().confirmed);
    assert!(
        !by_id(&second, ghost).unwrap().confirmed,
        "the ghost coasts, unconfirmed"
    );
    // Hidden for 0.2 s: it coasts along its forecast and is found again where it drove to.
    for k in 2..4 {
        let update = tracker.update(k * STEP_NS, &pose, &[]);
        let coasting = by_id(&update, id).unwrap();
        assert_eq!(coasting.misses, k as u32 - 1);
        let expected_x = 10.0 + 5.0 * 0.1 * k as f32;
        assert!(
            (coasting.bbox.x_m - expected_x).abs() < 0.01,
            "{coasting:?}"
        );
    }
    // The ghost, unmatched since frame 0, went after max_misses (2).
    let back = tracker.update(4 * STEP_NS, &pose, &[car(&pose, 12.0, 0.0, 5.0)]);
    assert_eq!(back.detection_tracks[0], Some(id));
    assert!(by_id(&back, ghost).is_none());
    // Hidden for longer than max_coast_s (0.25 s): a new id.
    for k in 5..9 {
        tracker.update(k * STEP_NS, &pose, &[]);
    }
    let again = tracker.update(9 * STEP_NS, &pose, &[car(&pose, 14.5, 0.0, 5.0)]);
    assert_ne!(again.detection_tracks[0], Some(id));
}

#[test]
fn weak_or_distant_detections_start_no_track_and_the_gate_holds() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let mut weak = car(&pose, 10.0, 0.0, 0.0);
    weak.score = 0.05;
    assert_eq!(tracker.update(0, &pose, &[weak]).detection_tracks, [None]);
    let id = tracker
        .update(STEP_NS, &pose, &[car(&pose, 10.0, 0.0, 0.0)])
        .detection_tracks[0];
    // 6 m away in 0.1 s: outside the 5 m gate, so another actor.
    let far = tracker.update(2 * STEP_NS, &pose, &[car(&pose, 16.0, 0.0, 0.0)]);
    assert_ne!(far.detection_tracks[0], id);
}

#[test]
fn time_going_back_starts_over_without_reusing_ids() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let a = tracker.update(10 * STEP_NS, &pose, &[car(&pose, 10.0, 0.0, 0.0)]);
    let b = tracker.update(STEP_NS, &pose, &[car(&pose, 10.0, 0.0, 0.0)]);
    assert_eq!(b.tracks.len(), 1);
    assert!(b.detection_tracks[0].unwrap() > a.detection_tracks[0].unwrap());
}

#[test]
fn max_tracks_bounds_the_state() {
    let config = TrackerConfig {
        max_tracks: 3,
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(config).unwrap();
    let pose = ego(0.0, 0.0, 0.0);
    let cars: Vec<_> = (0..10)
        .map(|i| car(&pose, 10.0 * i as f64, 0.0, 0.0))
        .collect();
    let update = tracker.update(0, &pose, &cars);
    assert_eq!(update.tracks.len(), 3);
    assert_eq!(update.detection_tracks.iter().flatten().count(), 3);
}

#[test]
fn invalid_parameters_are_named() {
    let bad = TrackerConfig {
        gate_m: -1.0,
        ..TrackerConfig::default()
    };
    let err = Tracker::new(bad).unwrap_err().to_string();
    assert!(err.starts_with("tracker.gate_m = -1"), "{err}");
}

#[test]
fn a_detection_at_nan_joins_no_track_and_starts_none() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let id = tracker
        .update(0, &pose, &[car(&pose, 10.0, 0.0, 0.0)])
        .detection_tracks[0];
    let mut broken = car(&pose, 10.0, 0.0, 0.0);
    broken.bbox.x_m = f32::NAN;
    let update = tracker.update(STEP_NS, &pose, &[broken]);
    assert_eq!(update.detection_tracks, [None]);
    assert_eq!(update.tracks.len(), 1, "the track coasts");
    assert_eq!(Some(update.tracks[0].track_id), id);
    assert_eq!(update.tracks[0].misses, 1);
}

#[test]
fn a_track_reports_the_mean_class_probabilities_of_its_matches() {
    let mut tracker = tracker();
    let pose = ego(0.0, 0.0, 0.0);
    let frames = [
        [0.5, 0.5, 0.0, 0.0],
        [0.75, 0.25, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
    ];
    let mut last = TrackUpdate::default();
    for (k, p) in frames.iter().enumerate() {
        let mut detection = car(&pose, 20.0, 3.0, 0.0);
        // The third frame's detection has no probabilities (a head-less model): the mean stays.
        detection.class_probabilities = (k < 2).then_some(ClassProbabilities(*p));
        last = tracker.update(k as i64 * STEP_NS, &pose, &[detection]);
    }
    let track = &last.tracks[0];
    assert_eq!(track.hits, 3);
    assert_eq!(
        track.class_probabilities,
        Some(ClassProbabilities([0.625, 0.375, 0.0, 0.0]))
    );
}
