//! CDR bytes of every message type are identical to those of an independent implementation
//! (the Python `rosbags` serializer), both ways: rosbags encodes the same values to the same
//! bytes and decodes ours; we decode rosbags' bytes back to the same values.

use crate::support;

use interaction_transformer::boxes::{BevBox, VehicleClass};
use interaction_transformer::pipeline::{predicted_objects, tracked_objects};
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::{
    autoware_perception_msgs::*, builtin_interfaces::*, geometry_msgs::*, grid_map_msgs::*,
    interaction_transformer_msgs::*, nav_msgs::*, sensor_msgs::*, std_msgs::*, tf2_msgs::*,
    visualization_msgs::*, RosMessage,
};
use interaction_transformer::tracking::TrackedActor;
use serde_json::{json, Value};

fn header(sec: i32, frame: &str) -> Header {
    Header {
        stamp: Time {
            sec,
            nanosec: 123_456_789,
        },
        frame_id: frame.into(),
    }
}

fn pose(x: f64) -> Pose {
    Pose {
        position: Point {
            x,
            y: -2.5,
            z: 0.75,
        },
        orientation: Quaternion::from_yaw(0.3),
    }
}

fn float_array(label: &str) -> Float32MultiArray {
    Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "column_index".into(),
                    size: 3,
                    stride: 6,
                },
                MultiArrayDimension {
                    label: "row_index".into(),
                    size: 2,
                    stride: 2,
                },
            ],
            data_offset: 0,
        },
        data: vec![
            0.1,
            -2.0,
            f32::MAX,
            1e-7,
            3.5,
            if label == "a" { 7.0 } else { 8.0 },
        ],
    }
}

fn transform_stamped() -> TransformStamped {
    TransformStamped {
        header: header(5, "map"),
        child_frame_id: "base_link".into(),
        transform: Transform {
            translation: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            rotation: Quaternion::from_yaw(-1.2),
        },
    }
}

fn marker() -> Marker {
    Marker {
        header: header(9, "base_link"),
        ns: "trajectories".into(),
        id: 42,
        marker_type: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: pose(1.0),
        scale: Vector3 {
            x: 0.2,
            y: 0.0,
            z: 0.0,
        },
        color: ColorRGBA {
            r: 1.0,
            g: 0.5,
            b: 0.25,
            a: 0.9,
        },
        lifetime: Duration {
            sec: 0,
            nanosec: 200_000_000,
        },
        frame_locked: false,
        points: vec![
            Point {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            Point {
                x: 3.0,
                y: 4.5,
                z: 0.0,
            },
        ],
        colors: vec![ColorRGBA {
            r: 0.0,
            g: 1.0,
            b: 0.0,
            a: 1.0,
        }],
        texture_resource: String::new(),
        texture: CompressedImage {
            header: header(0, ""),
            format: "png".into(),
            data: vec![1, 2, 3],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.5, v: 0.25 }],
        text: "car 0.93".into(),
        mesh_resource: String::new(),
        mesh_file: MeshFile {
            filename: "m.dae".into(),
            data: vec![9],
        },
        mesh_use_embedded_materials: true,
    }
}

fn predicted_actor(id: u32) -> PredictedActor {
    PredictedActor {
        track_id: id,
        classification: ActorClass {
            value: ActorClass::TRUCK,
        },
        score: 0.875,
        pose: pose(10.0 + id as f64),
        length: 7.5,
        width: 2.5,
        height: 3.2,
        trajectory: (1..=6)
            .map(|t| Waypoint {
                time_from_start: Duration::from_secs_f64(0.5 * t as f64),
                x: t as f64,
                y: 0.1,
                yaw: 0.01,
            })
            .collect(),
    }
}

fn state(sec: i32) -> ActorState {
    ActorState {
        stamp: Time { sec, nanosec: 5 },
        valid: sec % 2 == 0,
        x: 1.5,
        y: -3.0,
        z: 0.9,
        yaw: 3.1,
        vx: 4.0,
        vy: -0.5,
    }
}

