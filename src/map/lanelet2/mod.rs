//! Lanelet2 maps (`.osm`, as Autoware ships them), rasterized once into the `road`, `lane` and
//! `elevation` layers of a [`MapRaster`] in the map frame, so a stack's own map feeds the
//! model's map channels (paper §III-A: the BEV input carries the HD map's road and lane
//! rasters) as the simulator's GridMap does.
//!
//! What is read:
//! - **Positions**: a node's `local_x`/`local_y` tags [m] (Autoware's maps carry them) or else
//!   its `lat`/`lon` projected onto the tangent plane at [`Lanelet2Options::origin_deg`]
//!   ([`LocalCartesian`], as Lanelet2's `LocalCartesianProjector`; a map made with a UTM or
//!   MGRS projector must carry local coordinates). z is the `ele` tag.
//! - **`road`** (the drivable area): every lanelet (its left bound, then its right bound
//!   backwards; a bound pointing the other way is turned round, as Lanelet2 does) except those
//!   only for people and bicycles (subtypes in [`NOT_FOR_VEHICLES`]); multipolygon areas of
//!   subtype `parking` or `freespace` (inner rings are holes); Autoware's `intersection_area`
//!   polygons.
//! - **`lane`** (paint): ways of type `line_thin` (0.15 m wide), `line_thick` (0.30 m) and
//!   `stop_line` (0.50 m), or a `width` tag [m]. Subtype `dashed` paints 3 m of every 9 m
//!   from the way's start (Lanelet2 leaves the pattern open; this is the simulator's); doubles
//!   (`solid_solid`, `solid_dashed`, …) paint two lines 0.09 m apart, the first on the way's
//!   left. `virtual`, `road_border`, `curbstone` and the rest are not paint.
//! - **`elevation`**: [`elevation::elevation_layer`] of the points along the drivable area's
//!   bounds; absent when no such point has an `ele`.
//!
//! The layers cover the map's features and 2 m around them, at most 2²⁶ cells each (256 MB:
//! 2 km × 2 km at the default 0.25 m, 8 km × 8 km at 1 m); a larger map is refused with the
//! resolution that would fit.
//!
//! Elements that cannot be used (a lanelet without both bounds, a way naming a node that is
//! not in the file) are skipped and counted in the [`Lanelet2Summary`]; a file with nothing
//! drivable is an error.

mod elevation;
mod fill;
mod osm;
mod projection;

use std::path::Path;

use nalgebra::Vector2;

use self::fill::{ring, Coverage, Edge, Grid};
use self::osm::{OsmDocument, OsmRelation, OsmWay};
use super::raster::{cell_count, positive, RasterLayer, MAX_CELLS};
use super::{MapError, MapRaster};

pub use projection::LocalCartesian;

/// Lanelet subtypes that are no drivable area.
pub const NOT_FOR_VEHICLES: [&str; 5] = [
    "crosswalk",
    "walkway",
    "shared_walkway",
    "stairs",
    "bicycle_lane",
];
/// Multipolygon area subtypes that are drivable.
const DRIVABLE_AREAS: [&str; 2] = ["parking", "freespace"];

/// Files larger than this are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 256 << 20;
/// XML nodes (elements, attributes' text, whitespace) parsed at most: about 2.5 GB of parse
/// tree, reached only by a file near [`MAX_FILE_BYTES`].
const MAX_XML_NODES: u32 = 1 << 25;
/// Space kept around the map's features [m].
const MARGIN_M: f64 = 2.0;
/// Between the two lines of a double line [m] (the simulator's centre line).
const DOUBLE_LINE_GAP_M: f64 = 0.09;
/// Dashed lines: this much paint [m] at the start of every period [m].
const DASH_M: f64 = 3.0;
const DASH_PERIOD_M: f64 = 9.0;
/// Most edge crossings the fill may compute (each polygon's edges times the sample rows it
/// spans, summed, and the steps along the bounds' heights): a few seconds. Bounds a file whose few nodes make a huge amount of work
/// (a way bouncing between two far nodes millions of times).
const MAX_FILL_WORK: f64 = (1u64 << 31) as f64;
/// Skipped elements named in the summary; the rest are only counted.
const SKIPPED_NAMED: usize = 10;

