//! The transform buffer against hand-computed poses: chains, interpolation, extrapolation,
//! bounded history, errors.

use std::f64::consts::FRAC_PI_2;
use std::time::Duration;

use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::geometry_msgs::{
    Quaternion, Transform, TransformStamped, Vector3,
};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::tf::{TfBuffer, TfConfig, TfError};
use nalgebra::{Point3, Vector3 as NaVector3};

const SEC: i64 = 1_000_000_000;

fn link(parent: &str, child: &str, stamp_ns: i64, xyz: [f64; 3], yaw_rad: f64) -> TransformStamped {
    TransformStamped {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 {
                x: xyz[0],
                y: xyz[1],
                z: xyz[2],
            },
            rotation: Quaternion::from_yaw(yaw_rad),
        },
    }
}

fn msg(transforms: Vec<TransformStamped>) -> TFMessage {
    TFMessage { transforms }
}

fn assert_point(actual: Point3<f64>, expected: [f64; 3]) {
    let expected = Point3::from(expected);
    assert!(
        (actual - expected).norm() < 1e-9,
        "got {actual}, expected {expected}"
    );
}

/// map → odom (dynamic) → base_link (dynamic) → lidar (static, yawed 180° and raised).
fn vehicle_tree() -> TfBuffer {
    let mut tf = TfBuffer::new(TfConfig::default());
    let lidar = link(
        "base_link",
        "lidar",
        0,
        [0.5, 0.0, 1.8],
        std::f64::consts::PI,
    );
    assert_eq!(tf.insert_message(&msg(vec![lidar]), true), Ok(1));
    let dynamic = vec![
        link("map", "odom", 0, [1.0, 2.0, 0.0], FRAC_PI_2),
        link("odom", "base_link", 0, [3.0, 0.0, 0.0], 0.0),
        link("map", "odom", 2 * SEC, [1.0, 2.0, 0.0], FRAC_PI_2),
        link("odom", "base_link", 2 * SEC, [5.0, 0.0, 0.0], 0.0),
    ];
    assert_eq!(tf.insert_message(&msg(dynamic), false), Ok(4));
    tf
}

#[test]
fn chain_with_static_lidar_matches_hand_computed_pose() {
    let tf = vehicle_tree();
    let map_from_lidar = tf.lookup("map", "lidar", 0).unwrap();
    // lidar (1,0,0) → base_link: yaw 180° gives (-1,0,0), + (0.5,0,1.8) = (-0.5,0,1.8);
    // → odom: + (3,0,0) = (2.5,0,1.8); → map: yaw 90° gives (0,2.5,1.8), + (1,2,0).
    assert_point(map_from_lidar * Point3::new(1.0, 0.0, 0.0), [1.0, 4.5, 1.8]);
    // The lidar's x axis points along map −y (180° + 90°).
    let x_axis = map_from_lidar * NaVector3::x();
    assert!((x_axis - NaVector3::new(0.0, -1.0, 0.0)).norm() < 1e-9);
    // The reverse lookup is the inverse, through the same chain.
    let lidar_from_map = tf.lookup("lidar", "map", 0).unwrap();
    assert_point(lidar_from_map * Point3::new(1.0, 4.5, 1.8), [1.0, 0.0, 0.0]);
    // Between two frames below the root only their own links count: base_link from lidar.
    let base_from_lidar = tf.lookup("base_link", "lidar", 0).unwrap();
    assert_point(base_from_lidar * Point3::origin(), [0.5, 0.0, 1.8]);
    // Same frame: identity.
    assert_eq!(
        tf.lookup("odom", "odom", 0).unwrap(),
        nalgebra::Isometry3::identity()
    );
}

#[test]
fn chain_is_interpolated_between_samples_and_static_link_needs_no_time() {
    let tf = vehicle_tree();
    // At 1 s, base_link is halfway between x = 3 and x = 5 in odom.
    let map_from_lidar = tf.lookup("map", "lidar", SEC).unwrap();
    assert_point(map_from_lidar * Point3::new(1.0, 0.0, 0.0), [1.0, 5.5, 1.8]);
    // A purely static chain answers at any time, far outside the dynamic range.
    let base_from_lidar = tf.lookup("base_link", "lidar", 1000 * SEC).unwrap();
    assert_point(base_from_lidar * Point3::origin(), [0.5, 0.0, 1.8]);
    assert_eq!(tf.latest_common_time("base_link", "lidar"), Ok(None));
    assert_eq!(tf.latest_common_time("map", "lidar"), Ok(Some(2 * SEC)));
}

