//! Residual analysis of the base model: what it gets wrong, where.
//!
//! Main types: [`Base`] (the base model run on every event, shift refined)
//! and [`ResidualReport`] (per-event rows, structure figures, evidence).
//! Structure looked for, each as a number: residual NRMSE and a_wz error by
//! speed and kind/severity (bias growing with speed); correlation of the
//! residual with the model's own response delayed by τ (a second axle
//! leaves the response again `L/v` later: the peak lag per speed group and
//! `L = v·τ`); the energy ratio measured/simulated at the rail hits (short
//! features: a point contact over-predicts them); the residual's
//! correlation with the sign of the suspension velocity (up/down
//! asymmetry); the measured/simulated peak ratio at low and high amplitude
//! (loss of linearity).

use super::events::{Event, Score, Sim, SHIFT_SEARCH, WIDE_SEARCH_S};
use super::selection::speed_groups;
use crate::figure::{Figure, Series, Style};
use crate::places::Severity;
use crate::vehicle::extended::ModelSpec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The base model on every event.
#[derive(Clone, Debug)]
pub struct Base {
    /// The base model.
    pub spec: ModelSpec,
    /// Its simulation per event (None: could not simulate).
    pub sims: Vec<Option<Sim>>,
    /// Refined shift per event, samples (positive: the model is delayed).
    pub shifts: Vec<i64>,
    /// Score per event.
    pub scores: Vec<Option<Score>>,
}

impl Base {
    /// Run `spec` on every event.
    pub fn run(events: &[Event], spec: &ModelSpec) -> Base {
        let per: Vec<(Option<Sim>, i64, Option<Score>)> = events
            .par_iter()
            .map(|e| match e.simulate(spec) {
                Some(s) => {
                    // A pass the passes stage could not align gets a wide
                    // search with the base model's own response.
                    let sh = if e.aligned {
                        e.best_shift(&s, 0, SHIFT_SEARCH)
                    } else {
                        e.best_shift_coarse(&s, (WIDE_SEARCH_S * e.fs_hz) as i64, 4)
                    };
                    let sc = e.score(&s, sh, true);
                    (Some(s), sh, Some(sc))
                }
                None => (None, 0, None),
            })
            .collect();
        let mut b = Base {
            spec: spec.clone(),
            sims: Vec::new(),
            shifts: Vec::new(),
            scores: Vec::new(),
        };
        for (s, sh, sc) in per {
            b.sims.push(s);
            b.shifts.push(sh);
            b.scores.push(sc);
        }
        b
    }
}

/// One event's residual figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRow {
    /// Place id and window start.
    pub label: String,
    /// `bump`, or the crossing's severity (`L`, `M`, `H`, `unrated`).
    pub kind: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// `forward` or `backward`.
    pub direction: String,
    /// Seat NRMSE over the range.
    pub seat_nrmse: f64,
    /// (simulated − measured) / measured seat a_wz over the range.
    pub awz_rel_error: f64,
}

/// The whole residual analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualReport {
    /// Per event.
    pub rows: Vec<EventRow>,
    /// Peak lag of the residual–response correlation per speed group:
    /// (mean speed km/h, lag s, correlation).
    pub lag_peaks: Vec<(f64, f64, f64)>,
    /// L = v·τ over the speed groups (mean, SD), m.
    pub lag_length_m: Option<(f64, f64)>,
    /// Measured / simulated floor energy at the rail hits (mean over crossing events).
    pub rail_hit_energy_ratio: Option<f64>,
    /// Same over the bump events' range.
    pub bump_energy_ratio: Option<f64>,
    /// Correlation of the floor residual with the sign of the suspension velocity (bumps).
    pub sign_correlation: Option<f64>,
    /// Measured / simulated floor peak, events below and above the median simulated peak.
    pub peak_ratio_low_high: Option<(f64, f64)>,
    /// Evidence sentences.
    pub evidence: Vec<String>,
}

fn kind_of(e: &Event) -> String {
    if e.is_bump {
        return "bump".into();
    }
    e.severity.map_or("unrated", Severity::as_str).into()
}

fn residual(e: &Event, s: &[f64], m: &[f64], shift: i64) -> Vec<f64> {
    let n = s.len() as i64;
    e.range
        .clone()
        .map(|i| m[i] - s[(i as i64 - shift).clamp(0, n - 1) as usize])
        .collect()
}

