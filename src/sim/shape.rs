//! Solid shapes: yawed boxes (the one primitive the sensors intersect) and the multi-box
//! silhouettes of vehicle classes (wheels, body, cabin / cargo box), so a vehicle's LiDAR
//! returns and camera image are not those of a plain cuboid.

use nalgebra::{Vector2, Vector3};

pub use crate::boxes::VehicleClass;

/// A box of half extents `half_m` (along its heading, across, up), centred at `centre`,
/// rotated `yaw_rad` about +z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    pub centre: Vector3<f64>,
    pub half_m: Vector3<f64>,
    pub yaw_rad: f64,
}

impl OrientedBox {
    /// Map-frame vector `v` in box axes.
    fn local_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.yaw_rad.sin_cos();
        Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
    }

    fn map_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.yaw_rad.sin_cos();
        Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
    }

    /// First hit of the ray `origin + t·dir` (t in [0, `max_t`]) with the surface: the distance
    /// and the outward unit normal (map frame). Origins inside the box hit nothing.
    pub fn ray_hit(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_t: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        self.ray_span(origin, dir)
            .filter(|&(t_in, _, _)| t_in <= max_t)
            .map(|(t_in, _, normal)| (t_in, normal))
    }

    /// Where the ray `origin + t·dir` (t ≥ 0) enters and leaves the box, and the outward unit
    /// normal where it enters (map frame). Origins inside the box give `None`.
    pub fn ray_span(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
    ) -> Option<(f64, f64, Vector3<f64>)> {
        let o = self.local_vector(&(origin - self.centre));
        let d = self.local_vector(dir);
        let (mut t_near, mut t_far, mut axis, mut sign) = (0.0f64, f64::INFINITY, usize::MAX, 0.0);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k].abs() > self.half_m[k] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[k];
            let (mut t0, mut t1) = (
                (-self.half_m[k] - o[k]) * inv,
                (self.half_m[k] - o[k]) * inv,
            );
            let mut s = -1.0;
            if t0 > t1 {
                std::mem::swap(&mut t0, &mut t1);
                s = 1.0;
            }
            if t0 > t_near {
                t_near = t0;
                axis = k;
                sign = s;
            }
            t_far = t_far.min(t1);
            if t_near > t_far {
                return None;
            }
        }
        if axis == usize::MAX {
            return None;
        }
        let mut n = Vector3::zeros();
        n[axis] = sign;
        Some((t_near, t_far, self.map_vector(&n)))
    }

    /// Whether map point `p` lies inside the box grown by `margin_m` on every side.
    pub fn contains(&self, p: &Vector3<f64>, margin_m: f64) -> bool {
        let l = self.local_vector(&(p - self.centre));
        (0..3).all(|k| l[k].abs() <= self.half_m[k] + margin_m)
    }

    /// Radius of the vertical cylinder around the centre that holds the box [m].
    pub fn xy_radius_m(&self) -> f64 {
        self.half_m.x.hypot(self.half_m.y)
    }

    /// The eight corners in the map frame.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        let mut out = [Vector3::zeros(); 8];
        for (i, c) in out.iter_mut().enumerate() {
            let sx = if i & 1 == 0 { -1.0 } else { 1.0 };
            let sy = if i & 2 == 0 { -1.0 } else { 1.0 };
            let sz = if i & 4 == 0 { -1.0 } else { 1.0 };
            let local = Vector3::new(sx * self.half_m.x, sy * self.half_m.y, sz * self.half_m.z);
            *c = self.centre + self.map_vector(&local);
        }
        out
    }

    /// This box, given in a vehicle frame, placed in `map` for a vehicle frame at `origin`
    /// heading `yaw_rad`.
    pub fn placed(&self, origin: &Vector3<f64>, yaw_rad: f64) -> Self {
        let (s, c) = yaw_rad.sin_cos();
        let p = self.centre;
        Self {
            centre: origin + Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z),
            half_m: self.half_m,
            yaw_rad: self.yaw_rad + yaw_rad,
        }
    }
}

