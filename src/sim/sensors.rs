//! Spinning LiDARs of the common datasets and fleets, from their datasheets' beam tables, and
//! the per-scene draw of sensor and mounting that training uses so one set of weights sees
//! the beam patterns and heights it will meet on real vehicles (`docs/realism.md`).
//!
//! Every model spins at the simulator's 20 Hz (the model's sweep history is timed for it) with
//! the azimuth columns one revolution has at the rate its datasets record (10 Hz for all but the
//! nuScenes HDL-32E), so a single sweep is as dense as a real frame.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::config::SimConfig;
use super::lidar::LidarConfig;

/// A sensor model by its datasheet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LidarModel {
    /// Velodyne HDL-32E (nuScenes): 32 beams evenly from −30.67° to +10.67°, 1084 columns at
    /// 20 Hz.
    Hdl32e,
    /// Velodyne HDL-64E S2 (KITTI): an upper block of 32 beams from +2° to −8.33° (1/3°
    /// apart) and a lower block of 32 from −8.83° to −24.33° (1/2° apart); 0.17° columns.
    Hdl64e,
    /// Velodyne VLP-32C (Argoverse, Lyft): 32 beams from −25° to +15°, densest (1/3°) around
    /// the horizon; 0.2° columns.
    Vlp32c,
    /// Velodyne VLP-16: 16 beams 2° apart from −15° to +15°; 0.2° columns.
    Vlp16,
    /// Ouster OS1-64: 64 beams evenly over ±16.6°; 1024 columns.
    Os1_64,
    /// Ouster OS1-128: 128 beams evenly over ±22.5°; 1024 columns.
    Os1_128,
    /// Hesai Pandar40P: 40 beams from −25° to +15°, 1/3° apart from +1.67° to −6°, wider above
    /// and below; 0.2° columns.
    Pandar40p,
}

impl std::str::FromStr for LidarModel {
    type Err = String;

    /// By its parameter-file name (`hdl64e`, `os1_128`, …).
    fn from_str(name: &str) -> Result<Self, String> {
        serde_json::from_value(serde_json::Value::from(name)).map_err(|_| {
            format!(
                "unknown LiDAR model {name:?}: one of hdl32e, hdl64e, vlp32c, vlp16, os1_64, os1_128, pandar40p"
            )
        })
    }
}

impl LidarModel {
    pub const ALL: [LidarModel; 7] = [
        LidarModel::Hdl32e,
        LidarModel::Hdl64e,
        LidarModel::Vlp32c,
        LidarModel::Vlp16,
        LidarModel::Os1_64,
        LidarModel::Os1_128,
        LidarModel::Pandar40p,
    ];

    /// Beam elevations [deg], lowest first (ring 0 is the lowest beam).
    pub fn elevations_deg(self) -> Vec<f64> {
        let even = |n: usize, low: f64, high: f64| -> Vec<f64> {
            (0..n)
                .map(|i| low + (high - low) * i as f64 / (n - 1) as f64)
                .collect()
        };
        let mut beams = match self {
            LidarModel::Hdl32e => even(32, -30.67, 10.67),
            LidarModel::Hdl64e => {
                let mut b = even(32, -24.33, -8.83);
                b.extend(even(32, -8.33, 2.0));
                b
            }
            LidarModel::Vlp32c => vec![
                -25.0, -15.639, -11.31, -8.843, -7.254, -6.148, -5.333, -4.667, -4.0, -3.667,
                -3.333, -3.0, -2.667, -2.333, -2.0, -1.667, -1.333, -1.0, -0.667, -0.333, 0.0,
                0.333, 0.667, 1.0, 1.333, 1.667, 2.333, 3.333, 4.667, 7.0, 10.333, 15.0,
            ],
            LidarModel::Vlp16 => even(16, -15.0, 15.0),
            LidarModel::Os1_64 => even(64, -16.6, 16.6),
            LidarModel::Os1_128 => even(128, -22.5, 22.5),
            LidarModel::Pandar40p => {
                let mut b = vec![
                    -25.0, -19.0, -14.0, -13.0, -12.0, -11.0, -10.0, -9.0, -8.0, -7.0,
                ];
                b.extend(even(24, -6.0, 1.667));
                b.extend([2.0, 3.0, 5.0, 8.0, 11.0, 15.0]);
                b
            }
        };
        beams.sort_by(f64::total_cmp);
        beams
    }

    /// Azimuth columns in one revolution.
    pub fn columns(self) -> usize {
        match self {
            LidarModel::Hdl32e => 1084,
            LidarModel::Hdl64e => 2083,
            LidarModel::Vlp32c | LidarModel::Vlp16 | LidarModel::Pandar40p => 1800,
            LidarModel::Os1_64 | LidarModel::Os1_128 => 1024,
        }
    }

    /// `base` with this sensor's beams and columns (rate, range and noise kept).
    pub fn apply(self, base: &LidarConfig) -> LidarConfig {
        LidarConfig {
            elevations_deg: self.elevations_deg(),
            columns: self.columns(),
            ..base.clone()
        }
    }
}

/// `train.sensors:` section: which sensor and mounting each training scene is simulated
/// with, drawn from the scene's seed. Empty `models` keeps the simulator's own sensor and
/// mounting (the default; validation and the test splits always do).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorDraw {
    /// Drawn uniformly per scene.
    pub models: Vec<LidarModel>,
    /// Height of the sensor above the ground under `base_link`, uniform in this range [m].
    pub mount_height_m: [f64; 2],
    /// Roll and pitch of the mounting, each uniform in ± this [deg].
    pub mount_tilt_deg: f64,
}

