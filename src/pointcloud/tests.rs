//! Clouds of each layout written byte by byte, decoded and checked value by value.

use super::*;
use crate::ros::msgs::sensor_msgs::PointField;
use crate::ros::msgs::std_msgs::Header;

/// A value of one `PointField` datatype, written with the std byte conversions (independent
/// of the decoder's reader).
#[derive(Clone, Copy)]
enum V {
    I8(i8),
    U8(u8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    F32(f32),
    F64(f64),
}

impl V {
    fn datatype(self) -> u8 {
        match self {
            V::I8(_) => PointField::INT8,
            V::U8(_) => PointField::UINT8,
            V::I16(_) => PointField::INT16,
            V::U16(_) => PointField::UINT16,
            V::I32(_) => PointField::INT32,
            V::U32(_) => PointField::UINT32,
            V::F32(_) => PointField::FLOAT32,
            V::F64(_) => PointField::FLOAT64,
        }
    }

    fn bytes(self, big_endian: bool) -> Vec<u8> {
        macro_rules! order {
            ($v:expr) => {
                if big_endian {
                    $v.to_be_bytes().to_vec()
                } else {
                    $v.to_le_bytes().to_vec()
                }
            };
        }
        match self {
            V::I8(v) => order!(v),
            V::U8(v) => order!(v),
            V::I16(v) => order!(v),
            V::U16(v) => order!(v),
            V::I32(v) => order!(v),
            V::U32(v) => order!(v),
            V::F32(v) => order!(v),
            V::F64(v) => order!(v),
        }
    }
}

fn field(name: &str, offset: u32, datatype: u8) -> PointField {
    PointField {
        name: name.to_owned(),
        offset,
        datatype,
        count: 1,
    }
}

/// A cloud of `rows` (each a list of points, each a list of `(offset, value)`), with padding
/// bytes set to 0xEE so that reading them would show.
fn cloud(
    fields: Vec<PointField>,
    point_step: u32,
    row_step: u32,
    big_endian: bool,
    rows: &[Vec<Vec<(u32, V)>>],
) -> PointCloud2 {
    let width = rows[0].len() as u32;
    let mut data = vec![0xEE; row_step as usize * rows.len()];
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.len() as u32, width);
        for (c, point) in row.iter().enumerate() {
            let start = r * row_step as usize + c * point_step as usize;
            for &(offset, value) in point {
                let bytes = value.bytes(big_endian);
                let at = start + offset as usize;
                data[at..at + bytes.len()].copy_from_slice(&bytes);
            }
        }
    }
    PointCloud2 {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 250_000_000,
            },
            frame_id: "lidar_top".to_owned(),
        },
        height: rows.len() as u32,
        width,
        fields,
        is_bigendian: big_endian,
        point_step,
        row_step,
        data,
        is_dense: true,
    }
}

fn xyz_f32_fields() -> Vec<PointField> {
    vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
    ]
}

fn xyz_f32(x: f32, y: f32, z: f32) -> Vec<(u32, V)> {
    vec![(0, V::F32(x)), (4, V::F32(y)), (8, V::F32(z))]
}

fn decode(msg: &PointCloud2) -> DecodedPoints {
    decode_point_cloud(msg, &PointCloudLimits::default()).expect("valid cloud")
}

fn decode_err(msg: &PointCloud2) -> PointCloudError {
    decode_point_cloud(msg, &PointCloudLimits::default()).expect_err("malformed cloud")
}

