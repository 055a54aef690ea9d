//! Seeded random streams. Every consumer (world generation, traffic, each LiDAR sweep, the
//! localization error) draws from its own stream derived from the scenario seed, so that what
//! one renders never depends on what else was rendered before it: the bag stream and the
//! training path produce the same bytes.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The independent random streams of a scenario.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stream {
    World = 1,
    Traffic = 2,
    Lidar = 3,
    Localization = 4,
}

/// SplitMix64 finaliser: decorrelates nearby seeds.
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of `stream` number `index` (e.g. the sweep index) of scenario `seed`.
pub(crate) fn sub_rng(seed: u64, stream: Stream, index: u64) -> StdRng {
    StdRng::seed_from_u64(mix(mix(seed) ^ mix((stream as u64) << 48 ^ index)))
}

/// A standard normal sample (Box–Muller).
pub(crate) fn gaussian(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = sub_rng(7, Stream::Lidar, 3).random();
        assert_eq!(a, sub_rng(7, Stream::Lidar, 3).random::<u64>());
        assert_ne!(a, sub_rng(7, Stream::Lidar, 4).random::<u64>());
        assert_ne!(a, sub_rng(8, Stream::Lidar, 3).random::<u64>());
        assert_ne!(a, sub_rng(7, Stream::Traffic, 3).random::<u64>());
        let mut rng = sub_rng(1, Stream::World, 0);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "mean {mean} var {var}"
        );
    }
}
