//! Crossing, bump and plain-road geometry, and whole simulated sections.
//!
//! [`Crossing`] and [`Bump`] are plain structs with the catalogue's field
//! names; [`Relief`] is the deterministic height they add; [`Section`] puts a
//! relief in a window behind a lead-in, on an ISO 8608 random road of
//! roughness k, and [`Section::sample`] turns it into heights at any spacing
//! (including the paper's v/1000).
//!
//! The random roughness of a section is one Eq. 6 profile whose length is the
//! whole section (lead-in + window), so Δn = 1/(lead + window); the relief is
//! added on top. For a crossing the roughness is class k "around and between
//! the rails" (the paper's L/M/H at k = 5/6/7); for a bump it is class A (k = 3)
//! before and after, as in the paper's calibration sections.
//!
//! ```
//! use crossride::road::geometry::{Crossing, Section};
//! use crossride::rng::Stream;
//! let s = Section::crossing(Crossing::paper(2), 5.0, 20.0);
//! assert!((s.window_m - 13.0).abs() < 1e-12);
//! let road = s.sample(30.0 / 3.6 / 1000.0, &mut Stream::new(1, 0)).unwrap();
//! assert_eq!(road.window.len(), 1560);
//! ```

use super::profile::{random_profile, ProfileSpec, RoadProfile};
use super::RoadError;
use crate::rng::Stream;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Roughness of the road around a calibration bump, ISO 8608 k: class A,
/// as the paper's calibration sections.
pub const BUMP_ROAD_K: f64 = 3.0;

/// A level crossing of one or two tracks, in the catalogue's terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// Number of tracks, 1 or 2.
    pub tracks: u8,
    /// Road before the first rail and after the last, m (paper: 3.5).
    pub approach_m: f64,
    /// Rail gauge, m (paper: 1.5 for standard track).
    pub gauge_m: f64,
    /// Between the inner rails of the two tracks, m (paper: 3.0).
    pub between_tracks_m: f64,
    /// Flangeway groove width on the inner side of each rail, m (paper: ~0.10).
    pub groove_width_m: f64,
    /// Groove depth below the road, m (the paper gives none; 0 leaves them out).
    pub groove_depth_m: f64,
    /// The panel's level against the road, in the direction of travel
    /// (flush unless fitted: the catalogue does not record it).
    #[serde(default)]
    pub panel: Panel,
}

/// A crossing panel's level against the road on each side, as the car
/// meets it: the panel (the rails and the surface around them) ends
/// `edge_m` outside the outer rails, where it sits `entry_m` above the road
/// it is entered from and `exit_m` above the road it is left onto
/// (negative: settled). A rigid panel, so its level runs linearly between
/// the two edges. All zero: flush.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    /// Distance of the panel's edges outside the outer rails, m.
    pub edge_m: f64,
    /// Level at the edge met first, m.
    pub entry_m: f64,
    /// Level at the edge met last, m.
    pub exit_m: f64,
}

impl Panel {
    /// Flush: no step.
    pub const FLUSH: Panel = Panel {
        edge_m: 0.0,
        entry_m: 0.0,
        exit_m: 0.0,
    };

    /// The same panel driven the other way.
    pub fn reversed(self) -> Panel {
        Panel {
            edge_m: self.edge_m,
            entry_m: self.exit_m,
            exit_m: self.entry_m,
        }
    }

    /// Whether it has any step.
    pub fn is_flush(&self) -> bool {
        self.entry_m == 0.0 && self.exit_m == 0.0
    }
}

/// The catalogue's description of a crossing as the road model takes it.
impl From<&crate::places::Crossing> for Crossing {
    fn from(c: &crate::places::Crossing) -> Self {
        Crossing {
            tracks: c.tracks,
            approach_m: c.approach_m,
            gauge_m: c.gauge_m,
            between_tracks_m: c.between_tracks_m,
            groove_width_m: c.groove_width_m,
            groove_depth_m: c.groove_depth_m,
            panel: Panel::FLUSH,
        }
    }
}

impl Crossing {
    /// The paper's crossing: 3.5 m approach, 1.5 m gauge, 3 m between tracks,
    /// 10 cm grooves, depth 0 (not given in the paper).
    pub fn paper(tracks: u8) -> Crossing {
        Crossing {
            tracks,
            approach_m: 3.5,
            gauge_m: 1.5,
            between_tracks_m: 3.0,
            groove_width_m: 0.10,
            groove_depth_m: 0.0,
            panel: Panel::FLUSH,
        }
    }

    /// This crossing with panel `panel`.
    pub fn with_panel(&self, panel: Panel) -> Crossing {
        Crossing {
            panel,
            ..self.clone()
        }
    }

