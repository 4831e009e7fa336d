//! Capture model, readers and writers of the measurement set's formats
//! (`../shared/capture-format.md`): MCAP, CSV + NMEA pairs.
pub mod model;
pub mod nmea;
pub use model::*;
