//! Map decoding and BEV resampling against hand-worked cells: GridMap conventions (column-major,
//! circular buffer, +x/+y corner first), OccupancyGrid input, ground height, bad input.

use std::f64::consts::FRAC_PI_2;

use interaction_transformer::bev::BevGeometry;
use interaction_transformer::map::{MapError, MapRaster};
use interaction_transformer::ros::msgs::geometry_msgs::{Point, Pose, Quaternion};
use interaction_transformer::ros::msgs::grid_map_msgs::{GridMap, GridMapInfo};
use interaction_transformer::ros::msgs::nav_msgs::{MapMetaData, OccupancyGrid};
use interaction_transformer::ros::msgs::std_msgs::{
    Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

/// A layer as grid_map writes it: column-major, `data` already in buffer order.
fn layer_array(rows: u32, cols: u32, data: Vec<f32>) -> Float32MultiArray {
    let dim = |label: &str, size, stride| MultiArrayDimension {
        label: label.into(),
        size,
        stride,
    };
    Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                dim("column_index", cols, rows * cols),
                dim("row_index", rows, rows),
            ],
            data_offset: 0,
        },
        data,
    }
}

fn grid_map(
    resolution: f64,
    length_m: [f64; 2],
    centre_m: [f64; 2],
    start: [u16; 2],
    layers: Vec<(&str, Float32MultiArray)>,
) -> GridMap {
    GridMap {
        header: Header {
            frame_id: "map".into(),
            ..Header::default()
        },
        info: GridMapInfo {
            resolution,
            length_x: length_m[0],
            length_y: length_m[1],
            pose: Pose {
                position: Point {
                    x: centre_m[0],
                    y: centre_m[1],
                    z: 0.0,
                },
                ..Pose::default()
            },
        },
        layers: layers.iter().map(|(name, _)| name.to_string()).collect(),
        basic_layers: Vec::new(),
        data: layers.into_iter().map(|(_, array)| array).collect(),
        outer_start_index: start[0],
        inner_start_index: start[1],
    }
}

fn pose(xyz: [f64; 3], roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, yaw_rad),
    )
}

fn assert_close(actual: &[f32], expected: &[f32], what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: length");
    for (i, (a, e)) in actual.iter().zip(expected).enumerate() {
        let ok = (a.is_nan() && e.is_nan()) || (a - e).abs() < 1e-5;
        assert!(ok, "{what}[{i}]: got {a}, expected {e}\nall: {actual:?}");
    }
}

/// 4 rows (x) × 3 columns (y) of 1 m centred on (10, 20), buffer start (1, 2); `road` holds
/// (k + 1) / 20 at buffer position k = column·4 + row.
fn hand_built_map() -> GridMap {
    let road = (0..12).map(|k| (k + 1) as f32 / 20.0).collect();
    grid_map(
        1.0,
        [4.0, 3.0],
        [10.0, 20.0],
        [1, 2],
        vec![
            ("traversability", layer_array(4, 3, vec![7.0; 12])),
            ("road", layer_array(4, 3, road)),
        ],
    )
}

#[test]
fn grid_map_cells_land_in_the_hand_worked_bev_cells() {
    // Buffer position k → (buffer row k%4, buffer col k/4) → unwrapped (i, j) = (row−1 mod 4,
    // col−2 mod 3) → centre (11.5 − i, 21 − j):
    //   k: 0 (8.5,20) 1 (11.5,20) 2 (10.5,20) 3 (9.5,20) 4 (8.5,19) 5 (11.5,19)
    //      6 (10.5,19) 7 (9.5,19) 8 (8.5,21) 9 (11.5,21) 10 (10.5,21) 11 (9.5,21)
    // Ego at (10, 20.5) yawed 90°: base (x, y) → map (10 − y, 20.5 + x). A 6 × 6 BEV of 1 m
    // cells on [−3, 3]² has centre (−2.5 + r, −2.5 + c) → map (12.5 − c, 18 + r).
    let raster = MapRaster::from_grid_map(&hand_built_map()).unwrap();
    assert_eq!(raster.frame_id(), "map");
    let geometry = BevGeometry {
        x_min_m: -3.0,
        x_max_m: 3.0,
        y_min_m: -3.0,
        y_max_m: 3.0,
        resolution_m: 1.0,
    };
    let bev = raster.rasterize(&pose([10.0, 20.5, 0.0], 0.0, 0.0, FRAC_PI_2), &geometry);
    let v = |k: usize| (k + 1) as f32 / 20.0;
    #[rustfmt::skip]
    let expected = [
        0.0, 0.0,  0.0,   0.0,   0.0,  0.0, // r 0: y = 18, outside
        0.0, v(5), v(6),  v(7),  v(4), 0.0, // r 1: y = 19; c = 0 and 5 outside in x
        0.0, v(1), v(2),  v(3),  v(0), 0.0, // r 2: y = 20
        0.0, v(9), v(10), v(11), v(8), 0.0, // r 3: y = 21
        0.0, 0.0,  0.0,   0.0,   0.0,  0.0, // r 4: y = 22, outside
        0.0, 0.0,  0.0,   0.0,   0.0,  0.0,
    ];
    assert_close(&bev.road, &expected, "road");
    // No lane or elevation layer: zeros and no ground.
    assert_close(&bev.lane, &[0.0; 36], "lane");
    assert!(bev.ground_z_m.iter().all(|z| z.is_nan()));
}