    /// Check the numbers.
    ///
    /// # Errors
    /// [`RoadError::BadGeometry`] naming the field.
    pub fn validate(&self) -> Result<(), RoadError> {
        let bad = |field: &'static str, value: f64| RoadError::BadGeometry { field, value };
        if !(1..=2).contains(&self.tracks) {
            return Err(bad("tracks", self.tracks as f64));
        }
        for (field, v) in [
            ("approach_m", self.approach_m),
            ("gauge_m", self.gauge_m),
            ("between_tracks_m", self.between_tracks_m),
            ("groove_width_m", self.groove_width_m),
            ("groove_depth_m", self.groove_depth_m),
        ] {
            if !v.is_finite() || !(0.0..=100.0).contains(&v) {
                return Err(bad(field, v));
            }
        }
        if 2.0 * self.groove_width_m > self.gauge_m {
            return Err(bad("groove_width_m", self.groove_width_m));
        }
        let p = &self.panel;
        if !(p.edge_m.is_finite() && (0.0..=self.approach_m).contains(&p.edge_m)) {
            return Err(bad("panel.edge_m", p.edge_m));
        }
        for (field, v) in [("panel.entry_m", p.entry_m), ("panel.exit_m", p.exit_m)] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return Err(bad(field, v));
            }
        }
        Ok(())
    }

    /// Rail positions from the window start, m.
    pub fn rails_m(&self) -> Vec<f64> {
        let (r, n) = self.rails();
        r[..n].to_vec()
    }

    /// [`Crossing::rails_m`] without an allocation: the positions and how
    /// many (2 or 4). The heights are evaluated at every sample of every
    /// simulated pass, where a `Vec` per call was a tenth of a survey.
    fn rails(&self) -> ([f64; 4], usize) {
        let r1 = self.approach_m;
        let r2 = r1 + self.gauge_m;
        if self.tracks == 1 {
            return ([r1, r2, r2, r2], 2);
        }
        let r3 = r2 + self.between_tracks_m;
        ([r1, r2, r3, r3 + self.gauge_m], 4)
    }

    /// The evaluated length: approach + rails + departure (13 m double, 8.5 m
    /// single in the paper).
    pub fn window_m(&self) -> f64 {
        let (r, n) = self.rails();
        r[n - 1] + self.approach_m
    }

    /// Flangeway spans [start, end) from the window start, m: on the inner side
    /// (towards the other rail of the same track) of every rail.
    pub fn grooves_m(&self) -> Vec<(f64, f64)> {
        let w = self.groove_width_m;
        self.rails_m()
            .chunks(2)
            .flat_map(|t| [(t[0], t[0] + w), (t[1] - w, t[1])])
            .collect()
    }

    /// The panel's edges from the window start, m.
    pub fn panel_edges_m(&self) -> (f64, f64) {
        let (r, n) = self.rails();
        (r[0] - self.panel.edge_m, r[n - 1] + self.panel.edge_m)
    }

    /// Height the crossing adds at `x_m` from the window start: −depth in
    /// a groove, plus the panel's level on the panel (0 on a flush one).
    pub fn height_m(&self, x_m: f64) -> f64 {
        let (r, n) = self.rails();
        let w = self.groove_width_m;
        // each track's flangeways lie inside its two rails (`grooves_m`)
        let inside = r[..n]
            .chunks(2)
            .any(|t| (x_m >= t[0] && x_m < t[0] + w) || (x_m >= t[1] - w && x_m < t[1]));
        let groove = if inside { -self.groove_depth_m } else { 0.0 };
        groove + self.panel_height_m(x_m)
    }

    /// The panel's level at `x_m` from the window start, m (0 off the panel).
    pub fn panel_height_m(&self, x_m: f64) -> f64 {
        let p = &self.panel;
        if p.is_flush() {
            return 0.0;
        }
        let (a, b) = self.panel_edges_m();
        if !(a..b).contains(&x_m) {
            return 0.0;
        }
        p.entry_m + (x_m - a) / (b - a) * (p.exit_m - p.entry_m)
    }
}

/// A circular-arc speed bump between lead-in and lead-out of class A road.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bump {
    /// Chord (length along the road), m.
    pub chord_m: f64,
    /// Height at the middle, m.
    pub height_m: f64,
    /// Class A road before and after the bump inside the window, m (paper: 5).
    pub lead_m: f64,
}

/// The catalogue's description of a bump as the road model takes it.
impl From<&crate::places::Bump> for Bump {
    fn from(b: &crate::places::Bump) -> Self {
        Bump {
            chord_m: b.chord_m,
            height_m: b.height_m,
            lead_m: b.lead_m,
        }
    }
}

