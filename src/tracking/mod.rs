//! Multi-object tracking of the network's detections across frames, so that an actor keeps one
//! id while it is seen: what Autoware's planning and prediction key their history by.
//!
//! Tracking-by-detection in the sweeps' fixed frame (`map`, so the ego's own motion does not
//! move the tracks): each track is predicted to the new stamp along the network's own forecast
//! of it (paper §III-D: the waypoints every 0.5 s; constant velocity past them or without one),
//! detections are gated by centre distance and assigned to the predictions by the
//! Kuhn–Munkres algorithm at least total distance. A track is born tentative and confirmed
//! after `birth_hits` matches; it coasts through misses along its prediction, and dies after
//! `max_misses` frames or `max_coast_s` unmatched. Tentative tracks coast too, so an actor the
//! detector finds only every other frame keeps its id; only confirmed ones are published as
//! tracks. Velocity and yaw rate are smoothed finite differences of the matched boxes; class
//! probabilities are the mean over the track's matches, so one frame's doubt between a van and
//! a car does not flip the track's class.
//!
//! The paper has no tracker (its detections are per frame); this is ours, ROS-free: the
//! pipeline runs it on every predicted frame and the evaluation scores it (CLEAR-MOT,
//! [`crate::metrics::tracking`]).

use nalgebra::{Isometry3, Point3, Rotation2, Vector2, Vector3};
use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::boxes::{BevBox, ClassProbabilities, VehicleClass};
use crate::model::ActorForecast;

/// `tracker:` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Largest distance between a track's predicted centre and a detection's [m].
    pub gate_m: f64,
    /// Matches (the first detection included) before a track is confirmed.
    pub birth_hits: u32,
    /// A confirmed track dies after this many consecutive frames without a match.
    pub max_misses: u32,
    /// ... or once it has gone unmatched this long [s], whichever comes first.
    pub max_coast_s: f64,
    /// Detections below this score start no track (they may still continue one).
    pub min_birth_score: f32,
    /// Weight of the newest finite difference in the velocity and yaw-rate estimates, in (0, 1].
    pub velocity_smoothing: f64,
    /// Most live tracks; the lowest-scoring new detections start none beyond it.
    pub max_tracks: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            gate_m: 5.0,
            birth_hits: 2,
            max_misses: 2,
            max_coast_s: 0.25,
            min_birth_score: 0.1,
            velocity_smoothing: 0.5,
            max_tracks: 256,
        }
    }
}

/// A tracker parameter outside its range.
#[derive(Debug, Error, PartialEq)]
#[error("tracker.{key} = {value} is invalid: expected {expected}")]
pub struct InvalidTrackerConfig {
    pub key: &'static str,
    pub value: String,
    pub expected: &'static str,
}

impl TrackerConfig {
    pub fn validate(&self) -> Result<(), InvalidTrackerConfig> {
        let bad = |key, value: &dyn std::fmt::Display, expected| {
            Err(InvalidTrackerConfig {
                key,
                value: value.to_string(),
                expected,
            })
        };
        if !(self.gate_m.is_finite() && self.gate_m > 0.0 && self.gate_m <= 50.0) {
            return bad("gate_m", &self.gate_m, "in (0, 50] m");
        }
        if !(1..=100).contains(&self.birth_hits) {
            return bad("birth_hits", &self.birth_hits, "1 to 100");
        }
        if self.max_misses > 1000 {
            return bad("max_misses", &self.max_misses, "at most 1000");
        }
        if !(self.max_coast_s.is_finite() && (0.0..=60.0).contains(&self.max_coast_s)) {
            return bad("max_coast_s", &self.max_coast_s, "in [0, 60] s");
        }
        if !(0.0..=1.0).contains(&self.min_birth_score) {
            return bad("min_birth_score", &self.min_birth_score, "in [0, 1]");
        }
        if !(self.velocity_smoothing > 0.0 && self.velocity_smoothing <= 1.0) {
            return bad("velocity_smoothing", &self.velocity_smoothing, "in (0, 1]");
        }
        if !(1..=4096).contains(&self.max_tracks) {
            return bad("max_tracks", &self.max_tracks, "1 to 4096");
        }
        Ok(())
    }
}

/// One track as the outputs report it, in `base_link` of the frame it was updated for.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedActor {
    /// Stable while the track lives; never 0, never reused within a run.
    pub track_id: u32,
    /// Matched this frame or coasting on its prediction.
    pub bbox: BevBox,
    /// The last matched detection's score.
    pub score: f32,
    /// The last matched detection's class (the last known one if it had none).
    pub class: Option<VehicleClass>,
    /// The mean class probabilities of its matched detections; `None` without a
    /// classification head.
    pub class_probabilities: Option<ClassProbabilities>,
    /// Velocity in the box's own frame (x along its heading) [m/s].
    pub velocity_mps: [f64; 2],
    /// Rotation rate about +z [rad/s].
    pub yaw_rate_radps: f64,
    /// Matches so far.
    pub hits: u32,
    /// Consecutive frames without a match (0: matched this frame).
    pub misses: u32,
    /// Past `birth_hits`.
    pub confirmed: bool,
}

