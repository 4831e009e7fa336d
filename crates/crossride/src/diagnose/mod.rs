//! diagnose: what the calibrated simulation gets wrong, the cause, the
//! extended model and its gain on held-out passes.
//!
//! The result type [`Diagnosis`] is what `crossride diagnose --json` prints
//! and what the survey report embeds. [`diagnose`] computes it from the
//! captures' passes (as [`crate::places::analyze`] found them), the catalogue
//! and, when given, a calibration.
//!
//! | module | what |
//! | --- | --- |
//! | [`events`] | [`events::Event`]: a usable pass with its record, relief and analysis range |
//! | [`residuals`] | the base model on every event and its residual structure (numbers, figures) |
//! | [`table`] | [`CauseName`], a cause's grid of extensions and their scores on every event |
//! | [`causes`] | the [`causes::Cause`] trait and one type per candidate cause |
//! | [`level_step`] | the level step cause: each crossing's panel, judged at held-out speeds |
//! | [`selection`] | folds (other places and speeds), fit, bootstrap interval, Wilcoxon test |
//! | [`spectrum`] | the floor's spectrum on the approach road, where a footprint shows |
//!
//! [`diagnose`] runs its steps in order: the base model and its residuals;
//! judge (every cause's table, held-out test, parameter, Bonferroni); rank
//! (several present causes on one metric); refit (the selected extension
//! with its own vehicle fit); gain (the extended model against the base on
//! the held-out passes). [`diagnose_timed`] reports each step's seconds.

pub mod causes;
pub mod events;
mod gain;
mod judge;
pub mod level_step;
mod rank;
mod refit;
pub mod residuals;
pub mod selection;
pub mod spectrum;
pub mod table;

use crate::calibrate::calibration::{calibrate, CalibrateConfig, Calibration, CaptureData};
use crate::calibrate::panel_fit::PanelFit;
use crate::figure::Figure;
use crate::places::Catalog;
use crate::vehicle::extended::ModelSpec;
use serde::{Deserialize, Serialize};
pub use table::CauseName;

/// The causes the library knows, in the order they are tried.
pub const CAUSES: [&str; 6] = [
    CauseName::Wheelbase.as_str(),
    CauseName::TireEnvelope.as_str(),
    CauseName::GpsLatency.as_str(),
    CauseName::DamperAsymmetry.as_str(),
    CauseName::WheelLiftoff.as_str(),
    CauseName::LevelStep.as_str(),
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

/// A cause's parameter at one place (the level step of one crossing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceStep {
    /// Catalogue id.
    pub id: String,
    /// The larger of the panel's two steps against the road, m (positive:
    /// the panel raised).
    pub height_m: f64,
    /// Its 95 % interval, m.
    pub ci95: [f64; 2],
    /// The same edge's level fitted on each lane's passes alone (along
    /// and against the road bearing), m (null: no pass down that lane).
    pub lanes_m: [Option<f64>; 2],
    /// The panel's edge each lane's passes alone find, m outside the
    /// outer rails.
    pub lane_edges_m: [Option<f64>; 2],
    /// At least the material step, clear of a flush panel, and found by
    /// both lanes' passes alone, at its edge?
    pub material: bool,
    /// The whole panel fit: edge, both levels with intervals, passes.
    pub panel: PanelFit,
}

/// One candidate cause, fitted and judged on held-out passes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    /// The cause.
    pub cause: CauseName,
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
    /// Its parameter place by place, for a cause whose parameter is a
    /// place's own (`level_step`: every crossing's step).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_place: Vec<PlaceStep>,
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
    /// The selected cause (`"none"` in JSON when there is none).
    #[serde(with = "cause_or_none")]
    pub cause: Option<CauseName>,
    /// The selected cause's parameter (null for `none`).
    pub parameter: Option<Parameter>,
    /// The selected cause's parameter place by place, when it is a
    /// place's own (`level_step`); empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_place: Vec<PlaceStep>,
    /// The evidence, as sentences with figures.
    pub evidence: Vec<String>,
    /// Every candidate tried.
    pub candidates: Vec<CandidateResult>,
    /// Gains of the selected extension on the held-out passes (empty for `none`).
    pub gain: Vec<Gain>,
    /// Number of held-out passes the selection was judged on.
    pub heldout_passes: usize,
    /// Causes judged present, strongest first (the first is `cause`).
    pub ranking: Vec<CauseName>,
    /// Residual plots (rendered to SVG by [`crate::figure`]).
    pub figures: Vec<Figure>,
    /// What could not be done, and why.
    pub notes: Vec<String>,
    /// The selected model (the base model for `none`), ready to simulate.
    pub model: ModelSpec,
    /// The base model's residual analysis.
    pub residuals: residuals::ResidualReport,
}

