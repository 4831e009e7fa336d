//! Per crossing: the measured a_wz by nominal speed, the calibrated model's
//! a_wz at 10–50 km/h with its spread and comfort classes, the speed
//! [`Advisory`], and the maintenance ranking ([`rank`]). The rules used are
//! stated in [`ADVISORY_RULE`] and [`PRIORITY_RULE`] and carried in the
//! report.

use super::record::{Advisory, CrossingReport, KSource, ModelPoint, PriorityEntry, SpeedGroup};
pub use super::record::{ADVISORY_RULE, PRIORITY_RULE};
use crate::calibrate::calibration::Calibration;
use crate::calibrate::extended::time_domain_values;
use crate::calibrate::montecarlo::{McError, PassConfig};
use crate::calibrate::roughness::{section, window_moments, Drive, Statistic};
use crate::comfort::classes::{iso_reactions, ComfortClass};
use crate::places::{Catalog, Direction, PassRecord, Place, PlaceKind, Severity};
use crate::road::geometry::{Crossing, Panel};
use crate::stats::summarize;
use crate::vehicle::extended::Extension;
use std::collections::BTreeMap;

/// The model speeds of every crossing, km/h (the paper's Tables 3 and 4).
pub const MODEL_SPEEDS_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];

/// Upper a_wz bound of "a little uncomfortable" (the paper's crisp class), m/s².
pub const A_LITTLE_MAX: f64 = 0.565;
/// Upper a_wz bound of "fairly uncomfortable" (the paper's crisp class), m/s².
pub const FAIRLY_MAX: f64 = 0.9;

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
        if let (Some(v), Some(a)) = (p.speed_kmh, p.awz_seat_mps2) {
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
                awz_mps2: awz,
                awz_mean_mps2: mean,
                comfort_class: ComfortClass::of(mean),
            }
        })
        .collect()
}

/// The highest speed up to which `awz` (m/s², at `speeds`, increasing, in
/// the unit the result is in) stays below `bound_mps2`, linearly
/// interpolated; `None` when `awz[0] >= bound_mps2`.
pub fn advisory_speed(speeds: &[f64], awz: &[f64], bound_mps2: f64) -> Option<f64> {
    // NaN counts as above the bound.
    let below = |a_mps2: f64| a_mps2 < bound_mps2;
    if !below(*awz.first()?) {
        return None;
    }
    for i in 0..awz.len().saturating_sub(1) {
        let (a, b) = (awz[i], awz[i + 1]);
        if !below(b) {
            let f = if b > a {
                (bound_mps2 - a) / (b - a)
            } else {
                0.0
            };
            return Some(speeds[i] + f * (speeds[i + 1] - speeds[i]));
        }
    }
    speeds.last().copied()
}

/// The model of crossing `c` at roughness `k` (dimensionless; and mean a_wz
/// at the ends of `ci`), driven with each of `panels` (the panel as each
/// direction meets it; none: flush) and averaged over them.
///
/// # Errors
/// [`McError`] when the section cannot be simulated.
pub fn model_curve(
    c: &Crossing,
    panels: &[Panel],
    k: f64,
    ci: Option<[f64; 2]>,
    cal: &Calibration,
    cfg: &ModelConfig,
) -> Result<Vec<ModelPoint>, McError> {
    let flush = [Panel::FLUSH];
    let panels = if panels.is_empty() {
        &flush[..]
    } else {
        panels
    };
    let mut out = Vec::new();
    for (i, &v) in MODEL_SPEEDS_KMH.iter().enumerate() {
        let n = panels.len() as f64;
        let (mut mean, mut sd, mut ends) = (0.0, 0.0, ci.map(|_| [0.0; 2]));
        for p in panels {
            let (m, s, e) =
                model_point(&c.with_panel(*p), k, ci, v, cfg.seed + i as u64, cal, cfg)?;
            mean += m / n;
            sd += s / n;
            if let (Some(acc), Some(e)) = (ends.as_mut(), e) {
                acc[0] += e[0] / n;
                acc[1] += e[1] / n;
            }
        }
        out.push(ModelPoint {
            speed_kmh: v,
            awz_mean_mps2: mean,
            awz_sd_mps2: sd,
            awz_mean_k_ci95_mps2: ends,
            awz_measured_mean_mps2: None,
            awz_advisory_mps2: mean,
            comfort_class: ComfortClass::of(mean),
            iso_reactions: iso_reactions(mean).iter().map(|s| s.to_string()).collect(),
        });
    }
    Ok(out)
}

