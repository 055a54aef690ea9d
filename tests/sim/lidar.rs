//! LiDAR returns lie on the surfaces they hit, and what is hidden gets no points.

use std::ops::RangeInclusive;

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use interaction_transformer::sim::{
    vehicle_parts, LidarConfig, LidarModel, LidarPoint, OrientedBox, Owner, Primitive, Scene,
    SimConfig, Simulator, StaticKind, Surface, VehicleClass, World, WorldConfig,
};

#[test]
fn returns_lie_on_the_ground_vehicles_and_clutter_they_hit() {
    let config = SimConfig {
        seed: 3,
        duration_s: 0.3,
        warmup_s: 10.0,
        ..Default::default()
    };
    let plain = returns_lie_on_what_they_hit(config.clone(), 25_000..=40_000);
    // Hedges, walls and fences added, foliage and car windows entered: every return still
    // lies inside what it hit; cars lose returns through their glass.
    let see_through = returns_lie_on_what_they_hit(
        SimConfig {
            world: WorldConfig {
                roadside: true,
                see_through: true,
                guard_rails: false,
                bicycles: false,
            },
            ..config.clone()
        },
        20_000..=40_000,
    );
    assert!(
        see_through.vehicles < plain.vehicles * 95 / 100,
        "{see_through:?} against {plain:?}"
    );
    // Another beam table on a lower, tilted mount: `base_from_lidar` (what `/tf_static`
    // carries) must hold the tilt, or the ground returns would leave the ground.
    let mut tilted = config;
    tilted.lidar = LidarModel::Vlp16.apply(&tilted.lidar);
    tilted.lidar.mount_xyz_m[2] = 1.55;
    tilted.lidar.mount_rpy_rad = [0.03, -0.04, 0.0];
    returns_lie_on_what_they_hit(tilted, 12_000..=29_000);
}

/// Returns of all sweeps by what they hit.
#[derive(Debug)]
struct ReturnCounts {
    vehicles: usize,
}

fn returns_lie_on_what_they_hit(
    config: SimConfig,
    points_per_sweep: RangeInclusive<usize>,
) -> ReturnCounts {
    let mut sim = Simulator::new(config).unwrap();
    let base_from_lidar = sim.base_from_lidar();
    let (mut ground, mut vehicles, mut clutter, mut sweeps) = (0, 0, 0, 0);
    let mut worst_ground_m = 0.0f64;
    while let Some(tick) = sim.tick() {
        let Some(sweep) = tick.unwrap().sweep else {
            continue;
        };
        sweeps += 1;
        assert!(
            points_per_sweep.contains(&sweep.points.len()),
            "{} points",
            sweep.points.len()
        );
        assert_eq!(sweep.cloud.width as usize, sweep.points.len());
        assert_eq!(
            sweep.cloud.data.len(),
            sweep.points.len() * sweep.cloud.point_step as usize
        );
        for p in &sweep.points {
            let t_ns = sweep.stamp_ns + (p.time_s as f64 * 1e9).round() as i64;
            let map_from_lidar = sim.true_map_from_base(t_ns).unwrap() * base_from_lidar;
            let q = map_from_lidar
                * Point3::new(p.xyz_m[0] as f64, p.xyz_m[1] as f64, p.xyz_m[2] as f64);
            match p.owner {
                Owner::Ground(_) => {
                    let dz = (q.z - sim.world().ground_z_m(q.x, q.y)).abs();
                    worst_ground_m = worst_ground_m.max(dz);
                    assert!(dz < 0.12, "ground return {dz:.3} m off the ground");
                    ground += 1;
                }
                Owner::Actor(id) => {
                    let f = sim.actor_at(id as usize, t_ns).unwrap();
                    let spec = &sim.specs()[id as usize];
                    let origin = Vector3::new(f.x_m, f.y_m, sim.world().ground_z_m(f.x_m, f.y_m));
                    let inside = vehicle_parts(spec.class, spec.size_m)
                        .iter()
                        .any(|part| part.placed(&origin, f.yaw_rad).contains(&q.coords, 0.15));
                    assert!(inside, "return on vehicle {id} lies outside its shape");
                    vehicles += 1;
                }
                Owner::Static(kind) => {
                    let inside = sim
                        .world()
                        .statics
                        .iter()
                        .any(|s| s.kind == kind && s.shape.contains(&q.coords, 0.12));
                    assert!(inside, "return on {kind:?} lies outside every {kind:?}");
                    clutter += 1;
                }
            }
        }
    }
    println!("{sweeps} sweeps: {ground} ground, {vehicles} vehicle, {clutter} clutter returns; worst ground error {worst_ground_m:.3} m");
    assert!(sweeps >= 5 && ground > 0 && vehicles > 0 && clutter > 0);
    ReturnCounts { vehicles }
}

