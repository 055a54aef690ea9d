//! `convert kitti` on a tiny KITTI object folder written by the test: two frames, a handful of
//! points, labels with known boxes (a car with points inside, an empty van, a pedestrian and a
//! DontCare region to drop; a truck and a tram), and a calibration whose `R0_rect` turns about
//! the vertical by 0.1 rad and whose `Tr_velo_to_cam` has a translation, so box centres and
//! headings come out right only if both are inverted and applied in the right order. The bag is
//! read back and every box checked in `base_link` against values worked out by hand below.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

use interaction_transformer::bag::BagReader;
use interaction_transformer::kitti::{convert_kitti, ConvertConfig, KittiError, LabelOrigin};
use interaction_transformer::pointcloud::{decode_point_cloud, PointCloudLimits};
use interaction_transformer::ros::msgs::interaction_transformer_msgs::{
    ActorClass, GroundTruthActor, GroundTruthActors,
};
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::ros::msgs::RosMessage;
use nalgebra::{Quaternion, UnitQuaternion};

/// `R0_rect`'s turn about the camera's y axis [rad].
const THETA: f64 = 0.1;
/// `Tr_velo_to_cam`'s translation [m] (in the camera frame).
const T: [f64; 3] = [0.1, -0.2, -0.3];
const LIDAR_HEIGHT_M: f64 = 1.73;

/// The car of frame 0: bottom centre (rect), h, w, l, rotation_y.
const CAR: ([f64; 3], [f64; 3], f64) = ([2.0, 1.6, 10.0], [1.5, 1.8, 4.0], 0.0);
const VAN: ([f64; 3], [f64; 3], f64) = ([-6.0, 1.7, 25.0], [2.0, 2.0, 5.0], -FRAC_PI_2);
const TRUCK: ([f64; 3], [f64; 3], f64) = ([4.0, 1.8, 30.0], [3.0, 2.5, 10.0], 0.5);
const TRAM: ([f64; 3], [f64; 3], f64) = ([-3.0, 1.9, 15.0], [3.4, 2.6, 20.0], 3.0);

/// A label line for `(location, [h, w, l], rotation_y)`.
fn label_line(class: &str, (xyz, hwl, ry): ([f64; 3], [f64; 3], f64)) -> String {
    format!(
        "{class} 0.00 0 0.00 100.0 150.0 200.0 250.0 {} {} {} {} {} {} {ry}",
        hwl[0], hwl[1], hwl[2], xyz[0], xyz[1], xyz[2]
    )
}

/// Where the test works the calibration out by hand. With `R = [[0,-1,0],[0,0,-1],[1,0,0]]`
/// (camera x = −LiDAR y, camera y = −LiDAR z, camera z = LiDAR x), a rectified point `r` is
/// `c = roty(θ)ᵀ r` in the reference camera, then `l = Rᵀ (c − t) = (c_z − t_z, −(c_x − t_x),
/// −(c_y − t_y))` in the LiDAR frame, then `base = l + (0, 0, 1.73)`.
fn base_from_rect(r: [f64; 3]) -> [f64; 3] {
    let (s, c) = THETA.sin_cos();
    // roty(θ) = [[c,0,s],[0,1,0],[−s,0,c]]; its transpose:
    let cam = [c * r[0] - s * r[2], r[1], s * r[0] + c * r[2]];
    [
        cam[2] - T[2],
        -(cam[0] - T[0]),
        -(cam[1] - T[1]) + LIDAR_HEIGHT_M,
    ]
}

/// The box centre in `base_link`: KITTI's location is the bottom centre, y down.
fn centre_base((xyz, hwl, _): ([f64; 3], [f64; 3], f64)) -> [f64; 3] {
    base_from_rect([xyz[0], xyz[1] - hwl[0] / 2.0, xyz[2]])
}

