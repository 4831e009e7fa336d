//! The command-line front end.
//!
//! Two stages, as in ripgrep: clap parses [`Cli`] (each subcommand's `Args`
//! struct lives in the file of its area), then each area's `run` validates the
//! arguments into the library's own configuration types and calls the library.
//! `Args` never reach the library modules. [`run`] maps the outcome to the exit
//! code: 0 success, 2 unusable input, 3 partial result, 1 anything else (see
//! [`CliError`]).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod calibrate;
pub mod comfort;
pub mod diagnose;
pub mod extract;
pub mod gps;
pub mod ingest;
pub mod live;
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
    /// How a capture in another format is read (every command).
    #[command(flatten)]
    pub source: SourceArgs,
}

/// Options for sources that are not the measurement set's own formats
/// (ROS 2 bags, phone exports, GPS-only logs), on every command.
#[derive(Debug, clap::Args, Default)]
pub struct SourceArgs {
    /// A GPS source to pair with each capture (gpsd JSON, u-blox UBX or an
    /// NMEA log): its fixes replace the capture's, placed by UTC time.
    #[arg(long, global = true, value_name = "FILE")]
    pub gps: Option<String>,
    /// The ROS 2 bag's `sensor_msgs/msg/Imu` topic (automatic when there is one).
    #[arg(long, global = true, value_name = "TOPIC")]
    pub imu_topic: Option<String>,
    /// The ROS 2 bag's `sensor_msgs/msg/NavSatFix` topic (automatic when there is one).
    #[arg(long, global = true, value_name = "TOPIC")]
    pub fix_topic: Option<String>,
    /// Where a foreign source's one accelerometer sat.
    #[arg(long, global = true, value_enum, default_value_t = DeviceAt::Floor)]
    pub device_at: DeviceAt,
    /// Read each capture as a generic CSV with this column map:
    /// `t_s=Time,seat=Z1,floor=Z2,unit=g|mps2|V[,mv_per_g=..,zero_g_v=..]`
    /// (`t_ms`, `t_us`, `t_ns` for other time units).
    #[arg(long, global = true, value_name = "MAP")]
    pub columns: Option<String>,
}

/// The channel a foreign source's accelerometer becomes.
#[derive(Debug, Clone, Copy, clap::ValueEnum, Default, PartialEq, Eq)]
pub enum DeviceAt {
    /// The vehicle floor (sprung mass): a phone in a holder, an IMU on the body.
    #[default]
    Floor,
    /// The seat surface.
    Seat,
}

static READ_OPTIONS: std::sync::OnceLock<crossride::capture::ReadOptions> =
    std::sync::OnceLock::new();

/// The read options of this run's [`SourceArgs`].
pub fn read_options() -> crossride::capture::ReadOptions {
    READ_OPTIONS.get().cloned().unwrap_or_default()
}

fn set_read_options(a: &SourceArgs) -> Result<(), CliError> {
    use crossride::capture::{foreign, ChannelName, ReadOptions};
    // the map inline (`t_s=Time,seat=Z,...`) or a JSON file of the same keys
    let columns = match a.columns.as_deref() {
        Some(m) if m.ends_with(".json") => {
            let text = std::fs::read_to_string(m)
                .map_err(|e| CliError::input(format!("--columns {m}: {e}")))?;
            Some(
                foreign::columns::column_map_from_json(&text)
                    .map_err(|e| CliError::input(format!("--columns {m}: {e}")))?,
            )
        }
        Some(m) => Some(
            foreign::columns::parse_column_map(m)
                .map_err(|e| CliError::input(format!("--columns: {e}")))?,
        ),
        None => None,
    };
    let opts = ReadOptions {
        columns,
        gps: a.gps.clone(),
        foreign: foreign::files::ForeignOptions {
            topics: foreign::ros2::TopicChoice {
                imu: a.imu_topic.clone(),
                fix: a.fix_topic.clone(),
            },
        },
        mapping: foreign::to_capture::Mapping {
            location: match a.device_at {
                DeviceAt::Floor => ChannelName::Floor,
                DeviceAt::Seat => ChannelName::Seat,
            },
            rate_hz: None,
        },
    };
    let _ = READ_OPTIONS.set(opts);
    Ok(())
}

/// Read a capture (any format) with this run's [`SourceArgs`].
///
/// # Errors
/// [`CliError`] (exit 2) when it cannot be read.
pub fn read_capture(path: &str) -> Result<crossride::capture::Capture, CliError> {
    crossride::capture::read_with(path, &read_options()).map_err(CliError::bad_input)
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
    /// The survey's map step: each capture's passes and the record they need, as a pass extract.
    Extract(extract::ExtractArgs),
    /// What the calibrated simulation gets wrong, its cause, the extended model and its gain.
    Diagnose(diagnose::DiagnoseArgs),
    /// Record the logger's and the receiver's live streams into a capture (crash-safe MCAP).
    Record(live::RecordArgs),
    /// Serve a capture as the logger's and the receiver's live streams (loopback tests, demos).
    Replay(live::ReplayArgs),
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
///
/// The exit code says whose fault it is, and every error is given its code
/// where it arises (there is no blanket conversion from library errors):
///
/// - **2**, unusable input ([`CliError::input`], [`CliError::bad_input`]):
///   a capture, catalogue, signal, profile, passes or calibration file that
///   cannot be read or makes no sense; a bad argument or combination of
///   them, an output path refused before anything is done (it is an input,
///   its folder is missing, it exists without `--force`); a computation
///   refused because of what it was given (nothing usable to calibrate on,
///   a simulation the arguments or the calibration file cannot plan).
/// - **3**, partial result ([`CliError::partial`]): the work was done, but
///   damaged input lost data on the way.
/// - **1**, anything else ([`CliError::failure`]): writing an output failed
///   (an I/O error creating, writing or renaming a report, calibration or
///   converted capture, or stdout), serialising our own results failed, or
///   an internal computation failed on input that was accepted.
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

    /// A failure that is not the input's (exit code 1): an output could not
    /// be written, or an internal step failed.
    pub fn failure(message: impl Into<String>) -> Self {
        CliError {
            code: 1,
            message: message.into(),
        }
    }

    /// A library error caused by the input (exit code 2), for `map_err`.
    pub fn bad_input(e: impl std::fmt::Display) -> Self {
        CliError::input(e.to_string())
    }

    /// A library error that is not the input's (exit code 1), for
    /// `map_err`: writing an output, serialising a result.
    pub fn failed(e: impl std::fmt::Display) -> Self {
        CliError::failure(e.to_string())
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
        crossride::places::CaptureSummary,
    ),
    CliError,
> {
    let cap = read_capture(path)?;
    let (passes, summary) =
        crossride::places::analyze(&cap, catalog, &crossride::survey::pass_config());
    if let Some(e) = &summary.error {
        eprintln!("crossride: {path}: {e}");
    }
    Ok((cap, passes, summary))
}

/// Run a parsed command line and return the process exit code.
pub fn run(cli: Cli) -> ExitCode {
    let result = set_read_options(&cli.source).and_then(|()| match cli.command {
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
        Command::Extract(a) => extract::run_extract(a),
        Command::Diagnose(a) => diagnose::run_diagnose(a),
        Command::Record(a) => live::run_record(a),
        Command::Replay(a) => live::run_replay(a),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crossride: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