/// A vehicle of `class` and size standing on flat ground at (`x`, `y`) facing +x.
fn vehicle(class: VehicleClass, size: [f64; 3], x: f64, y: f64, id: u32) -> Vec<Primitive> {
    vehicle_parts(class, Vector3::from(size))
        .iter()
        .map(|p| Primitive {
            shape: p.placed(&Vector3::new(x, y, 0.0), 0.0),
            velocity: Vector2::zeros(),
            owner: Owner::Actor(id),
            reflectivity: 0.4,
            colour_rgb: [200, 0, 0],
            mean_free_path_m: None,
        })
        .collect()
}

/// A building façade 2 m deep and 8 m high, `half_width_m` to each side, its front 14 m ahead.
fn facade(half_width_m: f64) -> Primitive {
    Primitive {
        shape: OrientedBox {
            centre: Vector3::new(15.0, 0.0, 4.0),
            half_m: Vector3::new(1.0, half_width_m, 4.0),
            yaw_rad: 0.0,
        },
        velocity: Vector2::zeros(),
        owner: Owner::Static(StaticKind::Building),
        reflectivity: 0.35,
        colour_rgb: [150, 150, 150],
        mean_free_path_m: None,
    }
}

/// One sweep of the default LiDAR, 1.84 m above the origin, over `prims` in `world`.
fn scan(world: &World, prims: Vec<Primitive>) -> Vec<LidarPoint> {
    let scene = Scene::from_primitives(
        &world.terrain,
        &world.surface,
        prims,
        Vector2::zeros(),
        90.0,
        0.1,
    );
    let pose = Isometry3::translation(0.0, 0.0, 1.84);
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(1);
    LidarConfig::default().scan(&scene, |_| pose, &mut rng)
}

fn returns_on(world: &World, prims: Vec<Primitive>, id: u32) -> (usize, usize) {
    let points = scan(world, prims);
    (
        points
            .iter()
            .filter(|p| p.owner == Owner::Actor(id))
            .count(),
        points.len(),
    )
}

#[test]
fn vehicles_hidden_behind_a_bus_or_a_wall_get_no_returns() {
    let world = World::flat_empty();
    let car = |x: f64, y: f64| vehicle(VehicleClass::Car, [4.5, 1.8, 1.5], x, y, 2);
    // In the open, the car at 20 m is well sampled: the test can fail.
    let (open, total) = returns_on(&world, car(20.0, 0.0), 2);
    assert!(open > 40, "unoccluded car got {open} returns");
    assert!(total > 20_000, "ground returns everywhere: {total}");
    // Fully behind a 12 m city bus.
    let mut prims = vehicle(VehicleClass::Bus, [12.0, 2.55, 3.2], 10.0, 0.0, 1);
    prims.extend(car(20.0, 0.0));
    let (hidden, _) = returns_on(&world, prims.clone(), 2);
    assert_eq!(hidden, 0, "car behind the bus got returns");
    assert!(
        returns_on(&world, prims, 1).0 > 500,
        "the bus itself is hit"
    );
    // Behind a building façade.
    let mut prims = car(25.0, 2.0);
    prims.push(facade(10.0));
    assert_eq!(
        returns_on(&world, prims, 2).0,
        0,
        "car behind the wall got returns"
    );
    // Half hidden: beside the bus's shadow it is seen again.
    let mut prims = vehicle(VehicleClass::Bus, [12.0, 2.55, 3.2], 10.0, 0.0, 1);
    prims.extend(car(20.0, 8.0));
    assert!(returns_on(&world, prims, 2).0 > 20);
}