impl Default for SensorDraw {
    fn default() -> Self {
        Self {
            models: Vec::new(),
            mount_height_m: [1.5, 2.1],
            mount_tilt_deg: 1.0,
        }
    }
}

impl SensorDraw {
    /// Why this draw cannot be used, if it cannot.
    pub fn problem(&self) -> Option<String> {
        let [low, high] = self.mount_height_m;
        if !(low.is_finite() && high.is_finite() && 0.3 <= low && low <= high && high <= 5.0) {
            return Some(format!(
                "mount_height_m must be [low, high] with 0.3 ≤ low ≤ high ≤ 5, got [{low}, {high}]"
            ));
        }
        if !(0.0..=10.0).contains(&self.mount_tilt_deg) {
            return Some(format!(
                "mount_tilt_deg must be in [0, 10], got {}",
                self.mount_tilt_deg
            ));
        }
        None
    }

    /// The sensor of the scene with `seed`: `base` itself when no models are listed.
    pub fn lidar_for_scene(&self, base: &LidarConfig, seed: u64) -> LidarConfig {
        if self.models.is_empty() {
            return base.clone();
        }
        // Its own stream, so the draw does not shift with how the traffic uses the seed.
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5e45_0a5d_1da2_0001);
        let model = self.models[rng.random_range(0..self.models.len())];
        let [low, high] = self.mount_height_m;
        let height_m = low + (high - low) * rng.random::<f64>();
        let tilt = self.mount_tilt_deg.to_radians();
        let mut tilt_rad = || tilt * (2.0 * rng.random::<f64>() - 1.0);
        let (roll_rad, pitch_rad) = (tilt_rad(), tilt_rad());
        let [x, y, _] = base.mount_xyz_m;
        LidarConfig {
            mount_xyz_m: [x, y, height_m],
            mount_rpy_rad: [roll_rad, pitch_rad, 0.0],
            ..model.apply(base)
        }
    }
}

/// The scenario of every seed of a set of scenes: `template` with the seed replaced and its
/// LiDAR drawn for that seed by `sensors`.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneDraw {
    pub template: SimConfig,
    pub sensors: SensorDraw,
}

impl SceneDraw {
    /// Every seed with `template`'s own sensor.
    pub fn fixed(template: SimConfig) -> Self {
        Self {
            template,
            sensors: SensorDraw::default(),
        }
    }

    /// The scenario of `seed`.
    pub fn scene(&self, seed: u64) -> SimConfig {
        SimConfig {
            seed,
            lidar: self.sensors.lidar_for_scene(&self.template.lidar, seed),
            ..self.template.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_tables_match_their_datasheets() {
        for (model, beams, low, high) in [
            (LidarModel::Hdl32e, 32, -30.67, 10.67),
            (LidarModel::Hdl64e, 64, -24.33, 2.0),
            (LidarModel::Vlp32c, 32, -25.0, 15.0),
            (LidarModel::Vlp16, 16, -15.0, 15.0),
            (LidarModel::Os1_64, 64, -16.6, 16.6),
            (LidarModel::Os1_128, 128, -22.5, 22.5),
            (LidarModel::Pandar40p, 40, -25.0, 15.0),
        ] {
            let e = model.elevations_deg();
            assert_eq!(e.len(), beams, "{model:?}");
            assert!(
                (e[0] - low).abs() < 1e-9 && (e[beams - 1] - high).abs() < 1e-9,
                "{model:?}"
            );
            assert!(
                e.windows(2).all(|w| w[0] < w[1]),
                "{model:?}: strictly ascending"
            );
        }
        // The VLP-32C and Pandar40P resolve 1/3° at the horizon, where distant cars are.
        for model in [LidarModel::Vlp32c, LidarModel::Pandar40p] {
            let e = model.elevations_deg();
            let near_horizon = e
                .windows(2)
                .filter(|w| w[0] >= -1.5 && w[1] <= 1.5)
                .map(|w| w[1] - w[0]);
            assert!(near_horizon.fold(0.0, f64::max) < 0.34, "{model:?}");
        }
    }

    #[test]
    fn models_are_named_as_in_parameter_files() {
        assert_eq!("os1_128".parse(), Ok(LidarModel::Os1_128));
        assert_eq!("hdl64e".parse(), Ok(LidarModel::Hdl64e));
        assert!("hdl-64"
            .parse::<LidarModel>()
            .unwrap_err()
            .contains("one of hdl32e"));
    }

    #[test]
    fn the_draw_is_per_seed_and_within_its_ranges() {
        let base = LidarConfig::default();
        assert_eq!(SensorDraw::default().lidar_for_scene(&base, 7), base);
        let draw = SensorDraw {
            models: LidarModel::ALL.to_vec(),
            ..SensorDraw::default()
        };
        assert!(draw.problem().is_none());
        let drawn: Vec<LidarConfig> = (0..200).map(|s| draw.lidar_for_scene(&base, s)).collect();
        assert_eq!(drawn[5], draw.lidar_for_scene(&base, 5), "deterministic");
        for model in LidarModel::ALL {
            assert!(
                drawn
                    .iter()
                    .any(|l| l.elevations_deg == model.elevations_deg()),
                "{model:?} drawn"
            );
        }
        for l in &drawn {
            assert!((1.5..=2.1).contains(&l.mount_xyz_m[2]));
            assert!(l.mount_rpy_rad[..2]
                .iter()
                .all(|a| a.abs() <= 1f64.to_radians()));
            assert_eq!(l.rate_hz, base.rate_hz);
        }
        let bad = SensorDraw {
            mount_height_m: [2.0, 1.0],
            ..SensorDraw::default()
        };
        assert!(bad.problem().unwrap().contains("mount_height_m"));
    }
}
