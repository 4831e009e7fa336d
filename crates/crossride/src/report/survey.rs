//! The survey report as data: [`SurveyReport`] (what `report.json` holds),
//! per crossing [`CrossingReport`] (measured a_wz by speed, the calibrated
//! model's a_wz at 10–50 km/h with its spread, comfort classes, the speed
//! [`Advisory`]), the maintenance [`PriorityEntry`] ranking, the bump
//! calibration traces [`BumpTrace`], and what is [`Missing`].
//!
//! [`crossing_reports`] computes the per-crossing part from the catalogue,
//! the passes and a calibration; [`bump_traces`] re-simulates bump passes with
//! the calibrated vehicle; [`rank`] orders the crossings for maintenance.
//! The rules used are stated in [`ADVISORY_RULE`] and [`PRIORITY_RULE`] and
//! carried in the report.

use crate::calibrate::calibration::{collect_inputs, Calibration, CaptureData};
use crate::calibrate::extended::{is_linear, time_domain_values};
use crate::calibrate::montecarlo::{plan_values, McError, PassConfig, PassPlan};
use crate::calibrate::roughness::section;
use crate::calibrate::stats::summarize;
use crate::comfort::classes::{iso_reactions, paper_class};
use crate::diagnose::Diagnosis;
use crate::places::{CaptureSummary, Catalog, PassRecord, Place, PlaceKind, Severity, Unreached};
use crate::road::geometry::Crossing;
use crate::vehicle::extended::Extension;
use crate::vehicle::Discrete;
use serde::Serialize;
use std::collections::BTreeMap;

/// Format tag of `report.json`.
pub const FORMAT: &str = "crossride survey report v1";

/// The model speeds of every crossing, km/h (the paper's Tables 3 and 4).
pub const MODEL_SPEEDS_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];

/// Upper a_wz bound of "a little uncomfortable" (the paper's crisp class), m/s².
pub const A_LITTLE_MAX: f64 = 0.565;
/// Upper a_wz bound of "fairly uncomfortable" (the paper's crisp class), m/s².
pub const FAIRLY_MAX: f64 = 0.9;

/// How the speed advisory is computed.
pub const ADVISORY_RULE: &str = "the highest speed v in 10-50 km/h such that a_wz stays below the class bound at every speed from 10 km/h up to v, a_wz interpolated linearly between 10, 20, 30, 40 and 50 km/h; at each of these speeds a_wz is the higher of the model's mean and the mean of the measured passes at that nominal speed (the model alone leaves out what the roughness k does not describe, such as a level step at the approach, which the passes feel); bounds: 'a little uncomfortable or better' a_wz < 0.565 m/s², 'fairly uncomfortable or better' a_wz < 0.9 m/s² (the paper's crisp ISO 2631-1 classes). 50 means at least 50 (the top of the simulated range); null means above the bound already at 10 km/h. advisory_model_kmh applies the same rule to the model's mean alone (the paper's method)";

/// How the maintenance priority is ranked.
pub const PRIORITY_RULE: &str = "rank 1 is the most urgent: crossings by their 'fairly uncomfortable' advisory speed (advisory_kmh), lowest first (null counts as 0 km/h), then by the 'a little uncomfortable' advisory speed, lowest first, then by a_wz at 30 km/h (the higher of the model's mean and the measured mean), highest first; crossings without a model come last, by their highest measured a_wz";

/// One capture as the survey saw it.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    /// `fitted` (from the day's passes), `file` (`--calibration`) or `none`.
    pub source: String,
    /// The file, when given.
    pub file: Option<String>,
    /// Why it could not be fitted, if so.
    pub error: Option<String>,
    /// The calibration itself (`calibration.json`'s content).
    pub result: Option<Calibration>,
}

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
    /// Seat a_wz of each pass, m/s².
    pub awz: Vec<f64>,
    /// Their mean, m/s².
    pub awz_mean: f64,
    /// The paper's comfort class of the mean.
    pub comfort_class: String,
}

