//! The survey as data: [`Survey`] is what `report.json` holds (schema
//! `schemas/report.schema.json`); the entries per capture, calibration,
//! diagnosis, crossing and missing item are its parts.

use crate::calibrate::calibration::Calibration;
use crate::comfort::classes::{label_or_unknown, ComfortClass};
use crate::diagnose::Diagnosis;
use crate::places::record::named;
use crate::places::{CaptureSummary, PassRecord, Severity, Unreached};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// Format tag of `report.json`.
pub const FORMAT: &str = "crossride survey report v1";

/// How the speed advisory is computed.
pub const ADVISORY_RULE: &str = "the highest speed v in 10-50 km/h such that a_wz stays below the class bound at every speed from 10 km/h up to v, a_wz the calibrated model's mean (roughness k and the crossing's fitted panel steps, both directions averaged), interpolated linearly between 10, 20, 30, 40 and 50 km/h; the measured passes are shown against the model, not mixed into it; bounds: 'a little uncomfortable or better' a_wz < 0.565 m/s², 'fairly uncomfortable or better' a_wz < 0.9 m/s² (the paper's crisp ISO 2631-1 classes). 50 means at least 50 (the top of the simulated range); null means above the bound already at 10 km/h. advisory_model_kmh is the same (kept for readers of the earlier report, where advisory_kmh also took the measured mean)";

/// How the maintenance priority is ranked.
pub const PRIORITY_RULE: &str = "rank 1 is the most urgent: crossings by their 'fairly uncomfortable' advisory speed (advisory_kmh), lowest first (null counts as 0 km/h), then by the 'a little uncomfortable' advisory speed, lowest first, then by the model's a_wz at 30 km/h, highest first; crossings without a model come last, by their highest measured a_wz";

/// One capture as the survey saw it.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct CaptureEntry {
    /// The path given.
    pub path: String,
    /// Was it read?
    pub read: bool,
    /// Why it could not be read (or why no pass could be searched).
    pub error: Option<String>,
    /// Duration of the record, s.
    pub duration_s: Option<f64>,
    /// The passes stage's summary (latency, fixes, passes, and the
    /// capture's damage ledger with the count of passes flagged
    /// `damaged_input`).
    pub summary: Option<CaptureSummary>,
}

/// A pass the survey did not use, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RejectedPass {
    /// Capture source.
    pub capture: String,
    /// Place id.
    pub place_id: String,
    /// Window start, logger clock, s.
    pub t_start_s: Option<f64>,
    /// Speed, km/h.
    pub speed_kmh: Option<f64>,
    /// The passes stage's reason.
    pub reason: String,
}

/// Where the calibration came from and what it is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationEntry {
    /// Where it came from.
    pub source: CalibrationOrigin,
    /// The file, when given.
    pub file: Option<String>,
    /// Why it could not be fitted, if so.
    pub error: Option<String>,
    /// The calibration itself (`calibration.json`'s content).
    pub result: Option<Calibration>,
}

/// Where the survey's calibration came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationOrigin {
    /// Fitted to the day's passes.
    Fitted,
    /// A calibration file (`--calibration`), its k refitted.
    File,
    /// None could be fitted.
    None,
}

named!(CalibrationOrigin {
    Fitted => "fitted",
    File => "file",
    None => "none",
});

/// The diagnosis, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiagnosisEntry {
    /// Was a diagnosis made?
    pub available: bool,
    /// `diagnosis not available: <reason>` when not.
    pub reason: Option<String>,
    /// Is its absence a failure of the survey (exit 3)?
    pub failure: bool,
    /// The diagnosis.
    pub result: Option<Diagnosis>,
}

/// Measured passes over a crossing at one nominal speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpeedGroup {
    /// Nominal speed (pass speed rounded to 10 km/h, at least 10), km/h.
    pub nominal_kmh: f64,
    /// Passes in the group.
    pub passes: usize,
    /// Pass speeds, km/h.
    pub speed_kmh: Vec<f64>,
    /// Seat a_wz of each pass, m/s² (`_mps2`).
    #[serde(rename = "awz")]
    pub awz_mps2: Vec<f64>,
    /// Their mean, m/s² (`_mps2`).
    #[serde(rename = "awz_mean")]
    pub awz_mean_mps2: f64,
    /// The paper's comfort class of the mean (its ISO name).
    #[serde(with = "label_or_unknown")]
    pub comfort_class: Option<ComfortClass>,
}

