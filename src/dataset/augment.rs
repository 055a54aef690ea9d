//! Training-time augmentation of one BEV example, so that the same weights hold on inputs the
//! simulator does not make: frames without a map (most stacks have none), fewer past sweeps (a
//! node just started, a dataset of single snapshots), sparser sensors and clouds that cover only
//! a front field of view. Each is applied to the dense `[C, H, W]` tensor the front end built
//! and to its labels, with a probability of its own; all probabilities are 0 by default, so a
//! recipe without an `augment:` section trains as before.
//!
//! The paper trains on one sensor with a map in every frame (§IV); these are ours, for the
//! real-sensor gap (`docs/results.md`).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::examples::ExampleCamera;

use crate::bev::VoxelizerConfig;
use crate::config::ConfigError;
use crate::model::labels::ActorLabel;

/// Largest camera mounting jitter accepted [deg], [m].
const MAX_CAMERA_JITTER_DEG: f64 = 10.0;
const MAX_CAMERA_JITTER_M: f64 = 1.0;

/// `train.augment:` section: each augmentation's probability per example, and its extent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Augmentation {
    /// The map's `road` and `lane` channels zeroed (its elevation still subtracted).
    pub map_dropout: f64,
    /// Share of the training frames built, once when they are cached, exactly as the node
    /// builds a frame with no map: road and lane zero, and the ground estimated from the
    /// returns (`bev.ground`) instead of the map's elevation.
    pub map_free: f64,
    /// Mirrored about `base_link`'s x axis (y → −y, yaw → −yaw, futures too). Needs a grid
    /// symmetric in y.
    pub lateral_flip: f64,
    /// Only the newest k sweeps kept, k uniform in 1..max_sweeps (the older channels zeroed, as
    /// the front end leaves sweeps it has not received).
    pub sweep_dropout: f64,
    /// Only the newest sweep kept: a node's first frame, or a dataset of single snapshots (the
    /// real development frames' bags hold one sweep each). `sweep_dropout` keeps one sweep in
    /// only one of every `max_sweeps − 1` examples it thins.
    pub single_sweep: f64,
    /// LiDAR voxels removed at random, at a rate uniform in `[0, cell_dropout_max_rate]`: a
    /// sensor with fewer beams, or darker paint.
    pub cell_dropout: f64,
    pub cell_dropout_max_rate: f64,
    /// Only a front field of view of `fov_crop_deg` kept (KITTI-style clouds cropped to a
    /// camera); labels centred outside it are dropped.
    pub fov_crop: f64,
    pub fov_crop_deg: f64,
    /// The example's camera removed: the same weights must run LiDAR + map only when a camera
    /// is missing or late (its images are already up to a camera period older than the sweep).
    pub camera_dropout: f64,
    /// The camera's mounting perturbed by a rotation of up to this much about each axis [deg]
    /// and a shift of up to `camera_jitter_m` along each [m], uniformly: calibration error.
    pub camera_jitter_deg: f64,
    pub camera_jitter_m: f64,
}

impl Default for Augmentation {
    fn default() -> Self {
        Self {
            map_dropout: 0.0,
            map_free: 0.0,
            lateral_flip: 0.0,
            sweep_dropout: 0.0,
            single_sweep: 0.0,
            cell_dropout: 0.0,
            cell_dropout_max_rate: 0.5,
            fov_crop: 0.0,
            fov_crop_deg: 90.0,
            camera_dropout: 0.0,
            camera_jitter_deg: 0.0,
            camera_jitter_m: 0.0,
        }
    }
}