/// A covariance with a distinct value in every cell, so a transposed or shifted array shows.
fn covariance() -> [f64; 36] {
    std::array::from_fn(|i| i as f64 * 0.5 - 3.0)
}

/// An Autoware frame: two objects converted from actors, one with a polygon footprint, a
/// second path and non-zero covariances, so every field of every type carries a value.
fn predicted_objects_frame() -> PredictedObjects {
    let mut objects = predicted_objects(
        &PredictedActors {
            header: header(10, "base_link"),
            actors: vec![predicted_actor(2), predicted_actor(5)],
        },
        &[],
    );
    let object = &mut objects.objects[1];
    object.classification.push(ObjectClassification {
        label: ObjectClassification::PEDESTRIAN,
        probability: 0.25,
    });
    let kinematics = &mut object.kinematics;
    kinematics.initial_pose_with_covariance.covariance = covariance();
    kinematics.initial_twist_with_covariance.covariance = covariance();
    kinematics.initial_acceleration_with_covariance = AccelWithCovariance {
        accel: Accel {
            linear: Vector3 {
                x: 0.5,
                y: -0.1,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.02,
            },
        },
        covariance: covariance(),
    };
    let mut second = kinematics.predicted_paths[0].clone();
    second.confidence = 0.125;
    second.path.truncate(3);
    kinematics.predicted_paths.push(second);
    object.shape = Shape {
        shape_type: Shape::POLYGON,
        footprint: Polygon {
            points: vec![
                Point32 {
                    x: 1.0,
                    y: 0.5,
                    z: 0.0,
                },
                Point32 {
                    x: -1.0,
                    y: 0.5,
                    z: 0.0,
                },
                Point32 {
                    x: 0.0,
                    y: -0.75,
                    z: 0.0,
                },
            ],
        },
        dimensions: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 1.75,
        },
    };
    objects
}

/// Decodes bytes and tells whether they give back the original message.
type DecodesBack = Box<dyn Fn(&[u8]) -> bool>;

/// (type name, JSON value, CDR bytes, decoder that checks equality with the original).
struct Case {
    type_name: &'static str,
    value: Value,
    bytes: Vec<u8>,
    decodes_back: DecodesBack,
}

fn case<T: RosMessage + PartialEq + 'static>(message: T) -> Case {
    let bytes = cdr::encode(&message).unwrap();
    Case {
        type_name: T::TYPE_NAME,
        value: serde_json::to_value(&message).unwrap(),
        bytes,
        decodes_back: Box::new(move |b| cdr::decode::<T>(b).map(|m| m == message).unwrap_or(false)),
    }
}

