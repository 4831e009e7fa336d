//! # crossride
//!
//! Ride comfort at railroad crossings, from survey captures to severity reports.
//!
//! Data flows one way through the modules:
//!
//! | module | concern |
//! | --- | --- |
//! | [`capture`] | readers and writers of the measurement set's MCAP, CSV and NMEA files; volts to m/s² |
//! | [`track`] | GPS fixes to distance, speed and position on the sample clock |
//! | [`places`] | the catalogue of crossings and bumps, their windows, passes and rail-hit alignment |
//! | [`comfort`] | ISO 2631-1 frequency weightings, a_w, VDV, MTVV, comfort classes |
//! | [`road`] | ISO 8608 road profiles, crossing and bump geometry, IRI |
//! | [`vehicle`] | the quarter car with seat and its extensions, state-space simulation |
//! | [`calibrate`] | vehicle fit, roughness k per severity, Monte Carlo tables |
//! | [`diagnose`] | residuals, candidate causes, model selection, gain |
//! | [`survey`] | the main job as one call ([`survey::run`]): every stage above, and completeness |
//! | [`report`] | a survey turned into JSON, CSV, GeoJSON and HTML files |
//!
//! Shared helpers: [`stats`] (medians, RMS, Monte Carlo summaries),
//! [`figure`] (charts as data, drawn as SVG), [`columns`] (a table's
//! columns, from which its CSV and its Parquet file are both written), [`rng`] (seeded, portable
//! random streams), [`safe_io`] (atomic writes, same-file checks,
//! regular-file-only bounded reads).
//!
//! The command line is the `crossride` binary (package `crossride-cli`);
//! this library has no argument parsing, progress bars or printing.
#![deny(missing_docs)]

pub mod calibrate;
pub mod capture;
pub mod columns;
pub mod comfort;
pub mod diagnose;
pub mod figure;
pub mod places;
pub mod plans;
pub mod report;
pub mod rng;
pub mod road;
pub mod safe_io;
pub mod stats;
pub mod survey;
pub mod track;
pub mod vehicle;
