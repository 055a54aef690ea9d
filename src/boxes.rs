//! Oriented boxes in the BEV plane and their overlap, the geometry shared by oriented NMS,
//! detection–ground-truth association and the metrics (paper §III-B, §III-E, §IV), and the
//! vehicle classes a box is labelled with.

use parry2d::math::Vector;
use parry2d::transformation::{convex_hull, convex_polygons_intersection_points};
use serde::{Deserialize, Serialize};

/// Vehicle classes (the simulator's and nuScenes' vehicle labels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VehicleClass {
    Car,
    Van,
    Truck,
    Bus,
}

impl VehicleClass {
    /// Every class, in the order of the classification head's outputs and of
    /// [`ClassProbabilities`].
    pub const ALL: [Self; 4] = [Self::Car, Self::Van, Self::Truck, Self::Bus];

    /// Position in [`Self::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name, as tables and logs print it.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Car => "car",
            Self::Van => "van",
            Self::Truck => "truck",
            Self::Bus => "bus",
        }
    }
}

/// The probability of each [`VehicleClass`], in [`VehicleClass::ALL`] order; they sum to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassProbabilities(pub [f32; 4]);

impl ClassProbabilities {
    pub fn of(&self, class: VehicleClass) -> f32 {
        self.0[class.index()]
    }

    /// The most probable class and its probability (the first of equals).
    pub fn best(&self) -> (VehicleClass, f32) {
        VehicleClass::ALL.into_iter().map(|c| (c, self.of(c))).fold(
            (VehicleClass::Car, f32::NEG_INFINITY),
            |best, next| {
                if next.1 > best.1 {
                    next
                } else {
                    best
                }
            },
        )
    }

    /// The best class if it is at least `min_probability` likely; `None` (unknown) otherwise.
    pub fn confident(&self, min_probability: f32) -> Option<VehicleClass> {
        let (class, p) = self.best();
        (p >= min_probability).then_some(class)
    }
}

/// A box on the ground plane: centre [m], size [m] and heading [rad] (counter-clockwise from
/// +x, the direction of `length_m`), in whatever frame its user names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BevBox {
    pub x_m: f32,
    pub y_m: f32,
    pub length_m: f32,
    pub width_m: f32,
    pub yaw_rad: f32,
}