/// How a Lanelet2 file is placed and rasterized.
#[derive(Debug, Clone, PartialEq)]
pub struct Lanelet2Options {
    /// Latitude and longitude [deg] of the map frame's origin, for nodes without
    /// `local_x`/`local_y`.
    pub origin_deg: Option<[f64; 2]>,
    /// Cell side of the road and lane layers [m] (the simulator's map: 0.25).
    pub resolution_m: f64,
    /// The frame the map's coordinates are in.
    pub frame_id: String,
    /// Most cells a layer may have (at most, and by default, 2²⁶); a larger map is refused.
    pub max_cells: u64,
}

impl Default for Lanelet2Options {
    fn default() -> Self {
        Self {
            origin_deg: None,
            resolution_m: 0.25,
            frame_id: "map".into(),
            max_cells: MAX_CELLS,
        }
    }
}

/// What a file held and what of it was used.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Lanelet2Summary {
    /// Drivable lanelets, drivable areas and painted ways rasterized.
    pub lanelets: usize,
    pub areas: usize,
    pub painted_lines: usize,
    /// Elements skipped, and why (the first few).
    pub skipped: usize,
    pub skipped_reasons: Vec<String>,
    /// Extent of the layers [m, map frame]: lower corner and size.
    pub min_m: [f64; 2],
    pub size_m: [f64; 2],
    /// Area of the drivable area and of the paint [m²].
    pub drivable_m2: f64,
    pub paint_m2: f64,
    /// Lowest and highest ground [m], when the points carry `ele`.
    pub elevation_m: Option<[f64; 2]>,
}

/// A map point: position [m] in the map frame and its `ele`, if any.
type MapPoint = (Vector2<f64>, Option<f64>);

/// The document with its nodes placed in the map frame.
struct Placed<'a> {
    doc: &'a OsmDocument,
    plane: Option<LocalCartesian>,
}

impl Placed<'_> {
    fn way(&self, id: i64) -> Result<&OsmWay, String> {
        self.doc
            .ways
            .get(&id)
            .ok_or_else(|| format!("way {id} is not in the file"))
    }

    /// The points of `way`, in order.
    fn points(&self, way: &OsmWay) -> Result<Vec<MapPoint>, Unusable> {
        way.nodes
            .iter()
            .map(|id| {
                let node = self
                    .doc
                    .nodes
                    .get(id)
                    .ok_or_else(|| format!("node {id} is not in the file"))?;
                let xy = match (node.local_xy_m, node.lat_lon_deg, &self.plane) {
                    (Some((x, y)), _, _) => Vector2::new(x, y),
                    (None, Some((lat, lon)), Some(plane)) => plane.forward(lat, lon),
                    (None, Some(_), None) => return Err(Unusable::NoOrigin(*id)),
                    (None, None, _) => return Err(format!("node {id} has no coordinates").into()),
                };
                Ok((xy, node.ele_m))
            })
            .collect()
    }
}

/// Why an element cannot be used.
enum Unusable {
    /// This element alone: it is skipped and counted.
    Skip(String),
    /// A node needs the origin, which is not set: fatal, as every lat/lon node would fail.
    NoOrigin(i64),
}

impl From<String> for Unusable {
    fn from(reason: String) -> Self {
        Unusable::Skip(reason)
    }
}

/// One painted line [m, map frame].
struct PaintLine {
    points: Vec<Vector2<f64>>,
    width_m: f64,
    dashed: bool,
}

impl PaintLine {
    /// The quads that paint it.
    fn quads(&self) -> Vec<Vec<Edge>> {
        if !self.dashed {
            return line_quads(&self.points, self.width_m);
        }
        dashes(&self.points, DASH_M, DASH_PERIOD_M)
            .iter()
            .flat_map(|piece| line_quads(piece, self.width_m))
            .collect()
    }
}