/// What one frame's update produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackUpdate {
    /// For each of the frame's forecasts, in order: the id of the track it joined or started
    /// (`None`: below `min_birth_score`, or no room for a new track).
    pub detection_tracks: Vec<Option<u32>>,
    /// Every live track after the update (tentative ones included), by id.
    pub tracks: Vec<TrackedActor>,
}

/// A track's state, in the fixed frame.
#[derive(Debug, Clone)]
struct Track {
    id: u32,
    /// Centre [m] and heading [rad] in the fixed frame at `stamp_ns`.
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    length_m: f32,
    width_m: f32,
    score: f32,
    class: Option<VehicleClass>,
    /// Sum of the matched detections' class probabilities, and how many were summed.
    class_sum: Option<([f32; 4], u32)>,
    stamp_ns: i64,
    /// The forecast at `stamp_ns`, in the fixed frame: (seconds after `stamp_ns`, x, y, yaw).
    forecast: Vec<(f64, f64, f64, f64)>,
    /// Smoothed velocity in the fixed frame [m/s] and yaw rate [rad/s]; `None` until estimated.
    velocity: Option<Vector2<f64>>,
    yaw_rate_radps: f64,
    hits: u32,
    misses: u32,
    /// The last time it was matched [ns].
    matched_ns: i64,
}

/// A predicted centre and heading.
#[derive(Debug, Clone, Copy)]
struct Pose2 {
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
}

impl Track {
    /// Where the track is expected at `stamp_ns`: along its forecast, then straight on.
    fn predict(&self, stamp_ns: i64) -> Pose2 {
        let dt_s = (stamp_ns - self.stamp_ns) as f64 * 1e-9;
        let mut previous = (0.0, self.x_m, self.y_m, self.yaw_rad);
        for &next in &self.forecast {
            if next.0 >= dt_s && next.0 > previous.0 {
                let f = (dt_s - previous.0) / (next.0 - previous.0);
                return Pose2 {
                    x_m: previous.1 + f * (next.1 - previous.1),
                    y_m: previous.2 + f * (next.2 - previous.2),
                    yaw_rad: previous.3 + f * wrap(next.3 - previous.3),
                };
            }
            previous = next;
        }
        let velocity = self.velocity.unwrap_or_else(Vector2::zeros);
        let rest_s = dt_s - previous.0;
        Pose2 {
            x_m: previous.1 + velocity.x * rest_s,
            y_m: previous.2 + velocity.y * rest_s,
            yaw_rad: previous.3 + self.yaw_rate_radps * rest_s,
        }
    }

    fn report(&self, base_from_fixed: &Isometry3<f64>, birth_hits: u32) -> TrackedActor {
        let centre = base_from_fixed * Point3::new(self.x_m, self.y_m, 0.0);
        let yaw_rad = wrap(self.yaw_rad + yaw_of(base_from_fixed));
        let velocity = self.velocity.unwrap_or_else(Vector2::zeros);
        let own = Rotation2::new(-self.yaw_rad) * velocity;
        TrackedActor {
            track_id: self.id,
            bbox: BevBox::new(
                centre.x as f32,
                centre.y as f32,
                self.length_m,
                self.width_m,
                yaw_rad as f32,
            ),
            score: self.score,
            class: self.class,
            class_probabilities: self
                .class_sum
                .map(|(sum, n)| ClassProbabilities(sum.map(|p| p / n as f32))),
            velocity_mps: [own.x, own.y],
            yaw_rate_radps: self.yaw_rate_radps,
            hits: self.hits,
            misses: self.misses,
            confirmed: self.hits >= birth_hits,
        }
    }
}

/// A detection moved into the fixed frame.
struct Observation {
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    forecast: Vec<(f64, f64, f64, f64)>,
}

impl Observation {
    fn of(forecast: &ActorForecast, fixed_from_base: &Isometry3<f64>) -> Self {
        let yaw_offset = yaw_of(fixed_from_base);
        let point = |x: f32, y: f32| fixed_from_base * Point3::new(f64::from(x), f64::from(y), 0.0);
        let centre = point(forecast.bbox.x_m, forecast.bbox.y_m);
        Self {
            x_m: centre.x,
            y_m: centre.y,
            yaw_rad: wrap(f64::from(forecast.bbox.yaw_rad) + yaw_offset),
            forecast: forecast
                .waypoints
                .iter()
                .map(|w| {
                    let p = point(w.x_m, w.y_m);
                    (w.time_s, p.x, p.y, wrap(f64::from(w.yaw_rad) + yaw_offset))
                })
                .collect(),
        }
    }
}