impl Augmentation {
    /// Probabilities in [0, 1], extents in range, and a grid the flip maps onto itself.
    pub fn validate(&self, bev: &VoxelizerConfig) -> Result<(), ConfigError> {
        let bad = |what: &str| Err(ConfigError::Invalid(format!("train.augment.{what}")));
        for (name, p) in [
            ("map_dropout", self.map_dropout),
            ("map_free", self.map_free),
            ("lateral_flip", self.lateral_flip),
            ("sweep_dropout", self.sweep_dropout),
            ("single_sweep", self.single_sweep),
            ("cell_dropout", self.cell_dropout),
            ("fov_crop", self.fov_crop),
            ("camera_dropout", self.camera_dropout),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return bad(&format!(
                    "{name} is a probability: expected 0 to 1, got {p}"
                ));
            }
        }
        if !(0.0..1.0).contains(&self.cell_dropout_max_rate) {
            return bad("cell_dropout_max_rate must be in [0, 1)");
        }
        if !(self.fov_crop_deg > 0.0 && self.fov_crop_deg < 360.0) {
            return bad("fov_crop_deg must be in (0, 360)");
        }
        if !(0.0..=MAX_CAMERA_JITTER_DEG).contains(&self.camera_jitter_deg) {
            return bad(&format!(
                "camera_jitter_deg must be in [0, {MAX_CAMERA_JITTER_DEG}]"
            ));
        }
        if !(0.0..=MAX_CAMERA_JITTER_M).contains(&self.camera_jitter_m) {
            return bad(&format!(
                "camera_jitter_m must be in [0, {MAX_CAMERA_JITTER_M}]"
            ));
        }
        if self.lateral_flip > 0.0 && bev.grid.y_min_m != -bev.grid.y_max_m {
            return bad("lateral_flip needs bev.grid.y_min_m = -bev.grid.y_max_m");
        }
        if self.map_dropout > 0.0 && !bev.map_channels {
            return bad("map_dropout needs bev.map_channels");
        }
        Ok(())
    }

    /// Whether any augmentation can fire.
    pub fn is_active(&self) -> bool {
        [
            self.map_dropout,
            self.lateral_flip,
            self.sweep_dropout,
            self.single_sweep,
            self.cell_dropout,
            self.fov_crop,
            self.camera_dropout,
            self.camera_jitter_deg,
            self.camera_jitter_m,
        ]
        .iter()
        .any(|&p| p > 0.0)
    }

    /// Augments one example in place: `bev` is its dense `[C, H, W]` tensor laid out as `config`
    /// says, `labels` in `base_link`, `camera` its camera if it has one (mirrored with a flip,
    /// or dropped when it cannot be).
    pub fn apply(
        &self,
        config: &VoxelizerConfig,
        bev: &mut [f32],
        labels: &mut Vec<ActorLabel>,
        camera: &mut Option<ExampleCamera>,
        rng: &mut impl Rng,
    ) {
        let layout = Layout::of(config);
        debug_assert_eq!(bev.len(), layout.channels * layout.cells());
        if rng.random_bool(self.map_dropout) {
            if let Some(road) = config.road_channel() {
                bev[road * layout.cells()..(road + 2) * layout.cells()].fill(0.0);
            }
        }
        // Drawn only when asked for, so recipes without it keep their random streams.
        let single = self.single_sweep > 0.0 && rng.random_bool(self.single_sweep);
        if single || (rng.random_bool(self.sweep_dropout) && config.max_sweeps > 1) {
            let kept = if single {
                1
            } else {
                rng.random_range(1..config.max_sweeps)
            };
            bev[kept * layout.z_bins * layout.cells()..layout.lidar_channels * layout.cells()]
                .fill(0.0);
        }
        if rng.random_bool(self.cell_dropout) {
            let rate = rng.random_range(0.0..=self.cell_dropout_max_rate);
            for v in bev[..layout.lidar_channels * layout.cells()]
                .iter_mut()
                .filter(|v| **v != 0.0)
            {
                if rng.random_bool(rate) {
                    *v = 0.0;
                }
            }
        }
        if rng.random_bool(self.fov_crop) {
            let half_fov_rad = (self.fov_crop_deg / 2.0).to_radians() as f32;
            let outside = |x_m: f32, y_m: f32| y_m.atan2(x_m).abs() > half_fov_rad;
            let grid = &config.grid;
            for r in 0..layout.rows {
                for c in 0..layout.cols {
                    let x_m = grid.x_min_m + (r as f32 + 0.5) * grid.resolution_m;
                    let y_m = grid.y_min_m + (c as f32 + 0.5) * grid.resolution_m;
                    if outside(x_m, y_m) {
                        for channel in 0..layout.lidar_channels {
                            bev[channel * layout.cells() + r * layout.cols + c] = 0.0;
                        }
                    }
                }
            }
            labels.retain(|l| !outside(l.bbox.x_m, l.bbox.y_m));
        }
        if rng.random_bool(self.lateral_flip) {
            *camera = camera.take().and_then(|c| mirrored(&c));
            for row in bev.chunks_exact_mut(layout.cols) {
                row.reverse();
            }
            for label in labels.iter_mut() {
                label.bbox.y_m = -label.bbox.y_m;
                label.bbox.yaw_rad = -label.bbox.yaw_rad;
                for [_, y_m, yaw_rad] in &mut label.future {
                    *y_m = -*y_m;
                    *yaw_rad = -*yaw_rad;
                }
            }
        }
        // Drawn only for an example with a camera, so LiDAR-only recipes keep their streams.
        if camera.is_some() {
            if rng.random_bool(self.camera_dropout) {
                *camera = None;
            } else if let Some(c) = camera.as_mut() {
                self.jitter(c, rng);
            }
        }
    }

    /// Perturbs `camera`'s mounting by the configured jitter (nothing drawn without one).
    fn jitter(&self, camera: &mut ExampleCamera, rng: &mut impl Rng) {
        if self.camera_jitter_deg == 0.0 && self.camera_jitter_m == 0.0 {
            return;
        }
        let mut draw = |extent: f64| {
            Vector3::from_fn(|_, _| {
                if extent > 0.0 {
                    rng.random_range(-extent..=extent)
                } else {
                    0.0
                }
            })
        };
        let rotation = draw(self.camera_jitter_deg.to_radians());
        let shift = draw(self.camera_jitter_m);
        let base_from_true_base = Isometry3::new(shift, rotation);
        camera.camera_from_base *= base_from_true_base;
    }
}

