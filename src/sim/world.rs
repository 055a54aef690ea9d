//! The static world of a scenario: terrain, road network, ground materials and the clutter off
//! the road (building façades, poles, trees, barriers; with [`WorldConfig::roadside`] also
//! hedges, bushes, low walls and fences) that makes not every LiDAR blob a vehicle.

use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::noise::{sub_rng, Stream};
use super::road::{LaneId, RoadNetwork, SIDEWALK_M};
use super::shape::{footprint, OrientedBox};
use super::surface::{Surface, SurfaceRaster};
use super::terrain::Terrain;

/// What a static part is (it sets its LiDAR reflectivity and camera colour).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StaticKind {
    Building,
    Pole,
    Trunk,
    Foliage,
    Barrier,
    /// Low garden and boundary walls.
    Wall,
    /// Wire and lattice fences.
    Fence,
    /// Parked bicycles' wheels, frames, saddles and handlebars.
    Bicycle,
}

/// One box of static clutter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPart {
    pub kind: StaticKind,
    pub shape: OrientedBox,
    /// Index of the object (building, tree …) it belongs to; colours vary per object.
    pub object: u32,
}

/// What the world holds beyond the roads, buildings, poles, trees and barriers every scenario
/// has. The default is the world of the simulator's splits (their figures stay comparable
/// across weights); training can ask for more of what real streets hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    /// Hedges, bushes, low walls and fences behind the sidewalks, as on KITTI's residential
    /// streets: long, knee- to head-high things at the kerb side that are not parked cars.
    pub roadside: bool,
    /// Rays enter foliage (tree crowns, hedges, bushes), fences and car windows and return
    /// from somewhere inside or pass through, instead of from a solid surface: vegetation
    /// comes out as a scatter of points and cars lose most of their window returns.
    pub see_through: bool,
    /// W-beam guard rails along the kerb of a third of the road sides, as on KITTI's rural
    /// roads: a continuous beam 0.45–0.78 m up on posts every 2 m, open below, that a LiDAR
    /// sees at a car body's height.
    pub guard_rails: bool,
    /// Racks of 3–12 parked bicycles at the back of the sidewalks of two road sides in five,
    /// as outside KITTI's shops and courtyards: car-long rows of thin parts up to 1.04 m.
    pub bicycles: bool,
}

/// Mean free path of a ray in foliage [m]: a crown or hedge returns mostly from its outer
/// half metre, with a few points from deeper in.
const FOLIAGE_PATH_M: f64 = 0.4;
/// Mean free path through a car's glass greenhouse [m]: about half the rays that cross it
/// return (from the interior), the rest pass through.
pub(crate) const GLASS_PATH_M: f64 = 1.5;
/// Mean free path through a wire fence of 0.1 m [m]: a third of the rays return.
const FENCE_PATH_M: f64 = 0.25;

/// Everything that does not move.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub terrain: Terrain,
    pub roads: RoadNetwork,
    pub surface: SurfaceRaster,
    pub statics: Vec<StaticPart>,
    /// Outermost lanes whose shoulder is free for parking (no barrier).
    pub parking_lanes: Vec<LaneId>,
    /// Corners of the world rectangle in `map` [m].
    pub min_m: Vector2<f64>,
    pub max_m: Vector2<f64>,
    /// [`WorldConfig::see_through`]: car windows let rays in too.
    pub see_through: bool,
}

/// Margin of the world rectangle around the outermost nodes [m].
const MARGIN_M: f64 = 60.0;

impl World {
    /// The world of scenario `seed`, as the simulator's splits have it.
    pub fn generate(seed: u64) -> Self {
        Self::generate_with(seed, WorldConfig::default())
    }

