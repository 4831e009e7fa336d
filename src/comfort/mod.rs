//! ISO 2631-1 comfort metrics: frequency weightings ([`Weighting`], analog
//! definition as data), their digital realisation as second-order sections
//! ([`Sos`], [`SosState`]), and metrics on weighted signals ([`metrics`]).
//!
//! ```
//! use crossride::comfort::{metrics, Sos, Weighting};
//! let fs = 1000.0;
//! let x: Vec<f64> = (0..60_000).map(|i| (2.0 * std::f64::consts::PI * 5.0 * i as f64 / fs).sin()).collect();
//! let y = Sos::design(&Weighting::wk(), fs).sosfilt_settled(&x);
//! // Wk at 5 Hz is 1.039 (ISO 2631-1 Table 3): a_w = 1.039/√2 after settling.
//! assert!((metrics::rms(&y[5000..]) - 1.039 / 2f64.sqrt()).abs() < 0.002);
//! ```
pub mod metrics;
pub mod sos;
pub mod weighting;

pub use sos::{Design, Sos, SosState};
pub use weighting::Weighting;
