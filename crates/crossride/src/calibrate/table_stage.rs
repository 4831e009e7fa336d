//! The table stage: the paper's Tables 3 and 4 (a_wz by speed and
//! severity) with the calibrated vehicle and the fitted k, on the median
//! geometry of the catalogue's crossings of each rating.

use super::montecarlo::McError;
use super::roughness::KFit;
use super::table::{discomfort_table_ext, TableCell, TablePlan};
use crate::places::{Catalog, PlaceKind, Severity};
use crate::road::geometry::Crossing;
use crate::stats::median;
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use std::collections::BTreeMap;

/// The paper's k per severity, used for a class the passes did not fit.
pub const PAPER_K: [(Severity, f64); 3] =
    [(Severity::L, 5.0), (Severity::M, 6.0), (Severity::H, 7.0)];

/// Median geometry of the catalogue's crossings rated `severity` (all
/// crossings when none is rated so, or for `None`); the defaults of a
/// catalogue without crossings are the paper's.
pub fn table_geometry(catalog: &Catalog, severity: Option<Severity>) -> Crossing {
    let all: Vec<&crate::places::Crossing> = catalog
        .places
        .iter()
        .filter_map(|p| match &p.kind {
            PlaceKind::Crossing(c) => Some(c),
            PlaceKind::Bump(_) => None,
        })
        .collect();
    let rated: Vec<&crate::places::Crossing> = all
        .iter()
        .copied()
        .filter(|c| severity.is_some() && c.severity == severity)
        .collect();
    let cs = if rated.is_empty() { all } else { rated };
    let m = |f: &dyn Fn(&crate::places::Crossing) -> f64, d: f64| {
        median(&mut cs.iter().map(|c| f(c)).collect::<Vec<_>>()).unwrap_or(d)
    };
    Crossing {
        tracks: 2,
        approach_m: m(&|c| c.approach_m, 3.5),
        gauge_m: m(&|c| c.gauge_m, 1.5),
        between_tracks_m: m(&|c| c.between_tracks_m, 3.0),
        groove_width_m: m(&|c| c.groove_width_m, 0.10),
        groove_depth_m: m(&|c| c.groove_depth_m, 0.03),
        // the severity table is of the surface: k means roughness only
        panel: crate::road::geometry::Panel::FLUSH,
    }
}

/// The table's cells and the flangeway `[width, depth]` (m) used per
/// severity.
pub struct TableStage {
    /// Double track first, then L, M, H, then speed.
    pub cells: Vec<TableCell>,
    /// Per severity code.
    pub grooves_m: BTreeMap<String, [f64; 2]>,
}

/// Simulate the table: each severity at its fitted k (the paper's when not
/// fitted) on its own crossings' median geometry.
///
/// # Errors
/// [`McError`] when a cell cannot be simulated.
pub fn table_stage(
    catalog: &Catalog,
    classes: &BTreeMap<Severity, KFit>,
    params: &QuarterCarParams,
    model: &Extension,
    speeds_kmh: &[f64],
    runs: usize,
    seed: u64,
) -> Result<TableStage, McError> {
    // Each severity with its own crossings' flangeways: with point contact a
    // groove deeper than the tyre's static deflection dominates a_wz at low
    // speed, so one median groove for all classes would misstate L.
    let mut cells = Vec::new();
    let mut grooves_m = BTreeMap::new();
    for (sev, k_paper) in PAPER_K {
        let name = sev.as_str();
        let g = table_geometry(catalog, Some(sev));
        grooves_m.insert(name.to_string(), [g.groove_width_m, g.groove_depth_m]);
        let plan = TablePlan {
            speeds_kmh: speeds_kmh.to_vec(),
            severities: vec![(name.to_string(), classes.get(&sev).map_or(k_paper, |f| f.k))],
            crossing: g,
            runs,
            seed,
        };
        cells.extend(discomfort_table_ext(&plan, params, model)?);
    }
    // Rows as before: double track first, then L, M, H, then speed.
    let rank = |s: &str| ["L", "M", "H"].iter().position(|x| *x == s);
    cells.sort_by_key(|c| (std::cmp::Reverse(c.tracks), rank(&c.severity)));
    Ok(TableStage { cells, grooves_m })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn catalog(crossings: &[(&str, Option<&str>, f64)]) -> Catalog {
        let features: Vec<String> = crossings
            .iter()
            .map(|(id, sev, depth)| {
                let sev = sev.map_or("null".to_string(), |s| format!("\"{s}\""));
                format!(
                    r#"{{"type":"Feature","geometry":{{"type":"Point","coordinates":[30.5,37.7]}},
                    "properties":{{"id":"{id}","kind":"crossing","road_bearing_deg":78,"tracks":2,
                    "severity":{sev},"groove_depth_m":{depth}}}}}"#
                )
            })
            .collect();
        let text = format!(
            r#"{{"type":"FeatureCollection","features":[{}]}}"#,
            features.join(",")
        );
        Catalog::parse(&text, "inline").unwrap()
    }

    #[test]
    fn the_geometry_is_the_median_of_the_rated_crossings_else_of_all() {
        let cat = catalog(&[
            ("C1", Some("L"), 0.02),
            ("C2", Some("L"), 0.05),
            ("C3", Some("L"), 0.03),
            ("C4", Some("M"), 0.04),
        ]);
        assert_eq!(table_geometry(&cat, Some(Severity::L)).groove_depth_m, 0.03);
        assert_eq!(table_geometry(&cat, Some(Severity::M)).groove_depth_m, 0.04);
        // No crossing rated H: all four, median of an even count.
        assert_eq!(
            table_geometry(&cat, Some(Severity::H)).groove_depth_m,
            0.035
        );
        assert_eq!(table_geometry(&cat, None).groove_depth_m, 0.035);
        let empty = Catalog::parse(r#"{"type":"FeatureCollection","features":[]}"#, "e").unwrap();
        assert_eq!(
            table_geometry(&empty, None).groove_depth_m,
            0.03,
            "the default"
        );
    }

    #[test]
    fn a_class_without_a_fitted_k_uses_the_papers() {
        let cat = catalog(&[("C1", Some("L"), 0.02), ("C2", Some("M"), 0.03)]);
        let fitted: BTreeMap<Severity, KFit> = [(
            Severity::M,
            KFit {
                k: 6.4,
                ci95: [6.2, 6.6],
                k_int: 6,
                iso_class: "D".into(),
                gd_n0_m3: 1e-5,
                passes: 3,
            },
        )]
        .into();
        let t = table_stage(
            &cat,
            &fitted,
            &QuarterCarParams::default(),
            &Extension::None,
            &[30.0],
            4,
            1,
        )
        .unwrap();
        let k = |s: &str| t.cells.iter().find(|c| c.severity == s).map(|c| c.k);
        assert_eq!(k("L"), Some(5.0));
        assert_eq!(k("M"), Some(6.4));
        assert_eq!(k("H"), Some(7.0));
        assert_eq!(t.grooves_m["L"], [0.10, 0.02]);
        assert!(t.cells.iter().all(|c| c.mean_awz_mps2 > 0.0));
        // Double track first, then L, M, H.
        let order: Vec<(u8, &str)> = t
            .cells
            .iter()
            .map(|c| (c.tracks, c.severity.as_str()))
            .collect();
        let mut sorted = order.clone();
        sorted.sort_by_key(|(tr, s)| {
            (
                std::cmp::Reverse(*tr),
                ["L", "M", "H"].iter().position(|x| x == s),
            )
        });
        assert_eq!(order, sorted);
    }
}