impl Bump {
    /// Check the numbers.
    ///
    /// # Errors
    /// [`RoadError::BadGeometry`] naming the field.
    pub fn validate(&self) -> Result<(), RoadError> {
        for (field, v, lo) in [
            ("chord_m", self.chord_m, 1e-3),
            ("height_m", self.height_m, 0.0),
            ("lead_m", self.lead_m, 0.0),
        ] {
            if !v.is_finite() || v < lo || v > 100.0 {
                return Err(RoadError::BadGeometry { field, value: v });
            }
        }
        Ok(())
    }

    /// Window: lead + chord + lead, m.
    pub fn window_m(&self) -> f64 {
        2.0 * self.lead_m + self.chord_m
    }

    /// Height of the arc at `x_m` from the window start: a circular segment of
    /// radius R = (c²/4 + h²)/(2h).
    pub fn height_at_m(&self, x_m: f64) -> f64 {
        let u = x_m - self.lead_m;
        let (c, h) = (self.chord_m, self.height_m);
        if h <= 0.0 || !(0.0..=c).contains(&u) {
            return 0.0;
        }
        let r = (c * c / 4.0 + h * h) / (2.0 * h);
        let d = u - c / 2.0;
        ((r * r - d * d).max(0.0).sqrt() - (r - h)).max(0.0)
    }
}

/// The deterministic shape inside a section's window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Relief {
    /// Rails and flangeways.
    Crossing(Crossing),
    /// An arc bump.
    Bump(Bump),
    /// Nothing: plain road of the section's class, window this long, m.
    Plain(f64),
}

impl Relief {
    /// Window length, m.
    pub fn window_m(&self) -> f64 {
        match self {
            Relief::Crossing(c) => c.window_m(),
            Relief::Bump(b) => b.window_m(),
            Relief::Plain(l) => *l,
        }
    }

    /// Height added at `x_m` from the window start, m.
    pub fn height_m(&self, x_m: f64) -> f64 {
        match self {
            Relief::Crossing(c) => c.height_m(x_m),
            Relief::Bump(b) => b.height_at_m(x_m),
            Relief::Plain(_) => 0.0,
        }
    }

    fn validate(&self) -> Result<(), RoadError> {
        match self {
            Relief::Crossing(c) => c.validate(),
            Relief::Bump(b) => b.validate(),
            Relief::Plain(l) if !(l.is_finite() && *l > 0.0) => Err(RoadError::BadGeometry {
                field: "length_m",
                value: *l,
            }),
            Relief::Plain(_) => Ok(()),
        }
    }
}

/// A simulated stretch: random road of roughness `k` for `lead_m`, then the
/// window with its relief.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// The paper's roughness coefficient of the random road (whole section).
    pub k: f64,
    /// Road before the window, m (settling; not evaluated).
    pub lead_m: f64,
    /// Evaluated length, m.
    pub window_m: f64,
    /// What the window holds.
    pub relief: Relief,
}

/// A section sampled to heights.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledRoad {
    /// The whole road (lead-in and window), roughness plus relief.
    pub profile: RoadProfile,
    /// Sample indices of the window in `profile`.
    pub window: Range<usize>,
}

impl Section {
    /// A crossing on class-k road behind `lead_m` of the same road.
    pub fn crossing(c: Crossing, k: f64, lead_m: f64) -> Section {
        Section {
            k,
            lead_m,
            window_m: c.window_m(),
            relief: Relief::Crossing(c),
        }
    }

    /// A bump on class A road ([`BUMP_ROAD_K`]), as the paper's calibration sections.
    pub fn bump(b: Bump, lead_m: f64) -> Section {
        Section {
            k: BUMP_ROAD_K,
            lead_m,
            window_m: b.window_m(),
            relief: Relief::Bump(b),
        }
    }

    /// Plain road of roughness k, `length_m` evaluated after `lead_m`.
    pub fn plain(length_m: f64, k: f64, lead_m: f64) -> Section {
        Section {
            k,
            lead_m,
            window_m: length_m,
            relief: Relief::Plain(length_m),
        }
    }

    /// The roughness profile's specification at spacing `dx_m`: length lead +
    /// window, so Δn = 1/(lead + window).
    ///
    /// # Errors
    /// [`RoadError`] for bad geometry or spacing.
    pub fn spec(&self, dx_m: f64) -> Result<ProfileSpec, RoadError> {
        self.relief.validate()?;
        if !(self.lead_m.is_finite() && self.lead_m >= 0.0) {
            return Err(RoadError::BadGeometry {
                field: "lead_m",
                value: self.lead_m,
            });
        }
        ProfileSpec::new(self.k, self.lead_m + self.window_m, dx_m)
    }

    /// Sample range of the window at spacing `dx_m` within `samples`.
    pub fn window_range(&self, dx_m: f64, samples: usize) -> Range<usize> {
        let start = ((self.lead_m / dx_m).round() as usize).min(samples);
        let len = (self.window_m / dx_m).round() as usize;
        start..(start + len).min(samples)
    }

