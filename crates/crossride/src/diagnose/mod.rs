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

/// One step of the forward selection: a cause added to the model before it
/// (the base model, then the base with the causes of the earlier steps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CauseStep {
    /// The cause.
    pub cause: CauseName,
    /// Its parameter, fitted on the vehicle refitted with it.
    pub parameter: Option<Parameter>,
    /// Relative fall of the held-out error against the model before it, on
    /// the cause's own metric (0.1 = 10 % lower).
    pub heldout_gain: f64,
    /// One-sided p-value of that gain, Bonferroni-corrected over the
    /// candidates in play at its step.
    pub significance: f64,
    /// Candidates in play at its step (the correction's factor).
    pub in_play: usize,
    /// Held-out passes it was judged on.
    pub heldout_passes: usize,
    /// Its gains against the model before it, in the metrics of [`Gain`].
    pub gain: Vec<Gain>,
    /// Its parameter place by place (`level_step`), empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_place: Vec<PlaceStep>,
}

/// A cause the forward selection added and the backward check took out
/// again: the causes added after it explain what it had.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroppedCause {
    /// The cause.
    pub cause: CauseName,
    /// Its parameter when it was added.
    pub parameter: Option<Parameter>,
    /// Its held-out gain and p against the final model without it.
    pub reason: String,
}

/// What the first step (every cause against the base model) leaves for
/// the output.
#[derive(Default)]
struct First {
    candidates: Vec<CandidateResult>,
    ranking: Vec<CauseName>,
    /// The selected cause's held-out (event, fold column) pairs.
    heldout: Vec<(usize, usize)>,
    /// The most held-out passes any candidate was judged on.
    most_heldout: usize,
}