    /// The world of scenario `seed` with `config`'s additions. They draw from their own random
    /// stream, so the roads, buildings and trees are those of [`World::generate`].
    pub fn generate_with(seed: u64, config: WorldConfig) -> Self {
        let mut rng = sub_rng(seed, Stream::World, 0);
        let terrain = Terrain::random(&mut rng);
        let roads = RoadNetwork::generate(&mut rng);
        let (mut min_m, mut max_m) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
        for n in &roads.nodes {
            min_m = min_m.inf(&n.position);
            max_m = max_m.sup(&n.position);
        }
        min_m -= Vector2::repeat(MARGIN_M);
        max_m += Vector2::repeat(MARGIN_M);
        let surface = SurfaceRaster::paint(&roads, min_m, max_m);
        let mut world = Self {
            terrain,
            roads,
            surface,
            statics: Vec::new(),
            parking_lanes: Vec::new(),
            min_m,
            max_m,
            see_through: false,
        };
        world.place_clutter(&mut rng);
        if config.roadside {
            world.place_roadside(&mut sub_rng(seed, Stream::World, 1));
        }
        if config.guard_rails {
            world.place_guard_rails(&mut sub_rng(seed, Stream::World, 2));
        }
        if config.bicycles {
            world.place_bicycles(&mut sub_rng(seed, Stream::World, 3));
        }
        world.see_through = config.see_through;
        world
    }

    /// For a part rays can enter (foliage and fences, with [`WorldConfig::see_through`]): the
    /// mean distance a ray travels inside before it returns [m]
    /// ([`super::Primitive::mean_free_path_m`]); `None` for solid ones.
    pub fn mean_free_path_m(&self, kind: StaticKind) -> Option<f64> {
        match kind {
            StaticKind::Foliage if self.see_through => Some(FOLIAGE_PATH_M),
            StaticKind::Fence if self.see_through => Some(FENCE_PATH_M),
            _ => None,
        }
    }

    /// The roads of seed 0 on flat ground without clutter: a controlled backdrop for
    /// hand-built sensor situations.
    pub fn flat_empty() -> Self {
        let mut world = Self::generate(0);
        world.terrain = Terrain::flat();
        world.statics.clear();
        world
    }

    /// Ground elevation under a map point [m].
    pub fn ground_z_m(&self, x_m: f64, y_m: f64) -> f64 {
        self.terrain.elevation_m(x_m, y_m)
    }

    /// A box standing on the ground at `xy` (base sunk 0.3 m so slopes leave no gap).
    fn standing(
        &self,
        xy: Vector2<f64>,
        size_m: Vector3<f64>,
        yaw_rad: f64,
        lift_m: f64,
    ) -> OrientedBox {
        let z0 = self.ground_z_m(xy.x, xy.y) - 0.3 + lift_m;
        let size = if lift_m == 0.0 {
            size_m + Vector3::new(0.0, 0.0, 0.3)
        } else {
            size_m
        };
        OrientedBox {
            centre: Vector3::new(xy.x, xy.y, z0 + size.z / 2.0),
            half_m: size / 2.0,
            yaw_rad,
        }
    }

    /// Adds a part of static object `object`: a box of `kind` standing on the ground at `xy`
    /// ([`Self::standing`]).
    fn add_standing(
        &mut self,
        kind: StaticKind,
        object: u32,
        xy: Vector2<f64>,
        size_m: Vector3<f64>,
        yaw_rad: f64,
        lift_m: f64,
    ) {
        let shape = self.standing(xy, size_m, yaw_rad, lift_m);
        self.statics.push(StaticPart {
            kind,
            shape,
            object,
        });
    }

    /// Whether a footprint stays on materials no better than `allowed` (e.g. off the road).
    fn footprint_clear(&self, corners: &[Vector2<f64>], allowed: Surface) -> bool {
        let centre = corners.iter().sum::<Vector2<f64>>() / corners.len() as f64;
        corners
            .iter()
            .chain([&centre])
            .all(|p| self.surface.at(p.x, p.y) <= allowed)
            && corners.iter().all(|p| {
                p.x > self.min_m.x && p.y > self.min_m.y && p.x < self.max_m.x && p.y < self.max_m.y
            })
    }