#[test]
fn bilinear_road_between_map_cells_and_nan_reads_as_no_road() {
    let mut msg = hand_built_map();
    msg.data[1].data[9] = f32::NAN; // the +x/+y corner cell (11.5, 21)
    let raster = MapRaster::from_grid_map(&msg).unwrap();
    // One BEV cell centred on map (11, 20.5), the corner shared by (11.5, 20) k = 1,
    // (10.5, 20) k = 2, (11.5, 21) k = 9 (now no data: no road) and (10.5, 21) k = 10.
    let geometry = BevGeometry {
        x_min_m: -0.5,
        x_max_m: 0.5,
        y_min_m: -0.5,
        y_max_m: 0.5,
        resolution_m: 1.0,
    };
    let bev = raster.rasterize(&pose([11.0, 20.5, 0.0], 0.0, 0.0, 0.0), &geometry);
    let expected = (2.0 + 3.0 + 0.0 + 11.0) / 20.0 / 4.0;
    assert_close(&bev.road, &[expected], "road");
}

/// Elevation h(x, y) = 0.1·x + 0.05·y + 2 on a 60 × 40 grid of 0.5 m centred on (0, 0), stored
/// from buffer start (7, 13), with a hole of no data around (−1, −3.5).
fn sloped_map() -> GridMap {
    let (rows, cols, res) = (60usize, 40usize, 0.5);
    let (outer, inner) = (7usize, 13usize);
    let mut data = vec![0.0f32; rows * cols];
    for bc in 0..cols {
        for br in 0..rows {
            let i = (br + rows - outer) % rows;
            let j = (bc + cols - inner) % cols;
            let x = 15.0 - (i as f64 + 0.5) * res;
            let y = 10.0 - (j as f64 + 0.5) * res;
            let hole = (x + 1.0).abs() < 0.5 && (y + 3.5).abs() < 0.5;
            data[bc * rows + br] = if hole {
                f32::NAN
            } else {
                (0.1 * x + 0.05 * y + 2.0) as f32
            };
        }
    }
    grid_map(
        res,
        [30.0, 20.0],
        [0.0, 0.0],
        [outer as u16, inner as u16],
        vec![("elevation", layer_array(rows as u32, cols as u32, data))],
    )
}

#[test]
fn ground_height_follows_a_slope_in_base_link_z() {
    let raster = MapRaster::from_grid_map(&sloped_map()).unwrap();
    let geometry = BevGeometry {
        x_min_m: -4.0,
        x_max_m: 4.0,
        y_min_m: -4.0,
        y_max_m: 4.0,
        resolution_m: 0.25,
    };
    let map_from_base = pose([1.0, -2.0, 2.5], 0.0, 0.0, 30f64.to_radians());
    let bev = raster.rasterize(&map_from_base, &geometry);
    let (rows, cols) = (geometry.rows(), geometry.cols());
    let mut holes = 0;
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = geometry.cell_centre(r, c);
            let p = map_from_base * Point3::new(x as f64, y as f64, 0.0);
            let z = bev.ground_z_m[r * cols + c];
            if (p.x + 1.0).abs() < 0.5 && (p.y + 3.5).abs() < 0.5 {
                assert!(z.is_nan(), "cell ({r}, {c}) at {p} is in the hole, got {z}");
                holes += 1;
            } else if (p.x + 1.0).abs() > 1.0 || (p.y + 3.5).abs() > 1.0 {
                // Bilinear reproduces a plane exactly; the ego sits 2.5 m above map z = 0.
                let expected = 0.1 * p.x + 0.05 * p.y + 2.0 - 2.5;
                assert!(
                    (z as f64 - expected).abs() < 1e-4,
                    "cell ({r}, {c}) at {p}: {z} vs {expected}"
                );
            } else {
                assert!(
                    z.is_finite(),
                    "next to the hole there is still ground at ({r}, {c})"
                );
            }
        }
    }
    assert!(holes >= 12, "the test must cover the hole ({holes} cells)");
    // Road and lane absent: zero.
    assert!(bev.road.iter().chain(&bev.lane).all(|&v| v == 0.0));

    // Driven off the map: no ground.
    let off_map = raster.rasterize(&pose([40.0, 0.0, 0.0], 0.0, 0.0, 0.0), &geometry);
    assert!(off_map.ground_z_m.iter().all(|z| z.is_nan()));
}

