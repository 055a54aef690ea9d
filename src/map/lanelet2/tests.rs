use super::*;

/// Area [m²] a layer covers: the sum of its fractions times the cell area.
fn covered_m2(layer: &crate::map::raster::RasterLayer) -> f64 {
    layer.values.iter().map(|&v| v as f64).sum::<f64>() * layer.resolution_m.powi(2)
}

/// Nodes at local (x, y, ele), written with lat/lon too when `plane` is given.
fn nodes(points: &[(i64, f64, f64, f64)], plane: Option<&LocalCartesian>) -> String {
    points
        .iter()
        .map(|&(id, x, y, z)| match plane {
            Some(plane) => {
                let (lat, lon) = plane.inverse(&Vector2::new(x, y));
                format!(
                    "<node id='{id}' lat='{lat:.12}' lon='{lon:.12}'><tag k='ele' v='{z}'/></node>"
                )
            }
            None => format!(
                "<node id='{id}' lat='0' lon='0'><tag k='local_x' v='{x}'/>\
                 <tag k='local_y' v='{y}'/><tag k='ele' v='{z}'/></node>"
            ),
        })
        .collect()
}

/// One 20 m × 3.5 m lanelet along +x: a solid left bound and a dashed right bound written
/// backwards (Lanelet2 turns it round), heights rising 0.5 m along it.
fn one_lanelet(plane: Option<&LocalCartesian>, subtype: &str) -> String {
    let points = nodes(
        &[
            (1, 0.0, 3.5, 0.0),
            (2, 20.0, 3.5, 0.5),
            (3, 0.0, 0.0, 0.0),
            (4, 20.0, 0.0, 0.5),
        ],
        plane,
    );
    format!(
        "<osm version='0.6'>{points}
         <way id='10'><nd ref='1'/><nd ref='2'/>
           <tag k='type' v='line_thin'/><tag k='subtype' v='solid'/></way>
         <way id='11'><nd ref='4'/><nd ref='3'/>
           <tag k='type' v='line_thin'/><tag k='subtype' v='dashed'/></way>
         <relation id='20'><member type='way' ref='10' role='left'/>
           <member type='way' ref='11' role='right'/>
           <tag k='type' v='lanelet'/><tag k='subtype' v='{subtype}'/></relation>
         </osm>"
    )
}

fn options() -> Lanelet2Options {
    Lanelet2Options {
        resolution_m: 0.1,
        ..Lanelet2Options::default()
    }
}

#[test]
fn a_lanelet_is_drivable_and_its_bounds_are_paint() {
    let (map, summary) = MapRaster::from_lanelet2(&one_lanelet(None, "road"), &options()).unwrap();
    assert_eq!((summary.lanelets, summary.painted_lines), (1, 2));
    assert_eq!(map.frame_id(), "map");
    let road = covered_m2(map.road.as_ref().unwrap());
    assert!((road - 70.0).abs() < 0.5, "road {road} m²");
    // Solid: 20 m × 0.15 m; dashed: 3 + 3 + 2 m painted of 20 m, × 0.15 m (a 0.15 m line
    // covers 4 or 5 of the 0.033 m samples across, so within 12 %).
    let lane = covered_m2(map.lane.as_ref().unwrap());
    assert!((lane - (3.0 + 1.2)).abs() < 0.5, "lane {lane} m²");
    // The ground rises along the lanelet.
    let elevation = map.elevation.as_ref().unwrap();
    let at = |x: f64, y: f64| {
        let grid = elevation.grid_from_map * nalgebra::Point2::new(x, y);
        elevation.sample(
            grid.x / elevation.resolution_m,
            grid.y / elevation.resolution_m,
        )
    };
    let (start, end) = (at(1.0, 1.75).unwrap(), at(19.0, 1.75).unwrap());
    assert!(
        end - start > 0.3 && start > -0.1 && end < 0.6,
        "{start} → {end}"
    );
}

#[test]
fn lat_lon_nodes_land_where_their_local_coordinates_would() {
    let plane = LocalCartesian::new(49.0, 8.4).unwrap();
    let local = MapRaster::from_lanelet2(&one_lanelet(None, "road"), &options()).unwrap();
    let projected = Lanelet2Options {
        origin_deg: Some([49.0, 8.4]),
        ..options()
    };
    let geodetic =
        MapRaster::from_lanelet2(&one_lanelet(Some(&plane), "road"), &projected).unwrap();
    for k in 0..2 {
        assert!(
            (local.1.min_m[k] - geodetic.1.min_m[k]).abs() < 1e-3,
            "{:?}",
            geodetic.1
        );
        assert!(
            (local.1.size_m[k] - geodetic.1.size_m[k]).abs() <= 0.1 + 1e-6,
            "{:?}",
            geodetic.1
        );
    }
    let (a, b) = (local.1.drivable_m2, geodetic.1.drivable_m2);
    assert!(
        (a - b).abs() < 0.005 * a,
        "{a} m² placed locally, {b} m² from lat/lon"
    );
    // Without the origin, lat/lon alone cannot be placed.
    let error = MapRaster::from_lanelet2(&one_lanelet(Some(&plane), "road"), &options());
    assert!(
        matches!(error, Err(MapError::Lanelet2NoOrigin { node: 1 })),
        "{error:?}"
    );
}

