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
use serde::Serialize;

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

/// The paper's crisp class of `a_w_mps2`; `"unknown"` for a NaN reading.
pub fn paper_class(a_w_mps2: f64) -> &'static str {
    PAPER_CLASSES
        .iter()
        .find(|(hi, _)| a_w_mps2 < *hi)
        .map_or("unknown", |c| c.1)
}

/// Severity of a railroad crossing (ASTM D6433 distress 14 levels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Severity {
    /// L.
    Low,
    /// M.
    Medium,
    /// H.
    High,
}

impl Severity {
    /// The one-letter code: `L`, `M`, `H`.
    pub fn code(self) -> &'static str {
        match self {
            Severity::Low => "L",
            Severity::Medium => "M",
            Severity::High => "H",
        }
    }
}

/// The paper's rule for double-track crossings driven at 30–40 km/h:
/// `a_wz_mps2` < 0.8 Low, 0.8–1.25 Medium (both bounds inclusive), > 1.25 High.
/// `None` outside that speed range or for a NaN reading.
pub fn severity_double_track(a_wz_mps2: f64, speed_kmh: f64) -> Option<Severity> {
    if !(30.0..=40.0).contains(&speed_kmh) || a_wz_mps2.is_nan() {
        return None;
    }
    Some(if a_wz_mps2 < 0.8 {
        Severity::Low
    } else if a_wz_mps2 <= 1.25 {
        Severity::Medium
    } else {
        Severity::High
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
    }

    #[test]
    fn severity_rule() {
        assert_eq!(severity_double_track(0.79, 35.0), Some(Severity::Low));
        assert_eq!(severity_double_track(0.8, 30.0), Some(Severity::Medium));
        assert_eq!(severity_double_track(1.25, 40.0), Some(Severity::Medium));
        assert_eq!(severity_double_track(1.26, 40.0), Some(Severity::High));
        assert_eq!(severity_double_track(1.0, 50.0), None);
    }
}
