//! The whole calibration and its file, `calibration.json`.
//!
//! Main types: [`CalibrateConfig`] (what to fit and how many runs),
//! [`CaptureData`] (a capture with the passes the passes stage found in it),
//! [`Calibration`] (the result, serialised as `calibration.json`, read back
//! with [`Calibration::load`]) and [`CalibrateError`].
//!
//! [`calibrate`] runs the stages in order: bump passes → vehicle fit (fit
//! speeds) and validation (held-out speeds) ([`super::vehicle_stage`]);
//! crossing passes → window moments with the fitted vehicle → k per
//! severity and per crossing → severities ([`super::roughness_stage`]); the
//! discomfort table ([`super::table_stage`]). What it cannot fit (no bump
//! pass, one speed only, a severity without passes) it says in
//! `not_fitted`, and carries on with what it can.

pub use super::error::CalibrateError;
pub use super::inputs::{collect_inputs, passes_from_json, CaptureData, Inputs};
pub use super::record::{CalibrateConfig, Calibration, CaptureGps, GeometryNotes, FORMAT};
pub use super::roughness_stage::{CrossingFit, RefitConfig};
pub use super::vehicle_stage::{
    fit_vehicle_only, split_by_speed, BumpPassFigure, FitFigures, NotIdentifiable,
    IDENTIFIABLE_HALF_WIDTH, PROFILE_FACTORS, PROFILE_MAX_PASSES,
};

use super::roughness_stage::{k_model, modelled_passes, roughness_stage, RoughStage};
use super::table_stage::{table_geometry, table_stage};
use super::vehicle_stage::{start_for, vehicle_of};
use crate::places::Catalog;
use crate::vehicle::extended::Extension;
use std::collections::BTreeMap;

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
    let inp = collect_inputs(data, catalog, Some(&start_for(data, cfg).seat_model()));
    if inp.bumps.is_empty() && inp.crossings.is_empty() {
        return Err(CalibrateError::NothingUsable {
            bumps: 0,
            crossings: 0,
        });
    }
    let mut notes = Vec::new();
    let wk = crate::comfort::Weighting::wk();
    let band_hz = 2.0 * wk.f2_hz;
    for d in data
        .iter()
        .filter(|d| wk.band_limited_hz(d.capture.rate_hz()).is_some())
    {
        // measured on the bundled 4-minute day at 100 Hz (docs/passes.md):
        // k per severity within 0.11 of the 1000 Hz day's, but one
        // crossing 1.7 low and per-crossing intervals of zero width
        notes.push(format!(
            "{}: sampled at {} Hz, below the {band_hz} Hz Wk's band needs: Wk is realised up to Nyquist only, k per severity holds to about 0.1 but a crossing's own k and interval are not to be trusted",
            d.capture.source,
            d.capture.rate_hz()
        ));
    }
    let veh = vehicle_of(&inp, cfg, &mut notes)?;
    let (crossings, panels, spectra) = modelled_passes(&inp, &veh.params, cfg.seed);
    let rough = if crossings.is_empty() {
        notes.push("roughness: no usable crossing pass; no k fitted".into());
        RoughStage::default()
    } else {
        // A nonlinear extension has no exact k scaling: k is matched with the
        // base model then, and the note says so.
        let matched = k_model(&cfg.model);
        if matched != cfg.model {
            let left: Vec<&str> = cfg
                .model
                .parts()
                .iter()
                .filter(|x| !matched.parts().contains(x))
                .map(Extension::name)
                .collect();
            notes.push(format!(
                "roughness: k matched without the nonlinear {} (no exact k scaling); the table uses the whole model",
                left.join(" and ")
            ));
        }
        let rough = roughness_stage(
            &crossings,
            &veh.params,
            &matched,
            &RefitConfig::from(cfg),
            &BTreeMap::new(),
            (cfg.model == Extension::None).then_some(&spectra),
        )?;
        for s in &rough.unfitted {
            notes.push(format!(
                "roughness: no usable pass over a crossing rated {}; its k is not fitted (the table uses the paper's k)",
                s.as_str()
            ));
        }
        rough
    };
    let mut rough = rough;
    for (id, f) in rough.crossings.iter_mut() {
        f.panel = panels.get(id).cloned();
    }
    let geom = table_geometry(catalog, None);
    let table = table_stage(
        catalog,
        &rough.classes,
        &veh.params,
        &cfg.model,
        &cfg.table_speeds_kmh,
        cfg.table_runs,
        cfg.seed,
    )?;
    Ok(Calibration {
        format: FORMAT.into(),
        vehicle: veh.estimates,
        vehicle_params: veh.params,
        fit: veh.figures,
        roughness: rough.classes,
        crossings: rough.crossings,
        table: table.cells,
        geometry: GeometryNotes {
            groove_width_m: geom.groove_width_m,
            groove_depth_m: geom.groove_depth_m,
            bump_road_k: crate::road::geometry::BUMP_ROAD_K,
            bump_road_share: veh.road_share,
            table_grooves_m: table.grooves_m,
            approach: "the window is one periodic Eq. 6 profile of the window's length (Δn = 1/window) plus the catalogue's grooves plus the crossing's panel: its level against the road at each edge and where its edges are (not in the catalogue) are fitted per crossing from the passes at 25 km/h and faster in both directions, and go into the model; k (the roughness alone) is matched on a_wz with an extra 2 Hz high-pass on both sides, which removes the body and seat free response brought into the window".into(),
        },
        not_fitted: notes,
        model: (cfg.model != Extension::None).then(|| cfg.model.clone()),
        gps: data
            .iter()
            .filter_map(|d| {
                let m = d.latency?;
                Some(CaptureGps {
                    capture: d.capture.source.clone(),
                    latency_s: m.latency_s,
                    latency_ci95_s: m.ci95_s,
                    wander_sd_m: m.wander.sd_m,
                    wander_tau_s: m.wander.tau_s,
                })
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_usable_is_an_error_not_an_empty_calibration() {
        let cat = Catalog::parse(r#"{"type":"FeatureCollection","features":[]}"#, "e").unwrap();
        match calibrate(&[], &cat, &CalibrateConfig::default()) {
            Err(CalibrateError::NothingUsable {
                bumps: 0,
                crossings: 0,
            }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_file_of_another_format_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        std::fs::write(&p, "{\"format\": \"something else\"}").unwrap();
        let e = Calibration::load(p.to_str().unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("cal.json"), "{e}");
        let e = Calibration::load(dir.path().join("none.json").to_str().unwrap()).unwrap_err();
        assert!(e.to_string().contains("none.json"), "{e}");
    }
}