#[test]
fn velodyne_layout_with_padding_decodes_every_field() {
    // x y z f32, 4 pad bytes, intensity f32, ring u16, 2 pad, time f32, 4 trailing pad bytes.
    let mut fields = xyz_f32_fields();
    fields.push(field("intensity", 16, PointField::FLOAT32));
    fields.push(field("ring", 20, PointField::UINT16));
    fields.push(field("time", 24, PointField::FLOAT32));
    let point = |x, y, z, i, ring, t| {
        let mut p = xyz_f32(x, y, z);
        p.extend([(16, V::F32(i)), (20, V::U16(ring)), (24, V::F32(t))]);
        p
    };
    let row = vec![
        point(1.5, -2.25, 0.125, 17.0, 3, -0.05),
        point(-10.0, 20.5, -1.75, 255.0, 31, 0.0),
        point(0.0, 0.0, 1e-3, 0.0, 0, 0.099),
    ];
    let decoded = decode(&cloud(fields, 32, 96, false, &[row]));
    let p = &decoded.points;
    assert_eq!(p.frame_id, "lidar_top");
    assert_eq!(p.stamp_ns, 1_700_000_000_250_000_000);
    assert_eq!(
        p.xyz_m,
        vec![[1.5, -2.25, 0.125], [-10.0, 20.5, -1.75], [0.0, 0.0, 1e-3]]
    );
    assert_eq!(p.intensity, Some(vec![17.0, 255.0, 0.0]));
    assert_eq!(p.ring, Some(vec![3, 31, 0]));
    assert_eq!(p.time_offset_s, Some(vec![-0.05, 0.0, 0.099]));
    assert_eq!(
        decoded.stats,
        DecodeStats {
            total: 3,
            dropped_non_finite: 0,
            dense_violation: false
        }
    );
}

#[test]
fn big_endian_float64_xyz_with_narrow_attributes() {
    let fields = vec![
        field("z", 16, PointField::FLOAT64),
        field("x", 0, PointField::FLOAT64),
        field("y", 8, PointField::FLOAT64),
        field("intensity", 24, PointField::UINT8),
        field("ring", 25, PointField::UINT8),
    ];
    let point = |x, y, z, i, ring| {
        vec![
            (0, V::F64(x)),
            (8, V::F64(y)),
            (16, V::F64(z)),
            (24, V::U8(i)),
            (25, V::U8(ring)),
        ]
    };
    let row = vec![
        point(1500.0, -2.25, 0.1, 200, 127),
        point(-0.5, 1e-7, 42.0, 1, 0),
    ];
    let decoded = decode(&cloud(fields, 28, 56, true, &[row]));
    let p = &decoded.points;
    assert_eq!(
        p.xyz_m,
        vec![
            [1500.0, -2.25, 0.1_f64 as f32],
            [-0.5, 1e-7_f64 as f32, 42.0]
        ]
    );
    assert_eq!(p.intensity, Some(vec![200.0, 1.0]));
    assert_eq!(p.ring, Some(vec![127, 0]));
    assert_eq!(p.time_offset_s, None);
}

#[test]
fn organized_cloud_skips_row_padding_in_row_major_order() {
    // 2 rows × 3 points of 12 bytes, each row padded to 40 bytes with 0xEE (a NaN if read).
    let rows: Vec<Vec<Vec<(u32, V)>>> = (0..2)
        .map(|r| {
            (0..3)
                .map(|c| xyz_f32(r as f32, c as f32, (10 * r + c) as f32))
                .collect()
        })
        .collect();
    let decoded = decode(&cloud(xyz_f32_fields(), 12, 40, false, &rows));
    let expected: Vec<[f32; 3]> = (0..2)
        .flat_map(|r| (0..3).map(move |c| [r as f32, c as f32, (10 * r + c) as f32]))
        .collect();
    assert_eq!(decoded.points.xyz_m, expected);
    assert_eq!(
        decoded.stats,
        DecodeStats {
            total: 6,
            dropped_non_finite: 0,
            dense_violation: false
        }
    );
    assert_eq!(decoded.points.intensity, None);
    assert_eq!(decoded.points.ring, None);
}

#[test]
fn ouster_relative_nanoseconds_become_seconds() {
    let mut fields = xyz_f32_fields();
    fields.extend([
        field("intensity", 16, PointField::FLOAT32),
        field("t", 20, PointField::UINT32),
        field("reflectivity", 24, PointField::UINT16),
        field("ring", 26, PointField::UINT16),
        field("ambient", 28, PointField::UINT16),
        field("range", 32, PointField::UINT32),
    ]);
    let point = |t_ns, ring| {
        let mut p = xyz_f32(3.0, 4.0, 0.5);
        p.extend([
            (16, V::F32(9.0)),
            (20, V::U32(t_ns)),
            (26, V::U16(ring)),
            (24, V::U16(7)),
        ]);
        p
    };
    let row = vec![point(0, 0), point(50_000_000, 64), point(99_999_999, 127)];
    let p = decode(&cloud(fields, 48, 144, false, &[row])).points;
    assert_eq!(
        p.time_offset_s,
        Some(vec![0.0, 0.05, 0.099_999_999_f64 as f32])
    );
    assert_eq!(p.ring, Some(vec![0, 64, 127]));
}

