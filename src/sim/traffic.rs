//! Vehicles on the lane graph: IDM car-following, stop lines at signals and stop signs,
//! gap acceptance at conflict points (yielding), lane changes (a MOBIL-style incentive and
//! safety test), turns, shoulder-parked and double-parked vehicles that later pull out. The ego
//! vehicle (index 0) drives in the same traffic under the same rules.

use std::collections::VecDeque;

use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::idm::Idm;
use super::noise::{gaussian, sub_rng, Stream};
use super::road::{LaneId, LaneKind, Light, Turn, LANE_WIDTH_M, SHOULDER_M, TURN_SPEED_MPS};
use super::shape::VehicleClass;
use super::world::World;

/// Traffic density and mix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrafficConfig {
    /// Moving vehicles per lane-kilometre, drawn per scenario from this range.
    pub density_per_lane_km: (f64, f64),
    /// Probability that a free kerb-side shoulder holds a row of parked cars.
    pub parking_row_probability: f64,
    /// Double-parked vehicles per scenario, drawn from this range.
    pub double_parked: (usize, usize),
    /// How vehicle sizes are drawn.
    pub sizes: VehicleSizes,
}

impl Default for TrafficConfig {
    fn default() -> Self {
        Self {
            density_per_lane_km: (8.0, 30.0),
            parking_row_probability: 0.6,
            double_parked: (1, 4),
            sizes: VehicleSizes::Uniform,
        }
    }
}

/// How a vehicle's length, width and height are drawn for its class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleSizes {
    /// Uniform in [`VehicleClass::size_ranges_m`]: the simulator's own splits (test, val)
    /// keep these, so their figures stay comparable across weights.
    #[default]
    Uniform,
    /// Normal per class around the real datasets' means, wide enough to hold both KITTI's
    /// tight LiDAR boxes (cars 3.9 × 1.6 × 1.5 m) and nuScenes' larger ones (4.6 × 2.0 × 1.7 m),
    /// clamped to the class's plausible extremes ([`VehicleClass::size_statistics_m`]).
    Datasets,
    /// As `Datasets`, but cars normal around KITTI's own label means (3.88 × 1.63 × 1.53 m,
    /// standard deviations 0.43 × 0.10 × 0.14 m): tight LiDAR boxes, as KITTI labels them.
    Kitti,
}

/// What does not change about a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleSpec {
    pub class: VehicleClass,
    /// Bounding box length, width, height [m].
    pub size_m: Vector3<f64>,
    pub colour_rgb: [u8; 3],
    /// Diffuse LiDAR reflectivity of the paint, in [0, 1].
    pub reflectivity: f64,
    pub idm: Idm,
}

/// Whether and how a vehicle is parked.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Driving,
    /// Parked (on the shoulder, or double-parked in the lane) until `leave_s`.
    Parked {
        leave_s: f64,
        in_lane: bool,
    },
}

/// A lateral move toward the lane centre (a lane change or pulling out), progressing with the
/// distance driven so the path has a bounded slope whatever the speed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LateralMove {
    from_m: f64,
    distance_m: f64,
    travelled_m: f64,
}

impl LateralMove {
    fn new(from_m: f64, distance_m: f64) -> Self {
        Self {
            from_m,
            distance_m,
            travelled_m: 0.0,
        }
    }

    fn progress(&self) -> f64 {
        (self.travelled_m / self.distance_m).clamp(0.0, 1.0)
    }

    fn offset_m(&self) -> f64 {
        let u = self.progress();
        self.from_m * (1.0 - u * u * (3.0 - 2.0 * u))
    }

    /// d(offset)/d(distance driven).
    fn slope(&self) -> f64 {
        let u = self.progress();
        -self.from_m * 6.0 * u * (1.0 - u) / self.distance_m
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Vehicle {
    spec: VehicleSpec,
    lane: LaneId,
    s_m: f64,
    speed_mps: f64,
    /// Offset from the lane centre-line, positive left [m].
    lat_m: f64,
    lateral: Option<LateralMove>,
    /// The lane left by a lane change still in progress (the vehicle also blocks it).
    changing_from: Option<LaneId>,
    route: VecDeque<LaneId>,
    mode: Mode,
    /// The connector this vehicle has committed to enter (it no longer stops for the line).
    committed: Option<LaneId>,
    stopped_at_sign: bool,
    last_lane_change_s: f64,
    /// Since when the exit of the next junction has been jammed for this vehicle.
    blocked_since_s: Option<f64>,
    /// Since when this vehicle has been waiting at the line for conflicting traffic.
    waiting_since_s: Option<f64>,
}

/// Whether a vehicle may enter the junction ahead.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Gate {
    Open,
    /// Signal or stop sign.
    Closed,
    /// A conflicting path is in use, or has right of way.
    Yield,
    /// The exit lane is jammed.
    NoRoom,
}

/// The state of one actor at one instant, as recorded for labels and sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActorFrame {
    /// Position of the box centre's footprint [m] and heading [rad] in `map`.
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Velocity of the box centre [m/s] in `map`.
    pub vx_mps: f64,
    pub vy_mps: f64,
    /// The lane it occupies (`None` on the shoulder) and its station there [m].
    pub lane: Option<LaneId>,
    pub s_m: f64,
    pub parked: bool,
}

/// All vehicles; index 0 is the ego vehicle.
#[derive(Debug, Clone)]
pub struct Traffic {
    vehicles: Vec<Vehicle>,
    t_s: f64,
    rng: StdRng,
    /// Per lane: (station, vehicle index) of vehicles blocking it, by station.
    occupancy: Vec<Vec<(f64, usize)>>,
}

