//! The synthesizer's command line: options validated into a [`config::Config`],
//! the day generated and written. The binary and the tests both call [`run`].

use crate::{config, generate, scenario, write};
use clap::Parser;
use std::ffi::OsString;
use std::path::PathBuf;

/// Field-day synthesizer: a survey capture with a known truth.
#[derive(Debug, Parser)]
#[command(name = "crossride-synth", version, about)]
pub struct Args {
    /// Seed of every random stream (same seed, same bytes).
    #[arg(long)]
    seed: u64,
    /// Hidden effect NAME:PARAM (wheelbase:L_m, tire_envelope:len_m,
    /// gps_latency:s, damper_asymmetry:ratio, wheel_liftoff); repeatable.
    #[arg(long = "effect", value_name = "NAME:PARAM")]
    effects: Vec<String>,
    /// Capture format.
    #[arg(long, default_value = "both", value_name = "mcap|csv|both")]
    format: String,
    /// Length of the capture, minutes.
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Base name of the files.
    #[arg(long, default_value = "fieldday")]
    name: String,
    /// Accelerometer white noise, g RMS.
    #[arg(long, default_value_t = 0.003)]
    sensor_noise_g: f64,
    /// Logger dropout T_S:DUR_S (samples lost); repeatable.
    #[arg(long = "dropout", value_name = "T_S:DUR_S")]
    dropouts: Vec<String>,
    /// GPS outage T_S:DUR_S (receiver reports no fix); repeatable.
    #[arg(long = "gps-outage", value_name = "T_S:DUR_S")]
    gps_outages: Vec<String>,
    /// Fraction of NMEA lines damaged (bad checksum or cut off).
    #[arg(long, default_value_t = 0.0)]
    damaged: f64,
    /// Power cut at T_S: the MCAP file keeps the chunks written before T_S and
    /// the header of the chunk being filled; no summary.
    #[arg(long, value_name = "T_S")]
    power_cut: Option<f64>,
    /// Standard deviation of the catalogue's position error along the road, m.
    #[arg(long, default_value_t = 0.0)]
    catalog_error_m: f64,
    /// RK4 substeps per 1 ms sample.
    #[arg(long, default_value_t = 4)]
    substeps: usize,
    /// Logging starts S seconds into the drive (the car may be inside a window).
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    late_start: f64,
    /// On the first traverse the driver stops for 5 s with the front wheel at
    /// the centre of place ID.
    #[arg(long, value_name = "ID")]
    stop_on: Option<String>,
    /// The first traverse ends with a U-turn at the centre of place ID.
    #[arg(long, value_name = "ID")]
    uturn_in: Option<String>,
    /// The receiver's position error: Gauss–Markov per axis, SD_M standard
    /// deviation, TAU_S time constant.
    #[arg(long, default_value = "1.5:30", value_name = "SD_M:TAU_S")]
    gps_wander: String,
    /// Speed order: `mixed` (each traverse mixes speeds) or `one-speed`
    /// (every place at one speed both ways, then the next speed).
    #[arg(long, default_value = "mixed", value_name = "mixed|one-speed")]
    drive_order: String,
    /// The receiver's speeds: `doppler` (true speed with white noise) or
    /// `positions` (the chord between consecutive reported positions).
    #[arg(long, default_value = "doppler", value_name = "doppler|positions")]
    gps_speed: String,
    /// The car's masses, kg: seat and driver, quarter body, wheel (default
    /// the paper's Table 2, 110:274:41.1). The capture's metadata records
    /// what a crew that weighed its car and driver would: the driver (MSE
    /// less a 30 kg seat) and the curb weight, 4 × (M1 + M2).
    #[arg(long, value_name = "MSE:M1:M2")]
    masses: Option<String>,
    /// With --masses: the metadata records Table 2's car as before (an
    /// 80 kg driver, no curb weight), as a crew that did not weigh theirs.
    #[arg(long, requires = "masses")]
    masses_unrecorded: bool,
}