impl BevBox {
    pub const fn new(x_m: f32, y_m: f32, length_m: f32, width_m: f32, yaw_rad: f32) -> Self {
        Self {
            x_m,
            y_m,
            length_m,
            width_m,
            yaw_rad,
        }
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [[f32; 2]; 4] {
        let (s, c) = self.yaw_rad.sin_cos();
        let (hl, hw) = (0.5 * self.length_m, 0.5 * self.width_m);
        [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
            .map(|(dx, dy)| [self.x_m + c * dx - s * dy, self.y_m + s * dx + c * dy])
    }

    pub fn area_m2(&self) -> f32 {
        self.length_m * self.width_m
    }

    /// Area of the overlap with `other` [m²].
    pub fn intersection_area_m2(&self, other: &BevBox) -> f32 {
        // Boxes whose circumscribed circles are apart cannot overlap: skip the clipping. NaN
        // coordinates compare as apart.
        let reach = 0.5 * (self.length_m.hypot(self.width_m) + other.length_m.hypot(other.width_m));
        let distance = (self.x_m - other.x_m).hypot(self.y_m - other.y_m);
        if distance.partial_cmp(&reach) != Some(std::cmp::Ordering::Less) {
            return 0.0;
        }
        if !(self.area_m2() > 0.0 && other.area_m2() > 0.0) {
            return 0.0;
        }
        let to_polygon = |b: &BevBox| b.corners().map(|[x, y]| Vector::new(x, y));
        let mut overlap = Vec::with_capacity(8);
        convex_polygons_intersection_points(&to_polygon(self), &to_polygon(other), &mut overlap);
        // Disjoint polygons whose circles overlap leave no points (and `convex_hull` panics
        // on fewer than two).
        if overlap.len() < 3 {
            return 0.0;
        }
        // Where edges coincide, parry lists a vertex once per polygon: the hull of the points
        // is the overlap polygon, each vertex once and in order.
        shoelace_area(&convex_hull(&overlap))
    }

    /// Intersection over union, in [0, 1]; 0 for degenerate (zero-area) boxes.
    pub fn iou(&self, other: &BevBox) -> f32 {
        let intersection = self.intersection_area_m2(other);
        let union = self.area_m2() + other.area_m2() - intersection;
        if union > 0.0 && union.is_finite() {
            (intersection / union).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

fn shoelace_area(polygon: &[Vector]) -> f32 {
    if polygon.len() < 3 {
        return 0.0;
    }
    let twice: f32 = (0..polygon.len())
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    0.5 * twice.abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_4;

    #[test]
    fn identical_boxes_have_iou_one_and_disjoint_zero() {
        let a = BevBox::new(1.0, 2.0, 4.0, 2.0, 0.3);
        assert!((a.iou(&a) - 1.0).abs() < 1e-5);
        assert_eq!(a.iou(&BevBox::new(20.0, 2.0, 4.0, 2.0, 0.3)), 0.0);
    }

    #[test]
    fn half_shifted_boxes_overlap_by_a_third() {
        // 4 × 2 boxes shifted by 2 m along their length: overlap 4 m², union 12 m².
        let iou = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0).iou(&BevBox::new(2.0, 0.0, 4.0, 2.0, 0.0));
        assert!((iou - 1.0 / 3.0).abs() < 1e-5, "{iou}");
    }

    #[test]
    fn a_square_rotated_45_degrees_over_itself() {
        // Unit-area squares at the same centre, one rotated 45°: the overlap is the regular
        // octagon of area 2(√2 − 1) ≈ 0.8284.
        let a = BevBox::new(0.0, 0.0, 1.0, 1.0, 0.0);
        let b = BevBox::new(0.0, 0.0, 1.0, 1.0, FRAC_PI_4);
        let expected = 2.0 * (2f32.sqrt() - 1.0);
        assert!((a.intersection_area_m2(&b) - expected).abs() < 1e-4);
        assert!((a.iou(&b) - expected / (2.0 - expected)).abs() < 1e-4);
    }

    #[test]
    fn nested_and_edge_sharing_boxes() {
        let big = BevBox::new(0.0, 0.0, 4.0, 4.0, 0.0);
        let small = BevBox::new(0.5, 0.5, 2.0, 1.0, 0.7);
        assert!((big.iou(&small) - 2.0 / 16.0).abs() < 1e-5);
        assert!(
            big.iou(&BevBox::new(4.0, 0.0, 4.0, 4.0, 0.0)) < 1e-6,
            "sharing an edge is no overlap"
        );
    }

    #[test]
    fn coincident_and_collinear_edges_are_handled() {
        let a = BevBox::new(3.3, 4.6, 4.0, 2.0, 0.5);
        assert!((a.iou(&a) - 1.0).abs() < 1e-5);
        assert!((a.iou(&BevBox::new(3.3 + 1e-6, 4.6, 4.0, 2.0, 0.5)) - 1.0).abs() < 1e-4);
        // Long sides on the same lines, overlapping 0.2 m × 2 m: 0.4 / (8 + 8 − 0.4).
        let iou = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0).iou(&BevBox::new(3.8, 0.0, 4.0, 2.0, 0.0));
        assert!((iou - 0.4 / 15.6).abs() < 1e-4, "{iou}");
    }

    #[test]
    fn degenerate_and_nan_boxes_give_zero() {
        let a = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0);
        assert_eq!(a.iou(&BevBox::new(0.0, 0.0, 0.0, 0.0, 0.0)), 0.0);
        assert_eq!(a.iou(&BevBox::new(f32::NAN, 0.0, 4.0, 2.0, 0.0)), 0.0);
    }

    #[test]
    fn disjoint_boxes_within_reach_give_zero() {
        // Circumscribed circles overlap (centres 4.2 m apart, reach 4.47 m), polygons do not.
        let a = BevBox::new(0.0, 0.0, 4.0, 2.0, 0.0);
        assert_eq!(a.iou(&BevBox::new(4.2, 0.0, 4.0, 2.0, 0.0)), 0.0);
        assert_eq!(
            a.intersection_area_m2(&BevBox::new(0.0, 2.3, 4.0, 2.0, 0.0)),
            0.0
        );
    }
}
