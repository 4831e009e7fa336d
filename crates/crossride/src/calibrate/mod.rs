//! Vehicle fit, roughness k per severity, Monte Carlo tables.
//!
//! | item | what |
//! | --- | --- |
//! | [`montecarlo`] | [`PassConfig`], [`PassPlan`]: Monte Carlo a_wz of a pass, fast and reference paths |
//! | [`stats`] | [`Summary`]: mean, SD, percentiles, KS normality |
//! | [`paper`] | the paper's Tables 3 and 4, our grid beside them, the best-fitting k |

pub mod calibration;
pub mod extended;
pub mod montecarlo;
pub mod paper;
pub mod roughness;
pub mod stats;
pub mod table;
pub mod vehicle_fit;

pub use montecarlo::{
    awz_time_domain, monte_carlo, monte_carlo_values, plan_moments, plan_values, McError, Moments,
    PassConfig, PassPlan, ReferencePlan,
};
pub use stats::{summarize, Summary};
