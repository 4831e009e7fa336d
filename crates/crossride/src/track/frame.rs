//! WGS84 to a local east/north tangent plane ([`LocalFrame`]).

/// WGS84 semi-major axis, m.
const A_M: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
const E2: f64 = 6.694_379_990_14e-3;

/// A local tangent plane (east, north) about an origin on the ellipsoid,
/// computed through ECEF so that it holds to centimetres over kilometres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    /// Origin latitude, degrees.
    pub lat0_deg: f64,
    /// Origin longitude, degrees.
    pub lon0_deg: f64,
    origin_ecef: [f64; 3],
}

fn ecef(lat_deg: f64, lon_deg: f64) -> [f64; 3] {
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let n = A_M / (1.0 - E2 * lat.sin().powi(2)).sqrt();
    [
        n * lat.cos() * lon.cos(),
        n * lat.cos() * lon.sin(),
        n * (1.0 - E2) * lat.sin(),
    ]
}

impl LocalFrame {
    /// A frame about `(lat0, lon0)` on the ellipsoid surface.
    pub fn new(lat0_deg: f64, lon0_deg: f64) -> Self {
        LocalFrame {
            lat0_deg,
            lon0_deg,
            origin_ecef: ecef(lat0_deg, lon0_deg),
        }
    }

    /// East and north of a point (on the ellipsoid surface), m.
    pub fn to_en(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let p = ecef(lat_deg, lon_deg);
        let d = [
            p[0] - self.origin_ecef[0],
            p[1] - self.origin_ecef[1],
            p[2] - self.origin_ecef[2],
        ];
        let (lat, lon) = (self.lat0_deg.to_radians(), self.lon0_deg.to_radians());
        let e = -lon.sin() * d[0] + lon.cos() * d[1];
        let n = -lat.sin() * lon.cos() * d[0] - lat.sin() * lon.sin() * d[1] + lat.cos() * d[2];
        (e, n)
    }
}

/// Great-circle distance on a sphere of the WGS84 mean radius, m (for
/// gating, where metres of error do not matter).
pub fn haversine_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    let r_m = 6_371_008.8;
    let (p1, p2) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let dp = p2 - p1;
    let dl = (lon2_deg - lon1_deg).to_radians();
    let h = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * r_m * h.sqrt().min(1.0).asin()
}