/// Mean and SD of the model's a_wz over crossing `c` at `v_kmh`, and the
/// mean at the ends of `ci`.
fn model_point(
    c: &Crossing,
    k: f64,
    ci: Option<[f64; 2]>,
    v_kmh: f64,
    seed: u64,
    cal: &Calibration,
    cfg: &ModelConfig,
) -> Result<(f64, f64, Option<[f64; 2]>), McError> {
    let ext = cal.model.clone().unwrap_or(Extension::None);
    let pc = PassConfig {
        section: section(c, k),
        speed_mps: v_kmh / 3.6,
        fs_hz: 1000.0,
        params: cal.vehicle_params.clone(),
    };
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
    // Linear models: the roughness fit's runs (the window off a level
    // approach, k rescaled), of a_wz instead of its matching statistic;
    // nonlinear: the time route per k.
    let drive = Drive {
        crossing: c,
        speed_mps: pc.speed_mps,
        params: &pc.params,
        ext: &ext,
        fs_hz: pc.fs_hz,
    };
    let (s, ends) = match window_moments(&drive, Statistic::Awz, cfg.runs, seed) {
        Ok(m) => (
            summarize(&m.awz_at(k).collect::<Vec<_>>()),
            ci.map(|[lo, hi]| [m.mean_sd(lo).0, m.mean_sd(hi).0]),
        ),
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
    Ok((s.mean, s.sd, ends))
}

/// The k a crossing's model is simulated with: its own a_wz match (see
/// [`crate::calibrate::roughness_stage::CrossingFit::model_k`]), else its
/// rated class's, else none.
fn k_of(
    id: &str,
    rated: Option<Severity>,
    cal: Option<&Calibration>,
) -> (Option<f64>, Option<[f64; 2]>, KSource) {
    let Some(cal) = cal else {
        return (None, None, KSource::None);
    };
    if let Some(f) = cal.crossings.get(id) {
        let (k, ci) = f.model_k();
        return (Some(k), Some(ci), KSource::Crossing);
    }
    match rated.and_then(|r| cal.roughness.get(&r)) {
        Some(f) => (Some(f.k), Some(f.ci95), KSource::SeverityClass),
        None => (None, None, KSource::None),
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
    let rated = c.severity;
    let mine = || passes.iter().filter(|p| p.place_id == place.id);
    let groups = speed_groups(passes, &place.id);
    let mut notes = Vec::new();
    let fit = cal.and_then(|c| c.crossings.get(&place.id));
    let (k, k_ci, src) = k_of(&place.id, rated, cal);
    if src == KSource::SeverityClass {
        notes.push(format!(
            "no k fitted to this crossing's own passes: its rated class's k ({}) is used",
            rated.map_or("?", Severity::as_str)
        ));
    }
    let panel = fit.and_then(|f| f.panel.clone());
    let panels: Vec<Panel> = panel
        .iter()
        .flat_map(|f| [f.facing(Direction::Forward), f.facing(Direction::Backward)])
        .collect();
    let geom = Crossing::from(c);
    let mut step_share = None;
    let mut model = match (k, cal) {
        (Some(k), Some(cal)) => match model_curve(&geom, &panels, k, k_ci, cal, cfg) {
            Ok(m) => {
                // the maintenance reading: the model at 30 km/h without the
                // steps against with them
                let at30 = MODEL_SPEEDS_KMH.iter().position(|&v| v == 30.0);
                if let (Some(i), false) = (at30, panels.is_empty()) {
                    let seed = cfg.seed + i as u64;
                    if let Ok((flush, _, _)) = model_point(&geom, k, None, 30.0, seed, cal, cfg) {
                        let with = m[i].awz_mean_mps2;
                        step_share = (with > 0.0).then(|| (1.0 - flush / with).max(0.0));
                    }
                }
                m
            }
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
    // the measured passes are shown against the model, not mixed into it
    for m in &mut model {
        m.awz_measured_mean_mps2 = groups
            .iter()
            .find(|g| g.nominal_kmh == m.speed_kmh)
            .map(|g| g.awz_mean_mps2);
        m.awz_advisory_mps2 = m.awz_mean_mps2;
    }
    let speeds: Vec<f64> = model.iter().map(|m| m.speed_kmh).collect();
    let means: Vec<f64> = model.iter().map(|m| m.awz_mean_mps2).collect();
    let design: Vec<f64> = model.iter().map(|m| m.awz_advisory_mps2).collect();
    let advisory = |curve: &[f64]| Advisory {
        a_little_uncomfortable_kmh: advisory_speed(&speeds, curve, A_LITTLE_MAX),
        fairly_uncomfortable_kmh: advisory_speed(&speeds, curve, FAIRLY_MAX),
    };
    Some(CrossingReport {
        id: place.id.clone(),
        name: place.name.clone(),
        tracks: c.tracks,
        lon_deg: place.lon_deg,
        lat_deg: place.lat_deg,
        estimated_severity: fit.map(|f| f.severity),
        severity_agrees: fit.and_then(|f| f.agrees),
        rated_severity: rated,
        // the surface's k where the crossing has its own; the model's
        // beside it
        k: fit.map(|f| f.k).or(k),
        k_ci95: fit.map(|f| f.ci95).or(k_ci),
        k_method: fit.map(|f| f.k_method),
        k_model: k,
        k_source: src,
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
        panel,
        step_share_30_kmh: step_share,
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
    progress: &mut dyn FnMut(&str),
) -> Vec<CrossingReport> {
    catalog
        .places
        .iter()
        .filter_map(|p| {
            // Bumps have no report and are not counted.
            let r = crossing_report(p, passes, cal, cfg)?;
            progress(&p.id);
            Some(r)
        })
        .collect()
}

fn awz_at(c: &CrossingReport, speed_kmh: f64) -> Option<f64> {
    c.model
        .iter()
        .find(|m| m.speed_kmh == speed_kmh)
        .map(|m| m.awz_advisory_mps2)
}

fn max_measured(c: &CrossingReport) -> f64 {
    c.awz_by_speed
        .iter()
        .flat_map(|g| g.awz_mps2.iter().copied())
        .fold(0.0, f64::max)
}

/// Rank the crossings by [`PRIORITY_RULE`]; sets each `priority_rank`.
pub fn rank(crossings: &mut [CrossingReport]) -> Vec<PriorityEntry> {
    let key = |c: &CrossingReport| {
        let has = !c.model.is_empty();
        let a = &c.advisory_kmh;
        (
            !has,
            a.fairly_uncomfortable_kmh.unwrap_or(0.0),
            a.a_little_uncomfortable_kmh.unwrap_or(0.0),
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
                advisory_fairly_kmh: c.advisory_kmh.fairly_uncomfortable_kmh,
                advisory_a_little_kmh: c.advisory_kmh.a_little_uncomfortable_kmh,
                awz_at_30_kmh_mps2: awz_at(c, 30.0),
            }
        })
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
            k_method: None,
            k_model: None,
            k_source: KSource::None,
            iso_class: None,
            passes_used: 0,
            passes_rejected: 0,
            awz_by_speed: Vec::new(),
            model: a30
                .map(|a| ModelPoint {
                    speed_kmh: 30.0,
                    awz_mean_mps2: a,
                    awz_sd_mps2: 0.0,
                    awz_mean_k_ci95_mps2: None,
                    awz_measured_mean_mps2: None,
                    awz_advisory_mps2: a,
                    comfort_class: None,
                    iso_reactions: Vec::new(),
                })
                .into_iter()
                .collect(),
            advisory_kmh: Advisory {
                a_little_uncomfortable_kmh: little,
                fairly_uncomfortable_kmh: fairly,
            },
            advisory_model_kmh: Advisory {
                a_little_uncomfortable_kmh: None,
                fairly_uncomfortable_kmh: None,
            },
            priority_rank: 0,
            panel: None,
            step_share_30_kmh: None,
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