/// The calibrated model of a crossing at one speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelPoint {
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Mean a_wz over the Monte Carlo runs at the crossing's k, m/s².
    pub awz_mean: f64,
    /// SD of a_wz over the runs (the spread of random roads), m/s².
    pub awz_sd: f64,
    /// Mean a_wz at the lower and upper end of k's 95 % interval, m/s².
    pub awz_mean_k_ci95: Option<[f64; 2]>,
    /// Mean a_wz of the measured passes at this nominal speed, m/s².
    pub awz_measured_mean: Option<f64>,
    /// The a_wz the advisory uses: the higher of the model mean and the
    /// measured mean, m/s².
    pub awz_advisory: f64,
    /// The paper's crisp comfort class of the mean.
    pub comfort_class: String,
    /// Every ISO 2631-1 (overlapping) reaction range holding the mean.
    pub iso_reactions: Vec<String>,
}

/// Speed advisory of a crossing, km/h (see [`ADVISORY_RULE`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Advisory {
    /// Highest speed keeping a pass "a little uncomfortable" or better.
    pub a_little_uncomfortable: Option<f64>,
    /// Highest speed keeping a pass "fairly uncomfortable" or better.
    pub fairly_uncomfortable: Option<f64>,
}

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
    pub rated_severity: Option<String>,
    /// The severity estimated from the crossing's k, null without k.
    pub estimated_severity: Option<String>,
    /// Does the estimate agree with the rating?
    pub severity_agrees: Option<bool>,
    /// ISO 8608 roughness k of the crossing (the calibration's fit).
    pub k: Option<f64>,
    /// 95 % interval of k.
    pub k_ci95: Option<[f64; 2]>,
    /// `crossing` (fitted to its own passes), `severity_class` (its rated
    /// class's k: not driven or not fitted) or `none`.
    pub k_source: String,
    /// ISO 8608 class of k.
    pub iso_class: Option<String>,
    /// Accepted passes with a measured a_wz.
    pub passes_used: usize,
    /// Rejected passes.
    pub passes_rejected: usize,
    /// Measured a_wz grouped by nominal speed.
    pub awz_by_speed: Vec<SpeedGroup>,
    /// The model at [`MODEL_SPEEDS_KMH`] (empty without k).
    pub model: Vec<ModelPoint>,
    /// Speed advisory (model and measured passes, see [`ADVISORY_RULE`]).
    pub advisory_kmh: Advisory,
    /// Speed advisory from the model's mean alone (the paper's method).
    pub advisory_model_kmh: Advisory,
    /// Maintenance priority rank (1 = most urgent).
    pub priority_rank: usize,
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
    pub awz_30_kmh: Option<f64>,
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
    /// a_wz measured / predicted (the calibration's figures), m/s².
    pub awz_measured: f64,
    /// Predicted a_wz, m/s².
    pub awz_predicted: f64,
}

/// Something the survey could not do, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Missing {
    /// What: `capture`, `damage` (a capture read with losses: its ledger),
    /// `place`, `severity`, `calibration`, `diagnosis`, `model`.
    pub what: String,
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
pub struct SurveyReport {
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

/// Most Monte Carlo runs per speed of a model curve with a nonlinear
/// extension (time-domain RK4 route).
pub const NONLINEAR_RUNS: usize = 50;

/// How to compute the per-crossing part.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelConfig {
    /// Monte Carlo runs per crossing and speed.
    pub runs: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            runs: 200,
            seed: 2021,
        }
    }
}

/// Nominal speed of a pass: rounded to 10 km/h, at least 10.
pub fn nominal_kmh(speed_kmh: f64) -> f64 {
    ((speed_kmh / 10.0).round() * 10.0).max(10.0)
}

/// The measured passes of `id` grouped by nominal speed.
pub fn speed_groups(passes: &[PassRecord], id: &str) -> Vec<SpeedGroup> {
    let mut by: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for p in passes
        .iter()
        .filter(|p| p.place_id == id && p.status.is_ok())
    {
        if let (Some(v), Some(a)) = (p.speed_kmh, p.awz_seat) {
            if v.is_finite() && a.is_finite() {
                by.entry(nominal_kmh(v) as i64).or_default().push((v, a));
            }
        }
    }
    by.into_iter()
        .map(|(n, vals)| {
            let awz: Vec<f64> = vals.iter().map(|x| x.1).collect();
            let mean = awz.iter().sum::<f64>() / awz.len() as f64;
            SpeedGroup {
                nominal_kmh: n as f64,
                passes: vals.len(),
                speed_kmh: vals.iter().map(|x| x.0).collect(),
                awz,
                awz_mean: mean,
                comfort_class: paper_class(mean).into(),
            }
        })
        .collect()
}