#[test]
fn crosswalks_are_not_drivable_and_broken_elements_are_skipped() {
    let error = MapRaster::from_lanelet2(&one_lanelet(None, "crosswalk"), &options());
    assert!(
        matches!(error, Err(MapError::Lanelet2NothingDrivable { .. })),
        "{error:?}"
    );
    // A lanelet whose right bound is missing is skipped and named; the good one still counts.
    let text = one_lanelet(None, "road").replace(
        "</osm>",
        "<relation id='21'><member type='way' ref='10' role='left'/>
           <member type='way' ref='99' role='right'/><tag k='type' v='lanelet'/></relation>
         </osm>",
    );
    let (_, summary) = MapRaster::from_lanelet2(&text, &options()).unwrap();
    assert_eq!((summary.lanelets, summary.skipped), (1, 1));
    assert!(
        summary.skipped_reasons[0].contains("relation 21: way 99"),
        "{summary:?}"
    );
    for bad in ["<osm>", "<osm><node id='1' lat='x' lon='0'/></osm>"] {
        let error = MapRaster::from_lanelet2(bad, &options());
        assert!(
            matches!(error, Err(MapError::Lanelet2Syntax(_))),
            "{error:?}"
        );
    }
}

#[test]
fn a_parking_area_split_over_two_ways_is_filled_around_its_hole() {
    // A 10 m square in two halves (outer) with a 2 m square hole (inner).
    let points = nodes(
        &[
            (1, 0.0, 0.0, 0.0),
            (2, 10.0, 0.0, 0.0),
            (3, 10.0, 10.0, 0.0),
            (4, 0.0, 10.0, 0.0),
            (5, 4.0, 4.0, 0.0),
            (6, 6.0, 4.0, 0.0),
            (7, 6.0, 6.0, 0.0),
            (8, 4.0, 6.0, 0.0),
        ],
        None,
    );
    let text = format!(
        "<osm>{points}
         <way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/></way>
         <way id='11'><nd ref='3'/><nd ref='4'/><nd ref='1'/></way>
         <way id='12'><nd ref='5'/><nd ref='6'/><nd ref='7'/><nd ref='8'/><nd ref='5'/></way>
         <relation id='20'><member type='way' ref='10' role='outer'/>
           <member type='way' ref='11' role='outer'/><member type='way' ref='12' role='inner'/>
           <tag k='type' v='multipolygon'/><tag k='subtype' v='parking'/></relation>
         </osm>"
    );
    let (map, summary) = MapRaster::from_lanelet2(&text, &options()).unwrap();
    assert_eq!(summary.areas, 1);
    let road = covered_m2(map.road.as_ref().unwrap());
    assert!((road - 96.0).abs() < 0.5, "road {road} m²");
}

#[test]
fn a_double_line_paints_two_lines_and_a_stop_line_is_wide() {
    let points = nodes(&[(1, 0.0, 0.0, 0.0), (2, 10.0, 0.0, 0.0)], None);
    let map_with = |kind: &str, subtype: &str| {
        let text = format!(
            "<osm>{points}
             <node id='3' lat='0' lon='0'><tag k='local_x' v='0'/><tag k='local_y' v='-4'/></node>
             <node id='4' lat='0' lon='0'><tag k='local_x' v='10'/><tag k='local_y' v='-4'/></node>
             <way id='10'><nd ref='1'/><nd ref='2'/>
               <tag k='type' v='{kind}'/><tag k='subtype' v='{subtype}'/></way>
             <way id='11'><nd ref='3'/><nd ref='4'/><tag k='type' v='virtual'/></way>
             <relation id='20'><member type='way' ref='10' role='left'/>
               <member type='way' ref='11' role='right'/><tag k='type' v='lanelet'/></relation>
             </osm>"
        );
        let (map, _) = MapRaster::from_lanelet2(&text, &options()).unwrap();
        covered_m2(map.lane.as_ref().unwrap())
    };
    let double = map_with("line_thin", "solid_solid");
    assert!(
        (double - 3.0).abs() < 0.35,
        "two 10 m × 0.15 m lines: {double} m²"
    );
    let stop = map_with("stop_line", "");
    assert!((stop - 5.0).abs() < 0.2, "10 m × 0.5 m: {stop} m²");
    assert_eq!(map_with("road_border", ""), 0.0);
}

