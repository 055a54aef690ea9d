//! The BEV front end end to end: TF + map + sweeps in, the voxelized tensor out, with real
//! PointCloud2 / TFMessage / GridMap messages and a bag of an analytic scene written by rosbags.

use crate::support;

use interaction_transformer::bag::BagReader;
use interaction_transformer::bev::{BevGeometry, BevTensor, VoxelizerConfig};
use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::frontend::{BevFrame, Frontend, FrontendError, MapSource};
use interaction_transformer::map::{Lanelet2Options, MapRaster};
use interaction_transformer::pipeline::{Pipeline, PipelineConfig};
use interaction_transformer::replay::replay_frames;
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::geometry_msgs::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3,
};
use interaction_transformer::ros::msgs::grid_map_msgs::{GridMap, GridMapInfo};
use interaction_transformer::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use interaction_transformer::ros::msgs::sensor_msgs::{PointCloud2, PointField};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer::sweeps::EgoCrop;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

const LIDAR_HEIGHT_M: f64 = 1.8;

fn config() -> PerceptionConfig {
    PerceptionConfig {
        bev: VoxelizerConfig {
            grid: BevGeometry {
                x_min_m: -20.0,
                x_max_m: 20.0,
                y_min_m: -20.0,
                y_max_m: 20.0,
                resolution_m: 0.5,
            },
            z_min_m: 0.0,
            z_max_m: 3.0,
            z_bin_m: 1.0,
            max_sweeps: 3,
            map_channels: true,
            ..VoxelizerConfig::default()
        },
        ..Default::default()
    }
}

fn header(stamp_ns: i64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame.into(),
    }
}

fn tf(parent: &str, child: &str, stamp_ns: i64, pose: &Isometry3<f64>) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(stamp_ns, parent),
            child_frame_id: child.into(),
            transform: Transform::from(pose),
        }],
    }
}

fn cloud(stamp_ns: i64, points: &[[f32; 3]]) -> PointCloud2 {
    let fields = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(i, n)| PointField {
            name: (*n).into(),
            offset: 4 * i as u32,
            datatype: PointField::FLOAT32,
            count: 1,
        })
        .collect();
    PointCloud2 {
        header: header(stamp_ns, "lidar"),
        height: 1,
        width: points.len() as u32,
        fields,
        is_bigendian: false,
        point_step: 12,
        row_step: 12 * points.len() as u32,
        data: points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
        is_dense: true,
    }
}

