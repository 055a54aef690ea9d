//! The scenario configuration, checked before anything is generated.

use super::camera::CameraConfig;
use super::labels::LabelConfig;
use super::lidar::LidarConfig;
use super::map_raster::MapConfig;
use super::traffic::TrafficConfig;
use super::world::WorldConfig;
use super::SimError;

/// Everything that defines a scenario; the same config gives the same bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    pub seed: u64,
    /// Recorded time [s].
    pub duration_s: f64,
    /// Traffic runs this long before recording starts, so queues have formed [s].
    pub warmup_s: f64,
    /// Stamp of the first recorded instant [ns since the epoch].
    pub start_stamp_ns: i64,
    /// `/tf` rate [Hz]; must divide the 100 Hz physics rate.
    pub tf_hz: f64,
    /// A camera frame every this many sweeps (2 at 20 Hz: 10 Hz).
    pub camera_every_sweeps: u32,
    /// Labels every this many sweeps (2 at 20 Hz: 10 Hz), at sweep stamps.
    pub label_every_sweeps: u32,
    /// Sweeps in a [`super::TrainingSample`] (the newest at the labelled stamp); labelled
    /// frames before this many sweeps were recorded make no sample.
    pub sample_sweeps: usize,
    pub lidar: LidarConfig,
    pub camera: CameraConfig,
    pub map: MapConfig,
    pub labels: LabelConfig,
    pub traffic: TrafficConfig,
    /// What the world holds beyond the splits' clutter (nothing more by default).
    pub world: WorldConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            duration_s: 20.0,
            warmup_s: 20.0,
            start_stamp_ns: 1_700_000_000_000_000_000,
            tf_hz: 100.0,
            camera_every_sweeps: 2,
            label_every_sweeps: 2,
            sample_sweeps: 10,
            lidar: LidarConfig::default(),
            camera: CameraConfig::default(),
            map: MapConfig::default(),
            labels: LabelConfig::default(),
            traffic: TrafficConfig::default(),
            world: WorldConfig::default(),
        }
    }
}

/// The physics rate [Hz]: one tick is 10 ms.
pub(crate) const TICKS_PER_S: u64 = 100;

fn check(field: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<(), SimError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SimError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        })
    }
}

impl SimConfig {
    /// This scenario with samples of `sweeps` sweeps, recorded just long enough for `frames`
    /// of them: the sweep history first, then a label period per frame (and one spare).
    pub fn scene_for_samples(self, sweeps: usize, frames: usize) -> Self {
        let sweep_s = 1.0 / self.lidar.rate_hz;
        let frame_s = f64::from(self.label_every_sweeps) * sweep_s;
        Self {
            sample_sweeps: sweeps,
            duration_s: sweeps as f64 * sweep_s + (frames as f64 + 1.0) * frame_s,
            ..self
        }
    }

