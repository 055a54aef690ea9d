//! `convert nuscenes` on a tiny dataroot in the exact nuScenes layout and schema, written by
//! the test: 5 keyframes (2 Hz) with LiDAR sweeps between them (4 Hz here), CAM_FRONT at each
//! keyframe, a moving car whose heading crosses ±π, a parked bus seen at three keyframes, and a
//! pedestrian that must be dropped. The bag is read back and replayed through the front end.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use interaction_transformer::bag::BagReader;
use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::nuscenes::{convert_scene, ConvertConfig, NuScenes, NuScenesError};
use interaction_transformer::pipeline::{Pipeline, PipelineConfig};
use interaction_transformer::pointcloud::{decode_point_cloud, PointCloudLimits};
use interaction_transformer::replay::replay_frames;
use interaction_transformer::ros::msgs::interaction_transformer_msgs::{
    ActorClass, ActorState, GroundTruthActors,
};
use interaction_transformer::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, PointCloud2};
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{json, Value};

const VERSION: &str = "v1.0-mini";
const SCENE: &str = "scene-0061";
/// Stamp of the first keyframe [µs].
const T0_US: i64 = 1_600_000_000_000_000;
/// LiDAR readings at −0.25 s … 2.0 s in 0.25 s steps: a sweep before the first keyframe, then
/// keyframe, sweep, keyframe, …
const LIDAR_STEPS: i64 = 10;
const KEYFRAMES: i64 = 5;
const LIDAR_ROTATION: [f64; 4] = [0.7077955119, -0.0064922421, 0.0106462147, -0.7063073143];
const CAMERA_ROTATION: [f64; 4] = [0.4998015431, -0.5030316162, 0.4997798114, -0.4973708382];

fn us(t_s: f64) -> i64 {
    T0_US + (t_s * 1e6).round() as i64
}

fn ns(t_s: f64) -> i64 {
    us(t_s) * 1000
}

/// Heading of the car at keyframe `k`: 3.0 + 0.1 k, wrapped into (−π, π].
fn car_yaw(k: f64) -> f64 {
    wrap(3.0 + 0.1 * k)
}

fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let w = a.rem_euclid(two_pi);
    if w > std::f64::consts::PI {
        w - two_pi
    } else {
        w
    }
}

fn quaternion_wxyz(yaw_rad: f64) -> [f64; 4] {
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad);
    [q.w, q.i, q.j, q.k]
}

fn lidar_time_s(i: i64) -> f64 {
    -0.25 + 0.25 * i as f64
}

fn lidar_points(i: i64) -> Vec<[f32; 5]> {
    (0..50 + i)
        .map(|j| {
            [
                j as f32 * 0.5 - 10.0,
                5.0 + i as f32,
                -1.0,
                (j % 256) as f32,
                (j % 32) as f32,
            ]
        })
        .collect()
}

/// A dataroot whose tables can be edited before they are written.
struct Fixture {
    dir: tempfile::TempDir,
    tables: BTreeMap<&'static str, Vec<Value>>,
}

