//! The refit step: the selected cause's extension at its fitted value added
//! to the model built so far, and the vehicle fitted again with all of it. The base vehicle was fitted without the
//! cause and has absorbed part of it, so the extended model gets its own fit
//! on the same bump passes; the parameter, fitted on that base vehicle, is
//! then fitted again on the refitted one, and the vehicle refitted with it.

use super::causes::{Cause, Context};
use super::events::Event;
use super::judge::Judged;
use super::residuals::Base;
use super::selection;
use super::{CauseName, DiagnoseConfig, Parameter};
use crate::calibrate::calibration::{fit_vehicle_only, CalibrateConfig, CaptureData};
use crate::calibrate::vehicle_fit::Param;
use crate::places::Catalog;
use crate::vehicle::extended::{Extension, ModelSpec};
use crate::vehicle::QuarterCarParams;

/// The extended model and what the refit found.
pub struct Refitted {
    /// The selected model: the vehicle refitted with the extension.
    pub model: ModelSpec,
    /// The cause's parameter (fitted again on the refitted vehicle when it
    /// could be).
    pub parameter: Option<Parameter>,
    /// The parameter on both vehicles, when both exist.
    pub evidence: Vec<String>,
    /// A refit that failed.
    pub notes: Vec<String>,
}

/// What the refit works on.
pub struct RefitInput<'a> {
    /// The captures and passes (the bump passes are refitted).
    pub data: &'a [CaptureData<'a>],
    /// The catalogue.
    pub catalog: &'a Catalog,
    /// The calibration settings of the base vehicle's fit.
    pub calibrate: &'a CalibrateConfig,
    /// The events the causes are fitted on.
    pub events: &'a [Event],
}

/// Add the cause `cause` (judged as `jd`, its parameter `parameter`) to
/// the model of `ctx` (the base model, or the one built so far) and refit
/// the vehicle with the whole extended model.
pub fn refit_selected(
    input: &RefitInput,
    ctx: &Context,
    cause: &dyn Cause,
    jd: &Judged,
    parameter: Option<Parameter>,
    cfg: &DiagnoseConfig,
) -> Refitted {
    let t = &jd.table;
    let on = &ctx.base.spec;
    let all: Vec<usize> = (0..input.events.len()).collect();
    let c = selection::best_column(t, &all).unwrap_or(t.neutral);
    let mut added = t.columns[c].extension.clone();
    if let Some(p) = &parameter {
        added = with_value(&added, p.value);
    }
    let mut out = Refitted {
        model: ModelSpec {
            vehicle: on.vehicle.clone(),
            extension: on.extension.with(&added),
        },
        parameter,
        evidence: Vec::new(),
        notes: Vec::new(),
    };
    // A latency leaves the vehicle alone, and a panel's step is met on
    // the crossings only while the vehicle is fitted on the bumps: nothing
    // to refit.
    if matches!(t.cause, CauseName::GpsLatency | CauseName::LevelStep) {
        return out;
    }
    let refit = |ext: &Extension| fit_with(input, &on.vehicle, ext);
    let mut refitted = refit(&out.model.extension);
    if let Ok(v) = &refitted {
        out.model.vehicle = v.clone();
        let before = ModelSpec {
            vehicle: v.clone(),
            extension: on.extension.clone(),
        };
        let base = Base::run(input.events, &before);
        let ctx2 = Context {
            events: input.events,
            base: &base,
            latency: ctx.latency,
        };
        let t2 = cause.table(&ctx2);
        let seed = cfg.seed + super::judge::seed_offset(t.cause);
        if let Some(p2) = cause.parameter(&ctx2, &t2, cfg.bootstrap, seed) {
            if let Some(p1) = &out.parameter {
                out.evidence.push(format!(
                    "{}: {} {:.3} [{:.3}, {:.3}] on the vehicle before it, {:.3} [{:.3}, {:.3}] on the vehicle refitted with it",
                    t.cause, p1.name, p1.value, p1.ci95[0], p1.ci95[1], p2.value, p2.ci95[0], p2.ci95[1]
                ));
            }
            added = with_value(&added, p2.value);
            out.model.extension = on.extension.with(&added);
            out.parameter = Some(p2);
            refitted = refit(&out.model.extension);
            if let Ok(v) = &refitted {
                out.model.vehicle = v.clone();
            }
        }
    }
    if let Err(e) = refitted {
        out.notes.push(format!(
            "the vehicle could not be refitted with {} ({e}): the vehicle before it is kept under it",
            t.cause
        ));
    }
    out
}

/// The vehicle fitted again under `ext` (after a cause was dropped from
/// the model); `None` when the fit fails.
pub fn refit_vehicle(
    input: &RefitInput,
    vehicle: &QuarterCarParams,
    ext: &Extension,
) -> Option<QuarterCarParams> {
    fit_with(input, vehicle, ext).ok()
}

/// The vehicle fitted on the bump passes under `ext`, the masses held
/// ([`masses_held`]) at `vehicle`'s scale.
fn fit_with(
    input: &RefitInput,
    vehicle: &QuarterCarParams,
    ext: &Extension,
) -> Result<QuarterCarParams, crate::calibrate::calibration::CalibrateError> {
    fit_vehicle_only(
        input.data,
        input.catalog,
        &masses_held(input.calibrate, vehicle, ext),
    )
}

/// The refit's settings: the extension `ext` in the model, the springs and
/// dampers fitted again from the calibration's start, the masses held at
/// the start's (the wheel mass at the start's ratio to `vehicle`'s quarter
/// body, the scale), as the diagnosis refitted before the calibration
/// fitted M2 (issue #23). The base fit's M2 is fitted without the cause
/// and absorbs it: on a 15-minute day with a 2.96 m rear axle it came out
/// at 4.2 kg, and the refit held there collapsed (K1 and Kse to nothing)
/// and moved the wheelbase to the search's bound, 1.5 m; freed again
/// beside an extension M2 trades with it (on a damper day of ratio 3.9
/// the free M2 gave 3.67 [3.04, 3.84]).
fn masses_held(
    cc: &CalibrateConfig,
    vehicle: &QuarterCarParams,
    ext: &Extension,
) -> CalibrateConfig {
    // the quarter body is the scale: the calibration's own scaling puts
    // the start (its masses, springs and dampers) in the vehicle's units
    let mut out = CalibrateConfig {
        model: ext.clone(),
        quarter_body_kg: Some(vehicle.m1_kg),
        ..cc.clone()
    };
    out.fit
        .free
        .retain(|p| !matches!(p, Param::M2 | Param::M1 | Param::Mse));
    // the refit's vehicle is all the diagnosis reads, not its intervals
    out.fit.road_draws = 0;
    out
}

/// `ext` with its reported parameter set to `v`, in that parameter's own unit
/// (m, s or dimensionless; other parameters kept).
pub(super) fn with_value(ext: &Extension, v: f64) -> Extension {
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
        // a cause's column is one extension, never a combination
        e @ (Extension::None | Extension::Combined { .. }) => e,
    }
}