/// The highest speed up to which `awz` (at `speeds`, increasing) stays
/// below `bound`, linearly interpolated; `None` when `awz[0] >= bound`.
pub fn advisory_speed(speeds: &[f64], awz: &[f64], bound: f64) -> Option<f64> {
    // NaN counts as above the bound.
    let below = |x: f64| x < bound;
    if !below(*awz.first()?) {
        return None;
    }
    for i in 0..awz.len().saturating_sub(1) {
        let (a, b) = (awz[i], awz[i + 1]);
        if !below(b) {
            let f = if b > a { (bound - a) / (b - a) } else { 0.0 };
            return Some(speeds[i] + f * (speeds[i + 1] - speeds[i]));
        }
    }
    speeds.last().copied()
}

fn road_crossing(c: &crate::places::Crossing) -> Crossing {
    Crossing {
        tracks: c.tracks,
        approach_m: c.approach_m,
        gauge_m: c.gauge_m,
        between_tracks_m: c.between_tracks_m,
        groove_width_m: c.groove_width_m,
        groove_depth_m: c.groove_depth_m,
    }
}

/// The model of crossing `c` at `k` (and mean a_wz at the ends of `ci`).
///
/// # Errors
/// [`McError`] when the section cannot be simulated.
pub fn model_curve(
    c: &Crossing,
    k: f64,
    ci: Option<[f64; 2]>,
    cal: &Calibration,
    cfg: &ModelConfig,
) -> Result<Vec<ModelPoint>, McError> {
    let ext = cal.model.clone().unwrap_or(Extension::None);
    let mut out = Vec::new();
    for (i, &v) in MODEL_SPEEDS_KMH.iter().enumerate() {
        let pc = PassConfig {
            section: section(c, k),
            speed_mps: v / 3.6,
            fs_hz: 1000.0,
            params: cal.vehicle_params.clone(),
        };
        let seed = cfg.seed + i as u64;
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
        // Linear models: one plan, k rescaled; nonlinear: the time route per k.
        let (s, ends) = match PassPlan::with_extension(&pc, &ext) {
            Ok(plan) => {
                let at = |kk: f64| mean(&plan_values(&plan.with_k(kk), cfg.runs, seed));
                (
                    summarize(&plan_values(&plan, cfg.runs, seed)),
                    ci.map(|[lo, hi]| [at(lo), at(hi)]),
                )
            }
            Err(McError::Nonlinear { .. }) => {
                // The time route costs ~100× the fast path: fewer runs.
                let runs = cfg.runs.min(NONLINEAR_RUNS);
                let at = |kk: f64| -> Result<f64, McError> {
                    let p = PassConfig {
                        section: section(c, kk),
                        ..pc.clone()
                    };
                    Ok(mean(&time_domain_values(&p, &ext, runs, seed)?))
                };
                let ends = match ci {
                    Some([lo, hi]) => Some([at(lo)?, at(hi)?]),
                    None => None,
                };
                (
                    summarize(&time_domain_values(&pc, &ext, cfg.runs, seed)?),
                    ends,
                )
            }
            Err(e) => return Err(e),
        };
        out.push(ModelPoint {
            speed_kmh: v,
            awz_mean: s.mean,
            awz_sd: s.sd,
            awz_mean_k_ci95: ends,
            awz_measured_mean: None,
            awz_advisory: s.mean,
            comfort_class: paper_class(s.mean).into(),
            iso_reactions: iso_reactions(s.mean)
                .iter()
                .map(|s| s.to_string())
                .collect(),
        });
    }
    Ok(out)
}

/// The k of a crossing: its own fit, else its rated class's, else none.
fn k_of(
    id: &str,
    rated: Option<&str>,
    cal: Option<&Calibration>,
) -> (Option<f64>, Option<[f64; 2]>, &'static str) {
    let Some(cal) = cal else {
        return (None, None, "none");
    };
    if let Some(f) = cal.crossings.get(id) {
        return (Some(f.k), Some(f.ci95), "crossing");
    }
    match rated.and_then(|r| cal.roughness.get(r)) {
        Some(f) => (Some(f.k), Some(f.ci95), "severity_class"),
        None => (None, None, "none"),
    }
}

