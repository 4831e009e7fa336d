//! `crossride gps`: the fixes of a capture or of any NMEA log.
use super::{CliError, CliResult};
use crate::capture::nmea::{self, DecodeOptions, Fix, NmeaReport};
use crate::capture::NmeaLine;
use clap::Args;
use std::path::Path;

/// Arguments of `crossride gps`.
#[derive(Debug, Args)]
pub struct GpsArgs {
    /// A capture (`.mcap`, `NAME.accel.csv`, `NAME`) or any NMEA log.
    pub file: String,
    /// Machine-readable output on stdout: the array of fixes.
    #[arg(long)]
    pub json: bool,
}

/// Where the sentences come from, once the path is resolved.
#[derive(Debug, PartialEq)]
enum Source {
    /// A `.nmea` file or any other text log.
    Log(String),
    /// A capture the capture reader must open.
    Capture(String),
}

/// Resolve the argument: an existing text file is read as a log, except an
/// `.mcap` or `.accel.csv`; a stem `NAME` means `NAME.gps.nmea`.
fn resolve(file: &str) -> Source {
    let p = Path::new(file);
    if file.ends_with(".mcap") || file.ends_with(".accel.csv") {
        return Source::Capture(file.to_string());
    }
    if p.is_file() {
        return Source::Log(file.to_string());
    }
    let nmea = format!("{file}.gps.nmea");
    if Path::new(&nmea).is_file() {
        return Source::Log(nmea);
    }
    Source::Capture(file.to_string())
}

/// The lines of the source, and the reference clock for week rollover.
fn load(src: &Source) -> Result<(Vec<NmeaLine>, DecodeOptions), CliError> {
    match src {
        Source::Log(path) => {
            let bytes = std::fs::read(path).map_err(|e| CliError::input(format!("{path}: {e}")))?;
            let text = String::from_utf8_lossy(&bytes);
            Ok((nmea::parse_log(&text, path), DecodeOptions::default()))
        }
        Source::Capture(path) => Err(CliError::input(format!(
            "{path}: not an NMEA log and no {path}.gps.nmea beside it (MCAP captures need the capture reader)"
        ))),
    }
}

/// `crossride gps`.
pub fn run_gps(a: GpsArgs) -> CliResult {
    let src = resolve(&a.file);
    let (lines, opts) = load(&src)?;
    let report = nmea::decode_with(&lines, &opts);
    if a.json {
        let text = serde_json::to_string_pretty(&report.fixes)?;
        println!("{text}");
    } else {
        print!("{}", table(&report.fixes));
        eprint!("{}", summary(&a.file, &report));
    }
    Ok(())
}

fn opt<T: std::fmt::Display>(v: Option<T>, prec: usize) -> String {
    v.map(|x| format!("{x:.prec$}"))
        .unwrap_or_else(|| "-".into())
}

/// The human table of fixes.
pub fn table(fixes: &[Fix]) -> String {
    let mut out = format!(
        "{:<24} {:>10} {:>12} {:>13} {:>7} {:>6} {:>2} {:>3} {:>5} {:>7} {}\n",
        "utc", "t_s", "lat", "lon", "speed", "course", "q", "sat", "hdop", "alt_m", "valid"
    );
    for f in fixes {
        out += &format!(
            "{:<24} {:>10} {:>12.7} {:>13.7} {:>7} {:>6} {:>2} {:>3} {:>5} {:>7} {}\n",
            f.utc.format("%Y-%m-%dT%H:%M:%S%.3fZ"),
            opt(f.t_s, 3),
            f.lat_deg,
            f.lon_deg,
            opt(f.speed_mps, 2),
            opt(f.course_deg, 1),
            f.quality,
            opt(f.satellites, 0),
            opt(f.hdop, 1),
            opt(f.alt_m, 1),
            if f.valid { "yes" } else { "no" },
        );
    }
    out
}

/// Sentence, fix and drop counts for stderr.
pub fn summary(file: &str, r: &NmeaReport) -> String {
    let mut out = format!(
        "{file}: {} lines, {} sentences, {} fixes ({} valid), {} gaps\n",
        r.lines,
        r.sentences(),
        r.fixes.len(),
        r.valid_fixes(),
        r.gaps.len()
    );
    let dropped: Vec<String> = r
        .dropped_by_reason()
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    if !dropped.is_empty() {
        out += &format!("dropped: {}\n", dropped.join(", "));
    }
    let fixed: Vec<String> = r
        .corrections
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    if !fixed.is_empty() {
        out += &format!("corrections: {}\n", fixed.join(", "));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct T {
        #[command(flatten)]
        a: GpsArgs,
    }

    #[test]
    fn parses_file_and_json_flag() {
        let t = T::try_parse_from(["gps", "drive.gps.nmea", "--json"]).unwrap();
        assert_eq!(t.a.file, "drive.gps.nmea");
        assert!(t.a.json);
    }

    #[test]
    fn mcap_goes_to_the_capture_reader() {
        assert_eq!(resolve("x.mcap"), Source::Capture("x.mcap".into()));
        assert_eq!(
            resolve("a/b.accel.csv"),
            Source::Capture("a/b.accel.csv".into())
        );
    }

    #[test]
    fn a_stem_means_its_gps_nmea_file() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("run1");
        std::fs::write(dir.path().join("run1.gps.nmea"), "").unwrap();
        let stem = stem.to_string_lossy().to_string();
        assert_eq!(resolve(&stem), Source::Log(format!("{stem}.gps.nmea")));
    }
}
