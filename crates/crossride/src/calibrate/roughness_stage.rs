//! The roughness stage: k per severity class and per crossing from the
//! crossing passes, with the vehicle the vehicle stage fitted
//! ([`roughness_stage`], inside [`super::calibration::calibrate`]) or with a
//! given calibration's vehicle on another day's passes ([`refit_roughness`]).
//! Both run the same steps: each crossing's panel (its level steps) fitted
//! and put into the crossing's model ([`modelled_passes`]), window moments
//! simulated per pass with it, k matched by likelihood over the passes with
//! a bootstrap interval. k is the roughness alone: the steps are the
//! panel's.

use super::extended::is_linear;
use super::inputs::{collect_inputs, CaptureData, Inputs};
use super::montecarlo::McError;
use super::panel_fit::{fit_panel_spectrum, PanelFit, PANEL_BOOTSTRAP};
pub use super::record::CrossingFit;
use super::record::{CalibrateConfig, Calibration};
use super::roughness::{
    fit_k, measured_stat, pass_moments_ext, severity_of_k, CrossingPass, KFit, PassMoments,
};
use super::surface_k::{fit_surface_k, KMethod, SurfaceSpectrum};
use crate::places::{Catalog, Severity};
use crate::road::iso8608::IsoClass;
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use std::collections::BTreeMap;

/// A crossing pass with its crossing's rating.
pub type Rated = (CrossingPass, Option<Severity>);

/// The crossing passes of `inp` with each crossing's panel fitted
/// ([`fit_panels`]) and put into its model, and the matching statistic
/// measured over the window (the passes whose window the record does not
/// hold are left out), with the panels and the residual spectra by
/// crossing id.
pub fn modelled_passes(
    inp: &Inputs,
    params: &QuarterCarParams,
    seed: u64,
) -> (
    Vec<Rated>,
    BTreeMap<String, PanelFit>,
    BTreeMap<String, SurfaceSpectrum>,
) {
    let mut panels = BTreeMap::new();
    let mut spectra = BTreeMap::new();
    for (id, (p, s)) in fit_panels(inp, params, seed) {
        panels.insert(id.clone(), p);
        spectra.insert(id, s);
    }
    let mut rated = Vec::new();
    for ((c, sev), seg) in inp.crossings.iter().zip(&inp.segments) {
        let idx = |t: f64| ((t - seg.ts_s) * seg.fs_hz).round().max(0.0) as usize;
        let window = idx(seg.window_s.0)..idx(seg.window_s.1).min(seg.seat_mps2.len());
        if let Some(stat) = measured_stat(&seg.seat_mps2, seg.fs_hz, window) {
            let mut c = c.clone();
            if let Some(f) = panels.get(&c.place_id) {
                c.crossing = c.crossing.with_panel(f.facing(c.direction));
            }
            c.stat_mps2 = stat;
            rated.push((c, *sev));
        }
    }
    (rated, panels, spectra)
}

/// The panel of every crossing with passes in `inp`, fitted with the
/// vehicle `params` ([`fit_panel_spectrum`]), and the residual spectra of
/// its passes with it; the weights take the nominal k of the crossing's
/// rating (6 when unrated), which the fit is not sensitive to.
pub fn fit_panels(
    inp: &Inputs,
    params: &QuarterCarParams,
    seed: u64,
) -> BTreeMap<String, (PanelFit, SurfaceSpectrum)> {
    use rayon::prelude::*;
    let ids = inp.crossing_ids();
    ids.par_iter()
        .enumerate()
        .filter_map(|(i, id)| {
            let passes: Vec<_> = inp
                .crossings
                .iter()
                .zip(&inp.segments)
                .filter(|((c, _), _)| c.place_id == *id)
                .map(|((c, _), s)| (c, s))
                .collect();
            let k = nominal_k(inp.crossings.iter().find(|c| c.0.place_id == *id)?.1);
            let f = fit_panel_spectrum(&passes, params, k, seed + i as u64, PANEL_BOOTSTRAP)?;
            Some((id.to_string(), f))
        })
        .collect()
}

/// The k a panel fit weights its bins with: the middle of the crossing's
/// rating class (6 when unrated); the fit is not sensitive to it.
pub fn nominal_k(rating: Option<Severity>) -> f64 {
    match rating {
        Some(Severity::L) => 5.0,
        Some(Severity::M) | None => 6.0,
        Some(Severity::H) => 7.0,
    }
}

/// The model k is matched with: the extension's linear parts (k then
/// scales the response exactly; a nonlinear part has no such scaling and
/// is left out, the base model when there is nothing else).
pub fn k_model(ext: &Extension) -> Extension {
    if is_linear(ext) {
        ext.clone()
    } else {
        ext.linear_part()
    }
}

/// Runs, resamples and seed of the roughness stage.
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
        RefitConfig::from(&CalibrateConfig::default())
    }
}

impl From<&CalibrateConfig> for RefitConfig {
    fn from(c: &CalibrateConfig) -> Self {
        RefitConfig {
            mc_runs: c.mc_runs,
            bootstrap: c.bootstrap,
            seed: c.seed,
        }
    }
}

/// What the roughness stage found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RoughStage {
    /// k per class: the prior's, replaced by every class fitted here.
    pub classes: BTreeMap<Severity, KFit>,
    /// The classes without a usable pass here, L, M, H order.
    pub unfitted: Vec<Severity>,
    /// k per crossing with a usable pass, its severity estimated against
    /// `classes`.
    pub crossings: BTreeMap<String, CrossingFit>,
}

