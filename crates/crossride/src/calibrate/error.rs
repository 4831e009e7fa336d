//! [`CalibrateError`]: what can go wrong calibrating, shared by every stage.

use super::montecarlo::McError;
use super::vehicle_fit::FitError;

/// What can go wrong calibrating.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// Neither a usable bump pass nor a usable crossing pass.
    #[error(
        "nothing to calibrate: {bumps} usable bump passes, {crossings} usable crossing passes"
    )]
    NothingUsable {
        /// Usable bump passes.
        bumps: usize,
        /// Usable crossing passes.
        crossings: usize,
    },
    /// The vehicle fit failed.
    #[error("vehicle fit: {0}")]
    Fit(#[from] FitError),
    /// A simulation could not be planned.
    #[error("simulation: {0}")]
    Mc(#[from] McError),
    /// Reading or writing a calibration file.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What happened.
        message: String,
    },
}