fn cases() -> Vec<Case> {
    let point_cloud = PointCloud2 {
        header: header(1, "lidar_top"),
        height: 1,
        width: 2,
        fields: vec![
            PointField {
                name: "x".into(),
                offset: 0,
                datatype: PointField::FLOAT32,
                count: 1,
            },
            PointField {
                name: "ring".into(),
                offset: 4,
                datatype: PointField::UINT16,
                count: 1,
            },
        ],
        is_bigendian: false,
        point_step: 8,
        row_step: 16,
        data: (0..16).collect(),
        is_dense: true,
    };
    vec![
        case(Time {
            sec: -3,
            nanosec: 999_999_999,
        }),
        case(Duration {
            sec: 3,
            nanosec: 500_000_000,
        }),
        case(header(17, "base_link")),
        case(MultiArrayDimension {
            label: "row_index".into(),
            size: 4,
            stride: 4,
        }),
        case(float_array("a").layout),
        case(float_array("a")),
        case(ColorRGBA {
            r: 0.1,
            g: 0.2,
            b: 0.3,
            a: 1.0,
        }),
        case(Point {
            x: 1.0,
            y: -2.0,
            z: 1e300,
        }),
        case(Vector3 {
            x: 0.5,
            y: 0.25,
            z: -0.125,
        }),
        case(Quaternion::from_yaw(2.0)),
        case(pose(3.0)),
        case(transform_stamped().transform),
        case(transform_stamped()),
        case(point_cloud.fields[1].clone()),
        case(point_cloud),
        case(Image {
            header: header(2, "camera_front"),
            height: 2,
            width: 3,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 9,
            data: (0..18).collect(),
        }),
        case(CompressedImage {
            header: header(3, "camera_front"),
            format: "jpeg".into(),
            data: vec![0xff, 0xd8, 0xff],
        }),
        case(RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 3,
            width: 4,
            do_rectify: true,
        }),
        case(CameraInfo {
            header: header(4, "camera_front"),
            height: 450,
            width: 800,
            distortion_model: "plumb_bob".into(),
            d: vec![-0.1, 0.01, 0.001, -0.002, 0.0],
            k: [560.0, 0.0, 400.0, 0.0, 560.0, 225.0, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                560.0, 0.0, 400.0, 0.0, 0.0, 560.0, 225.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            binning_x: 0,
            binning_y: 1,
            roi: RegionOfInterest {
                x_offset: 0,
                y_offset: 0,
                height: 0,
                width: 0,
                do_rectify: false,
            },
        }),
        case(TFMessage {
            transforms: vec![
                transform_stamped(),
                TransformStamped {
                    child_frame_id: "lidar".into(),
                    ..transform_stamped()
                },
            ],
        }),
        case(MapMetaData {
            map_load_time: Time { sec: 1, nanosec: 2 },
            resolution: 0.2,
            width: 3,
            height: 2,
            origin: pose(-5.0),
        }),
        case(OccupancyGrid {
            header: header(6, "map"),
            info: MapMetaData {
                map_load_time: Time::default(),
                resolution: 0.5,
                width: 3,
                height: 2,
                origin: pose(0.0),
            },
            data: vec![0, 100, -1, 50, 7, 0],
        }),
        case(GridMapInfo {
            resolution: 0.25,
            length_x: 0.75,
            length_y: 0.5,
            pose: pose(1.0),
        }),
        case(GridMap {
            header: header(7, "map"),
            info: GridMapInfo {
                resolution: 0.25,
                length_x: 0.75,
                length_y: 0.5,
                pose: pose(1.0),
            },
            layers: vec!["elevation".into(), "road".into()],
            basic_layers: vec!["elevation".into()],
            data: vec![float_array("a"), float_array("b")],
            outer_start_index: 1,
            inner_start_index: 2,
        }),
        case(UVCoordinate { u: 0.75, v: 0.125 }),
        case(MeshFile {
            filename: "car.stl".into(),
            data: vec![1, 2, 3, 4, 5],
        }),
        case(marker()),
        case(MarkerArray {
            markers: vec![marker(), Marker { id: 7, ..marker() }],
        }),
        case(ActorClass {
            value: ActorClass::BUS,
        }),
        case(predicted_actor(0).trajectory[2]),
        case(predicted_actor(3)),
        case(PredictedActors {
            header: header(8, "base_link"),
            actors: vec![predicted_actor(0), predicted_actor(1)],
        }),
        case(state(4)),
        case(GroundTruthActor {
            track_id: 17,
            classification: ActorClass {
                value: ActorClass::CAR,
            },
            pose: pose(2.0),
            length: 4.6,
            width: 1.9,
            height: 1.6,
            velocity: Vector3 {
                x: 3.0,
                y: 0.5,
                z: 0.0,
            },
            num_lidar_points: 321,
            parked: false,
            past: vec![state(1), state(2)],
            future: (3..9).map(state).collect(),
        }),
        case(GroundTruthActors {
            header: header(9, "map"),
            actors: vec![],
        }),
        case(Point32 {
            x: 0.5,
            y: -1.25,
            z: 3.0,
        }),
        case(predicted_objects_frame().objects[1].shape.footprint.clone()),
        case(
            predicted_objects_frame().objects[1]
                .kinematics
                .initial_pose_with_covariance,
        ),
        case(
            predicted_objects_frame().objects[0]
                .kinematics
                .initial_twist_with_covariance
                .twist,
        ),
        case(
            predicted_objects_frame().objects[1]
                .kinematics
                .initial_twist_with_covariance,
        ),
        case(
            predicted_objects_frame().objects[1]
                .kinematics
                .initial_acceleration_with_covariance
                .accel,
        ),
        case(
            predicted_objects_frame().objects[1]
                .kinematics
                .initial_acceleration_with_covariance,
        ),
        case(predicted_objects_frame().objects[0].object_id),
        case(predicted_objects_frame().objects[1].classification[1]),
        case(predicted_objects_frame().objects[1].shape.clone()),
        case(
            predicted_objects_frame().objects[0]
                .kinematics
                .predicted_paths[0]
                .clone(),
        ),
        case(predicted_objects_frame().objects[1].kinematics.clone()),
        case(predicted_objects_frame().objects[0].clone()),
        case(predicted_objects_frame()),
        case(PredictedObjects {
            header: header(11, "base_link"),
            objects: vec![],
        }),
        case(tracked_objects_frame().objects[0].kinematics.clone()),
        case(tracked_objects_frame().objects[1].clone()),
        case(tracked_objects_frame()),
    ]
}

