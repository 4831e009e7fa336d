//! What a calibration is asked for ([`CalibrateConfig`]) and what it gives
//! ([`Calibration`], the content of `calibration.json`, written and read
//! back here). The stages take the one and fill the other; the whole
//! calibration runs in [`super::calibration::calibrate`].

use super::error::CalibrateError;
use super::roughness::KFit;
use super::surface_k::KMethod;
use super::table::TableCell;
use super::vehicle_fit::{FitConfig, ParamEstimate};
use crate::places::Severity;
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
    /// The quarter body M1, kg: the fit's scale (None: Table 2's 274; see
    /// `vehicle_fit::DEFAULT_FREE`).
    pub quarter_body_kg: Option<f64>,
    /// The car's curb weight, kg, over the captures' `curb_weight_kg`: the
    /// scale is then the quarter car (M1 + M2 = a quarter of it) and M_se
    /// keeps its share of it. `quarter_body_kg` comes first.
    pub curb_weight_kg: Option<f64>,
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
            quarter_body_kg: None,
            curb_weight_kg: None,
            mc_runs: 40,
            bootstrap: 200,
            table_runs: 50,
            table_speeds_kmh: vec![10.0, 20.0, 30.0, 40.0, 50.0],
            seed: 2021,
            model: Extension::None,
        }
    }
}

/// A calibration's settings as a front end's user gives them (the CLI's
/// `calibrate` options, the Python `calibrate` arguments): checked here
/// once, so every front end refuses the same things with the same words.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrateOptions {
    /// Free vehicle parameters, comma separated (`Kse,cse,K1,c1,K2,M2`).
    pub free: String,
    /// [`CalibrateConfig::quarter_body_kg`].
    pub quarter_body_kg: Option<f64>,
    /// [`CalibrateConfig::curb_weight_kg`].
    pub curb_weight_kg: Option<f64>,
    /// [`CalibrateConfig::mc_runs`].
    pub runs: usize,
    /// [`CalibrateConfig::bootstrap`].
    pub bootstrap: usize,
    /// [`CalibrateConfig::seed`].
    pub seed: u64,
}

impl CalibrateOptions {
    /// The configuration asked for (the model left at the base's).
    /// `spell` writes an option's name as the front end's user knows it
    /// (`quarter_body_kg` → `--quarter-body-kg`).
    ///
    /// # Errors
    /// A message naming the option: an unknown or empty free set, all
    /// eight free, a mass or weight out of range, fewer than 4 runs.
    pub fn config(&self, spell: impl Fn(&str) -> String) -> Result<CalibrateConfig, String> {
        use super::vehicle_fit::Param;
        let mut cfg = CalibrateConfig::default();
        let mut free = Vec::new();
        for name in self.free.split(',').filter(|s| !s.trim().is_empty()) {
            let p = Param::by_name(name).ok_or_else(|| {
                format!(
                    "{}: unknown parameter {name:?} (Kse,cse,K1,c1,K2,Mse,M1,M2)",
                    spell("free")
                )
            })?;
            if !free.contains(&p) {
                free.push(p);
            }
        }
        if free.is_empty() {
            return Err(format!("{}: at least one parameter", spell("free")));
        }
        if free.len() == 8 {
            return Err(format!(
                "{}: not all eight: scaling every mass, spring and damper by one factor changes no output, so one (M1, the quarter body) has to stay fixed",
                spell("free")
            ));
        }
        for (name, value, range, field) in [
            (
                "quarter_body_kg",
                self.quarter_body_kg,
                50.0..=2000.0,
                &mut cfg.quarter_body_kg,
            ),
            (
                "curb_weight_kg",
                self.curb_weight_kg,
                200.0..=8000.0,
                &mut cfg.curb_weight_kg,
            ),
        ] {
            if let Some(kg) = value {
                if !(kg.is_finite() && range.contains(&kg)) {
                    return Err(format!(
                        "{} {kg}: expected {}–{} kg",
                        spell(name),
                        range.start(),
                        range.end()
                    ));
                }
                *field = Some(kg);
            }
        }
        if self.quarter_body_kg.is_some() && self.curb_weight_kg.is_some() {
            return Err(format!(
                "{} and {}: one scale, not two",
                spell("quarter_body_kg"),
                spell("curb_weight_kg")
            ));
        }
        if self.runs < 4 {
            return Err(format!(
                "{} {} must be at least 4",
                spell("runs"),
                self.runs
            ));
        }
        cfg.fit.free = free;
        cfg.mc_runs = self.runs;
        cfg.bootstrap = self.bootstrap;
        cfg.seed = self.seed;
        Ok(cfg)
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
    /// Each capture's GPS latency and wander, as the passes stage
    /// estimated them (the windows the fit used rest on them); none for
    /// passes read from a file.
    #[serde(default)]
    pub gps: Vec<CaptureGps>,
}

/// One capture's GPS timing, as the passes stage estimated it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureGps {
    /// Capture source.
    pub capture: String,
    /// Output latency, s.
    pub latency_s: f64,
    /// Its 95 % interval, s.
    pub latency_ci95_s: [f64; 2],
    /// Position wander per axis, m.
    pub wander_sd_m: f64,
    /// Its time constant, s.
    pub wander_tau_s: f64,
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
    /// Masses set free that the passes could not tell from their start
    /// (Table 2's ratio to the quarter body, or the capture's driver), so
    /// held there and the rest refitted.
    #[serde(default)]
    pub held: Vec<String>,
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
    /// the 95 % profile interval); the residuals' Δχ² scaled to the
    /// parameter's whole variance, the road's share around the bumps in it.
    #[serde(default)]
    pub profile: Vec<[f64; 2]>,
}

