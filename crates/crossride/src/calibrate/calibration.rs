//! The whole calibration and its file, `calibration.json`.
//!
//! Main types: [`CalibrateConfig`] (what to fit and how many runs),
//! [`CaptureData`] (a capture with the passes the passes stage found in it),
//! [`Calibration`] (the result, serialised as `calibration.json`, read back
//! with [`Calibration::load`]) and [`CalibrateError`].
//!
//! [`calibrate`] plans and runs, in order: bump passes → vehicle fit (fit
//! speeds) and validation (held-out speeds); crossing passes → window
//! moments with the fitted vehicle → k per severity and per crossing →
//! severities; the discomfort table. What it cannot fit (no bump pass, one
//! speed only, a severity without passes) it says in `not_fitted`, and
//! carries on with what it can.

use super::extended::is_linear;
use super::montecarlo::{monte_carlo_values, McError, PassConfig};
use super::roughness::{
    corrected_stat, fit_k, pass_moments_ext, severity_of_k, CrossingPass, KFit, PassMoments,
    Segment,
};
use super::table::{discomfort_table_ext, TableCell, TablePlan};
use super::vehicle_fit::{
    align_pass_ext, fit_vehicle, validate_ext, BumpPass, FitConfig, FitError, ParamEstimate,
    Validation, ALL_PARAMS, SEGMENT_POST_S, SEGMENT_PRE_S,
};
use crate::capture::Capture;
use crate::places::{
    Catalog, Direction, PassFlag, PassRecord, PassStatus, PlaceKind, PlaceType, Severity,
    SpeedSource,
};
use crate::road::geometry::{Bump, Crossing, Section};
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A crossing pass with its crossing's rating.
type Rated = (CrossingPass, Option<Severity>);

/// Seconds of record filtered before a crossing window (Wk settling).
const STAT_PRE_S: f64 = 5.0;

/// Format tag of `calibration.json`.
pub const FORMAT: &str = "crossride calibration v1";

/// What can go wrong calibrating.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// Neither a usable bump pass nor a usable crossing pass.
    #[error(
        "nothing to calibrate: {bumps} usable bump passes, {crossings} usable crossing passes"
    )]
    NothingUsable {
        /// Usable bump passes.
        bumps: usize,
        /// Usable crossing passes.
        crossings: usize,
    },
    /// The vehicle fit failed.
    #[error("vehicle fit: {0}")]
    Fit(#[from] FitError),
    /// A simulation could not be planned.
    #[error("simulation: {0}")]
    Mc(#[from] McError),
    /// Reading or writing a calibration file.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What happened.
        message: String,
    },
}

/// How to calibrate.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrateConfig {
    /// The vehicle fit (free set and start; the start's M_se is replaced by
    /// seat + the capture's driver mass).
    pub fit: FitConfig,
    /// Seat mass without the driver, kg (Table 2: 110 − 80).
    pub seat_mass_kg: f64,
    /// Monte Carlo runs per crossing pass for the roughness fit.
    pub mc_runs: usize,
    /// Bootstrap resamples for the k intervals.
    pub bootstrap: usize,
    /// Monte Carlo runs per table cell.
    pub table_runs: usize,
    /// Table speeds, km/h.
    pub table_speeds_kmh: Vec<f64>,
    /// Seed of every random choice.
    pub seed: u64,
    /// The extension of the base model (from `diagnose` or `--model`): the
    /// vehicle fit, the roughness fit (linear extensions) and the tables
    /// use it.
    pub model: Extension,
}

impl Default for CalibrateConfig {
    fn default() -> Self {
        CalibrateConfig {
            fit: FitConfig::default(),
            seat_mass_kg: 30.0,
            mc_runs: 40,
            bootstrap: 200,
            table_runs: 50,
            table_speeds_kmh: vec![10.0, 20.0, 30.0, 40.0, 50.0],
            seed: 2021,
            model: Extension::None,
        }
    }
}

/// A capture and the passes found in it.
#[derive(Clone, Copy, Debug)]
pub struct CaptureData<'a> {
    /// The capture.
    pub capture: &'a Capture,
    /// Its passes (from [`crate::places::analyze`]).
    pub passes: &'a [PassRecord],
}