/// Look-ahead for leaders and stop lines [m].
const HORIZON_M: f64 = 120.0;
/// Time gap a vehicle yielding needs to the next priority vehicle [s].
const CRITICAL_GAP_S: f64 = 4.5;
/// Wheelbase as a fraction of the body length.
const WHEELBASE_FRACTION: f64 = 0.6;
/// A lane change takes about this long at speed [s].
const LANE_CHANGE_S: f64 = 3.5;
/// Lateral offset of a shoulder-parked vehicle from the outermost lane's centre [m].
const SHOULDER_OFFSET_M: f64 = -(LANE_WIDTH_M + SHOULDER_M) / 2.0;
const DOUBLE_PARKED_OFFSET_M: f64 = -0.9;
/// Half length of the zone around a conflict point that only one vehicle may occupy [m].
const ZONE_M: f64 = 2.0;
/// A driver waits this long at a jammed exit before choosing another [s].
const REROUTE_AFTER_S: f64 = 10.0;

impl Traffic {
    /// Vehicles of scenario `seed` placed on `world`'s lanes, standing still. The simulation
    /// starts at `t_s = 0`; parked vehicles leave at times within `horizon_s`.
    pub fn populate(world: &World, cfg: &TrafficConfig, seed: u64, horizon_s: f64) -> Self {
        let mut rng = sub_rng(seed, Stream::Traffic, 0);
        let net = &world.roads;
        let mut road_lanes: Vec<LaneId> = net
            .road_lanes()
            .filter(|&l| net.lanes[l].centre.length_m() > 50.0)
            .collect();
        if road_lanes.is_empty() {
            road_lanes = net.road_lanes().collect();
        }
        let ego_lane = road_lanes[rng.random_range(0..road_lanes.len())];
        let ego_spec = VehicleSpec {
            class: VehicleClass::Car,
            size_m: Vector3::new(4.5, 1.85, 1.55),
            colour_rgb: [235, 235, 235],
            reflectivity: 0.4,
            idm: Idm {
                speed_factor: 1.0,
                max_accel_mps2: 1.8,
                comfort_decel_mps2: 2.0,
                min_gap_m: 2.0,
                time_headway_s: 1.4,
            },
        };
        let mut vehicles = vec![Vehicle::new(ego_spec, ego_lane, 10.0, 0.0, Mode::Driving)];
        let density = rng.random_range(cfg.density_per_lane_km.0..=cfg.density_per_lane_km.1);
        for lane in net.road_lanes() {
            let len = net.lanes[lane].centre.length_m();
            let mut s = rng.random_range(3.0..15.0);
            while s < len - 8.0 {
                let spec = random_spec(&mut rng, true, cfg.sizes);
                let clear_of_ego = lane != ego_lane || (s - 10.0).abs() > 12.0;
                if clear_of_ego && rng.random_bool((density * 0.01).min(1.0)) {
                    vehicles.push(Vehicle::new(
                        spec,
                        lane,
                        s + spec.size_m.x / 2.0,
                        0.0,
                        Mode::Driving,
                    ));
                    s += spec.size_m.x + rng.random_range(2.5..6.0);
                } else {
                    s += 10.0;
                }
            }
        }
        for &lane in &world.parking_lanes {
            if !rng.random_bool(cfg.parking_row_probability) {
                continue;
            }
            let len = net.lanes[lane].centre.length_m();
            let mut s = rng.random_range(6.0..20.0);
            while s < len - 10.0 {
                let spec = random_spec(&mut rng, false, cfg.sizes);
                if rng.random_bool(0.75) {
                    let leave_s = if rng.random_bool(0.1) {
                        rng.random_range(0.0..horizon_s)
                    } else {
                        f64::INFINITY
                    };
                    let mut v = Vehicle::new(
                        spec,
                        lane,
                        s + spec.size_m.x / 2.0,
                        0.0,
                        Mode::Parked {
                            leave_s,
                            in_lane: false,
                        },
                    );
                    v.lat_m = SHOULDER_OFFSET_M;
                    vehicles.push(v);
                }
                s += spec.size_m.x + rng.random_range(0.8..6.0);
            }
        }
        let outer: Vec<LaneId> = road_lanes
            .iter()
            .copied()
            .filter(|&l| net.is_outermost(l) && l != ego_lane)
            .collect();
        let n_double = rng.random_range(cfg.double_parked.0..=cfg.double_parked.1);
        for _ in 0..n_double.min(outer.len()) {
            let lane = outer[rng.random_range(0..outer.len())];
            let len = net.lanes[lane].centre.length_m();
            let s = rng.random_range(0.3 * len..0.7 * len);
            let spec = random_spec(&mut rng, false, cfg.sizes);
            let gap_ok = vehicles
                .iter()
                .all(|v| v.lane != lane || (v.s_m - s).abs() > spec.size_m.x + 6.0);
            if gap_ok {
                let leave_s = rng.random_range(10.0..90.0);
                let mut v = Vehicle::new(
                    spec,
                    lane,
                    s,
                    0.0,
                    Mode::Parked {
                        leave_s,
                        in_lane: true,
                    },
                );
                v.lat_m = DOUBLE_PARKED_OFFSET_M;
                vehicles.push(v);
            }
        }
        let mut traffic = Self {
            vehicles,
            t_s: 0.0,
            rng,
            occupancy: vec![Vec::new(); net.lanes.len()],
        };
        for i in 0..traffic.vehicles.len() {
            traffic.extend_route(i, world);
        }
        traffic
    }

