//! Comfort classes of an a_w reading: the ISO 2631-1 overlapping reaction
//! ranges ([`iso_reactions`], a reading may belong to two), the paper's crisp
//! classes with the overlaps split at their midpoints ([`paper_class`]), and the
//! paper's crossing severity rule ([`Severity`], [`severity_double_track`]).
//!
//! ```
//! use crossride::comfort::classes::{iso_reactions, paper_class};
//! assert_eq!(iso_reactions(0.55), vec!["a little uncomfortable", "fairly uncomfortable"]);
//! assert_eq!(paper_class(0.55), "a little uncomfortable");
//! ```
pub use crate::places::Severity;
use serde::{Deserialize, Serialize};

/// ISO 2631-1 (Annex C) reaction ranges as `(from, to, name)`, m/s²; each
/// range is half open `[from, to)`.
pub const ISO_RANGES: [(f64, f64, &str); 6] = [
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, f64::INFINITY, "extremely uncomfortable"),
];

/// The paper's crisp classes: upper bounds (exclusive) and names; the overlaps
/// of [`ISO_RANGES`] are split at their midpoints (0.565, 0.9, 1.425, 2.25).
pub const PAPER_CLASSES: [(f64, &str); 6] = [
    (0.315, "not uncomfortable"),
    (0.565, "a little uncomfortable"),
    (0.9, "fairly uncomfortable"),
    (1.425, "uncomfortable"),
    (2.25, "very uncomfortable"),
    (f64::INFINITY, "extremely uncomfortable"),
];

/// Every ISO 2631-1 reaction range that holds `a_w_mps2` (one or two names, in
/// increasing order); empty for a negative or NaN reading.
pub fn iso_reactions(a_w_mps2: f64) -> Vec<&'static str> {
    ISO_RANGES
        .iter()
        .filter(|(lo, hi, _)| *lo <= a_w_mps2 && a_w_mps2 < *hi)
        .map(|r| r.2)
        .collect()
}

/// The paper's crisp class of `a_w_mps2` by its ISO name; `"unknown"` for a
/// NaN reading.
pub fn paper_class(a_w_mps2: f64) -> &'static str {
    label_of(ComfortClass::of(a_w_mps2))
}

/// One of the paper's crisp comfort classes ([`PAPER_CLASSES`]). Pass
/// records write it snake_case (`a_little_uncomfortable`); reports and
/// `awz` print the ISO name ([`ComfortClass::label`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComfortClass {
    /// a_w < 0.315 m/s².
    NotUncomfortable,
    /// 0.315–0.565 m/s².
    ALittleUncomfortable,
    /// 0.565–0.9 m/s².
    FairlyUncomfortable,
    /// 0.9–1.425 m/s².
    Uncomfortable,
    /// 1.425–2.25 m/s².
    VeryUncomfortable,
    /// 2.25 m/s² and above.
    ExtremelyUncomfortable,
}

impl ComfortClass {
    /// In increasing order, as [`PAPER_CLASSES`].
    pub const ALL: [ComfortClass; 6] = [
        ComfortClass::NotUncomfortable,
        ComfortClass::ALittleUncomfortable,
        ComfortClass::FairlyUncomfortable,
        ComfortClass::Uncomfortable,
        ComfortClass::VeryUncomfortable,
        ComfortClass::ExtremelyUncomfortable,
    ];

    /// The class of `a_w_mps2` by the paper's bounds; `None` for NaN.
    pub fn of(a_w_mps2: f64) -> Option<ComfortClass> {
        PAPER_CLASSES
            .iter()
            .position(|(hi, _)| a_w_mps2 < *hi)
            .map(|i| Self::ALL[i])
    }

