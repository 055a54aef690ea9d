//! A front pinhole camera and its software rasterizer: sky, textured ground (asphalt, lane
//! paint, sidewalk, grass) found per pixel by ray casting the terrain, and every box in the
//! scene drawn as flat-shaded triangles with a z-buffer, then JPEG-encoded.
//!
//! The camera frame `camera_front` is an optical frame: z forward, x right, y down.

use image::codecs::jpeg::JpegEncoder;
use image::ExtendedColorType;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::scene::{ground_colour, Scene};
use super::SimError;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, RegionOfInterest};
use crate::ros::msgs::std_msgs::Header;

/// Camera parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraConfig {
    pub width_px: u32,
    pub height_px: u32,
    pub horizontal_fov_deg: f64,
    /// Lens position in `base_link` [m]; it looks along `base_link` +x.
    pub mount_xyz_m: [f64; 3],
    pub jpeg_quality: u8,
    /// Nothing farther is drawn [m].
    pub far_m: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width_px: 800,
            height_px: 450,
            horizontal_fov_deg: 70.0,
            mount_xyz_m: [1.6, 0.0, 1.5],
            jpeg_quality: 85,
            far_m: 150.0,
        }
    }
}

const NEAR_M: f64 = 0.1;
/// Spacing of the lattice on which the ground is ray cast exactly [px].
const GROUND_STEP_PX: usize = 4;
const SKY_HORIZON: [f64; 3] = [205.0, 220.0, 235.0];
const SKY_ZENITH: [f64; 3] = [105.0, 150.0, 215.0];

impl CameraConfig {
    fn focal_px(&self) -> f64 {
        self.width_px as f64 / 2.0 / (self.horizontal_fov_deg.to_radians() / 2.0).tan()
    }