/// Tracks across the frames of one drive (see the module docs).
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u32,
    newest_stamp_ns: Option<i64>,
}

/// Assignment costs are whole millimetres; a pair outside the gate costs this.
const OUT_OF_GATE: i64 = 1 << 40;

impl Tracker {
    pub fn new(config: TrackerConfig) -> Result<Self, InvalidTrackerConfig> {
        config.validate()?;
        Ok(Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
            newest_stamp_ns: None,
        })
    }

    /// Forgets every track (a new drive); ids keep counting, so none is reused.
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.newest_stamp_ns = None;
    }

    /// Updates the tracks with one frame's `forecasts` (in `base_link` at `stamp_ns`, whose
    /// pose in the fixed frame is `fixed_from_base`). A stamp not after the previous one (a
    /// looped bag) starts over.
    pub fn update(
        &mut self,
        stamp_ns: i64,
        fixed_from_base: &Isometry3<f64>,
        forecasts: &[ActorForecast],
    ) -> TrackUpdate {
        if self
            .newest_stamp_ns
            .is_some_and(|newest| stamp_ns <= newest)
        {
            self.clear();
        }
        self.newest_stamp_ns = Some(stamp_ns);
        let observations: Vec<Observation> = forecasts
            .iter()
            .map(|f| Observation::of(f, fixed_from_base))
            .collect();
        let predictions: Vec<Pose2> = self.tracks.iter().map(|t| t.predict(stamp_ns)).collect();
        let assignment = self.assign(&predictions, &observations);

        let mut detection_tracks = vec![None; forecasts.len()];
        let mut matched = vec![false; self.tracks.len()];
        for (track_index, detection) in assignment.iter().enumerate() {
            if let Some(d) = *detection {
                matched[track_index] = true;
                detection_tracks[d] = Some(self.tracks[track_index].id);
                self.observe(track_index, stamp_ns, &forecasts[d], &observations[d]);
            }
        }
        for (track, (prediction, was_matched)) in
            self.tracks.iter_mut().zip(predictions.iter().zip(&matched))
        {
            if !was_matched {
                track.misses += 1;
                track.x_m = prediction.x_m;
                track.y_m = prediction.y_m;
                track.yaw_rad = prediction.yaw_rad;
                let dt_s = (stamp_ns - track.stamp_ns) as f64 * 1e-9;
                track.forecast = shifted(&track.forecast, dt_s);
                track.stamp_ns = stamp_ns;
            }
        }
        let config = &self.config;
        self.tracks.retain(|t| {
            t.misses == 0
                || (t.misses <= config.max_misses
                    && (stamp_ns - t.matched_ns) as f64 * 1e-9 <= config.max_coast_s)
        });
        self.start_tracks(stamp_ns, forecasts, &observations, &mut detection_tracks);

        let base_from_fixed = fixed_from_base.inverse();
        TrackUpdate {
            detection_tracks,
            tracks: self
                .tracks
                .iter()
                .map(|t| t.report(&base_from_fixed, self.config.birth_hits))
                .collect(),
        }
    }

    /// For each track, the observation it is matched with (least total distance within the gate).
    fn assign(&self, predictions: &[Pose2], observations: &[Observation]) -> Vec<Option<usize>> {
        let (tracks, detections) = (predictions.len(), observations.len());
        if tracks == 0 || detections == 0 {
            return vec![None; tracks];
        }
        let gate_mm = (self.config.gate_m * 1000.0).round() as i64;
        // One column per detection, then one "unmatched" column per track at the gate's cost:
        // a pair outside the gate is never cheaper than leaving both unmatched.
        let costs = Matrix::from_fn(tracks, detections + tracks, |(t, d)| {
            if d >= detections {
                return gate_mm;
            }
            let (p, o) = (&predictions[t], &observations[d]);
            // A non-finite position (NaN would cast to 0 mm) is never within the gate.
            let distance_m = (o.x_m - p.x_m).hypot(o.y_m - p.y_m);
            let distance_mm = (distance_m * 1000.0).round() as i64;
            if distance_m.is_finite() && distance_mm <= gate_mm {
                distance_mm
            } else {
                OUT_OF_GATE
            }
        });
        let (_, columns) = kuhn_munkres_min(&costs);
        columns
            .into_iter()
            .enumerate()
            .map(|(t, d)| (d < detections && costs[(t, d)] <= gate_mm).then_some(d))
            .collect()
    }

    fn observe(
        &mut self,
        index: usize,
        stamp_ns: i64,
        forecast: &ActorForecast,
        observation: &Observation,
    ) {
        let alpha = self.config.velocity_smoothing;
        let track = &mut self.tracks[index];
        let dt_s = (stamp_ns - track.stamp_ns) as f64 * 1e-9;
        if dt_s > 0.0 {
            let step =
                Vector2::new(observation.x_m - track.x_m, observation.y_m - track.y_m) / dt_s;
            let turn = wrap(observation.yaw_rad - track.yaw_rad) / dt_s;
            track.velocity = Some(match track.velocity {
                Some(v) => v * (1.0 - alpha) + step * alpha,
                None => step,
            });
            track.yaw_rate_radps = track.yaw_rate_radps * (1.0 - alpha) + turn * alpha;
        }
        track.x_m = observation.x_m;
        track.y_m = observation.y_m;
        track.yaw_rad = observation.yaw_rad;
        track.length_m = forecast.bbox.length_m;
        track.width_m = forecast.bbox.width_m;
        track.score = forecast.score;
        track.class = forecast.class.or(track.class);
        track.class_sum = add_probabilities(track.class_sum, forecast.class_probabilities);
        track.forecast = observation.forecast.clone();
        track.stamp_ns = stamp_ns;
        track.matched_ns = stamp_ns;
        track.hits = track.hits.saturating_add(1);
        track.misses = 0;
    }

    /// New tentative tracks for the unmatched detections scoring at least `min_birth_score`,
    /// best first, while there is room.
    fn start_tracks(
        &mut self,
        stamp_ns: i64,
        forecasts: &[ActorForecast],
        observations: &[Observation],
        detection_tracks: &mut [Option<u32>],
    ) {
        let mut unmatched: Vec<usize> = (0..forecasts.len())
            .filter(|&d| {
                detection_tracks[d].is_none()
                    && forecasts[d].score >= self.config.min_birth_score
                    && observations[d].x_m.is_finite()
                    && observations[d].y_m.is_finite()
            })
            .collect();
        unmatched.sort_by(|&a, &b| forecasts[b].score.total_cmp(&forecasts[a].score));
        for d in unmatched {
            if self.tracks.len() >= self.config.max_tracks {
                break;
            }
            let id = self.next_id;
            self.next_id = self.next_id.checked_add(1).unwrap_or(1);
            let (forecast, observation) = (&forecasts[d], &observations[d]);
            // The forecast's first leg is the first estimate of the velocity.
            let velocity = observation.forecast.first().and_then(|&(t, x, y, _)| {
                (t > 0.0).then(|| Vector2::new(x - observation.x_m, y - observation.y_m) / t)
            });
            self.tracks.push(Track {
                id,
                x_m: observation.x_m,
                y_m: observation.y_m,
                yaw_rad: observation.yaw_rad,
                length_m: forecast.bbox.length_m,
                width_m: forecast.bbox.width_m,
                score: forecast.score,
                class: forecast.class,
                class_sum: add_probabilities(None, forecast.class_probabilities),
                stamp_ns,
                forecast: observation.forecast.clone(),
                velocity,
                yaw_rate_radps: 0.0,
                hits: 1,
                misses: 0,
                matched_ns: stamp_ns,
            });
            detection_tracks[d] = Some(id);
        }
    }
}

