//! The scenario: one long street, driven out and back, with calibration bumps and
//! railroad crossings along it, and the truth about each of them.
//!
//! [`Scenario`] holds the [`geo::Street`](super::geo::Street), the [`Place`]s
//! (their true position, geometry and, for crossings, the true roughness k) and
//! the class of the plain road between them. Everything is drawn from the seed's
//! scenario stream, so the same seed gives the same city.

use super::geo::{Bend, Street};
use crossride::rng::Stream;

/// Stream number of the scenario draws.
const STREAM_SCENARIO: u64 = 1;
/// Stream number of the panel level steps (its own, so that switching the
/// effect on changes nothing else).
const STREAM_PANELS: u64 = 4;

/// A crossing panel's edge lies this far outside its outer rails, m.
pub const PANEL_MARGIN_M: f64 = 0.5;

/// Spacing of the places along the street, m.
pub const PLACE_SPACING_M: f64 = 160.0;
/// Position of the first place, m.
pub const FIRST_PLACE_M: f64 = 150.0;
/// Where the car turns round, measured from each street end, m.
pub const TURN_M: f64 = 20.0;
/// Lateral offset of the driving lane's centre right of the road centre, m.
pub const LANE_OFFSET_M: f64 = 1.75;
/// Distance of the GPS antenna behind the front axle, m.
pub const ANTENNA_BEHIND_FRONT_M: f64 = 1.3;
/// The ISO 8608 k of the class A road around the bumps (the paper's k = 3).
pub const BUMP_ROAD_K: f64 = 3.0;

/// What a place is.
#[derive(Clone, Debug, PartialEq)]
pub enum PlaceKind {
    /// A calibration bump: a circular-segment arc on class A road.
    Bump {
        /// Arc length along the road, m.
        chord_m: f64,
        /// Arc height, m.
        height_m: f64,
        /// Smooth road before and after, m.
        lead_m: f64,
    },
    /// A railroad crossing.
    Crossing(Crossing),
}

/// A railroad crossing's catalogue geometry and truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossing {
    /// 1 or 2 tracks.
    pub tracks: u32,
    /// The rating in the catalogue (None = unrated).
    pub severity: Option<char>,
    /// The severity the crossing really has (drawn for unrated ones).
    pub true_severity: char,
    /// True ISO 8608 k of the surface in the window.
    pub k: f64,
    /// Approach and departure length, m.
    pub approach_m: f64,
    /// Track gauge, m.
    pub gauge_m: f64,
    /// Distance between the two tracks, m.
    pub between_tracks_m: f64,
    /// Flangeway groove width, m.
    pub groove_width_m: f64,
    /// Flangeway groove depth, m.
    pub groove_depth_m: f64,
    /// Level of the panel against the road at its low-x and its high-x
    /// edge, m (positive: raised; 0: flush). The panel is rigid, so between
    /// the edges its level runs linearly from one to the other.
    pub panel_m: [f64; 2],
}

impl Crossing {
    /// The panel's edges from the window start, m: [`PANEL_MARGIN_M`]
    /// outside the outer rails.
    pub fn panel_edges_m(&self) -> (f64, f64) {
        let r = self.rails_m();
        (r[0] - PANEL_MARGIN_M, r[r.len() - 1] + PANEL_MARGIN_M)
    }

    /// Height the panel's level adds at window coordinate `u_m`, m.
    pub fn panel_height_m(&self, u_m: f64) -> f64 {
        let (a, b) = self.panel_edges_m();
        if !(a..b).contains(&u_m) {
            return 0.0;
        }
        let f = (u_m - a) / (b - a);
        self.panel_m[0] + f * (self.panel_m[1] - self.panel_m[0])
    }

    /// Positions of the rails along the window from its start, m.
    pub fn rails_m(&self) -> Vec<f64> {
        let mut r = vec![self.approach_m, self.approach_m + self.gauge_m];
        if self.tracks == 2 {
            let r3 = self.approach_m + self.gauge_m + self.between_tracks_m;
            r.extend([r3, r3 + self.gauge_m]);
        }
        r
    }

