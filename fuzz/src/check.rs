//! What each decoder promises, checked on one message. Every check returns normally on a
//! rejected input; libFuzzer itself catches what no API may do (panic, stall, allocate without
//! bound). Where it is cheap, a success is also checked to have the size it claims.

use interaction_transformer::bev::BevGeometry;
use interaction_transformer::camera::{
    decode_compressed_image, decode_image, CameraImage, CameraIntrinsics, ImageLimits,
};
use interaction_transformer::map::MapRaster;
use interaction_transformer::pointcloud::{decode_point_cloud, PointCloudLimits};
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::grid_map_msgs::GridMap;
use interaction_transformer::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use interaction_transformer::ros::msgs::nav_msgs::OccupancyGrid;
use interaction_transformer::ros::msgs::sensor_msgs::{
    CameraInfo, CompressedImage, Image, PointCloud2,
};
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer::tf::{TfBuffer, TfConfig};
use nalgebra::{Isometry3, Point3};

/// Every message type the node or the replay reads from DDS or a bag, in the order a
/// selector byte picks them (`INPUT_TYPES[byte % len]`).
pub const INPUT_TYPES: [&str; 8] = [
    PointCloud2::TYPE_NAME,
    Image::TYPE_NAME,
    CompressedImage::TYPE_NAME,
    CameraInfo::TYPE_NAME,
    TFMessage::TYPE_NAME,
    GridMap::TYPE_NAME,
    OccupancyGrid::TYPE_NAME,
    GroundTruthActors::TYPE_NAME,
];

/// `CompressedImage::format` strings of real publishers, and ones that must fall back to the
/// stream's magic bytes or be refused.
pub const COMPRESSED_FORMATS: [&str; 8] = [
    "jpeg",
    "png",
    "rgb8; jpeg compressed bgr8",
    "bgr8; png compressed bgr8",
    "16UC1; compressedDepth png",
    "",
    "tiff",
    "JPEG",
];

/// Image bounds for fuzzing: the production defaults allow 8192² px, which would make every
/// header that claims a big picture a slow input without finding more (the seeds are 64 px a
/// side; a limit is the same code at any value).
pub const IMAGE_LIMITS: ImageLimits = ImageLimits {
    max_width_px: 512,
    max_height_px: 512,
    max_data_bytes: 4 << 20,
    max_decoder_alloc_bytes: 8 << 20,
};

/// Decodes CDR `bytes` as `type_name` (one of [`INPUT_TYPES`]; others are ignored) and hands
/// the message to its consumer below.
pub fn cdr_message(type_name: &str, bytes: &[u8]) {
    if type_name == PointCloud2::TYPE_NAME {
        decoded(bytes, |m: PointCloud2| point_cloud(&m));
    } else if type_name == Image::TYPE_NAME {
        decoded(bytes, |m: Image| image(&m));
    } else if type_name == CompressedImage::TYPE_NAME {
        decoded(bytes, |m: CompressedImage| compressed_image(&m));
    } else if type_name == CameraInfo::TYPE_NAME {
        decoded(bytes, |m: CameraInfo| camera_info(&m));
    } else if type_name == TFMessage::TYPE_NAME {
        decoded(bytes, |m: TFMessage| tf_message(&m));
    } else if type_name == GridMap::TYPE_NAME {
        decoded(bytes, |m: GridMap| grid_map(&m));
    } else if type_name == OccupancyGrid::TYPE_NAME {
        decoded(bytes, |m: OccupancyGrid| {
            occupancy_grids(Some(&m), None, None)
        });
    } else if type_name == GroundTruthActors::TYPE_NAME {
        decoded(bytes, |_: GroundTruthActors| ());
    }
}

/// Decodes `bytes` and, on success, checks that the message survives an encode/decode round
/// trip byte for byte (compared encoded, since NaN ≠ NaN) before passing it on.
fn decoded<T: RosMessage>(bytes: &[u8], consume: impl FnOnce(T)) {
    let Ok(message) = cdr::decode::<T>(bytes) else {
        return;
    };
    let encoded = cdr::encode(&message).expect("a decoded message encodes");
    let again: T = cdr::decode(&encoded).expect("an encoded message decodes");
    assert!(
        cdr::encode(&again).expect("re-encodes") == encoded,
        "CDR round trip changed the message"
    );
    consume(message);
}

/// `decode_point_cloud`: every point is accounted for, finite, and every channel is per point.
pub fn point_cloud(msg: &PointCloud2) {
    let Ok(decoded) = decode_point_cloud(msg, &PointCloudLimits::default()) else {
        return;
    };
    let (points, stats) = (&decoded.points, decoded.stats);
    assert_eq!(
        stats.total as u64,
        u64::from(msg.width) * u64::from(msg.height)
    );
    let n = points.xyz_m.len();
    assert_eq!(n + stats.dropped_non_finite, stats.total);
    assert!(points.xyz_m.iter().flatten().all(|v| v.is_finite()));
    assert!(points.intensity.as_ref().is_none_or(|c| c.len() == n));
    assert!(points.ring.as_ref().is_none_or(|c| c.len() == n));
    assert!(points.time_offset_s.as_ref().is_none_or(|c| c.len() == n));
}