/// The rasterizable content of a file.
#[derive(Default)]
struct Features {
    /// Drivable polygons, each a set of edges filled even-odd.
    drivable: Vec<Vec<Edge>>,
    /// Paint: one entry per painted line (two for a double line).
    paint: Vec<PaintLine>,
    /// Closed rings along the drivable area's bounds whose points carry heights.
    heights: Vec<Vec<MapPoint>>,
    summary: Lanelet2Summary,
}

impl Features {
    /// The value of a usable element; a skipped one is counted (`None`).
    fn usable<T>(
        &mut self,
        element: impl FnOnce() -> String,
        result: Result<T, Unusable>,
    ) -> Result<Option<T>, MapError> {
        match result {
            Ok(value) => Ok(Some(value)),
            Err(Unusable::NoOrigin(node)) => Err(MapError::Lanelet2NoOrigin { node }),
            Err(Unusable::Skip(reason)) => {
                self.summary.skipped += 1;
                if self.summary.skipped_reasons.len() < SKIPPED_NAMED {
                    self.summary
                        .skipped_reasons
                        .push(format!("{}: {reason}", element()));
                }
                Ok(None)
            }
        }
    }

    /// The closed ring `points`, for the heights along it (when any point has one).
    fn add_heights(&mut self, points: &[MapPoint]) {
        if points.iter().any(|(_, z)| z.is_some()) {
            self.heights.push(points.to_vec());
        }
    }

    fn add_drivable_ring(&mut self, points: &[MapPoint]) {
        let xy: Vec<_> = points.iter().map(|(p, _)| *p).collect();
        self.drivable.push(ring(&xy));
        self.add_heights(points);
    }
}

/// The way of `relation` with `role`, exactly one.
fn member(relation: &OsmRelation, role: &str) -> Result<i64, String> {
    let mut ways = relation.ways.iter().filter(|(r, _)| r == role);
    match (ways.next(), ways.next()) {
        (Some((_, id)), None) => Ok(*id),
        (None, _) => Err(format!("no `{role}` way")),
        (Some(_), Some(_)) => Err(format!("more than one `{role}` way")),
    }
}

fn lanelet(placed: &Placed<'_>, relation: &OsmRelation) -> Result<Vec<MapPoint>, Unusable> {
    let left = placed.points(placed.way(member(relation, "left")?)?)?;
    let mut right = placed.points(placed.way(member(relation, "right")?)?)?;
    let (Some(l0), Some(l1), Some(r0), Some(r1)) =
        (left.first(), left.last(), right.first(), right.last())
    else {
        return Err(Unusable::Skip("a bound has no points".into()));
    };
    let same = (l0.0 - r0.0).norm() + (l1.0 - r1.0).norm();
    let crossed = (l0.0 - r1.0).norm() + (l1.0 - r0.0).norm();
    if crossed < same {
        right.reverse();
    }
    Ok(left.into_iter().chain(right.into_iter().rev()).collect())
}

/// The edges of a multipolygon's `outer` and `inner` ways, and their points. Ways that
/// together close their rings are joined as they are; otherwise each way is closed on itself
/// (a polygon way).
fn area(
    placed: &Placed<'_>,
    relation: &OsmRelation,
) -> Result<(Vec<Edge>, Vec<Vec<MapPoint>>), Unusable> {
    let ways: Vec<&OsmWay> = relation
        .ways
        .iter()
        .filter(|(role, _)| role == "outer" || role == "inner")
        .map(|(_, id)| placed.way(*id))
        .collect::<Result<_, _>>()?;
    if ways.is_empty() {
        return Err(Unusable::Skip("no `outer` way".into()));
    }
    let mut ends = std::collections::HashMap::<i64, usize>::new();
    for way in &ways {
        if let (Some(first), Some(last)) = (way.nodes.first(), way.nodes.last()) {
            if first != last {
                *ends.entry(*first).or_default() += 1;
                *ends.entry(*last).or_default() += 1;
            }
        }
    }
    let pieces_close_rings = ends.values().all(|n| n % 2 == 0);
    let (mut edges, mut parts) = (Vec::new(), Vec::new());
    for way in ways {
        let points = placed.points(way)?;
        let xy: Vec<_> = points.iter().map(|(p, _)| *p).collect();
        if pieces_close_rings {
            edges.extend(xy.windows(2).map(|w| (w[0], w[1])));
        } else {
            edges.extend(ring(&xy));
        }
        parts.push(points);
    }
    Ok((edges, parts))
}

