//! The simulated world's road network as a Lanelet2 map (`itx simulate --lanelet2 OUT.osm`),
//! so the node's Lanelet2 input can be checked against the GridMap of the same scene.
//!
//! Written as Autoware's maps are: nodes with `local_x`/`local_y` (the `map` frame [m]), `ele`
//! (the terrain's height) and `lat`/`lon` on the tangent plane at [`ORIGIN_DEG`]. Per road:
//! one lanelet per lane (subtype `road`, bounds pointing in the lane's direction of travel; the
//! shared centre line points along the road and Lanelet2 aligns it), a `road_shoulder` lanelet
//! on each side out to the `road_border`; the double centre line (`solid_solid`), dashed lines
//! between lanes and solid edge lines as `line_thin`; `stop_line`s where the simulator paints
//! them; and the road's ends inside the junctions with each junction's disc as Autoware
//! `intersection_area` polygons. Connectors through junctions are lanelets with `virtual`
//! bounds and a `turn_direction`.

use std::fmt::Write;

use nalgebra::Vector2;

use super::polyline::Polyline;
use super::road::{LaneKind, Road, RoadNetwork, Turn, LANE_WIDTH_M};
use super::surface::controlled_arrival;
use super::world::World;
use crate::map::LocalCartesian;

/// Latitude and longitude [deg] the `map` frame's origin is placed at (the origin of
/// Lanelet2's own examples).
pub const ORIGIN_DEG: [f64; 2] = [49.0, 8.4];
/// Spacing of the points along curved lines [m].
const STEP_M: f64 = 1.0;
/// Width of the painted stop line [m], ending where the simulator's does.
const STOP_LINE_M: f64 = 0.5;
/// Sides of the junction polygons.
const DISC_SIDES: usize = 48;

/// OSM XML being written, with its running element ids.
struct Writer<'a> {
    plane: LocalCartesian,
    next_id: i64,
    nodes: String,
    ways: String,
    relations: String,
    world: &'a World,
}

impl Writer<'_> {
    fn id(&mut self) -> i64 {
        self.next_id += 1;
        self.next_id
    }

    fn node(&mut self, p: &Vector2<f64>) -> i64 {
        let id = self.id();
        let (lat, lon) = self.plane.inverse(p);
        let ele = self.world.ground_z_m(p.x, p.y);
        let _ = writeln!(
            self.nodes,
            "  <node id='{id}' lat='{lat:.10}' lon='{lon:.10}'>\
             <tag k='local_x' v='{:.3}'/><tag k='local_y' v='{:.3}'/>\
             <tag k='ele' v='{ele:.3}'/></node>",
            p.x, p.y
        );
        id
    }

    /// A way through `points` with `tags` (key, value); `closed` repeats the first node.
    fn way(&mut self, points: &[Vector2<f64>], tags: &[(&str, &str)], closed: bool) -> i64 {
        let ids: Vec<i64> = points.iter().map(|p| self.node(p)).collect();
        let id = self.id();
        let _ = write!(self.ways, "  <way id='{id}'>");
        for nd in ids.iter().chain(ids.first().filter(|_| closed)) {
            let _ = write!(self.ways, "<nd ref='{nd}'/>");
        }
        for (k, v) in tags {
            let _ = write!(self.ways, "<tag k='{k}' v='{v}'/>");
        }
        self.ways.push_str("</way>\n");
        id
    }

    fn lanelet(&mut self, left: i64, right: i64, tags: &[(&str, &str)]) {
        let id = self.id();
        let _ = write!(
            self.relations,
            "  <relation id='{id}'><member type='way' ref='{left}' role='left'/>\
             <member type='way' ref='{right}' role='right'/>\
             <tag k='type' v='lanelet'/><tag k='location' v='urban'/>\
             <tag k='one_way' v='yes'/><tag k='participant:vehicle' v='yes'/>"
        );
        for (k, v) in tags {
            let _ = write!(self.relations, "<tag k='{k}' v='{v}'/>");
        }
        self.relations.push_str("</relation>\n");
    }
}

/// Points of `centre` between stations `from_m` and `to_m`, `offset_m` to its left.
fn offset_points(centre: &Polyline, from_m: f64, to_m: f64, offset_m: f64) -> Vec<Vector2<f64>> {
    centre
        .slice(from_m, to_m)
        .and_then(|part| part.offset(offset_m, STEP_M))
        .map(|line| line.points().to_vec())
        .unwrap_or_default()
}

/// The strip `|lateral| ≤ half_m` of `centre` between two stations, as a polygon.
fn strip(centre: &Polyline, from_m: f64, to_m: f64, half_m: f64) -> Vec<Vector2<f64>> {
    let mut ring = offset_points(centre, from_m, to_m, half_m);
    ring.extend(
        offset_points(centre, from_m, to_m, -half_m)
            .into_iter()
            .rev(),
    );
    ring
}