/// One bump pass's a_wz, measured and predicted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BumpPassFigure {
    /// Place id and window start.
    pub label: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Measured a_wz, m/s² (`_mps2`).
    #[serde(rename = "awz_measured")]
    pub awz_measured_mps2: f64,
    /// Predicted a_wz, m/s² (`_mps2`).
    #[serde(rename = "awz_predicted")]
    pub awz_predicted_mps2: f64,
    /// Time shift refined on this pass, s.
    pub shift_s: f64,
    /// Held out of the fit?
    pub heldout: bool,
}

/// k of one crossing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossingFit {
    /// The surface's roughness k: maximum likelihood ([`KMethod`] says how).
    pub k: f64,
    /// 95 % bootstrap interval over passes.
    pub ci95: [f64; 2],
    /// How `k` was found (absent in files written before: `awz`).
    #[serde(default = "awz_method")]
    pub k_method: KMethod,
    /// The k at which the model rides this crossing as its passes were
    /// measured (matched on a_wz): the crossing's model curve and
    /// advisory use it. Absent in files written before: `k`'s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_awz: Option<f64>,
    /// 95 % interval of `k_awz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_awz_ci95: Option<[f64; 2]>,
    /// ISO 8608 class.
    pub iso_class: String,
    /// Estimated severity (nearest fitted class k).
    pub severity: Severity,
    /// The catalogue's rating, if rated.
    pub severity_catalog: Option<Severity>,
    /// Does the estimate agree with the rating?
    pub agrees: Option<bool>,
    /// Passes used.
    pub passes: usize,
    /// The panel's level steps, fitted from the passes (None: not enough
    /// passes at 25 km/h or faster).
    #[serde(default)]
    pub panel: Option<super::panel_fit::PanelFit>,
}

fn awz_method() -> KMethod {
    KMethod::Awz
}

impl CrossingFit {
    /// The k the crossing's model is simulated with: the a_wz match.
    pub fn model_k(&self) -> (f64, [f64; 2]) {
        match (self.k_awz, self.k_awz_ci95) {
            (Some(k), Some(ci)) => (k, ci),
            _ => (self.k, self.ci95),
        }
    }
}