/// The ego pose in `map` at time `t_s`: driving along map x at 10 m/s, yawed 30°.
fn map_from_base(t_s: f64) -> Isometry3<f64> {
    let yaw = 30f64.to_radians();
    Isometry3::from_parts(
        Translation3::new(
            100.0 + 10.0 * t_s * yaw.cos(),
            50.0 + 10.0 * t_s * yaw.sin(),
            0.0,
        ),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn base_from_lidar() -> Isometry3<f64> {
    Isometry3::translation(1.0, 0.0, LIDAR_HEIGHT_M)
}

/// Feeds TF at 50 Hz up to `until_ns` (inclusive) starting at `from_ns`.
fn feed_tf(frontend: &mut Frontend, from_ns: i64, until_ns: i64) {
    let mut t = from_ns;
    while t <= until_ns {
        frontend
            .on_tf(
                &tf("map", "base_link", t, &map_from_base(t as f64 * 1e-9)),
                false,
            )
            .unwrap();
        t += 20_000_000;
    }
}

fn channel_value(tensor: &BevTensor, channel: usize, row: usize, col: usize) -> f32 {
    tensor.data[(channel * tensor.rows + row) * tensor.cols + col]
}

/// A static point of the world, seen from the moving sensor.
fn in_lidar_at(t_s: f64, map_point: &Point3<f64>) -> [f32; 3] {
    let p = (map_from_base(t_s) * base_from_lidar()).inverse() * map_point;
    [p.x as f32, p.y as f32, p.z as f32]
}

#[test]
fn static_points_stay_put_across_compensated_sweeps() {
    let mut frontend = Frontend::new(config()).unwrap();
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 0, 200_000_000);
    // A pole 1.5 m above the ground, 12 m ahead of where the ego will be at t = 0.1 s,
    // sampled at a cell centre of the final frame: (12.25, 4.25) in base_link.
    let pole = map_from_base(0.1) * Point3::new(12.25, 4.25, 1.5);
    let stamps_s = [0.0, 0.05, 0.1];
    let mut last = None;
    for t_s in stamps_s {
        // Stamps fall between TF samples at 0.05 s, so lookups interpolate.
        let frame = frontend
            .on_point_cloud(&cloud((t_s * 1e9) as i64, &[in_lidar_at(t_s, &pole)]))
            .unwrap();
        last = Some((frame.sweeps_used, frame.tensor.clone()));
    }
    let (sweeps_used, tensor) = last.unwrap();
    assert_eq!(sweeps_used, 3);
    let cell = config().bev.grid.cell_of(12.25, 4.25).unwrap();
    for sweep in 0..3 {
        // z = 1.5 is the centre of bin 1: all weight lands on one voxel of each sweep's block.
        let v = channel_value(&tensor, sweep * 3 + 1, cell.0, cell.1);
        assert!(
            (v - 1.0).abs() < 1e-3,
            "sweep {sweep}: weight {v} at the pole's cell"
        );
    }
    assert!((tensor.data.iter().sum::<f32>() - 3.0).abs() < 1e-3);
}

#[test]
fn the_ego_crop_box_removes_the_vehicles_own_returns_from_every_sweep() {
    // A roof-rack return fixed on the moving ego (0.5 m behind the sensor, 0.5 m above the
    // ground) and a pole in the world, in three sweeps 50 ms apart (0.5 m of travel each).
    let roof_in_lidar = [-0.5, 0.0, 0.5 - LIDAR_HEIGHT_M as f32];
    let pole = map_from_base(0.1) * Point3::new(12.25, 4.25, 1.5);
    let run = |config: PerceptionConfig| {
        let mut frontend = Frontend::new(config).unwrap();
        frontend
            .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
            .unwrap();
        feed_tf(&mut frontend, 0, 200_000_000);
        let mut last = None;
        for t_s in [0.0, 0.05, 0.1] {
            let points = [in_lidar_at(t_s, &pole), roof_in_lidar];
            let frame = frontend
                .on_point_cloud(&cloud((t_s * 1e9) as i64, &points))
                .unwrap();
            last = Some((frame.stats.points_in, frame.tensor.clone()));
        }
        last.unwrap()
    };
    let (points_in, tensor) = run(config());
    assert_eq!(points_in, 6);
    assert!((tensor.data.iter().sum::<f32>() - 6.0).abs() < 1e-3);

    let mut cropped = config();
    cropped.sweeps.ego_crop = EgoCrop {
        min_x_m: -1.5,
        max_x_m: 3.5,
        min_y_m: -1.0,
        max_y_m: 1.0,
        min_z_m: 0.0,
        max_z_m: 2.0,
    };
    let (points_in, tensor) = run(cropped);
    assert_eq!(points_in, 3, "only the pole is left, in each sweep");
    let cell = config().bev.grid.cell_of(12.25, 4.25).unwrap();
    for sweep in 0..3 {
        let v = channel_value(&tensor, sweep * 3 + 1, cell.0, cell.1);
        assert!((v - 1.0).abs() < 1e-3, "sweep {sweep}: the pole is kept");
    }
    assert!((tensor.data.iter().sum::<f32>() - 3.0).abs() < 1e-3);
}

#[test]
fn a_sweep_without_transform_is_skipped_and_counted() {
    let mut frontend = Frontend::new(config()).unwrap();
    let err = frontend
        .on_point_cloud(&cloud(0, &[[1.0, 0.0, 0.0]]))
        .unwrap_err();
    assert!(matches!(err, FrontendError::Sweep(_)), "{err}");
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 0, 100_000_000);
    // Beyond the TF tolerance: still skipped.
    assert!(frontend
        .on_point_cloud(&cloud(2_000_000_000, &[[1.0, 0.0, 0.0]]))
        .is_err());
    let frame = frontend
        .on_point_cloud(&cloud(50_000_000, &[[1.0, 0.0, 0.0]]))
        .unwrap();
    assert_eq!(frame.sweeps_used, 1);
    let c = frontend.counters();
    assert_eq!(
        (
            c.sweeps_received,
            c.sweeps_without_transform,
            c.frames_built
        ),
        (3, 2, 1)
    );
    assert_eq!(c.frames_without_map, 1, "no map was sent");
}