    /// The relief alone sampled over the whole section (zero in the lead-in).
    ///
    /// # Errors
    /// As [`Section::spec`].
    pub fn relief_heights(&self, dx_m: f64) -> Result<Vec<f64>, RoadError> {
        let n = self.spec(dx_m)?.samples;
        let w = self.window_range(dx_m, n);
        Ok((0..n)
            .map(|i| {
                if w.contains(&i) {
                    self.relief.height_m((i - w.start) as f64 * dx_m)
                } else {
                    0.0
                }
            })
            .collect())
    }

    /// A fresh random realisation: roughness (FFT synthesis of Eq. 6) plus relief.
    ///
    /// # Errors
    /// As [`Section::spec`].
    pub fn sample(&self, dx_m: f64, stream: &mut Stream) -> Result<SampledRoad, RoadError> {
        let spec = self.spec(dx_m)?;
        let mut profile = random_profile(&spec, stream);
        for (h, r) in profile.heights_m.iter_mut().zip(self.relief_heights(dx_m)?) {
            *h += r;
        }
        let window = self.window_range(dx_m, spec.samples);
        Ok(SampledRoad { profile, window })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_windows_are_13_and_8_5_m() {
        assert!((Crossing::paper(2).window_m() - 13.0).abs() < 1e-12);
        assert!((Crossing::paper(1).window_m() - 8.5).abs() < 1e-12);
        assert_eq!(Crossing::paper(2).rails_m(), vec![3.5, 5.0, 8.0, 9.5]);
    }

    #[test]
    fn grooves_sit_inside_each_track() {
        let mut c = Crossing::paper(2);
        c.groove_depth_m = 0.02;
        let g = c.grooves_m();
        assert_eq!(g.len(), 4);
        assert!((g[0].0 - 3.5).abs() < 1e-12 && (g[0].1 - 3.6).abs() < 1e-12);
        assert!((g[1].0 - 4.9).abs() < 1e-12 && (g[1].1 - 5.0).abs() < 1e-12);
        assert_eq!(c.height_m(3.55), -0.02);
        assert_eq!(c.height_m(3.45), 0.0);
        assert_eq!(c.height_m(6.0), 0.0);
    }

    #[test]
    fn heights_agree_with_the_listed_grooves_and_panel() {
        // the allocation-free height against the listed flangeways, on
        // both track counts with a stepped panel, every 1 mm of the window
        for tracks in [1, 2] {
            let mut c = Crossing::paper(tracks);
            c.groove_depth_m = 0.025;
            c.panel = Panel {
                edge_m: 0.4,
                entry_m: 0.02,
                exit_m: -0.01,
            };
            let g = c.grooves_m();
            assert_eq!(g.len(), 2 * tracks as usize);
            let (a, b) = c.panel_edges_m();
            let r = c.rails_m();
            assert_eq!((a, b), (r[0] - 0.4, r[r.len() - 1] + 0.4));
            for i in -100..=(c.window_m() * 1000.0) as i64 + 100 {
                let x = i as f64 * 1e-3;
                let groove = if g.iter().any(|&(a, b)| x >= a && x < b) {
                    -0.025
                } else {
                    0.0
                };
                let panel = if (a..b).contains(&x) {
                    0.02 + (x - a) / (b - a) * (-0.01 - 0.02)
                } else {
                    0.0
                };
                assert_eq!(c.height_m(x), groove + panel, "{tracks} tracks, x {x}");
            }
        }
    }

    #[test]
    fn arc_has_its_height_in_the_middle_and_zero_at_the_ends() {
        let b = Bump {
            chord_m: 3.0,
            height_m: 0.08,
            lead_m: 5.0,
        };
        assert!((b.height_at_m(6.5) - 0.08).abs() < 1e-12);
        assert!(b.height_at_m(5.0).abs() < 1e-12 && b.height_at_m(8.0).abs() < 1e-12);
        // Independent: sagitta of a chord 1 m off-centre, R = (2.25 + 0.0064)/0.16.
        let r: f64 = (2.25 + 0.0064) / 0.16;
        let y = (r * r - 1.0).sqrt() - (r - 0.08);
        assert!((b.height_at_m(7.5) - y).abs() < 1e-12);
    }

    #[test]
    fn bad_geometry_names_the_field() {
        let mut c = Crossing::paper(3);
        assert!(matches!(
            c.validate(),
            Err(RoadError::BadGeometry {
                field: "tracks",
                ..
            })
        ));
        c.tracks = 1;
        c.gauge_m = f64::NAN;
        let e = Section::crossing(c, 5.0, 10.0).spec(0.01).unwrap_err();
        assert!(e.to_string().contains("gauge_m"), "{e}");
    }
}