/// k per severity class and per crossing from `crossings` (statistics
/// already corrected), simulated with `params` and `k_model`. A class
/// without a pass keeps its `prior` k (if any) and is listed in
/// `unfitted`. A crossing's k is its surface's from `spectra` where they
/// hold a pass ([`fit_surface_k`]; None: an extended model, whose
/// transfer functions the spectra were not taken with), else the a_wz
/// match, which each crossing also keeps as its model's k.
///
/// # Errors
/// [`McError`] when a pass cannot be simulated.
pub fn roughness_stage(
    crossings: &[Rated],
    params: &QuarterCarParams,
    k_model: &Extension,
    cfg: &RefitConfig,
    prior: &BTreeMap<Severity, KFit>,
    spectra: Option<&BTreeMap<String, SurfaceSpectrum>>,
) -> Result<RoughStage, McError> {
    use rayon::prelude::*;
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
    let mut out = RoughStage {
        classes: prior.clone(),
        ..RoughStage::default()
    };
    for (i, s) in Severity::ALL.into_iter().enumerate() {
        match fit_k(
            &obs(&|c| c.1 == Some(s)),
            cfg.bootstrap,
            cfg.seed + 100 + i as u64,
        ) {
            Some(f) => {
                out.classes.insert(s, f);
            }
            None => out.unfitted.push(s),
        }
    }
    let fitted: Vec<(Severity, f64)> = out.classes.iter().map(|(s, f)| (*s, f.k)).collect();
    let mut ids: Vec<&str> = crossings.iter().map(|c| c.0.place_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    for (i, id) in ids.iter().enumerate() {
        let rated = crossings
            .iter()
            .find(|c| c.0.place_id == *id)
            .and_then(|c| c.1);
        let o = obs(&|c| c.0.place_id == *id);
        if let Some(f) = fit_k(&o, cfg.bootstrap, cfg.seed + 1000 + i as u64) {
            let surface = spectra
                .and_then(|m| m.get(*id))
                .and_then(|s| fit_surface_k(s, cfg.bootstrap, cfg.seed + 2000 + i as u64));
            let (k, ci95, k_method) = match &surface {
                Some(s) => (s.k, s.ci95, KMethod::Spectrum),
                None => (f.k, f.ci95, KMethod::Awz),
            };
            let sev = severity_of_k(k, &fitted);
            out.crossings.insert(
                id.to_string(),
                CrossingFit {
                    k,
                    ci95,
                    k_method,
                    k_awz: Some(f.k),
                    k_awz_ci95: Some(f.ci95),
                    iso_class: IsoClass::of_k(k).letter().to_string(),
                    agrees: rated.map(|c| c == sev),
                    severity: sev,
                    severity_catalog: rated,
                    passes: f.passes,
                    panel: None,
                },
            );
        }
    }
    Ok(out)
}

/// A given calibration's vehicle applied to this survey's crossing passes:
/// k per severity class and per crossing refitted the calibration's way
/// ([`roughness_stage`]). A class without a usable pass today keeps the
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
    let params = &cal.vehicle_params;
    let inp = collect_inputs(data, catalog, Some(&params.seat_model()));
    let (obs, panels, spectra) = modelled_passes(&inp, params, cfg.seed);
    let ext = cal.model.clone().unwrap_or(Extension::None);
    let base = ext == Extension::None;
    let mut rough = roughness_stage(
        &obs,
        params,
        &k_model(&ext),
        cfg,
        &cal.roughness,
        base.then_some(&spectra),
    )?;
    for (id, f) in rough.crossings.iter_mut() {
        f.panel = panels.get(id).cloned();
    }
    let mut out = cal.clone();
    for s in &rough.unfitted {
        out.not_fitted.push(format!(
            "survey: no usable pass over a crossing rated {} in the surveyed captures; {}",
            s.as_str(),
            if cal.roughness.contains_key(s) {
                "the calibration file's k is kept"
            } else {
                "not fitted"
            }
        ));
    }
    out.roughness = rough.classes;
    out.crossings = rough.crossings;
    out.not_fitted.push(
        "survey: k per class and per crossing refitted to the surveyed passes with this calibration's vehicle".into(),
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_is_matched_with_linear_extensions_only() {
        let tire = Extension::TireEnvelope {
            contact_length_m: 0.2,
        };
        assert_eq!(k_model(&tire), tire);
        assert_eq!(k_model(&Extension::None), Extension::None);
        let damper = Extension::DamperAsymmetry {
            rebound_to_compression: 3.0,
        };
        assert_eq!(k_model(&damper), Extension::None);
        assert_eq!(k_model(&damper.with(&tire)), tire);
    }

    #[test]
    fn without_passes_every_class_is_unfitted_and_the_prior_kept() {
        let prior: BTreeMap<Severity, KFit> = [(
            Severity::M,
            KFit {
                k: 6.1,
                ci95: [5.9, 6.3],
                k_int: 6,
                iso_class: "D".into(),
                gd_n0_m3: 1e-5,
                passes: 4,
            },
        )]
        .into();
        let r = roughness_stage(
            &[],
            &QuarterCarParams::default(),
            &Extension::None,
            &RefitConfig::default(),
            &prior,
            None,
        )
        .unwrap();
        assert_eq!(r.unfitted, Severity::ALL);
        assert_eq!(r.classes, prior);
        assert!(r.crossings.is_empty());
        let (rated, panels, spectra) =
            modelled_passes(&Inputs::default(), &QuarterCarParams::default(), 1);
        assert!(rated.is_empty() && panels.is_empty() && spectra.is_empty());
    }
}