/// The calibrated model of a crossing at one speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelPoint {
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Mean a_wz over the Monte Carlo runs at the crossing's k, m/s²
    /// (`_mps2`).
    #[serde(rename = "awz_mean")]
    pub awz_mean_mps2: f64,
    /// SD of a_wz over the runs (the spread of random roads), m/s²
    /// (`_mps2`).
    #[serde(rename = "awz_sd")]
    pub awz_sd_mps2: f64,
    /// Mean a_wz at the lower and upper end of k's 95 % interval, m/s²
    /// (`_mps2`).
    #[serde(rename = "awz_mean_k_ci95")]
    pub awz_mean_k_ci95_mps2: Option<[f64; 2]>,
    /// Mean a_wz of the measured passes at this nominal speed, m/s²
    /// (`_mps2`).
    #[serde(rename = "awz_measured_mean")]
    pub awz_measured_mean_mps2: Option<f64>,
    /// The a_wz the advisory uses: the model's mean (the measured passes
    /// are shown against it, not mixed into it), m/s² (`_mps2`).
    #[serde(rename = "awz_advisory")]
    pub awz_advisory_mps2: f64,
    /// The paper's crisp comfort class of the mean (its ISO name).
    #[serde(with = "label_or_unknown")]
    pub comfort_class: Option<ComfortClass>,
    /// Every ISO 2631-1 (overlapping) reaction range holding the mean.
    pub iso_reactions: Vec<String>,
}

/// Speed advisory of a crossing, km/h (see [`ADVISORY_RULE`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Advisory {
    /// Highest speed keeping a pass "a little uncomfortable" or better,
    /// km/h.
    #[serde(rename = "a_little_uncomfortable")]
    pub a_little_uncomfortable_kmh: Option<f64>,
    /// Highest speed keeping a pass "fairly uncomfortable" or better, km/h.
    #[serde(rename = "fairly_uncomfortable")]
    pub fairly_uncomfortable_kmh: Option<f64>,
}

/// Where a crossing's k comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KSource {
    /// Fitted to its own passes.
    Crossing,
    /// Its rated class's k: not driven, or not fitted.
    SeverityClass,
    /// No calibration, or neither.
    None,
}

named!(KSource {
    Crossing => "crossing",
    SeverityClass => "severity_class",
    None => "none",
});

/// Everything about one crossing.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CrossingReport {
    /// Catalogue id.
    pub id: String,
    /// Catalogue name.
    pub name: String,
    /// 1 or 2.
    pub tracks: u8,
    /// Longitude (WGS84), degrees, as in the catalogue.
    pub lon_deg: f64,
    /// Latitude (WGS84), degrees, as in the catalogue.
    pub lat_deg: f64,
    /// The catalogue's rating (`L`, `M`, `H`), null when unrated.
    pub rated_severity: Option<Severity>,
    /// The severity estimated from the crossing's k, null without k.
    pub estimated_severity: Option<Severity>,
    /// Does the estimate agree with the rating?
    pub severity_agrees: Option<bool>,
    /// ISO 8608 roughness k of the crossing's surface (the calibration's
    /// fit), or its rated class's.
    pub k: Option<f64>,
    /// 95 % interval of k.
    pub k_ci95: Option<[f64; 2]>,
    /// How the crossing's own k was found (null: not its own).
    pub k_method: Option<crate::calibrate::surface_k::KMethod>,
    /// The k the model curve and the advisory are simulated with: the one
    /// at which the model rides this crossing as its passes were measured
    /// (one surface's a_wz lies about 11 % from the mean of all surfaces
    /// of its k), or the rated class's.
    pub k_model: Option<f64>,
    /// Where k comes from.
    pub k_source: KSource,
    /// ISO 8608 class of k.
    pub iso_class: Option<String>,
    /// Accepted passes with a measured a_wz.
    pub passes_used: usize,
    /// Rejected passes.
    pub passes_rejected: usize,
    /// Measured a_wz grouped by nominal speed.
    pub awz_by_speed: Vec<SpeedGroup>,
    /// The model at [`super::MODEL_SPEEDS_KMH`] (empty without k).
    pub model: Vec<ModelPoint>,
    /// Speed advisory (model and measured passes, see [`ADVISORY_RULE`]).
    pub advisory_kmh: Advisory,
    /// Speed advisory from the model's mean alone (the paper's method).
    pub advisory_model_kmh: Advisory,
    /// Maintenance priority rank (1 = most urgent).
    pub priority_rank: usize,
    /// The panel's level steps fitted to this crossing's passes (None: not
    /// fitted).
    pub panel: Option<crate::calibrate::panel_fit::PanelFit>,
    /// The maintenance reading: the share of the model's a_wz at 30 km/h
    /// that the panel's steps cause, 1 − a_wz(flush)/a_wz(with the steps);
    /// the rest is the surface's.
    pub step_share_30_kmh: Option<f64>,
    /// What is missing or to know about this crossing.
    pub notes: Vec<String>,
}