#[test]
fn ground_height_is_measured_along_a_pitched_base_link_z() {
    let flat = grid_map(
        1.0,
        [40.0, 40.0],
        [0.0, 0.0],
        [0, 0],
        vec![("elevation", layer_array(40, 40, vec![0.3; 1600]))],
    );
    let raster = MapRaster::from_grid_map(&flat).unwrap();
    let geometry = BevGeometry {
        x_min_m: -5.0,
        x_max_m: 5.0,
        y_min_m: -2.0,
        y_max_m: 2.0,
        resolution_m: 1.0,
    };
    let pitch = 5f64.to_radians();
    let bev = raster.rasterize(&pose([0.0, 0.0, 1.5], 0.0, pitch, 0.0), &geometry);
    // Pitch about +y tips base_link x down: the cell centre (x, y, 0) sits at map z =
    // 1.5 − x·sin θ and base_link z points along (sin θ, 0, cos θ), so the ground (z = 0.3) is
    // (0.3 − 1.5 + x·sin θ) / cos θ along it.
    for r in 0..geometry.rows() {
        let x = -4.5 + r as f64;
        let expected = (0.3 - 1.5 + x * pitch.sin()) / pitch.cos();
        for c in 0..geometry.cols() {
            let z = bev.ground_z_m[r * geometry.cols() + c] as f64;
            assert!((z - expected).abs() < 1e-5, "row {r}: {z} vs {expected}");
        }
    }
}

fn occupancy(frame: &str, width: u32, height: u32, origin: Pose, data: Vec<i8>) -> OccupancyGrid {
    OccupancyGrid {
        header: Header {
            frame_id: frame.into(),
            ..Header::default()
        },
        info: MapMetaData {
            resolution: 0.5,
            width,
            height,
            origin,
            ..MapMetaData::default()
        },
        data,
    }
}

fn origin(x_m: f64, y_m: f64, yaw_rad: f64) -> Pose {
    Pose {
        position: Point {
            x: x_m,
            y: y_m,
            z: 0.0,
        },
        orientation: Quaternion::from_yaw(yaw_rad),
    }
}

#[test]
fn occupancy_grids_give_road_and_lane_with_their_own_grids() {
    // Road: 3 × 2 cells of 0.5 m from (1, 2); cell (x, y) = data[y·3 + x], centred at
    // (1.25 + 0.5x, 2.25 + 0.5y).
    let road = occupancy(
        "/map",
        3,
        2,
        origin(1.0, 2.0, 0.0),
        vec![0, 50, 100, -1, 20, 80],
    );
    // Lane: 2 × 1 cells from (3, 2) yawed 90° (grid x along map +y): cell (0, 0) centred at
    // (2.75, 2.25), cell (1, 0) at (2.75, 2.75).
    let lane = occupancy("map", 2, 1, origin(3.0, 2.0, FRAC_PI_2), vec![30, 60]);
    let raster = MapRaster::from_occupancy_grids(Some(&road), Some(&lane)).unwrap();
    assert_eq!(raster.frame_id(), "map");
    // BEV centres x = 1.25 + 0.5r, y = 2.25 + 0.5c with the ego at the map origin.
    let geometry = BevGeometry {
        x_min_m: 1.0,
        x_max_m: 3.0,
        y_min_m: 2.0,
        y_max_m: 3.0,
        resolution_m: 0.5,
    };
    let bev = raster.rasterize(&Isometry3::identity(), &geometry);
    #[rustfmt::skip]
    let expected_road = [
        0.0, 0.0, // x 1.25: 0 and unknown
        0.5, 0.2,
        1.0, 0.8,
        0.0, 0.0, // x 2.75: off the road grid
    ];
    assert_close(&bev.road, &expected_road, "road");
    assert_close(&bev.lane, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.6], "lane");
    assert!(
        bev.ground_z_m.iter().all(|z| z.is_nan()),
        "occupancy grids carry no elevation"
    );

    let road_only = MapRaster::from_occupancy_grids(Some(&road), None).unwrap();
    let bev = road_only.rasterize(&Isometry3::identity(), &geometry);
    assert_close(&bev.road, &expected_road, "road only");
    assert!(bev.lane.iter().all(|&v| v == 0.0));
}