impl Fixture {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let mut t: BTreeMap<&'static str, Vec<Value>> = BTreeMap::new();
        t.insert(
            "log",
            vec![
                json!({"token": "log-0", "logfile": "n015-2018-07-24-11-22-45+0800",
            "vehicle": "n015", "date_captured": "2018-07-24", "location": "singapore-onenorth"}),
            ],
        );
        t.insert(
            "scene",
            vec![
                json!({"token": "scene-a", "name": SCENE, "description": "Parked bus, car turning",
                "log_token": "log-0", "nbr_samples": KEYFRAMES, "first_sample_token": "sample-0",
                "last_sample_token": format!("sample-{}", KEYFRAMES - 1)}),
                json!({"token": "scene-b", "name": "scene-0103", "description": "No sensor data",
                "log_token": "log-0", "nbr_samples": 1, "first_sample_token": "other-0",
                "last_sample_token": "other-0"}),
            ],
        );
        let token = |prefix: &str, k: i64, n: i64| {
            if (0..n).contains(&k) {
                format!("{prefix}-{k}")
            } else {
                String::new()
            }
        };
        let mut samples: Vec<Value> = (0..KEYFRAMES)
            .map(|k| {
                json!({"token": format!("sample-{k}"), "timestamp": us(0.5 * k as f64),
                "scene_token": "scene-a", "prev": token("sample", k - 1, KEYFRAMES),
                "next": token("sample", k + 1, KEYFRAMES)})
            })
            .collect();
        samples.push(
            json!({"token": "other-0", "timestamp": us(100.0), "scene_token": "scene-b",
            "prev": "", "next": ""}),
        );
        t.insert("sample", samples);
        t.insert(
            "sensor",
            vec![
                json!({"token": "sensor-lidar", "channel": "LIDAR_TOP", "modality": "lidar"}),
                json!({"token": "sensor-cam", "channel": "CAM_FRONT", "modality": "camera"}),
                json!({"token": "sensor-radar", "channel": "RADAR_FRONT", "modality": "radar"}),
            ],
        );
        t.insert(
            "calibrated_sensor",
            vec![
                json!({"token": "cs-lidar", "sensor_token": "sensor-lidar",
                "translation": [0.943713, 0.0, 1.84023], "rotation": LIDAR_ROTATION,
                "camera_intrinsic": []}),
                json!({"token": "cs-cam", "sensor_token": "sensor-cam",
                "translation": [1.70079119, 0.01594563, 1.51095764], "rotation": CAMERA_ROTATION,
                "camera_intrinsic": [[12.66, 0.0, 8.16], [0.0, 12.66, 4.91], [0.0, 0.0, 1.0]]}),
                json!({"token": "cs-radar", "sensor_token": "sensor-radar",
                "translation": [3.41, 0.0, 0.5], "rotation": [1.0, 0.0, 0.0, 0.0],
                "camera_intrinsic": []}),
            ],
        );
        let mut sample_data = Vec::new();
        let mut ego_pose = Vec::new();
        let mut reading = |token: String,
                           cs: &str,
                           sample: i64,
                           t_s: f64,
                           key: bool,
                           filename: String,
                           size: [u32; 2],
                           prev: String,
                           next: String| {
            sample_data.push(
                json!({"token": token, "sample_token": format!("sample-{sample}"),
                "ego_pose_token": format!("ego-{token}"), "calibrated_sensor_token": cs,
                "timestamp": us(t_s), "fileformat": filename.rsplit('.').next().unwrap(),
                "is_key_frame": key, "height": size[1], "width": size[0], "filename": filename,
                "prev": prev, "next": next}),
            );
            ego_pose.push(
                json!({"token": format!("ego-{token}"), "timestamp": us(t_s),
                "rotation": quaternion_wxyz(0.3 + 0.1 * t_s),
                "translation": [100.0 + 2.0 * t_s, 50.0, 0.0]}),
            );
        };
        for i in 0..LIDAR_STEPS {
            let t_s = lidar_time_s(i);
            let key = i % 2 == 1;
            let folder = if key { "samples" } else { "sweeps" };
            reading(
                token("lidar", i, LIDAR_STEPS),
                "cs-lidar",
                i / 2,
                t_s,
                key,
                format!(
                    "{folder}/LIDAR_TOP/n015-2018-07-24__LIDAR_TOP__{}.pcd.bin",
                    us(t_s)
                ),
                [0, 0],
                token("lidar", i - 1, LIDAR_STEPS),
                token("lidar", i + 1, LIDAR_STEPS),
            );
        }
        for k in 0..KEYFRAMES {
            let t_s = 0.5 * k as f64 - 0.02;
            reading(
                token("cam", k, KEYFRAMES),
                "cs-cam",
                k,
                t_s,
                true,
                format!(
                    "samples/CAM_FRONT/n015-2018-07-24__CAM_FRONT__{}.jpg",
                    us(t_s)
                ),
                [16, 9],
                token("cam", k - 1, KEYFRAMES),
                token("cam", k + 1, KEYFRAMES),
            );
        }
        reading(
            "radar-0".into(),
            "cs-radar",
            0,
            0.01,
            true,
            "samples/RADAR_FRONT/radar.pcd".into(),
            [0, 0],
            String::new(),
            String::new(),
        );
        t.insert("sample_data", sample_data);
        t.insert("ego_pose", ego_pose);
        t.insert("category", vec![
            json!({"token": "cat-car", "name": "vehicle.car", "description": "Car", "index": 17}),
            json!({"token": "cat-bus", "name": "vehicle.bus.rigid", "description": "Bus",
                "index": 16}),
            json!({"token": "cat-ped", "name": "human.pedestrian.adult", "description": "Adult",
                "index": 2}),
        ]);
        t.insert("attribute", vec![
            json!({"token": "attr-moving", "name": "vehicle.moving", "description": "Moving"}),
            json!({"token": "attr-parked", "name": "vehicle.parked", "description": "Parked"}),
            json!({"token": "attr-walking", "name": "pedestrian.moving", "description": "Walk"}),
        ]);
        let mut annotations = Vec::new();
        let mut instances = Vec::new();
        let mut instance = |name: &str,
                            category: &str,
                            keys: std::ops::Range<i64>,
                            attribute: &str,
                            size: [f64; 3],
                            pose: &dyn Fn(f64) -> ([f64; 3], f64, u32)| {
            let ann = |k: i64| {
                if keys.contains(&k) {
                    format!("ann-{name}-{k}")
                } else {
                    String::new()
                }
            };
            for k in keys.clone() {
                let (translation, yaw, points) = pose(k as f64);
                annotations.push(
                    json!({"token": ann(k), "sample_token": format!("sample-{k}"),
                    "instance_token": format!("inst-{name}"), "visibility_token": "4",
                    "attribute_tokens": [attribute], "translation": translation, "size": size,
                    "rotation": quaternion_wxyz(yaw), "prev": ann(k - 1), "next": ann(k + 1),
                    "num_lidar_pts": points, "num_radar_pts": 0}),
                );
            }
            instances.push(
                json!({"token": format!("inst-{name}"), "category_token": category,
                "nbr_annotations": keys.end - keys.start, "first_annotation_token": ann(keys.start),
                "last_annotation_token": ann(keys.end - 1)}),
            );
        };
        // The pedestrian comes first in the table: dropping it must not shift track ids.
        instance(
            "ped",
            "cat-ped",
            0..2,
            "attr-walking",
            [0.6, 0.7, 1.8],
            &|_| ([105.0, 48.0, 0.9], 0.0, 12),
        );
        instance(
            "car",
            "cat-car",
            0..KEYFRAMES,
            "attr-moving",
            [1.9, 4.5, 1.6],
            &|k| {
                (
                    [110.0 + 2.0 * k, 52.0, 1.0],
                    car_yaw(k),
                    [50, 40, 0, 30, 20][k as usize],
                )
            },
        );
        instance(
            "bus",
            "cat-bus",
            1..4,
            "attr-parked",
            [2.9, 11.0, 3.3],
            &|_| ([130.0, 40.0, 1.6], 1.0, 200),
        );
        t.insert("sample_annotation", annotations);
        t.insert("instance", instances);
        let fixture = Self { dir, tables: t };
        for i in 0..LIDAR_STEPS {
            let path = fixture.blob(&format!("lidar-{i}"));
            let bytes: Vec<u8> = lidar_points(i)
                .iter()
                .flatten()
                .flat_map(|v| v.to_le_bytes())
                .collect();
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, bytes).unwrap();
        }
        for k in 0..KEYFRAMES {
            let path = fixture.blob(&format!("cam-{k}"));
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, jpeg(k as u8)).unwrap();
        }
        fixture
    }

    fn root(&self) -> &Path {
        self.dir.path()
    }

    /// The blob file of the sample_data `token`.
    fn blob(&self, token: &str) -> PathBuf {
        let data = self.record("sample_data", token);
        self.root().join(data["filename"].as_str().unwrap())
    }

    fn record(&self, table: &str, token: &str) -> &Value {
        self.tables[table]
            .iter()
            .find(|r| r["token"] == token)
            .unwrap()
    }

    fn edit(&mut self, table: &str, token: &str, field: &str, value: Value) {
        let record = self.tables.get_mut(table).unwrap().iter_mut();
        let record = record.into_iter().find(|r| r["token"] == token).unwrap();
        record[field] = value;
    }

    fn write_tables(&self) {
        let dir = self.root().join(VERSION);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, rows) in &self.tables {
            let text = serde_json::to_string_pretty(rows).unwrap();
            std::fs::write(dir.join(format!("{name}.json")), text).unwrap();
        }
    }

    fn convert(&self, config: &ConvertConfig) -> Result<PathBuf, NuScenesError> {
        self.write_tables();
        let out = self.root().join("scene_bag");
        convert_scene(self.root(), VERSION, SCENE, &out, config, |_, _| {}).map(|s| s.bag_dir)
    }
}