/// Two confirmed tracks (one a stationary bus) as Autoware tracked objects, with non-zero
/// covariances so every field carries a value; a tentative track is left out.
fn tracked_objects_frame() -> TrackedObjects {
    let track = |track_id, x_m, speed_mps, class, confirmed| TrackedActor {
        track_id,
        bbox: BevBox::new(x_m, -2.5, 4.5, 1.9, 0.3),
        score: 0.75,
        class,
        class_probabilities: None,
        velocity_mps: [speed_mps, 0.125],
        yaw_rate_radps: -0.05,
        hits: 4,
        misses: 1,
        confirmed,
    };
    let mut objects = tracked_objects(
        header(12, "base_link"),
        &[
            track(3, 12.0, 8.5, None, true),
            track(4, 30.0, 0.25, Some(VehicleClass::Bus), true),
            track(9, 40.0, 1.0, None, false),
        ],
    );
    assert_eq!(objects.objects.len(), 2);
    let kinematics = &mut objects.objects[0].kinematics;
    kinematics.pose_with_covariance.covariance = covariance();
    kinematics.twist_with_covariance.covariance = covariance();
    kinematics.acceleration_with_covariance.covariance = covariance();
    objects
}

#[test]
fn cdr_bytes_match_rosbags_both_ways() {
    let cases = cases();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rust_cases.json");
    let doc: Vec<Value> = cases
        .iter()
        .map(|c| json!({ "type": c.type_name, "value": c.value, "cdr_hex": hex(&c.bytes) }))
        .collect();
    std::fs::write(&input, serde_json::to_vec(&doc).unwrap()).unwrap();

    let root = support::repo_root();
    let stdout = support::run_python(
        "cdr_interop.py",
        &[
            input.as_os_str(),
            root.join("msg/msg").as_os_str(),
            root.join("src/ros/msgs/idl").as_os_str(),
        ],
    );
    let report: Value = serde_json::from_str(&stdout).unwrap();
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), cases.len());
    for (case, result) in cases.iter().zip(results) {
        assert_eq!(result["type"], case.type_name);
        assert_eq!(
            result["python_hex"].as_str().unwrap(),
            hex(&case.bytes),
            "{}: rosbags encodes differently",
            case.type_name
        );
        assert_eq!(
            result["python_decodes_rust"], true,
            "{}: rosbags cannot round-trip our bytes",
            case.type_name
        );
        let python_bytes = unhex(result["python_hex"].as_str().unwrap());
        assert!(
            (case.decodes_back)(&python_bytes),
            "{}: our decoder disagrees with rosbags' bytes",
            case.type_name
        );
    }
    // Our standard .msg files declare the same fields as rosbags' own Jazzy definitions.
    assert_eq!(report["definition_mismatches"], json!([]));
    assert!(report["definitions_compared"].as_u64().unwrap() >= 20);
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
        .collect()
}