    /// The ISO 2631-1 name (`a little uncomfortable`).
    pub fn label(self) -> &'static str {
        PAPER_CLASSES[self as usize].1
    }

    /// The snake_case name of the pass records (`a_little_uncomfortable`).
    pub fn as_str(self) -> &'static str {
        match self {
            ComfortClass::NotUncomfortable => "not_uncomfortable",
            ComfortClass::ALittleUncomfortable => "a_little_uncomfortable",
            ComfortClass::FairlyUncomfortable => "fairly_uncomfortable",
            ComfortClass::Uncomfortable => "uncomfortable",
            ComfortClass::VeryUncomfortable => "very_uncomfortable",
            ComfortClass::ExtremelyUncomfortable => "extremely_uncomfortable",
        }
    }
}

impl PartialEq<&str> for ComfortClass {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// The ISO name of a class, `"unknown"` for none.
pub fn label_of(c: Option<ComfortClass>) -> &'static str {
    c.map_or("unknown", ComfortClass::label)
}

/// A class serialised by its ISO name, `"unknown"` for none (the survey
/// report's `comfort_class`).
pub mod label_or_unknown {
    use super::ComfortClass;
    use serde::Serializer;

    /// Serialise `c` as its label.
    pub fn serialize<S: Serializer>(c: &Option<ComfortClass>, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(super::label_of(*c))
    }
}

/// The paper's rule for double-track crossings driven at 30–40 km/h:
/// `a_wz_mps2` < 0.8 L, 0.8–1.25 M (both bounds inclusive), > 1.25 H.
/// `None` outside that speed range or for a NaN reading.
pub fn severity_double_track(a_wz_mps2: f64, speed_kmh: f64) -> Option<Severity> {
    if !(30.0..=40.0).contains(&speed_kmh) || a_wz_mps2.is_nan() {
        return None;
    }
    Some(if a_wz_mps2 < 0.8 {
        Severity::L
    } else if a_wz_mps2 <= 1.25 {
        Severity::M
    } else {
        Severity::H
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_ranges_overlap_as_published() {
        assert_eq!(iso_reactions(0.2), vec!["not uncomfortable"]);
        assert_eq!(iso_reactions(0.315), vec!["a little uncomfortable"]);
        assert_eq!(
            iso_reactions(0.9),
            vec!["fairly uncomfortable", "uncomfortable"]
        );
        assert_eq!(
            iso_reactions(1.3),
            vec!["uncomfortable", "very uncomfortable"]
        );
        assert_eq!(
            iso_reactions(2.2),
            vec!["very uncomfortable", "extremely uncomfortable"]
        );
        assert_eq!(iso_reactions(7.0), vec!["extremely uncomfortable"]);
        assert!(iso_reactions(f64::NAN).is_empty());
    }

    #[test]
    fn paper_midpoints() {
        // Midpoints of the overlaps, computed here from the ISO ranges.
        let mids = [
            (0.5 + 0.63) / 2.0,
            (0.8 + 1.0) / 2.0,
            (1.25 + 1.6) / 2.0,
            (2.0 + 2.5) / 2.0,
        ];
        for (m, c) in mids.iter().zip(&PAPER_CLASSES[1..5]) {
            assert!((m - c.0).abs() < 1e-12);
        }
        assert_eq!(paper_class(0.564), "a little uncomfortable");
        assert_eq!(paper_class(0.565), "fairly uncomfortable");
        assert_eq!(paper_class(3.0), "extremely uncomfortable");
        assert_eq!(paper_class(f64::NAN), "unknown");
        for (c, (_, name)) in ComfortClass::ALL.iter().zip(&PAPER_CLASSES) {
            assert_eq!(c.label(), *name);
            assert_eq!(c.as_str(), name.replace(' ', "_"));
        }
        assert_eq!(ComfortClass::of(0.2), Some(ComfortClass::NotUncomfortable));
        assert_eq!(ComfortClass::of(f64::INFINITY), None);
    }

    #[test]
    fn severity_rule() {
        assert_eq!(severity_double_track(0.79, 35.0), Some(Severity::L));
        assert_eq!(severity_double_track(0.8, 30.0), Some(Severity::M));
        assert_eq!(severity_double_track(1.25, 40.0), Some(Severity::M));
        assert_eq!(severity_double_track(1.26, 40.0), Some(Severity::H));
        assert_eq!(severity_double_track(1.0, 50.0), None);
    }
}
