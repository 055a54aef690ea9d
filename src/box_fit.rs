//! Detected boxes fitted to the LiDAR returns they cover.
//!
//! The detector regresses each box from one 1.6 m output cell (stride 4 over 0.4 m voxels,
//! paper §III-A), so its edges carry the training set's size prior: on real cars the boxes are
//! half a metre too long, all of it on the side facing the sensor (docs/results.md, *Boxes
//! fitted to the returns*). The faces the sensor sees are measured, though: their returns are the vehicle's
//! extent on that side. Each box's sensor-facing edges are moved onto the returns inside it,
//! as Autoware's shape estimation fits a cluster's L-shape; the far edges, which the sensor
//! cannot see, stay where the network put them. Before that the heading is turned, by a few
//! degrees at most, to where the returns lie closest to two edges. A box with too few returns
//! is left alone.
//!
//! The returns also say how tall the thing in the box stands. A detection the classification
//! head calls a car whose returns rise, without a gap, above any car's roof is a wall, a hedge
//! or a fence more likely than a car: on the real KITTI frames seven in ten confident false
//! positives within 30 m are such (docs/results.md, *Boxes checked against their height*). Its
//! score is scaled down. Returns above a gap (branches over a parked car) do not count.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::boxes::{BevBox, VehicleClass};
use crate::model::ActorForecast;

/// How boxes are fitted to the returns: the node's `box_fit` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxFitConfig {
    /// Fit boxes at all.
    pub enabled: bool,
    /// Returns lower than this above the ground are left out: road, kerbs and low clutter [m].
    pub min_height_m: f32,
    /// Returns higher than this are left out: overhanging branches and signs [m].
    pub max_height_m: f32,
    /// Returns up to this far outside a box count as its own: a face the box falls short of
    /// [m].
    pub margin_m: f32,
    /// Fewer returns than this in a box leave it as it is.
    pub min_returns: usize,
    /// The edge is put at this extreme of the returns (1: the outermost; 2 ignores one stray
    /// return).
    pub edge_rank: usize,
    /// The most an edge moves [m].
    pub max_shift_m: f32,
    /// The heading is searched this far either side of the network's [deg], in 0.5° steps,
    /// for the one that puts the returns closest to two edges (an L); 0 keeps it.
    pub max_turn_deg: f32,
    /// The highest a car's returns stand above the ground [m]; a car-like detection whose
    /// returns rise above it has its score scaled by `too_tall_score_factor`.
    pub car_top_m: f32,
    /// A detection the classification head gives at least this probability of a van, truck
    /// or bus is believed however tall it stands.
    pub tall_class_probability: f32,
    /// What a too-tall car-like detection's score is multiplied by (1 keeps it).
    pub too_tall_score_factor: f32,
}

impl Default for BoxFitConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_height_m: 0.3,
            max_height_m: 2.5,
            margin_m: 0.5,
            min_returns: 20,
            edge_rank: 2,
            max_shift_m: 0.8,
            max_turn_deg: 5.0,
            car_top_m: 2.0,
            tall_class_probability: 0.7,
            too_tall_score_factor: 0.2,
        }
    }
}

/// A box-fit setting out of range.
#[derive(Debug, Error)]
#[error("box_fit: {0}")]
pub struct InvalidBoxFit(String);