    fn place_clutter(&mut self, rng: &mut StdRng) {
        let mut object = 0u32;
        for r in 0..self.roads.roads.len() {
            let road = self.roads.roads[r].clone();
            let half = road.half_width_m();
            for side in [-1.0f64, 1.0] {
                // side −1: right of the centre line, the shoulder of the forward lanes.
                let outer = if side < 0.0 {
                    &road.forward_lanes
                } else {
                    &road.backward_lanes
                };
                let outermost = *outer.last().expect("roads have lanes");
                let barrier = rng.random_bool(0.15);
                if !barrier {
                    self.parking_lanes.push(outermost);
                }
                let buildings = rng.random_bool(0.65);
                let at = |s: f64, lat: f64| {
                    road.centre.point_at(s) + road.centre.left_normal_at(s) * (side * lat)
                };
                let heading = |s: f64| road.centre.heading_at(s);
                let (s_lo, s_hi) = (road.start_m + 4.0, road.end_m - 4.0);
                if barrier {
                    let mut s = s_lo;
                    while s + 3.5 < s_hi {
                        let c = at(s + 1.75, half - 0.4);
                        let size = Vector3::new(3.4, 0.5, 0.8);
                        self.add_standing(
                            StaticKind::Barrier,
                            object,
                            c,
                            size,
                            heading(s + 1.75),
                            0.0,
                        );
                        s += 3.7;
                    }
                    object += 1;
                }
                let mut s = s_lo + rng.random_range(0.0..10.0);
                while s < s_hi {
                    let c = at(s, half + 0.5);
                    let height_m = rng.random_range(5.0..8.0);
                    if self.on_sidewalk(c) {
                        let size = Vector3::new(0.25, 0.25, height_m);
                        self.add_standing(StaticKind::Pole, object, c, size, 0.0, 0.0);
                        object += 1;
                    }
                    s += rng.random_range(25.0..40.0);
                }
                let tree_gap = if buildings { 18.0..30.0 } else { 7.0..14.0 };
                let mut s = s_lo + rng.random_range(0.0..8.0);
                while s < s_hi {
                    let c = at(s, half + SIDEWALK_M - 0.9);
                    let trunk_h = rng.random_range(2.0..3.2);
                    let crown = rng.random_range(2.5..4.5);
                    let crown_h = rng.random_range(2.5..4.0);
                    if self.on_sidewalk(c) {
                        let trunk = Vector3::new(0.35, 0.35, trunk_h);
                        self.add_standing(StaticKind::Trunk, object, c, trunk, 0.0, 0.0);
                        for yaw in [0.0, std::f64::consts::FRAC_PI_4] {
                            let size = Vector3::new(crown, crown, crown_h);
                            let yaw = yaw + heading(s);
                            self.add_standing(StaticKind::Foliage, object, c, size, yaw, trunk_h);
                        }
                        object += 1;
                    }
                    s += rng.random_range(tree_gap.clone());
                }
                if buildings {
                    let mut s = s_lo - 2.0;
                    while s < s_hi {
                        let length = rng.random_range(10.0..30.0);
                        let depth = rng.random_range(8.0..16.0);
                        let setback = rng.random_range(0.5..4.0);
                        let mid = s + length / 2.0;
                        let c = at(mid, half + SIDEWALK_M + setback + depth / 2.0);
                        let yaw = heading(mid);
                        let radius_m = 0.5 * length.hypot(depth);
                        let apart = self.statics.iter().all(|p| {
                            p.kind != StaticKind::Building
                                || (p.shape.centre.xy() - c).norm()
                                    > p.shape.xy_radius_m() + radius_m
                        });
                        if apart
                            && self
                                .footprint_clear(&footprint(c, length, depth, yaw), Surface::Grass)
                        {
                            let size = Vector3::new(length, depth, rng.random_range(5.0..20.0));
                            self.add_standing(StaticKind::Building, object, c, size, yaw, 0.0);
                            object += 1;
                        }
                        s += length + rng.random_range(0.0..6.0);
                    }
                }
            }
        }
    }

