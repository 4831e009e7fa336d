//! `crossride-synth`: a field-day synthesizer. Drives a simulated survey car over
//! a simulated street of bumps and railroad crossings and writes what the
//! measurement set would have written (MCAP and/or CSV + NMEA), the catalogue,
//! and the truth that produced it (`NAME.truth.json`).
//!
//! ```text
//! crossride-synth --seed S [--effect NAME:PARAM]... [--format mcap|csv|both] [--minutes M] --out DIR
//! ```
//!
//! Modules: [`config`] (options, effects), [`scenario`] and [`geo`] (the street
//! and its places), [`profile`] (road surfaces), [`plan`] (the drive), [`car`]
//! (the truth vehicle), [`sensors`] and [`gps`] (the measurement set),
//! [`generate`] (all of it), [`output`] and [`write`] (files).

pub mod car;
pub mod cli;
pub mod config;
pub mod generate;
pub mod geo;
pub mod gps;
pub mod output;
pub mod plan;
pub mod profile;
pub mod scenario;
pub mod sensors;
pub mod write;