    /// Number of vehicles, the ego included.
    pub fn vehicle_count(&self) -> usize {
        self.vehicles.len()
    }

    /// The fixed attributes of vehicle `i`.
    pub fn spec(&self, i: usize) -> &VehicleSpec {
        &self.vehicles[i].spec
    }

    /// Where every vehicle is now.
    pub fn frames(&self, world: &World) -> Vec<ActorFrame> {
        (0..self.vehicles.len())
            .map(|i| self.frame(i, world))
            .collect()
    }

    fn frame(&self, i: usize, world: &World) -> ActorFrame {
        let v = &self.vehicles[i];
        let line = &world.roads.lanes[v.lane].centre;
        // Both axles on the path (half a wheelbase either side of the centre): on a curve the
        // body lies along the chord, inside the curve, as a real vehicle's does.
        let half_base = WHEELBASE_FRACTION * v.spec.size_m.x / 2.0;
        let chord = line.point_at(v.s_m + half_base) - line.point_at(v.s_m - half_base);
        let heading = chord.y.atan2(chord.x);
        let normal = Vector2::new(-heading.sin(), heading.cos());
        let mid = (line.point_at(v.s_m + half_base) + line.point_at(v.s_m - half_base)) / 2.0;
        let p: Vector2<f64> = mid + normal * v.lat_m;
        let slope = v.lateral.map_or(0.0, |m| m.slope());
        let along = Vector2::new(heading.cos(), heading.sin()) * v.speed_mps;
        let vel = along + normal * (slope * v.speed_mps);
        let yaw = heading + slope.atan();
        let blocks_lane = !matches!(v.mode, Mode::Parked { in_lane: false, .. });
        ActorFrame {
            x_m: p.x,
            y_m: p.y,
            yaw_rad: yaw,
            vx_mps: vel.x,
            vy_mps: vel.y,
            lane: blocks_lane.then_some(v.lane),
            s_m: v.s_m,
            parked: matches!(v.mode, Mode::Parked { .. }),
        }
    }

    /// Advances every vehicle by `dt_s`.
    pub fn step(&mut self, world: &World, dt_s: f64) {
        self.rebuild_occupancy(world);
        let n = self.vehicles.len();
        let mut accel = vec![0.0; n];
        for (i, a) in accel.iter_mut().enumerate() {
            *a = self.decide(i, world);
        }
        for (i, a) in accel.into_iter().enumerate() {
            self.integrate(i, a, world, dt_s);
        }
        self.t_s += dt_s;
    }