/// `sum` with one more detection's `probabilities` added (none: unchanged).
fn add_probabilities(
    sum: Option<([f32; 4], u32)>,
    probabilities: Option<ClassProbabilities>,
) -> Option<([f32; 4], u32)> {
    let Some(ClassProbabilities(p)) = probabilities else {
        return sum;
    };
    let (total, n) = sum.unwrap_or(([0.0; 4], 0));
    Some((
        std::array::from_fn(|c| total[c] + p[c]),
        n.saturating_add(1),
    ))
}

/// `forecast` seen from `dt_s` later: the waypoints still ahead, their times reduced.
fn shifted(forecast: &[(f64, f64, f64, f64)], dt_s: f64) -> Vec<(f64, f64, f64, f64)> {
    forecast
        .iter()
        .filter(|w| w.0 > dt_s)
        .map(|&(t, x, y, yaw)| (t - dt_s, x, y, yaw))
        .collect()
}

/// Rotation about +z of `isometry` [rad].
fn yaw_of(isometry: &Isometry3<f64>) -> f64 {
    let forward = isometry.rotation * Vector3::x();
    forward.y.atan2(forward.x)
}

/// `angle` wrapped to (−π, π] [rad].
fn wrap(angle: f64) -> f64 {
    Rotation2::new(angle).angle()
}

#[cfg(test)]
mod tests;
