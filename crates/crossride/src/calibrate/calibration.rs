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
pub use super::roughness_stage::{CrossingFit, RefitConfig};
pub use super::vehicle_stage::{
    fit_vehicle_only, split_by_speed, BumpPassFigure, FitFigures, NotIdentifiable,
    IDENTIFIABLE_HALF_WIDTH, PROFILE_FACTORS, PROFILE_MAX_PASSES,
};

use super::roughness::KFit;
use super::roughness_stage::{corrected_passes, k_model, roughness_stage, RoughStage};
use super::table::TableCell;
use super::table_stage::{table_geometry, table_stage};
use super::vehicle_fit::{FitConfig, ParamEstimate};
use super::vehicle_stage::vehicle_of;
use crate::places::{Catalog, Severity};
use crate::stats::{finite, median};
use crate::vehicle::extended::Extension;
use crate::vehicle::QuarterCarParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Format tag of `calibration.json`.
pub const FORMAT: &str = "crossride calibration v1";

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
    let (crossings, mut steps_m) = corrected_passes(&inp, &veh.params);
    let rough = if crossings.is_empty() {
        notes.push("roughness: no usable crossing pass; no k fitted".into());
        RoughStage::default()
    } else {
        // A nonlinear extension has no exact k scaling: k is matched with the
        // base model then, and the note says so.
        if k_model(&cfg.model) != &cfg.model {
            notes.push(format!(
                "roughness: k matched with the base model (the {} extension is nonlinear); the table uses the extension",
                cfg.model.name()
            ));
        }
        let rough = roughness_stage(
            &crossings,
            &veh.params,
            k_model(&cfg.model),
            &RefitConfig::from(cfg),
            &BTreeMap::new(),
        )?;
        for s in &rough.unfitted {
            notes.push(format!(
                "roughness: no usable pass over a crossing rated {}; its k is not fitted (the table uses the paper's k)",
                s.as_str()
            ));
        }
        rough
    };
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
            bump_road_k: 3.0,
            bump_road_share: veh.road_share,
            approach_step_median_m: median(&mut steps_m).and_then(finite),
            table_grooves_m: table.grooves_m,
            approach: "the window is one periodic Eq. 6 profile of the window's length (Δn = 1/window) plus the catalogue's grooves; the level step between approach road and crossing surface (not in the catalogue) is fitted per pass and removed; k is matched on a_wz with an extra 2 Hz high-pass on both sides, which removes the body and seat free response brought into the window".into(),
        },
        not_fitted: notes,
        model: (cfg.model != Extension::None).then(|| cfg.model.clone()),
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