#[test]
fn rotation_is_slerped_and_translation_lerped_at_the_midpoint() {
    let mut tf = TfBuffer::new(TfConfig::default());
    let samples = vec![
        link("odom", "base_link", 10 * SEC, [0.0, 0.0, 0.0], 0.0),
        link("odom", "base_link", 11 * SEC, [2.0, 0.0, 0.0], FRAC_PI_2),
    ];
    tf.insert_message(&msg(samples), false).unwrap();
    let mid = tf.lookup("odom", "base_link", 10 * SEC + SEC / 2).unwrap();
    assert!((mid.rotation.angle() - FRAC_PI_2 / 2.0).abs() < 1e-9);
    assert!((mid.rotation.euler_angles().2 - FRAC_PI_2 / 2.0).abs() < 1e-9);
    assert_point(mid * Point3::origin(), [1.0, 0.0, 0.0]);
    // A quarter of the way: 22.5°.
    let quarter = tf.lookup("odom", "base_link", 10 * SEC + SEC / 4).unwrap();
    assert!((quarter.rotation.euler_angles().2 - FRAC_PI_2 / 4.0).abs() < 1e-9);
}

#[test]
fn extrapolation_within_tolerance_holds_the_end_sample_and_beyond_it_fails() {
    let config = TfConfig {
        extrapolation_tolerance: Duration::from_millis(50),
        ..TfConfig::default()
    };
    let mut tf = TfBuffer::new(config);
    let samples = vec![
        link("odom", "base_link", 10 * SEC, [0.0, 0.0, 0.0], 0.0),
        link("odom", "base_link", 11 * SEC, [2.0, 0.0, 0.0], 0.0),
    ];
    tf.insert_message(&msg(samples), false).unwrap();
    let held = tf
        .lookup("odom", "base_link", 11 * SEC + 40_000_000)
        .unwrap();
    assert_point(held * Point3::origin(), [2.0, 0.0, 0.0]);
    let before = tf
        .lookup("odom", "base_link", 10 * SEC - 50_000_000)
        .unwrap();
    assert_point(before * Point3::origin(), [0.0, 0.0, 0.0]);
    let requested_ns = 11 * SEC + 60_000_000;
    assert_eq!(
        tf.lookup("odom", "base_link", requested_ns),
        Err(TfError::Extrapolation {
            parent: "odom".into(),
            child: "base_link".into(),
            requested_ns,
            earliest_ns: 10 * SEC,
            latest_ns: 11 * SEC,
            tolerance_ns: 50_000_000,
        })
    );
    assert!(matches!(
        tf.lookup("base_link", "odom", 10 * SEC - 51_000_000),
        Err(TfError::Extrapolation { requested_ns, .. }) if requested_ns == 10 * SEC - 51_000_000
    ));
}

#[test]
fn unknown_and_disconnected_frames_are_typed_errors() {
    let mut tf = vehicle_tree();
    assert_eq!(
        tf.lookup("map", "camera", 0),
        Err(TfError::UnknownFrame {
            frame: "camera".into()
        })
    );
    assert_eq!(
        tf.lookup("nowhere", "map", 0),
        Err(TfError::UnknownFrame {
            frame: "nowhere".into()
        })
    );
    tf.insert_message(&msg(vec![link("world", "radar", 0, [0.0; 3], 0.0)]), true)
        .unwrap();
    assert_eq!(
        tf.lookup("lidar", "radar", 0),
        Err(TfError::NotConnected {
            target_frame: "lidar".into(),
            source_frame: "radar".into()
        })
    );
    assert_eq!(
        tf.latest_common_time("world", "odom"),
        Err(TfError::NotConnected {
            target_frame: "world".into(),
            source_frame: "odom".into()
        })
    );
}