    fn rebuild_occupancy(&mut self, world: &World) {
        for lane in &mut self.occupancy {
            lane.clear();
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            if matches!(v.mode, Mode::Parked { in_lane: false, .. }) && v.lateral.is_none() {
                continue;
            }
            self.occupancy[v.lane].push((v.s_m, i));
            if let Some(from) = v.changing_from {
                if v.lat_m.abs() > 0.25 * LANE_WIDTH_M {
                    let ratio = world.roads.lanes[from].centre.length_m()
                        / world.roads.lanes[v.lane].centre.length_m();
                    self.occupancy[from].push((v.s_m * ratio, i));
                }
            }
        }
        for lane in &mut self.occupancy {
            lane.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
    }

    /// Gap [m] and speed of the first vehicle ahead of vehicle `i` along its route (and, while
    /// it is still mostly in the lane it is leaving, in that lane too).
    fn leader(&self, i: usize, world: &World) -> Option<(f64, f64)> {
        let me = &self.vehicles[i];
        let lanes = &world.roads.lanes;
        let gap_to = |before_m: f64, s: f64, j: usize| {
            (
                before_m + s - (me.spec.size_m.x + self.vehicles[j].spec.size_m.x) / 2.0,
                self.vehicles[j].speed_mps,
            )
        };
        let mut found = None;
        let mut before_m = -me.s_m;
        for (k, &lane) in std::iter::once(&me.lane).chain(me.route.iter()).enumerate() {
            let ahead = self.occupancy[lane]
                .iter()
                .find(|&&(s, j)| j != i && (k > 0 || s > me.s_m || (s == me.s_m && j > i)));
            if let Some(&(s, j)) = ahead {
                found = Some(gap_to(before_m, s, j));
                break;
            }
            before_m += lanes[lane].centre.length_m();
            if before_m > HORIZON_M {
                break;
            }
        }
        if let Some(from) = me
            .changing_from
            .filter(|_| me.lat_m.abs() > 0.25 * LANE_WIDTH_M)
        {
            let s_from = me.s_m * lanes[from].centre.length_m() / lanes[me.lane].centre.length_m();
            let ahead = self.occupancy[from]
                .iter()
                .find(|&&(s, j)| j != i && s > s_from);
            if let Some(&(s, j)) = ahead {
                let g = gap_to(-s_from, s, j);
                if found.is_none_or(|f: (f64, f64)| g.0 < f.0) {
                    found = Some(g);
                }
            }
        }
        found
    }

    /// Desired speed: the lane limit scaled by the driver, and slowed ahead of a turn.
    fn desired_speed(&self, i: usize, world: &World) -> f64 {
        let me = &self.vehicles[i];
        let lanes = &world.roads.lanes;
        let mut v0 = lanes[me.lane].speed_limit_mps * me.spec.idm.speed_factor;
        let mut dist = lanes[me.lane].centre.length_m() - me.s_m;
        for &next in me.route.iter().take(2) {
            if let LaneKind::Connector { turn, .. } = lanes[next].kind {
                if turn != Turn::Straight {
                    let b = me.spec.idm.comfort_decel_mps2;
                    v0 = v0.min((TURN_SPEED_MPS.powi(2) + 2.0 * b * dist.max(0.0)).sqrt());
                }
            }
            dist += lanes[next].centre.length_m();
        }
        v0
    }

    /// The acceleration of vehicle `i` this step; may commit it to its next connector.
    fn decide(&mut self, i: usize, world: &World) -> f64 {
        let t = self.t_s;
        match self.vehicles[i].mode {
            Mode::Parked { leave_s, in_lane } => {
                let distance_m = if in_lane {
                    Some(6.0)
                } else {
                    self.pull_out_distance(i, world)
                };
                if let Some(distance_m) = distance_m.filter(|_| t >= leave_s) {
                    let v = &mut self.vehicles[i];
                    v.mode = Mode::Driving;
                    v.lateral = Some(LateralMove::new(v.lat_m, distance_m));
                }
                return 0.0;
            }
            Mode::Driving => {}
        }
        self.maybe_change_lane(i, world);
        let v0 = self.desired_speed(i, world);
        let me = &self.vehicles[i];
        let (idm, speed, half_length) = (me.spec.idm, me.speed_mps, me.spec.size_m.x / 2.0);
        let mut a = idm.accel_mps2(
            speed,
            v0,
            self.leader(i, world).map(|(gap, vl)| (gap, speed - vl)),
        );
        if let Some(line_m) = self.stop_line(i, world) {
            let gap = line_m - half_length;
            a = a.min(idm.accel_mps2(speed, v0, Some((gap, speed))));
        }
        if let Some(zone_m) = self.occupied_zone_ahead(i, world) {
            a = a.min(idm.accel_mps2(speed, v0, Some((zone_m, speed))));
        }
        a
    }

    /// On a connector: the gap from vehicle `i`'s front to the first conflict zone ahead that
    /// another vehicle occupies.
    fn occupied_zone_ahead(&self, i: usize, world: &World) -> Option<f64> {
        let me = &self.vehicles[i];
        let lane = &world.roads.lanes[me.lane];
        let front = me.s_m + me.spec.size_m.x / 2.0;
        lane.conflicts
            .iter()
            .filter(|c| c.at_m - ZONE_M > front - 0.5)
            .filter(|c| {
                self.occupancy[c.other].iter().any(|&(s, j)| {
                    let half = self.vehicles[j].spec.size_m.x / 2.0;
                    s + half > c.other_at_m - ZONE_M && s - half < c.other_at_m + ZONE_M
                })
            })
            .map(|c| c.at_m - ZONE_M - front)
            .min_by(f64::total_cmp)
    }

    /// Distance from vehicle `i`'s centre to the stop line it must stop at, if any.
    fn stop_line(&mut self, i: usize, world: &World) -> Option<f64> {
        let net = &world.roads;
        let me = &self.vehicles[i];
        if !matches!(net.lanes[me.lane].kind, LaneKind::Road { .. }) || me.committed.is_some() {
            return None;
        }
        let to_end = net.lanes[me.lane].centre.length_m() - me.s_m;
        let front_to_end = to_end - me.spec.size_m.x / 2.0;
        if front_to_end > HORIZON_M * 0.6 {
            return None;
        }
        let connector = *me.route.front()?;
        if net.stop_sign_at_end(me.lane) && front_to_end < 3.5 && me.speed_mps < 0.3 {
            self.vehicles[i].stopped_at_sign = true;
        }
        match self.may_enter(i, connector, front_to_end, world) {
            Gate::Open => {
                let me = &mut self.vehicles[i];
                me.blocked_since_s = None;
                me.waiting_since_s = None;
                if front_to_end < (me.speed_mps * 1.2 + 2.5).max(3.0) {
                    me.committed = Some(connector);
                }
                None
            }
            Gate::Closed => {
                let me = &mut self.vehicles[i];
                me.blocked_since_s = None;
                me.waiting_since_s = None;
                Some(to_end)
            }
            Gate::Yield => {
                let me = &mut self.vehicles[i];
                me.blocked_since_s = None;
                if front_to_end < 6.0 && me.speed_mps < 0.5 {
                    me.waiting_since_s.get_or_insert(self.t_s);
                }
                Some(to_end)
            }
            Gate::NoRoom => {
                // Drivers facing a jammed exit for long take another way out of the junction.
                let since = *self.vehicles[i].blocked_since_s.get_or_insert(self.t_s);
                if self.t_s - since > REROUTE_AFTER_S && front_to_end < 8.0 {
                    let lane = self.vehicles[i].lane;
                    let other = world.roads.lanes[lane]
                        .successors
                        .iter()
                        .copied()
                        .find(|&c| c != connector && self.room_after(i, c, world));
                    if let Some(c) = other {
                        let v = &mut self.vehicles[i];
                        v.route.clear();
                        v.route.push_back(c);
                        v.blocked_since_s = None;
                        self.extend_route(i, world);
                    }
                }
                Some(to_end)
            }
        }
    }

    /// Whether vehicle `i`, `front_to_line_m` before its stop line, may enter `connector`.
    fn may_enter(&self, i: usize, connector: LaneId, front_to_line_m: f64, world: &World) -> Gate {
        let net = &world.roads;
        let me = &self.vehicles[i];
        match net.light_at_end(me.lane, self.t_s) {
            Some(Light::Red) => return Gate::Closed,
            Some(Light::Yellow) => {
                let stopping_m = me.speed_mps.powi(2) / (2.0 * me.spec.idm.comfort_decel_mps2);
                if front_to_line_m > stopping_m + 1.0 {
                    return Gate::Closed;
                }
            }
            _ => {}
        }
        if net.stop_sign_at_end(me.lane) && !me.stopped_at_sign {
            return Gate::Closed;
        }
        for c in &net.lanes[connector].conflicts {
            // A vehicle stopped short of the conflict point (queued toward its exit) is passed.
            let on_it = self.occupancy[c.other].iter().any(|&(s, j)| {
                let o = &self.vehicles[j];
                let not_cleared = s - o.spec.size_m.x / 2.0 < c.other_at_m + ZONE_M;
                not_cleared
                    && (o.speed_mps > 0.5 || s + o.spec.size_m.x / 2.0 > c.other_at_m - ZONE_M)
            });
            let committed = self
                .vehicles
                .iter()
                .any(|v| v.committed == Some(c.other) && v.lane != c.other);
            if on_it || committed {
                return Gate::Yield;
            }
            if self.waiting_turn(i, connector, c.other, world) {
                return Gate::Yield;
            }
            if c.must_yield {
                let LaneKind::Connector { from, .. } = net.lanes[c.other].kind else {
                    continue;
                };
                let from_len = net.lanes[from].centre.length_m();
                let coming = self.occupancy[from].iter().any(|&(s, j)| {
                    let o = &self.vehicles[j];
                    let dist = from_len - s;
                    o.route.front() == Some(&c.other)
                        && o.speed_mps > 1.0
                        && dist / o.speed_mps < CRITICAL_GAP_S
                        && net.light_at_end(from, self.t_s) != Some(Light::Red)
                });
                if coming {
                    return Gate::Yield;
                }
            }
        }
        if self.room_after(i, connector, world) {
            Gate::Open
        } else {
            Gate::NoRoom
        }
    }

    /// Whether the lane after `connector` has room for vehicle `i` behind everyone already on
    /// (or committed to) a connector into it, so that it will not block the junction.
    /// Whether a vehicle waiting at the line for `other` (which conflicts with vehicle `i`'s
    /// `connector`) has waited longer and goes first: first come, first served, so a steady
    /// stream cannot starve a waiting driver (after 20 s even one who must give way gets in).
    fn waiting_turn(&self, i: usize, connector: LaneId, other: LaneId, world: &World) -> bool {
        const FIRST_COME_S: f64 = 2.0;
        const COURTESY_S: f64 = 20.0;
        let net = &world.roads;
        let LaneKind::Connector { from, .. } = net.lanes[other].kind else {
            return false;
        };
        let they_yield = net.lanes[other]
            .conflicts
            .iter()
            .any(|c| c.other == connector && c.must_yield);
        let mine = (self.vehicles[i].waiting_since_s.unwrap_or(self.t_s), i);
        self.occupancy[from].iter().any(|&(_, j)| {
            let o = &self.vehicles[j];
            o.route.front() == Some(&other)
                && o.waiting_since_s.is_some_and(|ws| {
                    let waited = self.t_s - ws;
                    (ws, j) < mine
                        && ((!they_yield && waited > FIRST_COME_S) || waited > COURTESY_S)
                })
        })
    }

    fn room_after(&self, i: usize, connector: LaneId, world: &World) -> bool {
        const SPACING_M: f64 = 2.5;
        let net = &world.roads;
        let exit = net.lanes[connector].successors[0];
        let free_m = self.occupancy[exit]
            .first()
            .map_or(net.lanes[exit].centre.length_m(), |&(s, j)| {
                s - self.vehicles[j].spec.size_m.x / 2.0
            });
        let ahead_m: f64 = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|&(j, v)| {
                j != i && {
                    let into = |l: LaneId| {
                        matches!(net.lanes[l].kind, LaneKind::Connector { .. })
                            && net.lanes[l].successors[0] == exit
                    };
                    into(v.lane) || v.committed.is_some_and(into)
                }
            })
            .map(|(_, v)| v.spec.size_m.x + SPACING_M)
            .sum();
        free_m - ahead_m > self.vehicles[i].spec.size_m.x + SPACING_M
    }

