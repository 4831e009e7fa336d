//! The paper's Tables 3 and 4 (Kırbaş & Karaşahin 2021), our Monte Carlo grid
//! beside them, and the continuous k per severity that best reproduces Table 4.
//!
//! [`GridOptions`] fixes runs, seed, groove depth and lead-in; [`grid`] runs
//! the paper's 30 cells (10–50 km/h × double/single × L/M/H at k = 5/6/7) into
//! [`Cell`]s; [`best_k`] searches, per severity, the k whose simulated means
//! best match Table 4 in the least-squares sense on log ratios (common random
//! numbers: every k sees the same phases), and reports the residual
//! ([`KFit`]).

use super::extended::model_values;
use super::montecarlo::{plan_moments, McError, Moments, PassConfig, PassPlan};
use crate::road::geometry::{Crossing, Section};
use crate::stats::{summarize, Summary};
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use serde::Serialize;

/// Speeds of the paper's tables, km/h.
pub const SPEEDS_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];

/// Severities and the paper's k for each.
pub const SEVERITIES: [(&str, f64); 3] = [("L", 5.0), ("M", 6.0), ("H", 7.0)];

/// Table 4, mean a_wz (m/s²): rows speeds, columns double L M H, single L M H.
#[allow(clippy::approx_constant)] // 0.4342 is a printed a_wz, not log10(e)
pub const TABLE4_MEAN: [[f64; 6]; 5] = [
    [0.3529, 0.5163, 0.7425, 0.3388, 0.5003, 0.6212],
    [0.4652, 0.7331, 1.1280, 0.4342, 0.6846, 0.8700],
    [0.5614, 0.9369, 1.3501, 0.5285, 0.8699, 1.1333],
    [0.6405, 1.0662, 1.7085, 0.6278, 1.0496, 1.4484],
    [0.7193, 1.2263, 1.9594, 0.7369, 1.1769, 1.7395],
];

/// Table 3, SD of the 10 runs (m/s²), same layout.
pub const TABLE3_SD: [[f64; 6]; 5] = [
    [0.01, 0.01, 0.02, 0.01, 0.02, 0.02],
    [0.02, 0.02, 0.04, 0.01, 0.02, 0.03],
    [0.02, 0.03, 0.05, 0.02, 0.03, 0.04],
    [0.03, 0.04, 0.05, 0.03, 0.03, 0.06],
    [0.04, 0.05, 0.07, 0.03, 0.05, 0.08],
];

/// The paper's (mean, SD) of a cell; `severity` 0..3 is L, M, H.
pub fn paper_cell(tracks: u8, severity: usize, speed_index: usize) -> (f64, f64) {
    let col = if tracks == 2 { 0 } else { 3 } + severity;
    (TABLE4_MEAN[speed_index][col], TABLE3_SD[speed_index][col])
}

/// How to run the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridOptions {
    /// Runs per cell.
    pub runs: usize,
    /// Seed; cell c uses seed + 1000·c, run i stream i.
    pub seed: u64,
    /// Flangeway depth, m (the paper gives none: 0 leaves the grooves out).
    pub groove_depth_m: f64,
    /// Lead-in of the same road before the window, m.
    pub lead_m: f64,
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// The vehicle.
    pub params: QuarterCarParams,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions {
            runs: 1000,
            seed: 1,
            groove_depth_m: 0.0,
            lead_m: 20.0,
            fs_hz: 1000.0,
            params: QuarterCarParams::default(),
        }
    }
}

/// One cell of the grid, ours beside the paper's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// 1 or 2.
    pub tracks: u8,
    /// "L", "M" or "H".
    pub severity: String,
    /// k simulated.
    pub k: f64,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// The paper's Table 4 mean.
    pub paper: f64,
    /// The paper's Table 3 SD.
    pub paper_sd: f64,
    /// Our mean.
    pub ours: f64,
    /// Our SD.
    pub ours_sd: f64,
    /// ours / paper.
    pub ratio: f64,
    /// Our full summary.
    pub summary: Summary,
}

impl GridOptions {
    /// The pass of one cell.
    pub fn config(&self, tracks: u8, k: f64, speed_kmh: f64) -> PassConfig {
        let mut c = Crossing::paper(tracks);
        c.groove_depth_m = self.groove_depth_m;
        PassConfig {
            section: Section::crossing(c, k, self.lead_m),
            speed_mps: speed_kmh / 3.6,
            fs_hz: self.fs_hz,
            params: self.params.clone(),
        }
    }

    fn cell_seed(&self, tracks: u8, speed_index: usize) -> u64 {
        // Same seed for every severity: common random numbers across k.
        let c = (tracks as u64) * 10 + speed_index as u64;
        self.seed.wrapping_add(1000 * c)
    }
}