    /// Rejects values that are not finite, out of their physical range, or that would make
    /// the simulator allocate without bound.
    pub fn validate(&self) -> Result<(), SimError> {
        let l = &self.lidar;
        check(
            "duration_s",
            self.duration_s,
            self.duration_s > 0.0 && self.duration_s <= 3600.0,
            "must be in (0, 3600]",
        )?;
        check(
            "warmup_s",
            self.warmup_s,
            self.warmup_s >= self.labels.lookbehind_s() && self.warmup_s <= 600.0,
            "must cover the label past and be at most 600",
        )?;
        let end_s = self.start_stamp_ns as f64 * 1e-9 + self.duration_s + self.labels.lookahead_s();
        check(
            "start_stamp_ns",
            self.start_stamp_ns as f64,
            self.start_stamp_ns >= 0 && end_s < i32::MAX as f64,
            "stamps must fit builtin_interfaces/Time (0 to 2^31 s)",
        )?;
        check(
            "tf_hz",
            self.tf_hz,
            self.tf_hz >= 1.0 && (TICKS_PER_S as f64 / self.tf_hz).fract() == 0.0,
            "must divide 100",
        )?;
        check(
            "lidar.rate_hz",
            l.rate_hz,
            l.rate_hz > 0.0 && (TICKS_PER_S as f64 / l.rate_hz).fract() == 0.0 && l.rate_hz <= 50.0,
            "must divide 100 and be at most 50",
        )?;
        check(
            "lidar.columns",
            l.columns as f64,
            (16..=8192).contains(&l.columns),
            "must be in [16, 8192]",
        )?;
        let e = &l.elevations_deg;
        check(
            "lidar.elevations_deg",
            e.len() as f64,
            (2..=256).contains(&e.len())
                && e.iter().all(|d| d.is_finite() && d.abs() < 90.0)
                && e.windows(2).all(|w| w[0] < w[1]),
            "2 to 256 beams, ascending, within ±90°",
        )?;
        check(
            "lidar.max_range_m",
            l.max_range_m,
            l.max_range_m > l.min_range_m && l.max_range_m <= 300.0 && l.min_range_m >= 0.0,
            "must exceed min_range_m, at most 300",
        )?;
        check(
            "lidar.mount_rpy_rad",
            l.mount_rpy_rad.iter().fold(0.0, |m: f64, a| m.max(a.abs())),
            l.mount_rpy_rad
                .iter()
                .all(|a| a.abs() <= std::f64::consts::PI),
            "each angle within ±π",
        )?;
        check(
            "lidar.mount_xyz_m",
            l.mount_xyz_m[2],
            l.mount_xyz_m
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 10.0)
                && l.mount_xyz_m[2] > 0.0,
            "within 10 m of base_link, above the ground",
        )?;
        check(
            "lidar.range_noise_m",
            l.range_noise_m,
            (0.0..=1.0).contains(&l.range_noise_m),
            "must be in [0, 1]",
        )?;
        check(
            "lidar.dropout_probability",
            l.dropout_probability,
            (0.0..1.0).contains(&l.dropout_probability),
            "must be in [0, 1)",
        )?;
        check(
            "lidar.reference_range_m",
            l.reference_range_m,
            l.reference_range_m > 0.0,
            "must be positive",
        )?;
        let c = &self.camera;
        check(
            "camera.width_px",
            c.width_px as f64,
            (16..=4096).contains(&c.width_px),
            "must be in [16, 4096]",
        )?;
        check(
            "camera.height_px",
            c.height_px as f64,
            (16..=4096).contains(&c.height_px),
            "must be in [16, 4096]",
        )?;
        check(
            "camera.horizontal_fov_deg",
            c.horizontal_fov_deg,
            c.horizontal_fov_deg > 10.0 && c.horizontal_fov_deg < 170.0,
            "must be in (10, 170)",
        )?;
        check(
            "camera.jpeg_quality",
            c.jpeg_quality as f64,
            (1..=100).contains(&c.jpeg_quality),
            "must be in [1, 100]",
        )?;
        check(
            "camera.far_m",
            c.far_m,
            c.far_m > 1.0 && c.far_m <= 1000.0,
            "must be in (1, 1000]",
        )?;
        check(
            "camera_every_sweeps",
            self.camera_every_sweeps as f64,
            self.camera_every_sweeps >= 1,
            "must be at least 1",
        )?;
        check(
            "label_every_sweeps",
            self.label_every_sweeps as f64,
            self.label_every_sweeps >= 1,
            "must be at least 1",
        )?;
        check(
            "sample_sweeps",
            self.sample_sweeps as f64,
            (1..=50).contains(&self.sample_sweeps),
            "must be in [1, 50]",
        )?;
        let m = &self.map;
        check(
            "map.resolution_m",
            m.resolution_m,
            m.resolution_m >= 0.05 && m.resolution_m <= 5.0,
            "must be in [0.05, 5]",
        )?;
        check(
            "map.length_m",
            m.length_m,
            m.length_m >= m.resolution_m && m.length_m / m.resolution_m <= 4096.0,
            "at most 4096 cells per side",
        )?;
        check(
            "map.period_s",
            m.period_s,
            m.period_s >= 0.01 && m.period_s <= 3600.0,
            "must be in [0.01, 3600]",
        )?;
        let lb = &self.labels;
        check(
            "labels.step_s",
            lb.step_s,
            lb.step_s >= 0.01
                && lb.step_s <= 10.0
                && (lb.step_s * TICKS_PER_S as f64).fract().abs() < 1e-9,
            "multiple of 10 ms in [0.01, 10]",
        )?;
        check(
            "labels.future_steps",
            lb.future_steps as f64,
            lb.future_steps <= 100 && lb.past_steps <= 100,
            "at most 100 past/future steps",
        )?;
        check(
            "labels.range_m",
            lb.range_m,
            lb.range_m > 0.0 && lb.range_m <= 500.0,
            "must be in (0, 500]",
        )?;
        let t = &self.traffic;
        let (d0, d1) = t.density_per_lane_km;
        check(
            "traffic.density_per_lane_km",
            d0,
            d0 >= 0.0 && d1 >= d0 && d1 <= 150.0,
            "0 ≤ min ≤ max ≤ 150",
        )?;
        check(
            "traffic.parking_row_probability",
            t.parking_row_probability,
            (0.0..=1.0).contains(&t.parking_row_probability),
            "must be in [0, 1]",
        )?;
        check(
            "traffic.double_parked",
            t.double_parked.1 as f64,
            t.double_parked.0 <= t.double_parked.1 && t.double_parked.1 <= 50,
            "min ≤ max ≤ 50",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_bad_values_are_named() {
        SimConfig::default().validate().unwrap();
        let bad = |f: fn(&mut SimConfig), field: &str| {
            let mut c = SimConfig::default();
            f(&mut c);
            match c.validate() {
                Err(SimError::InvalidConfig { field: got, .. }) => assert_eq!(got, field),
                other => panic!("expected {field} to be rejected, got {other:?}"),
            }
        };
        bad(|c| c.duration_s = f64::NAN, "duration_s");
        bad(|c| c.duration_s = 1e9, "duration_s");
        bad(|c| c.start_stamp_ns = i64::MAX, "start_stamp_ns");
        bad(|c| c.start_stamp_ns = -1, "start_stamp_ns");
        bad(|c| c.tf_hz = 30.0, "tf_hz");
        bad(|c| c.lidar.columns = 10_000_000, "lidar.columns");
        bad(
            |c| c.lidar.elevations_deg = vec![1.0, -1.0],
            "lidar.elevations_deg",
        );
        bad(|c| c.lidar.mount_rpy_rad[1] = 4.0, "lidar.mount_rpy_rad");
        bad(|c| c.lidar.mount_xyz_m[2] = -1.0, "lidar.mount_xyz_m");
        bad(
            |c| c.lidar.range_noise_m = f64::INFINITY,
            "lidar.range_noise_m",
        );
        bad(|c| c.camera.width_px = 0, "camera.width_px");
        bad(|c| c.map.resolution_m = 0.0, "map.resolution_m");
        bad(|c| c.map.length_m = 1e7, "map.length_m");
        bad(|c| c.warmup_s = 0.5, "warmup_s");
        bad(|c| c.labels.step_s = 0.333, "labels.step_s");
        bad(
            |c| c.traffic.density_per_lane_km = (50.0, 10.0),
            "traffic.density_per_lane_km",
        );
    }
}