fn speed_limit_kmh(net: &RoadNetwork, lane: usize) -> String {
    format!("{:.0}", net.lanes[lane].speed_limit_mps * 3.6)
}

/// One road's lines, lanelets, stop lines and the ends of its strip inside the junctions.
fn write_road(w: &mut Writer<'_>, net: &RoadNetwork, road: &Road, stops: [bool; 2]) {
    let n = road.lanes_per_direction;
    let (start, end) = (road.start_m, road.end_m);
    let c = &road.centre;
    let line = |w: &mut Writer<'_>, lateral_m: f64, backward: bool, tags: &[(&str, &str)]| {
        let mut points = offset_points(c, start, end, lateral_m);
        if backward {
            points.reverse();
        }
        w.way(&points, tags, false)
    };
    const SOLID: [(&str, &str); 2] = [("type", "line_thin"), ("subtype", "solid")];
    const DASHED: [(&str, &str); 2] = [("type", "line_thin"), ("subtype", "dashed")];
    const BORDER: [(&str, &str); 1] = [("type", "road_border")];
    let centre = line(
        w,
        0.0,
        false,
        &[("type", "line_thin"), ("subtype", "solid_solid")],
    );
    // side −1: the forward lanes, right of the centre line; +1: the backward lanes.
    for (side, lanes, backward) in [
        (-1.0, &road.forward_lanes, false),
        (1.0, &road.backward_lanes, true),
    ] {
        let mut inner = centre;
        for (k, &lane) in lanes.iter().enumerate() {
            let tags: &[(&str, &str)] = if k + 1 == n { &SOLID } else { &DASHED };
            let outer = line(w, side * (k + 1) as f64 * LANE_WIDTH_M, backward, tags);
            let limit = speed_limit_kmh(net, lane);
            w.lanelet(
                inner,
                outer,
                &[("subtype", "road"), ("speed_limit", &limit)],
            );
            inner = outer;
        }
        let border = line(w, side * road.half_width_m(), backward, &BORDER);
        w.lanelet(inner, border, &[("subtype", "road_shoulder")]);
    }
    // Stop lines: the simulator paints the last 0.5 m before a controlled end.
    let across = n as f64 * LANE_WIDTH_M;
    for (stop, station, side) in [
        (stops[0], end - STOP_LINE_M / 2.0, -1.0),
        (stops[1], start + STOP_LINE_M / 2.0, 1.0),
    ] {
        if stop {
            let (p, normal) = (c.point_at(station), c.left_normal_at(station));
            w.way(
                &[p, p + normal * side * across],
                &[("type", "stop_line")],
                false,
            );
        }
    }
    for (from, to) in [(0.0, start), (end, c.length_m())] {
        if to > from {
            let ring = strip(c, from, to, road.half_width_m());
            w.way(&ring, &INTERSECTION, true);
        }
    }
}

const INTERSECTION: [(&str, &str); 2] = [("type", "intersection_area"), ("area", "yes")];

/// The Lanelet2 OSM XML of `world`'s roads.
pub fn lanelet2_xml(world: &World) -> String {
    let [lat, lon] = ORIGIN_DEG;
    let mut w = Writer {
        plane: LocalCartesian::new(lat, lon).expect("a valid origin"),
        next_id: 0,
        nodes: String::new(),
        ways: String::new(),
        relations: String::new(),
        world,
    };
    let net = &world.roads;
    for road in &net.roads {
        let stops = [
            controlled_arrival(net, &road.forward_lanes),
            controlled_arrival(net, &road.backward_lanes),
        ];
        write_road(&mut w, net, road, stops);
    }
    for node in &net.nodes {
        let radius = node.radius_m - 1.0;
        let ring: Vec<_> = (0..DISC_SIDES)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / DISC_SIDES as f64;
                node.position + Vector2::new(a.cos(), a.sin()) * radius
            })
            .collect();
        w.way(&ring, &INTERSECTION, true);
    }
    for (lane, l) in net.lanes.iter().enumerate() {
        let LaneKind::Connector { turn, .. } = l.kind else {
            continue;
        };
        let turn = match turn {
            Turn::Straight => "straight",
            Turn::Left => "left",
            Turn::Right => "right",
        };
        let length = l.centre.length_m();
        let bound = |w: &mut Writer<'_>, lateral_m: f64| {
            w.way(
                &offset_points(&l.centre, 0.0, length, lateral_m),
                &[("type", "virtual")],
                false,
            )
        };
        let (left, right) = (
            bound(&mut w, LANE_WIDTH_M / 2.0),
            bound(&mut w, -LANE_WIDTH_M / 2.0),
        );
        let limit = speed_limit_kmh(net, lane);
        w.lanelet(
            left,
            right,
            &[
                ("subtype", "road"),
                ("turn_direction", turn),
                ("speed_limit", &limit),
            ],
        );
    }
    format!(
        "<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='interaction-transformer'>\n{}{}{}</osm>\n",
        w.nodes, w.ways, w.relations
    )
}