#[test]
fn bad_grid_maps_are_typed_errors() {
    let check = |msg: GridMap, want: fn(&MapError) -> bool| {
        let got = MapRaster::from_grid_map(&msg);
        assert!(matches!(&got, Err(e) if want(e)), "got {got:?}");
    };
    let good = hand_built_map;
    assert!(MapRaster::from_grid_map(&good()).is_ok());

    let mut m = good();
    m.info.resolution = f64::NAN;
    check(m, |e| {
        matches!(
            e,
            MapError::InvalidGeometry {
                field: "resolution",
                ..
            }
        )
    });
    let mut m = good();
    m.info.length_y = -3.0;
    check(m, |e| {
        matches!(
            e,
            MapError::InvalidGeometry {
                field: "length_y",
                ..
            }
        )
    });
    let mut m = good();
    m.info.length_x = 4.3;
    check(m, |e| {
        matches!(
            e,
            MapError::LengthNotMultiple {
                field: "length_x",
                ..
            }
        )
    });
    // 10^7 × 10^7 cells: refused before any allocation.
    let mut m = good();
    (m.info.length_x, m.info.length_y, m.info.resolution) = (1e5, 1e5, 0.01);
    check(m, |e| {
        matches!(
            e,
            MapError::TooManyCells {
                rows: 10_000_000,
                ..
            }
        )
    });
    let mut m = good();
    m.header.frame_id = "/".into();
    check(m, |e| matches!(e, MapError::MissingFrameId));
    let mut m = good();
    m.info.pose.orientation = Quaternion::from_yaw(0.3);
    check(m, |e| matches!(e, MapError::BadPose { .. }));
    let mut m = good();
    m.info.pose.position.x = f64::INFINITY;
    check(m, |e| matches!(e, MapError::BadPose { .. }));
    let mut m = good();
    m.layers.pop();
    check(m, |e| {
        matches!(
            e,
            MapError::LayerCountMismatch {
                layers: 1,
                arrays: 2
            }
        )
    });
    let mut m = good();
    m.outer_start_index = 4;
    check(m, |e| {
        matches!(
            e,
            MapError::StartIndexOutOfRange {
                outer: 4,
                rows: 4,
                ..
            }
        )
    });
    let mut m = good();
    m.layers[0] = "road".into();
    m.data[0] = m.data[1].clone();
    check(m, |e| matches!(e, MapError::DuplicateLayer { .. }));
    let mut m = good();
    m.layers[1] = "Road".into();
    check(
        m,
        |e| matches!(e, MapError::NoKnownLayers { found } if found.len() == 2),
    );

    let road_layout = |edit: fn(&mut Float32MultiArray)| {
        let mut m = good();
        edit(&mut m.data[1]);
        m
    };
    let bad_layout =
        |e: &MapError| matches!(e, MapError::BadLayout { layer, .. } if layer == "road");
    // Row-major labels.
    check(road_layout(|a| a.layout.dim.swap(0, 1)), bad_layout);
    // Sizes swapped (a 3 × 4 map described as 4 × 3).
    check(
        road_layout(|a| (a.layout.dim[0].size, a.layout.dim[1].size) = (4, 3)),
        bad_layout,
    );
    check(road_layout(|a| a.layout.dim[0].stride = 11), bad_layout);
    check(road_layout(|a| a.layout.dim.truncate(1)), bad_layout);
    check(road_layout(|a| a.data.truncate(11)), bad_layout);
    check(road_layout(|a| a.layout.data_offset = 13), bad_layout);
    // A data_offset with the data behind it is fine.
    let shifted = road_layout(|a| {
        a.layout.data_offset = 2;
        a.data.splice(0..0, [9.0, 9.0]);
    });
    assert_eq!(
        MapRaster::from_grid_map(&shifted),
        MapRaster::from_grid_map(&good())
    );

    check(
        road_layout(|a| a.data[5] = 2.0),
        |e| matches!(e, MapError::ValueOutOfRange { index: 5, value, .. } if *value == 2.0),
    );
    check(road_layout(|a| a.data[0] = -0.1), |e| {
        matches!(e, MapError::ValueOutOfRange { index: 0, .. })
    });
    let mut m = sloped_map();
    m.data[0].data[100] = f32::INFINITY;
    check(m, |e| {
        matches!(e, MapError::ValueOutOfRange { index: 100, .. })
    });
    // Found by fuzzing (docs/fuzzing.md): finite heights near f32::MAX overflowed to an
    // infinite ground height when interpolated; heights past ±100 km are refused.
    let mut m = sloped_map();
    m.data[0].data[100] = 3e38;
    check(m, |e| {
        matches!(e, MapError::ValueOutOfRange { index: 100, .. })
    });
}