    /// Hedges, low walls and fences along the back of the sidewalks, in runs with gaps, and
    /// bushes on the verges beyond ([`WorldConfig::roadside`]).
    fn place_roadside(&mut self, rng: &mut StdRng) {
        let mut object = self.next_object();
        for r in 0..self.roads.roads.len() {
            let road = self.roads.roads[r].clone();
            let half = road.half_width_m();
            for side in [-1.0f64, 1.0] {
                let at = |s: f64, lat: f64| {
                    road.centre.point_at(s) + road.centre.left_normal_at(s) * (side * lat)
                };
                let heading = |s: f64| road.centre.heading_at(s);
                let (s_lo, s_hi) = (road.start_m + 4.0, road.end_m - 4.0);
                let boundary = match rng.random_range(0.0..1.0) {
                    x if x < 0.4 => Some(StaticKind::Foliage),
                    x if x < 0.6 => Some(StaticKind::Wall),
                    x if x < 0.75 => Some(StaticKind::Fence),
                    _ => None,
                };
                if let Some(kind) = boundary {
                    let (depth_m, height_m) = match kind {
                        StaticKind::Foliage => {
                            (rng.random_range(0.6..1.5), rng.random_range(0.8..2.2))
                        }
                        StaticKind::Wall => (0.3, rng.random_range(0.5..1.6)),
                        _ => (0.1, rng.random_range(1.0..2.0)),
                    };
                    let lateral_m = half + SIDEWALK_M + 0.1 + depth_m / 2.0;
                    let mut s = s_lo + rng.random_range(0.0..5.0);
                    while s < s_hi {
                        let length_m = rng.random_range(4.0..24.0f64).min(s_hi - s);
                        // Boxes of at most 4 m follow the road's curve.
                        let pieces = (length_m / 4.0).ceil().max(1.0);
                        let piece_m = length_m / pieces;
                        for i in 0..pieces as usize {
                            let mid = s + (i as f64 + 0.5) * piece_m;
                            let (c, yaw) = (at(mid, lateral_m), heading(mid));
                            let corners = footprint(c, piece_m, depth_m, yaw);
                            if self.footprint_clear(&corners, Surface::Grass) {
                                let size = Vector3::new(piece_m, depth_m, height_m);
                                self.add_standing(kind, object, c, size, yaw, 0.0);
                            }
                        }
                        object += 1;
                        s += length_m + rng.random_range(1.0..10.0);
                    }
                }
                let mut s = s_lo + rng.random_range(0.0..15.0);
                while s < s_hi {
                    let size = Vector3::new(
                        rng.random_range(0.8..3.0),
                        rng.random_range(0.8..2.5),
                        rng.random_range(0.4..1.8),
                    );
                    let c = at(s, half + SIDEWALK_M + rng.random_range(0.5..6.0));
                    let yaw = rng.random_range(0.0..std::f64::consts::PI);
                    if self.footprint_clear(&footprint(c, size.x, size.y, yaw), Surface::Grass) {
                        self.add_standing(StaticKind::Foliage, object, c, size, yaw, 0.0);
                        object += 1;
                    }
                    s += rng.random_range(6.0..30.0);
                }
            }
        }
    }

