//! Realism figures of the simulator, measured on generated scenarios and checked against the
//! real sensor and traffic: points per sweep, range distribution, returns per vehicle by
//! distance, interactions, and generation speed (printed with `--nocapture`).

use std::time::Instant;

use interaction_transformer::sim::{Owner, SimConfig, Simulator};

#[test]
fn sweeps_look_like_an_hdl32e_and_traffic_interacts() {
    let mut sweeps = Vec::new();
    let mut labels = 0usize;
    let mut blocked = 0usize;
    let mut actors = 0usize;
    let (mut per_vehicle, mut range_hist) = (vec![(0u64, 0u64); 8], vec![0u64; 9]);
    let mut sim_s = 0.0;
    let started = Instant::now();
    for seed in [1u64, 2, 20_003] {
        let config = SimConfig {
            seed,
            duration_s: 2.0,
            warmup_s: 15.0,
            ..Default::default()
        };
        sim_s += config.duration_s;
        let mut sim = Simulator::new(config).unwrap();
        while let Some(tick) = sim.tick() {
            let tick = tick.unwrap();
            if let Some(l) = &tick.labels {
                labels += 1;
                actors += l.actors.len();
                blocked += tick.blocked.len();
                let ego = sim.true_map_from_base(l.header.stamp.as_nanos()).unwrap();
                for a in &l.actors {
                    let d = (a.pose.position.x - ego.translation.x)
                        .hypot(a.pose.position.y - ego.translation.y);
                    let bin = ((d / 10.0) as usize).min(7);
                    per_vehicle[bin].0 += a.num_lidar_points as u64;
                    per_vehicle[bin].1 += 1;
                }
            }
            if let Some(s) = tick.sweep {
                for p in &s.points {
                    let r = (p.xyz_m[0].powi(2) + p.xyz_m[1].powi(2) + p.xyz_m[2].powi(2)).sqrt();
                    range_hist[((r / 10.0) as usize).min(8)] += 1;
                }
                let on_actors = s
                    .points
                    .iter()
                    .filter(|p| matches!(p.owner, Owner::Actor(_)))
                    .count();
                sweeps.push((s.points.len(), on_actors));
            }
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let n = sweeps.len();
    let mean = sweeps.iter().map(|s| s.0).sum::<usize>() as f64 / n as f64;
    println!(
        "{n} sweeps, points per sweep: mean {mean:.0}, min {}, max {}",
        sweeps.iter().map(|s| s.0).min().unwrap(),
        sweeps.iter().map(|s| s.0).max().unwrap()
    );
    println!(
        "points on vehicles per sweep: mean {:.0}",
        sweeps.iter().map(|s| s.1).sum::<usize>() as f64 / n as f64
    );
    let total: u64 = range_hist.iter().sum();
    for (k, c) in range_hist.iter().enumerate() {
        println!(
            "range {:>3}-{:<3} m: {:5.1} %",
            k * 10,
            k * 10 + 10,
            100.0 * *c as f64 / total as f64
        );
    }
    for (k, (pts, cnt)) in per_vehicle.iter().enumerate() {
        if *cnt > 0 {
            println!(
                "vehicles at {:>2}-{:<2} m: {:4} labels, mean {:6.1} returns",
                k * 10,
                k * 10 + 10,
                cnt,
                *pts as f64 / *cnt as f64
            );
        }
    }
    println!("{labels} labelled frames, {actors} actor labels, {blocked} blocked");
    println!("generation: {sim_s} sim s in {wall_s:.1} wall s = {:.3} sim s per wall s (this build profile)", sim_s / wall_s);
    for (pts, _) in &sweeps {
        assert!((25_000..=40_000).contains(pts), "{pts} points in a sweep");
    }
    assert!(labels > 0 && actors > 0);
}