impl Diagnosis {
    /// The selected cause's name, or `none`.
    pub fn cause_name(&self) -> &'static str {
        self.cause.map_or("none", CauseName::as_str)
    }
}

/// `Diagnosis::cause` as JSON: the cause's name, or `"none"`.
mod cause_or_none {
    use super::CauseName;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(c: &Option<CauseName>, s: S) -> Result<S::Ok, S::Error> {
        match c {
            Some(c) => c.serialize(s),
            None => s.serialize_str("none"),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<CauseName>, D::Error> {
        let s = String::deserialize(d)?;
        if s == "none" {
            return Ok(None);
        }
        CauseName::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .map(Some)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown cause {s:?}")))
    }
}

/// How to diagnose.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagnoseConfig {
    /// Seed of every random choice.
    pub seed: u64,
    /// Family-wise significance level (Bonferroni over the candidates).
    pub alpha: f64,
    /// Minimum material gain: relative fall of the pooled held-out error.
    pub min_gain: f64,
    /// Bootstrap resamples for the parameter's interval.
    pub bootstrap: usize,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        DiagnoseConfig {
            seed: 2021,
            alpha: 0.05,
            min_gain: MIN_GAIN,
            bootstrap: 200,
        }
    }
}

/// Default minimum material gain (2 % less held-out error).
pub const MIN_GAIN: f64 = 0.02;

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
    /// A selected cause without its held-out judgement (a bug, not bad input).
    #[error("internal: the selected cause {cause} has no held-out judgement")]
    Internal {
        /// The cause.
        cause: CauseName,
    },
}

/// Seconds since the last lap, told to the hook under the step's name.
struct Laps<'a> {
    hook: &'a mut dyn FnMut(&str, f64),
    since: std::time::Instant,
}

impl Laps<'_> {
    fn lap(&mut self, step: &str) {
        (self.hook)(step, self.since.elapsed().as_secs_f64());
        self.restart();
    }

    fn restart(&mut self) {
        self.since = std::time::Instant::now();
    }
}

/// Diagnose the captures' passes against the (given or fitted) calibration.
///
/// # Errors
/// [`DiagnoseError`] when nothing can be diagnosed.
pub fn diagnose(
    data: &[CaptureData],
    catalog: &Catalog,
    calibration: Option<&Calibration>,
    cfg: &DiagnoseConfig,
) -> Result<Diagnosis, DiagnoseError> {
    diagnose_timed(data, catalog, calibration, cfg, &mut |_, _| {})
}