#[test]
fn intensity_separates_paint_from_asphalt() {
    let mut sim = Simulator::new(SimConfig {
        seed: 4,
        duration_s: 0.1,
        warmup_s: 5.0,
        ..Default::default()
    })
    .unwrap();
    let sweep = std::iter::from_fn(|| sim.tick())
        .map(Result::unwrap)
        .find_map(|t| t.sweep)
        .unwrap();
    let mean = |s: Surface| {
        let v: Vec<f32> = sweep
            .points
            .iter()
            .filter(|p| p.owner == Owner::Ground(s))
            .map(|p| p.intensity)
            .collect();
        (v.iter().sum::<f32>() / v.len().max(1) as f32, v.len())
    };
    let (asphalt, n_asphalt) = mean(Surface::Asphalt);
    let (paint, n_paint) = mean(Surface::Marking);
    println!(
        "mean intensity: asphalt {asphalt:.1} ({n_asphalt} pts), paint {paint:.1} ({n_paint} pts)"
    );
    assert!(n_asphalt > 1000 && n_paint > 20);
    assert!(paint > 3.0 * asphalt);
    assert!(sweep
        .points
        .iter()
        .all(|p| (0.0..=255.0).contains(&p.intensity)
            && p.ring < 32
            && p.time_s >= 0.0
            && p.time_s < 0.05));
}

#[test]
fn rays_enter_foliage_and_return_from_inside_or_pass_through() {
    let world = World::flat_empty();
    // A hedge 1 m deep across the view at 10 m, a façade behind it at 14 m.
    let hedge = |mean_free_path_m| Primitive {
        shape: OrientedBox {
            centre: Vector3::new(10.5, 0.0, 0.75),
            half_m: Vector3::new(0.5, 8.0, 0.75),
            yaw_rad: 0.0,
        },
        velocity: Vector2::zeros(),
        owner: Owner::Static(StaticKind::Foliage),
        reflectivity: 0.2,
        colour_rgb: [60, 100, 50],
        mean_free_path_m,
    };
    let scan_behind = |hedge: Primitive| scan(&world, vec![hedge, facade(20.0)]);
    let on = |points: &[LidarPoint], kind| {
        points
            .iter()
            .filter(|p| {
                p.owner == Owner::Static(kind) && p.xyz_m[2] < -0.45 && p.xyz_m[1].abs() < 5.0
            })
            .map(|p| p.xyz_m[0])
            .collect::<Vec<_>>()
    };
    // Solid, the hedge hides the façade's foot: a ray that meets the façade below 1.39 m
    // (z < −0.45 m in `lidar`) within 5 m of the axis crossed the hedge (1.5 m high) first.
    let solid = scan_behind(hedge(None));
    assert!(!on(&solid, StaticKind::Foliage).is_empty());
    assert!(on(&solid, StaticKind::Building).is_empty());
    // Rays enter it: returns spread through its depth, and some reach the façade.
    let porous = scan_behind(hedge(Some(0.4)));
    assert_eq!(
        porous,
        scan_behind(hedge(Some(0.4))),
        "the same scene casts the same points"
    );
    let depths = on(&porous, StaticKind::Foliage);
    let (near, far) = depths
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    assert!(
        near >= 9.9 && far <= 11.1,
        "hedge returns at x {near}..{far} m"
    );
    assert!(far - near > 0.6, "returns only at x {near}..{far} m");
    let through = on(&porous, StaticKind::Building).len();
    // A ray crosses 1 m of hedge or a little more: e^(−1/0.4) ≈ 8 % get through.
    let share = through as f64 / (through + depths.len()) as f64;
    assert!(
        (0.03..0.15).contains(&share),
        "{through} of {} through",
        depths.len()
    );
}