impl BoxFitConfig {
    pub fn validate(&self) -> Result<(), InvalidBoxFit> {
        let finite = [
            self.min_height_m,
            self.max_height_m,
            self.margin_m,
            self.max_shift_m,
            self.max_turn_deg,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite || self.min_height_m >= self.max_height_m {
            return Err(InvalidBoxFit(format!(
                "min_height_m {} must be below max_height_m {}, both finite",
                self.min_height_m, self.max_height_m
            )));
        }
        if !(0.0..=2.0).contains(&self.margin_m)
            || !(0.0..=3.0).contains(&self.max_shift_m)
            || !(0.0..=20.0).contains(&self.max_turn_deg)
        {
            return Err(InvalidBoxFit(format!(
                "margin_m {} must be in 0..=2, max_shift_m {} in 0..=3 and max_turn_deg {} in \
                 0..=20",
                self.margin_m, self.max_shift_m, self.max_turn_deg
            )));
        }
        // At or below `min_height_m` every car-like box with returns would read too tall.
        if !(self.car_top_m.is_finite() && self.car_top_m > self.min_height_m) {
            return Err(InvalidBoxFit(format!(
                "car_top_m {} must be finite and above min_height_m {}",
                self.car_top_m, self.min_height_m
            )));
        }
        if !(0.0..=1.0).contains(&self.tall_class_probability)
            || !(0.0..=1.0).contains(&self.too_tall_score_factor)
        {
            return Err(InvalidBoxFit(format!(
                "tall_class_probability {} and too_tall_score_factor {} must be in 0..=1",
                self.tall_class_probability, self.too_tall_score_factor
            )));
        }
        if self.edge_rank == 0 || self.edge_rank > self.min_returns.max(1) {
            return Err(InvalidBoxFit(format!(
                "edge_rank {} must be in 1..=min_returns ({})",
                self.edge_rank, self.min_returns
            )));
        }
        Ok(())
    }
}

/// Side of the buckets the returns are sorted into [m]: a car's box spans a few of them.
const BUCKET_M: f32 = 2.0;
/// Most buckets along each axis (2 km): returns beyond share the outermost ones, so no input
/// sets the buckets' memory (the front end's returns lie within its grid anyway).
const MAX_BUCKETS_PER_AXIS: usize = 1024;

/// Fits every forecast's box to `returns` (`[x, y, height above ground]` [m] in `base_link`:
/// [`crate::frontend::BevFrame::returns`]), seen from a sensor at `sensor_xy_m` (`base_link`
/// [m]); a forecast's waypoints move with its box's centre, and a car-like forecast whose
/// returns stand taller than `config.car_top_m` has its score scaled. Nothing changes when
/// `config.enabled` is false.
pub fn fit_boxes(
    config: &BoxFitConfig,
    returns: &[[f32; 3]],
    sensor_xy_m: [f32; 2],
    forecasts: &mut [ActorForecast],
) {
    if !config.enabled || forecasts.is_empty() {
        return;
    }
    let fitter = BoxFitter::new(config, returns, sensor_xy_m);
    for forecast in forecasts {
        if let Some(fitted) = fitter.fit(&forecast.bbox) {
            let (dx, dy) = (
                fitted.x_m - forecast.bbox.x_m,
                fitted.y_m - forecast.bbox.y_m,
            );
            for waypoint in &mut forecast.waypoints {
                waypoint.x_m += dx;
                waypoint.y_m += dy;
            }
            forecast.bbox = fitted;
        }
        if fitter.too_tall_for_a_car(forecast) {
            forecast.score *= config.too_tall_score_factor;
        }
    }
}

/// Step of the heading search [deg].
const TURN_STEP_DEG: f32 = 0.5;
/// A gap in a box's return heights wider than this [m] ends the thing standing on the ground;
/// returns above it hang over it. Wider than a 64-beam sensor's rows at 10 m (0.07 m), so a
/// wall or a car reads as one; a 32-beam sensor's rows (1.33°) are wider apart beyond about
/// 11 m, where the top then reads low and the check does less.
const STANDING_GAP_M: f32 = 0.25;
/// Distances to an edge below this count as this [m] in the closeness score: range noise.
const CLOSENESS_FLOOR_M: f32 = 0.05;

/// Takes a point [m] to along and across `bbox`, relative to its centre [m]; the heading's
/// sine and cosine are computed once, not per point.
fn box_frame(bbox: &BevBox) -> impl Fn([f32; 2]) -> [f32; 2] {
    let (sin, cos) = bbox.yaw_rad.sin_cos();
    let (x_m, y_m) = (bbox.x_m, bbox.y_m);
    move |p| {
        let (dx, dy) = (p[0] - x_m, p[1] - y_m);
        [cos * dx + sin * dy, -sin * dx + cos * dy]
    }
}

/// `q` [m] in a frame turned by `turn_rad`.
fn rotated(q: [f32; 2], turn_rad: f32) -> [f32; 2] {
    let (sin, cos) = turn_rad.sin_cos();
    [cos * q[0] + sin * q[1], -sin * q[0] + cos * q[1]]
}

/// How close `points` (box-local [m]) lie to two edges of their bounding rectangle in a frame
/// turned by `turn_rad`: the closeness criterion of Zhang et al.'s L-shape fitting (IV 2017).
/// Per axis the side nearer the points in the squared sum is the seen edge; each point scores
/// the inverse of its distance to the nearer of the two seen edges.
fn closeness(points: &[[f32; 2]], turn_rad: f32) -> f32 {
    let turned: Vec<[f32; 2]> = points.iter().map(|&q| rotated(q, turn_rad)).collect();
    let seen_edge = |k: usize| {
        let (lo, hi) = turned.iter().fold((f32::MAX, f32::MIN), |(lo, hi), q| {
            (lo.min(q[k]), hi.max(q[k]))
        });
        let squared = |edge: f32| turned.iter().map(|q| (q[k] - edge).powi(2)).sum::<f32>();
        if squared(hi) < squared(lo) {
            hi
        } else {
            lo
        }
    };
    let edges = [seen_edge(0), seen_edge(1)];
    turned
        .iter()
        .map(|q| {
            let d = (q[0] - edges[0]).abs().min((q[1] - edges[1]).abs());
            1.0 / d.max(CLOSENESS_FLOOR_M)
        })
        .sum()
}

/// The turn within ± `max_turn_deg` [rad] that puts `points` closest to an L. Of turns that
/// score alike (every return within [`CLOSENESS_FLOOR_M`] of an edge) the smallest wins, so the
/// network's heading stands unless the returns tell otherwise.
fn best_turn(points: &[[f32; 2]], max_turn_deg: f32) -> f32 {
    let steps = (max_turn_deg / TURN_STEP_DEG) as i32;
    let mut best = (closeness(points, 0.0), 0.0);
    for step in (1..=steps).flat_map(|s| [-s, s]) {
        let turn = (step as f32 * TURN_STEP_DEG).to_radians();
        let score = closeness(points, turn);
        if score > best.0 {
            best = (score, turn);
        }
    }
    best.1
}

/// The top [m] of what stands on the ground: the lowest of `heights_m` [m] and those above it
/// up to the first gap wider than [`STANDING_GAP_M`].
fn standing_top_m(heights_m: &mut [f32]) -> Option<f32> {
    heights_m.sort_unstable_by(f32::total_cmp);
    let (&lowest, rest) = heights_m.split_first()?;
    let mut top = lowest;
    for &h in rest {
        if h - top > STANDING_GAP_M {
            break;
        }
        top = h;
    }
    Some(top)
}

/// One frame's returns above `min_height_m`, bucketed on the ground plane so a box reads only
/// those near it.
struct BoxFitter<'a> {
    config: &'a BoxFitConfig,
    /// x, y [m] in `base_link` and the height above the ground [m], ordered by bucket.
    points: Vec<[f32; 3]>,
    /// `starts[b]..starts[b + 1]`: bucket `b`'s points.
    starts: Vec<usize>,
    origin_m: [f32; 2],
    sensor_xy_m: [f32; 2],
    rows: usize,
    cols: usize,
}

