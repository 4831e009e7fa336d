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