/// The simulator's size ranges per class.
impl VehicleClass {
    /// (min, max) of length, width and height [m]: European cars (3.6–5.0 m), panel vans,
    /// rigid trucks and 10–12.5 m city buses.
    pub fn size_ranges_m(self) -> [(f64, f64); 3] {
        match self {
            Self::Car => [(3.6, 5.0), (1.65, 1.95), (1.40, 1.70)],
            Self::Van => [(4.8, 6.0), (1.90, 2.10), (1.95, 2.60)],
            Self::Truck => [(6.5, 10.0), (2.30, 2.55), (3.00, 3.80)],
            Self::Bus => [(10.0, 12.5), (2.50, 2.55), (3.00, 3.40)],
        }
    }

    /// (mean, standard deviation, min, max) of length, width and height [m] for
    /// [`super::VehicleSizes::Datasets`]: between KITTI's and nuScenes' class means (KITTI
    /// car 3.9 × 1.6 × 1.5, van 5.1 × 1.9 × 2.2, truck 10.1 × 2.6 × 3.3; nuScenes car
    /// 4.6 × 2.0 × 1.7, truck 6.9 × 2.5 × 2.8, bus 11.0 × 2.9 × 3.5), the spread covering both.
    pub fn size_statistics_m(self) -> [(f64, f64, f64, f64); 3] {
        match self {
            Self::Car => [
                (4.25, 0.55, 3.2, 5.4),
                (1.78, 0.16, 1.45, 2.10),
                (1.58, 0.16, 1.30, 2.00),
            ],
            Self::Van => [
                (5.1, 0.45, 4.3, 6.2),
                (1.95, 0.12, 1.75, 2.20),
                (2.2, 0.20, 1.80, 2.70),
            ],
            Self::Truck => [
                (8.0, 1.5, 5.5, 12.0),
                (2.45, 0.12, 2.20, 2.60),
                (3.1, 0.35, 2.50, 3.90),
            ],
            Self::Bus => [
                (11.2, 0.8, 9.5, 13.0),
                (2.55, 0.05, 2.45, 2.60),
                (3.2, 0.15, 2.90, 3.60),
            ],
        }
    }
}

/// The boxes of a vehicle of `class` and bounding size `size_m` (l, w, h), in the vehicle frame:
/// origin at the centre of the bounding box's footprint on the ground, x forward, z up.
pub fn vehicle_parts(class: VehicleClass, size_m: Vector3<f64>) -> Vec<OrientedBox> {
    let (l, w, h) = (size_m.x, size_m.y, size_m.z);
    let part = |x0: f64, x1: f64, width: f64, z0: f64, z1: f64| OrientedBox {
        centre: Vector3::new(0.5 * (x0 + x1), 0.0, 0.5 * (z0 + z1)),
        half_m: Vector3::new(0.5 * (x1 - x0), 0.5 * width, 0.5 * (z1 - z0)),
        yaw_rad: 0.0,
    };
    let wheel_r = match class {
        VehicleClass::Car => 0.32,
        VehicleClass::Van => 0.36,
        _ => 0.5,
    };
    let axle_x = l / 2.0 - wheel_r - 0.45;
    let mut parts: Vec<OrientedBox> = [-1.0, 1.0]
        .into_iter()
        .flat_map(|sx: f64| [-1.0, 1.0].map(|sy: f64| (sx, sy)))
        .map(|(sx, sy)| OrientedBox {
            centre: Vector3::new(sx * axle_x, sy * (w / 2.0 - 0.13), wheel_r),
            half_m: Vector3::new(wheel_r, 0.13, wheel_r),
            yaw_rad: 0.0,
        })
        .collect();
    let (hl, hw) = (l / 2.0, w - 0.04);
    match class {
        VehicleClass::Car => {
            let belt = 0.56 * h;
            parts.push(part(-hl, hl, hw, 0.28, belt));
            parts.push(part(-0.32 * l, 0.22 * l, 0.86 * w, belt, h));
        }
        VehicleClass::Van => {
            let belt = 0.45 * h;
            parts.push(part(-hl, hl, hw, 0.33, belt));
            parts.push(part(-hl, 0.30 * l, w, belt, h));
        }
        VehicleClass::Truck => {
            parts.push(part(-hl + 0.2, hl - 0.2, 0.8 * w, 0.5, 1.1));
            parts.push(part(hl - 2.2, hl, w, 0.6, 0.82 * h));
            parts.push(part(-hl, hl - 2.5, w, 1.1, h));
        }
        VehicleClass::Bus => {
            parts.push(part(-hl, hl, w, 0.35, h - 0.25));
            parts.push(part(-0.2 * l, 0.15 * l, 0.7 * w, h - 0.25, h));
        }
    }
    parts
}