/// One crossing's report (rank left 0: see [`rank`]).
pub fn crossing_report(
    place: &Place,
    passes: &[PassRecord],
    cal: Option<&Calibration>,
    cfg: &ModelConfig,
) -> Option<CrossingReport> {
    let PlaceKind::Crossing(c) = &place.kind else {
        return None;
    };
    let rated = c.severity.map(|s| s.as_str().to_string());
    let mine = || passes.iter().filter(|p| p.place_id == place.id);
    let groups = speed_groups(passes, &place.id);
    let mut notes = Vec::new();
    let fit = cal.and_then(|c| c.crossings.get(&place.id));
    let (k, k_ci, src) = k_of(&place.id, rated.as_deref(), cal);
    if src == "severity_class" {
        notes.push(format!(
            "no k fitted to this crossing's own passes: its rated class's k ({}) is used",
            rated.as_deref().unwrap_or("?")
        ));
    }
    let mut model = match (k, cal) {
        (Some(k), Some(cal)) => match model_curve(&road_crossing(c), k, k_ci, cal, cfg) {
            Ok(m) => m,
            Err(e) => {
                notes.push(format!("model not simulated: {e}"));
                Vec::new()
            }
        },
        _ => {
            notes.push("no k for this crossing: no model, no advisory".into());
            Vec::new()
        }
    };
    for m in &mut model {
        m.awz_measured_mean = groups
            .iter()
            .find(|g| g.nominal_kmh == m.speed_kmh)
            .map(|g| g.awz_mean);
        m.awz_advisory = m.awz_mean.max(m.awz_measured_mean.unwrap_or(0.0));
    }
    let speeds: Vec<f64> = model.iter().map(|m| m.speed_kmh).collect();
    let means: Vec<f64> = model.iter().map(|m| m.awz_mean).collect();
    let design: Vec<f64> = model.iter().map(|m| m.awz_advisory).collect();
    let advisory = |curve: &[f64]| Advisory {
        a_little_uncomfortable: advisory_speed(&speeds, curve, A_LITTLE_MAX),
        fairly_uncomfortable: advisory_speed(&speeds, curve, FAIRLY_MAX),
    };
    Some(CrossingReport {
        id: place.id.clone(),
        name: place.name.clone(),
        tracks: c.tracks,
        lon_deg: place.lon_deg,
        lat_deg: place.lat_deg,
        estimated_severity: fit.map(|f| f.severity.clone()),
        severity_agrees: fit.and_then(|f| f.agrees),
        rated_severity: rated,
        k,
        k_ci95: k_ci,
        k_source: src.into(),
        iso_class: fit.map(|f| f.iso_class.clone()).or_else(|| {
            k.map(|k| {
                let gd = crate::road::iso8608::gd_n0_from_k(k);
                crate::road::iso8608::IsoClass::of_gd_n0(gd)
                    .letter()
                    .to_string()
            })
        }),
        passes_used: groups.iter().map(|g| g.passes).sum(),
        passes_rejected: mine().filter(|p| !p.status.is_ok()).count(),
        awz_by_speed: groups,
        advisory_kmh: advisory(&design),
        advisory_model_kmh: advisory(&means),
        model,
        priority_rank: 0,
        notes,
    })
}

/// Every crossing of the catalogue, in catalogue order; `progress` is
/// called after each.
pub fn crossing_reports(
    catalog: &Catalog,
    passes: &[PassRecord],
    cal: Option<&Calibration>,
    cfg: &ModelConfig,
    progress: &dyn Fn(&str),
) -> Vec<CrossingReport> {
    catalog
        .places
        .iter()
        .filter_map(|p| {
            let r = crossing_report(p, passes, cal, cfg);
            progress(&p.id);
            r
        })
        .collect()
}

fn awz_at(c: &CrossingReport, v: f64) -> Option<f64> {
    c.model
        .iter()
        .find(|m| m.speed_kmh == v)
        .map(|m| m.awz_advisory)
}

fn max_measured(c: &CrossingReport) -> f64 {
    c.awz_by_speed
        .iter()
        .flat_map(|g| g.awz.iter().copied())
        .fold(0.0, f64::max)
}