    /// The distance over which shoulder-parked vehicle `i` can pull into its lane (steep
    /// enough to clear the car parked ahead), if it can without cutting anyone off.
    fn pull_out_distance(&self, i: usize, world: &World) -> Option<f64> {
        let me = &self.vehicles[i];
        let len = world.roads.lanes[me.lane].centre.length_m();
        let front = me.s_m + me.spec.size_m.x / 2.0;
        let gap_ahead = self
            .vehicles
            .iter()
            .filter(|o| o.lane == me.lane && matches!(o.mode, Mode::Parked { in_lane: false, .. }))
            .map(|o| o.s_m - o.spec.size_m.x / 2.0 - front)
            .filter(|&g| g > -0.5)
            .fold(f64::INFINITY, f64::min);
        let lane_clear = self.occupancy[me.lane].iter().all(|&(s, j)| {
            let o = &self.vehicles[j];
            s > me.s_m + me.spec.size_m.x + 4.0
                || s < me.s_m - 25.0 - 2.5 * o.speed_mps
                || (s < me.s_m - 8.0 && o.speed_mps < 0.5)
        });
        let distance_m = (gap_ahead / 0.6).clamp(5.0, 12.0);
        (gap_ahead >= 2.5 && lane_clear && me.s_m < len - distance_m - 5.0).then_some(distance_m)
    }