fn to_config(a: &Args) -> Result<(config::Config, config::Format), config::ConfigError> {
    let bad = |m: String| Err(config::ConfigError(m));
    let mut cfg = config::Config::new(a.seed);
    for e in &a.effects {
        cfg.effects.add(e)?;
    }
    if !(a.minutes > 0.0 && a.minutes <= 24.0 * 60.0) {
        return bad(format!("--minutes {}: expected 0 < M <= 1440", a.minutes));
    }
    if !(0.0..=1.0).contains(&a.damaged) {
        return bad(format!(
            "--damaged {}: expected a fraction in 0..=1",
            a.damaged
        ));
    }
    if !(a.sensor_noise_g >= 0.0 && a.sensor_noise_g < 1.0) {
        return bad(format!(
            "--sensor-noise-g {}: expected 0 <= g < 1",
            a.sensor_noise_g
        ));
    }
    if !(1..=64).contains(&a.substeps) {
        return bad(format!("--substeps {}: expected 1..=64", a.substeps));
    }
    if !(a.catalog_error_m >= 0.0 && a.catalog_error_m <= 20.0) {
        return bad(format!(
            "--catalog-error-m {}: expected 0..=20",
            a.catalog_error_m
        ));
    }
    cfg.minutes = a.minutes;
    cfg.sensor_noise_g = a.sensor_noise_g;
    cfg.dropouts = a
        .dropouts
        .iter()
        .map(|s| config::Span::parse(s))
        .collect::<Result<_, _>>()?;
    cfg.gps_outages = a
        .gps_outages
        .iter()
        .map(|s| config::Span::parse(s))
        .collect::<Result<_, _>>()?;
    cfg.damaged_fraction = a.damaged;
    cfg.power_cut_s = a.power_cut;
    cfg.catalog_error_m = a.catalog_error_m;
    cfg.substeps = a.substeps;
    if !(a.late_start >= 0.0 && a.late_start <= 3600.0) {
        return bad(format!(
            "--late-start {}: expected 0..=3600 s",
            a.late_start
        ));
    }
    cfg.late_start_s = a.late_start;
    let place = |id: &Option<String>, opt: &str| -> Result<Option<usize>, config::ConfigError> {
        id.as_ref()
            .map(|id| {
                scenario::place_index(id).ok_or_else(|| {
                    config::ConfigError(format!("{opt} {id:?}: no such place (B1, B2, C1..C8)"))
                })
            })
            .transpose()
    };
    cfg.stop_on = place(&a.stop_on, "--stop-on")?;
    cfg.uturn_in = place(&a.uturn_in, "--uturn-in")?;
    cfg.wander = config::Wander::parse(&a.gps_wander)?;
    cfg.drive_order = config::DriveOrder::parse(&a.drive_order)?;
    cfg.gps_speed = config::GpsSpeed::parse(&a.gps_speed)?;
    if let Some(m) = &a.masses {
        cfg.masses = config::Masses::parse(m)?;
        cfg.masses_recorded = !a.masses_unrecorded;
    }
    Ok((cfg, config::Format::parse(&a.format)?))
}

/// What one run made: the line the binary prints and the files written.
#[derive(Debug)]
pub struct Made {
    /// `crossride-synth: seed S effects [...], M min, N samples, ...`
    pub summary: String,
    /// The files written, each joined to the output directory.
    pub files: Vec<PathBuf>,
}

/// Why a run failed: bad options (exit 2) or a file that could not be
/// written (exit 1).
#[derive(Debug)]
pub enum Failed {
    /// The options were refused; the text says which and why.
    Usage(String),
    /// Writing the output failed.
    Write(String),
}

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failed::Usage(m) | Failed::Write(m) => f.write_str(m),
        }
    }
}

/// Parses the arguments (without the program name) and makes the day.
pub fn run<I, T>(args: I) -> Result<Made, Failed>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let argv =
        std::iter::once(OsString::from("crossride-synth")).chain(args.into_iter().map(Into::into));
    let args = Args::try_parse_from(argv).map_err(|e| Failed::Usage(e.to_string()))?;
    run_args(&args)
}

/// Makes the day the parsed arguments describe.
pub fn run_args(args: &Args) -> Result<Made, Failed> {
    let (cfg, format) = to_config(args).map_err(|e| Failed::Usage(e.to_string()))?;
    let fd = generate::generate(&cfg, false);
    let files = write::write_all(&fd, &args.out, &args.name, format)
        .map_err(|e| Failed::Write(e.to_string()))?;
    let summary = format!(
        "crossride-synth: seed {} effects [{}], {} min, {} samples, {} NMEA lines, {} passes",
        cfg.seed,
        args.effects.join(", "),
        cfg.minutes,
        fd.capture.samples(),
        fd.capture.nmea.len(),
        fd.passes.len() + fd.partial.len()
    );
    Ok(Made {
        summary,
        files: files.into_iter().map(|f| args.out.join(f)).collect(),
    })
}