/// The paper's grid at the given k per severity (the paper's: 5, 6, 7).
///
/// # Errors
/// As [`PassPlan::new`].
pub fn grid(opts: &GridOptions, ks: [f64; 3]) -> Result<Vec<Cell>, McError> {
    grid_ext(opts, ks, &Extension::None)
}

/// [`grid`] with the vehicle extended by `ext`.
///
/// # Errors
/// As [`grid`].
pub fn grid_ext(opts: &GridOptions, ks: [f64; 3], ext: &Extension) -> Result<Vec<Cell>, McError> {
    let mut cells = Vec::with_capacity(30);
    for tracks in [2u8, 1] {
        for (sev, (name, _)) in SEVERITIES.iter().enumerate() {
            for (si, &v) in SPEEDS_KMH.iter().enumerate() {
                let cfg = opts.config(tracks, ks[sev], v);
                let seed = opts.cell_seed(tracks, si);
                let s = summarize(&model_values(&cfg, ext, opts.runs, seed)?);
                let (paper, paper_sd) = paper_cell(tracks, sev, si);
                cells.push(Cell {
                    tracks,
                    severity: name.to_string(),
                    k: ks[sev],
                    speed_kmh: v,
                    paper,
                    paper_sd,
                    ours: s.mean,
                    ours_sd: s.sd,
                    ratio: s.mean / paper,
                    summary: s,
                });
            }
        }
    }
    Ok(cells)
}

/// The best continuous k of one severity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KFit {
    /// "L", "M" or "H".
    pub severity: String,
    /// The paper's k.
    pub k_paper: f64,
    /// The k minimising Σ ln²(ours/paper) over the severity's 10 cells.
    pub k_best: f64,
    /// RMS of ln(ours/paper) at k_best, as a percentage.
    pub residual_rms_pct: f64,
    /// ours/paper at k_best, double then single track, 10 → 50 km/h.
    pub ratios: Vec<f64>,
}

fn log_misfit(moments: &[Vec<Moments>], sev: usize, k: f64) -> (f64, Vec<f64>) {
    let g = 2f64.powf(k - K_PLAN);
    let mut ratios = Vec::new();
    let mut it = moments.iter();
    for tracks in [2u8, 1] {
        for si in 0..SPEEDS_KMH.len() {
            let m = it.next().map_or(&[][..], |v| &v[..]);
            let mean = m.iter().map(|x| x.awz(g)).sum::<f64>() / m.len().max(1) as f64;
            ratios.push(mean / paper_cell(tracks, sev, si).0);
        }
    }
    let ss = ratios.iter().map(|r| r.ln().powi(2)).sum();
    (ss, ratios)
}

/// The k every cell is planned at before rescaling.
const K_PLAN: f64 = 5.0;

/// Per severity, the k in [0, 12] that best reproduces Table 4: golden-section
/// search with common random numbers. Each cell's runs are simulated once; a_wz
/// at any other k follows exactly from the window [`Moments`].
///
/// # Errors
/// As [`PassPlan::new`].
pub fn best_k(opts: &GridOptions) -> Result<Vec<KFit>, McError> {
    let mut moments = Vec::new();
    for tracks in [2u8, 1] {
        for (si, &v) in SPEEDS_KMH.iter().enumerate() {
            let plan = PassPlan::new(&opts.config(tracks, K_PLAN, v))?;
            moments.push(plan_moments(&plan, opts.runs, opts.cell_seed(tracks, si)));
        }
    }
    let mut fits = Vec::new();
    for (sev, (name, k_paper)) in SEVERITIES.iter().enumerate() {
        let f = |k: f64| Ok::<f64, McError>(log_misfit(&moments, sev, k).0);
        let k_best = golden_min(f, 0.0, 12.0, 1e-6)?;
        let (ss, ratios) = log_misfit(&moments, sev, k_best);
        fits.push(KFit {
            severity: name.to_string(),
            k_paper: *k_paper,
            k_best,
            residual_rms_pct: 100.0 * (ss / ratios.len() as f64).sqrt(),
            ratios,
        });
    }
    Ok(fits)
}

fn golden_min<E>(
    f: impl Fn(f64) -> Result<f64, E>,
    mut a: f64,
    mut b: f64,
    tol: f64,
) -> Result<f64, E> {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > tol {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d)?;
        }
    }
    Ok((a + b) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_finds_a_parabola_minimum() {
        let k = golden_min(|x: f64| Ok::<f64, ()>((x - 3.3).powi(2)), 0.0, 12.0, 1e-6).unwrap();
        assert!((k - 3.3).abs() < 1e-5);
    }

    #[test]
    fn tables_read_by_column() {
        assert_eq!(paper_cell(2, 2, 4), (1.9594, 0.07));
        assert_eq!(paper_cell(1, 0, 0), (0.3388, 0.01));
    }
}