#[test]
fn a_time_jump_back_clears_the_history() {
    let mut frontend = Frontend::new(config()).unwrap();
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 10_000_000_000, 10_200_000_000);
    for stamp in [10_050_000_000, 10_100_000_000] {
        frontend
            .on_point_cloud(&cloud(stamp, &[[1.0, 0.0, 0.0]]))
            .unwrap();
    }
    // The bag loops: TF starts again at t = 0.
    feed_tf(&mut frontend, 0, 100_000_000);
    let frame = frontend
        .on_point_cloud(&cloud(50_000_000, &[[1.0, 0.0, 0.0]]))
        .unwrap();
    assert_eq!(frame.sweeps_used, 1);
    assert_eq!(frontend.counters().time_jumps_back, 1);
}

#[test]
fn malformed_messages_are_counted_and_do_not_disturb_the_state() {
    let mut frontend = Frontend::new(config()).unwrap();
    let err = frontend
        .on_cdr("/lidar", "sensor_msgs/msg/PointCloud2", &[0, 1, 0, 0, 9, 9])
        .unwrap_err();
    assert!(matches!(err, FrontendError::Cdr(_)));
    let mut bad = cloud(0, &[[1.0, 2.0, 3.0]]);
    bad.data.truncate(7);
    let err = frontend
        .on_cdr(
            "/lidar",
            "sensor_msgs/msg/PointCloud2",
            &cdr::encode(&bad).unwrap(),
        )
        .unwrap_err();
    assert!(matches!(err, FrontendError::PointCloud(_)), "{err}");
    let mut nan_tf = tf("map", "base_link", 0, &map_from_base(0.0));
    nan_tf.transforms[0].transform.translation.x = f64::NAN;
    assert!(frontend.on_tf(&nan_tf, false).is_err());
    assert!(frontend
        .on_cdr("/other", "std_msgs/msg/String", &[1, 2, 3])
        .unwrap()
        .is_none());
    let c = frontend.counters();
    assert_eq!(
        (
            c.malformed_messages,
            c.point_cloud_errors,
            c.tf_errors,
            c.frames_built
        ),
        (1, 1, 1, 0)
    );
}

/// A flat 60 m × 60 m map centred under the ego at t = 0 with ground at 1 m, road on the
/// map's +y half.
fn grid_map() -> GridMap {
    let (res, len) = (0.5, 60.0);
    let n = (len / res) as usize;
    let centre = map_from_base(0.0).translation.vector;
    let layer = |value: &dyn Fn(usize, usize) -> f32| {
        let mut data = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                data[j * n + i] = value(i, j); // column-major
            }
        }
        GridMap::layer(n, n, data)
    };
    GridMap {
        header: header(0, "map"),
        info: GridMapInfo {
            resolution: res,
            length_x: len,
            length_y: len,
            pose: Pose {
                position: Point {
                    x: centre.x,
                    y: centre.y,
                    z: 0.0,
                },
                orientation: Quaternion::default(),
            },
        },
        layers: vec!["elevation".into(), "road".into()],
        basic_layers: vec![],
        // Column j < n/2 lies at map y above the centre.
        data: vec![
            layer(&|_, _| 1.0),
            layer(&|_, j| if j < n / 2 { 1.0 } else { 0.0 }),
        ],
        outer_start_index: 0,
        inner_start_index: 0,
    }
}

/// Builds the frame of one point 1.5 m above base_link at (5.25, −3.25) — 0.5 m above
/// [`grid_map`]'s 1 m ground, the centre of Z bin 0 — and checks it sees that map: the ground
/// subtracted, road on the map's +y half.
fn assert_frame_sees_the_grid_maps_ground_and_road(frontend: &mut Frontend) -> BevFrame<'_> {
    let p = base_from_lidar().inverse() * Point3::new(5.25, -3.25, 1.5);
    let frame = frontend
        .on_point_cloud(&cloud(0, &[[p.x as f32, p.y as f32, p.z as f32]]))
        .unwrap();
    assert!(frame.map_used);
    let grid = config().bev.grid;
    let (r, c) = grid.cell_of(5.25, -3.25).unwrap();
    assert!(
        (channel_value(frame.tensor, 0, r, c) - 1.0).abs() < 1e-3,
        "ground subtracted"
    );
    let road = config().bev.road_channel().unwrap();
    // The map's +y half, seen from an ego yawed 30°: a cell 10 m to the ego's left lies at
    // map y + 8.7 (road), one 10 m to its right at map y − 8.7 (no road).
    let (left, right) = (
        grid.cell_of(0.25, 10.25).unwrap(),
        grid.cell_of(0.25, -10.25).unwrap(),
    );
    assert_eq!(channel_value(frame.tensor, road, left.0, left.1), 1.0);
    assert_eq!(channel_value(frame.tensor, road, right.0, right.1), 0.0);
    frame
}

