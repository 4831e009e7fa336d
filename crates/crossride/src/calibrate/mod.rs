//! Vehicle fit, roughness k per severity, Monte Carlo tables.
//!
//! | item | what |
//! | --- | --- |
//! | [`calibration`] | [`calibration::calibrate`]: the stages in order, and `calibration.json` |
//! | [`record`] | [`record::CalibrateConfig`] and [`record::Calibration`] (`calibration.json`) |
//! | [`inputs`] | the usable passes cut into record segments; passes read back from JSON |
//! | [`vehicle_stage`] | the vehicle fitted to the bump passes, validated, its identifiability |
//! | [`roughness_stage`] | k per severity and per crossing; the same with a given vehicle |
//! | [`surface_k`] | a crossing surface's k from its passes' residual spectra |
//! | [`table_stage`] | Tables 3 and 4 with the calibrated model |
//! | [`vehicle_fit`], [`roughness`], [`table`], [`extended`] | the fits and simulations the stages run |
//! | [`montecarlo`] | [`PassConfig`], [`PassPlan`]: Monte Carlo a_wz of a pass, fast and reference paths |
//! | [`paper`] | the paper's Tables 3 and 4, our grid beside them, the best-fitting k |

mod arrow_lm;
pub mod calibration;
mod error;
pub mod extended;
pub mod inputs;
pub mod montecarlo;
pub mod panel_fit;
pub mod paper;
pub mod record;
pub mod roughness;
pub mod roughness_stage;
pub mod surface_k;
pub mod table;
pub mod table_stage;
pub mod vehicle_fit;
pub mod vehicle_stage;

pub use crate::stats::{summarize, Summary};
pub use error::CalibrateError;
pub use montecarlo::{
    awz_time_domain, monte_carlo, monte_carlo_values, plan_moments, plan_values, McError, Moments,
    PassConfig, PassPlan, ReferencePlan,
};
