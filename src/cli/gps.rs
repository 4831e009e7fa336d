//! `crossride gps`: the fixes of a capture or of any NMEA log.
use super::{CliError, CliResult};
use clap::Args;
use crossride::capture::nmea::{self, Fix, NmeaReport};
use std::path::Path;

/// Arguments of `crossride gps`.
#[derive(Debug, Args)]
pub struct GpsArgs {
    /// A capture (`.mcap`, `NAME.accel.csv`, `NAME`) or any NMEA log.
    pub file: String,
    /// Machine-readable output on stdout: the array of fixes.
    #[arg(long)]
    pub json: bool,
    /// List the dropped lines (line, reason, text) instead of the fixes.
    #[arg(long)]
    pub dropped: bool,
}

/// Where the sentences come from, once the path is resolved.
#[derive(Debug, PartialEq)]
enum Source {
    /// A `.nmea` file or any other text log.
    Log(String),
    /// A capture the capture reader must open.
    Capture(String),
}

/// Resolve the argument: `.mcap`, `.accel.csv`, a file starting with the MCAP
/// magic, or a stem with an `.accel.csv` / `.mcap` beside it is a capture;
/// any other existing file (a `NAME.gps.nmea` included) is read as a log, as
/// is `NAME.gps.nmea` for a stem with only that file.
fn resolve(file: &str) -> Source {
    let capture = Source::Capture(file.to_string());
    if file.ends_with(".mcap") || file.ends_with(".accel.csv") {
        return capture;
    }
    // gpsd JSON, UBX, a phone export: read by the capture reader's
    // foreign sources, not as NMEA text
    if crossride::capture::foreign::files::is_foreign(file) {
        return capture;
    }
    if Path::new(file).is_file() {
        return if starts_with_mcap_magic(file) {
            capture
        } else {
            Source::Log(file.to_string())
        };
    }
    let beside = |ext: &str| Path::new(&format!("{file}{ext}")).is_file();
    if !beside(".accel.csv") && !beside(".mcap") && beside(".gps.nmea") {
        return Source::Log(format!("{file}.gps.nmea"));
    }
    capture
}

fn starts_with_mcap_magic(file: &str) -> bool {
    use std::io::Read;
    let mut head = [0u8; 8];
    crossride::safe_io::open_regular(file).is_ok_and(|mut f| f.read_exact(&mut head).is_ok())
        && &head == crossride::capture::mcap_raw::MAGIC
}

/// Decode the source; a capture's logger clock is the reference for the
/// week rollover.
fn load(src: &Source) -> Result<NmeaReport, CliError> {
    match src {
        Source::Log(path) => {
            let bytes = crossride::safe_io::read_regular(path, u64::MAX)
                .map_err(|e| CliError::input(format!("{path}: {e}")))?;
            let text = String::from_utf8_lossy(&bytes);
            Ok(nmea::decode(&nmea::parse_log(&text, path)))
        }
        Source::Capture(path) => {
            let cap = super::read_capture(path)?;
            // the GPS of a damaged capture is incomplete: say so
            for w in crossride::capture::damage_warnings(&cap) {
                eprintln!("warning: {w}");
            }
            Ok(nmea::decode_capture(&cap))
        }
    }
}

/// `crossride gps`.
pub fn run_gps(a: GpsArgs) -> CliResult {
    let src = resolve(&a.file);
    let report = load(&src)?;
    let out = match (a.json, a.dropped) {
        (true, false) => {
            serde_json::to_string_pretty(&report.fixes).map_err(CliError::failed)? + "\n"
        }
        (true, true) => {
            serde_json::to_string_pretty(&report.dropped).map_err(CliError::failed)? + "\n"
        }
        (false, false) => table(&report.fixes),
        (false, true) => dropped_table(&report),
    };
    emit(&out)?;
    if !a.json {
        eprint!("{}", summary(&a.file, &report));
    }
    Ok(())
}

/// Write to stdout; a closed pipe (`crossride gps ... | head`) is not an
/// error, and must not panic as `print!` would.
fn emit(text: &str) -> CliResult {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::failure(format!("writing output: {e}")))
        }
        _ => Ok(()),
    }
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

/// The human list of dropped lines.
pub fn dropped_table(r: &NmeaReport) -> String {
    let mut out = format!("{:>6} {:<15} text\n", "line", "reason");
    for d in &r.dropped {
        out += &format!(
            "{:>6} {:<15} {}\n",
            d.line,
            d.reason.as_str(),
            d.text.escape_debug()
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
        // With the accelerometer file beside it, it is a capture.
        std::fs::write(dir.path().join("run1.accel.csv"), "").unwrap();
        assert_eq!(resolve(&stem), Source::Capture(stem.clone()));
    }
}