/// `camera` for the example mirrored about `base_link`'s x axis (y → −y): the image mirrored
/// left to right, its optical x axis with it, and its calibration; `None` when the calibration
/// cannot be mirrored.
fn mirrored(camera: &ExampleCamera) -> Option<ExampleCamera> {
    let intrinsics = camera.intrinsics.mirrored()?;
    let mut image = camera.image.clone();
    let width = image.width as usize;
    for row in image.rgb.chunks_exact_mut(3 * width) {
        for col in 0..width / 2 {
            let (left, right) = (3 * col, 3 * (width - 1 - col));
            for channel in 0..3 {
                row.swap(left + channel, right + channel);
            }
        }
    }
    // camera_from_base' = M · camera_from_base · F: F mirrors base y, M optical x; both
    // reflections together are a rotation.
    let base_mirror = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let optical_mirror = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0));
    let rotation = optical_mirror
        * camera
            .camera_from_base
            .rotation
            .to_rotation_matrix()
            .matrix()
        * base_mirror;
    let translation = optical_mirror * camera.camera_from_base.translation.vector;
    Some(ExampleCamera {
        image,
        intrinsics,
        camera_from_base: Isometry3::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation)),
        ),
    })
}

/// The tensor's shape in the terms the augmentations need.
struct Layout {
    channels: usize,
    lidar_channels: usize,
    z_bins: usize,
    rows: usize,
    cols: usize,
}

impl Layout {
    fn of(config: &VoxelizerConfig) -> Self {
        Self {
            channels: config.channels(),
            lidar_channels: config.max_sweeps * config.z_bins(),
            z_bins: config.z_bins(),
            rows: config.grid.rows(),
            cols: config.grid.cols(),
        }
    }

    fn cells(&self) -> usize {
        self.rows * self.cols
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bev::voxelizer::tests::small_config;
    use crate::bev::BevGeometry;
    use crate::boxes::BevBox;
    use rand::SeedableRng;

    /// The voxelizer tests' 2 sweeps × 2 z bins + 2 map channels on a 4 × 4 grid of 1 m
    /// cells, moved to ±2 m in x too so the ego sits at its centre.
    fn config() -> VoxelizerConfig {
        let small = small_config();
        VoxelizerConfig {
            grid: BevGeometry {
                x_min_m: -2.0,
                x_max_m: 2.0,
                ..small.grid
            },
            ..small
        }
    }

    fn label(x_m: f32, y_m: f32, yaw_rad: f32) -> ActorLabel {
        ActorLabel {
            bbox: BevBox::new(x_m, y_m, 4.0, 2.0, yaw_rad),
            class: None,
            future: vec![[x_m + 1.0, y_m + 0.5, yaw_rad + 0.1]],
            future_valid: vec![true],
        }
    }

    fn only(augmentation: impl FnOnce(&mut Augmentation)) -> Augmentation {
        let mut a = Augmentation::default();
        augmentation(&mut a);
        a
    }

    /// `augmentation` once on the test grid, with a fixed seed.
    fn apply_once(augmentation: &Augmentation, bev: &mut [f32], labels: &mut Vec<ActorLabel>) {
        augmentation.apply(
            &config(),
            bev,
            labels,
            &mut None,
            &mut rand::rngs::StdRng::seed_from_u64(0),
        );
    }

    /// A 6 × 4 px camera at (1, 0.5, 1.5) m in `base_link`, looking along x yawed 10° left.
    fn camera() -> ExampleCamera {
        use crate::camera::{CameraImage, CameraIntrinsics};
        let axes = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
        let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians());
        let base_from_camera = Isometry3::from_parts(
            Translation3::new(1.0, 0.5, 1.5),
            UnitQuaternion::from_rotation_matrix(&(yaw * axes)),
        );
        ExampleCamera {
            image: CameraImage {
                width: 6,
                height: 4,
                rgb: (0..72).collect(),
                ..CameraImage::default()
            },
            intrinsics: CameraIntrinsics::pinhole("cam", [6, 4], [3.0, 3.0], [2.4, 1.5]).unwrap(),
            camera_from_base: base_from_camera.inverse(),
        }
    }