/// Offsets `points` by `offset_m` to their left (vertex normals averaged over the adjacent
/// segments).
fn offset_line(points: &[Vector2<f64>], offset_m: f64) -> Vec<Vector2<f64>> {
    if offset_m == 0.0 {
        return points.to_vec();
    }
    let normal = |a: &Vector2<f64>, b: &Vector2<f64>| {
        let d = (b - a).try_normalize(1e-9).unwrap_or_default();
        Vector2::new(-d.y, d.x)
    };
    (0..points.len())
        .map(|i| {
            let before = (i > 0).then(|| normal(&points[i - 1], &points[i]));
            let after = (i + 1 < points.len()).then(|| normal(&points[i], &points[i + 1]));
            let n = match (before, after) {
                (Some(a), Some(b)) => (a + b).try_normalize(1e-9).unwrap_or(a),
                (Some(n), None) | (None, Some(n)) => n,
                (None, None) => Vector2::zeros(),
            };
            points[i] + n * offset_m
        })
        .collect()
}

/// The parts of `points` [m] within `[k·period, k·period + on)` of arc length.
fn dashes(points: &[Vector2<f64>], on_m: f64, period_m: f64) -> Vec<Vec<Vector2<f64>>> {
    let mut out = Vec::new();
    let mut current: Vec<Vector2<f64>> = Vec::new();
    let mut station = 0.0;
    let painted = |s: f64| s.rem_euclid(period_m) < on_m;
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let length = (b - a).norm();
        if length == 0.0 {
            continue;
        }
        let at = |s: f64| a + (b - a) * ((s - station) / length);
        // Walk the segment's dash boundaries.
        let mut s = station;
        let end = station + length;
        while s < end {
            let phase = s.rem_euclid(period_m);
            let next_boundary = s - phase + if phase < on_m { on_m } else { period_m };
            let until = next_boundary.min(end);
            if until <= s {
                break; // beyond f64's resolution at this station: no dash fits
            }
            if painted(s) {
                if current.is_empty() {
                    current.push(at(s));
                }
                current.push(at(until));
            } else if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            s = until;
        }
        station = end;
    }
    if current.len() >= 2 {
        out.push(current);
    }
    out
}

/// Quads painting `points` with a line `width_m` wide; segments reach `width_m / 2` past the
/// inner vertices so bends leave no gaps, and the line ends square at its end points.
fn line_quads(points: &[Vector2<f64>], width_m: f64) -> Vec<Vec<Edge>> {
    let half = width_m / 2.0;
    let last = points.len().saturating_sub(1);
    points
        .windows(2)
        .enumerate()
        .filter_map(|(i, w)| {
            let d = (w[1] - w[0]).try_normalize(1e-9)?;
            let n = Vector2::new(-d.y, d.x) * half;
            let a = w[0] - if i > 0 { d * half } else { Vector2::zeros() };
            let b = w[1]
                + if i + 1 < last {
                    d * half
                } else {
                    Vector2::zeros()
                };
            Some(ring(&[a + n, b + n, b - n, a - n]))
        })
        .collect()
}

/// The paint of a way with `tags`, or `None` when the way is no paint.
fn paint_of(way: &OsmWay) -> Option<(f64, Vec<bool>)> {
    let default_width_m = match way.tags.get("type")? {
        "line_thin" => 0.15,
        "line_thick" => 0.30,
        "stop_line" => 0.50,
        _ => return None,
    };
    let width_m = way
        .tags
        .get("width")
        .and_then(|w| w.trim().parse::<f64>().ok())
        .filter(|w| w.is_finite() && *w > 0.0 && *w <= 2.0)
        .unwrap_or(default_width_m);
    // One entry per line, left first: dashed or not.
    let lines = way
        .tags
        .get("subtype")
        .unwrap_or("solid")
        .split('_')
        .map(|kind| kind == "dashed")
        .take(2)
        .collect();
    Some((width_m, lines))
}