#[test]
fn a_map_too_large_for_its_resolution_is_refused() {
    let fine = Lanelet2Options {
        resolution_m: 0.001,
        ..options()
    };
    let error = MapRaster::from_lanelet2(&one_lanelet(None, "road"), &fine).unwrap_err();
    // 24 m × 7.65 m (the lanelet and 2 m around it) fits 2^26 cells from 1.7 mm on.
    let MapError::Lanelet2TooManyCells {
        resolution_that_fits_m,
        ..
    } = error
    else {
        panic!("{error:?}");
    };
    assert_eq!(resolution_that_fits_m, 0.05, "rounded up to 5 cm");
    assert!(
        error.to_string().contains("map.lanelet2_resolution_m"),
        "{error}"
    );
}

/// How the `lanelet2_map` fuzz target reads its inputs.
fn fuzz_target_options() -> Lanelet2Options {
    Lanelet2Options {
        origin_deg: Some([49.0, 8.4]),
        resolution_m: 1.0,
        max_cells: 1 << 20,
        ..Lanelet2Options::default()
    }
}

/// Found by the `lanelet2_map` fuzz target (a stall): one node of a parking area moved a
/// degree of longitude away makes a 73 km × 0.5 km map. Within the cell budget it is a valid
/// map (about 1 s in a release build); a smaller budget refuses it before anything is filled.
#[test]
fn a_far_node_stretches_the_map_to_the_cell_budget_and_no_further() {
    let text = r#"<osm><node id='1' lat='49' lon='8.4'/><node id='2' lat='49' lon='8.4001'/><node id='3' lat='49.0001' lon='8.4001'/><node id='4' lat='49.0001' lon='8.4'/><node id='5' lat='49.00004' lon='8.40004'/><node id='6' lat='49.00004' lon='8.40006'/><node id='7' lat='49.00006' lon='9.40006'/><way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/></way><way id='11'><nd ref='3'/><nd ref='4'/><nd ref='1'/></way><way id='12'><nd ref='5'/><nd ref='6'/><nd ref='7'/><nd ref='5'/></way><relation id='20'><member type='way' ref='10' role='outer'/><member type='way' ref='11' role='outer'/><member type='way' ref='12' role='inner'/><tag k='type' v='multipolygon'/><tag k='subtype' v='parking'/></relation></osm>"#;
    let error = MapRaster::from_lanelet2(text, &fuzz_target_options()).unwrap_err();
    let MapError::Lanelet2TooManyCells { size_m, .. } = error else {
        panic!("{error:?}");
    };
    assert!(size_m[0] > 73_000.0, "{size_m:?}");
}

/// A way running back and forth between two nodes 2 km apart, 100 000 times: a small file
/// whose fill would take minutes. It is refused before anything is filled.
#[test]
fn a_way_that_runs_back_and_forth_is_refused_before_it_is_filled() {
    let points = nodes(&[(1, 0.0, 0.0, 0.0), (2, 2000.0, 0.0, 0.0)], None);
    let refs = "<nd ref='1'/><nd ref='2'/>".repeat(100_000);
    let text = format!(
        "<osm>{points}<way id='10'>{refs}<tag k='type' v='line_thin'/></way>
         <way id='11'><nd ref='1'/><nd ref='2'/><tag k='type' v='intersection_area'/></way></osm>"
    );
    let started = std::time::Instant::now();
    let error = MapRaster::from_lanelet2(&text, &Lanelet2Options::default()).unwrap_err();
    assert!(
        matches!(error, MapError::Lanelet2TooComplex { .. }),
        "{error:?}"
    );
    println!("refused in {:?}", started.elapsed());
}

/// Found by the `lanelet2_map` fuzz target (an allocation over 1 GiB): a node at
/// `local_x` = 5.6e94 m. The heights along its edges were sampled every metre into a list
/// before the map's size was checked; now they are walked after it, into the coarse grid.
#[test]
fn a_node_at_an_absurd_position_is_refused_without_sampling_its_edges() {
    let text = r#"<osm version='0.6'><node id='1' lat='49' lon='8.4'><tag k='local_x' v='055555555555555555555555555555555555555555555555555555555555555555555555555555555555555555555555'/><tag k='local_y' v='6.5'/><tag k='ele' v='1'/></node><node id='2' lat='49' lon='8.4'><tag k='mocal_l_y' v='3.5'/><tag k='ele' v='1.5'/></node><node id='3' lat='49.00002' lon='8.4'/><node id='4' lat='49.00001' lon='8.40027'/><way id='10'><nd ref='1'/><nd ref='2'/><tag k='type' v='line_thin'/><tag k='subnype' v='solid'/></way><way id='11'><nd ref='4'/><nd ref='3'/><tag k='type' v='line_thin'/><tag k='subtype' v='dashe#'/></way><relation id='20'><member type='way' ref='10' role='left'/><member type='way' ref='11' role='right'/><tag k='type' v='lanelet'/><tag k='subtype' v='road'/></relation></osm>"#;
    let error = MapRaster::from_lanelet2(text, &fuzz_target_options()).unwrap_err();
    assert!(
        matches!(error, MapError::Lanelet2TooManyCells { .. }),
        "{error:?}"
    );
}