    /// The grooves along the window from its start, as (from, to) m: each
    /// rail's flangeway lies on the inner side of its track.
    pub fn grooves_m(&self) -> Vec<(f64, f64)> {
        let w = self.groove_width_m;
        self.rails_m()
            .chunks(2)
            .flat_map(|p| [(p[0], p[0] + w), (p[1] - w, p[1])])
            .collect()
    }
}

/// One surveyed place.
#[derive(Clone, Debug, PartialEq)]
pub struct Place {
    /// Catalogue id.
    pub id: String,
    /// Catalogue name.
    pub name: String,
    /// True centre along the street, m.
    pub x_m: f64,
    /// Centre as the catalogue has it, m (true centre + catalogue error).
    pub x_catalog_m: f64,
    /// Geometry and truth.
    pub kind: PlaceKind,
}

impl Place {
    /// Length of the analysis window, m (capture-format.md).
    pub fn window_len_m(&self) -> f64 {
        match &self.kind {
            PlaceKind::Bump {
                chord_m, lead_m, ..
            } => 2.0 * lead_m + chord_m,
            PlaceKind::Crossing(c) => {
                let t = c.tracks as f64;
                2.0 * c.approach_m + t * c.gauge_m + (t - 1.0) * c.between_tracks_m
            }
        }
    }

    /// True window along the street, (low x, high x), m.
    pub fn window_m(&self) -> (f64, f64) {
        let h = self.window_len_m() / 2.0;
        (self.x_m - h, self.x_m + h)
    }

    /// Height of the place's geometric feature at window coordinate `u_m`
    /// (0 at the low-x end; the layout is symmetric, so either direction).
    pub fn feature_height_m(&self, u_m: f64) -> f64 {
        match &self.kind {
            PlaceKind::Bump {
                chord_m,
                height_m,
                lead_m,
            } => arc_height(u_m - lead_m - chord_m / 2.0, *chord_m, *height_m),
            PlaceKind::Crossing(c) => {
                let inside = c.grooves_m().iter().any(|&(a, b)| u_m >= a && u_m < b);
                let groove = if inside { -c.groove_depth_m } else { 0.0 };
                groove + c.panel_height_m(u_m)
            }
        }
    }
}

/// Height of a circular-segment bump of chord `chord_m` and height
/// `height_m` at `u_m` from its centre, m (0 outside).
pub fn arc_height(u_m: f64, chord_m: f64, height_m: f64) -> f64 {
    if u_m.abs() >= chord_m / 2.0 {
        return 0.0;
    }
    let r = (chord_m * chord_m / 4.0 + height_m * height_m) / (2.0 * height_m);
    ((r * r - u_m * u_m).sqrt() - (r - height_m)).max(0.0)
}

/// The whole scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The street.
    pub street: Street,
    /// Places in order of increasing x.
    pub places: Vec<Place>,
    /// ISO 8608 k of the plain road in each gap: gap i runs from place i-1 to
    /// place i (gap 0 from the street start, the last to its end).
    pub plain_k: Vec<f64>,
}

/// Round to a multiple of `step` (1/step an integer), as the nearest double
/// of the decimal (dividing, not multiplying, keeps 6.028 from printing as
/// 6.0280000000000005).
pub fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() / (1.0 / step).round()
}

/// Layout of the places: (id, kind marker), in street order.
const LAYOUT: [(&str, char, u32); 10] = [
    ("B1", 'b', 0),
    ("C1", 'L', 2),
    ("C2", 'M', 2),
    ("C3", 'H', 2),
    ("B2", 'b', 0),
    ("C4", 'L', 1),
    ("C5", 'M', 1),
    ("C6", 'H', 1),
    ("C7", '?', 2),
    ("C8", '?', 1),
];