    /// Where `camera` sees `base_point` [px], if it does.
    fn pixel(camera: &ExampleCamera, base_point: [f64; 3]) -> Option<[f64; 2]> {
        let optical = camera.camera_from_base * nalgebra::Point3::from(base_point);
        camera
            .intrinsics
            .project_raw(&optical)
            .map(|uv| [uv.x, uv.y])
    }

    #[test]
    fn a_flip_mirrors_the_camera_so_it_sees_the_mirrored_point_where_its_mirrored_image_shows_it() {
        let original = camera();
        let a = only(|a| a.lateral_flip = 1.0);
        let mut flipped = Some(original.clone());
        let (mut bev, mut labels) = (ones(), vec![]);
        a.apply(
            &config(),
            &mut bev,
            &mut labels,
            &mut flipped,
            &mut rand::rngs::StdRng::seed_from_u64(0),
        );
        let flipped = flipped.expect("an ideal pinhole mirrors");
        for [x, y, z] in [[8.0, 1.0, 1.0], [6.0, -0.5, 2.0]] {
            let [u, v] = pixel(&original, [x, y, z]).expect("in view");
            let [u_f, v_f] = pixel(&flipped, [x, -y, z]).expect("in view after the flip");
            assert!((u_f - (5.0 - u)).abs() < 1e-9 && (v_f - v).abs() < 1e-9);
        }
        // Pixel (row 1, col 0) now holds what (row 1, col 5) held.
        let at = |c: &ExampleCamera, row: usize, col: usize| c.image.rgb[3 * (6 * row + col)];
        assert_eq!(at(&flipped, 1, 0), at(&original, 1, 5));
    }

    #[test]
    fn camera_dropout_removes_the_camera_and_jitter_moves_it_within_bounds() {
        let drop = only(|a| a.camera_dropout = 1.0);
        let mut camera_slot = Some(camera());
        let (mut bev, mut labels) = (ones(), vec![]);
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        drop.apply(&config(), &mut bev, &mut labels, &mut camera_slot, &mut rng);
        assert!(camera_slot.is_none());

        let jitter = only(|a| {
            a.camera_jitter_deg = 2.0;
            a.camera_jitter_m = 0.1;
        });
        let mut jittered = Some(camera());
        jitter.apply(&config(), &mut bev, &mut labels, &mut jittered, &mut rng);
        let moved = jittered.unwrap().camera_from_base.inverse();
        let mounted = camera().camera_from_base.inverse();
        let shift_m = (moved.translation.vector - mounted.translation.vector).norm();
        let turn_rad = moved.rotation.angle_to(&mounted.rotation);
        assert!(
            shift_m > 0.0 && shift_m <= 0.1 * 3f64.sqrt() + 0.2,
            "{shift_m}"
        );
        assert!(
            turn_rad > 0.0 && turn_rad <= 2f64.to_radians() * 3f64.sqrt(),
            "{turn_rad}"
        );
        assert!(Augmentation {
            camera_jitter_deg: 20.0,
            ..Augmentation::default()
        }
        .validate(&config())
        .is_err());
    }

    fn ones() -> Vec<f32> {
        vec![1.0; 6 * 16]
    }

