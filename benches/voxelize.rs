//! Voxelizing 10 sweeps × 35 000 points into the paper's 640 × 640 BEV grid (0.156 m,
//! 8 Z bins per sweep, 82 channels), with the map channels copied in; the same with no points
//! (the fixed cost of clearing the tensor and copying the map); and the compact 256 × 256 grid,
//! with the map and without it (the ground then estimated from the points).
//! Run: `cargo bench --bench voxelize`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use interaction_transformer::bev::{
    BevGeometry, MapChannels, SweepInput, Voxelizer, VoxelizerConfig,
};
use nalgebra::Isometry3;
use rand::{rngs::StdRng, Rng, SeedableRng};

const SWEEPS: usize = 10;
const POINTS_PER_SWEEP: usize = 35_000;

/// Points spread like a spinning LiDAR's: dense near the sensor, sparse far away.
fn sweeps() -> Vec<Vec<[f32; 3]>> {
    let mut rng = StdRng::seed_from_u64(1);
    (0..SWEEPS)
        .map(|_| {
            (0..POINTS_PER_SWEEP)
                .map(|_| {
                    let range = 2.0 + 60.0 * rng.random::<f32>().powi(2);
                    let azimuth = rng.random::<f32>() * std::f32::consts::TAU;
                    [
                        range * azimuth.cos(),
                        range * azimuth.sin(),
                        rng.random::<f32>() * 3.0 - 1.8,
                    ]
                })
                .collect()
        })
        .collect()
}

fn bench_config(
    c: &mut Criterion,
    name: &str,
    config: VoxelizerConfig,
    sweeps: &[Vec<[f32; 3]>],
    with_map: bool,
) {
    let voxelizer = Voxelizer::new(config).unwrap();
    let inputs: Vec<SweepInput> = sweeps
        .iter()
        .enumerate()
        .map(|(i, xyz)| SweepInput {
            base_from_sensor: Isometry3::translation(-0.4 * i as f64, 0.0, 1.84),
            xyz_m: xyz,
        })
        .collect();
    let plane = voxelizer.config().grid.rows() * voxelizer.config().grid.cols();
    let (road, lane, ground) = (vec![1.0; plane], vec![0.0; plane], vec![0.05; plane]);
    let map = MapChannels {
        road: &road,
        lane: &lane,
        ground_z_m: &ground,
    };
    let mut out = voxelizer.new_tensor();
    let mut group = c.benchmark_group("voxelize");
    group.throughput(Throughput::Elements(
        sweeps.iter().map(Vec::len).sum::<usize>() as u64,
    ));
    group.bench_function(name, |b| {
        b.iter(|| voxelizer.voxelize(&inputs, with_map.then_some(map), &mut out))
    });
    group.finish();
}

fn bench_voxelize(c: &mut Criterion) {
    let points = sweeps();
    let empty = vec![Vec::new(); SWEEPS];
    let paper = VoxelizerConfig::default();
    let compact = VoxelizerConfig {
        grid: BevGeometry {
            x_min_m: -51.2,
            x_max_m: 51.2,
            y_min_m: -51.2,
            y_max_m: 51.2,
            resolution_m: 0.4,
        },
        z_bin_m: 1.0,
        ..VoxelizerConfig::default()
    };
    bench_config(
        c,
        "paper_640x640x82_10x35k_points",
        paper.clone(),
        &points,
        true,
    );
    bench_config(c, "paper_640x640x82_no_points", paper, &empty, true);
    let compact_points = "compact_256x256x42_10x35k_points";
    bench_config(c, compact_points, compact.clone(), &points, true);
    let no_map = format!("{compact_points}_no_map_ground_estimated");
    bench_config(c, &no_map, compact, &points, false);
}

criterion_group!(benches, bench_voxelize);
criterion_main!(benches);