/// Index of a place id (`B1`, `C1` …) in street order.
pub fn place_index(id: &str) -> Option<usize> {
    LAYOUT.iter().position(|l| l.0 == id)
}

/// The nominal k of a severity (the paper's values).
pub fn severity_k(s: char) -> f64 {
    match s {
        'L' => 5.0,
        'M' => 6.0,
        _ => 7.0,
    }
}

impl Scenario {
    /// Draw the scenario of a seed.
    pub fn new(seed: u64, catalog_error_m: f64) -> Scenario {
        let mut rng = Stream::new(seed, STREAM_SCENARIO);
        let n = LAYOUT.len();
        let length_m = FIRST_PLACE_M * 2.0 + PLACE_SPACING_M * (n - 1) as f64;
        let heading0 = round_to(rng.uniform_in(0.0, 360.0), 0.1);
        let bends = vec![
            Bend {
                x_m: FIRST_PLACE_M + 2.5 * PLACE_SPACING_M,
                turn_deg: round_to(rng.uniform_in(-20.0, 20.0), 0.1),
                length_m: 40.0,
            },
            Bend {
                x_m: FIRST_PLACE_M + 6.5 * PLACE_SPACING_M,
                turn_deg: round_to(rng.uniform_in(-20.0, 20.0), 0.1),
                length_m: 40.0,
            },
        ];
        let lat0 = round_to(rng.uniform_in(36.0, 41.0), 1e-4);
        let lon0 = round_to(rng.uniform_in(27.0, 40.0), 1e-4);
        let street = Street::new(lat0, lon0, length_m, heading0, bends);
        let mut places = Vec::with_capacity(n);
        for (i, &(id, mark, tracks)) in LAYOUT.iter().enumerate() {
            let x_m = FIRST_PLACE_M + PLACE_SPACING_M * i as f64;
            let kind = if mark == 'b' {
                draw_bump(&mut rng, i == 0)
            } else {
                draw_crossing(&mut rng, mark, tracks)
            };
            let err = if catalog_error_m > 0.0 {
                rng.normal_with(0.0, catalog_error_m)
            } else {
                0.0
            };
            let name = match mark {
                'b' => format!("bump {id}"),
                _ => format!("crossing {id}"),
            };
            places.push(Place {
                id: id.to_string(),
                name,
                x_m,
                x_catalog_m: x_m + round_to(err, 0.01),
                kind,
            });
        }
        let plain_k = (0..=n)
            .map(|_| round_to(rng.uniform_in(3.5, 4.5), 0.01))
            .collect();
        Scenario {
            street,
            places,
            plain_k,
        }
    }

    /// Raise or settle the panels of some crossings by up to `max_m`: each
    /// crossing's panel is off level with probability 1/2 (at least one
    /// is), raised or settled as a whole (one sign), by between a third of
    /// `max_m` and `max_m` at each edge, to the millimetre.
    pub fn set_level_steps(&mut self, seed: u64, max_m: f64) {
        let mut rng = Stream::new(seed, STREAM_PANELS);
        let crossings: Vec<usize> = (0..self.places.len())
            .filter(|&i| matches!(self.places[i].kind, PlaceKind::Crossing(_)))
            .collect();
        let mut on: Vec<bool> = crossings.iter().map(|_| rng.uniform() < 0.5).collect();
        if !on.iter().any(|&b| b) {
            let n = on.len();
            let i = (rng.uniform() * n as f64).floor() as usize;
            on[i.min(n - 1)] = true;
        }
        for (&i, &step) in crossings.iter().zip(&on) {
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            let mut h = [0.0; 2];
            for v in &mut h {
                *v = sign * round_to(rng.uniform_in(max_m / 3.0, max_m), 0.001);
            }
            if let (PlaceKind::Crossing(c), true) = (&mut self.places[i].kind, step) {
                c.panel_m = h;
            }
        }
    }

