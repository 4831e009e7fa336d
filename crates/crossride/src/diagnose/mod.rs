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
//! | [`causes`] | the [`causes::Cause`] trait and one type per candidate cause |
//! | [`selection`] | folds (other places and speeds), fit, bootstrap interval, Wilcoxon test |
//! | [`spectrum`] | the floor's spectrum on the approach road, where a footprint shows |

pub mod causes;
pub mod events;
pub mod residuals;
pub mod selection;
pub mod spectrum;

use crate::calibrate::calibration::{
    calibrate, fit_vehicle_only, CalibrateConfig, Calibration, CaptureData,
};
use crate::figure::Figure;
use crate::places::Catalog;
use crate::vehicle::extended::{Extension, ModelSpec};
pub use causes::CauseName;
use serde::{Deserialize, Serialize};

/// The causes the library knows, in the order they are tried.
pub const CAUSES: [&str; 5] = [
    CauseName::Wheelbase.as_str(),
    CauseName::TireEnvelope.as_str(),
    CauseName::GpsLatency.as_str(),
    CauseName::DamperAsymmetry.as_str(),
    CauseName::WheelLiftoff.as_str(),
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
    /// Residual plots (rendered to SVG by [`crate::figure`]).
    pub figures: Vec<Figure>,
    /// What could not be done, and why.
    pub notes: Vec<String>,
    /// The selected model (the base model for `none`), ready to simulate.
    pub model: ModelSpec,
    /// The base model's residual analysis.
    pub residuals: residuals::ResidualReport,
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
        cause: String,
    },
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
    let vehicle = match calibration {
        Some(c) => c.vehicle_params.clone(),
        None => match calibrate(data, catalog, &cc) {
            Ok(c) => c.vehicle_params,
            Err(e) => {
                notes.push(format!("calibration failed ({e}); Table 2 vehicle used"));
                crate::vehicle::QuarterCarParams::default()
            }
        },
    };
    let t_base = std::time::Instant::now();
    let base = residuals::Base::run(&events, &ModelSpec::base(vehicle));
    let (resid, mut figures) = residuals::analyse(&events, &base);
    if std::env::var_os("CROSSRIDE_DIAGNOSE_TIMING").is_some() {
        eprintln!(
            "diagnose: base and residuals {:.2} s",
            t_base.elapsed().as_secs_f64()
        );
    }
    let ctx = causes::Context {
        events: &events,
        base: &base,
    };
    let cells = selection::cells(&events);
    let folds = selection::folds(&cells);
    let mut judged = Vec::new();
    let mut extra_evidence = Vec::new();
    let timing = std::env::var_os("CROSSRIDE_DIAGNOSE_TIMING").is_some();
    let causes = causes::all_causes();
    for (ci, cause) in causes.iter().enumerate() {
        let t0 = std::time::Instant::now();
        let t = cause.table(&ctx);
        if timing {
            eprintln!(
                "diagnose: {} table {:.2} s",
                cause.name(),
                t0.elapsed().as_secs_f64()
            );
        }
        let j = selection::judge(&t, &folds);
        let par = cause.parameter(&ctx, &t, cfg.bootstrap, cfg.seed + ci as u64);
        let material = par.as_ref().map(|p| cause.material(p));
        extra_evidence.extend(cause.evidence(&t));
        judged.push((t, j, par, material));
    }
    let k = judged.iter().filter(|x| x.1.is_some()).count().max(1);
    let all: Vec<usize> = (0..events.len()).collect();
    let mut candidates = Vec::new();
    let mut present: Vec<(f64, usize)> = Vec::new();
    for (ci, (t, j, parameter, material)) in judged.iter().enumerate() {
        let full = selection::best_column(t, &all);
        let parameter = parameter.clone();
        let (gain, p, note) = match j {
            Some(j) => (
                Some(j.gain),
                Some((j.p_value * k as f64).min(1.0)),
                Some(format!(
                    "{} held-out passes; raw p {:.3e}, Bonferroni ×{k}",
                    j.pairs.len(),
                    j.p_value
                )),
            ),
            None => (None, None, Some("no held-out pass it applies to".into())),
        };
        let mut note = note;
        if let Some(Err(why)) = material {
            note = Some(format!("{}; {why}", note.unwrap_or_default()));
        }
        let sel = matches!((gain, p), (Some(g), Some(p)) if g >= cfg.min_gain && p < cfg.alpha)
            && full.is_some_and(|c| c != t.neutral)
            && matches!(material, Some(Ok(())));
        if sel {
            present.push((gain.unwrap_or(0.0), ci));
        }
        candidates.push(CandidateResult {
            cause: t.cause.as_str().into(),
            heldout_gain: gain,
            significance: p,
            selected: false,
            parameter,
            note,
        });
    }
    // Each cause is judged on its own metric (the footprint on spectra,
    // lift-off near the grooves, latency on window placement), so two
    // present causes are ranked on one: the held-out floor residual above
    // 20 Hz over the whole range, where all the vehicle causes act and a
    // rear axle's groove transients are in (gps_latency, which leaves the
    // vehicle alone, keeps its own gain). Ranked by their own gains,
    // lift-off outranked the true cause on wheelbase and tire-envelope
    // days; ranked near the front wheel's grooves only, on a wheelbase day.
    if present.len() > 1 {
        for (g, ci) in present.iter_mut() {
            let t = &judged[*ci].0;
            if t.cause != CauseName::GpsLatency {
                *g = hp_gain(&ctx, t, &folds);
                candidates[*ci].note = Some(format!(
                    "{}; ranked on the held-out floor residual above 20 Hz: {:.1} % lower",
                    candidates[*ci].note.clone().unwrap_or_default(),
                    100.0 * *g
                ));
            }
        }
    }
    present.sort_by(|a, b| b.0.total_cmp(&a.0));
    let ranking: Vec<String> = present
        .iter()
        .map(|(_, i)| candidates[*i].cause.clone())
        .collect();
    let mut evidence = resid.evidence.clone();
    evidence.extend(extra_evidence);
    let mut gain = Vec::new();
    let mut model = ModelSpec::base(base.spec.vehicle.clone());
    let heldout_passes;
    let (cause, parameter) = match present.first() {
        Some(&(_, ci)) => {
            candidates[ci].selected = true;
            let (t, j, _, _) = &judged[ci];
            let j = j.as_ref().ok_or_else(|| DiagnoseError::Internal {
                cause: candidates[ci].cause.clone(),
            })?;
            heldout_passes = j.pairs.len();
            let c = selection::best_column(t, &all).unwrap_or(t.neutral);
            let mut ext = t.columns[c].extension.clone();
            if let Some(p) = &candidates[ci].parameter {
                ext = with_value(&ext, p.value);
            }
            model.extension = ext;
            // The base vehicle was fitted without the cause and has
            // absorbed part of it: the extended model gets its own fit on
            // the same bump passes.
            // The parameter, fitted on that base vehicle, is then fitted
            // again on the refitted one, and the vehicle refitted with it.
            if t.cause != CauseName::GpsLatency {
                let refit = |ext: &Extension| {
                    let cc = CalibrateConfig {
                        model: ext.clone(),
                        ..cc.clone()
                    };
                    fit_vehicle_only(data, catalog, &cc)
                };
                let mut refitted = refit(&model.extension);
                if let Ok(v) = &refitted {
                    model.vehicle = v.clone();
                    let base = residuals::Base::run(&events, &ModelSpec::base(v.clone()));
                    let ctx2 = causes::Context {
                        events: &events,
                        base: &base,
                    };
                    let cause = &causes[ci];
                    let t2 = cause.table(&ctx2);
                    if let Some(p2) =
                        cause.parameter(&ctx2, &t2, cfg.bootstrap, cfg.seed + ci as u64)
                    {
                        if let Some(p1) = &candidates[ci].parameter {
                            evidence.push(format!(
                                "{}: {} {:.3} [{:.3}, {:.3}] on the base vehicle, {:.3} [{:.3}, {:.3}] on the vehicle refitted with it",
                                t.cause, p1.name, p1.value, p1.ci95[0], p1.ci95[1], p2.value, p2.ci95[0], p2.ci95[1]
                            ));
                        }
                        model.extension = with_value(&model.extension, p2.value);
                        candidates[ci].parameter = Some(p2);
                        refitted = refit(&model.extension);
                        if let Ok(v) = &refitted {
                            model.vehicle = v.clone();
                        }
                    }
                }
                if let Err(e) = refitted {
                    notes.push(format!(
                        "the vehicle could not be refitted with {} ({e}): the base vehicle is kept under it",
                        t.cause
                    ));
                }
            }
            gain = gains(&ctx, t, j, &model);
            evidence.push(format!(
                "{}: held-out error {:.1} % lower over {} passes at other places and speeds than the fit (Wilcoxon one-sided p = {:.2e} after Bonferroni ×{k})",
                t.cause,
                100.0 * j.gain,
                j.pairs.len(),
                candidates[ci].significance.unwrap_or(1.0)
            ));
            figures.push(gain_figure(t, j));
            (t.cause.to_string(), candidates[ci].parameter.clone())
        }
        None => {
            heldout_passes = judged
                .iter()
                .filter_map(|x| x.1.as_ref().map(|j| j.pairs.len()))
                .max()
                .unwrap_or(0);
            evidence.push(format!(
                "no candidate lowers the held-out error significantly (α = {} Bonferroni-corrected) and by at least {:.0} %: the base model is kept",
                cfg.alpha,
                100.0 * cfg.min_gain
            ));
            ("none".to_string(), None)
        }
    };
    Ok(Diagnosis {
        cause,
        parameter,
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

/// `ext` with its reported parameter set to `v` (other parameters kept).
fn with_value(ext: &Extension, v: f64) -> Extension {
    match ext.clone() {
        Extension::Wheelbase { rear_share, .. } => Extension::Wheelbase {
            wheelbase_m: v,
            rear_share,
        },
        Extension::TireEnvelope { .. } => Extension::TireEnvelope {
            contact_length_m: v,
        },
        Extension::GpsLatency { .. } => Extension::GpsLatency { latency_s: v },
        Extension::DamperAsymmetry { .. } => Extension::DamperAsymmetry {
            rebound_to_compression: v,
        },
        Extension::WheelLiftoff { .. } => Extension::WheelLiftoff {
            static_deflection_m: v,
        },
        Extension::None => Extension::None,
    }
}

/// Held-out gains of the selected cause: seat NRMSE and a_wz relative error
/// (model causes), window placement error (gps_latency).
fn gains(
    ctx: &causes::Context,
    t: &causes::CauseTable,
    j: &selection::Judgement,
    model: &ModelSpec,
) -> Vec<Gain> {
    let mk = |metric: &str, base: f64, ext: f64| Gain {
        metric: metric.into(),
        base,
        extended: ext,
        relative: (base - ext) / base,
    };
    if t.cause == CauseName::GpsLatency {
        let n = j.pairs.len().max(1) as f64;
        let b = (j.pairs.iter().map(|p| p.0).sum::<f64>() / n).sqrt();
        let e = (j.pairs.iter().map(|p| p.1).sum::<f64>() / n).sqrt();
        return vec![mk("window_start_rms_m", b, e)];
    }
    use rayon::prelude::*;
    let rows: Vec<GainRow> = j
        .heldout
        .par_iter()
        .zip(&j.columns)
        .filter_map(|(&i, &c)| {
            let e = &ctx.events[i];
            let bs = ctx.base.scores[i]?;
            let spec = t.columns[c].spec(&model.vehicle);
            let s = e.simulate(&spec)?;
            let sh = e.best_shift(&s, ctx.base.shifts[i], events::SHIFT_LOCAL);
            let es = e.score(&s, sh, true);
            let m = e.awz_measured;
            let relief = [
                e.relief_score(ctx.base.sims[i].as_ref()?, ctx.base.shifts[i]),
                e.relief_score(&s, sh),
            ];
            Some(GainRow {
                relief,
                bump: e.is_bump,
                ssr: [bs.seat_ssr, es.seat_ssr],
                ssy: bs.seat_ssy,
                awz: [(bs.awz_sim? - m).abs() / m, (es.awz_sim? - m).abs() / m],
                primary: [bs.primary, es.primary],
            })
        })
        .collect();
    let bumps: Vec<&GainRow> = rows.iter().filter(|r| r.bump).collect();
    let crossings: Vec<&GainRow> = rows.iter().filter(|r| !r.bump).collect();
    let mut out = Vec::new();
    // The plain names are over the bump passes (fully known relief) when
    // there are any, else over the crossing passes.
    let tags = if bumps.is_empty() {
        ["", ""]
    } else {
        ["", "_crossings"]
    };
    for (set, tag) in [(&bumps, tags[0]), (&crossings, tags[1])] {
        if set.is_empty() {
            continue;
        }
        let n = set.len() as f64;
        let awz = |k: usize| set.iter().map(|r| r.awz[k]).sum::<f64>() / n;
        let ssy: f64 = set.iter().map(|r| r.ssy).sum();
        let nrmse = |k: usize| (set.iter().map(|r| r.ssr[k]).sum::<f64>() / ssy).sqrt();
        out.push(mk(&format!("awz_relative_error{tag}"), awz(0), awz(1)));
        out.push(mk(&format!("seat_nrmse{tag}"), nrmse(0), nrmse(1)));
    }
    let prim = |k: usize| rows.iter().map(|r| r.primary[k]).sum::<f64>();
    out.push(mk("residual_energy", prim(0), prim(1)));
    let near: Vec<&GainRow> = rows
        .iter()
        .filter(|r| r.relief.iter().all(|v| v.is_finite()))
        .collect();
    if !near.is_empty() {
        let sum = |k: usize| near.iter().map(|r| r.relief[k]).sum::<f64>();
        out.push(mk("relief_residual", sum(0), sum(1)));
    }
    out
}

/// Held-out gain in [`events::Event::hp_score`] of the
/// cause of table `t`: each fold's column fitted on its training cell, on
/// every event of its test cell.
fn hp_gain(
    ctx: &causes::Context,
    t: &causes::CauseTable,
    folds: &[(Vec<usize>, Vec<usize>)],
) -> f64 {
    use rayon::prelude::*;
    let jobs: Vec<(usize, usize)> = folds
        .iter()
        .filter_map(|(train, test)| Some((selection::best_column(t, train)?, test)))
        .flat_map(|(c, test)| test.iter().map(move |&i| (i, c)))
        .collect();
    let (b, e) = jobs
        .par_iter()
        .filter_map(|&(i, c)| {
            let ev = &ctx.events[i];
            let base = ctx.base.sims[i].as_ref()?;
            let b = ev.hp_score(base, ctx.base.shifts[i]);
            let s = ev.simulate(&t.columns[c].spec(&ctx.base.spec.vehicle))?;
            let sh = ev.best_shift(&s, ctx.base.shifts[i], events::SHIFT_LOCAL);
            let e = ev.hp_score(&s, sh);
            (b.is_finite() && e.is_finite()).then_some((b, e))
        })
        .reduce(|| (0.0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1));
    if b > 0.0 {
        (b - e) / b
    } else {
        0.0
    }
}

/// One held-out event's figures, base `[0]` and extended `[1]`.
struct GainRow {
    /// [`events::Event::relief_score`], base and extended.
    relief: [f64; 2],
    bump: bool,
    ssr: [f64; 2],
    ssy: f64,
    awz: [f64; 2],
    primary: [f64; 2],
}

fn gain_figure(t: &causes::CauseTable, j: &selection::Judgement) -> Figure {
    use crate::figure::{Series, Style};
    let lim = j.pairs.iter().fold(0.0f64, |m, p| m.max(p.0).max(p.1));
    Figure {
        id: "diagnose_heldout_gain".into(),
        title: format!("Held-out error per pass: base vs {}", t.cause),
        x_label: "base model error".into(),
        y_label: "extended model error".into(),
        series: vec![
            Series::new(
                "held-out passes",
                Style::Points,
                j.pairs.iter().map(|p| p.0).collect(),
                j.pairs.iter().map(|p| p.1).collect(),
                "#1f77b4",
            ),
            Series::new(
                "no gain",
                Style::Line,
                vec![0.0, lim],
                vec![0.0, lim],
                "#7f7f7f",
            ),
        ],
        zones: Vec::new(),
    }
}
