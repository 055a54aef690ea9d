//! The ground material raster: grass, sidewalk, asphalt (the drivable area) and painted
//! markings (centre, lane and edge lines, stop lines), at 0.1 m. LiDAR intensity, the camera's
//! ground colour and the map's `road`/`lane` layers all read it.

use nalgebra::Vector2;

use super::road::{Control, LaneKind, RoadNetwork, LANE_WIDTH_M, SIDEWALK_M};

/// Ground material, ordered so that painting keeps the strongest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Surface {
    Grass = 0,
    Sidewalk = 1,
    Asphalt = 2,
    Marking = 3,
}

impl Surface {
    /// Whether vehicles may drive here (the drivable area).
    pub fn is_drivable(self) -> bool {
        self >= Surface::Asphalt
    }
}

const LINE_HALF_WIDTH_M: f64 = 0.075;
/// Dashed lane lines: 3 m paint every 9 m.
const DASH_PERIOD_M: f64 = 9.0;
const DASH_M: f64 = 3.0;
/// Segments are painted this much beyond their ends so curves leave no gaps [m].
const SEGMENT_OVERLAP_M: f64 = 0.4;

/// A raster of [`Surface`] over the world rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceRaster {
    min_m: Vector2<f64>,
    resolution_m: f64,
    cols: usize,
    rows: usize,
    cells: Vec<Surface>,
}

impl SurfaceRaster {
    pub const RESOLUTION_M: f64 = 0.1;

    /// Paints the network's roads, junctions and markings over [`min_m`, `max_m`].
    pub fn paint(net: &RoadNetwork, min_m: Vector2<f64>, max_m: Vector2<f64>) -> Self {
        let res = Self::RESOLUTION_M;
        let cols = ((max_m.x - min_m.x) / res).ceil() as usize;
        let rows = ((max_m.y - min_m.y) / res).ceil() as usize;
        let mut r = Self {
            min_m,
            resolution_m: res,
            cols,
            rows,
            cells: vec![Surface::Grass; cols * rows],
        };
        for node in &net.nodes {
            let rad = node.radius_m - 1.0;
            r.paint_box(
                node.position - Vector2::repeat(rad),
                node.position + Vector2::repeat(rad),
                |p| ((p - node.position).norm() <= rad).then_some(Surface::Asphalt),
            );
        }
        for road in &net.roads {
            let n = road.lanes_per_direction as f64;
            let half = road.half_width_m();
            let reach = half + SIDEWALK_M;
            let stop_forward = controlled_arrival(net, &road.forward_lanes);
            let stop_backward = controlled_arrival(net, &road.backward_lanes);
            let pts = road.centre.points();
            let mut station = 0.0;
            for w in pts.windows(2) {
                let (a, b) = (w[0], w[1]);
                let len = (b - a).norm();
                let dir = (b - a) / len;
                let lo = a.inf(&b) - Vector2::repeat(reach + SEGMENT_OVERLAP_M);
                let hi = a.sup(&b) + Vector2::repeat(reach + SEGMENT_OVERLAP_M);
                let s0 = station;
                r.paint_box(lo, hi, |p| {
                    let along = (p - a).dot(&dir);
                    if along < -SEGMENT_OVERLAP_M || along > len + SEGMENT_OVERLAP_M {
                        return None;
                    }
                    let lat = dir.x * (p.y - a.y) - dir.y * (p.x - a.x);
                    let s = s0 + along;
                    let d = lat.abs();
                    if d > reach {
                        return None;
                    }
                    if d > half {
                        return Some(Surface::Sidewalk);
                    }
                    let in_body = s >= road.start_m && s <= road.end_m;
                    let on_line = |offset: f64| (d - offset).abs() < LINE_HALF_WIDTH_M;
                    let centre = on_line(0.12);
                    let edge = on_line(n * LANE_WIDTH_M);
                    let dash = (1..road.lanes_per_direction)
                        .any(|k| on_line(k as f64 * LANE_WIDTH_M))
                        && (s - road.start_m).rem_euclid(DASH_PERIOD_M) < DASH_M;
                    let stop = d <= n * LANE_WIDTH_M
                        && ((stop_forward && lat < 0.0 && s > road.end_m - 0.5)
                            || (stop_backward && lat > 0.0 && s < road.start_m + 0.5));
                    Some(if in_body && (centre || edge || dash || stop) {
                        Surface::Marking
                    } else {
                        Surface::Asphalt
                    })
                });
                station += len;
            }
        }
        r
    }

    fn paint_box(
        &mut self,
        lo: Vector2<f64>,
        hi: Vector2<f64>,
        surface_at: impl Fn(Vector2<f64>) -> Option<Surface>,
    ) {
        let res = self.resolution_m;
        let c0 = ((lo.x - self.min_m.x) / res).floor().max(0.0) as usize;
        let r0 = ((lo.y - self.min_m.y) / res).floor().max(0.0) as usize;
        let c1 = (((hi.x - self.min_m.x) / res).ceil().max(0.0) as usize).min(self.cols);
        let r1 = (((hi.y - self.min_m.y) / res).ceil().max(0.0) as usize).min(self.rows);
        for row in r0..r1 {
            for col in c0..c1 {
                let p = self.min_m + Vector2::new(col as f64 + 0.5, row as f64 + 0.5) * res;
                if let Some(s) = surface_at(p) {
                    let cell = &mut self.cells[row * self.cols + col];
                    *cell = (*cell).max(s);
                }
            }
        }
    }

    /// The material at map point (`x_m`, `y_m`); grass outside the raster.
    pub fn at(&self, x_m: f64, y_m: f64) -> Surface {
        let col = ((x_m - self.min_m.x) / self.resolution_m).floor();
        let row = ((y_m - self.min_m.y) / self.resolution_m).floor();
        if col < 0.0 || row < 0.0 || col >= self.cols as f64 || row >= self.rows as f64 {
            return Surface::Grass;
        }
        self.cells[row as usize * self.cols + col as usize]
    }
}

/// Whether the lanes `arriving` end at a signal or stop sign (they get a stop line).
pub(super) fn controlled_arrival(net: &RoadNetwork, arriving: &[usize]) -> bool {
    arriving.first().is_some_and(|&l| {
        net.lanes[l]
            .successors
            .first()
            .is_some_and(|&c| match net.lanes[c].kind {
                LaneKind::Connector { node, approach, .. } => match net.nodes[node].control {
                    Control::Signal(_) => true,
                    Control::Priority { minor_approach } => minor_approach == approach,
                    Control::Free => false,
                },
                LaneKind::Road { .. } => false,
            })
    })
}