#[test]
fn history_is_bounded_by_age_and_by_count() {
    let by_age = TfConfig {
        max_age: Duration::from_secs(1),
        ..TfConfig::default()
    };
    let mut tf = TfBuffer::new(by_age);
    // 0.0 s … 3.0 s every 0.1 s.
    let samples =
        (0..=30).map(|k| link("odom", "base_link", k * SEC / 10, [k as f64, 0.0, 0.0], 0.0));
    assert_eq!(tf.insert_message(&msg(samples.collect()), false), Ok(31));
    match tf.lookup("odom", "base_link", 0) {
        Err(TfError::Extrapolation {
            earliest_ns,
            latest_ns,
            ..
        }) => {
            assert_eq!((earliest_ns, latest_ns), (2 * SEC, 3 * SEC));
        }
        other => panic!("expected the old samples to be gone, got {other:?}"),
    }
    // Still interpolates inside the window.
    let pose = tf.lookup("odom", "base_link", 2 * SEC + SEC / 20).unwrap();
    assert_point(pose * Point3::origin(), [20.5, 0.0, 0.0]);
    // A sample older than the window is not stored, and says so.
    assert_eq!(
        tf.insert_message(
            &msg(vec![link("odom", "base_link", SEC, [0.0; 3], 0.0)]),
            false
        ),
        Ok(0)
    );

    let by_count = TfConfig {
        max_samples_per_link: 5,
        ..TfConfig::default()
    };
    let mut tf = TfBuffer::new(by_count);
    for k in 0..=30 {
        let sample = link("odom", "base_link", k * SEC / 10, [k as f64, 0.0, 0.0], 0.0);
        tf.insert_message(&msg(vec![sample]), false).unwrap();
    }
    match tf.lookup("odom", "base_link", 0) {
        Err(TfError::Extrapolation {
            earliest_ns,
            latest_ns,
            ..
        }) => {
            assert_eq!((earliest_ns, latest_ns), (26 * SEC / 10, 3 * SEC));
        }
        other => panic!("expected only 5 samples to remain, got {other:?}"),
    }
}

#[test]
fn out_of_order_samples_are_sorted_and_equal_stamps_replaced() {
    let mut tf = TfBuffer::new(TfConfig::default());
    let samples = vec![
        link("odom", "base_link", 2 * SEC, [2.0, 0.0, 0.0], 0.0),
        link("odom", "base_link", 0, [0.0, 0.0, 0.0], 0.0),
        link("odom", "base_link", SEC, [9.0, 0.0, 0.0], 0.0),
        link("odom", "base_link", SEC, [1.0, 0.0, 0.0], 0.0),
    ];
    tf.insert_message(&msg(samples), false).unwrap();
    let pose = tf.lookup("odom", "base_link", SEC / 2).unwrap();
    assert_point(pose * Point3::origin(), [0.5, 0.0, 0.0]);
    let pose = tf.lookup("odom", "base_link", 3 * SEC / 2).unwrap();
    assert_point(pose * Point3::origin(), [1.5, 0.0, 0.0]);
}

#[test]
fn invalid_transforms_reject_the_whole_message() {
    let mut tf = TfBuffer::new(TfConfig::default());
    let good = link("odom", "base_link", 0, [1.0, 0.0, 0.0], 0.0);
    let mut nan = link("base_link", "lidar", 0, [0.0; 3], 0.0);
    nan.transform.translation.y = f64::NAN;
    let mut zero_quaternion = link("base_link", "lidar", 0, [0.0; 3], 0.0);
    zero_quaternion.transform.rotation = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 0.0,
    };
    let mut unnormalized = link("base_link", "lidar", 0, [0.0; 3], 0.0);
    unnormalized.transform.rotation.w = 2.0;
    let mut inf_rotation = link("base_link", "lidar", 0, [0.0; 3], 0.0);
    inf_rotation.transform.rotation.x = f64::INFINITY;
    let self_parent = link("lidar", "lidar", 0, [0.0; 3], 0.0);
    let empty = link("", "lidar", 0, [0.0; 3], 0.0);
    for bad in [
        nan,
        zero_quaternion,
        unnormalized,
        inf_rotation,
        self_parent,
        empty,
    ] {
        let result = tf.insert_message(&msg(vec![good.clone(), bad.clone()]), false);
        assert!(
            matches!(&result, Err(TfError::InvalidTransform { child, .. }) if child == "lidar"),
            "{bad:?} gave {result:?}"
        );
    }
    // Nothing of those messages was stored.
    assert_eq!(
        tf.lookup("odom", "base_link", 0),
        Err(TfError::UnknownFrame {
            frame: "odom".into()
        })
    );
}

