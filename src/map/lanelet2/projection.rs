//! Latitude/longitude on the WGS84 ellipsoid to metres on the local tangent plane (east, north)
//! at an origin, as Lanelet2's `LocalCartesianProjector` (GeographicLib's `LocalCartesian`)
//! places them. Heights are not projected: a point's z is its `ele` tag.

use nalgebra::{Rotation3, Vector2, Vector3};

/// WGS84 semi-major axis [m] and flattening.
const SEMI_MAJOR_M: f64 = 6_378_137.0;
const FLATTENING: f64 = 1.0 / 298.257_223_563;

/// The tangent plane at one origin on the ellipsoid (height 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalCartesian {
    origin_ecef_m: Vector3<f64>,
    /// Rows: east, north, up, in Earth-centred, Earth-fixed axes.
    enu_from_ecef: Rotation3<f64>,
}

fn eccentricity_squared() -> f64 {
    FLATTENING * (2.0 - FLATTENING)
}

/// Earth-centred, Earth-fixed position [m] of a point at `height_m` above the ellipsoid.
fn ecef_m(lat_rad: f64, lon_rad: f64, height_m: f64) -> Vector3<f64> {
    let e2 = eccentricity_squared();
    let (sin_lat, cos_lat) = lat_rad.sin_cos();
    let prime_vertical_m = SEMI_MAJOR_M / (1.0 - e2 * sin_lat * sin_lat).sqrt();
    Vector3::new(
        (prime_vertical_m + height_m) * cos_lat * lon_rad.cos(),
        (prime_vertical_m + height_m) * cos_lat * lon_rad.sin(),
        (prime_vertical_m * (1.0 - e2) + height_m) * sin_lat,
    )
}

/// Latitude and longitude [rad] of an Earth-centred, Earth-fixed position (Bowring's
/// iteration; converged to well below a millimetre in a few steps near the surface).
fn geodetic_rad(p: &Vector3<f64>) -> (f64, f64) {
    let e2 = eccentricity_squared();
    let lon = p.y.atan2(p.x);
    let across = p.x.hypot(p.y);
    let mut lat = p.z.atan2(across * (1.0 - e2));
    for _ in 0..5 {
        let sin_lat = lat.sin();
        let prime_vertical_m = SEMI_MAJOR_M / (1.0 - e2 * sin_lat * sin_lat).sqrt();
        let height_m = across / lat.cos() - prime_vertical_m;
        lat =
            p.z.atan2(across * (1.0 - e2 * prime_vertical_m / (prime_vertical_m + height_m)));
    }
    (lat, lon)
}

impl LocalCartesian {
    /// The plane at latitude and longitude [deg]; `None` unless both are finite and in range.
    pub fn new(lat_deg: f64, lon_deg: f64) -> Option<Self> {
        if !((-90.0..=90.0).contains(&lat_deg) && (-180.0..=180.0).contains(&lon_deg)) {
            return None;
        }
        let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
        let (sin_lat, cos_lat) = lat.sin_cos();
        let (sin_lon, cos_lon) = lon.sin_cos();
        let enu_from_ecef = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            -sin_lon,
            cos_lon,
            0.0,
            -sin_lat * cos_lon,
            -sin_lat * sin_lon,
            cos_lat,
            cos_lat * cos_lon,
            cos_lat * sin_lon,
            sin_lat,
        ));
        Some(Self {
            origin_ecef_m: ecef_m(lat, lon, 0.0),
            enu_from_ecef,
        })
    }

    /// East and north [m] of a point on the ellipsoid.
    pub fn forward(&self, lat_deg: f64, lon_deg: f64) -> Vector2<f64> {
        let p = ecef_m(lat_deg.to_radians(), lon_deg.to_radians(), 0.0);
        let enu = self.enu_from_ecef * (p - self.origin_ecef_m);
        Vector2::new(enu.x, enu.y)
    }

    /// Latitude and longitude [deg] of the ellipsoid point that [`Self::forward`] places at
    /// east, north [m]: the plane point is dropped onto the ellipsoid along its normal, and the
    /// small horizontal offset that leaves is corrected by fixed-point steps.
    pub fn inverse(&self, east_north_m: &Vector2<f64>) -> (f64, f64) {
        let mut aim = *east_north_m;
        let mut lat_lon = (0.0, 0.0);
        for _ in 0..4 {
            let p =
                self.origin_ecef_m + self.enu_from_ecef.inverse() * Vector3::new(aim.x, aim.y, 0.0);
            let (lat, lon) = geodetic_rad(&p);
            lat_lon = (lat.to_degrees(), lon.to_degrees());
            aim += east_north_m - self.forward(lat_lon.0, lat_lon.1);
        }
        lat_lon
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_origin_is_zero_and_the_axes_point_east_and_north() {
        let plane = LocalCartesian::new(49.0, 8.4).unwrap();
        assert!(plane.forward(49.0, 8.4).norm() < 1e-9);
        // One arc-second of latitude at 49° N is 30.891 m north (meridian radius 6 371.8 km); of
        // longitude 20.325 m east (prime vertical 6 390.3 km × cos 49°).
        let north = plane.forward(49.0 + 1.0 / 3600.0, 8.4);
        assert!(
            (north.y - 30.891).abs() < 0.002 && north.x.abs() < 1e-6,
            "{north}"
        );
        let east = plane.forward(49.0, 8.4 + 1.0 / 3600.0);
        assert!(
            (east.x - 20.325).abs() < 0.002 && east.y.abs() < 0.01,
            "{east}"
        );
    }

    #[test]
    fn inverse_undoes_forward() {
        let plane = LocalCartesian::new(-33.9, 151.2).unwrap();
        for xy in [[0.0, 0.0], [350.0, -120.0], [-2000.0, 1500.0]] {
            let xy = Vector2::from(xy);
            let (lat, lon) = plane.inverse(&xy);
            assert!((plane.forward(lat, lon) - xy).norm() < 1e-6, "{xy}");
        }
    }

    #[test]
    fn origins_out_of_range_are_refused() {
        assert!(LocalCartesian::new(91.0, 0.0).is_none());
        assert!(LocalCartesian::new(0.0, f64::NAN).is_none());
    }
}