fn sim_in_range(e: &Event, s: &[f64], shift: i64, lag: i64) -> Vec<f64> {
    let n = s.len() as i64;
    e.range
        .clone()
        .map(|i| s[(i as i64 - shift - lag).clamp(0, n - 1) as usize])
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Correlation of the residual with the model's response delayed by each
/// lag (samples), floor channel.
fn lag_corr(e: &Event, sim: &Sim, shift: i64, lags: &[i64]) -> Vec<f64> {
    let r = residual(e, &sim.floor_mps2, &e.floor_mps2, shift);
    let rr = dot(&r, &r).max(1e-30);
    lags.iter()
        .map(|&l| {
            let s = sim_in_range(e, &sim.floor_mps2, shift, l);
            dot(&r, &s) / (rr * dot(&s, &s).max(1e-30)).sqrt()
        })
        .collect()
}

/// Analyse the base model's residuals.
pub fn analyse(events: &[Event], base: &Base) -> (ResidualReport, Vec<Figure>) {
    let ok: Vec<usize> = (0..events.len())
        .filter(|&i| base.scores[i].is_some())
        .collect();
    let rows: Vec<EventRow> = ok
        .iter()
        .map(|&i| {
            let e = &events[i];
            let sc = base.scores[i].unwrap_or(Score {
                primary: f64::NAN,
                seat_ssr: f64::NAN,
                seat_ssy: f64::NAN,
                awz_sim_mps2: None,
            });
            EventRow {
                label: e.label.clone(),
                kind: kind_of(e),
                speed_kmh: e.kmh(),
                direction: format!("{:?}", e.direction).to_lowercase(),
                seat_nrmse: (sc.seat_ssr / sc.seat_ssy).sqrt(),
                awz_rel_error: sc.awz_sim_mps2.unwrap_or(f64::NAN) / e.awz_measured_mps2 - 1.0,
            }
        })
        .collect();
    let mut rep = ResidualReport {
        rows,
        lag_peaks: Vec::new(),
        lag_length_m: None,
        rail_hit_energy_ratio: None,
        bump_energy_ratio: None,
        sign_correlation: None,
        peak_ratio_low_high: None,
        evidence: Vec::new(),
    };
    let mut figs = vec![nrmse_figure(&rep), awz_figure(&rep)];
    if let Some(f) = lag_analysis(events, base, &ok, &mut rep) {
        figs.push(f);
    }
    energy_and_shape(events, base, &ok, &mut rep);
    let crossings = events.iter().filter(|e| !e.is_bump).count();
    let weak = events.iter().filter(|e| !e.is_bump && !e.aligned).count();
    if crossings > 0 {
        rep.evidence.push(format!(
            "{weak} of {crossings} crossing passes could not be aligned on their rail hits by the passes stage (searched here ±{WIDE_SEARCH_S} s with the base model); {}",
            if 3 * weak > crossings {
                "the rail hits do not look like a point contact's"
            } else {
                "the rail hits look as a point contact predicts"
            }
        ));
    }
    bias_evidence(&mut rep);
    (rep, figs)
}

fn lag_analysis(
    events: &[Event],
    base: &Base,
    ok: &[usize],
    rep: &mut ResidualReport,
) -> Option<Figure> {
    let fs = events.first()?.fs_hz;
    // Lags of a second axle between LAG_MIN_M and LAG_MAX_M at 10 to 60 km/h.
    let lags: Vec<i64> = ((LAG_MIN_M / 16.7 * fs) as i64..=(LAG_MAX_M / 2.7 * fs) as i64)
        .step_by(2)
        .collect();
    let speeds: Vec<f64> = ok.iter().map(|&i| events[i].kmh()).collect();
    let groups = speed_groups(&speeds);
    let mut fig = Figure {
        id: "diagnose_residual_lag".into(),
        title: "Correlation of the floor residual with the model's response delayed by τ".into(),
        x_label: "lag τ (s)".into(),
        y_label: "correlation".into(),
        series: Vec::new(),
        zones: Vec::new(),
    };
    let colors = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
    ];
    let mut lengths = Vec::new();
    for (gi, g) in groups.iter().enumerate() {
        let idx: Vec<usize> = g.iter().map(|&k| ok[k]).collect();
        let curves: Vec<Vec<f64>> = idx
            .par_iter()
            .filter_map(|&i| {
                let s = base.sims[i].as_ref()?;
                Some(lag_corr(&events[i], s, base.shifts[i], &lags))
            })
            .collect();
        if curves.is_empty() {
            continue;
        }
        let mean: Vec<f64> = (0..lags.len())
            .map(|k| curves.iter().map(|c| c[k]).sum::<f64>() / curves.len() as f64)
            .collect();
        let v_kmh = idx.iter().map(|&i| events[i].kmh()).sum::<f64>() / idx.len() as f64;
        let (k, c) =
            mean.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |b, (k, &c)| if c > b.1 { (k, c) } else { b },
            );
        let tau = lags[k] as f64 / fs;
        rep.lag_peaks.push((v_kmh, tau, c));
        lengths.push(v_kmh / 3.6 * tau);
        fig.series.push(Series::new(
            &format!("{v_kmh:.0} km/h"),
            Style::Line,
            lags.iter().map(|&l| l as f64 / fs).collect(),
            mean,
            colors[gi % colors.len()],
        ));
    }
    if !lengths.is_empty() {
        let m = lengths.iter().sum::<f64>() / lengths.len() as f64;
        let sd = (lengths.iter().map(|l| (l - m).powi(2)).sum::<f64>()
            / (lengths.len().max(2) - 1) as f64)
            .sqrt();
        rep.lag_length_m = Some((m, sd));
        let peaks: Vec<String> = rep
            .lag_peaks
            .iter()
            .map(|(v, t, c)| format!("{t:.3} s at {v:.0} km/h (r = {c:.2})"))
            .collect();
        rep.evidence.push(format!(
            "residual–response correlation peaks at lag {}; v·τ = {m:.2} ± {sd:.2} m over the speed groups (a constant v·τ across speeds is what a second axle leaves)",
            peaks.join(", ")
        ));
    }
    Some(fig)
}