/// [`diagnose`], telling `lap` the wall-clock seconds of each step as it
/// ends: `prepare` (events, and the vehicle fit when no calibration is
/// given), `base_and_residuals`, `panels` (the crossings' panel fits of
/// the level step), `table CAUSE` per cause, `judge`, `rank`,
/// `refit` (`crossride diagnose --timings` prints them).
///
/// # Errors
/// [`DiagnoseError`] when nothing can be diagnosed.
pub fn diagnose_timed(
    data: &[CaptureData],
    catalog: &Catalog,
    calibration: Option<&Calibration>,
    cfg: &DiagnoseConfig,
    lap: &mut dyn FnMut(&str, f64),
) -> Result<Diagnosis, DiagnoseError> {
    let mut laps = Laps {
        hook: lap,
        since: std::time::Instant::now(),
    };
    let (events, skipped) = events::collect(data, catalog);
    let bumps = events.iter().filter(|e| e.is_bump).count();
    let crossings = events.len() - bumps;
    if events.len() < 8 {
        return Err(DiagnoseError::TooFewPasses { bumps, crossings });
    }
    let mut notes = Vec::new();
    if !skipped.is_empty() {
        notes.push(format!(
            "{} passes not usable (first: {})",
            skipped.len(),
            skipped[0]
        ));
    }
    let cc = CalibrateConfig {
        mc_runs: 8,
        bootstrap: 10,
        table_runs: 4,
        table_speeds_kmh: vec![30.0],
        seed: cfg.seed,
        ..CalibrateConfig::default()
    };
    let fitted;
    let calibration = match calibration {
        Some(c) => Some(c),
        None => match calibrate(data, catalog, &cc) {
            Ok(c) => {
                fitted = c;
                Some(&fitted)
            }
            Err(e) => {
                notes.push(format!("calibration failed ({e}); Table 2 vehicle used"));
                None
            }
        },
    };
    let vehicle = calibration.map_or_else(Default::default, |c| c.vehicle_params.clone());
    // the calibration's panels, fitted on all of a crossing's passes with
    // this vehicle, are the level step's own full fits
    let panels: std::collections::BTreeMap<String, PanelFit> = calibration
        .iter()
        .flat_map(|c| &c.crossings)
        .filter_map(|(id, f)| Some((id.clone(), f.panel.clone()?)))
        .collect();
    laps.lap("prepare");
    let base = residuals::Base::run(&events, &ModelSpec::base(vehicle));
    let (resid, mut figures) = residuals::analyse(&events, &base);
    laps.lap("base_and_residuals");
    let latencies: Vec<(f64, [f64; 2])> = data
        .iter()
        .filter_map(|d| d.latency.map(|m| (m.latency_s, m.ci95_s)))
        .collect();
    let ctx = causes::Context {
        events: &events,
        base: &base,
        latency: crate::places::latency::pool(&latencies),
    };
    let cells = selection::cells(&events);
    let folds = selection::folds(&cells);
    let level_step = causes::LevelStepCause::fit(
        data,
        catalog,
        &events,
        &cells,
        &base.spec.vehicle,
        &panels,
        cfg.seed,
    );
    laps.lap("panels");
    let causes = causes::all_causes(level_step);
    let judged = judge::judge_all(&ctx, &causes, &folds, cfg, &mut *laps.hook);
    laps.restart();
    let (mut candidates, present) = judge::candidates(&judged, cfg, events.len());
    laps.lap("judge");
    let present = rank::rank(&ctx, &causes, &judged, &mut candidates, present, &folds);
    let ranking: Vec<CauseName> = present.iter().map(|(_, i)| candidates[*i].cause).collect();
    laps.lap("rank");
    let mut evidence = resid.evidence.clone();
    evidence.extend(judged.iter().flat_map(|j| j.evidence.iter().cloned()));
    let k = judge::in_play(&judged);
    let per_place = present
        .first()
        .map(|&(_, ci)| candidates[ci].per_place.clone())
        .unwrap_or_default();
    let (cause, parameter, model, gain, heldout_passes) = match present.first() {
        Some(&(_, ci)) => {
            candidates[ci].selected = true;
            let jd = &judged[ci];
            let j = jd.judgement.as_ref().ok_or(DiagnoseError::Internal {
                cause: candidates[ci].cause,
            })?;
            let input = refit::RefitInput {
                data,
                catalog,
                calibrate: &cc,
                events: &events,
            };
            let r = refit::refit_selected(
                &input,
                &ctx,
                causes[ci].as_ref(),
                ci,
                jd,
                candidates[ci].parameter.clone(),
                cfg,
            );
            candidates[ci].parameter = r.parameter.clone();
            evidence.extend(r.evidence);
            notes.extend(r.notes);
            let gain = gain::gains(&ctx, causes[ci].as_ref(), &jd.table, j, &r.model);
            evidence.push(format!(
                "{}: held-out error {:.1} % lower over {} passes at other places and speeds than the fit (Wilcoxon one-sided p = {:.2e} after Bonferroni ×{k})",
                jd.table.cause,
                100.0 * j.gain,
                j.pairs.len(),
                candidates[ci].significance.unwrap_or(1.0)
            ));
            figures.push(gain::gain_figure(&jd.table, j));
            laps.lap("refit");
            (
                Some(jd.table.cause),
                r.parameter,
                r.model,
                gain,
                j.pairs.len(),
            )
        }
        None => {
            evidence.push(format!(
                "no candidate lowers the held-out error significantly (α = {} Bonferroni-corrected) and by at least {:.0} %: the base model is kept",
                cfg.alpha,
                100.0 * cfg.min_gain
            ));
            let heldout = judged
                .iter()
                .filter_map(|x| x.judgement.as_ref().map(|j| j.pairs.len()))
                .max()
                .unwrap_or(0);
            let model = ModelSpec::base(base.spec.vehicle.clone());
            (None, None, model, Vec::new(), heldout)
        }
    };
    Ok(Diagnosis {
        cause,
        parameter,
        per_place,
        evidence,
        candidates,
        gain,
        heldout_passes,
        ranking,
        figures,
        notes,
        model,
        residuals: resid,
    })
}