#[test]
fn loops_and_frame_limit_are_rejected() {
    let mut tf = TfBuffer::new(TfConfig {
        max_frames: 4,
        ..TfConfig::default()
    });
    tf.insert_message(
        &msg(vec![
            link("a", "b", 0, [0.0; 3], 0.0),
            link("b", "c", 0, [0.0; 3], 0.0),
        ]),
        true,
    )
    .unwrap();
    assert_eq!(
        tf.insert_message(&msg(vec![link("c", "a", 0, [0.0; 3], 0.0)]), true),
        Err(TfError::Cycle {
            parent: "c".into(),
            child: "a".into()
        })
    );
    // A loop formed inside one message is caught too.
    assert!(matches!(
        tf.insert_message(
            &msg(vec![
                link("x", "y", 0, [0.0; 3], 0.0),
                link("y", "x", 0, [0.0; 3], 0.0)
            ]),
            true
        ),
        Err(TfError::Cycle { .. })
    ));
    assert_eq!(
        tf.insert_message(
            &msg(vec![
                link("c", "d", 0, [0.0; 3], 0.0),
                link("d", "e", 0, [0.0; 3], 0.0),
                link("e", "f", 0, [0.0; 3], 0.0)
            ]),
            true
        ),
        Err(TfError::TooManyFrames { limit: 4 })
    );
    tf.insert_message(&msg(vec![link("c", "d", 0, [0.0; 3], 0.0)]), true)
        .unwrap();
    assert!(tf.lookup("a", "d", 0).is_ok());
}

#[test]
fn leading_slashes_are_stripped_and_reparenting_follows_the_newest_parent() {
    let mut tf = TfBuffer::new(TfConfig::default());
    tf.insert_message(
        &msg(vec![link("/odom", "/base_link", 0, [1.0, 0.0, 0.0], 0.0)]),
        false,
    )
    .unwrap();
    let pose = tf.lookup("odom", "/base_link", 0).unwrap();
    assert_point(pose * Point3::origin(), [1.0, 0.0, 0.0]);
    // base_link moves under `map`: the odom link is gone.
    tf.insert_message(
        &msg(vec![link("map", "base_link", SEC, [7.0, 0.0, 0.0], 0.0)]),
        false,
    )
    .unwrap();
    let pose = tf.lookup("map", "base_link", SEC).unwrap();
    assert_point(pose * Point3::origin(), [7.0, 0.0, 0.0]);
    assert_eq!(
        tf.lookup("odom", "base_link", SEC),
        Err(TfError::UnknownFrame {
            frame: "odom".into()
        })
    );
}

#[test]
fn time_travel_lookup_moves_points_through_the_fixed_frame() {
    let tf = vehicle_tree();
    // base_link drove from x = 3 (t = 0) to x = 5 (t = 2 s) in odom: a point at the old base
    // origin is 2 m behind the new one.
    let base_now_from_base_then = tf
        .lookup_between("base_link", 2 * SEC, "base_link", 0, "odom")
        .unwrap();
    assert_point(base_now_from_base_then * Point3::origin(), [-2.0, 0.0, 0.0]);
    // Through lidar frames at two times (lidar is 180° yawed): the old lidar origin is 2 m
    // behind, i.e. +2 m along the new lidar's x.
    let lidar_now_from_lidar_then = tf
        .lookup_between("lidar", 2 * SEC, "lidar", 0, "map")
        .unwrap();
    assert_point(
        lidar_now_from_lidar_then * Point3::origin(),
        [2.0, 0.0, 0.0],
    );
}

#[test]
fn clear_drops_dynamic_history_but_keeps_static_links() {
    let mut tf = vehicle_tree();
    tf.clear();
    assert_eq!(
        tf.lookup("map", "lidar", 0),
        Err(TfError::UnknownFrame {
            frame: "map".into()
        })
    );
    let base_from_lidar = tf.lookup("base_link", "lidar", 0).unwrap();
    assert_point(base_from_lidar * Point3::origin(), [0.5, 0.0, 1.8]);
    // After a jump back in time the buffer accepts the new, earlier stamps.
    tf.insert_message(
        &msg(vec![link("odom", "base_link", -SEC, [4.0, 0.0, 0.0], 0.0)]),
        false,
    )
    .unwrap();
    let odom_from_lidar = tf.lookup("odom", "lidar", -SEC).unwrap();
    assert_point(odom_from_lidar * Point3::origin(), [4.5, 0.0, 1.8]);
}
