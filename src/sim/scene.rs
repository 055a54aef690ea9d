//! What the sensors see at one instant: the boxes of nearby vehicles (moving at their velocity
//! during the exposure) and clutter, indexed by a uniform 2D grid of their footprints so a ray
//! only tests the boxes in the cells it crosses, plus the ground.

use nalgebra::{Vector2, Vector3};

use super::shape::{vehicle_parts, OrientedBox, VehicleClass};
use super::surface::{Surface, SurfaceRaster};
use super::terrain::Terrain;
use super::traffic::{ActorFrame, VehicleSpec};
use super::world::{StaticKind, World, GLASS_PATH_M};

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    Ground(Surface),
    /// Vehicle number (index in the traffic; 0 is ego).
    Actor(u32),
    Static(StaticKind),
}

/// One box with its optical properties and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    pub shape: OrientedBox,
    /// Velocity in `map` during the exposure [m/s].
    pub velocity: Vector2<f64>,
    pub owner: Owner,
    /// Diffuse LiDAR reflectivity in [0, 1].
    pub reflectivity: f64,
    pub colour_rgb: [u8; 3],
    /// `None` for a solid box. For a box rays can enter (foliage, fences, glass): the mean
    /// distance [m] a ray travels inside before it returns, exponentially distributed; a ray
    /// whose draw takes it out of the far side passes through.
    pub mean_free_path_m: Option<f64>,
}

/// A ray's first hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub range_m: f64,
    /// Outward unit normal in `map`.
    pub normal: Vector3<f64>,
    pub owner: Owner,
    pub reflectivity: f64,
}

const CELL_M: f64 = 4.0;

/// Primitives around a centre, with the ground, ready for ray casting.
#[derive(Debug, Clone)]
pub struct Scene<'w> {
    terrain: &'w Terrain,
    surface: &'w SurfaceRaster,
    primitives: Vec<Primitive>,
    min_m: Vector2<f64>,
    cells_per_side: usize,
    /// CSR lists of primitive indices per cell.
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
}

/// Reflectivity of ground materials (asphalt is dark, paint retro-reflective).
pub fn ground_reflectivity(surface: Surface) -> f64 {
    match surface {
        Surface::Grass => 0.18,
        Surface::Sidewalk => 0.28,
        Surface::Asphalt => 0.09,
        Surface::Marking => 0.65,
    }
}

/// Colour of ground materials.
pub fn ground_colour(surface: Surface) -> [u8; 3] {
    match surface {
        Surface::Grass => [78, 112, 58],
        Surface::Sidewalk => [168, 166, 160],
        Surface::Asphalt => [72, 72, 76],
        Surface::Marking => [232, 232, 226],
    }
}

impl<'w> Scene<'w> {
    /// Primitives of `world`'s clutter and of every vehicle in `frames` (except `skip`, the
    /// sensor's own vehicle) within `radius_m` of `centre`. `span_s` is how long rays are cast
    /// after the frames' instant (the grid covers where moving boxes go meanwhile).
    pub fn build(
        world: &'w World,
        frames: &[ActorFrame],
        specs: &[VehicleSpec],
        skip: Option<usize>,
        centre: Vector2<f64>,
        radius_m: f64,
        span_s: f64,
    ) -> Self {
        let mut prims = Vec::new();
        for part in &world.statics {
            if (part.shape.centre.xy() - centre).norm() > radius_m + part.shape.xy_radius_m() {
                continue;
            }
            let (reflectivity, colour_rgb) = static_look(part.kind, part.object);
            prims.push(Primitive {
                shape: part.shape,
                velocity: Vector2::zeros(),
                owner: Owner::Static(part.kind),
                reflectivity,
                colour_rgb,
                mean_free_path_m: world.mean_free_path_m(part.kind),
            });
        }
        for (i, (f, spec)) in frames.iter().zip(specs).enumerate() {
            if Some(i) == skip
                || (Vector2::new(f.x_m, f.y_m) - centre).norm() > radius_m + spec.size_m.x
            {
                continue;
            }
            prims.extend(vehicle_primitives(world, f, spec, i as u32));
        }
        Self::from_primitives(
            &world.terrain,
            &world.surface,
            prims,
            centre,
            radius_m,
            span_s,
        )
    }