/// A distinct 16 × 9 JPEG per `shade`.
fn jpeg(shade: u8) -> Vec<u8> {
    let image = image::RgbImage::from_pixel(16, 9, image::Rgb([shade * 40, 128, 255 - shade]));
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Jpeg)
        .unwrap();
    bytes.into_inner()
}

fn messages<T: interaction_transformer::ros::msgs::RosMessage>(
    bag: &BagReader,
    topic: &str,
) -> Vec<(i64, T)> {
    bag.messages(Some(&[topic]))
        .map(|m| {
            let m = m.unwrap();
            (m.log_time_ns, m.decode::<T>().unwrap())
        })
        .collect()
}

fn assert_state(state: &ActorState, t_s: f64, expected: Option<(f64, f64)>) {
    assert_eq!(
        state.stamp.as_nanos(),
        ns(t_s),
        "stamp of the state at {t_s} s"
    );
    match expected {
        None => assert!(
            !state.valid,
            "state at {t_s} s should be invalid: {state:?}"
        ),
        Some((x, yaw)) => {
            assert!(state.valid, "state at {t_s} s should be valid");
            assert!(
                (state.x - x).abs() < 1e-9,
                "x at {t_s} s: {} vs {x}",
                state.x
            );
            assert!((state.y - 52.0).abs() < 1e-9);
            assert!(
                (wrap(state.yaw - yaw)).abs() < 1e-9,
                "yaw at {t_s} s: {} vs {yaw}",
                state.yaw
            );
            assert!((state.vx - 4.0).abs() < 1e-6 && state.vy.abs() < 1e-6);
        }
    }
}