/// The heading in `base_link`: forward `(cos ry, 0, −sin ry)` becomes
/// `(cos(ry−θ), 0, −sin(ry−θ))` in the reference camera, `(−sin(ry−θ), −cos(ry−θ), 0)` in the
/// LiDAR frame, whose heading is `θ − π/2 − ry`.
fn yaw_base(ry: f64) -> f64 {
    wrap(THETA - FRAC_PI_2 - ry)
}

fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

fn calib_text() -> String {
    let (s, c) = THETA.sin_cos();
    format!(
        "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n\
         P2: 721.5 0 609.6 44.9 0 721.5 172.9 0.2 0 0 1 0.003\n\
         R0_rect: {c} 0 {s} 0 1 0 {} 0 {c}\n\
         Tr_velo_to_cam: 0 -1 0 {} 0 0 -1 {} 1 0 0 {}\n\
         Tr_imu_to_velo: 0 0 0 0 0 0 0 0 0 0 0 0\n",
        -s, T[0], T[1], T[2]
    )
}

/// Points of frame 0: five around the car's centre, inside its box (it faces right, so its
/// 4 m length runs along LiDAR y, its 1.8 m width along x), two far from every box. LiDAR
/// frame = `base_link` minus the mounting height.
fn frame0_points() -> Vec<[f32; 4]> {
    let c = centre_base(CAR);
    let lidar = [c[0], c[1], c[2] - LIDAR_HEIGHT_M];
    let mut points: Vec<[f32; 4]> = [
        [0.0, 0.0, 0.0],
        [0.5, 1.5, 0.5],
        [-0.5, -1.5, -0.5],
        [0.6, -0.7, 0.6],
        [-0.6, 0.7, -0.6],
    ]
    .iter()
    .map(|d| {
        [
            (lidar[0] + d[0]) as f32,
            (lidar[1] + d[1]) as f32,
            (lidar[2] + d[2]) as f32,
            0.25,
        ]
    })
    .collect();
    points.push([-20.0, 5.0, -1.7, 0.5]);
    points.push([3.0, 30.0, 2.0, 0.75]);
    points
}

fn write_folder(root: &Path) {
    for dir in ["velodyne", "label_2", "calib"] {
        std::fs::create_dir_all(root.join(dir)).unwrap();
    }
    let frame1_points: Vec<[f32; 4]> = vec![[10.0, 0.0, -1.7, 0.1], [20.0, -3.0, -1.6, 0.2]];
    for (id, points) in [("000007", frame0_points()), ("000011", frame1_points)] {
        let bytes: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        std::fs::write(root.join(format!("velodyne/{id}.bin")), bytes).unwrap();
        std::fs::write(root.join(format!("calib/{id}.txt")), calib_text()).unwrap();
    }
    let frame0 = [
        label_line("Car", CAR),
        label_line("Van", VAN),
        label_line("Pedestrian", ([1.0, 1.7, 8.0], [1.8, 0.6, 0.8], 0.3)),
        "DontCare -1 -1 -10 503.89 169.71 590.61 190.13 -1 -1 -1 -1000 -1000 -1000 -10".into(),
    ];
    std::fs::write(root.join("label_2/000007.txt"), frame0.join("\n") + "\n").unwrap();
    let frame1 = [label_line("Truck", TRUCK), label_line("Tram", TRAM)];
    std::fs::write(root.join("label_2/000011.txt"), frame1.join("\r\n")).unwrap();
}

fn messages<T: RosMessage>(bag: &BagReader, topic: &str) -> Vec<(i64, T)> {
    bag.messages(Some(&[topic]))
        .map(|m| {
            let m = m.unwrap();
            (m.log_time_ns, m.decode::<T>().unwrap())
        })
        .collect()
}

fn yaw_of(actor: &GroundTruthActor) -> f64 {
    let q = &actor.pose.orientation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z));
    let (roll, pitch, yaw) = q.euler_angles();
    assert!(
        roll.abs() < 1e-9 && pitch.abs() < 1e-9,
        "boxes stay upright"
    );
    yaw
}