    /// Where the car turns round: (low x, high x), m.
    pub fn turn_points_m(&self) -> (f64, f64) {
        (TURN_M, self.street.length_m - TURN_M)
    }
}

fn draw_bump(rng: &mut Stream, long: bool) -> PlaceKind {
    let (chord_m, height_m) = if long {
        (
            round_to(rng.uniform_in(2.5, 3.7), 0.01),
            round_to(rng.uniform_in(0.06, 0.10), 0.001),
        )
    } else {
        (
            round_to(rng.uniform_in(1.2, 2.0), 0.01),
            round_to(rng.uniform_in(0.05, 0.08), 0.001),
        )
    };
    PlaceKind::Bump {
        chord_m,
        height_m,
        lead_m: 5.0,
    }
}

fn draw_crossing(rng: &mut Stream, mark: char, tracks: u32) -> PlaceKind {
    let hidden = ['L', 'M', 'H'][(rng.uniform() * 3.0).floor() as usize % 3];
    let (severity, true_severity) = if mark == '?' {
        (None, hidden)
    } else {
        (Some(mark), mark)
    };
    let k = round_to(severity_k(true_severity) + rng.uniform_in(-0.2, 0.2), 0.001);
    PlaceKind::Crossing(Crossing {
        tracks,
        severity,
        true_severity,
        k,
        approach_m: 3.5,
        gauge_m: 1.5,
        between_tracks_m: 3.0,
        groove_width_m: round_to(rng.uniform_in(0.07, 0.10), 0.01),
        groove_depth_m: round_to(rng.uniform_in(0.02, 0.04), 0.005),
        panel_m: [0.0, 0.0],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_bump_has_its_chord_and_height() {
        assert!((arc_height(0.0, 3.7, 0.08) - 0.08).abs() < 1e-12);
        assert_eq!(arc_height(1.85, 3.7, 0.08), 0.0);
        assert!(arc_height(1.8, 3.7, 0.08) > 0.0);
    }

    #[test]
    fn level_steps_are_off_by_default_and_bounded_when_on() {
        let flush = Scenario::new(5, 0.0);
        let panels = |s: &Scenario| -> Vec<[f64; 2]> {
            s.places
                .iter()
                .filter_map(|p| match &p.kind {
                    PlaceKind::Crossing(c) => Some(c.panel_m),
                    _ => None,
                })
                .collect()
        };
        assert!(panels(&flush).iter().all(|p| *p == [0.0, 0.0]));
        for seed in 1..20 {
            let mut s = Scenario::new(seed, 0.0);
            s.set_level_steps(seed, 0.06);
            let p = panels(&s);
            assert!(p.iter().any(|h| h[0] != 0.0), "seed {seed}: none stepped");
            for h in p.iter().filter(|h| h[0] != 0.0) {
                // one sign per panel, a third of the largest to the largest
                assert!(h[0] * h[1] > 0.0, "{h:?}");
                assert!(h
                    .iter()
                    .all(|v| (0.02 - 1e-9..=0.06 + 1e-9).contains(&v.abs())));
            }
            // nothing else drawn differently
            let plain = Scenario::new(seed, 0.0);
            assert_eq!(s.plain_k, plain.plain_k);
        }
    }

    #[test]
    fn windows_follow_the_format() {
        let s = Scenario::new(3, 0.0);
        let len: Vec<f64> = s.places.iter().map(|p| p.window_len_m()).collect();
        assert_eq!(len[1], 13.0);
        assert_eq!(len[5], 8.5);
        if let PlaceKind::Crossing(c) = &s.places[1].kind {
            assert_eq!(c.rails_m(), vec![3.5, 5.0, 8.0, 9.5]);
            let g = c.grooves_m();
            assert_eq!(g.len(), 4);
            assert!((g[1].1 - 5.0).abs() < 1e-12 && (g[2].0 - 8.0).abs() < 1e-12);
        } else {
            panic!("C1 is a crossing");
        }
    }
}