#[test]
fn scene_converts_to_the_simulator_topics_with_interpolated_labels() {
    let fixture = Fixture::new();
    fixture.write_tables();
    let db = NuScenes::load(fixture.root(), VERSION).unwrap();
    assert_eq!(db.scene_names(), vec![SCENE, "scene-0103"]);
    let out = fixture.root().join("scene_bag");
    let mut calls = Vec::new();
    let summary = db
        .convert_scene(SCENE, &out, &ConvertConfig::default(), |done, total| {
            calls.push((done, total))
        })
        .unwrap();
    assert_eq!(calls, (1..=10).map(|i| (i, 10)).collect::<Vec<_>>());
    assert_eq!(summary.location, "singapore-onenorth");
    assert_eq!(
        (
            summary.lidar_sweeps,
            summary.lidar_keyframes,
            summary.camera_images
        ),
        (10, 5, 5)
    );
    // The car is in 9 sweeps (0 … 2 s), the bus in 5 (0.5 … 1.5 s); the pedestrian nowhere.
    assert_eq!((summary.vehicle_tracks, summary.labelled_boxes), (2, 14));

    let bag = BagReader::open(&summary.bag_dir).unwrap();
    let counts: BTreeMap<_, _> = bag
        .topics()
        .iter()
        .map(|t| (t.name.as_str(), (t.type_name.as_str(), t.message_count)))
        .collect();
    let expected = BTreeMap::from([
        ("/lidar/points", ("sensor_msgs/msg/PointCloud2", 10)),
        ("/tf", ("tf2_msgs/msg/TFMessage", 15)),
        ("/tf_static", ("tf2_msgs/msg/TFMessage", 1)),
        (
            "/camera_front/image/compressed",
            ("sensor_msgs/msg/CompressedImage", 5),
        ),
        (
            "/camera_front/camera_info",
            ("sensor_msgs/msg/CameraInfo", 5),
        ),
        (
            "/ground_truth/actors",
            ("interaction_transformer_msgs/msg/GroundTruthActors", 10),
        ),
    ]);
    assert_eq!(counts, expected);

    // Clouds: every sweep, in time order, carrying the file's points in the `lidar` frame.
    let clouds = messages::<PointCloud2>(&bag, "/lidar/points");
    for (i, (log_ns, cloud)) in clouds.iter().enumerate() {
        let i = i as i64;
        assert_eq!(*log_ns, ns(lidar_time_s(i)));
        assert_eq!(cloud.header.stamp.as_nanos(), ns(lidar_time_s(i)));
        assert_eq!(cloud.header.frame_id, "lidar");
        let points = decode_point_cloud(cloud, &PointCloudLimits::default())
            .unwrap()
            .points;
        let file = lidar_points(i);
        assert_eq!(
            points.xyz_m,
            file.iter().map(|p| [p[0], p[1], p[2]]).collect::<Vec<_>>()
        );
        assert_eq!(
            points.intensity.unwrap(),
            file.iter().map(|p| p[3]).collect::<Vec<_>>()
        );
        assert_eq!(
            points.ring.unwrap(),
            file.iter().map(|p| p[4] as u16).collect::<Vec<_>>()
        );
    }

    // Static transforms: calibrated_sensor as is, quaternions read as w, x, y, z.
    let statics = messages::<TFMessage>(&bag, "/tf_static");
    assert_eq!(statics[0].0, ns(-0.25));
    let lookup = |child: &str| {
        let t = statics[0]
            .1
            .transforms
            .iter()
            .find(|t| t.child_frame_id == child)
            .unwrap();
        assert_eq!(t.header.frame_id, "base_link");
        t.transform.to_isometry().unwrap()
    };
    let base_from_lidar = lookup("lidar");
    assert!(
        (base_from_lidar.translation.vector - Vector3::new(0.943713, 0.0, 1.84023)).norm() < 1e-9
    );
    // LIDAR_TOP's y axis looks forward; the camera's optical z axis too.
    let forward = Vector3::x();
    assert!((base_from_lidar.rotation * Vector3::y() - forward).norm() < 0.05);
    let base_from_camera = lookup("camera_front");
    assert!((base_from_camera.rotation * Vector3::z() - forward).norm() < 0.05);
    assert!((base_from_camera.rotation * Vector3::x() + Vector3::y()).norm() < 0.05);

    // /tf: map → base_link at each sweep and image.
    let tfs = messages::<TFMessage>(&bag, "/tf");
    let kf2 = tfs.iter().find(|(t, _)| *t == ns(0.5)).unwrap();
    let tf = &kf2.1.transforms[0];
    assert_eq!(
        (tf.header.frame_id.as_str(), tf.child_frame_id.as_str()),
        ("map", "base_link")
    );
    let map_from_base = tf.transform.to_isometry().unwrap();
    assert!((map_from_base.translation.vector - Vector3::new(101.0, 50.0, 0.0)).norm() < 1e-9);
    assert!((map_from_base.rotation.euler_angles().2 - 0.35).abs() < 1e-9);

    // Camera: the JPEG bytes as they are, the intrinsics without distortion.
    let images = messages::<CompressedImage>(&bag, "/camera_front/image/compressed");
    let infos = messages::<CameraInfo>(&bag, "/camera_front/camera_info");
    for (k, ((log_ns, image), (_, info))) in images.iter().zip(&infos).enumerate() {
        assert_eq!(*log_ns, ns(0.5 * k as f64 - 0.02));
        assert_eq!(image.data, jpeg(k as u8));
        assert_eq!(
            (image.format.as_str(), image.header.frame_id.as_str()),
            ("jpeg", "camera_front")
        );
        assert_eq!(info.header, image.header);
        assert_eq!((info.width, info.height), (16, 9));
        assert_eq!(info.k, [12.66, 0.0, 8.16, 0.0, 12.66, 4.91, 0.0, 0.0, 1.0]);
        assert_eq!(info.p[3], 0.0);
        assert_eq!(info.d, vec![0.0; 5]);
    }

    // Ground truth at every sweep, in `map`.
    let truth = messages::<GroundTruthActors>(&bag, "/ground_truth/actors");
    assert_eq!(truth.len(), 10);
    let at = |t_s: f64| &truth.iter().find(|(t, _)| *t == ns(t_s)).unwrap().1;
    assert!(at(-0.25).actors.is_empty());
    assert!(truth
        .iter()
        .all(|(t, m)| m.header.frame_id == "map" && m.header.stamp.as_nanos() == *t));

    // A sweep between keyframes: the car halfway, its heading across ±π, the point count of
    // the nearer (earlier, at a tie) keyframe. Futures every 0.5 s, interpolated; none past
    // the last annotation (2.0 s) beyond the extrapolation margin.
    let frame = at(0.25);
    assert_eq!(frame.actors.len(), 1);
    let car = &frame.actors[0];
    assert_eq!(car.track_id, 0);
    assert_eq!(car.classification.value, ActorClass::CAR);
    assert!((car.pose.position.x - 111.0).abs() < 1e-9);
    assert!((car.pose.position.z - 1.0).abs() < 1e-9);
    let yaw = car.pose.orientation.to_unit().unwrap().euler_angles().2;
    assert!((yaw - 3.05).abs() < 1e-9, "{yaw}");
    assert_eq!((car.length, car.width, car.height), (4.5, 1.9, 1.6));
    assert!((car.velocity.x - 4.0).abs() < 1e-6);
    assert_eq!((car.num_lidar_points, car.parked), (50, false));
    assert_eq!(car.future.len(), 6);
    assert_state(&car.future[0], 0.75, Some((113.0, wrap(3.15))));
    assert_state(&car.future[1], 1.25, Some((115.0, wrap(3.25))));
    assert_state(&car.future[2], 1.75, Some((117.0, wrap(3.35))));
    for (k, state) in car.future.iter().enumerate().skip(3) {
        assert_state(state, 0.25 + 0.5 * (k + 1) as f64, None);
    }
    assert_eq!(car.past.len(), 4);
    for (k, state) in car.past.iter().enumerate() {
        assert_state(state, 0.25 - 0.5 * (4 - k) as f64, None);
    }

    // A keyframe: exact annotations, the past through `prev`, the parked bus present.
    let frame = at(1.0);
    let car = frame.actors.iter().find(|a| a.track_id == 0).unwrap();
    assert!((car.pose.position.x - 114.0).abs() < 1e-9);
    assert_eq!(
        car.num_lidar_points, 0,
        "kept with zero points, for evaluation to ignore"
    );
    assert_state(&car.past[0], -1.0, None);
    assert_state(&car.past[1], -0.5, None);
    assert_state(&car.past[2], 0.0, Some((110.0, car_yaw(0.0))));
    assert_state(&car.past[3], 0.5, Some((112.0, car_yaw(1.0))));
    let bus = frame.actors.iter().find(|a| a.track_id == 1).unwrap();
    assert_eq!(bus.classification.value, ActorClass::BUS);
    // nuScenes size is [width, length, height].
    assert_eq!((bus.length, bus.width, bus.height), (11.0, 2.9, 3.3));
    assert_eq!((bus.num_lidar_points, bus.parked), (200, true));
    assert!(bus.future[0].valid && !bus.future[1].valid);
    assert!(bus.past[3].valid && !bus.past[2].valid);
    assert!(
        at(1.75).actors.iter().all(|a| a.track_id == 0),
        "the bus left at 1.5 s"
    );

    // The converted bag drives the front end: one BEV frame per sweep.
    let config = PerceptionConfig::default();
    let max_sweeps = config.bev.max_sweeps;
    let mut pipeline = Pipeline::new(PipelineConfig::lidar_only(config), None).unwrap();
    let mut stamps = Vec::new();
    let replay = replay_frames(&bag, &mut pipeline, None, None, None, |frame| {
        assert!(frame.stats.points_binned > 0);
        assert_eq!(frame.sweeps_used, (stamps.len() + 1).min(max_sweeps));
        stamps.push(frame.stamp_ns);
    })
    .unwrap();
    assert_eq!(replay.pointcloud_topic, "/lidar/points");
    assert_eq!(replay.frames, 10);
    assert_eq!(replay.counters.sweeps_without_transform, 0);
    assert_eq!(replay.counters.tf_errors, 0);
    assert_eq!(
        stamps,
        (0..10).map(|i| ns(lidar_time_s(i))).collect::<Vec<_>>()
    );
}

