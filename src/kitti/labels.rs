//! A frame's `label_2/<id>.txt`: one object per line, `type truncated occluded alpha
//! left top right bottom height width length x y z rotation_y [score]` (KITTI's object devkit,
//! `readme.txt`). Sizes [m]; `x y z` [m] in the rectified camera frame (x right, y down,
//! z forward) is the box's bottom centre; `rotation_y` [rad] turns about the camera's y axis,
//! 0 facing the camera's x axis.
//!
//! Classes become [`ActorClass`] values. Vehicles (what the detector finds): Car → CAR, Van →
//! VAN, Truck → TRUCK, Tram → BUS (a rail vehicle of a bus's size), Misc (trailers, carts, …)
//! → UNKNOWN. People and riders are kept as PEDESTRIAN (Pedestrian, Person_sitting) and
//! CYCLIST (Cyclist), so that a detection on one is known to be on a labelled object, not a
//! false positive; DontCare lines have no box. The Argoverse frames in KITTI layout keep
//! Argoverse's upper-case names except for vehicles, written `Car`: LARGE_VEHICLE and TRAILER →
//! TRUCK, BUS and SCHOOL_BUS → BUS, EMERGENCY_VEHICLE → CAR, PEDESTRIAN, STROLLER and WHEELCHAIR
//! → PEDESTRIAN, BICYCLIST, BICYCLE, MOTORCYCLIST, MOTORCYCLE and MOPED → CYCLIST; animals,
//! OTHER_MOVER and ON_ROAD_OBSTACLE are dropped.
//!
//! [`ActorClass`]: crate::ros::msgs::interaction_transformer_msgs::ActorClass

use std::path::Path;

use super::KittiError;
use crate::files;
use crate::ros::msgs::interaction_transformer_msgs::ActorClass;

/// Largest label file read [bytes] (KITTI's hold a few dozen lines of ~90 bytes).
const MAX_LABEL_BYTES: u64 = 1 << 20;
/// Largest box side accepted [m]: anything longer than a tram is damage.
const MAX_BOX_SIDE_M: f64 = 50.0;

/// Which point of the box `x y z` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelOrigin {
    /// The bottom centre, as KITTI defines it.
    BottomCentre,
    /// The box centre: what the Argoverse frames in KITTI layout hold (their box bottoms sit
    /// half a box height above the road's returns).
    Centre,
}

/// One labelled vehicle, in the rectified camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleLabel {
    /// [`ActorClass`] value.
    pub class: u8,
    pub height_m: f64,
    pub width_m: f64,
    pub length_m: f64,
    /// Box centre [m] (x right, y down, z forward).
    pub centre_rect_m: [f64; 3],
    /// Heading about the camera's y axis [rad].
    pub rotation_y_rad: f64,
}

/// What one line's type names.
enum Kind {
    Vehicle(u8),
    NotVehicle,
    DontCare,
}

fn kind(name: &str) -> Option<Kind> {
    let vehicle = Kind::Vehicle;
    Some(match name {
        "Car" | "EMERGENCY_VEHICLE" => vehicle(ActorClass::CAR),
        "Van" => vehicle(ActorClass::VAN),
        "Truck" | "LARGE_VEHICLE" | "TRAILER" => vehicle(ActorClass::TRUCK),
        "Tram" | "BUS" | "SCHOOL_BUS" => vehicle(ActorClass::BUS),
        "Misc" => vehicle(ActorClass::UNKNOWN),
        "Pedestrian" | "Person_sitting" | "PEDESTRIAN" | "STROLLER" | "WHEELCHAIR" => {
            vehicle(ActorClass::PEDESTRIAN)
        }
        "Cyclist" | "BICYCLIST" | "BICYCLE" | "MOTORCYCLIST" | "MOTORCYCLE" | "MOPED" => {
            vehicle(ActorClass::CYCLIST)
        }
        "ANIMAL" | "OTHER_MOVER" | "ON_ROAD_OBSTACLE" => Kind::NotVehicle,
        "DontCare" => Kind::DontCare,
        _ => return None,
    })
}

/// A frame's labels: the vehicles, and how many other objects were dropped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameLabels {
    pub vehicles: Vec<VehicleLabel>,
    /// Objects that are not vehicles (DontCare regions not counted).
    pub dropped: usize,
}

/// Reads and checks `path`.
pub fn read_labels(path: &Path, origin: LabelOrigin) -> Result<FrameLabels, KittiError> {
    parse_labels(
        path,
        &files::read_text(path, MAX_LABEL_BYTES, "KITTI file")?,
        origin,
    )
}