/// One line of the maintenance ranking.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PriorityEntry {
    /// Rank, 1 = most urgent.
    pub rank: usize,
    /// Crossing id.
    pub id: String,
    /// Its "fairly uncomfortable" advisory, km/h.
    pub advisory_fairly_kmh: Option<f64>,
    /// Its "a little uncomfortable" advisory, km/h.
    pub advisory_a_little_kmh: Option<f64>,
    /// a_wz at 30 km/h as the advisory sees it (the higher of model mean
    /// and measured mean), m/s².
    #[serde(rename = "awz_30_kmh")]
    pub awz_at_30_kmh_mps2: Option<f64>,
}

/// A bump pass's seat acceleration, measured and simulated with the
/// calibrated vehicle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BumpTrace {
    /// Place id and window start.
    pub label: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Held out of the vehicle fit?
    pub heldout: bool,
    /// Time from the window start, s.
    pub t_s: Vec<f64>,
    /// Measured seat acceleration (demeaned over the trace), m/s².
    pub measured_mps2: Vec<f64>,
    /// Simulated seat acceleration (demeaned over the trace), m/s².
    pub simulated_mps2: Vec<f64>,
    /// a_wz measured / predicted (the calibration's figures), m/s²
    /// (`_mps2`).
    #[serde(rename = "awz_measured")]
    pub awz_measured_mps2: f64,
    /// Predicted a_wz, m/s² (`_mps2`).
    #[serde(rename = "awz_predicted")]
    pub awz_predicted_mps2: f64,
}

/// What kind of thing is missing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingKind {
    /// A capture that could not be read, or searched.
    Capture,
    /// A capture read with losses (its damage ledger).
    Damage,
    /// A capture without one of the accelerometers, or sampled below
    /// Wk's band: what its figures are instead.
    Channel,
    /// A catalogue place never driven.
    Place,
    /// A severity class without a fitted k.
    Severity,
    /// The calibration, or the refit of a given one's k.
    Calibration,
    /// The diagnosis.
    Diagnosis,
    /// A crossing's model.
    Model,
}

named!(MissingKind {
    Capture => "capture",
    Damage => "damage",
    Channel => "channel",
    Place => "place",
    Severity => "severity",
    Calibration => "calibration",
    Diagnosis => "diagnosis",
    Model => "model",
});

/// Something the survey could not do, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Missing {
    /// What kind of thing.
    pub what: MissingKind,
    /// Which (path, id, class).
    pub which: String,
    /// Why.
    pub why: String,
}

/// The rules stated in the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rules {
    /// [`ADVISORY_RULE`].
    pub advisory: String,
    /// [`PRIORITY_RULE`].
    pub priority: String,
    /// How measured passes are grouped by speed.
    pub speed_groups: String,
    /// What the model is.
    pub model: String,
}

impl Default for Rules {
    fn default() -> Self {
        Rules {
            advisory: ADVISORY_RULE.into(),
            priority: PRIORITY_RULE.into(),
            speed_groups: "accepted passes grouped by nominal speed: the pass speed rounded to the nearest 10 km/h (at least 10)".into(),
            model: "Monte Carlo over ISO 8608 roads of the crossing's own k (Eq. 6 over the crossing's window, periodic, with its catalogue grooves), the calibrated quarter car with seat (with the calibration's model extension when it carries one; a nonlinear one runs in time, at most 50 runs per speed), Wk-weighted seat a_wz over the window; band = mean ± SD of the runs".into(),
        }
    }
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Survey {
    /// [`FORMAT`].
    pub format: String,
    /// The catalogue file.
    pub catalog: String,
    /// Is the survey complete (exit 0) or partial (exit 3)?
    pub complete: bool,
    /// Every capture given.
    pub captures: Vec<CaptureEntry>,
    /// Every pass of every capture read.
    pub passes: Vec<PassRecord>,
    /// The rejected passes.
    pub rejected: Vec<RejectedPass>,
    /// Rejected passes counted by reason.
    pub rejected_by_reason: BTreeMap<String, usize>,
    /// The calibration used.
    pub calibration: CalibrationEntry,
    /// Per crossing, in catalogue order.
    pub crossings: Vec<CrossingReport>,
    /// Maintenance ranking, most urgent first.
    pub priority: Vec<PriorityEntry>,
    /// Bump passes measured vs simulated.
    pub bump_traces: Vec<BumpTrace>,
    /// The diagnosis.
    pub diagnosis: DiagnosisEntry,
    /// Catalogue places with no pass at all.
    pub never_driven: Vec<String>,
    /// The same places with the closest any capture's track came to them.
    pub unreached: Vec<Unreached>,
    /// Everything missing, and why.
    pub missing: Vec<Missing>,
    /// The rules used.
    pub rules: Rules,
    /// Wall-clock seconds per stage (writing the files not included).
    pub timings_s: BTreeMap<String, f64>,
}
