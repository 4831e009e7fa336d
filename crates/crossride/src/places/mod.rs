//! The catalogue of crossings and bumps, pass detection, accelerometer
//! alignment, latency estimation and per-pass comfort figures.
//!
//! Main types: [`Catalog`] / [`Place`] (the GeoJSON inventory, checked
//! against `schemas/catalog.schema.json`), [`Candidate`] (a pass found by
//! GPS), [`Alignment`] (the window refined on the floor accelerometer),
//! [`LatencyModel`] (the GPS latency of a capture, with its wander) and
//! [`PassRecord`] / [`PassReport`] (what `crossride passes` prints).
//!
//! ```
//! use crossride::places::Catalog;
//! let text = r#"{"type":"FeatureCollection","features":[{"type":"Feature",
//!   "geometry":{"type":"Point","coordinates":[30.5,37.7]},
//!   "properties":{"id":"C1","kind":"crossing","road_bearing_deg":78,"tracks":2}}]}"#;
//! let cat = Catalog::parse(text, "inline").unwrap();
//! assert_eq!(cat.places[0].window_m(), 13.0);
//! ```

pub mod align;
pub mod catalog;
pub mod detect;
pub mod latency;
pub mod live;
pub mod record;
pub mod survey;
pub mod table;

pub use align::{align, AlignConfig, Alignment, Series};
pub use catalog::{Bump, Catalog, CatalogError, Crossing, Place, PlaceKind, Severity};
pub use detect::{closest_m, detect, Candidate, DetectConfig, Direction};
pub use latency::{estimate as estimate_latency, LatencyModel, PassObs, PlaceGeom, Wander};
pub use record::{
    join_flags, PassFlag, PassStatus, PlaceType, RejectReason, SeatSource, SpeedSource,
};
pub use survey::{
    analyze, track_of, unreached, CaptureSummary, Estimate, PassConfig, PassRecord, PassReport,
    SpeedNoise, Unreached,
};

#[cfg(test)]
mod tests;