/// The footprint corners of a box centred at `centre` with size (l, w) and heading `yaw_rad`.
pub fn footprint(
    centre: Vector2<f64>,
    length_m: f64,
    width_m: f64,
    yaw_rad: f64,
) -> [Vector2<f64>; 4] {
    let (s, c) = yaw_rad.sin_cos();
    let (a, b) = (
        Vector2::new(c, s) * (length_m / 2.0),
        Vector2::new(-s, c) * (width_m / 2.0),
    );
    [
        centre + a + b,
        centre + a - b,
        centre - a - b,
        centre - a + b,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_the_near_face_with_its_normal() {
        let b = OrientedBox {
            centre: Vector3::new(10.0, 0.0, 1.0),
            half_m: Vector3::new(2.0, 1.0, 1.0),
            yaw_rad: std::f64::consts::FRAC_PI_2,
        };
        // Turned 90°: the box spans x ∈ [9, 11], y ∈ [-2, 2].
        let (t, n) = b
            .ray_hit(&Vector3::new(0.0, 0.0, 1.0), &Vector3::x(), 100.0)
            .unwrap();
        assert!((t - 9.0).abs() < 1e-9);
        assert!((n - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-9);
        assert!(b
            .ray_hit(&Vector3::new(0.0, 3.0, 1.0), &Vector3::x(), 100.0)
            .is_none());
        assert!(b
            .ray_hit(&Vector3::new(0.0, 0.0, 1.0), &Vector3::x(), 8.0)
            .is_none());
        // The ray leaves through the far face, 2 m on; a slanted one crosses less of the box.
        let (t_in, t_out, _) = b
            .ray_span(&Vector3::new(0.0, 0.0, 1.0), &Vector3::x())
            .unwrap();
        assert!((t_in - 9.0).abs() < 1e-9 && (t_out - 11.0).abs() < 1e-9);
        // Falling 0.2 m per metre from 1.9 m up, it enters at x = 9 and leaves through the
        // bottom at x = 9.5.
        let down = Vector3::new(1.0, 0.0, -0.2).normalize();
        let (t_in, t_out, _) = b.ray_span(&Vector3::new(0.0, 0.0, 1.9), &down).unwrap();
        assert!((t_in * down.x - 9.0).abs() < 1e-9, "{t_in}");
        assert!((t_out * down.x - 9.5).abs() < 1e-9, "{t_out}");
        assert!(b.contains(&Vector3::new(10.5, 1.9, 0.1), 0.0));
        assert!(!b.contains(&Vector3::new(11.5, 0.0, 1.0), 0.0));
    }

    #[test]
    fn vehicle_parts_fill_but_do_not_exceed_the_bounding_box() {
        for class in [
            VehicleClass::Car,
            VehicleClass::Van,
            VehicleClass::Truck,
            VehicleClass::Bus,
        ] {
            let r = class.size_ranges_m();
            let size = Vector3::new(r[0].1, r[1].1, r[2].1);
            let parts = vehicle_parts(class, size);
            assert!(parts.len() >= 6);
            let top = parts
                .iter()
                .map(|p| p.centre.z + p.half_m.z)
                .fold(0.0, f64::max);
            assert!((top - size.z).abs() < 1e-9, "{class:?} reaches its height");
            for p in &parts {
                for c in p.corners() {
                    assert!(c.x.abs() <= size.x / 2.0 + 1e-9 && c.y.abs() <= size.y / 2.0 + 1e-9);
                    assert!(c.z >= -1e-9 && c.z <= size.z + 1e-9);
                }
            }
        }
    }
}
