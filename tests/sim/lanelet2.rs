//! The simulator's Lanelet2 export, read back by the node's reader, gives the map channels
//! its GridMap gives.

use interaction_transformer::bev::BevGeometry;
use interaction_transformer::map::{Lanelet2Options, MapRaster};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::sim::{lanelet2_xml, MapConfig, World};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2};

/// Layers of both maps in the BEV of a `base_link` at `xy`, yawed `yaw_rad`.
fn both_in_bev(
    world: &World,
    lanelet2: &MapRaster,
    xy: Vector2<f64>,
    yaw_rad: f64,
) -> [interaction_transformer::map::BevMapLayers; 2] {
    let geometry = BevGeometry::default();
    let header = Header {
        frame_id: "map".into(),
        ..Header::default()
    };
    let grid_map = MapRaster::from_grid_map(&MapConfig::default().local_map(world, xy, header))
        .expect("the simulator's GridMap decodes");
    let z = world.ground_z_m(xy.x, xy.y);
    let pose = Isometry3::from_parts(
        Translation3::new(xy.x, xy.y, z),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
    );
    [
        grid_map.rasterize(&pose, &geometry),
        lanelet2.rasterize(&pose, &geometry),
    ]
}

/// `xml` with every `local_x`/`local_y` tag removed.
fn without_local_coordinates(xml: &str) -> String {
    let (mut out, mut rest) = (String::new(), xml);
    while let Some(at) = rest.find("<tag k='local_") {
        out.push_str(&rest[..at]);
        let end = at + rest[at..].find("/>").expect("a closed tag") + 2;
        rest = &rest[end..];
    }
    out + rest
}

#[test]
fn a_simulated_worlds_lanelet2_map_rasterizes_like_its_grid_map() {
    let world = World::generate(20001);
    let xml = lanelet2_xml(&world);
    assert!(xml.contains("k='type' v='lanelet'") && xml.contains("k='local_x'"));
    let (map, summary) = MapRaster::from_lanelet2(&xml, &Lanelet2Options::default()).unwrap();
    assert_eq!(summary.skipped, 0, "{:?}", summary.skipped_reasons);
    assert!(summary.elevation_m.is_some());
    // The same file placed from lat/lon alone (no local_x/local_y) lands in the same place.
    let stripped = without_local_coordinates(&xml);
    assert!(!stripped.contains("local_x"));
    let origin = Lanelet2Options {
        origin_deg: Some(interaction_transformer::sim::LANELET2_ORIGIN_DEG),
        ..Lanelet2Options::default()
    };
    let (from_lat_lon, _) = MapRaster::from_lanelet2(&stripped, &origin).unwrap();
    for node in world.roads.nodes.iter().take(4) {
        for (offset, yaw) in [
            (Vector2::new(0.0, 0.0), 0.3),
            (Vector2::new(25.0, 3.0), -1.2),
        ] {
            let [grid, lanelet2] = both_in_bev(&world, &map, node.position + offset, yaw);
            let cells = grid.road.len() as f64;
            let road_a: f64 = grid.road.iter().map(|&v| v as f64).sum();
            let road_b: f64 = lanelet2.road.iter().map(|&v| v as f64).sum();
            let road_apart: f64 = grid
                .road
                .iter()
                .zip(&lanelet2.road)
                .map(|(a, b)| (a - b).abs() as f64)
                .sum();
            assert!(road_a > 0.05 * cells, "the view holds road");
            assert!(
                road_apart < 0.03 * road_a,
                "road differs in {road_apart:.0} of {road_a:.0} / {road_b:.0} cells"
            );
            let lane_a: f64 = grid.lane.iter().map(|&v| v as f64).sum();
            let lane_b: f64 = lanelet2.lane.iter().map(|&v| v as f64).sum();
            assert!(
                (lane_b / lane_a - 1.0).abs() < 0.15,
                "paint {lane_a:.1} vs {lane_b:.1} cells"
            );
            let heights: Vec<f32> = grid
                .ground_z_m
                .iter()
                .zip(&lanelet2.ground_z_m)
                .zip(&grid.road)
                .filter(|((a, b), &road)| road > 0.5 && a.is_finite() && b.is_finite())
                .map(|((a, b), _)| (a - b).abs())
                .collect();
            let worst = heights.iter().copied().fold(0.0, f32::max);
            assert!(heights.len() as f64 > 0.9 * road_a, "ground under the road");
            assert!(worst < 0.1, "ground heights differ by up to {worst} m");
            let [_, placed] = both_in_bev(&world, &from_lat_lon, node.position + offset, yaw);
            let moved: f64 = lanelet2
                .road
                .iter()
                .zip(&placed.road)
                .map(|(a, b)| (a - b).abs() as f64)
                .sum();
            assert!(
                moved < 0.005 * road_a,
                "lat/lon placement moves {moved} cells"
            );
        }
    }
}