/// Parses the text of `path` (named in errors).
pub fn parse_labels(
    path: &Path,
    text: &str,
    origin: LabelOrigin,
) -> Result<FrameLabels, KittiError> {
    let mut labels = FrameLabels::default();
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        let invalid = |reason: String| KittiError::InvalidLabel {
            path: path.to_owned(),
            line: line_no,
            reason,
        };
        let fields: Vec<&str> = line.split_whitespace().collect();
        let Some(&name) = fields.first() else {
            continue;
        };
        let class = match kind(name) {
            None => {
                return Err(KittiError::UnknownClass {
                    path: path.to_owned(),
                    line: line_no,
                    name: name.to_owned(),
                })
            }
            Some(Kind::DontCare) => continue,
            Some(Kind::NotVehicle) => {
                labels.dropped += 1;
                continue;
            }
            Some(Kind::Vehicle(class)) => class,
        };
        if !(15..=16).contains(&fields.len()) {
            return Err(invalid(format!(
                "{} fields, not 15 (16 with a score)",
                fields.len()
            )));
        }
        let number = |i: usize| {
            fields[i]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| invalid(format!("field {} `{}` is not a number", i + 1, fields[i])))
        };
        let [height_m, width_m, length_m] = [number(8)?, number(9)?, number(10)?];
        if [height_m, width_m, length_m]
            .iter()
            .any(|&s| !(s > 0.0 && s <= MAX_BOX_SIDE_M))
        {
            return Err(invalid(format!(
                "box {height_m} × {width_m} × {length_m} m (h × w × l) is not a vehicle's size"
            )));
        }
        let [x, y, z] = [number(11)?, number(12)?, number(13)?];
        let centre_y = match origin {
            // y points down: the centre is half a height above the bottom.
            LabelOrigin::BottomCentre => y - height_m / 2.0,
            LabelOrigin::Centre => y,
        };
        labels.vehicles.push(VehicleLabel {
            class,
            height_m,
            width_m,
            length_m,
            centre_rect_m: [x, centre_y, z],
            rotation_y_rad: number(14)?,
        });
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// KITTI training frame 000001's labels.
    const KITTI: &str = "\
Truck 0.00 0 -1.57 599.41 156.40 629.75 189.25 2.85 2.63 12.34 0.47 1.49 69.44 -1.56
Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57
Cyclist 0.00 3 -1.65 676.60 163.95 688.98 193.93 1.86 0.60 2.02 4.59 1.32 45.84 -1.55
DontCare -1 -1 -10 503.89 169.71 590.61 190.13 -1 -1 -1 -1000 -1000 -1000 -10
";

    #[test]
    fn vehicles_and_cyclists_are_kept_and_dont_care_skipped() {
        let path = Path::new("label.txt");
        let labels = parse_labels(path, KITTI, LabelOrigin::BottomCentre).unwrap();
        assert_eq!(labels.dropped, 0);
        assert_eq!(labels.vehicles.len(), 3);
        assert_eq!(labels.vehicles[2].class, ActorClass::CYCLIST);
        let truck = &labels.vehicles[0];
        assert_eq!(truck.class, ActorClass::TRUCK);
        assert_eq!(
            (truck.height_m, truck.width_m, truck.length_m),
            (2.85, 2.63, 12.34)
        );
        assert!((truck.centre_rect_m[1] - (1.49 - 2.85 / 2.0)).abs() < 1e-12);
        assert_eq!(truck.rotation_y_rad, -1.56);
        let centred = parse_labels(path, KITTI, LabelOrigin::Centre).unwrap();
        assert_eq!(centred.vehicles[0].centre_rect_m, [0.47, 1.49, 69.44]);
    }

    #[test]
    fn damaged_lines_are_typed_errors() {
        let path = Path::new("label.txt");
        let origin = LabelOrigin::BottomCentre;
        let unknown = "Spaceship 0 0 0 0 0 0 0 1 1 1 0 0 0 0";
        assert!(matches!(
            parse_labels(path, unknown, origin),
            Err(KittiError::UnknownClass { line: 1, .. })
        ));
        let short = "Car 0 0 0 0 0 0 0 1 1 1 0 0 0";
        assert!(matches!(
            parse_labels(path, short, origin),
            Err(KittiError::InvalidLabel { line: 1, .. })
        ));
        let flat = "\nCar 0 0 0 0 0 0 0 0 1 1 0 0 0 0";
        assert!(matches!(
            parse_labels(path, flat, origin),
            Err(KittiError::InvalidLabel { line: 2, .. })
        ));
        let nan = "Car 0 0 0 0 0 0 0 1 1 1 0 nan 0 0";
        assert!(matches!(
            parse_labels(path, nan, origin),
            Err(KittiError::InvalidLabel { .. })
        ));
    }
}