/// The whole diagnosis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// The first cause the forward selection added (`"none"` in JSON when
    /// there is none): the strongest against the base model.
    #[serde(with = "cause_or_none")]
    pub cause: Option<CauseName>,
    /// The selected cause's parameter (null for `none`).
    pub parameter: Option<Parameter>,
    /// The selected cause's parameter place by place, when it is a
    /// place's own (`level_step`); empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_place: Vec<PlaceStep>,
    /// Every cause the forward selection kept, in the order added, each
    /// with its gain against the model before it (the first is `cause`).
    #[serde(default)]
    pub causes: Vec<CauseStep>,
    /// Causes added and then dropped by the backward check.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropped: Vec<DroppedCause>,
    /// The evidence, as sentences with figures.
    pub evidence: Vec<String>,
    /// Every candidate tried against the base model (the first step).
    pub candidates: Vec<CandidateResult>,
    /// Gains on the held-out passes (empty for `none`): of the one cause
    /// against the base model; with several, of the final model against
    /// the base model on the first step's held-out passes (the parameters
    /// fitted on all passes).
    pub gain: Vec<Gain>,
    /// Number of held-out passes the selection was judged on.
    pub heldout_passes: usize,
    /// Causes judged present against the base model, strongest first (the
    /// first is `cause`).
    pub ranking: Vec<CauseName>,
    /// Residual plots (rendered to SVG by [`crate::figure`]).
    pub figures: Vec<Figure>,
    /// What could not be done, and why.
    pub notes: Vec<String>,
    /// The selected model, every kept cause's extension combined (the base
    /// model for `none`), ready to simulate (`calibrate --model`).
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
    let paneled = level_step.with_panels(&events);
    let causes = causes::all_causes(level_step);
    let input = |events| refit::RefitInput {
        data,
        catalog,
        calibrate: &cc,
        events,
    };
    // Forward selection: judge the causes in play against the model built
    // so far, add the strongest present one (its vehicle refitted), judge
    // the rest against that, until none earns its place.
    let mut in_play: Vec<usize> = (0..causes.len()).collect();
    let mut current = ModelSpec::base(base.spec.vehicle.clone());
    let mut baked = false;
    let mut steps: Vec<CauseStep> = Vec::new();
    let mut first: Option<First> = None;
    let mut evidence = resid.evidence.clone();
    let mut base_k: Option<residuals::Base> = None;
    // a step added changes the model (and with a level step the events):
    // run it again then, not after a cause refused at its refit
    let mut model_changed = false;
    loop {
        let evs: &[events::Event] = if baked { &paneled } else { &events };
        if std::mem::take(&mut model_changed) {
            base_k = Some(residuals::Base::run(evs, &current));
            laps.lap(&format!("step {} model", steps.len() + 1));
        }
        let base_now = base_k.as_ref().unwrap_or(&base);
        let ctx = causes::Context {
            events: evs,
            base: base_now,
            latency: ctx.latency,
        };
        let active: Vec<&dyn causes::Cause> = in_play.iter().map(|&i| causes[i].as_ref()).collect();
        let judged = judge::judge_all(&ctx, &active, &folds, cfg, &mut *laps.hook);
        laps.restart();
        let (cands, present) = judge::candidates(&judged, cfg, evs.len());
        let mut cands = cands;
        let present = rank::rank(&ctx, &active, &judged, &mut cands, present, &folds);
        let k_in_play = judge::in_play(&judged);
        laps.lap(if steps.is_empty() {
            "judge"
        } else {
            "judge again"
        });
        if first.is_none() {
            evidence.extend(judged.iter().flat_map(|j| j.evidence.iter().cloned()));
            first = Some(First {
                candidates: cands.clone(),
                ranking: present.iter().map(|(_, i)| cands[*i].cause).collect(),
                heldout: Vec::new(),
                most_heldout: judged
                    .iter()
                    .filter_map(|x| x.judgement.as_ref().map(|j| j.pairs.len()))
                    .max()
                    .unwrap_or(0),
            });
        }
        let Some(&(_, k)) = present.first() else {
            if !steps.is_empty() {
                evidence.push(format!(
                    "against the model with {}: no other cause earns its place ({})",
                    names(&steps),
                    cands
                        .iter()
                        .map(|c| format!(
                            "{} gain {} p {}",
                            c.cause,
                            c.heldout_gain
                                .map_or("-".into(), |g| format!("{:.1} %", 100.0 * g)),
                            c.significance.map_or("-".into(), |p| format!("{p:.2e}"))
                        ))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            break;
        };
        let jd = &judged[k];
        let j = jd.judgement.as_ref().ok_or(DiagnoseError::Internal {
            cause: cands[k].cause,
        })?;
        let r = refit::refit_selected(
            &input(evs),
            &ctx,
            active[k],
            jd,
            cands[k].parameter.clone(),
            cfg,
        );
        evidence.extend(r.evidence);
        notes.extend(r.notes);
        // fitted again on the vehicle refitted with it, the parameter must
        // still matter (a lift-off's static deflection fell from 16 to
        // 11 mm against the vehicle's 23 beside a rear axle on a day
        // without one), else the cause is not added and leaves play
        if let Some(Err(why)) = r.parameter.as_ref().map(|p| active[k].material(&ctx, p)) {
            let against = if steps.is_empty() {
                "the base model".to_string()
            } else {
                format!("the model with {}", names(&steps))
            };
            evidence.push(format!(
                "{}: present against {against}, but on the vehicle refitted with it {why}: not added",
                jd.table.cause
            ));
            in_play.remove(k);
            if in_play.is_empty() {
                break;
            }
            continue;
        }
        let on = ModelSpec {
            vehicle: r.model.vehicle.clone(),
            extension: current.extension.clone(),
        };
        let gain = gain::gains(&ctx, active[k], &jd.table, j, &on);
        let against = if steps.is_empty() {
            "the base model".to_string()
        } else {
            format!("the model with {}", names(&steps))
        };
        evidence.push(format!(
            "{}: held-out error {:.1} % lower than {against} over {} passes at other places and speeds than the fit (Wilcoxon one-sided p = {:.2e} after Bonferroni ×{k_in_play})",
            jd.table.cause,
            100.0 * j.gain,
            j.pairs.len(),
            cands[k].significance.unwrap_or(1.0)
        ));
        let mut fig = gain::gain_figure(&jd.table, j);
        if !steps.is_empty() {
            fig.id = format!("{}_step{}", fig.id, steps.len() + 1);
        }
        figures.push(fig);
        if let Some(f) = first.as_mut().filter(|_| steps.is_empty()) {
            f.heldout = j
                .heldout
                .iter()
                .copied()
                .zip(j.columns.iter().copied())
                .collect();
        }
        steps.push(CauseStep {
            cause: jd.table.cause,
            parameter: r.parameter,
            heldout_gain: j.gain,
            significance: cands[k].significance.unwrap_or(1.0),
            in_play: k_in_play,
            heldout_passes: j.pairs.len(),
            gain,
            per_place: cands[k].per_place.clone(),
        });
        baked |= jd.table.cause == CauseName::LevelStep;
        current = r.model;
        model_changed = true;
        let n = steps.len() - 1;
        refit_earlier(
            evs,
            &causes,
            &mut steps[..n],
            &mut current,
            cfg,
            ctx.latency,
            &mut evidence,
        );
        in_play.remove(k);
        laps.lap(&format!("step {} refit", steps.len()));
        if in_play.is_empty() {
            break;
        }
    }
    let evs: &[events::Event] = if baked { &paneled } else { &events };
    let dropped = backward(
        &input(evs),
        &causes,
        &mut steps,
        &mut current,
        &folds,
        cfg,
        ctx.latency,
    );
    if !dropped.is_empty() {
        laps.lap("backward");
    }
    let First {
        mut candidates,
        ranking,
        heldout: first_heldout,
        most_heldout,
    } = first.unwrap_or_default();
    for c in candidates.iter_mut() {
        if let Some(s) = steps.iter().find(|s| s.cause == c.cause) {
            c.selected = true;
            c.parameter = s.parameter.clone();
        }
    }
    for d in &dropped {
        evidence.push(format!("{}: dropped, {}", d.cause, d.reason));
    }
    let (cause, parameter, per_place, model, gain, heldout_passes) = match steps.first() {
        Some(s1) => {
            let gain = if steps.len() == 1 && dropped.is_empty() {
                s1.gain.clone()
            } else {
                total_gain(&ctx, evs, &first_heldout, &steps, &current)
            };
            (
                Some(s1.cause),
                s1.parameter.clone(),
                s1.per_place.clone(),
                current.clone(),
                gain,
                s1.heldout_passes,
            )
        }
        None => {
            evidence.push(format!(
                "no candidate lowers the held-out error significantly (α = {} Bonferroni-corrected) and by at least {:.0} %: the base model is kept",
                cfg.alpha,
                100.0 * cfg.min_gain
            ));
            let model = ModelSpec::base(base.spec.vehicle.clone());
            (None, None, Vec::new(), model, Vec::new(), most_heldout)
        }
    };
    Ok(Diagnosis {
        cause,
        parameter,
        per_place,
        causes: steps,
        dropped,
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

/// The steps' causes, as a reader names them (`wheelbase + tire_envelope`).
fn names(steps: &[CauseStep]) -> String {
    steps
        .iter()
        .map(|s| s.cause.as_str())
        .collect::<Vec<_>>()
        .join(" + ")
}

/// Every earlier vehicle cause's parameter fitted again on the model with
/// the causes added after it (the model without that cause, the vehicle as
/// refitted): a cause fitted alone absorbs part of the ones not yet in the
/// model (an enveloping tyre's footprint lengthens where a rear axle is
/// left out). The vehicle is not refitted for the new values. The latency
/// is the passes stage's and a panel's step the calibration's: neither is
/// fitted here.
fn refit_earlier(
    events: &[events::Event],
    causes: &[Box<dyn causes::Cause>],
    steps: &mut [CauseStep],
    current: &mut ModelSpec,
    cfg: &DiagnoseConfig,
    latency: Option<(f64, [f64; 2])>,
    evidence: &mut Vec<String>,
) {
    for s in steps.iter_mut() {
        if matches!(s.cause, CauseName::GpsLatency | CauseName::LevelStep) {
            continue;
        }
        let (Some(cause), Some(part)) = (
            causes.iter().find(|c| c.name() == s.cause),
            current
                .extension
                .parts()
                .iter()
                .find(|p| p.name() == s.cause.as_str())
                .cloned(),
        ) else {
            continue;
        };
        let without = ModelSpec {
            vehicle: current.vehicle.clone(),
            extension: current.extension.without(s.cause.as_str()),
        };
        let base = residuals::Base::run(events, &without);
        let ctx = causes::Context {
            events,
            base: &base,
            latency,
        };
        let t = cause.table(&ctx);
        let seed = cfg.seed + judge::seed_offset(s.cause);
        let Some(p) = cause.parameter(&ctx, &t, cfg.bootstrap, seed) else {
            continue;
        };
        if let Some(old) = &s.parameter {
            evidence.push(format!(
                "{}: {} {:.3} [{:.3}, {:.3}] before the causes added after it, {:.3} [{:.3}, {:.3}] with them",
                s.cause, p.name, old.value, old.ci95[0], old.ci95[1], p.value, p.ci95[0], p.ci95[1]
            ));
        }
        current.extension = current.extension.with(&refit::with_value(&part, p.value));
        s.parameter = Some(p);
    }
}

/// The backward check: every vehicle cause but the last added, judged
/// against the final model without it, held-out as in the forward steps
/// (Bonferroni over the causes checked); one that no longer earns its
/// place is dropped from `steps` and `current`, and the vehicle refitted.
/// The latency's judgement does not depend on the vehicle model and a
/// panel's step is fitted per crossing: neither is checked.
fn backward(
    input: &refit::RefitInput,
    causes: &[Box<dyn causes::Cause>],
    steps: &mut Vec<CauseStep>,
    current: &mut ModelSpec,
    folds: &[(Vec<usize>, Vec<usize>)],
    cfg: &DiagnoseConfig,
    latency: Option<(f64, [f64; 2])>,
) -> Vec<DroppedCause> {
    let checked: Vec<usize> = (0..steps.len().saturating_sub(1))
        .filter(|&i| !matches!(steps[i].cause, CauseName::GpsLatency | CauseName::LevelStep))
        .collect();
    let mut dropped = Vec::new();
    for &i in checked.iter().rev() {
        let name = steps[i].cause;
        let Some(cause) = causes.iter().find(|c| c.name() == name) else {
            continue;
        };
        let without = ModelSpec {
            vehicle: current.vehicle.clone(),
            extension: current.extension.without(name.as_str()),
        };
        let base = residuals::Base::run(input.events, &without);
        let ctx = causes::Context {
            events: input.events,
            base: &base,
            latency,
        };
        let judged = judge::judge_all(&ctx, &[cause.as_ref()], folds, cfg, &mut |_, _| {});
        let (c, present) = judge::candidates(&judged, cfg, input.events.len());
        let p = c[0]
            .significance
            .map(|p| (p * checked.len() as f64).min(1.0));
        let keeps = !present.is_empty() && p.is_some_and(|p| p < cfg.alpha);
        if keeps {
            continue;
        }
        dropped.push(DroppedCause {
            cause: name,
            parameter: steps[i].parameter.clone(),
            reason: format!(
                "against the final model without it its held-out gain is {} (p = {} after Bonferroni ×{}): the causes added after it explain it",
                c[0].heldout_gain.map_or("none".into(), |g| format!("{:.1} %", 100.0 * g)),
                p.map_or("none".into(), |p| format!("{p:.2e}")),
                checked.len()
            ),
        });
        steps.remove(i);
        current.extension = without.extension;
    }
    if !dropped.is_empty() {
        if let Some(v) = refit::refit_vehicle(input, &current.vehicle, &current.extension) {
            current.vehicle = v;
        }
    }
    dropped
}

/// The final model's gains against the base model (of `ctx`) on the first
/// step's held-out passes, simulated over `events` (the panels in when the
/// level step is), and the latency's window error when it is a cause.
fn total_gain(
    ctx: &causes::Context,
    events: &[events::Event],
    heldout: &[(usize, usize)],
    steps: &[CauseStep],
    model: &ModelSpec,
) -> Vec<Gain> {
    let mut out = Vec::new();
    if steps.iter().any(|s| s.cause != CauseName::GpsLatency) {
        let sim = |i: usize, _: usize| events[i].simulate(model);
        out = gain::model_gains(ctx, heldout, &sim);
    }
    if let Some(s) = steps.iter().find(|s| s.cause == CauseName::GpsLatency) {
        out.extend(s.gain.iter().cloned());
    }
    out
}