impl<'a> BoxFitter<'a> {
    fn new(config: &'a BoxFitConfig, returns: &[[f32; 3]], sensor_xy_m: [f32; 2]) -> Self {
        let band: Vec<[f32; 3]> = returns
            .iter()
            .filter(|p| p[2] >= config.min_height_m && p.iter().all(|v| v.is_finite()))
            .copied()
            .collect();
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in &band {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let cells = |k: usize| {
            if band.is_empty() {
                1
            } else {
                (((hi[k] - lo[k]) / BUCKET_M) as usize + 1).min(MAX_BUCKETS_PER_AXIS)
            }
        };
        let (rows, cols) = (cells(0), cells(1));
        let mut fitter = Self {
            config,
            points: Vec::new(),
            starts: vec![0; rows * cols + 1],
            origin_m: lo,
            sensor_xy_m,
            rows,
            cols,
        };
        let buckets: Vec<usize> = band.iter().map(|p| fitter.bucket([p[0], p[1]])).collect();
        for &b in &buckets {
            fitter.starts[b + 1] += 1;
        }
        for b in 0..rows * cols {
            fitter.starts[b + 1] += fitter.starts[b];
        }
        let mut next = fitter.starts.clone();
        fitter.points = vec![[0.0; 3]; band.len()];
        for (p, b) in band.into_iter().zip(buckets) {
            fitter.points[next[b]] = p;
            next[b] += 1;
        }
        fitter
    }

    fn cell(&self, p: [f32; 2]) -> (usize, usize) {
        let index = |k: usize, n: usize| {
            (((p[k] - self.origin_m[k]) / BUCKET_M).max(0.0) as usize).min(n - 1)
        };
        (index(0, self.rows), index(1, self.cols))
    }

    fn bucket(&self, p: [f32; 2]) -> usize {
        let (r, c) = self.cell(p);
        r * self.cols + c
    }

    /// The returns within `grow_m` [m] of `bbox`: along (a) and across (b) the box relative
    /// to its centre [m], and their height [m].
    fn near(&self, bbox: &BevBox, grow_m: f32) -> impl Iterator<Item = ([f32; 2], f32)> + '_ {
        let reach = [0.5 * bbox.length_m + grow_m, 0.5 * bbox.width_m + grow_m];
        let radius = (reach[0] * reach[0] + reach[1] * reach[1]).sqrt();
        let (r0, c0) = self.cell([bbox.x_m - radius, bbox.y_m - radius]);
        let (r1, c1) = self.cell([bbox.x_m + radius, bbox.y_m + radius]);
        let local = box_frame(bbox);
        (r0..=r1)
            .flat_map(move |r| {
                let row = r * self.cols;
                &self.points[self.starts[row + c0]..self.starts[row + c1 + 1]]
            })
            .filter_map(move |p| {
                let q = local([p[0], p[1]]);
                (q[0].abs() <= reach[0] && q[1].abs() <= reach[1]).then_some((q, p[2]))
            })
    }

