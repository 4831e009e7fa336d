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

mod car;
mod config;
mod generate;
mod geo;
mod gps;
mod output;
mod plan;
mod profile;
mod scenario;
mod sensors;
mod write;

use clap::Parser;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Field-day synthesizer: a survey capture with a known truth.
#[derive(Debug, Parser)]
#[command(name = "crossride-synth", version, about)]
struct Args {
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
    /// Power cut at T_S: the MCAP file ends with a cut-off chunk and no summary.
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
    Ok((cfg, config::Format::parse(&a.format)?))
}

fn main() -> ExitCode {
    let args = Args::parse();
    let (cfg, format) = match to_config(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("crossride-synth: {e}");
            return ExitCode::from(2);
        }
    };
    let fd = generate::generate(&cfg, false);
    match write::write_all(&fd, &args.out, &args.name, format) {
        Ok(files) => {
            // A closed stdout (`| head`) is not an error of the generator.
            let mut out = std::io::stdout().lock();
            let _ = writeln!(
                out,
                "crossride-synth: seed {} effects [{}], {} min, {} samples, {} NMEA lines, {} passes",
                cfg.seed,
                args.effects.join(", "),
                cfg.minutes,
                fd.capture.samples(),
                fd.capture.nmea.len(),
                fd.passes.len() + fd.partial.len()
            );
            for f in files {
                let _ = writeln!(out, "  {}", args.out.join(f).display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("crossride-synth: {e}");
            ExitCode::from(1)
        }
    }
}
