//! diagnose: what the calibrated simulation gets wrong, the cause, the
//! extended model and its gain on held-out passes.
//!
//! The result type [`Diagnosis`] is what `crossride diagnose --json` prints
//! and what the survey report embeds. [`diagnose`] computes it from the
//! captures' passes (as [`crate::places::analyze`] found them), the catalogue
//! and, when given, a calibration.

use crate::calibrate::calibration::{Calibration, CaptureData};
use crate::places::Catalog;
use crate::report::figure::Figure;
use serde::{Deserialize, Serialize};

/// The causes the library knows, in the order they are tried.
pub const CAUSES: [&str; 5] = [
    "wheelbase",
    "tire_envelope",
    "gps_latency",
    "damper_asymmetry",
    "wheel_liftoff",
];

/// A fitted parameter with its 95 % interval.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Name with unit, e.g. `wheelbase_m`.
    pub name: String,
    /// Estimate.
    pub value: f64,
    /// `[lo, hi]`.
    pub ci95: [f64; 2],
}

/// One candidate cause, fitted and judged on held-out passes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    /// Cause name (one of [`CAUSES`]).
    pub cause: String,
    /// Relative reduction of the held-out error metric (0.1 = 10 % lower).
    pub heldout_gain: Option<f64>,
    /// p-value of the test that the gain is real (smaller = stronger).
    pub significance: Option<f64>,
    /// Was it selected?
    pub selected: bool,
    /// Its fitted parameter, if it could be fitted.
    pub parameter: Option<Parameter>,
    /// Why it could not be fitted or judged, if so.
    pub note: Option<String>,
}

/// The gain of the selected extension on held-out passes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gain {
    /// What is measured, e.g. `awz_relative_error` or `seat_nrmse`.
    pub metric: String,
    /// The base model's value.
    pub base: f64,
    /// The extended model's value.
    pub extended: f64,
    /// (base − extended) / base.
    pub relative: f64,
}

/// The whole diagnosis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// The selected cause, or `none`.
    pub cause: String,
    /// The selected cause's parameter (null for `none`).
    pub parameter: Option<Parameter>,
    /// The evidence, as sentences with figures.
    pub evidence: Vec<String>,
    /// Every candidate tried.
    pub candidates: Vec<CandidateResult>,
    /// Gains of the selected extension on the held-out passes (empty for `none`).
    pub gain: Vec<Gain>,
    /// Number of held-out passes the selection was judged on.
    pub heldout_passes: usize,
    /// Causes judged present, strongest first (the first is `cause`).
    pub ranking: Vec<String>,
    /// Residual plots (rendered to SVG by [`crate::report::figure`]).
    pub figures: Vec<Figure>,
    /// What could not be done, and why.
    pub notes: Vec<String>,
}

/// How to diagnose.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagnoseConfig {
    /// Seed of every random choice.
    pub seed: u64,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        DiagnoseConfig { seed: 2021 }
    }
}

/// Why no diagnosis could be made.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    /// Too few usable passes.
    #[error("too few usable passes to diagnose: {bumps} bump and {crossings} crossing passes")]
    TooFewPasses {
        /// Usable bump passes.
        bumps: usize,
        /// Usable crossing passes.
        crossings: usize,
    },
    /// The diagnosis is not built yet (the issue tracker has it).
    #[error("diagnose is not built yet")]
    NotBuilt,
}

/// Diagnose the captures' passes against the (given or fitted) calibration.
///
/// # Errors
/// [`DiagnoseError`] when nothing can be diagnosed.
pub fn diagnose(
    _data: &[CaptureData],
    _catalog: &Catalog,
    _calibration: Option<&Calibration>,
    _cfg: &DiagnoseConfig,
) -> Result<Diagnosis, DiagnoseError> {
    Err(DiagnoseError::NotBuilt)
}