    /// Changes lane when the neighbour lane lets vehicle `i` go clearly faster and the new
    /// follower need not brake hard (MOBIL with politeness 0 and a keep-right bias).
    fn maybe_change_lane(&mut self, i: usize, world: &World) {
        const SAFE_DECEL_MPS2: f64 = 2.5;
        let t = self.t_s;
        let net = &world.roads;
        let me = &self.vehicles[i];
        let phase = (t * 2.0 + i as f64 * 0.37).fract();
        if phase > 0.02
            || me.lateral.is_some()
            || me.committed.is_some()
            || t - me.last_lane_change_s < 6.0
            || !matches!(net.lanes[me.lane].kind, LaneKind::Road { .. })
        {
            return;
        }
        let len = net.lanes[me.lane].centre.length_m();
        if me.s_m < 8.0 || len - me.s_m < lane_change_distance_m(me.speed_mps) + 25.0 {
            return;
        }
        let v0 = self.desired_speed(i, world);
        let idm = me.spec.idm;
        let current = idm.accel_mps2(
            me.speed_mps,
            v0,
            self.leader(i, world).map(|(g, vl)| (g, me.speed_mps - vl)),
        );
        let mut best: Option<(f64, LaneId, f64)> = None;
        for (target, threshold, to_left) in [
            (net.lanes[me.lane].left, 0.8, true),
            (net.lanes[me.lane].right, 0.3, false),
        ] {
            let Some(target) = target else { continue };
            let s_t = me.s_m * net.lanes[target].centre.length_m() / len;
            let occ = &self.occupancy[target];
            let half = me.spec.size_m.x / 2.0;
            let lead = occ.iter().find(|&&(s, j)| s >= s_t && j != i);
            let follow = occ.iter().rev().find(|&&(s, j)| s < s_t && j != i);
            let lead_gap = lead.map(|&(s, j)| {
                (
                    s - s_t - half - self.vehicles[j].spec.size_m.x / 2.0,
                    self.vehicles[j].speed_mps,
                )
            });
            if lead_gap.is_some_and(|(g, _)| g < 3.0) {
                continue;
            }
            if let Some(&(s, j)) = follow {
                let f = &self.vehicles[j];
                let gap = s_t - s - half - f.spec.size_m.x / 2.0;
                if gap < 3.0
                    || f.spec.idm.accel_mps2(
                        f.speed_mps,
                        f.speed_mps.max(5.0),
                        Some((gap, f.speed_mps - me.speed_mps)),
                    ) < -SAFE_DECEL_MPS2
                {
                    continue;
                }
            }
            let after = idm.accel_mps2(
                me.speed_mps,
                v0,
                lead_gap.map(|(g, vl)| (g, me.speed_mps - vl)),
            );
            let gain = after - current;
            if gain > threshold && best.is_none_or(|b| gain > b.0) {
                best = Some((
                    gain,
                    target,
                    if to_left { -LANE_WIDTH_M } else { LANE_WIDTH_M },
                ));
            }
        }
        if let Some((_, target, lat_m)) = best {
            let v = &mut self.vehicles[i];
            v.changing_from = Some(v.lane);
            v.s_m *= net.lanes[target].centre.length_m() / len;
            v.lane = target;
            v.lat_m = lat_m;
            v.lateral = Some(LateralMove::new(lat_m, lane_change_distance_m(v.speed_mps)));
            v.last_lane_change_s = t;
            v.route.clear();
            self.extend_route(i, world);
        }
    }

    fn integrate(&mut self, i: usize, accel_mps2: f64, world: &World, dt_s: f64) {
        let v = &mut self.vehicles[i];
        if matches!(v.mode, Mode::Parked { .. }) {
            return;
        }
        let new_speed = (v.speed_mps + accel_mps2 * dt_s).max(0.0);
        let ds = 0.5 * (v.speed_mps + new_speed) * dt_s;
        v.s_m += ds;
        v.speed_mps = new_speed;
        if let Some(m) = &mut v.lateral {
            m.travelled_m += ds;
            v.lat_m = m.offset_m();
            if m.progress() >= 1.0 {
                v.lateral = None;
                v.changing_from = None;
                v.lat_m = 0.0;
            }
        }
        let mut changed = false;
        while v.s_m > world.roads.lanes[v.lane].centre.length_m() {
            v.s_m -= world.roads.lanes[v.lane].centre.length_m();
            if matches!(world.roads.lanes[v.lane].kind, LaneKind::Connector { .. }) {
                v.committed = None;
            }
            v.lane = v
                .route
                .pop_front()
                .expect("routes are extended past the current lane");
            v.stopped_at_sign = false;
            v.changing_from = None;
            changed = true;
        }
        if changed {
            self.extend_route(i, world);
        }
    }

    /// Extends vehicle `i`'s route to four lanes ahead, choosing straight twice as often as a turn.
    fn extend_route(&mut self, i: usize, world: &World) {
        let lanes = &world.roads.lanes;
        while self.vehicles[i].route.len() < 4 {
            let v = &self.vehicles[i];
            let last = *v.route.back().unwrap_or(&v.lane);
            let succ = &lanes[last].successors;
            let weights: Vec<f64> = succ
                .iter()
                .map(|&s| match lanes[s].kind {
                    LaneKind::Connector {
                        turn: Turn::Straight,
                        ..
                    } => 2.0,
                    _ => 1.0,
                })
                .collect();
            let mut pick = self.rng.random_range(0.0..weights.iter().sum::<f64>());
            let mut chosen = succ[succ.len() - 1];
            for (&s, w) in succ.iter().zip(&weights) {
                if pick < *w {
                    chosen = s;
                    break;
                }
                pick -= w;
            }
            self.vehicles[i].route.push_back(chosen);
        }
    }
}