#[test]
fn hesai_absolute_seconds_become_offsets_from_the_stamp() {
    // Stamp 1_700_000_000.25 s; points at +0, +0.01 and −0.002 s.
    let mut fields = xyz_f32_fields();
    fields.extend([
        field("timestamp", 16, PointField::FLOAT64),
        field("ring", 24, PointField::UINT16),
    ]);
    let point = |t_s: f64| {
        let mut p = xyz_f32(1.0, 1.0, 1.0);
        p.extend([(16, V::F64(t_s)), (24, V::U16(5))]);
        p
    };
    let row = vec![
        point(1_700_000_000.25),
        point(1_700_000_000.26),
        point(1_700_000_000.248),
    ];
    let p = decode(&cloud(fields, 32, 96, false, &[row])).points;
    let offsets = p.time_offset_s.expect("timestamp field");
    // f64 seconds near 1.7e9 resolve 2.4e-7 s.
    for (got, want) in offsets.iter().zip([0.0, 0.01, -0.002]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

#[test]
fn velodyne_time_wins_over_other_time_fields() {
    let mut fields = xyz_f32_fields();
    fields.extend([
        field("t", 12, PointField::UINT32),
        field("time", 16, PointField::FLOAT32),
    ]);
    let mut point = xyz_f32(1.0, 2.0, 3.0);
    point.extend([(12, V::U32(7)), (16, V::F32(0.5))]);
    let p = decode(&cloud(fields, 20, 20, false, &[vec![point]])).points;
    assert_eq!(p.time_offset_s, Some(vec![0.5]));
}

#[test]
fn every_numeric_datatype_reads_in_both_byte_orders() {
    // (intensity value, its f32, ring value, its u16 after saturation)
    let cases = [
        (V::I8(-5), -5.0, V::I8(-3), 0),
        (V::U8(200), 200.0, V::U8(250), 250),
        (V::I16(-300), -300.0, V::I16(1000), 1000),
        (V::U16(60000), 60000.0, V::U16(65535), 65535),
        (V::I32(-70000), -70000.0, V::I32(12), 12),
        (V::U32(4_000_000_000), 4e9, V::U32(70000), 65535),
        (V::F32(0.5), 0.5, V::F32(63.0), 63),
        (V::F64(2.75), 2.75, V::F64(-1.0), 0),
    ];
    for big_endian in [false, true] {
        for (intensity, intensity_f32, ring, ring_u16) in cases {
            let mut fields = xyz_f32_fields();
            fields.push(field("intensity", 12, intensity.datatype()));
            fields.push(field("ring", 20, ring.datatype()));
            let mut point = xyz_f32(-1.0, 0.25, 8.0);
            point.extend([(12, intensity), (20, ring)]);
            let p = decode(&cloud(fields, 28, 28, big_endian, &[vec![point]])).points;
            assert_eq!(p.xyz_m, vec![[-1.0, 0.25, 8.0]], "big_endian {big_endian}");
            assert_eq!(
                p.intensity,
                Some(vec![intensity_f32]),
                "big_endian {big_endian}"
            );
            assert_eq!(p.ring, Some(vec![ring_u16]), "big_endian {big_endian}");
        }
    }
}

#[test]
fn non_finite_points_are_dropped_and_dense_violations_reported() {
    let mut fields = xyz_f32_fields();
    fields.push(field("intensity", 12, PointField::FLOAT32));
    let point = |x, z, i| {
        let mut p = xyz_f32(x, 1.0, z);
        p.push((12, V::F32(i)));
        p
    };
    let row = vec![
        point(1.0, 2.0, 3.0),
        point(f32::NAN, 2.0, 3.0),
        point(1.0, f32::INFINITY, 3.0),
        point(1.0, 2.0, f32::NAN),
        point(4.0, 5.0, 6.0),
    ];
    let mut msg = cloud(fields, 16, 80, false, &[row]);
    let decoded = decode(&msg);
    assert_eq!(decoded.points.xyz_m, vec![[1.0, 1.0, 2.0], [4.0, 1.0, 5.0]]);
    assert_eq!(decoded.points.intensity, Some(vec![3.0, 6.0]));
    assert_eq!(
        decoded.stats,
        DecodeStats {
            total: 5,
            dropped_non_finite: 3,
            dense_violation: true
        }
    );

    msg.is_dense = false;
    let decoded = decode(&msg);
    assert_eq!(
        decoded.stats,
        DecodeStats {
            total: 5,
            dropped_non_finite: 3,
            dense_violation: false
        }
    );
}

#[test]
fn float64_beyond_f32_range_is_dropped_as_non_finite() {
    let fields = vec![
        field("x", 0, PointField::FLOAT64),
        field("y", 8, PointField::FLOAT64),
        field("z", 16, PointField::FLOAT64),
    ];
    let point = |x| vec![(0, V::F64(x)), (8, V::F64(0.0)), (16, V::F64(0.0))];
    let decoded = decode(&cloud(
        fields,
        24,
        48,
        false,
        &[vec![point(1e300), point(2.0)]],
    ));
    assert_eq!(decoded.points.xyz_m, vec![[2.0, 0.0, 0.0]]);
    assert_eq!(decoded.stats.dropped_non_finite, 1);
}

#[test]
fn unread_fields_are_not_validated() {
    let mut fields = xyz_f32_fields();
    fields.push(PointField {
        name: "normal".to_owned(),
        offset: 900,
        datatype: 0,
        count: 3,
    });
    let decoded = decode(&cloud(
        fields,
        12,
        12,
        false,
        &[vec![xyz_f32(1.0, 2.0, 3.0)]],
    ));
    assert_eq!(decoded.points.xyz_m, vec![[1.0, 2.0, 3.0]]);
}

#[test]
fn empty_cloud_decodes_to_no_points() {
    let mut msg = cloud(
        xyz_f32_fields(),
        12,
        12,
        false,
        &[vec![xyz_f32(1.0, 2.0, 3.0)]],
    );
    msg.width = 0;
    msg.row_step = 0;
    msg.data.clear();
    let decoded = decode(&msg);
    assert!(decoded.points.xyz_m.is_empty());
    assert_eq!(decoded.stats.total, 0);
}

fn valid_cloud() -> PointCloud2 {
    let row = vec![xyz_f32(1.0, 2.0, 3.0), xyz_f32(4.0, 5.0, 6.0)];
    cloud(xyz_f32_fields(), 12, 24, false, &[row.clone(), row])
}

#[test]
fn malformed_dimensions_are_typed_errors() {
    let mut msg = valid_cloud();
    msg.point_step = 0;
    assert_eq!(
        decode_err(&msg),
        PointCloudError::ZeroPointStep { points: 4 }
    );

    let mut msg = valid_cloud();
    msg.row_step = 23;
    assert_eq!(
        decode_err(&msg),
        PointCloudError::RowStepTooSmall {
            row_step: 23,
            width: 2,
            point_step: 12
        }
    );

    let mut msg = valid_cloud();
    msg.data.pop();
    assert_eq!(
        decode_err(&msg),
        PointCloudError::DataTooShort {
            expected_bytes: 48,
            actual_bytes: 47
        }
    );

    // Claims far more rows than the data holds: rejected before any allocation.
    let mut msg = valid_cloud();
    msg.height = 1_000_000;
    assert_eq!(
        decode_err(&msg),
        PointCloudError::DataTooShort {
            expected_bytes: 24_000_000,
            actual_bytes: 48
        }
    );

    let mut msg = valid_cloud();
    msg.row_step = u32::MAX;
    msg.height = u32::MAX;
    msg.width = 1;
    assert!(matches!(
        decode_err(&msg),
        PointCloudError::TooManyPoints { .. }
    ));
}

#[test]
fn absurd_sizes_exceed_the_limits() {
    let mut msg = valid_cloud();
    msg.width = u32::MAX;
    msg.height = u32::MAX;
    msg.point_step = u32::MAX;
    msg.row_step = u32::MAX;
    assert_eq!(
        decode_err(&msg),
        PointCloudError::TooManyPoints {
            width: u32::MAX,
            height: u32::MAX,
            points: u64::from(u32::MAX) * u64::from(u32::MAX),
            max_points: 4 << 20,
        }
    );

    let limits = PointCloudLimits {
        max_points: 3,
        ..PointCloudLimits::default()
    };
    assert!(matches!(
        decode_point_cloud(&valid_cloud(), &limits),
        Err(PointCloudError::TooManyPoints {
            points: 4,
            max_points: 3,
            ..
        })
    ));

    let limits = PointCloudLimits {
        max_data_bytes: 47,
        ..PointCloudLimits::default()
    };
    assert_eq!(
        decode_point_cloud(&valid_cloud(), &limits),
        Err(PointCloudError::DataTooLarge {
            bytes: 48,
            max_bytes: 47
        })
    );
}

#[test]
fn malformed_fields_are_typed_errors() {
    let with_fields = |fields: Vec<PointField>| {
        let mut msg = valid_cloud();
        msg.fields = fields;
        decode_err(&msg)
    };
    let mut fields = xyz_f32_fields();
    fields.remove(2);
    assert_eq!(
        with_fields(fields),
        PointCloudError::MissingField { name: "z" }
    );

    let mut fields = xyz_f32_fields();
    fields.push(field("x", 8, PointField::FLOAT32));
    assert_eq!(
        with_fields(fields),
        PointCloudError::DuplicateField { name: "x".into() }
    );

    let mut fields = xyz_f32_fields();
    fields[1].datatype = 9;
    assert_eq!(
        with_fields(fields),
        PointCloudError::UnsupportedDatatype {
            name: "y".into(),
            datatype: 9
        }
    );

    for count in [0, 3] {
        let mut fields = xyz_f32_fields();
        fields[0].count = count;
        assert_eq!(
            with_fields(fields),
            PointCloudError::NotScalar {
                name: "x".into(),
                count
            }
        );
    }

    let mut fields = xyz_f32_fields();
    fields[2].offset = 10;
    assert_eq!(
        with_fields(fields),
        PointCloudError::FieldOutOfBounds {
            name: "z".into(),
            offset: 10,
            size_bytes: 4,
            point_step: 12
        }
    );

    let mut fields = xyz_f32_fields();
    fields[2].offset = u32::MAX;
    assert!(matches!(
        with_fields(fields),
        PointCloudError::FieldOutOfBounds { .. }
    ));

    // An optional field that is present is validated like a required one.
    let mut fields = xyz_f32_fields();
    fields.push(field("intensity", 8, PointField::FLOAT64));
    assert!(matches!(
        with_fields(fields),
        PointCloudError::FieldOutOfBounds { size_bytes: 8, .. }
    ));
}

#[test]
fn hundred_thousand_point_sweep_decodes_exactly() {
    let n = 100_000_u32;
    let mut fields = xyz_f32_fields();
    fields.push(field("intensity", 12, PointField::FLOAT32));
    let mut data = Vec::with_capacity(n as usize * 16);
    for i in 0..n {
        for v in [i as f32, -(i as f32), 0.5 * i as f32, (i % 256) as f32] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let msg = PointCloud2 {
        height: 1,
        width: n,
        fields,
        point_step: 16,
        row_step: 16 * n,
        data,
        is_dense: true,
        ..PointCloud2::default()
    };
    let decoded = decode(&msg);
    assert_eq!(
        decoded.stats,
        DecodeStats {
            total: 100_000,
            dropped_non_finite: 0,
            dense_violation: false
        }
    );
    let intensity = decoded.points.intensity.expect("intensity field");
    for i in [0, 1, 255, 256, 99_999] {
        assert_eq!(
            decoded.points.xyz_m[i],
            [i as f32, -(i as f32), 0.5 * i as f32]
        );
        assert_eq!(intensity[i], (i % 256) as f32);
    }
}

#[test]
fn an_empty_cloud_of_four_billion_rows_decodes_at_once() {
    let msg = PointCloud2 {
        height: u32::MAX,
        width: 0,
        row_step: 0,
        ..cloud(xyz_f32_fields(), 12, 12, false, &[vec![]])
    };
    let (done, wait) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = done.send(decode_point_cloud(&msg, &PointCloudLimits::default()));
    });
    // A hang detector, not a benchmark: decoding nothing takes microseconds, the row loop
    // it replaces seconds.
    let decoded = wait
        .recv_timeout(std::time::Duration::from_secs(2))
        .expect("decoding an empty cloud does not stall")
        .unwrap();
    assert!(decoded.points.xyz_m.is_empty());
    assert_eq!(decoded.stats.total, 0);
}