    /// Whether `forecast` is car-like (a head gives it under `tall_class_probability` of a
    /// van, truck or bus) and what stands in its box rises above `car_top_m`; `false`
    /// without class probabilities or with fewer than `min_returns` returns.
    fn too_tall_for_a_car(&self, forecast: &ActorForecast) -> bool {
        let cfg = self.config;
        let Some(classes) = forecast.class_probabilities else {
            return false;
        };
        if 1.0 - classes.of(VehicleClass::Car) >= cfg.tall_class_probability {
            return false;
        }
        // The fitted edges lie on returns: those within range noise of the box are its own.
        let mut heights: Vec<f32> = self
            .near(&forecast.bbox, CLOSENESS_FLOOR_M)
            .map(|(_, h)| h)
            .collect();
        heights.len() >= cfg.min_returns
            && standing_top_m(&mut heights).is_some_and(|top| top > cfg.car_top_m)
    }

    /// `bbox` turned to the L-shape of the returns it covers and with its sensor-facing edges
    /// on them; `None` when it covers too few or no edge faces the sensor.
    fn fit(&self, bbox: &BevBox) -> Option<BevBox> {
        let cfg = self.config;
        let half = [0.5 * bbox.length_m, 0.5 * bbox.width_m];
        let mut inside: Vec<[f32; 2]> = self
            .near(bbox, cfg.margin_m)
            .filter(|&(_, h)| h <= cfg.max_height_m)
            .map(|(q, _)| q)
            .collect();
        if inside.len() < cfg.min_returns {
            return None;
        }
        let mut sensor = box_frame(bbox)(self.sensor_xy_m);
        let turn = best_turn(&inside, cfg.max_turn_deg);
        if turn != 0.0 {
            for q in inside.iter_mut().chain(std::iter::once(&mut sensor)) {
                *q = rotated(*q, turn);
            }
        }
        let mut fitted = [(0.0f32, half[0]), (0.0f32, half[1])];
        let mut moved = false;
        for k in 0..2 {
            // The face on the sensor's side is seen only from outside the box's slab.
            if sensor[k].abs() <= half[k] {
                continue;
            }
            let side = sensor[k].signum();
            let mut toward: Vec<f32> = inside.iter().map(|q| side * q[k]).collect();
            let rank = cfg.edge_rank.min(toward.len()) - 1;
            let (_, &mut edge, _) = toward.select_nth_unstable_by(rank, |a, b| b.total_cmp(a));
            let edge = edge.clamp(
                (half[k] - cfg.max_shift_m).max(0.0),
                half[k] + cfg.max_shift_m,
            );
            // The far edge stays at −half; the near one moves from +half to `edge`.
            fitted[k] = (side * 0.5 * (edge - half[k]), 0.5 * (edge + half[k]));
            moved = true;
        }
        if !moved {
            return None;
        }
        let [(da, half_l), (db, half_w)] = fitted;
        let (sin, cos) = (bbox.yaw_rad + turn).sin_cos();
        Some(BevBox {
            x_m: bbox.x_m + cos * da - sin * db,
            y_m: bbox.y_m + sin * da + cos * db,
            length_m: 2.0 * half_l,
            width_m: 2.0 * half_w,
            yaw_rad: bbox.yaw_rad + turn,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boxes::ClassProbabilities;
    use crate::model::ForecastWaypoint;

    const SENSOR_AT_ORIGIN: [f32; 2] = [0.0, 0.0];

    /// A car at x ∈ [10, 14] m, y ∈ [−2.8, −1] m, seen from the origin: returns on its rear
    /// face and its left side, 0.5–1.4 m above the ground, and road returns beside it.
    fn car_returns() -> Vec<[f32; 3]> {
        let mut returns = Vec::new();
        for i in 0..20 {
            let t = i as f32 / 19.0;
            for h in [0.5, 0.9, 1.4] {
                returns.push([10.0, -2.8 + 1.8 * t, h]); // rear face
                returns.push([10.0 + 4.0 * t, -1.0, h]); // left side
            }
            returns.push([9.0 + 6.0 * t, -0.8, 0.02]); // road
        }
        returns
    }

    fn forecast(bbox: BevBox) -> ActorForecast {
        ActorForecast {
            bbox,
            score: 0.9,
            class: None,
            class_probabilities: None,
            waypoints: vec![ForecastWaypoint {
                time_s: 1.0,
                x_m: bbox.x_m + 5.0,
                y_m: bbox.y_m,
                yaw_rad: bbox.yaw_rad,
            }],
        }
    }

    /// `detected` as a forecast, fitted with `config` to `returns` seen from `sensor_xy_m`.
    fn fitted(
        config: &BoxFitConfig,
        returns: &[[f32; 3]],
        sensor_xy_m: [f32; 2],
        detected: BevBox,
    ) -> ActorForecast {
        let mut forecasts = [forecast(detected)];
        fit_boxes(config, returns, sensor_xy_m, &mut forecasts);
        let [fit] = forecasts;
        fit
    }

    /// `detected` fitted with the defaults to [`car_returns`] seen from the origin.
    fn fitted_to_car(detected: BevBox) -> ActorForecast {
        fitted(
            &BoxFitConfig::default(),
            &car_returns(),
            SENSOR_AT_ORIGIN,
            detected,
        )
    }

    fn assert_near(got: BevBox, want: BevBox) {
        let close = [
            (got.x_m, want.x_m),
            (got.y_m, want.y_m),
            (got.length_m, want.length_m),
            (got.width_m, want.width_m),
            (got.yaw_rad, want.yaw_rad),
        ]
        .iter()
        .all(|(g, w)| (g - w).abs() < 1e-4);
        assert!(close, "{got:?} != {want:?}");
    }

    #[test]
    fn the_edges_facing_the_sensor_move_onto_the_returns() {
        // 0.5 m too far toward the sensor at the rear and 0.3 m at the left side; the front
        // (x = 14) and right (y = −2.8) edges, which the sensor cannot see, are right.
        let detected = BevBox::new(11.75, -1.75, 4.5, 2.1, 0.0);
        let fit = fitted_to_car(detected);
        assert_near(fit.bbox, BevBox::new(12.0, -1.9, 4.0, 1.8, 0.0));
        let waypoint = &fit.waypoints[0];
        assert!(
            (waypoint.x_m - 17.0).abs() < 1e-4 && (waypoint.y_m + 1.9).abs() < 1e-4,
            "the trajectory moves with the box: {waypoint:?}"
        );
    }

    #[test]
    fn the_fit_is_the_same_in_any_heading() {
        // The same car and box turned by 180°: the box's back is now its +x end.
        let detected = BevBox::new(11.75, -1.75, 4.5, 2.1, std::f32::consts::PI);
        let fit = fitted_to_car(detected);
        assert_near(
            fit.bbox,
            BevBox::new(12.0, -1.9, 4.0, 1.8, std::f32::consts::PI),
        );
    }

    #[test]
    fn a_heading_a_few_degrees_off_turns_to_the_returns_l_shape() {
        let off = 3.0f32.to_radians();
        let detected = BevBox::new(12.0, -1.9, 4.0, 1.8, off);
        let fit = fitted_to_car(detected);
        let turned = fit.bbox;
        // Within one step of the search; the returns at the ends of the 4 m side are then
        // within 3.5 cm of the edge, inside the closeness floor.
        let step = TURN_STEP_DEG.to_radians();
        assert!(turned.yaw_rad.abs() <= step + 1e-4, "{turned:?}");
        let rear = turned.x_m - 0.5 * turned.length_m;
        let left = turned.y_m + 0.5 * turned.width_m;
        assert!(
            (rear - 10.0).abs() < 0.05 && (left + 1.0).abs() < 0.05,
            "the seen edges on the returns: {turned:?}"
        );
        let kept = BoxFitConfig {
            max_turn_deg: 0.0,
            ..BoxFitConfig::default()
        };
        let fit = fitted(&kept, &car_returns(), SENSOR_AT_ORIGIN, detected);
        assert_eq!(fit.bbox.yaw_rad, off);
    }

    #[test]
    fn a_box_falling_short_of_its_returns_grows_to_them() {
        let detected = BevBox::new(12.2, -1.9, 3.6, 1.8, 0.0); // rear at 10.4
        let fit = fitted_to_car(detected);
        assert_near(fit.bbox, BevBox::new(12.0, -1.9, 4.0, 1.8, 0.0));
    }

    #[test]
    fn an_edge_moves_at_most_max_shift() {
        let detected = BevBox::new(11.0, -1.9, 6.0, 1.8, 0.0); // rear 2 m beyond the car's
        let fit = fitted_to_car(detected);
        assert_near(fit.bbox, BevBox::new(11.4, -1.9, 5.2, 1.8, 0.0));
    }

    #[test]
    fn a_box_with_few_returns_or_no_face_toward_the_sensor_is_left_alone() {
        let config = BoxFitConfig::default();
        let road_only: Vec<[f32; 3]> = car_returns().into_iter().filter(|p| p[2] < 0.1).collect();
        let detected = BevBox::new(11.75, -1.75, 4.5, 2.1, 0.0);
        let fit = fitted(&config, &road_only, SENSOR_AT_ORIGIN, detected);
        assert_eq!(fit.bbox, detected, "road returns are below min_height_m");
        // The sensor inside the box's footprint sees none of its faces from outside.
        let around_the_sensor = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0);
        let returns: Vec<[f32; 3]> = (0..40).map(|i| [-2.0 + 0.1 * i as f32, 1.0, 1.0]).collect();
        let fit = fitted(&config, &returns, SENSOR_AT_ORIGIN, around_the_sensor);
        assert_eq!(fit.bbox, around_the_sensor);
        let disabled = BoxFitConfig {
            enabled: false,
            ..config
        };
        let fit = fitted(&disabled, &car_returns(), SENSOR_AT_ORIGIN, detected);
        assert_eq!(fit.bbox, detected);
    }

    #[test]
    fn which_faces_are_seen_depends_on_where_the_sensor_is() {
        // A car beside the ego, x ∈ [0.5, 4.5], y ∈ [2, 3.8]: the returns on its right side
        // start at x = 1 (its back end occluded), and the box is right. An Autoware-style
        // `base_link` on the rear axle has the LiDAR 1.5 m ahead of it, level with the car.
        let returns: Vec<[f32; 3]> = (0..20)
            .flat_map(|i| [0.5, 0.9].map(|h| [1.0 + 3.5 * i as f32 / 19.0, 2.0, h]))
            .collect();
        let detected = BevBox::new(2.5, 2.9, 4.0, 1.8, 0.0);
        let fit = fitted(&BoxFitConfig::default(), &returns, [1.5, 0.0], detected);
        assert_near(fit.bbox, detected);
        // Seen from the origin its back would be a visible face, and the box would shrink.
        let fit = fitted(
            &BoxFitConfig::default(),
            &returns,
            SENSOR_AT_ORIGIN,
            detected,
        );
        assert!(fit.bbox.length_m < 3.6, "{:?}", fit.bbox);
    }

    #[test]
    fn invalid_settings_are_refused() {
        let ok = BoxFitConfig::default();
        assert!(ok.validate().is_ok());
        for bad in [
            BoxFitConfig {
                min_height_m: 3.0,
                ..ok.clone()
            },
            BoxFitConfig {
                margin_m: f32::NAN,
                ..ok.clone()
            },
            BoxFitConfig {
                max_shift_m: -1.0,
                ..ok.clone()
            },
            BoxFitConfig {
                edge_rank: 0,
                ..ok.clone()
            },
            BoxFitConfig {
                max_turn_deg: 30.0,
                ..ok.clone()
            },
            BoxFitConfig {
                too_tall_score_factor: 1.5,
                ..ok.clone()
            },
            BoxFitConfig {
                car_top_m: f32::INFINITY,
                ..ok.clone()
            },
            BoxFitConfig {
                car_top_m: 0.2,
                ..ok.clone()
            },
        ] {
            let error = bad.validate().unwrap_err().to_string();
            assert!(error.starts_with("box_fit: "), "{error}");
        }
        let error = BoxFitConfig {
            car_top_m: f32::NAN,
            ..ok.clone()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(error.contains("car_top_m NaN"), "{error}");
    }

    /// A box at x ∈ [10, 14] m, y ∈ [−2.8, −1] m over the returns of a face along its left
    /// side, every 0.1 m from 0.3 m up to `top_m`.
    fn face_returns(top_m: f32) -> Vec<[f32; 3]> {
        let rows = ((top_m - 0.3) / 0.1).round() as usize + 1;
        (0..rows)
            .flat_map(|row| {
                (0..20).map(move |i| [10.0 + 0.2 * i as f32, -1.05, 0.3 + 0.1 * row as f32])
            })
            .collect()
    }

    /// The score of a box over `returns` that the head gives `classes` (car, van, truck,
    /// bus), or none.
    fn score_over(returns: &[[f32; 3]], classes: Option<[f32; 4]>) -> f32 {
        let mut detected = forecast(BevBox::new(12.0, -1.9, 4.0, 1.8, 0.0));
        detected.class_probabilities = classes.map(ClassProbabilities);
        let mut forecasts = [detected];
        fit_boxes(
            &BoxFitConfig::default(),
            returns,
            SENSOR_AT_ORIGIN,
            &mut forecasts,
        );
        forecasts[0].score
    }

    const A_CAR: Option<[f32; 4]> = Some([0.9, 0.05, 0.05, 0.0]);

    #[test]
    fn a_car_like_box_over_a_wall_is_scored_down() {
        let wall = face_returns(2.4);
        let scaled = 0.9 * BoxFitConfig::default().too_tall_score_factor;
        assert!((score_over(&wall, A_CAR) - scaled).abs() < 1e-6);
        // As tall as a car: kept.
        assert_eq!(score_over(&face_returns(1.6), A_CAR), 0.9);
    }

    #[test]
    fn a_tall_box_the_head_calls_a_van_or_does_not_class_keeps_its_score() {
        let wall = face_returns(2.4);
        assert_eq!(score_over(&wall, Some([0.2, 0.8, 0.0, 0.0])), 0.9);
        assert_eq!(score_over(&wall, None), 0.9);
    }

    #[test]
    fn branches_above_a_gap_do_not_make_a_car_tall() {
        let mut returns = face_returns(1.5);
        returns.extend((0..40).map(|i| [10.0 + 0.1 * i as f32, -1.9, 2.6 + 0.01 * i as f32]));
        assert_eq!(score_over(&returns, A_CAR), 0.9);
        assert_eq!(
            standing_top_m(&mut [1.1, 0.3, 2.0, 0.5, 0.7, 0.9]),
            Some(1.1)
        );
        assert_eq!(standing_top_m(&mut []), None);
    }
}