/// Distance over which a lane change at `speed_mps` is made [m].
fn lane_change_distance_m(speed_mps: f64) -> f64 {
    (speed_mps * LANE_CHANGE_S).max(15.0)
}

impl Vehicle {
    fn new(spec: VehicleSpec, lane: LaneId, s_m: f64, speed_mps: f64, mode: Mode) -> Self {
        Self {
            spec,
            lane,
            s_m,
            speed_mps,
            lat_m: 0.0,
            lateral: None,
            changing_from: None,
            route: VecDeque::new(),
            mode,
            committed: None,
            stopped_at_sign: false,
            last_lane_change_s: f64::NEG_INFINITY,
            blocked_since_s: None,
            waiting_since_s: None,
        }
    }
}

/// (mean, standard deviation, min, max) of a KITTI car's labelled length, width and height [m].
const KITTI_CAR_SIZE_STATISTICS_M: [(f64, f64, f64, f64); 3] = [
    (3.88, 0.43, 2.9, 5.2),
    (1.63, 0.10, 1.40, 1.95),
    (1.53, 0.14, 1.25, 1.90),
];

/// A vehicle of random class (heavy vehicles only where `any_class`), size, paint and driver.
fn random_spec(rng: &mut StdRng, any_class: bool, sizes: VehicleSizes) -> VehicleSpec {
    let u: f64 = rng.random();
    let class = match u {
        _ if !any_class => {
            if u < 0.85 {
                VehicleClass::Car
            } else {
                VehicleClass::Van
            }
        }
        _ if u < 0.70 => VehicleClass::Car,
        _ if u < 0.85 => VehicleClass::Van,
        _ if u < 0.94 => VehicleClass::Truck,
        _ => VehicleClass::Bus,
    };
    let size_m = match sizes {
        VehicleSizes::Uniform => {
            let r = class.size_ranges_m();
            Vector3::new(
                rng.random_range(r[0].0..=r[0].1),
                rng.random_range(r[1].0..=r[1].1),
                rng.random_range(r[2].0..=r[2].1),
            )
        }
        VehicleSizes::Datasets | VehicleSizes::Kitti => {
            let mut draw = |(mean, sd, low, high): (f64, f64, f64, f64)| {
                (mean + sd * gaussian(&mut *rng)).clamp(low, high)
            };
            let [l, w, h] = match (sizes, class) {
                (VehicleSizes::Kitti, VehicleClass::Car) => KITTI_CAR_SIZE_STATISTICS_M,
                _ => class.size_statistics_m(),
            };
            Vector3::new(draw(l), draw(w), draw(h))
        }
    };
    const PAINT: [[u8; 3]; 10] = [
        [230, 230, 228],
        [20, 20, 22],
        [160, 162, 165],
        [95, 97, 100],
        [150, 20, 25],
        [25, 50, 120],
        [30, 70, 45],
        [200, 190, 160],
        [180, 90, 20],
        [90, 20, 40],
    ];
    let colour_rgb = match class {
        VehicleClass::Bus => [[220, 170, 20], [180, 30, 30], [30, 80, 160]][rng.random_range(0..3)],
        VehicleClass::Truck => {
            [[240, 240, 240], [200, 40, 30], [40, 70, 140]][rng.random_range(0..3)]
        }
        _ => PAINT[rng.random_range(0..PAINT.len())],
    };
    let heavy = matches!(class, VehicleClass::Truck | VehicleClass::Bus);
    let idm = Idm {
        speed_factor: rng.random_range(0.85..1.15) * if heavy { 0.9 } else { 1.0 },
        max_accel_mps2: if heavy {
            rng.random_range(0.8..1.3)
        } else {
            rng.random_range(1.3..2.5)
        },
        comfort_decel_mps2: if heavy {
            1.5
        } else {
            rng.random_range(1.8..2.6)
        },
        min_gap_m: rng.random_range(1.5..2.5),
        time_headway_s: rng.random_range(1.0..1.8),
    };
    let reflectivity = 0.12 + 0.4 * (colour_rgb.iter().map(|&c| c as f64).sum::<f64>() / 765.0);
    VehicleSpec {
        class,
        size_m,
        colour_rgb,
        reflectivity,
        idm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::shape::footprint;

    /// Pairs of vehicles whose footprints (shrunk by 0.15 m a side) overlap: separating-axis test.
    fn overlaps(t: &Traffic, frames: &[ActorFrame]) -> Vec<(usize, usize)> {
        let rect = |i: usize| {
            let f = &frames[i];
            let size = t.spec(i).size_m;
            footprint(
                Vector2::new(f.x_m, f.y_m),
                size.x - 0.3,
                size.y - 0.3,
                f.yaw_rad,
            )
        };
        let separated = |a: &[Vector2<f64>; 4], b: &[Vector2<f64>; 4]| {
            [a, b].iter().any(|r| {
                (0..2).any(|k| {
                    let e = r[k + 1] - r[k];
                    let axis = Vector2::new(-e.y, e.x);
                    let pa = a.iter().map(|p| p.dot(&axis));
                    let pb: Vec<f64> = b.iter().map(|p| p.dot(&axis)).collect();
                    let (amin, amax) =
                        pa.fold((f64::MAX, f64::MIN), |m, v| (m.0.min(v), m.1.max(v)));
                    let (bmin, bmax) = pb
                        .iter()
                        .fold((f64::MAX, f64::MIN), |m, &v| (m.0.min(v), m.1.max(v)));
                    amax < bmin || bmax < amin
                })
            })
        };
        let mut out = Vec::new();
        for i in 0..frames.len() {
            for j in i + 1..frames.len() {
                let d = (frames[i].x_m - frames[j].x_m).hypot(frames[i].y_m - frames[j].y_m);
                if d < 14.0 && !separated(&rect(i), &rect(j)) {
                    out.push((i, j));
                }
            }
        }
        out
    }

    #[test]
    fn dataset_sizes_spread_past_the_uniform_ranges_and_stay_in_their_clamps() {
        let world = World::generate(3);
        let car_sizes = |sizes: VehicleSizes| -> Vec<Vector3<f64>> {
            let config = TrafficConfig {
                sizes,
                ..TrafficConfig::default()
            };
            let t = Traffic::populate(&world, &config, 3, 10.0);
            (1..t.vehicles.len())
                .map(|i| t.spec(i))
                .filter(|s| s.class == VehicleClass::Car)
                .map(|s| s.size_m)
                .collect()
        };
        let mean_length =
            |cars: &[Vector3<f64>]| cars.iter().map(|s| s.x).sum::<f64>() / cars.len() as f64;
        let cars = car_sizes(VehicleSizes::Datasets);
        assert!(cars.len() > 50, "{} cars", cars.len());
        let mean = mean_length(&cars);
        assert!((4.05..4.45).contains(&mean), "mean car length {mean:.2} m");
        let [l, w, _] = VehicleClass::Car.size_statistics_m();
        assert!(cars
            .iter()
            .all(|s| (l.2..=l.3).contains(&s.x) && (w.2..=w.3).contains(&s.y)));
        let kitti_sized = cars.iter().filter(|s| s.x < 3.6 && s.y < 1.65).count();
        assert!(kitti_sized > 0, "no car as short and narrow as KITTI's");
        let mean = mean_length(&car_sizes(VehicleSizes::Kitti));
        assert!(
            (3.7..4.05).contains(&mean),
            "mean KITTI car length {mean:.2} m"
        );
    }

    #[test]
    fn traffic_flows_without_collisions_and_shows_every_manoeuvre() {
        for seed in [1u64, 7, 11] {
            let world = World::generate(seed);
            let mut t = Traffic::populate(&world, &TrafficConfig::default(), seed, 200.0);
            let (mut lane_changes, mut stopped_at_signs, mut pulled_out) = (0, 0, 0);
            let (mut moving_sum, mut samples) = (0.0, 0);
            let mut moved_at = vec![0.0f64; t.vehicles.len()];
            let mut longest_wait_s = 0.0f64;
            for step in 0..20_000 {
                let before: Vec<(Option<LaneId>, bool, bool)> = t
                    .vehicles
                    .iter()
                    .map(|v| {
                        (
                            v.changing_from,
                            v.stopped_at_sign,
                            matches!(v.mode, Mode::Parked { .. }),
                        )
                    })
                    .collect();
                t.step(&world, 0.01);
                for (v, moved) in t.vehicles.iter().zip(&mut moved_at) {
                    if v.speed_mps > 0.5 || v.mode != Mode::Driving {
                        *moved = t.t_s;
                    }
                    longest_wait_s = longest_wait_s.max(t.t_s - *moved);
                }
                for (v, (changing, at_sign, parked)) in t.vehicles.iter().zip(before) {
                    lane_changes += (changing.is_none() && v.changing_from.is_some()) as usize;
                    stopped_at_signs += (!at_sign && v.stopped_at_sign) as usize;
                    pulled_out += (parked && v.mode == Mode::Driving) as usize;
                }
                if step % 50 == 0 {
                    let frames = t.frames(&world);
                    let bad = overlaps(&t, &frames);
                    assert!(
                        bad.is_empty(),
                        "seed {seed} t {:.2}: overlapping {bad:?}",
                        t.t_s
                    );
                    for v in t.vehicles.iter().filter(|v| v.mode == Mode::Driving) {
                        moving_sum += v.speed_mps;
                        samples += 1;
                    }
                }
            }
            let mean_speed = moving_sum / samples as f64;
            println!("seed {seed}: mean speed {mean_speed:.1} m/s, {lane_changes} lane changes, {stopped_at_signs} stop-sign stops, {pulled_out} pull-outs, longest wait {longest_wait_s:.0} s");
            assert!(
                longest_wait_s < 120.0,
                "seed {seed}: a vehicle is stuck (deadlock)"
            );
            assert!(
                mean_speed > 2.0,
                "seed {seed}: traffic is gridlocked ({mean_speed:.2} m/s)"
            );
            assert!(
                lane_changes > 0 && stopped_at_signs > 0 && pulled_out > 0,
                "seed {seed}"
            );
        }
    }

    #[test]
    fn vehicles_wait_at_red_lights() {
        let world = World::generate(3);
        let mut t = Traffic::populate(&world, &TrafficConfig::default(), 3, 100.0);
        let mut checked = 0;
        for _ in 0..6_000 {
            t.step(&world, 0.01);
            for v in &t.vehicles {
                if let LaneKind::Connector { from, .. } = world.roads.lanes[v.lane].kind {
                    // Entered during red only if committed before it turned (within the all-red time).
                    if world.roads.light_at_end(from, t.t_s - 2.0) == Some(Light::Red)
                        && world.roads.light_at_end(from, t.t_s) == Some(Light::Red)
                        && v.s_m < 0.5
                    {
                        panic!("vehicle entered a junction on red");
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 0);
    }
}