    fn channel_sums(bev: &[f32]) -> Vec<f32> {
        bev.chunks(16).map(|c| c.iter().sum()).collect()
    }

    #[test]
    fn defaults_change_nothing() {
        let (mut bev, mut labels) = (ones(), vec![label(1.0, 1.0, 0.3)]);
        let a = Augmentation::default();
        assert!(!a.is_active());
        apply_once(&a, &mut bev, &mut labels);
        assert_eq!((bev, labels), (ones(), vec![label(1.0, 1.0, 0.3)]));
    }

    #[test]
    fn map_dropout_zeroes_only_the_map_channels() {
        let (mut bev, mut labels) = (ones(), vec![]);
        let a = only(|a| a.map_dropout = 1.0);
        apply_once(&a, &mut bev, &mut labels);
        assert_eq!(channel_sums(&bev), [16.0, 16.0, 16.0, 16.0, 0.0, 0.0]);
    }

    #[test]
    fn sweep_dropout_keeps_the_newest_sweep_and_the_map() {
        for a in [
            only(|a| a.sweep_dropout = 1.0),
            only(|a| a.single_sweep = 1.0),
        ] {
            let (mut bev, mut labels) = (ones(), vec![]);
            apply_once(&a, &mut bev, &mut labels);
            assert_eq!(channel_sums(&bev), [16.0, 16.0, 0.0, 0.0, 16.0, 16.0]);
        }
    }

    #[test]
    fn lateral_flip_mirrors_cells_and_labels_and_twice_is_identity() {
        let bev: Vec<f32> = (0..6 * 16).map(|i| i as f32).collect();
        let (mut flipped, mut labels) = (bev.clone(), vec![label(1.0, 1.5, 0.3)]);
        let a = only(|a| a.lateral_flip = 1.0);
        let mut rng = rand::rngs::StdRng::seed_from_u64(0);
        a.apply(&config(), &mut flipped, &mut labels, &mut None, &mut rng);
        // Row 0 of channel 0 held columns 0..4 (y = −2..2 m): now y = +2..−2.
        assert_eq!(flipped[..4], [3.0, 2.0, 1.0, 0.0]);
        let l = &labels[0];
        assert_eq!((l.bbox.x_m, l.bbox.y_m, l.bbox.yaw_rad), (1.0, -1.5, -0.3));
        assert_eq!(l.future[0], [2.0, -2.0, -0.4]);
        a.apply(&config(), &mut flipped, &mut labels, &mut None, &mut rng);
        assert_eq!((flipped, labels), (bev, vec![label(1.0, 1.5, 0.3)]));
    }

    #[test]
    fn fov_crop_clears_what_lies_behind_and_its_labels() {
        let (mut bev, mut labels) = (ones(), vec![label(1.5, 0.0, 0.0), label(-1.5, 0.0, 0.0)]);
        let a = only(|a| a.fov_crop = 1.0);
        apply_once(&a, &mut bev, &mut labels);
        assert_eq!(labels.len(), 1, "the label behind the ego is gone");
        assert_eq!(labels[0].bbox.x_m, 1.5);
        // ±45°: of the 16 cell centres (±0.5, ±1.5 m), those with x ≥ |y|: 6 of them.
        assert_eq!(channel_sums(&bev), [6.0, 6.0, 6.0, 6.0, 16.0, 16.0]);
    }

    #[test]
    fn cell_dropout_removes_only_lidar_values() {
        let (mut bev, mut labels) = (ones(), vec![]);
        let a = only(|a| {
            a.cell_dropout = 1.0;
            a.cell_dropout_max_rate = 0.9;
        });
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..5 {
            a.apply(&config(), &mut bev, &mut labels, &mut None, &mut rng);
        }
        let sums = channel_sums(&bev);
        assert!(sums[..4].iter().sum::<f32>() < 64.0, "{sums:?}");
        assert_eq!(sums[4..], [16.0, 16.0]);
    }

    #[test]
    fn validation_names_the_bad_key() {
        let bad = only(|a| a.map_dropout = 1.5);
        let err = bad.validate(&config()).unwrap_err().to_string();
        assert!(err.contains("train.augment.map_dropout"), "{err}");
        let mut lopsided = config();
        lopsided.grid.y_min_m = -3.0;
        let flip = only(|a| a.lateral_flip = 0.5);
        assert!(flip.validate(&lopsided).is_err());
        assert!(flip.validate(&config()).is_ok());
    }
}