    /// Guard rails in runs of 30–150 m along a third of the road sides, just off the kerb
    /// ([`WorldConfig::guard_rails`]): 2 m beam pieces following the road's curve, a post at
    /// each piece's start.
    fn place_guard_rails(&mut self, rng: &mut StdRng) {
        const PIECE_M: f64 = 2.0;
        let mut object = self.next_object();
        for r in 0..self.roads.roads.len() {
            let road = self.roads.roads[r].clone();
            let lateral_m = road.half_width_m() + 0.35;
            for side in [-1.0f64, 1.0] {
                if !rng.random_bool(1.0 / 3.0) {
                    continue;
                }
                let at = |s: f64| {
                    road.centre.point_at(s) + road.centre.left_normal_at(s) * (side * lateral_m)
                };
                let heading = |s: f64| road.centre.heading_at(s);
                let (s_lo, s_hi) = (road.start_m + 4.0, road.end_m - 4.0);
                let mut s = s_lo + rng.random_range(0.0..20.0);
                while s + PIECE_M < s_hi {
                    let run_end = (s + rng.random_range(30.0..150.0)).min(s_hi);
                    while s + PIECE_M <= run_end {
                        let mid = s + PIECE_M / 2.0;
                        if self.on_sidewalk(at(s)) && self.on_sidewalk(at(mid)) {
                            let post = Vector3::new(0.15, 0.15, 0.78);
                            let beam = Vector3::new(PIECE_M, 0.3, 0.33);
                            let barrier = StaticKind::Barrier;
                            self.add_standing(barrier, object, at(s), post, heading(s), 0.0);
                            // `standing` lifts from 0.3 m below the ground: 0.45 m up.
                            self.add_standing(barrier, object, at(mid), beam, heading(mid), 0.75);
                        }
                        s += PIECE_M;
                    }
                    object += 1;
                    s += rng.random_range(5.0..40.0);
                }
            }
        }
    }

    /// Bicycle racks ([`WorldConfig::bicycles`]): bicycles 0.7 m apart, square to the road,
    /// their centres 1 m in from the sidewalk's back edge.
    fn place_bicycles(&mut self, rng: &mut StdRng) {
        // (offset along, across the bicycle [m]; size; lift as `standing` takes it).
        const PARTS: [(f64, f64, [f64; 3], f64); 5] = [
            (-0.52, 0.0, [0.68, 0.05, 0.68], 0.3),
            (0.52, 0.0, [0.68, 0.05, 0.68], 0.3),
            (0.0, 0.0, [0.9, 0.05, 0.4], 0.65),
            (0.4, 0.0, [0.08, 0.6, 0.06], 1.28),
            (-0.25, 0.0, [0.25, 0.14, 0.08], 1.15),
        ];
        let mut object = self.next_object();
        for r in 0..self.roads.roads.len() {
            let road = self.roads.roads[r].clone();
            let lateral_m = road.half_width_m() + SIDEWALK_M - 1.0;
            for side in [-1.0f64, 1.0] {
                if !rng.random_bool(0.4) {
                    continue;
                }
                let (s_lo, s_hi) = (road.start_m + 4.0, road.end_m - 4.0);
                let mut s = s_lo + rng.random_range(0.0..20.0);
                while s < s_hi {
                    for _ in 0..rng.random_range(3..=12) {
                        let c = road.centre.point_at(s)
                            + road.centre.left_normal_at(s) * (side * lateral_m);
                        let yaw = road.centre.heading_at(s) + std::f64::consts::FRAC_PI_2;
                        let (cos, sin) = (yaw.cos(), yaw.sin());
                        if s < s_hi
                            && self
                                .footprint_clear(&footprint(c, 1.75, 0.6, yaw), Surface::Sidewalk)
                        {
                            for (along, across, size, lift) in PARTS {
                                let at = c + Vector2::new(
                                    along * cos - across * sin,
                                    along * sin + across * cos,
                                );
                                let size = Vector3::from(size);
                                self.add_standing(StaticKind::Bicycle, object, at, size, yaw, lift);
                            }
                            object += 1;
                        }
                        s += 0.7;
                    }
                    s += rng.random_range(15.0..60.0);
                }
            }
        }
    }

    /// The first object index no static part uses yet (for the parts an option adds).
    fn next_object(&self) -> u32 {
        self.statics.iter().map(|p| p.object + 1).max().unwrap_or(0)
    }