fn features(placed: &Placed<'_>) -> Result<Features, MapError> {
    let mut features = Features::default();
    let doc = placed.doc;
    for relation in &doc.relations {
        let (kind, subtype) = (relation.tags.get("type"), relation.tags.get("subtype"));
        let name = || format!("relation {}", relation.id);
        match kind {
            Some("lanelet") if !subtype.is_some_and(|s| NOT_FOR_VEHICLES.contains(&s)) => {
                if let Some(points) = features.usable(name, lanelet(placed, relation))? {
                    features.add_drivable_ring(&points);
                    features.summary.lanelets += 1;
                }
            }
            Some("multipolygon") if subtype.is_some_and(|s| DRIVABLE_AREAS.contains(&s)) => {
                if let Some((edges, parts)) = features.usable(name, area(placed, relation))? {
                    for part in &parts {
                        features.add_heights(part);
                    }
                    features.drivable.push(edges);
                    features.summary.areas += 1;
                }
            }
            _ => {}
        }
    }
    let mut way_ids: Vec<_> = doc.ways.keys().copied().collect();
    way_ids.sort_unstable();
    for id in way_ids {
        let way = &doc.ways[&id];
        let intersection = way.tags.get("type") == Some("intersection_area");
        let paint = paint_of(way);
        if !intersection && paint.is_none() {
            continue;
        }
        let Some(points) = features.usable(|| format!("way {id}"), placed.points(way))? else {
            continue;
        };
        if intersection {
            features.add_drivable_ring(&points);
            features.summary.areas += 1;
        }
        if let Some((width_m, lines)) = paint {
            let xy: Vec<_> = points.iter().map(|(p, _)| *p).collect();
            let apart_m = if lines.len() == 2 {
                (width_m + DOUBLE_LINE_GAP_M) / 2.0
            } else {
                0.0
            };
            for (k, dashed) in lines.into_iter().enumerate() {
                features.paint.push(PaintLine {
                    points: offset_line(&xy, if k == 0 { apart_m } else { -apart_m }),
                    width_m,
                    dashed,
                });
            }
            features.summary.painted_lines += 1;
        }
    }
    Ok(features)
}

/// The fill's work for the `drivable` polygons and the `paint` at `resolution_m`, in edge crossings: each polygon's edges
/// times the sample rows it spans; each painted segment as a quad of 4 edges (per dash when
/// dashed).
fn fill_work(drivable: &[Vec<Edge>], paint: &[PaintLine], resolution_m: f64) -> f64 {
    let rows_per_m = fill::SUB as f64 / resolution_m;
    let x_span = |xs: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        (hi - lo).max(0.0)
    };
    let drivable: f64 = drivable
        .iter()
        .map(|edges| {
            let span = x_span(&mut edges.iter().flat_map(|(a, b)| [a.x, b.x]));
            (span * rows_per_m + 1.0) * edges.len() as f64
        })
        .sum();
    let paint: f64 = paint
        .iter()
        .flat_map(|line| {
            line.points.windows(2).map(move |w| {
                let quad_rows = ((w[1].x - w[0].x).abs() + line.width_m) * rows_per_m + 1.0;
                let dashes = if line.dashed {
                    (w[1] - w[0]).norm() / DASH_PERIOD_M + 1.0
                } else {
                    1.0
                };
                4.0 * (quad_rows + dashes)
            })
        })
        .sum();
    drivable + paint
}

impl MapRaster {
    /// Reads and rasterizes a Lanelet2 `.osm` file (see the module docs).
    pub fn from_lanelet2_file(
        path: &Path,
        options: &Lanelet2Options,
    ) -> Result<(Self, Lanelet2Summary), MapError> {
        let io = |e: std::io::Error| MapError::Lanelet2Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let bytes = std::fs::metadata(path).map_err(io)?.len();
        if bytes > MAX_FILE_BYTES {
            return Err(MapError::Lanelet2TooLarge {
                path: path.display().to_string(),
                bytes,
                max_bytes: MAX_FILE_BYTES,
            });
        }
        let text = std::fs::read_to_string(path).map_err(io)?;
        Self::from_lanelet2(&text, options)
    }

