//! The refit step: the selected cause's extension at its fitted value, and
//! the vehicle fitted again with it. The base vehicle was fitted without the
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
use crate::places::Catalog;
use crate::vehicle::extended::{Extension, ModelSpec};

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

/// Refit with the cause `cause` (index `ci`, judged as `jd`, its parameter
/// `parameter`) on the base model of `ctx`.
pub fn refit_selected(
    input: &RefitInput,
    ctx: &Context,
    cause: &dyn Cause,
    ci: usize,
    jd: &Judged,
    parameter: Option<Parameter>,
    cfg: &DiagnoseConfig,
) -> Refitted {
    let t = &jd.table;
    let all: Vec<usize> = (0..input.events.len()).collect();
    let c = selection::best_column(t, &all).unwrap_or(t.neutral);
    let mut model = ModelSpec::base(ctx.base.spec.vehicle.clone());
    model.extension = t.columns[c].extension.clone();
    if let Some(p) = &parameter {
        model.extension = with_value(&model.extension, p.value);
    }
    let mut out = Refitted {
        model,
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
    let refit = |ext: &Extension| {
        let cc = CalibrateConfig {
            model: ext.clone(),
            ..input.calibrate.clone()
        };
        fit_vehicle_only(input.data, input.catalog, &cc)
    };
    let mut refitted = refit(&out.model.extension);
    if let Ok(v) = &refitted {
        out.model.vehicle = v.clone();
        let base = Base::run(input.events, &ModelSpec::base(v.clone()));
        let ctx2 = Context {
            events: input.events,
            base: &base,
            latency: ctx.latency,
        };
        let t2 = cause.table(&ctx2);
        if let Some(p2) = cause.parameter(&ctx2, &t2, cfg.bootstrap, cfg.seed + ci as u64) {
            if let Some(p1) = &out.parameter {
                out.evidence.push(format!(
                    "{}: {} {:.3} [{:.3}, {:.3}] on the base vehicle, {:.3} [{:.3}, {:.3}] on the vehicle refitted with it",
                    t.cause, p1.name, p1.value, p1.ci95[0], p1.ci95[1], p2.value, p2.ci95[0], p2.ci95[1]
                ));
            }
            out.model.extension = with_value(&out.model.extension, p2.value);
            out.parameter = Some(p2);
            refitted = refit(&out.model.extension);
            if let Ok(v) = &refitted {
                out.model.vehicle = v.clone();
            }
        }
    }
    if let Err(e) = refitted {
        out.notes.push(format!(
            "the vehicle could not be refitted with {} ({e}): the base vehicle is kept under it",
            t.cause
        ));
    }
    out
}

/// `ext` with its reported parameter set to `v`, in that parameter's own unit
/// (m, s or dimensionless; other parameters kept).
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
