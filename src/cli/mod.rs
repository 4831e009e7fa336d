//! The command-line front end.
//!
//! Two stages, as in ripgrep: clap parses [`Cli`] (each subcommand's `Args`
//! struct lives in the file of its area), then each area's `run` validates the
//! arguments into the library's own configuration types and calls the library.
//! `Args` never reach the library modules. [`run`] maps the outcome to the exit
//! code: 0 success, 2 unusable input, 3 partial result.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod calibrate;
pub mod comfort;
pub mod diagnose;
pub mod gps;
pub mod ingest;
pub mod model;
pub mod passes;
pub mod sim;
pub mod survey;

/// crossride: ride comfort at railroad crossings.
#[derive(Debug, Parser)]
#[command(name = "crossride", version, about, long_about = None)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Every subcommand.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Summarise a capture: duration, samples, dropouts, clipping, GPS.
    Info(ingest::InfoArgs),
    /// List the GPS fixes of a capture or of any NMEA log.
    Gps(gps::GpsArgs),
    /// Convert a capture between MCAP and CSV, losslessly.
    Convert(ingest::ConvertArgs),
    /// Every pass through the catalogue's crossings and bumps, with comfort figures.
    Passes(passes::PassesArgs),
    /// ISO 2631-1 frequency-weighted acceleration of a capture or a signal.
    Awz(comfort::AwzArgs),
    /// Monte Carlo a_wz of a simulated crossing pass.
    Simulate(sim::SimulateArgs),
    /// Write an ISO 8608 road profile as CSV.
    Profile(sim::ProfileArgs),
    /// International Roughness Index of a profile CSV.
    Iri(sim::IriArgs),
    /// The paper's Tables 3 and 4 beside ours.
    ReplicatePaper(sim::ReplicateArgs),
    /// Fit the vehicle and the roughness k to measured passes; write calibration.json.
    Calibrate(calibrate::CalibrateArgs),
    /// A field day's survey: passes, calibration, per-crossing severity and advisory, reports.
    Survey(survey::SurveyArgs),
    /// What the calibrated simulation gets wrong, its cause, the extended model and its gain.
    Diagnose(diagnose::DiagnoseArgs),
}

/// The files a command reads: each capture's (the `.mcap`, or both files of
/// a CSV pair) and the `extra` ones, those that exist; what an output must
/// never be.
pub fn input_files(captures: &[String], extra: &[&String]) -> Vec<std::path::PathBuf> {
    use std::path::PathBuf;
    let mut files = Vec::new();
    for c in captures {
        files.push(PathBuf::from(c));
        match crossride::capture::resolve(c) {
            Ok(crossride::capture::CapturePath::Mcap(p)) => files.push(p.into()),
            Ok(crossride::capture::CapturePath::CsvStem(s)) => {
                files.push(format!("{s}.accel.csv").into());
                files.push(format!("{s}.gps.nmea").into());
            }
            Err(_) => {}
        }
    }
    files.extend(extra.iter().map(PathBuf::from));
    files.retain(|f| f.is_file());
    files
}

/// A failure the user must see: the message names the file and the place.
#[derive(Debug)]
pub struct CliError {
    /// Exit code: 2 unusable input, 3 partial result, 1 anything else.
    pub code: u8,
    /// What went wrong, where.
    pub message: String,
}

impl CliError {
    /// Unusable input (exit code 2).
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            code: 2,
            message: message.into(),
        }
    }

    /// Partial result (exit code 3): the command did its work, but the input
    /// was damaged and some of its data was lost on the way.
    pub fn partial(message: impl Into<String>) -> Self {
        CliError {
            code: 3,
            message: message.into(),
        }
    }
}

impl<E: std::fmt::Display> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError::input(e.to_string())
    }
}

/// Result of one command.
pub type CliResult = Result<(), CliError>;

/// Read one capture and find its passes over `catalog`; a damaged capture's
/// error is printed on stderr, naming the file, and what could be read is
/// used.
///
/// # Errors
/// [`CliError`] (exit 2) when the capture cannot be read at all.
pub fn read_with_passes(
    path: &str,
    catalog: &crossride::places::Catalog,
) -> Result<
    (
        crossride::capture::Capture,
        Vec<crossride::places::PassRecord>,
    ),
    CliError,
> {
    let cap = crossride::capture::read(path)?;
    let (passes, summary) =
        crossride::places::analyze(&cap, catalog, &crossride::places::PassConfig::default());
    if let Some(e) = summary.error {
        eprintln!("crossride: {path}: {e}");
    }
    Ok((cap, passes))
}

/// Run a parsed command line and return the process exit code.
pub fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Info(a) => ingest::run_info(a),
        Command::Gps(a) => gps::run_gps(a),
        Command::Convert(a) => ingest::run_convert(a),
        Command::Passes(a) => passes::run_passes(a),
        Command::Awz(a) => comfort::run_awz(a),
        Command::Simulate(a) => sim::run_simulate(a),
        Command::Profile(a) => sim::run_profile(a),
        Command::Iri(a) => sim::run_iri(a),
        Command::ReplicatePaper(a) => sim::run_replicate(a),
        Command::Calibrate(a) => calibrate::run_calibrate(a),
        Command::Survey(a) => survey::run_survey(a),
        Command::Diagnose(a) => diagnose::run_diagnose(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crossride: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