#[test]
fn map_channels_and_ground_height_come_from_the_grid_map() {
    let mut frontend = Frontend::new(config()).unwrap();
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 0, 40_000_000);
    frontend.on_grid_map(&grid_map()).unwrap();
    let frame = assert_frame_sees_the_grid_maps_ground_and_road(&mut frontend);
    let road = config().bev.road_channel().unwrap();
    let left = config().bev.grid.cell_of(0.25, 10.25).unwrap();
    assert_eq!(
        channel_value(frame.tensor, road + 1, left.0, left.1),
        0.0,
        "no lane layer sent"
    );
}

#[test]
fn a_front_end_ignoring_maps_builds_frames_without_one() {
    let mut frontend = Frontend::new(config())
        .unwrap()
        .with_map_source(MapSource::Without);
    assert_eq!(frontend.map_source(), &MapSource::Without);
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 0, 40_000_000);
    frontend.on_grid_map(&grid_map()).unwrap();
    // A map on the bag path is dropped before it is decoded: even a malformed one.
    let map_bytes = cdr::encode(&grid_map()).unwrap();
    assert!(frontend
        .on_cdr("/map", GridMap::TYPE_NAME, &map_bytes[..7])
        .unwrap()
        .is_none());
    let frame = frontend
        .on_point_cloud(&cloud(0, &[[5.0, 0.0, 0.0]]))
        .unwrap();
    assert!(!frame.map_used);
    let road = config().bev.road_channel().unwrap();
    let cells = frame.tensor.rows * frame.tensor.cols;
    assert!(frame.tensor.data[road * cells..].iter().all(|&v| v == 0.0));
    let c = frontend.counters();
    assert_eq!(
        (c.frames_without_map, c.malformed_messages, c.map_errors),
        (1, 0, 0)
    );
}

/// [`grid_map`] as a Lanelet2 map: drivable over the map's +y half, its corners 1 m high.
fn lanelet2_map() -> MapRaster {
    let c = map_from_base(0.0).translation.vector;
    let corners = [(-30.0, 0.0), (30.0, 0.0), (30.0, 30.0), (-30.0, 30.0)];
    let corners: Vec<_> = corners
        .iter()
        .map(|(dx, dy)| (c.x + dx, c.y + dy))
        .collect();
    let text = support::lanelet2_polygon(&corners, Some(1.0));
    MapRaster::from_lanelet2(&text, &Lanelet2Options::default())
        .unwrap()
        .0
}

#[test]
fn a_lanelet2_map_gives_the_map_channels_and_map_messages_are_dropped() {
    let source = MapSource::Fixed(std::sync::Arc::new(lanelet2_map()));
    let mut frontend = Frontend::new(config()).unwrap().with_map_source(source);
    assert!(frontend.has_map());
    frontend
        .on_tf(&tf("base_link", "lidar", 0, &base_from_lidar()), true)
        .unwrap();
    feed_tf(&mut frontend, 0, 40_000_000);
    // A GridMap that says "road everywhere" does not replace the file's map.
    let mut everywhere = grid_map();
    everywhere.data[1] = everywhere.data[0].clone();
    frontend.on_grid_map(&everywhere).unwrap();
    // The ground from the nodes' `ele`, the road from the polygon.
    assert_frame_sees_the_grid_maps_ground_and_road(&mut frontend);
    // A new drive keeps the file's map.
    let mut pipeline = Pipeline::new(
        PipelineConfig {
            map: frontend.map_source().clone(),
            ..PipelineConfig::lidar_only(config())
        },
        None,
    )
    .unwrap();
    pipeline.restart().unwrap();
    assert!(pipeline.frontend().has_map());
}

fn synthetic_bag() -> BagReader {
    BagReader::open(support::synthetic_bag()).unwrap()
}