    /// Rasterizes a Lanelet2 map given as OSM XML text (see the module docs).
    pub fn from_lanelet2(
        text: &str,
        options: &Lanelet2Options,
    ) -> Result<(Self, Lanelet2Summary), MapError> {
        let resolution_m = positive("lanelet2 resolution", options.resolution_m)?;
        let plane = options
            .origin_deg
            .map(|[lat, lon]| {
                LocalCartesian::new(lat, lon).ok_or(MapError::Lanelet2BadOrigin { lat, lon })
            })
            .transpose()?;
        let doc =
            OsmDocument::parse(text, MAX_XML_NODES).map_err(|e| MapError::Lanelet2Syntax(e.0))?;
        let features = features(&Placed { doc: &doc, plane })?;
        let mut summary = features.summary;
        let corners = features
            .drivable
            .iter()
            .flatten()
            .flat_map(|(a, b)| [a, b])
            .chain(features.paint.iter().flat_map(|line| &line.points));
        let (lo, hi) = corners.fold(
            (
                Vector2::repeat(f64::INFINITY),
                Vector2::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        if features.drivable.is_empty() || !(lo.x.is_finite() && hi.x.is_finite()) {
            return Err(MapError::Lanelet2NothingDrivable {
                skipped: summary.skipped,
                first_reasons: summary.skipped_reasons,
            });
        }
        let min_m = lo - Vector2::repeat(MARGIN_M);
        let size_m = hi - lo + Vector2::repeat(2.0 * MARGIN_M);
        let rows = (size_m.x / resolution_m).ceil() as u64;
        let cols = (size_m.y / resolution_m).ceil() as u64;
        let max_cells = options.max_cells.min(MAX_CELLS);
        let too_many = || {
            // The finest resolution that fits, rounded up to 5 cm.
            let fits_m = (size_m.x * size_m.y / max_cells as f64).sqrt();
            MapError::Lanelet2TooManyCells {
                size_m: [size_m.x, size_m.y],
                resolution_m,
                max_cells,
                resolution_that_fits_m: (fits_m / 0.05).ceil() * 0.05,
            }
        };
        if cell_count(rows, cols).map_err(|_| too_many())? as u64 > max_cells {
            return Err(too_many());
        }
        let grid = Grid {
            min_m,
            resolution_m,
            rows: rows as usize,
            cols: cols as usize,
        };
        let mut road = Coverage::new(grid);
        for polygon in &features.drivable {
            road.fill(polygon);
        }
        let work = fill_work(&features.drivable, &features.paint, resolution_m)
            + elevation::walk_work(&features.heights);
        if work > MAX_FILL_WORK {
            return Err(MapError::Lanelet2TooComplex {
                work,
                max_work: MAX_FILL_WORK,
            });
        }
        let mut lane = Coverage::new(grid);
        for line in &features.paint {
            for quad in line.quads() {
                lane.fill(&quad);
            }
        }
        let (road, lane) = (road.into_layer(), lane.into_layer());
        let elevation = elevation::elevation_layer(&features.heights, &grid);
        let area_m2 = |layer: &RasterLayer| {
            layer.values.iter().map(|&v| v as f64).sum::<f64>() * resolution_m * resolution_m
        };
        summary.min_m = [min_m.x, min_m.y];
        summary.size_m = [rows as f64 * resolution_m, cols as f64 * resolution_m];
        summary.drivable_m2 = area_m2(&road);
        summary.paint_m2 = area_m2(&lane);
        summary.elevation_m = elevation.as_ref().map(|layer| {
            let finite = layer.values.iter().filter(|z| z.is_finite());
            let (lo, hi) = finite.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &z| {
                (lo.min(z), hi.max(z))
            });
            [lo as f64, hi as f64]
        });
        let map = MapRaster {
            frame_id: options.frame_id.clone(),
            road: Some(road),
            lane: Some(lane),
            elevation,
        };
        Ok((map, summary))
    }
}

#[cfg(test)]
mod tests;
