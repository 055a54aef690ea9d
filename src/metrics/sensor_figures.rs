//! What a sensor's labelled frames look like, so simulated and real frames can be put side by
//! side (`docs/realism.md`): points per sweep, the share of those on labelled vehicles, and
//! the points a vehicle gets by its distance. Counts come from the labels' `num_lidar_points`
//! (the returns inside each box in the frame's own sweep), so a simulated and a converted bag
//! are measured the same way.

use std::fmt;

use serde::Serialize;

/// Width of the distance bins [m].
const BIN_M: f32 = 10.0;
/// Bins 0–10 … 40–50 m.
const BINS: usize = 5;
/// A vehicle with at least this many points counts as well seen (as in the breakdown).
const WELL_SEEN_POINTS: u32 = 20;

/// Accumulates frames; [`SensorFigures::report`] sums them up.
#[derive(Debug, Clone, Default)]
pub struct SensorFigures {
    points_per_sweep: Vec<usize>,
    points_on_vehicles: u64,
    /// Per bin: vehicles, their points, those with ≥ [`WELL_SEEN_POINTS`].
    bins: [(u64, u64, u64); BINS],
}

/// One distance bin of [`SensorFiguresReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangeFigures {
    pub from_m: f32,
    pub to_m: f32,
    /// Labelled vehicles whose centre lies in the bin, seen or not.
    pub vehicles: u64,
    pub mean_points: Option<f64>,
    /// Share with at least 20 points.
    pub well_seen: Option<f64>,
}

/// What [`SensorFigures`] measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorFiguresReport {
    pub sweeps: usize,
    pub mean_points_per_sweep: f64,
    pub min_points_per_sweep: usize,
    pub max_points_per_sweep: usize,
    /// Points inside the judged vehicles' boxes over all points of the sweeps.
    pub share_on_vehicles: f64,
    pub by_range: Vec<RangeFigures>,
}

impl SensorFigures {
    /// One frame: the points of its newest sweep, and each judged vehicle's distance from the
    /// `base_link` origin [m] with its points.
    pub fn add(&mut self, sweep_points: usize, vehicles: impl IntoIterator<Item = (f32, u32)>) {
        self.points_per_sweep.push(sweep_points);
        for (distance_m, points) in vehicles {
            self.points_on_vehicles += u64::from(points);
            let bin = (distance_m / BIN_M).floor();
            if !(0.0..BINS as f32).contains(&bin) {
                continue;
            }
            let b = &mut self.bins[bin as usize];
            b.0 += 1;
            b.1 += u64::from(points);
            b.2 += u64::from(points >= WELL_SEEN_POINTS);
        }
    }

    /// `None` before any frame.
    pub fn report(&self) -> Option<SensorFiguresReport> {
        let sweeps = self.points_per_sweep.len();
        let total: usize = self.points_per_sweep.iter().sum();
        let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
        Some(SensorFiguresReport {
            sweeps,
            mean_points_per_sweep: ratio(total as u64, sweeps as u64)?,
            min_points_per_sweep: *self.points_per_sweep.iter().min()?,
            max_points_per_sweep: *self.points_per_sweep.iter().max()?,
            share_on_vehicles: ratio(self.points_on_vehicles, total as u64).unwrap_or(0.0),
            by_range: self
                .bins
                .iter()
                .enumerate()
                .map(|(k, &(vehicles, points, well_seen))| RangeFigures {
                    from_m: k as f32 * BIN_M,
                    to_m: (k + 1) as f32 * BIN_M,
                    vehicles,
                    mean_points: ratio(points, vehicles),
                    well_seen: ratio(well_seen, vehicles),
                })
                .collect(),
        })
    }
}

impl fmt::Display for SensorFiguresReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "Sensor: {} sweeps, {:.0} points per sweep ({} – {}), {:.1} % of them on judged vehicles",
            self.sweeps,
            self.mean_points_per_sweep,
            self.min_points_per_sweep,
            self.max_points_per_sweep,
            100.0 * self.share_on_vehicles
        )?;
        writeln!(f, "| vehicles at | labels | mean points | ≥ 20 points |")?;
        writeln!(f, "| --- | ---: | ---: | ---: |")?;
        for r in &self.by_range {
            let or_dash = |v: Option<f64>, scale: f64, unit: &str| {
                v.map_or("–".into(), |v| format!("{:.1}{unit}", scale * v))
            };
            writeln!(
                f,
                "| {}–{} m | {} | {} | {} |",
                r.from_m,
                r.to_m,
                r.vehicles,
                or_dash(r.mean_points, 1.0, ""),
                or_dash(r.well_seen, 100.0, " %"),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_are_binned_by_distance_and_shared_over_all_points() {
        let mut figures = SensorFigures::default();
        assert!(figures.report().is_none());
        figures.add(1000, [(5.0, 100), (15.0, 10), (55.0, 40)]);
        figures.add(3000, [(9.9, 30)]);
        let r = figures.report().unwrap();
        assert_eq!(r.sweeps, 2);
        assert_eq!(r.mean_points_per_sweep, 2000.0);
        assert_eq!(
            (r.min_points_per_sweep, r.max_points_per_sweep),
            (1000, 3000)
        );
        assert!(
            (r.share_on_vehicles - 180.0 / 4000.0).abs() < 1e-12,
            "the far one too"
        );
        assert_eq!(r.by_range[0].vehicles, 2);
        assert_eq!(r.by_range[0].mean_points, Some(65.0));
        assert_eq!(r.by_range[0].well_seen, Some(1.0));
        assert_eq!(r.by_range[1].well_seen, Some(0.0));
        assert_eq!(
            r.by_range[4].mean_points, None,
            "nothing at 40–50 m; 55 m is past the bins"
        );
        assert!(r.to_string().contains("| 0–10 m | 2 | 65.0 | 100.0 % |"));
    }
}