#[test]
fn the_synthetic_bag_voxelizes_with_vehicles_where_the_ground_truth_is() {
    let reader = synthetic_bag();
    let config = PerceptionConfig::from_file(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params/compact.param.yaml"),
    )
    .unwrap();
    let grid = config.bev.grid;
    let bins = config.bev.z_bins();
    let mut pipeline = Pipeline::new(PipelineConfig::lidar_only(config), None).unwrap();
    let mut tensors = vec![];
    let summary = replay_frames(&reader, &mut pipeline, None, None, None, |frame| {
        assert!(
            frame.map_used,
            "the map and TF arrive before the first sweep"
        );
        tensors.push((frame.stamp_ns, frame.sweeps_used, frame.tensor.clone()));
    })
    .unwrap();
    assert_eq!(summary.frames, 20);
    assert_eq!(summary.pointcloud_topic, "/lidar/points");
    let c = summary.counters;
    assert_eq!(
        (
            c.malformed_messages,
            c.point_cloud_errors,
            c.sweeps_without_transform,
            c.frames_without_map
        ),
        (0, 0, 0, 0)
    );
    assert_eq!(
        tensors.iter().map(|t| t.1).collect::<Vec<_>>()[..12],
        [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 10, 10]
    );

    // Every observed vehicle has points of the newest sweep above the ground (Z bins from 0.5 m
    // up; ground returns fall in bin 0) inside its box, and the same box moved 25 m sideways
    // onto empty ground has none.
    let truth: Vec<GroundTruthActors> = reader
        .messages(Some(&["/ground_truth/actors"]))
        .map(|m| m.unwrap().decode().unwrap())
        .collect();
    let tf_messages: Vec<TFMessage> = reader
        .messages(Some(&["/tf"]))
        .map(|m| m.unwrap().decode().unwrap())
        .collect();
    assert_eq!(truth.len(), 20);
    let mut checked = 0;
    for (gt, (stamp_ns, _, tensor)) in truth.iter().zip(&tensors) {
        assert_eq!(gt.header.stamp.as_nanos(), *stamp_ns);
        let base_from_map = nearest_pose(&tf_messages, *stamp_ns).inverse();
        let ego_yaw = base_from_map.rotation.euler_angles().2;
        for actor in gt.actors.iter().filter(|a| a.num_lidar_points >= 30) {
            let yaw = actor.pose.orientation.to_unit().unwrap().euler_angles().2 + ego_yaw;
            let centre =
                base_from_map * Point3::new(actor.pose.position.x, actor.pose.position.y, 0.0);
            let sideways = nalgebra::Vector3::new(-yaw.sin(), yaw.cos(), 0.0) * 25.0;
            let above_ground = |c: Point3<f64>| -> f32 {
                let mut sum = 0.0;
                for r in 0..grid.rows() {
                    for col in 0..grid.cols() {
                        let (x, y) = grid.cell_centre(r, col);
                        let (dx, dy) = (x as f64 - c.x, y as f64 - c.y);
                        let along = dx * yaw.cos() + dy * yaw.sin();
                        let across = -dx * yaw.sin() + dy * yaw.cos();
                        if along.abs() < actor.length / 2.0 + 0.2
                            && across.abs() < actor.width / 2.0 + 0.2
                        {
                            sum += (1..bins)
                                .map(|k| channel_value(tensor, k, r, col))
                                .sum::<f32>();
                        }
                    }
                }
                sum
            };
            let inside = above_ground(centre);
            assert!(
                inside > 10.0,
                "track {} at {stamp_ns}: only {inside} above-ground weight in its box",
                actor.track_id
            );
            let empty = above_ground(centre + sideways);
            assert!(
                empty < 0.05 * inside,
                "track {} at {stamp_ns}: {empty} in the empty control box",
                actor.track_id
            );
            checked += 1;
        }
    }
    assert!(checked >= 40, "only {checked} actor observations checked");
}

/// The interpolated-enough ego pose: the `/tf` sample nearest in time (TF is 50 Hz, the ego
/// moves 0.16 m between samples; cells are 0.4 m).
fn nearest_pose(tf_messages: &[TFMessage], stamp_ns: i64) -> Isometry3<f64> {
    let t = tf_messages
        .iter()
        .flat_map(|m| &m.transforms)
        .min_by_key(|t| (t.header.stamp.as_nanos() - stamp_ns).abs())
        .unwrap();
    let v: &Vector3 = &t.transform.translation;
    Isometry3::from_parts(
        Translation3::new(v.x, v.y, v.z),
        t.transform.rotation.to_unit().unwrap(),
    )
}

#[test]
fn replay_is_deterministic() {
    let reader = synthetic_bag();
    let run = || {
        let config = PipelineConfig::lidar_only(PerceptionConfig::default());
        let mut pipeline = Pipeline::new(config, None).unwrap();
        let mut sums = vec![];
        replay_frames(&reader, &mut pipeline, None, Some(5), None, |f| {
            sums.push(f.tensor.data.iter().map(|v| *v as f64).sum::<f64>())
        })
        .unwrap();
        sums
    };
    let first = run();
    assert_eq!(first.len(), 5);
    assert_eq!(first, run());
}