    /// Whether a thin object at `xy` stands off the drivable area (not in another road).
    fn on_sidewalk(&self, xy: Vector2<f64>) -> bool {
        let pad = 0.3;
        [
            Vector2::new(pad, 0.0),
            Vector2::new(-pad, 0.0),
            Vector2::new(0.0, pad),
            Vector2::new(0.0, -pad),
        ]
        .iter()
        .all(|d| !self.surface.at(xy.x + d.x, xy.y + d.y).is_drivable())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts `config` adds to seed 7's world, which must keep the splits' parts as they
    /// are: each of `kind`, off the road, with its bottom and top above the ground [m].
    fn added_parts(config: WorldConfig, kind: StaticKind) -> Vec<(f64, f64)> {
        let plain = World::generate(7);
        let world = World::generate_with(7, config);
        assert_eq!(world.statics[..plain.statics.len()], plain.statics[..]);
        world.statics[plain.statics.len()..]
            .iter()
            .map(|part| {
                assert_eq!(part.kind, kind);
                let c = part.shape.centre;
                assert!(
                    !world.surface.at(c.x, c.y).is_drivable(),
                    "{part:?} on the road"
                );
                let ground = world.ground_z_m(c.x, c.y);
                let half = part.shape.half_m.z;
                (c.z - half - ground, c.z + half - ground)
            })
            .collect()
    }

    #[test]
    fn bicycle_racks_stand_on_the_sidewalks() {
        let config = WorldConfig {
            bicycles: true,
            ..WorldConfig::default()
        };
        let added = added_parts(config, StaticKind::Bicycle);
        assert!(added.len() >= 5 * 50, "{} parts", added.len());
        assert_eq!(added.len() % 5, 0, "five parts a bicycle");
        for (_, top) in added {
            assert!((0.6..=1.05).contains(&top), "a part's top {top} m up");
        }
    }

    #[test]
    fn guard_rails_add_beams_on_posts_beside_the_road() {
        let config = WorldConfig {
            guard_rails: true,
            ..WorldConfig::default()
        };
        let added = added_parts(config, StaticKind::Barrier);
        assert!(added.len() > 100, "{} parts", added.len());
        let (mut beams, mut posts) = (0, 0);
        for (bottom, top) in added {
            assert!((top - 0.78).abs() < 1e-6, "top {top} m");
            if bottom > 0.0 {
                assert!((bottom - 0.45).abs() < 1e-6, "beam from {bottom} m");
                beams += 1;
            } else {
                posts += 1;
            }
        }
        assert_eq!(beams, posts, "a post under each beam piece");
    }

    #[test]
    fn roadside_clutter_adds_to_the_splits_world_and_stays_off_the_road() {
        let plain = World::generate(7);
        let config = WorldConfig {
            roadside: true,
            see_through: true,
            guard_rails: false,
            bicycles: false,
        };
        let world = World::generate_with(7, config);
        assert_eq!(world.roads, plain.roads);
        let kept = plain.statics.len();
        assert!(
            world.statics.len() > kept + 50,
            "{} parts",
            world.statics.len()
        );
        for (mine, theirs) in world.statics.iter().zip(&plain.statics) {
            assert_eq!((mine.kind, mine.shape), (theirs.kind, theirs.shape));
        }
        let added = &world.statics[kept..];
        for kind in [StaticKind::Foliage, StaticKind::Wall, StaticKind::Fence] {
            assert!(added.iter().any(|p| p.kind == kind), "no {kind:?} added");
        }
        for part in added {
            let c = part.shape.centre;
            assert_eq!(world.surface.at(c.x, c.y), Surface::Grass, "{part:?}");
            let top_m = c.z + part.shape.half_m.z - world.ground_z_m(c.x, c.y);
            assert!(
                (0.3..=2.3).contains(&top_m),
                "{:?} {top_m} m high",
                part.kind
            );
        }
        // Rays enter foliage and fences only, and only when asked.
        for part in &world.statics {
            let porous = matches!(part.kind, StaticKind::Foliage | StaticKind::Fence);
            let path = world.mean_free_path_m(part.kind);
            assert_eq!(path.is_some(), porous, "{:?}", part.kind);
        }
        assert!(plain
            .statics
            .iter()
            .all(|p| plain.mean_free_path_m(p.kind).is_none()));
        assert!(world.see_through && !plain.see_through);
    }
}