impl<'a> CaptureData<'a> {
    /// One entry per (capture, its passes) pair, borrowed.
    pub fn pairs(caps: &'a [(Capture, Vec<PassRecord>)]) -> Vec<CaptureData<'a>> {
        caps.iter()
            .map(|(c, p)| CaptureData {
                capture: c,
                passes: p,
            })
            .collect()
    }
}

/// Figures of the vehicle fit.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct FitFigures {
    /// R² of a_wz, measured vs predicted, over all bump passes.
    pub r2_awz: Option<f64>,
    /// R² of a_wz over the held-out passes.
    pub r2_awz_heldout: Option<f64>,
    /// NRMSE of the seat signal (held-out passes; fit passes if none).
    pub nrmse_seat: Option<f64>,
    /// NRMSE of the floor signal (held-out passes; fit passes if none).
    pub nrmse_floor: Option<f64>,
    /// NRMSE of the seat signal on the fit passes.
    pub nrmse_seat_fit: Option<f64>,
    /// NRMSE of the floor signal on the fit passes.
    pub nrmse_floor_fit: Option<f64>,
    /// Passes fitted.
    pub passes_fit: usize,
    /// Passes held out.
    pub passes_heldout: usize,
    /// Speed groups fitted, km/h.
    pub speeds_fit_kmh: Vec<f64>,
    /// Speed groups held out, km/h.
    pub speeds_heldout_kmh: Vec<f64>,
    /// Free parameters, in the order of `correlation`.
    pub free: Vec<String>,
    /// Correlation matrix of the free (log) parameters.
    pub correlation: Vec<Vec<f64>>,
    /// Pairs the data cannot separate (|corr| > 0.95).
    pub unseparable: Vec<[String; 2]>,
    /// Free parameters the passes pin down: 95 % half-width within
    /// [`IDENTIFIABLE_HALF_WIDTH`] and in no unseparable pair.
    #[serde(default)]
    pub identifiable: Vec<String>,
    /// Free parameters they do not pin down, with the numbers.
    #[serde(default)]
    pub not_identifiable: Vec<NotIdentifiable>,
    /// LM iterations.
    pub iterations: usize,
    /// Did LM converge?
    pub converged: bool,
    /// Per bump pass: label, measured and predicted a_wz, held out?
    pub bump_passes: Vec<BumpPassFigure>,
}

/// Largest relative 95 % half-width of an identifiable parameter: the
/// issue's 5 % (a parameter known only to ±22 % cannot be promised within
/// 5 %).
pub const IDENTIFIABLE_HALF_WIDTH: f64 = 0.05;

/// Factors of the estimate at which a non-identifiable parameter's profile
/// likelihood is evaluated.
pub const PROFILE_FACTORS: [f64; 2] = [0.9, 1.1];

/// Most fitted bump passes for which the profile likelihood is computed.
pub const PROFILE_MAX_PASSES: usize = 40;

/// A free parameter the passes do not pin down.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NotIdentifiable {
    /// Parameter name.
    pub name: String,
    /// Relative 95 % half-width, `(ln hi − ln lo)/2`.
    pub ci_half_width: f64,
    /// Largest |correlation| with another free parameter.
    pub max_abs_correlation: f64,
    /// Why: `wide_interval` (little sensitivity) or `unseparable`.
    pub reason: String,
    /// Profile likelihood: `[factor, Δχ²]` with the parameter fixed at
    /// factor × its estimate and the others refitted (Δχ² < 3.84: inside
    /// the 95 % profile interval).
    #[serde(default)]
    pub profile: Vec<[f64; 2]>,
}

/// Split the free parameters into identifiable ones and the others.
fn identifiability(vf: &super::vehicle_fit::VehicleFit) -> (Vec<String>, Vec<NotIdentifiable>) {
    let (mut yes, mut no) = (Vec::new(), Vec::new());
    for (i, name) in vf.free_names.iter().enumerate() {
        let Some((_, e)) = vf.estimates.iter().find(|(n, _)| n == name) else {
            continue;
        };
        let half = 0.5 * (e.ci95[1].ln() - e.ci95[0].ln());
        let corr = vf.correlation[i]
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, c)| c.abs())
            .fold(0.0, f64::max);
        let unsep = vf.unseparable.iter().flatten().any(|n| n == name);
        let reason = if unsep {
            Some("unseparable")
        } else if half.is_nan() || half > IDENTIFIABLE_HALF_WIDTH {
            Some("wide_interval")
        } else {
            None
        };
        match reason {
            None => yes.push(name.clone()),
            Some(r) => no.push(NotIdentifiable {
                name: name.clone(),
                ci_half_width: half,
                max_abs_correlation: corr,
                reason: r.into(),
                profile: Vec::new(),
            }),
        }
    }
    (yes, no)
}

/// One bump pass's a_wz, measured and predicted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BumpPassFigure {
    /// Place id and window start.
    pub label: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Measured a_wz, m/s².
    pub awz_measured: f64,
    /// Predicted a_wz, m/s².
    pub awz_predicted: f64,
    /// Time shift refined on this pass, s.
    pub shift_s: f64,
    /// Held out of the fit?
    pub heldout: bool,
}