#[test]
fn camera_can_be_left_out() {
    let fixture = Fixture::new();
    std::fs::remove_dir_all(fixture.root().join("samples/CAM_FRONT")).unwrap();
    let config = ConvertConfig {
        camera: false,
        ..Default::default()
    };
    let bag = BagReader::open(fixture.convert(&config).unwrap()).unwrap();
    let topics: Vec<_> = bag.topics().iter().map(|t| t.name.as_str()).collect();
    assert!(
        !topics.iter().any(|t| t.starts_with("/camera_front")),
        "{topics:?}"
    );
    let statics = messages::<TFMessage>(&bag, "/tf_static");
    assert_eq!(statics[0].1.transforms.len(), 1);
    assert_eq!(
        bag.topics()
            .iter()
            .find(|t| t.name == "/tf")
            .unwrap()
            .message_count,
        10
    );
}

#[test]
fn missing_point_file_fails_before_the_bag_exists() {
    let fixture = Fixture::new();
    let missing = fixture.blob("lidar-4");
    std::fs::remove_file(&missing).unwrap();
    match fixture.convert(&ConvertConfig::default()) {
        Err(NuScenesError::Read { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected a read error, got {other:?}"),
    }
    assert!(!fixture.root().join("scene_bag").exists());
}

#[test]
fn point_file_of_partial_points_is_refused() {
    let fixture = Fixture::new();
    let path = fixture.blob("lidar-3");
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
    match fixture.convert(&ConvertConfig::default()) {
        Err(e @ NuScenesError::PointFileSize { .. }) => {
            let NuScenesError::PointFileSize { path: p, len } = &e else {
                unreachable!()
            };
            assert_eq!((p, *len), (&path, bytes.len() as u64 - 3));
            assert!(e.to_string().contains("20-byte points"), "{e}");
        }
        other => panic!("expected a point-file size error, got {other:?}"),
    }
}

#[test]
fn broken_tokens_name_both_ends() {
    let mut fixture = Fixture::new();
    fixture.edit(
        "sample_annotation",
        "ann-car-2",
        "next",
        json!("no-such-annotation"),
    );
    match fixture.convert(&ConvertConfig::default()) {
        Err(NuScenesError::BrokenReference {
            table,
            token,
            field,
            target,
            missing,
        }) => {
            assert_eq!(
                (table, token.as_str(), field, target, missing.as_str()),
                (
                    "sample_annotation",
                    "ann-car-2",
                    "next",
                    "sample_annotation",
                    "no-such-annotation"
                )
            );
        }
        other => panic!("expected a broken reference, got {other:?}"),
    }

    let mut fixture = Fixture::new();
    fixture.edit("sample_data", "lidar-0", "prev", json!("ghost"));
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`sample_data` record `lidar-0`: `prev` points to `ghost`, which is not in `sample_data`"
    );

    let mut fixture = Fixture::new();
    fixture.edit("sample_data", "lidar-5", "ego_pose_token", json!("nowhere"));
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            NuScenesError::BrokenReference {
                field: "ego_pose_token",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn a_next_chain_that_loops_is_an_error_not_a_hang() {
    let mut fixture = Fixture::new();
    fixture.edit("sample_data", "lidar-9", "next", json!("lidar-8"));
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            NuScenesError::Cycle {
                table: "sample_data",
                field: "next",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn unknown_scene_lists_the_available_ones() {
    let fixture = Fixture::new();
    fixture.write_tables();
    let out = fixture.root().join("bag");
    let e = convert_scene(
        fixture.root(),
        VERSION,
        "scene-9999",
        &out,
        &Default::default(),
        |_, _| {},
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "no scene `scene-9999`; the scenes are: scene-0061, scene-0103"
    );
    let e = convert_scene(
        fixture.root(),
        VERSION,
        "scene-0103",
        &out,
        &Default::default(),
        |_, _| {},
    )
    .unwrap_err();
    assert!(
        matches!(e, NuScenesError::MissingChannel { ref channel, .. } if channel == "LIDAR_TOP"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn damaged_tables_are_named() {
    let fixture = Fixture::new();
    fixture.write_tables();
    let table = fixture.root().join(VERSION).join("ego_pose.json");
    let text = std::fs::read(&table).unwrap();
    std::fs::write(&table, &text[..text.len() / 2]).unwrap();
    match NuScenes::load(fixture.root(), VERSION) {
        Err(NuScenesError::Json {
            table: "ego_pose",
            path,
            ..
        }) => assert_eq!(path, table),
        other => panic!("expected a JSON error, got {:?}", other.err()),
    }

    let mut fixture = Fixture::new();
    fixture.edit("sample_annotation", "ann-bus-2", "num_lidar_pts", json!(-3));
    fixture.write_tables();
    let e = NuScenes::load(fixture.root(), VERSION).err().unwrap();
    assert!(
        matches!(
            e,
            NuScenesError::Json {
                table: "sample_annotation",
                ..
            }
        ),
        "{e}"
    );

    let mut fixture = Fixture::new();
    fixture.edit(
        "ego_pose",
        "ego-lidar-2",
        "rotation",
        json!([0.0, 0.0, 0.0, 0.0]),
    );
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            NuScenesError::InvalidValue {
                table: "ego_pose",
                field: "rotation",
                ..
            }
        ),
        "{e}"
    );

    let mut fixture = Fixture::new();
    fixture.edit(
        "sample_data",
        "lidar-1",
        "filename",
        json!("../outside/sweep.pcd.bin"),
    );
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            NuScenesError::InvalidValue {
                field: "filename",
                ..
            }
        ),
        "{e}"
    );

    let fixture = Fixture::new();
    fixture.write_tables();
    std::fs::remove_file(fixture.root().join(VERSION).join("log.json")).unwrap();
    let e = NuScenes::load(fixture.root(), VERSION).err().unwrap();
    assert!(
        matches!(e, NuScenesError::Read { ref path, .. } if path.ends_with("log.json")),
        "{e}"
    );
}

#[test]
fn an_existing_output_is_left_alone() {
    let fixture = Fixture::new();
    let out = fixture.root().join("scene_bag");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), b"mine").unwrap();
    let e = fixture.convert(&ConvertConfig::default()).unwrap_err();
    assert!(matches!(e, NuScenesError::Bag(_)), "{e}");
    assert_eq!(std::fs::read(out.join("keep.txt")).unwrap(), b"mine");
}
