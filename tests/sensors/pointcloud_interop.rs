//! Clouds packed by an independent implementation (numpy structured arrays, serialized to CDR
//! by rosbags) decode to exactly the values numpy wrote.

use crate::support;

use std::process::Command;

use interaction_transformer::pointcloud::{decode_point_cloud, PointCloudLimits};
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;

/// Writes `<dir>/cloud_<le|be>.cdr` and `<dir>/cloud_<le|be>.json` (the finite points as
/// float32 values): an Ouster-like organized 3 × 50 cloud, f64 xyz, u16 intensity, u32 `t`
/// [ns], u8 ring, padding inside points and 8 bytes after each row, a few non-finite points.
const MAKE_CLOUDS: &str = r#"
import json, pathlib, sys
import numpy as np
from rosbags.typesys import Stores, get_typestore

ts = get_typestore(Stores.ROS2_HUMBLE)
T = ts.types
out = pathlib.Path(sys.argv[1])
rng = np.random.default_rng(7)
names = ["x", "y", "z", "intensity", "t", "ring"]
offsets = [0, 8, 16, 26, 28, 33]
datatypes = [8, 8, 8, 4, 6, 2]
height, width, point_step = 3, 50, 40
row_step = width * point_step + 8
for tag, e in (("le", "<"), ("be", ">")):
    dtype = np.dtype({"names": names, "offsets": offsets, "itemsize": point_step,
                      "formats": [e + "f8", e + "f8", e + "f8", e + "u2", e + "u4", "u1"]})
    cloud = np.zeros((height, width), dtype)
    for axis in "xyz":
        cloud[axis] = rng.uniform(-80.0, 80.0, (height, width))
    cloud["intensity"] = rng.integers(0, 65536, (height, width))
    cloud["t"] = rng.integers(0, 100_000_000, (height, width))
    cloud["ring"] = np.arange(height)[:, None]
    cloud["x"][1, 7] = np.nan
    cloud["z"][2, 49] = np.inf
    data = b"".join(cloud[r].tobytes() + b"\xab" * (row_step - width * point_step)
                    for r in range(height))
    msg = T["sensor_msgs/msg/PointCloud2"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=1_700_000_000, nanosec=5),
            frame_id="os_sensor"),
        height=height, width=width,
        fields=[T["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=d, count=1)
                for n, o, d in zip(names, offsets, datatypes)],
        is_bigendian=(e == ">"), point_step=point_step, row_step=row_step,
        data=np.frombuffer(data, np.uint8), is_dense=True)
    (out / f"cloud_{tag}.cdr").write_bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2"))
    flat = cloud.reshape(-1)
    keep = np.isfinite(flat["x"]) & np.isfinite(flat["y"]) & np.isfinite(flat["z"])
    flat = flat[keep]
    f32 = lambda a: [float(v) for v in np.asarray(a, np.float32)]
    expected = {
        "xyz": [f32([p["x"], p["y"], p["z"]]) for p in flat],
        "intensity": f32(flat["intensity"]),
        "time_offset_s": f32([int(t) * 1e-9 for t in flat["t"]]),
        "ring": [int(r) for r in flat["ring"]],
    }
    (out / f"cloud_{tag}.json").write_text(json.dumps(expected))
"#;

fn f32s(value: &serde_json::Value) -> Vec<f32> {
    value
        .as_array()
        .expect("array")
        .iter()
        .map(|v| v.as_f64().expect("number") as f32)
        .collect()
}

#[test]
fn numpy_packed_clouds_decode_exactly_in_both_byte_orders() {
    let dir = tempfile::tempdir().expect("temp dir");
    let status = Command::new(support::python())
        .args(["-c", MAKE_CLOUDS])
        .arg(dir.path())
        .status()
        .expect("start python");
    assert!(status.success(), "cloud generator failed");
    for tag in ["le", "be"] {
        let bytes = std::fs::read(dir.path().join(format!("cloud_{tag}.cdr"))).expect("cdr file");
        let msg: PointCloud2 = cdr::decode(&bytes).expect("CDR PointCloud2");
        assert_eq!(msg.is_bigendian, tag == "be");
        let json = std::fs::read_to_string(dir.path().join(format!("cloud_{tag}.json")))
            .expect("json file");
        let expected: serde_json::Value = serde_json::from_str(&json).expect("json");

        let decoded = decode_point_cloud(&msg, &PointCloudLimits::default()).expect(tag);
        let points = &decoded.points;
        assert_eq!(
            (decoded.stats.total, decoded.stats.dropped_non_finite),
            (150, 2),
            "{tag}"
        );
        assert!(decoded.stats.dense_violation, "{tag}");
        assert_eq!(points.frame_id, "os_sensor");
        assert_eq!(points.stamp_ns, 1_700_000_000_000_000_005);
        let xyz: Vec<[f32; 3]> = expected["xyz"]
            .as_array()
            .expect("xyz")
            .iter()
            .map(|p| f32s(p).try_into().expect("3 coordinates"))
            .collect();
        assert_eq!(points.xyz_m, xyz, "{tag}");
        assert_eq!(
            points.intensity.as_deref(),
            Some(&f32s(&expected["intensity"])[..])
        );
        assert_eq!(
            points.time_offset_s.as_deref(),
            Some(&f32s(&expected["time_offset_s"])[..])
        );
        let ring: Vec<u16> = serde_json::from_value(expected["ring"].clone()).expect("ring");
        assert_eq!(points.ring, Some(ring), "{tag}");
    }
}