/// `decode_image`: the picture has the message's size.
pub fn image(msg: &Image) {
    if let Ok(decoded) = decode_image(msg, &IMAGE_LIMITS) {
        assert_eq!((decoded.width, decoded.height), (msg.width, msg.height));
        packed_rgb(&decoded);
    }
}

/// `decode_compressed_image`: the picture is within the limits.
pub fn compressed_image(msg: &CompressedImage) {
    if let Ok(decoded) = decode_compressed_image(msg, &IMAGE_LIMITS) {
        packed_rgb(&decoded);
    }
}

fn packed_rgb(image: &CameraImage) {
    assert!(image.width <= IMAGE_LIMITS.max_width_px);
    assert!(image.height <= IMAGE_LIMITS.max_height_px);
    assert_eq!(
        image.rgb.len() as u64,
        u64::from(image.width) * u64::from(image.height) * 3
    );
}

/// `CameraIntrinsics::from_camera_info`, then projecting points through the calibration.
pub fn camera_info(info: &CameraInfo) {
    let Ok(intrinsics) = CameraIntrinsics::from_camera_info(info) else {
        return;
    };
    assert_eq!(
        (intrinsics.width_px(), intrinsics.height_px()),
        (info.width, info.height)
    );
    for point in [
        Point3::new(0.0, 0.0, 1.0),
        Point3::new(1.0, -1.0, 2.0),
        Point3::new(-3.0, 2.0, 0.5),
        Point3::new(1.0, 1.0, -1.0),
    ] {
        let _ = intrinsics.project_raw(&point);
        let _ = intrinsics.project_rectified(&point);
    }
}

/// One message into a fresh buffer (as `/tf_static`, then as `/tf`), and every transform it
/// names looked up at its own stamp.
pub fn tf_message(msg: &TFMessage) {
    let mut buffer = TfBuffer::new(TfConfig::default());
    for is_static in [true, false] {
        let _ = buffer.insert_message(msg, is_static);
        for t in &msg.transforms {
            let (parent, child) = (&t.header.frame_id, &t.child_frame_id);
            let _ = buffer.lookup(parent, child, t.header.stamp.as_nanos());
            let _ = buffer.latest_common_time(parent, child);
        }
    }
}

/// `MapRaster::from_grid_map`, rasterized around the map's own centre.
pub fn grid_map(msg: &GridMap) {
    if let Ok(raster) = MapRaster::from_grid_map(msg) {
        let centre = &msg.info.pose.position;
        let pose = Isometry3::translation(centre.x, centre.y, 0.0);
        rasterize(&raster, &pose);
    }
}

/// `MapRaster::from_occupancy_grids`, rasterized around `map_from_base` (by default the road
/// grid's, or else the lane grid's, origin).
pub fn occupancy_grids(
    road: Option<&OccupancyGrid>,
    lane: Option<&OccupancyGrid>,
    map_from_base: Option<&Isometry3<f64>>,
) {
    if let Ok(raster) = MapRaster::from_occupancy_grids(road, lane) {
        let origin = &road
            .or(lane)
            .expect("a raster has a layer")
            .info
            .origin
            .position;
        let at_origin = Isometry3::translation(origin.x, origin.y, 0.0);
        rasterize(&raster, map_from_base.unwrap_or(&at_origin));
    }
}

/// A small BEV grid (32 m × 24 m at 0.5 m) around `map_from_base`: every layer has a value per
/// cell, road and lane within [0, 1] (as the raster promises), ground heights finite or NaN.
pub fn rasterize(raster: &MapRaster, map_from_base: &Isometry3<f64>) {
    let geometry = BevGeometry {
        x_min_m: -16.0,
        x_max_m: 16.0,
        y_min_m: -12.0,
        y_max_m: 12.0,
        resolution_m: 0.5,
    };
    let layers = raster.rasterize(map_from_base, &geometry);
    let cells = geometry.rows() * geometry.cols();
    assert_eq!(layers.road.len(), cells);
    assert_eq!(layers.lane.len(), cells);
    assert_eq!(layers.ground_z_m.len(), cells);
    let unit = |v: &f32| (-1e-5..=1.0 + 1e-5).contains(v);
    assert!(layers.road.iter().all(unit), "road outside [0, 1]");
    assert!(layers.lane.iter().all(unit), "lane outside [0, 1]");
    assert!(layers.ground_z_m.iter().all(|z| !z.is_infinite()));
}

/// `BagReader::open` on `path` (a `.mcap` or `.db3` file, or a bag directory), then every
/// message it streams decoded by its recorded type. A stream ends at its first error.
pub fn bag(path: &std::path::Path) {
    let Ok(reader) = interaction_transformer::bag::BagReader::open(path) else {
        return;
    };
    let info = reader.info();
    let _ = (
        info.message_count(),
        info.duration_ns(),
        info.bag_size_bytes(),
    );
    for message in reader.messages(None) {
        let Ok(message) = message else { break };
        cdr_message(&message.type_name, &message.data);
    }
}
