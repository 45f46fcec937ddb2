//! Geodetic positions (MAVLink's latitude, longitude, altitude) and the
//! local east-north-up offset between two of them.

/// WGS84 semi-major axis, m.
const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// A place on the Earth: latitude and longitude, degrees, and the altitude,
/// m, in the frame its source gives (see [`AltitudeFrame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geo {
    /// Latitude, degrees North.
    pub lat_deg: f64,
    /// Longitude, degrees East.
    pub lon_deg: f64,
    /// Altitude, m.
    pub alt_m: f64,
}

/// What an altitude is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AltitudeFrame {
    /// Above mean sea level (MAV_FRAME_GLOBAL, GLOBAL_INT).
    Msl,
    /// Above the home position (MAV_FRAME_GLOBAL_RELATIVE_ALT, _INT).
    Home,
}

impl Geo {
    /// Whether the latitude, longitude and altitude are finite and in range
    /// (|lat| ≤ 90°, |lon| ≤ 180°, |alt| ≤ 100 km).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.lat_deg.is_finite()
            && self.lon_deg.is_finite()
            && self.alt_m.is_finite()
            && self.lat_deg.abs() <= 90.0
            && self.lon_deg.abs() <= 180.0
            && self.alt_m.abs() <= 1.0e5
    }
}

/// The east-north-up offset of `to` from `from`, m, on the ellipsoid's
/// tangent plane at `from` (the radii of curvature at its latitude): within
/// a few kilometres this is good to millimetres, far better than any GNSS
/// fix. Altitudes must be in the same frame.
#[must_use]
pub fn enu_offset(from: &Geo, to: &Geo) -> [f64; 3] {
    let phi = from.lat_deg.to_radians();
    let s = phi.sin();
    let w = (1.0 - WGS84_E2 * s * s).sqrt();
    let r_north = WGS84_A_M * (1.0 - WGS84_E2) / (w * w * w);
    let r_east = WGS84_A_M / w;
    let mut dlon = (to.lon_deg - from.lon_deg).to_radians();
    // Across the antimeridian.
    if dlon > std::f64::consts::PI {
        dlon -= std::f64::consts::TAU;
    } else if dlon < -std::f64::consts::PI {
        dlon += std::f64::consts::TAU;
    }
    let dlat = (to.lat_deg - from.lat_deg).to_radians();
    [dlon * r_east * phi.cos(), dlat * r_north, to.alt_m - from.alt_m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thousandth_of_a_degree_of_latitude_is_about_111_m() {
        let a = Geo { lat_deg: 47.0, lon_deg: 8.0, alt_m: 500.0 };
        let b = Geo { lat_deg: 47.001, lon_deg: 8.001, alt_m: 510.0 };
        let [e, n, u] = enu_offset(&a, &b);
        // 1e-3° of latitude at 47° N is 111.2 m; of longitude, 76.0 m.
        assert!((n - 111.2).abs() < 0.1, "{n}");
        assert!((e - 76.0).abs() < 0.2, "{e}");
        assert!((u - 10.0).abs() < 1e-9, "{u}");
        let [e2, n2, _] = enu_offset(&b, &a);
        assert!((e + e2).abs() < 0.01 && (n + n2).abs() < 0.01, "{e2} {n2}");
    }

    #[test]
    fn the_antimeridian_is_crossed_the_short_way() {
        let a = Geo { lat_deg: 0.0, lon_deg: 179.9999, alt_m: 0.0 };
        let b = Geo { lat_deg: 0.0, lon_deg: -179.9999, alt_m: 0.0 };
        let [e, _, _] = enu_offset(&a, &b);
        assert!((e - 22.26).abs() < 0.05, "{e}");
    }

    #[test]
    fn out_of_range_places_are_not_valid() {
        assert!(!Geo { lat_deg: 91.0, lon_deg: 0.0, alt_m: 0.0 }.is_valid());
        assert!(!Geo { lat_deg: 0.0, lon_deg: f64::NAN, alt_m: 0.0 }.is_valid());
        assert!(Geo { lat_deg: -33.0, lon_deg: 151.0, alt_m: 40.0 }.is_valid());
    }
}