/// Rank the crossings by [`PRIORITY_RULE`]; sets each `priority_rank`.
pub fn rank(crossings: &mut [CrossingReport]) -> Vec<PriorityEntry> {
    let key = |c: &CrossingReport| {
        let has = !c.model.is_empty();
        let a = &c.advisory_kmh;
        (
            !has,
            a.fairly_uncomfortable.unwrap_or(0.0),
            a.a_little_uncomfortable.unwrap_or(0.0),
            -awz_at(c, 30.0).unwrap_or_else(|| max_measured(c)),
        )
    };
    let mut order: Vec<usize> = (0..crossings.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (key(&crossings[i]), key(&crossings[j]));
        a.0.cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
            .then(a.3.total_cmp(&b.3))
            .then(crossings[i].id.cmp(&crossings[j].id))
    });
    order
        .iter()
        .enumerate()
        .map(|(r, &i)| {
            let c = &mut crossings[i];
            c.priority_rank = r + 1;
            PriorityEntry {
                rank: r + 1,
                id: c.id.clone(),
                advisory_fairly_kmh: c.advisory_kmh.fairly_uncomfortable,
                advisory_a_little_kmh: c.advisory_kmh.a_little_uncomfortable,
                awz_30_kmh: awz_at(c, 30.0),
            }
        })
        .collect()
}

fn demeaned(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter().map(|v| v - m).collect()
}

/// Seat traces of up to `max` bump passes of the survey (one per 10 km/h
/// speed group, slowest first), measured vs simulated with the calibrated
/// vehicle, every `step`-th sample, from 0.5 s before the window start to
/// 0.8 s after its end. A pass the calibration fitted or validated uses its
/// refined time shift and a_wz figures; another (a calibration from another
/// day) is aligned with the calibrated vehicle (`align_pass`) and its a_wz
/// computed (`pass_awz`, without the road's random part), and is marked held
/// out.
pub fn bump_traces(
    data: &[CaptureData],
    catalog: &Catalog,
    cal: &Calibration,
    max: usize,
    step: usize,
) -> Vec<BumpTrace> {
    use crate::calibrate::vehicle_fit::{align_pass, pass_awz};
    let mut bumps = collect_inputs(data, catalog).bumps;
    bumps.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
    let mut seen = Vec::new();
    bumps.retain(|b| {
        let g = nominal_kmh(b.speed_mps * 3.6) as i64;
        let new = !seen.contains(&g);
        seen.push(g);
        new
    });
    bumps.truncate(max);
    let params = &cal.vehicle_params;
    bumps
        .iter()
        .filter_map(|p| {
            let fig = cal.fit.bump_passes.iter().find(|f| f.label == p.label);
            let (shift, meas_awz, pred_awz, held) = match fig {
                Some(f) => (f.shift_s, f.awz_measured, f.awz_predicted, f.heldout),
                None => {
                    let sh = align_pass(params, p, 0.15);
                    let (m, pr) = pass_awz(params, p, sh, 0.0);
                    (sh, m, pr, true)
                }
            };
            let d = Discrete::new(params, 1.0 / p.fs_hz).ok()?;
            let t_w = p.t_start_s + shift;
            let road: Vec<f64> = (0..p.seat_mps2.len())
                .map(|i| {
                    let t = p.t0_s + i as f64 / p.fs_hz;
                    p.bump.height_at_m(p.speed_mps * (t - t_w))
                })
                .collect();
            let sim = d.run(&road).seat_acc_mps2;
            let a = ((t_w - 0.5 - p.t0_s) * p.fs_hz).max(0.0) as usize;
            let b = (((t_w + p.window_s() + 0.8 - p.t0_s) * p.fs_hz) as usize).min(sim.len());
            if b <= a + 2 {
                return None;
            }
            let meas = demeaned(&p.seat_mps2[a..b]);
            let simd = demeaned(&sim[a..b]);
            let idx: Vec<usize> = (0..b - a).step_by(step.max(1)).collect();
            Some(BumpTrace {
                label: p.label.clone(),
                speed_kmh: p.speed_mps * 3.6,
                heldout: held,
                t_s: idx
                    .iter()
                    .map(|&i| p.t0_s + (a + i) as f64 / p.fs_hz - t_w)
                    .collect(),
                measured_mps2: idx.iter().map(|&i| meas[i]).collect(),
                simulated_mps2: idx.iter().map(|&i| simd[i]).collect(),
                awz_measured: meas_awz,
                awz_predicted: pred_awz,
            })
        })
        .collect()
}

/// A crossing pass with its crossing's rating.
type RatedPass = (crate::calibrate::roughness::CrossingPass, Option<Severity>);