/// k of one crossing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossingFit {
    /// Maximum-likelihood k.
    pub k: f64,
    /// 95 % bootstrap interval.
    pub ci95: [f64; 2],
    /// ISO 8608 class.
    pub iso_class: String,
    /// Estimated severity (nearest fitted class k).
    pub severity: String,
    /// The catalogue's rating, if rated.
    pub severity_catalog: Option<String>,
    /// Does the estimate agree with the rating?
    pub agrees: Option<bool>,
    /// Passes used.
    pub passes: usize,
}

/// What the catalogue leaves out, and what was done about it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeometryNotes {
    /// Flangeway width of the table (median of the catalogue), m.
    pub groove_width_m: f64,
    /// Flangeway depth of the table (median of the catalogue), m.
    pub groove_depth_m: f64,
    /// The roughness of the road around a bump (class A: k = 3 as the paper).
    pub bump_road_k: f64,
    /// Its share of the predicted bump a_wz², mean over passes.
    pub bump_road_share: Option<f64>,
    /// Median |approach level step| fitted over the crossing passes, m.
    pub approach_step_median_m: Option<f64>,
    /// How the crossing's approach road is modelled.
    pub approach: String,
    /// Flangeway `[width, depth]` (m) the table uses per severity: the
    /// median over the catalogue's crossings of that rating.
    #[serde(default)]
    pub table_grooves_m: BTreeMap<String, [f64; 2]>,
}

/// `calibration.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// [`FORMAT`].
    pub format: String,
    /// Per parameter name (`Kse`, `cse`, `K1`, `c1`, `K2`, `Mse`, `M1`, `M2`).
    pub vehicle: BTreeMap<String, ParamEstimate>,
    /// The calibrated vehicle as the simulator takes it.
    pub vehicle_params: QuarterCarParams,
    /// Vehicle fit figures.
    pub fit: FitFigures,
    /// k per severity class (`L`, `M`, `H`) that had passes.
    pub roughness: BTreeMap<Severity, KFit>,
    /// k per crossing id.
    pub crossings: BTreeMap<String, CrossingFit>,
    /// Tables 3 and 4 with the calibrated model.
    pub table: Vec<TableCell>,
    /// Geometry taken from the catalogue and what it leaves out.
    pub geometry: GeometryNotes,
    /// What could not be fitted, and why.
    pub not_fitted: Vec<String>,
    /// The model extension the roughness fit and the tables used (absent:
    /// the paper's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<Extension>,
}

impl Calibration {
    /// Read a `calibration.json`.
    ///
    /// # Errors
    /// [`CalibrateError::File`] naming the file.
    pub fn load(path: &str) -> Result<Calibration, CalibrateError> {
        let file_err = |message: String| CalibrateError::File {
            path: path.to_string(),
            message,
        };
        let text = crate::safe_io::read_text(path).map_err(|e| file_err(e.to_string()))?;
        let cal: Calibration = serde_json::from_str(&text)
            .map_err(|e| file_err(format!("line {} column {}: {e}", e.line(), e.column())))?;
        if cal.format != FORMAT {
            return Err(file_err(format!(
                "format {:?}, expected {FORMAT:?}",
                cal.format
            )));
        }
        if !cal.vehicle_params.is_valid() {
            return Err(file_err("vehicle_params not finite and positive".into()));
        }
        Ok(cal)
    }

    /// Write as pretty JSON.
    ///
    /// # Errors
    /// [`CalibrateError::File`] naming the file.
    pub fn save(&self, path: &str) -> Result<(), CalibrateError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| CalibrateError::File {
            path: path.into(),
            message: e.to_string(),
        })?;
        crate::safe_io::atomic_write(path, (text + "\n").as_bytes()).map_err(|e| {
            CalibrateError::File {
                path: path.into(),
                message: e.to_string(),
            }
        })
    }

    /// The fitted k of a severity, if fitted.
    pub fn k_of(&self, severity: &str) -> Option<f64> {
        self.roughness.get(severity).map(|k| k.k)
    }
}

fn usable(p: &PassRecord) -> Option<(f64, f64)> {
    if !p.status.is_ok() {
        return None;
    }
    Some((p.t_start_s?, p.speed_kmh? / 3.6)).filter(|(_, v)| *v > 0.5)
}

fn bump_geometry(b: &crate::places::Bump) -> Bump {
    Bump {
        chord_m: b.chord_m,
        height_m: b.height_m,
        lead_m: b.lead_m,
    }
}

fn crossing_geometry(c: &crate::places::Crossing) -> Crossing {
    Crossing {
        tracks: c.tracks,
        approach_m: c.approach_m,
        gauge_m: c.gauge_m,
        between_tracks_m: c.between_tracks_m,
        groove_width_m: c.groove_width_m,
        groove_depth_m: c.groove_depth_m,
    }
}

