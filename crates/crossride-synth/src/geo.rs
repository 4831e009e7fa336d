//! The street: a centreline parametrised by distance `x` along it, with gentle
//! bends, in a local east/north frame, and the WGS84 conversion to lat/lon.
//!
//! [`Street`] integrates the heading (which changes linearly through each bend)
//! on a 1 m grid; positions between grid points are interpolated. The local
//! frame uses the WGS84 meridional and normal radii at the origin, which is exact
//! to well under a centimetre over a few kilometres.

/// WGS84 semi-major axis, m.
const WGS84_A: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// A bend: the heading changes by `turn_deg` over `length_m` centred on `x_m`.
#[derive(Clone, Copy, Debug)]
pub struct Bend {
    /// Centre of the bend along the street, m.
    pub x_m: f64,
    /// Change of heading, degrees (positive = to the right).
    pub turn_deg: f64,
    /// Length of the bend, m.
    pub length_m: f64,
}

/// The street centreline.
#[derive(Clone, Debug)]
pub struct Street {
    /// Latitude of the street's start, degrees.
    pub lat0_deg: f64,
    /// Longitude of the street's start, degrees.
    pub lon0_deg: f64,
    /// Length, m.
    pub length_m: f64,
    /// Heading at the start, degrees clockwise from north.
    pub heading0_deg: f64,
    /// The bends.
    pub bends: Vec<Bend>,
    east: Vec<f64>,
    north: Vec<f64>,
}

impl Street {
    /// Build the centreline on a 1 m grid.
    pub fn new(
        lat0_deg: f64,
        lon0_deg: f64,
        length_m: f64,
        heading0_deg: f64,
        bends: Vec<Bend>,
    ) -> Street {
        let n = length_m.ceil() as usize + 2;
        let mut east = vec![0.0; n];
        let mut north = vec![0.0; n];
        for i in 1..n {
            // Midpoint heading of the 1 m step: second-order accurate.
            let h = heading_deg(heading0_deg, &bends, i as f64 - 0.5).to_radians();
            east[i] = east[i - 1] + h.sin();
            north[i] = north[i - 1] + h.cos();
        }
        Street {
            lat0_deg,
            lon0_deg,
            length_m,
            heading0_deg,
            bends,
            east,
            north,
        }
    }

    /// Heading of the centreline at `x`, degrees clockwise from north, in [0, 360).
    pub fn heading_at(&self, x_m: f64) -> f64 {
        heading_deg(self.heading0_deg, &self.bends, x_m).rem_euclid(360.0)
    }

    /// East/north of the centreline at `x`, m.
    pub fn en_at(&self, x_m: f64) -> (f64, f64) {
        let xc = x_m.clamp(0.0, (self.east.len() - 1) as f64);
        let i = (xc.floor() as usize).min(self.east.len() - 2);
        let f = xc - i as f64;
        let e = self.east[i] + f * (self.east[i + 1] - self.east[i]);
        let n = self.north[i] + f * (self.north[i + 1] - self.north[i]);
        // Beyond the ends: straight on.
        let over = x_m - xc;
        let h = self.heading_at(x_m).to_radians();
        (e + over * h.sin(), n + over * h.cos())
    }

    /// East/north of a point `offset_right_m` to the right of the centreline
    /// (looking along increasing `x`).
    pub fn en_offset(&self, x_m: f64, offset_right_m: f64) -> (f64, f64) {
        let (e, n) = self.en_at(x_m);
        let h = self.heading_at(x_m).to_radians();
        // Right-hand normal of heading h (east = sin h, north = cos h).
        (e + offset_right_m * h.cos(), n - offset_right_m * h.sin())
    }

    /// Latitude, longitude (degrees) of a local east/north point.
    pub fn latlon(&self, east_m: f64, north_m: f64) -> (f64, f64) {
        let (m, nn) = radii(self.lat0_deg);
        let lat = self.lat0_deg + (north_m / m).to_degrees();
        let lon = self.lon0_deg + (east_m / (nn * self.lat0_deg.to_radians().cos())).to_degrees();
        (lat, lon)
    }
}

/// Meridional and normal radii of curvature of WGS84 at a latitude, m.
pub fn radii(lat_deg: f64) -> (f64, f64) {
    let s = lat_deg.to_radians().sin();
    let w = 1.0 - WGS84_E2 * s * s;
    let m = WGS84_A * (1.0 - WGS84_E2) / (w * w.sqrt());
    let n = WGS84_A / w.sqrt();
    (m, n)
}

fn heading_deg(h0_deg: f64, bends: &[Bend], x_m: f64) -> f64 {
    let mut h = h0_deg;
    for b in bends {
        let f = ((x_m - (b.x_m - b.length_m / 2.0)) / b.length_m).clamp(0.0, 1.0);
        h += f * b.turn_deg;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_street_has_unit_speed_and_heading() {
        let s = Street::new(40.0, 32.0, 100.0, 90.0, vec![]);
        let (e, n) = s.en_at(50.0);
        assert!((e - 50.0).abs() < 1e-9 && n.abs() < 1e-9);
        let (e, n) = s.en_offset(50.0, 2.0);
        assert!(
            (e - 50.0).abs() < 1e-9 && (n + 2.0).abs() < 1e-9,
            "right of east is south"
        );
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km() {
        let (m, _) = radii(40.0);
        let km = m * 1f64.to_radians() / 1000.0;
        assert!((km - 111.03).abs() < 0.05, "{km}");
    }
}