#[test]
fn bad_occupancy_grids_are_typed_errors() {
    let grid = |data: Vec<i8>| occupancy("map", 2, 2, origin(0.0, 0.0, 0.0), data);
    let road = |g: &OccupancyGrid| MapRaster::from_occupancy_grids(Some(g), None);
    assert!(road(&grid(vec![0, 100, -1, 42])).is_ok());
    assert!(matches!(
        road(&grid(vec![0, 101, -1, 42])),
        Err(MapError::ValueOutOfRange { index: 1, .. })
    ));
    assert!(matches!(
        road(&grid(vec![0, -2, 0, 0])),
        Err(MapError::ValueOutOfRange { index: 1, .. })
    ));
    assert!(matches!(
        road(&grid(vec![0, 0, 0])),
        Err(MapError::BadLayout { .. })
    ));
    let mut g = grid(vec![0; 4]);
    g.info.resolution = 0.0;
    assert!(matches!(
        road(&g),
        Err(MapError::InvalidGeometry {
            field: "resolution",
            ..
        })
    ));
    let mut g = grid(Vec::new());
    (g.info.width, g.info.height) = (u32::MAX, u32::MAX);
    assert!(matches!(road(&g), Err(MapError::TooManyCells { .. })));
    let mut g = grid(vec![0; 4]);
    g.info.origin.orientation = UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0).into();
    assert!(matches!(road(&g), Err(MapError::BadPose { .. })));
    let mut g = grid(vec![0; 4]);
    g.info.origin.orientation = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 0.0,
    };
    assert!(matches!(road(&g), Err(MapError::BadPose { .. })));
    let other = occupancy("odom", 2, 2, origin(0.0, 0.0, 0.0), vec![0; 4]);
    assert_eq!(
        MapRaster::from_occupancy_grids(Some(&grid(vec![0; 4])), Some(&other)),
        Err(MapError::FrameMismatch {
            road: "map".into(),
            lane: "odom".into()
        })
    );
    assert!(matches!(
        MapRaster::from_occupancy_grids(None, None),
        Err(MapError::NoKnownLayers { .. })
    ));
}

#[test]
fn paper_sized_bev_is_filled_everywhere_the_map_reaches() {
    // 640 × 640 cells of 0.156 m; a 200 m × 200 m road map of 0.5 m that is 1 for x > 0 (map).
    let (rows, cols) = (400u32, 400u32);
    let data = (0..rows * cols)
        .map(|k| {
            let i = k % rows; // column-major: k = j·rows + i, start (0, 0)
            let x = 100.0 - (i as f64 + 0.5) * 0.5;
            if x > 0.0 {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let msg = grid_map(
        0.5,
        [200.0, 200.0],
        [0.0, 0.0],
        [0, 0],
        vec![("road", layer_array(rows, cols, data))],
    );
    let raster = MapRaster::from_grid_map(&msg).unwrap();
    let geometry = BevGeometry::default();
    // Ego at the origin facing −x: the road (map x > 0) is behind it, rows with base x < 0.
    let bev = raster.rasterize(
        &pose([0.0, 0.0, 0.0], 0.0, 0.0, std::f64::consts::PI),
        &geometry,
    );
    assert_eq!(bev.road.len(), 640 * 640);
    let at = |r: usize, c: usize| bev.road[r * 640 + c];
    assert_eq!(
        (at(0, 0), at(310, 320), at(330, 320), at(639, 639)),
        (1.0, 1.0, 0.0, 0.0)
    );
}
