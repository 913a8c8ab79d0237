//! Geodesy, in one place: WGS84 latitude/longitude/altitude <-> a local east/north/up frame.
//!
//! The transformations are the `map_3d` crate's (ECEF through the WGS84 ellipsoid, exact to
//! well under a millimetre over the kilometres of a walk); this module gives them degrees, the
//! project's names and checks on the input.

use map_3d::Ellipsoid;
use serde::{Deserialize, Serialize};

/// A point on Earth: WGS84 latitude and longitude (degrees), altitude above the ellipsoid (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeoPoint {
    /// Latitude, degrees, -90..=90.
    pub lat_deg: f64,
    /// Longitude, degrees, -180..=180.
    pub lon_deg: f64,
    /// Altitude above the WGS84 ellipsoid, m.
    pub alt_m: f64,
}

/// A coordinate that cannot be a point on Earth.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeoError {
    /// Not finite, or out of its range.
    #[error("invalid {field}: got {got}, expected {expected}")]
    OutOfRange {
        /// `lat_deg`, `lon_deg` or `alt_m`.
        field: &'static str,
        /// The value given.
        got: f64,
        /// The accepted range.
        expected: &'static str,
    },
}

impl GeoPoint {
    /// A checked point: finite, latitude within +-90 degrees, longitude within +-180 degrees,
    /// altitude within -11 km..+100 km.
    pub fn new(lat_deg: f64, lon_deg: f64, alt_m: f64) -> Result<Self, GeoError> {
        let check = |field, got: f64, lo: f64, hi: f64, expected| {
            if got.is_finite() && (lo..=hi).contains(&got) {
                Ok(())
            } else {
                Err(GeoError::OutOfRange {
                    field,
                    got,
                    expected,
                })
            }
        };
        check("lat_deg", lat_deg, -90.0, 90.0, "-90..=90 degrees")?;
        check("lon_deg", lon_deg, -180.0, 180.0, "-180..=180 degrees")?;
        check("alt_m", alt_m, -11_000.0, 100_000.0, "-11000..=100000 m")?;
        Ok(Self {
            lat_deg,
            lon_deg,
            alt_m,
        })
    }
}

/// A local tangent frame: east/north/up metres from an origin on Earth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalFrame {
    /// The frame's origin.
    pub origin: GeoPoint,
}

impl LocalFrame {
    /// The frame with its origin at `origin`.
    pub fn new(origin: GeoPoint) -> Self {
        Self { origin }
    }

    /// East/north/up (m) of `p` from the origin.
    pub fn to_enu(&self, p: GeoPoint) -> [f64; 3] {
        let o = self.origin;
        let (e, n, u) = map_3d::geodetic2enu(
            p.lat_deg.to_radians(),
            p.lon_deg.to_radians(),
            p.alt_m,
            o.lat_deg.to_radians(),
            o.lon_deg.to_radians(),
            o.alt_m,
            Ellipsoid::WGS84,
        );
        [e, n, u]
    }

    /// The point on Earth at east/north/up `enu_m` (m) from the origin.
    pub fn to_geo(&self, enu_m: [f64; 3]) -> GeoPoint {
        let o = self.origin;
        let (lat, lon, alt) = map_3d::enu2geodetic(
            enu_m[0],
            enu_m[1],
            enu_m[2],
            o.lat_deg.to_radians(),
            o.lon_deg.to_radians(),
            o.alt_m,
            Ellipsoid::WGS84,
        );
        GeoPoint {
            lat_deg: lat.to_degrees(),
            lon_deg: lon.to_degrees(),
            alt_m: alt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enu_round_trip_is_millimetre_exact() {
        for (lat, lon, alt) in [
            (41.178, -8.608, 120.0),
            (-33.9, 151.2, 5.0),
            (69.6, 18.9, 300.0),
        ] {
            let f = LocalFrame::new(GeoPoint::new(lat, lon, alt).expect("test value"));
            let enu = [1234.5, -678.9, 12.3];
            let back = f.to_enu(f.to_geo(enu));
            for i in 0..3 {
                assert!((back[i] - enu[i]).abs() < 1e-3, "{back:?}");
            }
        }
        // 1 degree of latitude at 45 N is about 111.1 km.
        let f = LocalFrame::new(GeoPoint::new(45.0, 0.0, 0.0).expect("test value"));
        let d = f.to_enu(GeoPoint::new(46.0, 0.0, 0.0).expect("test value"));
        assert!((d[1] - 111_141.0).abs() < 200.0, "{d:?}");
    }

    #[test]
    fn rejects_impossible_coordinates() {
        assert!(GeoPoint::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(GeoPoint::new(91.0, 0.0, 0.0).is_err());
        assert!(GeoPoint::new(0.0, 181.0, 0.0).is_err());
        assert!(GeoPoint::new(0.0, 0.0, f64::INFINITY).is_err());
        assert!(GeoPoint::new(-90.0, 180.0, 0.0).is_ok());
    }
}