/// Shortest and longest axle distance the lag analysis looks for, m.
const LAG_MIN_M: f64 = 1.5;
/// See [`LAG_MIN_M`].
const LAG_MAX_M: f64 = 4.0;

fn energy_and_shape(events: &[Event], base: &Base, ok: &[usize], rep: &mut ResidualReport) {
    let mut rail = Vec::new();
    let mut bump = Vec::new();
    let mut sign = Vec::new();
    let mut peaks = Vec::new();
    for &i in ok {
        let (e, Some(s)) = (&events[i], base.sims[i].as_ref()) else {
            continue;
        };
        let sh = base.shifts[i];
        let sim = sim_in_range(e, &s.floor_mps2, sh, 0);
        let meas: Vec<f64> = e.range.clone().map(|k| e.floor_mps2[k]).collect();
        let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if e.is_bump {
            peaks.push((peak(&sim), peak(&meas)));
            bump.push(dot(&meas, &meas) / dot(&sim, &sim).max(1e-30));
            let defl = sim_in_range(e, &s.susp_defl_m, sh, 0);
            let r: Vec<f64> = meas.iter().zip(&sim).map(|(a, b)| a - b).collect();
            let sg: Vec<f64> = defl
                .windows(2)
                .map(|w| (w[1] - w[0]).signum())
                .chain(std::iter::once(0.0))
                .collect();
            let n = r.len() as f64;
            sign.push(dot(&r, &sg) / (dot(&r, &r) * n).sqrt().max(1e-30));
        } else {
            // Energy in short windows at the rail hits (the measured one
            // includes the random surface, which is not simulated).
            let hits: Vec<f64> = e
                .place
                .rails_m()
                .iter()
                .map(|x| e.t_window_s + x / e.speed_mps - e.t0_s)
                .collect();
            let near = |k: usize| {
                let t = k as f64 / e.fs_hz;
                hits.iter().any(|h| t > h - 0.03 && t < h + 0.08)
            };
            let (mut em, mut es, mut nh, mut bg, mut nb) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for k in e.range.clone() {
                let j = (k as i64 - sh).clamp(0, s.floor_mps2.len() as i64 - 1) as usize;
                if near(k) {
                    em += e.floor_mps2[k] * e.floor_mps2[k];
                    es += s.floor_mps2[j] * s.floor_mps2[j];
                    nh += 1.0;
                } else {
                    bg += e.floor_mps2[k] * e.floor_mps2[k];
                    nb += 1.0;
                }
            }
            let _ = (bg, nb, nh);
            if es > 0.0 {
                rail.push(em / es);
            }
        }
    }
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    rep.rail_hit_energy_ratio = mean(&rail);
    rep.bump_energy_ratio = mean(&bump);
    rep.sign_correlation = mean(&sign);
    if let (Some(r), Some(b)) = (rep.rail_hit_energy_ratio, rep.bump_energy_ratio) {
        rep.evidence.push(format!(
            "measured / simulated floor energy: {r:.2} at the rail hits ({} crossing passes; the measured includes the unsimulated random surface), {b:.2} over the bumps ({} passes); a point contact over-predicts short features when the first is well below the second",
            rail.len(),
            bump.len()
        ));
    }
    if let Some(c) = rep.sign_correlation {
        rep.evidence.push(format!(
            "floor residual vs the sign of the simulated suspension velocity on the bumps: correlation {c:.3} (asymmetric damping makes it depart from 0)"
        ));
    }
    if peaks.len() >= 4 {
        let mut sorted: Vec<f64> = peaks.iter().map(|p| p.0).collect();
        sorted.sort_by(f64::total_cmp);
        let med = sorted[sorted.len() / 2];
        let ratio = |hi: bool| {
            let v: Vec<f64> = peaks
                .iter()
                .filter(|p| (p.0 >= med) == hi && p.0 > 0.0)
                .map(|p| p.1 / p.0)
                .collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        };
        let (lo, hi) = (ratio(false), ratio(true));
        rep.peak_ratio_low_high = Some((lo, hi));
        rep.evidence.push(format!(
            "measured / simulated floor peak on the bumps: {lo:.3} below the median simulated peak ({med:.2} m/s²), {hi:.3} above it (a linear model keeps the ratio constant)"
        ));
    }
}