fn assert_box(
    actor: &GroundTruthActor,
    class: u8,
    label: ([f64; 3], [f64; 3], f64),
    num_lidar_points: u32,
) {
    let expected = centre_base(label);
    let p = &actor.pose.position;
    let got = [p.x, p.y, p.z];
    for (g, e) in got.iter().zip(expected) {
        assert!(
            (g - e).abs() < 1e-9,
            "centre {got:?}, expected {expected:?}"
        );
    }
    let yaw_error = wrap(yaw_of(actor) - yaw_base(label.2));
    assert!(yaw_error.abs() < 1e-9, "yaw off by {yaw_error} rad");
    assert_eq!(actor.classification, ActorClass { value: class });
    let [h, w, l] = label.1;
    assert_eq!((actor.length, actor.width, actor.height), (l, w, h));
    assert_eq!(actor.num_lidar_points, num_lidar_points);
    assert!(actor.past.is_empty() && actor.future.is_empty());
    assert!(!actor.parked);
}

#[test]
fn boxes_land_in_base_link_through_the_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("training");
    write_folder(&root);
    let out = dir.path().join("bag");
    let mut calls = Vec::new();
    let summary = convert_kitti(&root, &out, &ConvertConfig::default(), |done, total| {
        calls.push((done, total))
    })
    .unwrap();
    assert_eq!(calls, vec![(1, 2), (2, 2)]);
    assert_eq!(
        (
            summary.frames,
            summary.points,
            summary.vehicles,
            summary.observable_vehicles,
            summary.people,
            summary.dropped_objects
        ),
        (2, 9, 4, 1, 1, 0)
    );

    let bag = BagReader::open(&summary.bag_dir).unwrap();
    let statics: Vec<(i64, TFMessage)> = messages(&bag, "/tf_static");
    assert_eq!(statics.len(), 1);
    let mount = &statics[0].1.transforms[0];
    assert_eq!(
        (&*mount.header.frame_id, &*mount.child_frame_id),
        ("base_link", "lidar")
    );
    let t = &mount.transform.translation;
    assert_eq!([t.x, t.y, t.z], [0.0, 0.0, LIDAR_HEIGHT_M]);
    assert_eq!(mount.transform.rotation.w, 1.0);

    let stamps = [1_000_000_000, 1_100_000_000];
    let tf: Vec<(i64, TFMessage)> = messages(&bag, "/tf");
    assert_eq!(tf.iter().map(|(t, _)| *t).collect::<Vec<_>>(), stamps);
    for (_, m) in &tf {
        let ego = &m.transforms[0];
        assert_eq!(
            (&*ego.header.frame_id, &*ego.child_frame_id),
            ("map", "base_link")
        );
        let t = &ego.transform.translation;
        assert_eq!(
            [t.x, t.y, t.z, ego.transform.rotation.w],
            [0.0, 0.0, 0.0, 1.0]
        );
    }

    let clouds: Vec<(i64, PointCloud2)> = messages(&bag, "/lidar/points");
    assert_eq!(clouds.iter().map(|(t, _)| *t).collect::<Vec<_>>(), stamps);
    let decoded = decode_point_cloud(&clouds[0].1, &PointCloudLimits::default()).unwrap();
    assert_eq!(decoded.points.frame_id, "lidar");
    let written = frame0_points();
    let xyz: Vec<[f32; 3]> = written.iter().map(|p| [p[0], p[1], p[2]]).collect();
    assert_eq!(decoded.points.xyz_m, xyz);
    let intensity: Vec<f32> = written.iter().map(|p| p[3]).collect();
    assert_eq!(decoded.points.intensity, Some(intensity));
    assert_eq!(decoded.points.ring, None);

    let truth: Vec<(i64, GroundTruthActors)> = messages(&bag, "/ground_truth/actors");
    assert_eq!(truth.iter().map(|(t, _)| *t).collect::<Vec<_>>(), stamps);
    let frame0 = &truth[0].1;
    assert_eq!(frame0.header.frame_id, "map");
    assert_eq!(frame0.header.stamp.as_nanos(), stamps[0]);
    assert_eq!(
        frame0.actors.len(),
        3,
        "the pedestrian is kept, DontCare skipped"
    );
    assert_eq!(
        frame0.actors[2].classification.value,
        ActorClass::PEDESTRIAN
    );
    assert!(!frame0.actors[2].classification.is_vehicle());
    assert_box(&frame0.actors[0], ActorClass::CAR, CAR, 5);
    assert_box(&frame0.actors[1], ActorClass::VAN, VAN, 0);
    let frame1 = &truth[1].1;
    assert_box(&frame1.actors[0], ActorClass::TRUCK, TRUCK, 0);
    assert_box(&frame1.actors[1], ActorClass::BUS, TRAM, 0);
    let ids: Vec<u32> = [frame0, frame1]
        .iter()
        .flat_map(|f| f.actors.iter().map(|a| a.track_id))
        .collect();
    assert_eq!(ids, vec![1, 2, 3, 4, 5], "every box is an actor of its own");

    // A hand check of the worked numbers: the car, 10 m ahead and 2 m right in the camera's
    // view, is about 10 m ahead and 2 m right of the LiDAR; ry = 0 faces right.
    let car = centre_base(CAR);
    assert!((car[0] - 10.5).abs() < 0.2 && (car[1] + 1.0).abs() < 0.2);
    assert!((yaw_base(0.0) + FRAC_PI_2 - THETA).abs() < 1e-12);
}

