//! Fitting one frame's detections to its returns (`box_fit`): 35 000 returns spread like a
//! spinning LiDAR's, and 50 or 200 boxes of car size 5–50 m from the sensor (the decoder keeps
//! up to a few hundred detections above its 0.1 score threshold), each classed a car, so each
//! is also checked against its height.
//! Run: `cargo bench --bench box_fit`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use interaction_transformer::box_fit::{fit_boxes, BoxFitConfig};
use interaction_transformer::boxes::{BevBox, ClassProbabilities};
use interaction_transformer::model::ActorForecast;
use rand::{rngs::StdRng, Rng, SeedableRng};

fn returns(rng: &mut StdRng) -> Vec<[f32; 3]> {
    (0..35_000)
        .map(|_| {
            let range = 2.0 + 60.0 * rng.random::<f32>().powi(2);
            let azimuth = rng.random::<f32>() * std::f32::consts::TAU;
            [
                range * azimuth.cos(),
                range * azimuth.sin(),
                rng.random::<f32>() * 2.5,
            ]
        })
        .collect()
}

fn forecasts(rng: &mut StdRng, count: usize) -> Vec<ActorForecast> {
    (0..count)
        .map(|_| {
            let range = 5.0 + 45.0 * rng.random::<f32>();
            let azimuth = rng.random::<f32>() * std::f32::consts::TAU;
            ActorForecast {
                bbox: BevBox::new(
                    range * azimuth.cos(),
                    range * azimuth.sin(),
                    4.5,
                    1.9,
                    rng.random::<f32>() * std::f32::consts::PI,
                ),
                score: 0.5,
                class: None,
                class_probabilities: Some(ClassProbabilities([0.9, 0.05, 0.05, 0.0])),
                waypoints: Vec::new(),
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut rng = StdRng::seed_from_u64(1);
    let returns = returns(&mut rng);
    let config = BoxFitConfig::default();
    let mut group = c.benchmark_group("box_fit");
    for count in [50, 200] {
        let detected = forecasts(&mut rng, count);
        group.bench_with_input(BenchmarkId::new("35k_returns", count), &detected, |b, d| {
            b.iter_batched(
                || d.clone(),
                |mut f| fit_boxes(&config, &returns, [0.0, 0.0], &mut f),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