/// The measured passes, turned into the fitters' inputs.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    /// Bump passes with their record segments.
    pub bumps: Vec<BumpPass>,
    /// Crossing passes with their severity rating.
    pub crossings: Vec<(CrossingPass, Option<Severity>)>,
    /// The record of each crossing pass, in the order of `crossings`.
    pub segments: Vec<Segment>,
    /// Driver mass of the captures, kg (the first that gives one).
    pub driver_mass_kg: Option<f64>,
    /// Passes not used, with the reason.
    pub skipped: Vec<String>,
}

/// Collect the usable passes of `data` against `catalog`.
pub fn collect_inputs(data: &[CaptureData], catalog: &Catalog) -> Inputs {
    let mut inp = Inputs::default();
    for d in data {
        let fs = d.capture.rate_hz();
        inp.driver_mass_kg = inp.driver_mass_kg.or(d.capture.meta.driver_mass_kg);
        for p in d.passes {
            let label = format!("{} {} t={:?}", d.capture.source, p.place_id, p.t_start_s);
            let Some((t0, v)) = usable(p) else {
                inp.skipped.push(format!(
                    "{label}: status {} ({:?}), flags {:?}",
                    p.status, p.reason, p.flags
                ));
                continue;
            };
            let Some(place) = catalog.places.iter().find(|x| x.id == p.place_id) else {
                inp.skipped.push(format!("{label}: not in the catalogue"));
                continue;
            };
            match &place.kind {
                PlaceKind::Bump(b) => {
                    let bump = bump_geometry(b);
                    let t_b = t0 + bump.window_m() / v + SEGMENT_POST_S;
                    match d.capture.segment_mps2(t0 - SEGMENT_PRE_S, t_b) {
                        Some((ts, seat, floor)) => inp.bumps.push(BumpPass {
                            label: format!("{} t={t0:.3}", p.place_id),
                            bump,
                            speed_mps: v,
                            t_start_s: t0,
                            t0_s: ts,
                            fs_hz: fs,
                            seat_mps2: seat,
                            floor_mps2: floor,
                        }),
                        None => inp
                            .skipped
                            .push(format!("{label}: record does not cover it")),
                    }
                }
                PlaceKind::Crossing(c) => {
                    let t1 = p.t_end_s.unwrap_or(f64::NAN);
                    let seg = d.capture.segment_mps2(t0 - STAT_PRE_S, t1 + 0.01);
                    match (seg, t1.is_finite()) {
                        (Some((ts, seat, floor)), true) => {
                            inp.crossings.push((
                                CrossingPass {
                                    place_id: p.place_id.clone(),
                                    crossing: crossing_geometry(c),
                                    speed_mps: v,
                                    awz_mps2: p.awz_seat.unwrap_or(f64::NAN),
                                    stat_mps2: f64::NAN,
                                },
                                c.severity,
                            ));
                            inp.segments.push(Segment {
                                ts_s: ts,
                                window_s: (t0, t1),
                                seat_mps2: seat,
                                floor_mps2: floor,
                                fs_hz: fs,
                            });
                        }
                        _ => inp
                            .skipped
                            .push(format!("{label}: record does not cover it")),
                    }
                }
            }
        }
    }
    inp
}

