//! A spinning LiDAR, by default the nuScenes roof sensor (Velodyne HDL-32E: 32 beams from
//! −30.67° to +10.67°, 20 Hz, ~0.33° azimuth step; other sensors' beam tables are in
//! [`super::sensors`]), with 2 cm range noise, random dropout, and a
//! return-strength model (reflectivity × incidence / range²) that loses dark or grazing
//! surfaces far away, so the useful range is ~70 m. Each azimuth column is fired at its own time
//! from the pose the sensor has then (rolling shutter); points are in the sensor frame `lidar`
//! at their firing time, uncompensated, as a real driver publishes them.

use nalgebra::{Isometry3, Vector3};
use rand::rngs::StdRng;
use rand::Rng;

use super::noise::gaussian;
use super::scene::{Owner, Scene};
use super::sensors::LidarModel;
use crate::pointcloud::encode::{encode_point_cloud, CloudFields, PointRecord};
use crate::ros::msgs::sensor_msgs::PointCloud2;
use crate::ros::msgs::std_msgs::Header;

/// Sensor parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarConfig {
    pub rate_hz: f64,
    /// Azimuth columns per revolution (1084 ≈ 0.332°).
    pub columns: usize,
    /// Beam elevations [deg], ascending: ring 0 is the lowest beam.
    pub elevations_deg: Vec<f64>,
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Range at which a target of reflectivity 0.1 at normal incidence is still returned [m].
    pub reference_range_m: f64,
    pub range_noise_m: f64,
    pub dropout_probability: f64,
    /// Mount in `base_link` (x forward, z up, z = 0 on the ground) [m].
    pub mount_xyz_m: [f64; 3],
    /// Roll, pitch, yaw of the sensor's axes in `base_link` [rad] (`/tf_static` carries them).
    pub mount_rpy_rad: [f64; 3],
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            columns: LidarModel::Hdl32e.columns(),
            elevations_deg: LidarModel::Hdl32e.elevations_deg(),
            min_range_m: 1.0,
            max_range_m: 80.0,
            reference_range_m: 70.0,
            range_noise_m: 0.02,
            dropout_probability: 0.02,
            mount_xyz_m: [0.94, 0.0, 1.84],
            mount_rpy_rad: [0.0; 3],
        }
    }
}

/// One return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarPoint {
    /// In the `lidar` frame at the firing time [m].
    pub xyz_m: [f32; 3],
    /// 0–255, as nuScenes.
    pub intensity: f32,
    /// Beam number, 0 the lowest.
    pub ring: u16,
    /// Firing time after the sweep start [s].
    pub time_s: f32,
    /// What it hit (not published; for labels and tests).
    pub owner: Owner,
}

impl LidarConfig {
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Firing time of column `c` after the sweep start [s].
    pub fn column_time_s(&self, c: usize) -> f64 {
        c as f64 / self.columns as f64 * self.period_s()
    }

    /// One revolution. `map_from_lidar(t)` gives the sensor pose `t` seconds after the sweep
    /// start; `scene` is at the sweep start. The sensor turns clockwise from the rear.
    pub fn scan(
        &self,
        scene: &Scene,
        map_from_lidar: impl Fn(f64) -> Isometry3<f64>,
        rng: &mut StdRng,
    ) -> Vec<LidarPoint> {
        let beams: Vec<(f64, f64)> = self
            .elevations_deg
            .iter()
            .map(|e| e.to_radians().sin_cos())
            .collect();
        let mut points = Vec::with_capacity(self.columns * beams.len());
        for c in 0..self.columns {
            let t = self.column_time_s(c);
            let pose = map_from_lidar(t);
            let azimuth =
                std::f64::consts::PI - std::f64::consts::TAU * c as f64 / self.columns as f64;
            let (sa, ca) = azimuth.sin_cos();
            for (ring, &(se, ce)) in beams.iter().enumerate() {
                let dir_lidar = Vector3::new(ce * ca, ce * sa, se);
                let dir = pose.rotation * dir_lidar;
                let origin = pose.translation.vector;
                let Some(hit) = scene.cast(&origin, &dir, self.max_range_m, t) else {
                    continue;
                };
                let cos_inc = hit.normal.dot(&dir).abs().max(1e-3);
                let strength = hit.reflectivity * cos_inc.sqrt();
                let reach_m = self.reference_range_m * (strength / 0.1).sqrt();
                let dropped = rng.random_bool(self.dropout_probability);
                let noise = gaussian(rng) * self.range_noise_m;
                let jitter = 1.0 + 0.08 * gaussian(rng);
                if dropped || hit.range_m > reach_m || hit.range_m < self.min_range_m {
                    continue;
                }
                let range = hit.range_m + noise;
                let p = dir_lidar * range;
                points.push(LidarPoint {
                    xyz_m: [p.x as f32, p.y as f32, p.z as f32],
                    intensity: (255.0 * strength * jitter).clamp(0.0, 255.0).round() as f32,
                    ring: ring as u16,
                    time_s: t as f32,
                    owner: hit.owner,
                });
            }
        }
        points
    }
}

/// The sweep as `sensor_msgs/PointCloud2` with x, y, z, intensity, ring and time
/// (`header.stamp` is the sweep start).
pub fn to_point_cloud(points: &[LidarPoint], header: Header) -> PointCloud2 {
    let records = points.iter().map(|p| PointRecord {
        xyz_m: p.xyz_m,
        intensity: p.intensity,
        ring: p.ring,
        time_s: p.time_s,
    });
    let fields = CloudFields {
        ring: true,
        time: true,
    };
    encode_point_cloud(header, records, fields)
}