    /// `base_link` ← `camera_front`: the mount, with the optical axes (z forward, x right, y down).
    pub fn base_from_camera(&self) -> Isometry3<f64> {
        let axes = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
        let [x, y, z] = self.mount_xyz_m;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_rotation_matrix(&axes),
        )
    }

    /// Calibration of the (distortion-free) camera.
    pub fn camera_info(&self, header: Header) -> CameraInfo {
        let f = self.focal_px();
        let (cx, cy) = (self.width_px as f64 / 2.0, self.height_px as f64 / 2.0);
        CameraInfo {
            header,
            height: self.height_px,
            width: self.width_px,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: RegionOfInterest::default(),
        }
    }

    /// Renders `scene` seen from `map_from_camera`, as RGB8 rows.
    pub fn render(&self, scene: &Scene, map_from_camera: &Isometry3<f64>) -> Vec<u8> {
        let (w, h) = (self.width_px as usize, self.height_px as usize);
        let f = self.focal_px();
        let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
        let mut depth = vec![f64::INFINITY; w * h];
        let mut rgb = vec![0u8; w * h * 3];
        let camera_from_map = map_from_camera.inverse();
        let origin = map_from_camera.translation.vector;
        let sun = Vector3::new(0.45, 0.3, 0.84).normalize();
        for prim in scene.primitives() {
            if (prim.shape.centre - origin).norm() > self.far_m + prim.shape.xy_radius_m() {
                continue;
            }
            let corners = prim.shape.corners();
            let cam: Vec<Vector3<f64>> = corners
                .iter()
                .map(|c| (camera_from_map * Point3::from(*c)).coords)
                .collect();
            if cam.iter().all(|c| c.z < NEAR_M) {
                continue;
            }
            // Faces as corner indices (bit 0: +x, bit 1: +y, bit 2: +z) with outward axes.
            const FACES: [([usize; 4], usize, f64); 6] = [
                ([0, 2, 6, 4], 0, -1.0),
                ([1, 5, 7, 3], 0, 1.0),
                ([0, 4, 5, 1], 1, -1.0),
                ([2, 3, 7, 6], 1, 1.0),
                ([0, 1, 3, 2], 2, -1.0),
                ([4, 6, 7, 5], 2, 1.0),
            ];
            let (s, c) = prim.shape.yaw_rad.sin_cos();
            let axes = [
                Vector3::new(c, s, 0.0),
                Vector3::new(-s, c, 0.0),
                Vector3::z(),
            ];
            for (idx, axis, sign) in FACES {
                let normal = axes[axis] * sign;
                if normal.dot(&(corners[idx[0]] - origin)) >= 0.0 {
                    continue;
                }
                let light = 0.5 + 0.5 * normal.dot(&sun).max(0.0);
                let colour = prim.colour_rgb.map(|v| (v as f64 * light).min(255.0) as u8);
                let poly = clip_near(&idx.map(|k| cam[k]));
                for k in 1..poly.len().saturating_sub(1) {
                    self.fill_triangle(
                        [poly[0], poly[k], poly[k + 1]],
                        colour,
                        f,
                        cx,
                        cy,
                        &mut depth,
                        &mut rgb,
                    );
                }
            }
        }
        let rotation = map_from_camera.rotation;
        let ray = |u: f64, v: f64| {
            let ray_cam = Vector3::new((u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1.0);
            let norm = ray_cam.norm();
            (rotation * (ray_cam / norm), norm)
        };
        // The ground distance on a coarse pixel lattice; pixels between lattice points whose
        // distances agree interpolate it (the terrain is smooth), others solve exactly.
        let (gw, gh) = (w / GROUND_STEP_PX + 2, h / GROUND_STEP_PX + 2);
        let mut coarse = vec![None; gw * gh];
        for gy in 0..gh {
            for gx in 0..gw {
                let (u, v) = ((gx * GROUND_STEP_PX) as f64, (gy * GROUND_STEP_PX) as f64);
                coarse[gy * gw + gx] = scene.terrain().ray_hit(&origin, &ray(u, v).0, self.far_m);
            }
        }
        for v in 0..h {
            let mut guess = None;
            for u in 0..w {
                let (dir, norm) = ray(u as f64, v as f64);
                let i = v * w + u;
                let (gx, gy) = (u / GROUND_STEP_PX, v / GROUND_STEP_PX);
                let corners = [
                    coarse[gy * gw + gx],
                    coarse[gy * gw + gx + 1],
                    coarse[(gy + 1) * gw + gx],
                    coarse[(gy + 1) * gw + gx + 1],
                ];
                let ground = match corners {
                    [Some(a), Some(b), Some(c), Some(d)]
                        if a.max(b).max(c).max(d) < 1.1 * a.min(b).min(c).min(d) =>
                    {
                        let fx = (u % GROUND_STEP_PX) as f64 / GROUND_STEP_PX as f64;
                        let fy = (v % GROUND_STEP_PX) as f64 / GROUND_STEP_PX as f64;
                        Some(
                            (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy,
                        )
                    }
                    [None, None, None, None] if dir.z > 0.0 => None,
                    _ => scene
                        .terrain()
                        .ray_hit_near(&origin, &dir, self.far_m, guess),
                };
                guess = ground;
                let colour = match ground {
                    Some(t) if t / norm < depth[i] => {
                        let p = origin + dir * t;
                        let base = ground_colour(scene.surface().at(p.x, p.y));
                        let grain = ((p.x * 7.3).floor() as i64 * 31
                            + (p.y * 7.3).floor() as i64 * 17)
                            .rem_euclid(9) as f64
                            - 4.0;
                        let fog = 1.0 - (-t / 220.0).exp();
                        [0, 1, 2].map(|k| {
                            ((base[k] as f64 + grain) * (1.0 - fog) + SKY_HORIZON[k] * fog)
                                .clamp(0.0, 255.0) as u8
                        })
                    }
                    None if depth[i].is_infinite() => {
                        let up = dir.z.clamp(0.0, 1.0).sqrt();
                        [0, 1, 2].map(|k| (SKY_HORIZON[k] * (1.0 - up) + SKY_ZENITH[k] * up) as u8)
                    }
                    _ => continue,
                };
                rgb[i * 3..i * 3 + 3].copy_from_slice(&colour);
            }
        }
        rgb
    }

    #[allow(clippy::too_many_arguments)]
    fn fill_triangle(
        &self,
        tri: [Vector3<f64>; 3],
        colour: [u8; 3],
        f: f64,
        cx: f64,
        cy: f64,
        depth: &mut [f64],
        rgb: &mut [u8],
    ) {
        let (w, h) = (self.width_px as usize, self.height_px as usize);
        let p = tri.map(|v| (cx + f * v.x / v.z, cy + f * v.y / v.z, 1.0 / v.z));
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
        if area.abs() < 1e-9 {
            return;
        }
        let min_x = p
            .iter()
            .map(|q| q.0)
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let max_x = (p
            .iter()
            .map(|q| q.0)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            .max(0.0) as usize)
            .min(w);
        let min_y = p
            .iter()
            .map(|q| q.1)
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let max_y = (p
            .iter()
            .map(|q| q.1)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            .max(0.0) as usize)
            .min(h);
        for y in min_y..max_y {
            for x in min_x..max_x {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let edge = |a: (f64, f64, f64), b: (f64, f64, f64)| {
                    ((b.0 - a.0) * (py - a.1) - (b.1 - a.1) * (px - a.0)) / area
                };
                let (w0, w1, w2) = (edge(p[1], p[2]), edge(p[2], p[0]), edge(p[0], p[1]));
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = 1.0 / (w0 * p[0].2 + w1 * p[1].2 + w2 * p[2].2);
                let i = y * w + x;
                if z < depth[i] {
                    depth[i] = z;
                    rgb[i * 3..i * 3 + 3].copy_from_slice(&colour);
                }
            }
        }
    }

    /// The rendered frame as a JPEG `sensor_msgs/CompressedImage`.
    pub fn capture(
        &self,
        scene: &Scene,
        map_from_camera: &Isometry3<f64>,
        header: Header,
    ) -> Result<CompressedImage, SimError> {
        let rgb = self.render(scene, map_from_camera);
        let mut data = Vec::new();
        JpegEncoder::new_with_quality(&mut data, self.jpeg_quality)
            .encode(&rgb, self.width_px, self.height_px, ExtendedColorType::Rgb8)
            .map_err(SimError::Jpeg)?;
        Ok(CompressedImage {
            header,
            format: "jpeg".into(),
            data,
        })
    }
}

/// The part of a convex polygon (camera frame) in front of the near plane.
fn clip_near(poly: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (ina, inb) = (a.z >= NEAR_M, b.z >= NEAR_M);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let u = (NEAR_M - a.z) / (b.z - a.z);
            out.push(a + (b - a) * u);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scene::{Owner, Primitive};
    use crate::sim::shape::OrientedBox;
    use crate::sim::world::{StaticKind, World};
    use nalgebra::Vector2;

    #[test]
    fn optical_frame_looks_along_base_x_with_y_down() {
        let cam = CameraConfig::default();
        let r = cam.base_from_camera().rotation;
        assert!(
            (r * Vector3::z() - Vector3::x()).norm() < 1e-12,
            "z forward"
        );
        assert!((r * Vector3::x() + Vector3::y()).norm() < 1e-12, "x right");
        assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-12, "y down");
        let info = cam.camera_info(Header::default());
        // 70° horizontal field of view on 800 px: fx = 400 / tan 35°.
        assert!((info.k[0] - 400.0 / 35f64.to_radians().tan()).abs() < 1e-9);
        assert_eq!(
            (info.width, info.height, info.k[2], info.k[5]),
            (800, 450, 400.0, 225.0)
        );
    }

    #[test]
    fn renders_sky_ground_and_an_occluding_box_where_the_pinhole_model_puts_them() {
        let world = World::flat_empty();
        let cam = CameraConfig::default();
        // A red wall 10 m ahead, 2 m wide, 0–3 m high.
        let wall = Primitive {
            shape: OrientedBox {
                centre: Vector3::new(10.0, 0.0, 1.5),
                half_m: Vector3::new(0.5, 1.0, 1.5),
                yaw_rad: 0.0,
            },
            velocity: Vector2::zeros(),
            owner: Owner::Static(StaticKind::Building),
            mean_free_path_m: None,
            reflectivity: 0.3,
            colour_rgb: [220, 20, 20],
        };
        let scene = Scene::from_primitives(
            &world.terrain,
            &world.surface,
            vec![wall],
            Vector2::zeros(),
            100.0,
            0.0,
        );
        // The lens at (0, 0, 1.5 m) looking along +x.
        let map_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.5),
            cam.base_from_camera().rotation,
        );
        let rgb = cam.render(&scene, &map_from_camera);
        let px = |u: usize, v: usize| {
            let i = (v * 800 + u) * 3;
            [rgb[i], rgb[i + 1], rgb[i + 2]]
        };
        let info = cam.camera_info(Header::default());
        let f = info.k[0];
        let red = |c: [u8; 3]| c[0] > 100 && c[1] < 60 && c[2] < 60;
        assert!(
            red(px(400, 225)),
            "wall at the image centre: {:?}",
            px(400, 225)
        );
        // The wall's left edge (y = +1 m at x = 9.5 m) projects to u = 400 − f/9.5.
        let edge_u = 400.0 - f / 9.5;
        assert!(red(px((edge_u + 3.0) as usize, 225)) && !red(px((edge_u - 3.0) as usize, 225)));
        let sky = px(400, 5);
        assert!(sky[2] > sky[0] && sky[2] > 180, "sky at the top: {sky:?}");
        let ground = px(400, 445);
        assert!(
            !red(ground) && ground[2] < 200,
            "ground at the bottom: {ground:?}"
        );
        let jpeg = cam
            .capture(&scene, &map_from_camera, Header::default())
            .unwrap();
        let decoded = image::load_from_memory(&jpeg.data).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (800, 450));
        assert_eq!(jpeg.format, "jpeg");
    }
}