/// Speed groups (km/h): speeds sorted, a new group where the gap exceeds 4 km/h.
fn speed_groups(speeds_kmh: &[f64]) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..speeds_kmh.len()).collect();
    idx.sort_by(|a, b| speeds_kmh[*a].total_cmp(&speeds_kmh[*b]));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in idx {
        match groups.last_mut() {
            Some(g) if speeds_kmh[i] - speeds_kmh[*g.last().unwrap_or(&i)] <= 4.0 => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    groups
}

/// Split passes into (fit, held-out) by speed group: every other group from
/// the second is held out, so the fit spans the range and validation sits
/// at other speeds. One group: everything is fitted, nothing held out.
pub fn split_by_speed(speeds_kmh: &[f64]) -> (Vec<usize>, Vec<usize>) {
    let groups = speed_groups(speeds_kmh);
    let (mut fit, mut held) = (Vec::new(), Vec::new());
    for (gi, g) in groups.iter().enumerate() {
        if groups.len() >= 2 && gi % 2 == 1 {
            held.extend(g);
        } else {
            fit.extend(g);
        }
    }
    (fit, held)
}

fn mean_kmh(passes: &[&BumpPass], idx: &[usize]) -> Vec<f64> {
    let speeds: Vec<f64> = idx.iter().map(|&i| passes[i].speed_mps * 3.6).collect();
    speed_groups(&speeds)
        .iter()
        .map(|g| (g.iter().map(|&i| speeds[i]).sum::<f64>() / g.len() as f64 * 10.0).round() / 10.0)
        .collect()
}

/// Mean square a_wz of the class-A road around a bump at its speed.
fn bump_road_ms(p: &BumpPass, params: &QuarterCarParams, k: f64, seed: u64) -> f64 {
    let cfg = PassConfig {
        section: Section::plain(p.window_m(), k, 0.0),
        speed_mps: p.speed_mps,
        fs_hz: p.fs_hz,
        params: params.clone(),
    };
    monte_carlo_values(&cfg, 16, seed)
        .map(|v| v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64)
        .unwrap_or(0.0)
}

struct VehicleStage {
    params: QuarterCarParams,
    estimates: BTreeMap<String, ParamEstimate>,
    figures: FitFigures,
    road_share: Option<f64>,
}

fn fixed_estimates(p: &QuarterCarParams) -> BTreeMap<String, ParamEstimate> {
    ALL_PARAMS
        .iter()
        .map(|k| {
            let v = k.get(p);
            let e = ParamEstimate {
                value: v,
                ci95: [v, v],
                free: false,
            };
            (k.name().to_string(), e)
        })
        .collect()
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn vehicle_stage(
    bumps: &[BumpPass],
    start: &QuarterCarParams,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<VehicleStage, CalibrateError> {
    if bumps.is_empty() {
        notes.push(
            "vehicle: no usable bump pass; Table 2 values (with the driver mass) kept, no R²/NRMSE"
                .into(),
        );
        return Ok(VehicleStage {
            params: start.clone(),
            estimates: fixed_estimates(start),
            figures: FitFigures::default(),
            road_share: None,
        });
    }
    let speeds: Vec<f64> = bumps.iter().map(|b| b.speed_mps * 3.6).collect();
    let (fit_i, held_i) = split_by_speed(&speeds);
    if held_i.is_empty() {
        notes.push(
            "vehicle: bump passes at one speed only; fitted on all, no held-out validation".into(),
        );
    }
    let fit_passes: Vec<BumpPass> = fit_i.iter().map(|&i| bumps[i].clone()).collect();
    let held: Vec<BumpPass> = held_i.iter().map(|&i| bumps[i].clone()).collect();
    let mut fc = cfg.fit.clone();
    fc.start = start.clone();
    fc.extension = cfg.model.clone();
    let vf = fit_vehicle(&fit_passes, &fc)?;
    let held_shifts: Vec<f64> = held
        .iter()
        .map(|p| align_pass_ext(&vf.params, &fc.extension, p, fc.max_shift_s))
        .collect();
    let rough = |ps: &[BumpPass]| -> Vec<f64> {
        ps.iter()
            .enumerate()
            .map(|(i, p)| bump_road_ms(p, &vf.params, 3.0, cfg.seed + i as u64))
            .collect()
    };
    let (rf, rh) = (rough(&fit_passes), rough(&held));
    let vfit = validate_ext(&vf.params, &fc.extension, &fit_passes, &vf.shifts_s, &rf);
    let vheld = validate_ext(&vf.params, &fc.extension, &held, &held_shifts, &rh);
    let mut figures = figures_of(&vf, &fit_passes, &held, &vfit, &vheld, &held_shifts);
    // Each profile point is a whole refit; with many passes the linearised
    // interval is the asymptotic one and the refits would dominate the run
    // (a 4-hour day: 72 fitted passes, minutes per refit).
    let profile_passes = fit_passes.len() <= PROFILE_MAX_PASSES;
    for n in &mut figures.not_identifiable {
        if let Some(p) = super::vehicle_fit::Param::by_name(&n.name).filter(|_| profile_passes) {
            n.profile = super::vehicle_fit::profile(&fit_passes, &fc, &vf, p, &PROFILE_FACTORS)
                .into_iter()
                .map(|(f, c)| [f, c])
                .collect();
        }
        let prof: Vec<String> = n
            .profile
            .iter()
            .map(|[f, c]| format!("×{f}: Δχ² {c:.2}"))
            .collect();
        let prof = if profile_passes {
            prof
        } else {
            vec![format!(
                "not computed with {} fitted passes (> {PROFILE_MAX_PASSES})",
                fit_passes.len()
            )]
        };
        notes.push(format!(
            "vehicle: {} not identifiable from these bump passes ({}: 95 % interval ±{:.1} %, largest |correlation| {:.2}; profile {}); reported, not held to the 5 % target",
            n.name,
            n.reason,
            100.0 * n.ci_half_width,
            n.max_abs_correlation,
            prof.join(", ")
        ));
    }
    let share = {
        let pred: Vec<f64> = vfit
            .awz_predicted
            .iter()
            .chain(&vheld.awz_predicted)
            .copied()
            .collect();
        let r: Vec<f64> = rf.iter().chain(&rh).copied().collect();
        let s: f64 = r.iter().zip(&pred).map(|(a, p)| a / (p * p)).sum::<f64>() / r.len() as f64;
        finite(s)
    };
    let estimates = vf.estimates.iter().cloned().collect();
    Ok(VehicleStage {
        params: vf.params.clone(),
        estimates,
        figures,
        road_share: share,
    })
}

fn figures_of(
    vf: &super::vehicle_fit::VehicleFit,
    fit: &[BumpPass],
    held: &[BumpPass],
    vfit: &Validation,
    vheld: &Validation,
    held_shifts: &[f64],
) -> FitFigures {
    let meas: Vec<f64> = vfit
        .awz_measured
        .iter()
        .chain(&vheld.awz_measured)
        .copied()
        .collect();
    let pred: Vec<f64> = vfit
        .awz_predicted
        .iter()
        .chain(&vheld.awz_predicted)
        .copied()
        .collect();
    let has_held = !held.is_empty();
    let mut bump_passes = Vec::new();
    for (set, v, shifts, ho) in [
        (fit, vfit, &vf.shifts_s[..], false),
        (held, vheld, held_shifts, true),
    ] {
        for (i, p) in set.iter().enumerate() {
            bump_passes.push(BumpPassFigure {
                label: p.label.clone(),
                speed_kmh: p.speed_mps * 3.6,
                awz_measured: v.awz_measured[i],
                awz_predicted: v.awz_predicted[i],
                shift_s: shifts[i],
                heldout: ho,
            });
        }
    }
    let (identifiable, not_identifiable) = identifiability(vf);
    let all_fit: Vec<&BumpPass> = fit.iter().collect();
    let all_held: Vec<&BumpPass> = held.iter().collect();
    FitFigures {
        r2_awz: finite(super::vehicle_fit::r_squared(&meas, &pred)),
        r2_awz_heldout: if has_held { finite(vheld.r2_awz) } else { None },
        nrmse_seat: finite(if has_held {
            vheld.nrmse_seat
        } else {
            vfit.nrmse_seat
        }),
        nrmse_floor: finite(if has_held {
            vheld.nrmse_floor
        } else {
            vfit.nrmse_floor
        }),
        nrmse_seat_fit: finite(vfit.nrmse_seat),
        nrmse_floor_fit: finite(vfit.nrmse_floor),
        passes_fit: fit.len(),
        passes_heldout: held.len(),
        speeds_fit_kmh: mean_kmh(&all_fit, &(0..fit.len()).collect::<Vec<_>>()),
        speeds_heldout_kmh: mean_kmh(&all_held, &(0..held.len()).collect::<Vec<_>>()),
        free: vf.free_names.clone(),
        correlation: vf.correlation.clone(),
        unseparable: vf.unseparable.clone(),
        identifiable,
        not_identifiable,
        iterations: vf.iterations,
        converged: vf.converged,
        bump_passes,
    }
}

struct RoughStage {
    classes: BTreeMap<Severity, KFit>,
    crossings: BTreeMap<String, CrossingFit>,
}

fn roughness_stage(
    crossings: &[(CrossingPass, Option<Severity>)],
    params: &QuarterCarParams,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<RoughStage, CalibrateError> {
    use rayon::prelude::*;
    // A nonlinear extension has no exact k scaling: k is matched with the
    // base model then, and the note says so.
    let k_model = if is_linear(&cfg.model) {
        &cfg.model
    } else {
        notes.push(format!(
            "roughness: k matched with the base model (the {} extension is nonlinear); the table uses the extension",
            cfg.model.name()
        ));
        &Extension::None
    };
    let moments: Vec<PassMoments> = crossings
        .par_iter()
        .map(|(p, _)| pass_moments_ext(p, params, k_model, cfg.mc_runs, cfg.seed, 1000.0))
        .collect::<Result<_, _>>()?;
    let obs = |keep: &dyn Fn(&Rated) -> bool| -> Vec<(f64, &PassMoments)> {
        crossings
            .iter()
            .zip(&moments)
            .filter(|(c, _)| keep(c))
            .map(|(c, m)| (c.0.stat_mps2, m))
            .collect()
    };
    let mut classes = BTreeMap::new();
    for (i, s) in [Severity::L, Severity::M, Severity::H]
        .into_iter()
        .enumerate()
    {
        let o = obs(&|c| c.1 == Some(s));
        match fit_k(&o, cfg.bootstrap, cfg.seed + 100 + i as u64) {
            Some(f) => {
                classes.insert(s, f);
            }
            None => notes.push(format!(
                "roughness: no usable pass over a crossing rated {}; its k is not fitted (the table uses the paper's k)",
                s.as_str()
            )),
        }
    }
    let fitted: Vec<(String, f64)> = classes
        .iter()
        .map(|(s, f)| (s.as_str().to_string(), f.k))
        .collect();
    let mut ids: Vec<&str> = crossings.iter().map(|c| c.0.place_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut per = BTreeMap::new();
    for (i, id) in ids.iter().enumerate() {
        let o = obs(&|c| c.0.place_id == *id);
        let rated = crossings
            .iter()
            .find(|c| c.0.place_id == *id)
            .and_then(|c| c.1);
        if let Some(f) = fit_k(&o, cfg.bootstrap, cfg.seed + 1000 + i as u64) {
            let sev = severity_of_k(f.k, &fitted);
            let cat = rated.map(|s| s.as_str().to_string());
            per.insert(
                id.to_string(),
                CrossingFit {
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
    }
    Ok(RoughStage {
        classes,
        crossings: per,
    })
}

fn median(mut v: Vec<f64>, default: f64) -> f64 {
    if v.is_empty() {
        return default;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

/// Median geometry of the catalogue's crossings rated `severity` (all
/// crossings when none is rated so, or for `None`).
fn table_geometry(catalog: &Catalog, severity: Option<Severity>) -> Crossing {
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
        median(cs.iter().map(|c| f(c)).collect(), d)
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

/// The vehicle stage on `inp`'s bump passes, from Table 2 with the
/// captures' driver mass on the seat.
fn vehicle_of(
    inp: &Inputs,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<VehicleStage, CalibrateError> {
    let mut start = cfg.fit.start.clone();
    match inp.driver_mass_kg {
        Some(m) if m.is_finite() && m > 0.0 => start.m_se_kg = cfg.seat_mass_kg + m,
        _ => notes.push(format!(
            "vehicle: no driver mass in the captures; Mse = {} kg kept",
            start.m_se_kg
        )),
    }
    vehicle_stage(&inp.bumps, &start, cfg, notes)
}

/// Only the vehicle [`calibrate`] would fit (with `cfg.model` in the
/// model), without the roughness and table stages.
///
/// # Errors
/// [`CalibrateError`] when the fit fails.
pub fn fit_vehicle_only(
    data: &[CaptureData],
    catalog: &Catalog,
    cfg: &CalibrateConfig,
) -> Result<QuarterCarParams, CalibrateError> {
    let inp = collect_inputs(data, catalog);
    Ok(vehicle_of(&inp, cfg, &mut Vec::new())?.params)
}

/// Calibrate from the captures' passes against the catalogue.
///
/// # Errors
/// [`CalibrateError::NothingUsable`] when there is neither a bump nor a
/// crossing pass; fit or simulation errors otherwise.
pub fn calibrate(
    data: &[CaptureData],
    catalog: &Catalog,
    cfg: &CalibrateConfig,
) -> Result<Calibration, CalibrateError> {
    let inp = collect_inputs(data, catalog);
    if inp.bumps.is_empty() && inp.crossings.is_empty() {
        return Err(CalibrateError::NothingUsable {
            bumps: 0,
            crossings: 0,
        });
    }
    let mut notes = Vec::new();
    let veh = vehicle_of(&inp, cfg, &mut notes)?;
    let mut crossings = Vec::new();
    let mut steps = Vec::new();
    for ((c, sev), seg) in inp.crossings.iter().zip(&inp.segments) {
        if let Some((stat, step)) = corrected_stat(&veh.params, &c.crossing, c.speed_mps, seg) {
            let mut c = c.clone();
            c.stat_mps2 = stat;
            crossings.push((c, *sev));
            steps.push(step.abs());
        }
    }
    let inp = Inputs { crossings, ..inp };
    let rough = if inp.crossings.is_empty() {
        notes.push("roughness: no usable crossing pass; no k fitted".into());
        RoughStage {
            classes: BTreeMap::new(),
            crossings: BTreeMap::new(),
        }
    } else {
        roughness_stage(&inp.crossings, &veh.params, cfg, &mut notes)?
    };
    let geom = table_geometry(catalog, None);
    let paper = [
        ("L", 5.0, Severity::L),
        ("M", 6.0, Severity::M),
        ("H", 7.0, Severity::H),
    ];
    // Each severity with its own crossings' flangeways: with point contact a
    // groove deeper than the tyre's static deflection dominates a_wz at low
    // speed, so one median groove for all classes would misstate L.
    let mut table = Vec::new();
    let mut grooves = BTreeMap::new();
    for (name, k_paper, sev) in paper {
        let g = table_geometry(catalog, Some(sev));
        grooves.insert(name.to_string(), [g.groove_width_m, g.groove_depth_m]);
        let plan = TablePlan {
            speeds_kmh: cfg.table_speeds_kmh.clone(),
            severities: vec![(
                name.to_string(),
                rough.classes.get(name).map_or(k_paper, |f| f.k),
            )],
            crossing: g,
            runs: cfg.table_runs,
            seed: cfg.seed,
        };
        table.extend(discomfort_table_ext(&plan, &veh.params, &cfg.model)?);
    }
    // Rows as before: double track first, then L, M, H, then speed.
    let rank = |s: &str| ["L", "M", "H"].iter().position(|x| *x == s);
    table.sort_by_key(|c| (std::cmp::Reverse(c.tracks), rank(&c.severity)));
    Ok(Calibration {
        format: FORMAT.into(),
        vehicle: veh.estimates,
        vehicle_params: veh.params,
        fit: veh.figures,
        roughness: rough.classes,
        crossings: rough.crossings,
        table,
        geometry: GeometryNotes {
            groove_width_m: geom.groove_width_m,
            groove_depth_m: geom.groove_depth_m,
            bump_road_k: 3.0,
            bump_road_share: veh.road_share,
            approach_step_median_m: finite(median(steps, f64::NAN)),
            table_grooves_m: grooves,
            approach: "the window is one periodic Eq. 6 profile of the window's length (Δn = 1/window) plus the catalogue's grooves; the level step between approach road and crossing surface (not in the catalogue) is fitted per pass and removed; k is matched on a_wz with an extra 2 Hz high-pass on both sides, which removes the body and seat free response brought into the window".into(),
        },
        not_fitted: notes,
        model: (cfg.model != Extension::None).then(|| cfg.model.clone()),
    })
}

/// One pass as [`passes_from_json`] reads it: the fields the calibration
/// uses, by their names in `crossride passes --json`; every other field is
/// ignored.
#[derive(Deserialize)]
struct PassIn {
    #[serde(default)]
    capture: String,
    place_id: String,
    #[serde(default)]
    kind: Option<PlaceType>,
    #[serde(default)]
    direction: Option<Direction>,
    #[serde(default)]
    t_start_s: Option<f64>,
    #[serde(default)]
    t_end_s: Option<f64>,
    #[serde(default)]
    speed_kmh: Option<f64>,
    #[serde(default)]
    awz_seat: Option<f64>,
    #[serde(default)]
    status: Option<PassStatus>,
    #[serde(default)]
    reason: Option<String>,
    #[serde(default)]
    flags: Vec<PassFlag>,
    #[serde(default)]
    speed_sd_pct: Option<f64>,
    #[serde(default)]
    awz_sd_pct: Option<f64>,
}

impl From<PassIn> for PassRecord {
    fn from(p: PassIn) -> Self {
        PassRecord {
            capture: p.capture,
            place_id: p.place_id,
            kind: p.kind.unwrap_or(PlaceType::Crossing),
            direction: p.direction.unwrap_or(Direction::Forward),
            t_start_s: p.t_start_s,
            t_end_s: p.t_end_s,
            speed_kmh: p.speed_kmh,
            speed_source: SpeedSource::File,
            speed_gps_kmh: None,
            speed_align_kmh: None,
            awz_seat: p.awz_seat,
            aw_floor: None,
            vdv_seat: None,
            mtvv_seat: None,
            crest_seat: None,
            comfort: None,
            status: p.status.unwrap_or(PassStatus::Rejected),
            reason: p.reason,
            flags: p.flags,
            alignment_shift_m: None,
            alignment_rho: None,
            t_start_gps_s: None,
            speed_sd_pct: p.speed_sd_pct,
            awz_sd_pct: p.awz_sd_pct,
        }
    }
}

/// Passes read back from a passes JSON (`crossride passes --json`: an object
/// with a `passes` array, or the array itself). Only the fields the
/// calibration uses are read: `capture` (default empty), `place_id`
/// (required), `kind` (default `crossing`), `direction` (default
/// `forward`), `t_start_s`, `t_end_s`, `speed_kmh`, `awz_seat`, `status`
/// (default `rejected`), `reason`, `flags`, `speed_sd_pct`, `awz_sd_pct`;
/// a value outside its closed set (an unknown status or flag) is an error.
/// The speed source of a pass read back is `file`.
///
/// # Errors
/// [`CalibrateError::File`] naming the file and the pass index.
pub fn passes_from_json(text: &str, file: &str) -> Result<Vec<PassRecord>, CalibrateError> {
    let err = |message: String| CalibrateError::File {
        path: file.into(),
        message,
    };
    let v: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| err(format!("line {} column {}: {e}", e.line(), e.column())))?;
    let arr = v
        .get("passes")
        .unwrap_or(&v)
        .as_array()
        .ok_or_else(|| err("no `passes` array".into()))?;
    arr.iter()
        .enumerate()
        .map(|(i, p)| {
            PassIn::deserialize(p)
                .map(PassRecord::from)
                .map_err(|e| err(format!("pass {i}: {e}")))
        })
        .collect()
}