    /// A scene of explicit primitives (hand-built situations).
    pub fn from_primitives(
        terrain: &'w Terrain,
        surface: &'w SurfaceRaster,
        primitives: Vec<Primitive>,
        centre: Vector2<f64>,
        radius_m: f64,
        span_s: f64,
    ) -> Self {
        let cells_per_side = ((2.0 * radius_m) / CELL_M).ceil() as usize + 1;
        let min_m = centre - Vector2::repeat(radius_m);
        let n = cells_per_side;
        let mut ranges = Vec::with_capacity(primitives.len());
        let mut counts = vec![0u32; n * n + 1];
        for p in &primitives {
            let r = p.shape.xy_radius_m() + p.velocity.norm() * span_s;
            let lo = ((p.shape.centre.xy() - Vector2::repeat(r) - min_m) / CELL_M)
                .map(|v| v.floor().clamp(0.0, (n - 1) as f64) as usize);
            let hi = ((p.shape.centre.xy() + Vector2::repeat(r) - min_m) / CELL_M)
                .map(|v| v.floor().clamp(0.0, (n - 1) as f64) as usize);
            for cy in lo.y..=hi.y {
                for cx in lo.x..=hi.x {
                    counts[cy * n + cx + 1] += 1;
                }
            }
            ranges.push((lo, hi));
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; *counts.last().expect("non-empty") as usize];
        for (idx, (lo, hi)) in ranges.into_iter().enumerate() {
            for cy in lo.y..=hi.y {
                for cx in lo.x..=hi.x {
                    let c = cy * n + cx;
                    items[fill[c] as usize] = idx as u32;
                    fill[c] += 1;
                }
            }
        }
        Self {
            terrain,
            surface,
            primitives,
            min_m,
            cells_per_side: n,
            cell_start: counts,
            cell_items: items,
        }
    }

    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    pub fn terrain(&self) -> &Terrain {
        self.terrain
    }

    pub fn surface(&self) -> &SurfaceRaster {
        self.surface
    }

