//! The map inputs a stack has besides our GridMap: `nav_msgs/OccupancyGrid`s on
//! `~/input/map/road` and `~/input/map/lane`, and a Lanelet2 file (`map.lanelet2_path`).

use std::time::Duration;

use interaction_transformer::bag::BagReader;
use interaction_transformer::node::topics::{latched_qos, reliable_qos};
use interaction_transformer::node::NodeCounters;
use interaction_transformer::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use interaction_transformer::ros::msgs::geometry_msgs::{Point, Pose};
use interaction_transformer::ros::msgs::nav_msgs::{MapMetaData, OccupancyGrid};
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;

use crate::fixtures::{Probe, RunningNode};
use crate::netns::netns_test;

/// Half the side of the square of road laid around the ego's first position [m].
const HALF_SIDE_M: f64 = 150.0;

fn synthetic_bag() -> BagReader {
    BagReader::open(crate::support::synthetic_bag().to_str().unwrap()).unwrap()
}

/// The ego's first position in `map` (x, y) [m].
fn first_ego_xy(bag: &BagReader) -> (f64, f64) {
    let tf: TFMessage = bag
        .messages(Some(&["/tf"]))
        .next()
        .unwrap()
        .unwrap()
        .decode()
        .unwrap();
    let t = &tf.transforms[0].transform.translation;
    (t.x, t.y)
}

/// Feeds the bag's `/tf_static`, `/tf` and first three sweeps to `node` (started with
/// `extra` ROS arguments) and returns its counters once it built three frames.
fn three_frames(probe: &mut Probe, bag: &BagReader, extra: &[&str]) -> NodeCounters {
    let decode = |topic: &str| bag.messages(Some(&[topic])).map(|m| m.unwrap());
    let node = RunningNode::start(extra);
    let processed = probe.subscribe::<Float64Stamped>(
        "/interaction_transformer/debug/processing_time_ms",
        reliable_qos(10),
    );
    let static_pub = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let sweep_pub = probe.publisher::<PointCloud2>("/lidar", reliable_qos(5));
    std::thread::sleep(Duration::from_secs(2));
    static_pub
        .publish(decode("/tf_static").next().unwrap().decode().unwrap())
        .unwrap();
    for message in decode("/tf") {
        tf_pub.publish(message.decode().unwrap()).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    for sweep in decode("/lidar/points").take(3) {
        sweep_pub.publish(sweep.decode().unwrap()).unwrap();
        std::thread::sleep(Duration::from_millis(300));
    }
    let got = processed.wait_for(Duration::from_secs(5), |p| p.len() >= 3);
    let counters = node.stop();
    assert_eq!(got.len(), 3, "{counters:?}");
    counters
}

netns_test!(occupancy_grids_on_the_road_and_lane_topics_are_the_map, domain 57, {
    let bag = synthetic_bag();
    let (x, y) = first_ego_xy(&bag);
    let side = (2.0 * HALF_SIDE_M) as u32;
    let grid = |value: i8| OccupancyGrid {
        header: Header {
            frame_id: "map".into(),
            ..Header::default()
        },
        info: MapMetaData {
            resolution: 1.0,
            width: side,
            height: side,
            origin: Pose {
                position: Point {
                    x: x - HALF_SIDE_M,
                    y: y - HALF_SIDE_M,
                    z: 0.0,
                },
                ..Pose::default()
            },
            ..MapMetaData::default()
        },
        data: vec![value; (side * side) as usize],
    };
    let mut probe = Probe::new("map_server");
    let road_pub = probe.publisher::<OccupancyGrid>("/map/road", latched_qos(1));
    let lane_pub = probe.publisher::<OccupancyGrid>("/map/lane", latched_qos(1));
    road_pub.publish(grid(100)).unwrap();
    lane_pub.publish(grid(0)).unwrap();
    let counters = three_frames(
        &mut probe,
        &bag,
        &[
            "-r",
            "~/input/pointcloud:=/lidar",
            "-r",
            "~/input/map/road:=/map/road",
            "-r",
            "~/input/map/lane:=/map/lane",
            "-p",
            "map.occupancy_grids:=true",
        ],
    );
    let f = &counters.frontend;
    assert_eq!((f.frames_built, f.frames_without_map), (3, 0), "{counters:?}");
    assert_eq!(f.map_errors, 0, "{counters:?}");
});

netns_test!(a_lanelet2_file_is_the_map_without_any_map_message, domain 58, {
    let bag = synthetic_bag();
    let (x, y) = first_ego_xy(&bag);
    let corners: Vec<_> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|(sx, sy)| (x + sx * HALF_SIDE_M, y + sy * HALF_SIDE_M))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lanelet2_map.osm");
    std::fs::write(&path, crate::support::lanelet2_polygon(&corners, None)).unwrap();
    let param = format!("map.lanelet2_path:={}", path.display());
    let mut probe = Probe::new("no_map_server");
    let counters = three_frames(&mut probe, &bag, &["-r", "~/input/pointcloud:=/lidar", "-p", &param]);
    let f = &counters.frontend;
    assert_eq!((f.frames_built, f.frames_without_map), (3, 0), "{counters:?}");

    // A broken file is reported and the node serves without it.
    drop(probe);
    std::fs::write(&path, "<osm><node").unwrap();
    let mut probe = Probe::new("no_map_server_again");
    let counters = three_frames(&mut probe, &bag, &["-r", "~/input/pointcloud:=/lidar", "-p", &param]);
    let f = &counters.frontend;
    assert_eq!((f.frames_built, f.frames_without_map), (3, 3), "{counters:?}");
});