/// Runs and resamples of [`refit_roughness`].
#[derive(Clone, Debug, PartialEq)]
pub struct RefitConfig {
    /// Monte Carlo runs per crossing pass (window moments).
    pub mc_runs: usize,
    /// Bootstrap resamples for the k intervals.
    pub bootstrap: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for RefitConfig {
    fn default() -> Self {
        let c = crate::calibrate::calibration::CalibrateConfig::default();
        RefitConfig {
            mc_runs: c.mc_runs,
            bootstrap: c.bootstrap,
            seed: c.seed,
        }
    }
}

/// A given calibration's vehicle applied to this survey's crossing passes:
/// k per severity class and per crossing refitted the calibration's way
/// (approach step removed, matching statistic, likelihood over passes,
/// bootstrap interval). A class without a usable pass today keeps the
/// file's k; a crossing without one is left out of `crossings` (the report
/// then uses its rated class's k). What was done goes into `not_fitted`.
///
/// # Errors
/// [`McError`] when a pass cannot be simulated.
pub fn refit_roughness(
    data: &[CaptureData],
    catalog: &Catalog,
    cal: &Calibration,
    cfg: &RefitConfig,
) -> Result<Calibration, McError> {
    use crate::calibrate::roughness::{corrected_stat, fit_k, pass_moments_ext, severity_of_k};
    use rayon::prelude::*;
    let inp = collect_inputs(data, catalog);
    let params = &cal.vehicle_params;
    let mut obs = Vec::new();
    for ((c, sev), seg) in inp.crossings.iter().zip(&inp.segments) {
        if let Some((stat, _)) = corrected_stat(params, &c.crossing, c.speed_mps, seg) {
            let mut c = c.clone();
            c.stat_mps2 = stat;
            obs.push((c, *sev));
        }
    }
    // As the calibration: k is matched with a linear extension, else the base model.
    let ext = cal.model.clone().unwrap_or(Extension::None);
    let k_model = if is_linear(&ext) {
        ext
    } else {
        Extension::None
    };
    let moments: Vec<_> = obs
        .par_iter()
        .map(|(p, _)| pass_moments_ext(p, params, &k_model, cfg.mc_runs, cfg.seed, 1000.0))
        .collect::<Result<_, _>>()?;
    let pick = |keep: &dyn Fn(&RatedPass) -> bool| {
        obs.iter()
            .zip(&moments)
            .filter(|(o, _)| keep(o))
            .map(|(o, m)| (o.0.stat_mps2, m))
            .collect::<Vec<_>>()
    };
    let mut out = cal.clone();
    for (i, s) in [Severity::L, Severity::M, Severity::H]
        .into_iter()
        .enumerate()
    {
        let code = s.as_str();
        match fit_k(
            &pick(&|o| o.1 == Some(s)),
            cfg.bootstrap,
            cfg.seed + 100 + i as u64,
        ) {
            Some(f) => {
                out.roughness.insert(s, f);
            }
            None => out.not_fitted.push(format!(
                "survey: no usable pass over a crossing rated {code} in the surveyed captures; {}",
                if out.roughness.contains_key(&s) {
                    "the calibration file's k is kept"
                } else {
                    "not fitted"
                }
            )),
        }
    }
    let classes: Vec<(String, f64)> = out
        .roughness
        .iter()
        .map(|(s, f)| (s.as_str().to_string(), f.k))
        .collect();
    out.crossings.clear();
    let mut ids: Vec<&str> = obs.iter().map(|o| o.0.place_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    for (i, id) in ids.iter().enumerate() {
        let rated = obs.iter().find(|o| o.0.place_id == *id).and_then(|o| o.1);
        let Some(f) = fit_k(
            &pick(&|o| o.0.place_id == *id),
            cfg.bootstrap,
            cfg.seed + 1000 + i as u64,
        ) else {
            continue;
        };
        let sev = severity_of_k(f.k, &classes);
        let cat = rated.map(|s| s.as_str().to_string());
        out.crossings.insert(
            id.to_string(),
            crate::calibrate::calibration::CrossingFit {
                k: f.k,
                ci95: f.ci95,
                iso_class: f.iso_class,
                agrees: cat.as_ref().map(|c| *c == sev),
                severity: sev,
                severity_catalog: cat,
                passes: f.passes,
            },
        );
    }
    out.not_fitted.push(
        "survey: k per class and per crossing refitted to the surveyed passes with this calibration's vehicle".into(),
    );
    Ok(out)
}

/// Rejected passes and their count by reason.
pub fn rejected(passes: &[PassRecord]) -> (Vec<RejectedPass>, BTreeMap<String, usize>) {
    let mut by = BTreeMap::new();
    let list = passes
        .iter()
        .filter(|p| !p.status.is_ok())
        .map(|p| {
            let reason = p.reason.clone().unwrap_or_else(|| "unknown".into());
            *by.entry(reason.clone()).or_insert(0) += 1;
            RejectedPass {
                capture: p.capture.clone(),
                place_id: p.place_id.clone(),
                t_start_s: p.t_start_s,
                speed_kmh: p.speed_kmh,
                reason,
            }
        })
        .collect();
    (list, by)
}

/// Catalogue places (crossings and bumps) with no pass at all.
pub fn never_driven(catalog: &Catalog, passes: &[PassRecord]) -> Vec<String> {
    catalog
        .places
        .iter()
        .filter(|pl| !passes.iter().any(|p| p.place_id == pl.id))
        .map(|pl| pl.id.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advisory_interpolates_the_first_crossing_of_the_bound() {
        let v = MODEL_SPEEDS_KMH;
        // 0.5 at 20, 0.7 at 30: 0.565 is crossed at 20 + 10·0.065/0.2.
        let a = [0.4, 0.5, 0.7, 0.8, 1.0];
        let got = advisory_speed(&v, &a, 0.565).unwrap();
        assert!((got - 23.25).abs() < 1e-12, "{got}");
        assert_eq!(advisory_speed(&v, &a, 2.0), Some(50.0));
        assert_eq!(advisory_speed(&v, &a, 0.3), None);
        // A dip after the first crossing does not raise the advisory.
        let dip = [0.5, 0.95, 0.6, 0.7, 0.8];
        let got = advisory_speed(&v, &dip, 0.9).unwrap();
        assert!((got - (10.0 + 10.0 * 0.4 / 0.45)).abs() < 1e-12);
    }

    #[test]
    fn nominal_speed_rounds_to_tens() {
        assert_eq!(nominal_kmh(8.5), 10.0);
        assert_eq!(nominal_kmh(3.0), 10.0);
        assert_eq!(nominal_kmh(24.9), 20.0);
        assert_eq!(nominal_kmh(25.1), 30.0);
        assert_eq!(nominal_kmh(49.3), 50.0);
    }

    fn cr(id: &str, fairly: Option<f64>, little: Option<f64>, a30: Option<f64>) -> CrossingReport {
        CrossingReport {
            id: id.into(),
            name: id.into(),
            tracks: 2,
            lon_deg: 0.0,
            lat_deg: 0.0,
            rated_severity: None,
            estimated_severity: None,
            severity_agrees: None,
            k: None,
            k_ci95: None,
            k_source: "none".into(),
            iso_class: None,
            passes_used: 0,
            passes_rejected: 0,
            awz_by_speed: Vec::new(),
            model: a30
                .map(|a| ModelPoint {
                    speed_kmh: 30.0,
                    awz_mean: a,
                    awz_sd: 0.0,
                    awz_mean_k_ci95: None,
                    awz_measured_mean: None,
                    awz_advisory: a,
                    comfort_class: String::new(),
                    iso_reactions: Vec::new(),
                })
                .into_iter()
                .collect(),
            advisory_kmh: Advisory {
                a_little_uncomfortable: little,
                fairly_uncomfortable: fairly,
            },
            advisory_model_kmh: Advisory {
                a_little_uncomfortable: None,
                fairly_uncomfortable: None,
            },
            priority_rank: 0,
            notes: Vec::new(),
        }
    }

    #[test]
    fn ranking_follows_the_stated_rule() {
        let mut cs = vec![
            cr("A", Some(40.0), None, Some(0.8)),
            cr("B", None, None, Some(1.5)),
            cr("C", None, None, Some(2.0)),
            cr("D", None, None, None),
            cr("E", Some(50.0), Some(20.0), Some(0.6)),
            cr("F", Some(50.0), Some(10.5), Some(0.7)),
        ];
        let order: Vec<String> = rank(&mut cs).into_iter().map(|e| e.id).collect();
        assert_eq!(order, ["C", "B", "A", "F", "E", "D"]);
        assert_eq!(cs[2].priority_rank, 1);
        assert_eq!(cs[3].priority_rank, 6);
    }
}
