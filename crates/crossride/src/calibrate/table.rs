//! Discomfort tables with the calibrated model: the paper's Table 4 (mean
//! a_wz) and Table 3 (SD) for 10–50 km/h, single and double track, each
//! severity at its fitted k.
//!
//! Main types: [`TablePlan`] (speeds, tracks, severities with their k, the
//! crossing geometry, runs, seed) and [`TableCell`] (one mean and SD). The
//! geometry is the catalogue's (median flangeway width and depth over its
//! crossings), the sections the same periodic windows as the roughness fit.

use super::extended::model_values;
use super::montecarlo::{McError, PassConfig};
use super::roughness::section;
use crate::road::geometry::Crossing;
use crate::stats::summarize;
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use serde::{Deserialize, Serialize};

/// What to tabulate.
#[derive(Clone, Debug, PartialEq)]
pub struct TablePlan {
    /// Speeds, km/h.
    pub speeds_kmh: Vec<f64>,
    /// Severity name and its k.
    pub severities: Vec<(String, f64)>,
    /// The crossing geometry (tracks set per row).
    pub crossing: Crossing,
    /// Monte Carlo runs per cell.
    pub runs: usize,
    /// Seed.
    pub seed: u64,
}

/// One cell of Tables 3 and 4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableCell {
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// 1 or 2 tracks.
    pub tracks: u8,
    /// Severity name.
    pub severity: String,
    /// The k simulated.
    pub k: f64,
    /// Mean a_wz (Table 4), m/s² (`_mps2`).
    #[serde(rename = "mean_awz")]
    pub mean_awz_mps2: f64,
    /// SD of a_wz (Table 3), m/s² (`_mps2`).
    #[serde(rename = "sd_awz")]
    pub sd_awz_mps2: f64,
}

/// Run the plan with vehicle `params`.
///
/// # Errors
/// [`McError`] for unusable geometry or speeds.
pub fn discomfort_table(
    plan: &TablePlan,
    params: &QuarterCarParams,
) -> Result<Vec<TableCell>, McError> {
    discomfort_table_ext(plan, params, &Extension::None)
}

/// [`discomfort_table`] with the vehicle extended by `ext`
/// ([`super::extended::model_values`] picks the route).
///
/// # Errors
/// [`McError`] for unusable geometry or speeds.
pub fn discomfort_table_ext(
    plan: &TablePlan,
    params: &QuarterCarParams,
    ext: &Extension,
) -> Result<Vec<TableCell>, McError> {
    let mut out = Vec::new();
    for tracks in [2u8, 1] {
        let mut c = plan.crossing.clone();
        c.tracks = tracks;
        for (sev, k) in &plan.severities {
            for &v in &plan.speeds_kmh {
                let cfg = PassConfig {
                    section: section(&c, *k),
                    speed_mps: v / 3.6,
                    fs_hz: 1000.0,
                    params: params.clone(),
                };
                let s = summarize(&model_values(&cfg, ext, plan.runs, plan.seed)?);
                out.push(TableCell {
                    speed_kmh: v,
                    tracks,
                    severity: sev.clone(),
                    k: *k,
                    mean_awz_mps2: s.mean,
                    sd_awz_mps2: s.sd,
                });
            }
        }
    }
    Ok(out)
}