    /// First hit of the unit ray `origin + t·dir` within `max_range_m`, `dt_s` after the
    /// scene's instant (moving boxes are displaced by their velocity times `dt_s`).
    pub fn cast(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
        dt_s: f64,
    ) -> Option<Hit> {
        let mut best_t = max_range_m;
        let mut best: Option<Hit> = None;
        if let Some(t) = self.terrain.ray_hit(origin, dir, max_range_m) {
            let p = origin + dir * t;
            let g = self.terrain.gradient(p.x, p.y);
            let surface = self.surface.at(p.x, p.y);
            best_t = t;
            best = Some(Hit {
                range_m: t,
                normal: Vector3::new(-g.x, -g.y, 1.0).normalize(),
                owner: Owner::Ground(surface),
                reflectivity: ground_reflectivity(surface),
            });
        }
        // 2D DDA over the grid cells along the ray's footprint.
        let n = self.cells_per_side as i64;
        let local = (origin.xy() - self.min_m) / CELL_M;
        let (mut cx, mut cy) = (local.x.floor() as i64, local.y.floor() as i64);
        let d = dir.xy();
        let step = |v: f64| if v > 0.0 { 1 } else { -1 };
        let (sx, sy) = (step(d.x), step(d.y));
        let next_boundary = |c: i64, s: i64, o: f64, dv: f64| {
            if dv.abs() < 1e-12 {
                f64::INFINITY
            } else {
                let edge = if s > 0 { (c + 1) as f64 } else { c as f64 };
                (edge - o) * CELL_M / dv
            }
        };
        let mut t_x = next_boundary(cx, sx, local.x, d.x);
        let mut t_y = next_boundary(cy, sy, local.y, d.y);
        let dt_x = if d.x.abs() < 1e-12 {
            f64::INFINITY
        } else {
            CELL_M / d.x.abs()
        };
        let dt_y = if d.y.abs() < 1e-12 {
            f64::INFINITY
        } else {
            CELL_M / d.y.abs()
        };
        let mut t_enter = 0.0;
        while t_enter <= best_t {
            if cx >= 0 && cy >= 0 && cx < n && cy < n {
                let c = (cy * n + cx) as usize;
                for &k in
                    &self.cell_items[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
                {
                    let p = &self.primitives[k as usize];
                    let shifted = OrientedBox {
                        centre: p.shape.centre + (p.velocity * dt_s).push(0.0),
                        ..p.shape
                    };
                    let hit = match p.mean_free_path_m {
                        None => shifted.ray_hit(origin, dir, best_t),
                        Some(path_m) => {
                            shifted.ray_span(origin, dir).and_then(|(t_in, t_out, _)| {
                                let t = t_in - path_m * ray_uniform(origin, dir, k).ln();
                                // Inside foliage the surface faces every way: the ray sees it head-on.
                                (t < t_out).then_some((t, -dir))
                            })
                        }
                    };
                    if let Some((t, normal)) = hit {
                        if t < best_t {
                            best_t = t;
                            best = Some(Hit {
                                range_m: t,
                                normal,
                                owner: p.owner,
                                reflectivity: p.reflectivity,
                            });
                        }
                    }
                }
            } else if (cx < 0 && sx < 0)
                || (cy < 0 && sy < 0)
                || (cx >= n && sx > 0)
                || (cy >= n && sy > 0)
            {
                break;
            }
            if t_x < t_y {
                t_enter = t_x;
                t_x += dt_x;
                cx += sx;
            } else {
                t_enter = t_y;
                t_y += dt_y;
                cy += sy;
            }
        }
        best
    }
}

/// A uniform draw in (0, 1] fixed by the ray and the primitive it crosses, so a scene casts the
/// same points however often it is cast.
fn ray_uniform(origin: &Vector3<f64>, dir: &Vector3<f64>, primitive: u32) -> f64 {
    let mut h = u64::from(primitive) ^ 0x243F_6A88_85A3_08D3;
    for v in [origin.x, origin.y, origin.z, dir.x, dir.y, dir.z] {
        h = super::noise::mix(h ^ v.to_bits());
    }
    ((h >> 11) as f64 + 1.0) / (1u64 << 53) as f64
}

/// The boxes of vehicle `id` at frame `f`, standing on the ground. With
/// [`World::see_through`] a car's or van's greenhouse is glass rays enter, under a solid
/// 0.1 m roof.
pub fn vehicle_primitives(
    world: &World,
    f: &ActorFrame,
    spec: &VehicleSpec,
    id: u32,
) -> Vec<Primitive> {
    let z = world.ground_z_m(f.x_m, f.y_m);
    let origin = Vector3::new(f.x_m, f.y_m, z);
    let velocity = Vector2::new(f.vx_mps, f.vy_mps);
    let parts = vehicle_parts(spec.class, spec.size_m);
    let glass = matches!(spec.class, VehicleClass::Car | VehicleClass::Van);
    let primitive = |part: &OrientedBox, reflectivity, colour_rgb, mean_free_path_m| Primitive {
        shape: part.placed(&origin, f.yaw_rad),
        velocity,
        owner: Owner::Actor(id),
        reflectivity,
        colour_rgb,
        mean_free_path_m,
    };
    let mut prims = Vec::with_capacity(parts.len() + 1);
    for (k, part) in parts.iter().enumerate() {
        match k {
            0..=3 => prims.push(primitive(part, 0.05, [28, 28, 30], None)),
            5 if glass => {
                let tint = shade(spec.colour_rgb, 0.45);
                if world.see_through {
                    let roof_m = 0.1f64.min(part.half_m.z);
                    let mut pane = *part;
                    pane.half_m.z -= roof_m / 2.0;
                    pane.centre.z -= roof_m / 2.0;
                    let mut roof = *part;
                    roof.half_m.z = roof_m / 2.0;
                    roof.centre.z = part.centre.z + part.half_m.z - roof_m / 2.0;
                    prims.push(primitive(&pane, 0.08, tint, Some(GLASS_PATH_M)));
                    prims.push(primitive(&roof, spec.reflectivity, spec.colour_rgb, None));
                } else {
                    prims.push(primitive(part, 0.08, tint, None));
                }
            }
            _ => prims.push(primitive(part, spec.reflectivity, spec.colour_rgb, None)),
        }
    }
    prims
}

fn shade(c: [u8; 3], k: f64) -> [u8; 3] {
    c.map(|v| (v as f64 * k + 30.0 * (1.0 - k)) as u8)
}

/// Reflectivity and colour of clutter; buildings vary per object.
fn static_look(kind: StaticKind, object: u32) -> (f64, [u8; 3]) {
    const FACADES: [[u8; 3]; 6] = [
        [176, 160, 140],
        [150, 120, 100],
        [200, 196, 186],
        [120, 110, 105],
        [190, 170, 130],
        [140, 150, 160],
    ];
    match kind {
        StaticKind::Building => (0.35, FACADES[object as usize % FACADES.len()]),
        StaticKind::Pole => (0.45, [120, 124, 128]),
        StaticKind::Trunk => (0.22, [90, 65, 45]),
        StaticKind::Foliage => (
            0.2,
            [[55, 100, 45], [70, 115, 50], [45, 85, 40]][object as usize % 3],
        ),
        StaticKind::Barrier => (0.5, [205, 205, 200]),
        StaticKind::Wall => (
            0.3,
            [[170, 160, 150], [130, 120, 115], [185, 180, 170]][object as usize % 3],
        ),
        StaticKind::Fence => (0.35, [110, 115, 110]),
        StaticKind::Bicycle => (0.3, [40, 40, 45]),
    }
}
