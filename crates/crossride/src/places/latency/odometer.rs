//! The GPS odometer between passes: the integral of the receiver's speeds
//! carries almost none of the position wander, so the distance it gives
//! between two passes on one drive along the street is the catalogue's
//! distance between the two windows, less `τ·(v₂ − v₁)` (a receiver `τ` late
//! integrates the speeds of `τ` earlier). Its error is the integral of the
//! speed noise: it grows with the time between the passes
//! (`q·Δt + c`, both estimated from the capture).

use super::{PassObs, PlaceGeom};

/// Two passes in a row on one drive along the street.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// Index of the first pass in the observations.
    pub first: usize,
    /// Index of the second.
    pub second: usize,
    /// Odometer distance between their true window starts less the
    /// catalogue's distance, m.
    pub excess_m: f64,
    /// The road's turn between them, rad (positive to the right).
    pub turn_rad: f64,
    /// Time between them, s.
    pub dt_s: f64,
}

/// The catalogue's distance along the road from the window start of `a`
/// to that of `b` for a car going from `a` to `b`, m: the centres' chord
/// lengthened to the circular arc that meets both road bearings, less the
/// half-windows; and the road's turn between them as the car sees it, rad
/// (positive to the right). A car driving `y` to the right of the line the
/// catalogue's points lie on covers `y·turn` less. None when `b` does not
/// lie ahead along `u_en`.
pub fn catalogue_distance_m(a: &PlaceGeom, b: &PlaceGeom, u_en: (f64, f64)) -> Option<(f64, f64)> {
    let (de, dn) = (b.centre_en.0 - a.centre_en.0, b.centre_en.1 - a.centre_en.1);
    if de * u_en.0 + dn * u_en.1 <= 0.0 {
        return None;
    }
    let chord = de.hypot(dn);
    // Bearings are axes: wrap the difference into (−90°, 90°].
    let mut turn = (b.bearing_deg - a.bearing_deg).rem_euclid(180.0);
    if turn > 90.0 {
        turn -= 180.0;
    }
    let half = 0.5 * turn.to_radians();
    let arc = if half.abs() < 1e-9 {
        chord
    } else {
        chord * half / half.sin()
    };
    Some((arc - 0.5 * (b.window_m - a.window_m), 2.0 * half))
}

/// Largest time between two passes paired, s.
const MAX_PAIR_S: f64 = 300.0;

/// Consecutive passes (in time) of one drive along the street: same GPS
/// segment, travelling the same way, the odometer within 10 m + 10 % of the
/// catalogue's distance (a turn between them adds far more).
pub fn pairs(obs: &[PassObs], geom: &[PlaceGeom], keep: &[bool]) -> Vec<Pair> {
    let idx: Vec<usize> = (0..obs.len()).filter(|&i| keep[i]).collect();
    idx.windows(2)
        .filter_map(|w| {
            let (a, b) = (&obs[w[0]], &obs[w[1]]);
            let dot = a.u_en.0 * b.u_en.0 + a.u_en.1 * b.u_en.1;
            let dt_s = b.t_s - a.t_s;
            if a.segment != b.segment || dot < 0.7 || !(dt_s > 0.0 && dt_s <= MAX_PAIR_S) {
                return None;
            }
            let (d, turn_rad) =
                catalogue_distance_m(geom.get(a.place)?, geom.get(b.place)?, a.u_en)?;
            let excess_m = (b.odometer_m - a.odometer_m) - d;
            (excess_m.abs() <= 10.0 + 0.1 * d).then_some(Pair {
                first: w[0],
                second: w[1],
                excess_m,
                turn_rad,
                dt_s,
            })
        })
        .collect()
}

/// The odometer's error variance over `dt_s`: `q·Δt + c`, m².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometerNoise {
    /// Growth, m²/s.
    pub q_m2ps: f64,
    /// Floor (alignment, catalogue digitising), m².
    pub c_m2: f64,
}

impl OdometerNoise {
    /// The shape for a receiver whose speeds at 1 Hz have variance
    /// `speed_var_m2ps2` (their sum over `Δt` fixes has `Δt` times it; a
    /// floor of 0.01 m/s) and a 5 cm alignment and digitising floor.
    pub fn from_speed_noise(speed_var_m2ps2: f64) -> OdometerNoise {
        OdometerNoise {
            q_m2ps: speed_var_m2ps2.max(1e-4),
            c_m2: 0.0025,
        }
    }

    /// Variance over `dt_s`, m².
    pub fn var_m2(&self, dt_s: f64) -> f64 {
        self.q_m2ps * dt_s.abs() + self.c_m2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(e: f64, n: f64, bearing_deg: f64, window_m: f64) -> PlaceGeom {
        PlaceGeom {
            centre_en: (e, n),
            bearing_deg,
            window_m,
        }
    }

    #[test]
    fn a_straight_road_gives_the_chord_less_the_half_windows() {
        let (a, b) = (geom(0.0, 0.0, 90.0, 13.0), geom(160.0, 0.0, 270.0, 8.5));
        let (d, turn) = catalogue_distance_m(&a, &b, (1.0, 0.0)).unwrap();
        assert!((d - (160.0 - 0.5 * (8.5 - 13.0))).abs() < 1e-12 && turn == 0.0);
        assert!(catalogue_distance_m(&a, &b, (-1.0, 0.0)).is_none());
    }

    #[test]
    fn a_bend_gives_the_arc() {
        // A quarter circle of radius 100 m: arc 50π, chord 100√2, the
        // bearings 0° and 90°.
        let (a, b) = (geom(0.0, 0.0, 0.0, 10.0), geom(100.0, 100.0, 90.0, 10.0));
        let (d, turn) = catalogue_distance_m(&a, &b, (0.0, 1.0)).unwrap();
        assert!((d - 50.0 * std::f64::consts::PI).abs() < 1e-9, "{d}");
        assert!((turn - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