#[test]
fn frames_can_be_picked_and_labels_read_at_the_box_centre() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("training");
    write_folder(&root);
    let config = ConvertConfig {
        frames: Some(vec!["000011".into()]),
        lidar_height_m: 0.33,
        label_origin: LabelOrigin::Centre,
    };
    let summary = convert_kitti(&root, &dir.path().join("bag"), &config, |_, _| {}).unwrap();
    assert_eq!((summary.frames, summary.vehicles), (1, 2));
    let bag = BagReader::open(&summary.bag_dir).unwrap();
    let truth: Vec<(i64, GroundTruthActors)> = messages(&bag, "/ground_truth/actors");
    let truck = &truth[0].1.actors[0];
    // The location is the centre itself: half a height lower than the bottom-centre reading,
    // and 1.73 − 0.33 m lower for the mounting.
    let bottom = centre_base(TRUCK);
    let expected_z = bottom[2] - TRUCK.1[0] / 2.0 - (LIDAR_HEIGHT_M - 0.33);
    assert!((truck.pose.position.z - expected_z).abs() < 1e-9);
    assert!((truck.pose.position.x - bottom[0]).abs() < 1e-9);
}

#[test]
fn broken_folders_fail_before_a_bag_is_left() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("training");
    write_folder(&root);
    let out = dir.path().join("bag");
    let pick = |id: &str| ConvertConfig {
        frames: Some(vec![id.into()]),
        ..ConvertConfig::default()
    };
    assert!(matches!(
        convert_kitti(&root, &out, &pick("000999"), |_, _| {}),
        Err(KittiError::UnknownFrame { .. })
    ));
    assert!(matches!(
        convert_kitti(&root, &out, &pick("../calib/000007"), |_, _| {}),
        Err(KittiError::InvalidConfig(_))
    ));
    std::fs::write(root.join("label_2/000011.txt"), "Car 0 0 0\n").unwrap();
    assert!(matches!(
        convert_kitti(&root, &out, &ConvertConfig::default(), |_, _| {}),
        Err(KittiError::InvalidLabel { line: 1, .. })
    ));
    assert!(!out.exists(), "a failed conversion leaves no bag");
    std::fs::remove_file(root.join("calib/000007.txt")).unwrap();
    assert!(matches!(
        convert_kitti(&root, &out, &ConvertConfig::default(), |_, _| {}),
        Err(KittiError::File(_))
    ));
    assert!(!out.exists());
}