fn bias_evidence(rep: &mut ResidualReport) {
    for kind in ["bump", "L", "M", "H"] {
        let v: Vec<(f64, f64)> = rep
            .rows
            .iter()
            .filter(|r| r.kind == kind && r.awz_rel_error.is_finite())
            .map(|r| (r.speed_kmh, r.awz_rel_error))
            .collect();
        if v.len() < 3 {
            continue;
        }
        let speeds: Vec<f64> = v.iter().map(|p| p.0).collect();
        let parts: Vec<String> = speed_groups(&speeds)
            .iter()
            .map(|g| {
                let s = g.iter().map(|&k| v[k].0).sum::<f64>() / g.len() as f64;
                let e = g.iter().map(|&k| v[k].1).sum::<f64>() / g.len() as f64;
                format!("{:+.1} % at {s:.0} km/h", 100.0 * e)
            })
            .collect();
        let what = if kind == "bump" {
            "bumps".to_string()
        } else {
            format!("{kind} crossings (rail hits only: the random surface is not simulated)")
        };
        rep.evidence.push(format!(
            "a_wz error of the base model over the analysis range, {what}: {}",
            parts.join(", ")
        ));
    }
}

fn nrmse_figure(rep: &ResidualReport) -> Figure {
    per_kind_figure(
        rep,
        "diagnose_residual_nrmse",
        "Seat residual NRMSE of the base model per pass",
        "seat NRMSE",
        |r| r.seat_nrmse,
    )
}

fn awz_figure(rep: &ResidualReport) -> Figure {
    per_kind_figure(
        rep,
        "diagnose_awz_error",
        "a_wz error of the base model per pass (simulated / measured − 1)",
        "relative a_wz error",
        |r| r.awz_rel_error,
    )
}

/// One point series per kind of place (bump, severity L/M/H, unrated) of
/// `value` against pass speed.
fn per_kind_figure(
    rep: &ResidualReport,
    id: &str,
    title: &str,
    y_label: &str,
    value: fn(&EventRow) -> f64,
) -> Figure {
    let mut fig = Figure {
        id: id.into(),
        title: title.into(),
        x_label: "speed (km/h)".into(),
        y_label: y_label.into(),
        series: Vec::new(),
        zones: Vec::new(),
    };
    for (kind, color) in [
        ("bump", "#1f77b4"),
        ("L", "#2ca02c"),
        ("M", "#ff7f0e"),
        ("H", "#d62728"),
        ("unrated", "#7f7f7f"),
    ] {
        let pts: Vec<(f64, f64)> = rep
            .rows
            .iter()
            .filter(|r| r.kind == kind && value(r).is_finite())
            .map(|r| (r.speed_kmh, value(r)))
            .collect();
        if !pts.is_empty() {
            fig.series.push(Series::new(
                kind,
                Style::Points,
                pts.iter().map(|p| p.0).collect(),
                pts.iter().map(|p| p.1).collect(),
                color,
            ));
        }
    }
    fig
}
