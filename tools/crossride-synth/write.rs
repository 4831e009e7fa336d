//! Writing a field day's files into a directory.
//!
//! The CSV pair is written here by the format's rules (capture-format.md); the
//! MCAP file by the library's writer once it exists.

use super::config::Format;
use super::generate::FieldDay;
use super::output::{capture_files, catalogue, json_text, truth};
use crossride::capture::Capture;
use std::fmt::Write as _;
use std::fs;
use std::io::{self, Write};
use std::path::Path;

/// The CSV header and rows of a capture.
pub fn accel_csv(c: &Capture) -> String {
    let mut s = String::with_capacity(c.samples() * 28 + 512);
    s.push_str("# crossride capture v1\n");
    let _ = writeln!(s, "# logger_start_utc={}", c.meta.logger_start_utc);
    s.push_str("# sample_rate_hz=1000\n");
    for (name, sensor) in [("seat", &c.seat), ("floor", &c.floor)] {
        if let Some(x) = sensor {
            let _ = writeln!(
                s,
                "# channel={name} sensitivity_mv_per_g={} zero_g_v={} range_g={} axis={} location={}",
                x.raw["sensitivity_mv_per_g"], x.raw["zero_g_v"], x.raw["range_g"], x.axis, x.location
            );
        }
    }
    if let Some(v) = &c.meta.vehicle {
        let _ = writeln!(s, "# vehicle={v}");
    }
    if let Some(m) = c.meta.driver_mass_kg {
        let _ = writeln!(s, "# driver_mass_kg={m}");
    }
    s.push_str("t_s,seat_v,floor_v\n");
    for b in &c.blocks {
        let i0 = (b.t0_s * 1000.0).round() as u64;
        for (k, (a, f)) in b.seat_v.iter().zip(&b.floor_v).enumerate() {
            let i = i0 + k as u64;
            let _ = writeln!(s, "{}.{:03},{a:.6},{f:.6}", i / 1000, i % 1000);
        }
    }
    s
}

/// The stamped NMEA log of a capture.
pub fn gps_nmea(c: &Capture) -> String {
    let mut s = String::with_capacity(c.nmea.len() * 80);
    for l in &c.nmea {
        let _ = writeln!(s, "{}\t{}", l.t_text.as_deref().unwrap_or(""), l.sentence);
    }
    s
}

fn write_file(path: &Path, text: &str) -> io::Result<()> {
    let mut f = io::BufWriter::new(fs::File::create(path)?);
    f.write_all(text.as_bytes())?;
    f.flush()
}

/// Write the capture, the catalogue and the truth as `dir/NAME.*`; returns the
/// file names written.
pub fn write_all(fd: &FieldDay, dir: &Path, name: &str, format: Format) -> io::Result<Vec<String>> {
    fs::create_dir_all(dir)?;
    let mut names = Vec::new();
    for path in capture_files(dir, name, format) {
        let file = path
            .file_name()
            .and_then(|f| f.to_str())
            .unwrap_or_default()
            .to_string();
        if file.ends_with(".accel.csv") {
            write_file(&path, &accel_csv(&fd.capture))?;
        } else if file.ends_with(".gps.nmea") {
            write_file(&path, &gps_nmea(&fd.capture))?;
        } else {
            write_mcap(fd, &path)?;
        }
        names.push(file);
    }
    let cat = format!("{name}.catalog.geojson");
    write_file(&dir.join(&cat), &json_text(&catalogue(&fd.scenario)))?;
    names.push(cat);
    let tname = format!("{name}.truth.json");
    let t = truth(fd, name, &names);
    write_file(&dir.join(&tname), &json_text(&t))?;
    Ok(names)
}

fn write_mcap(_fd: &FieldDay, path: &Path) -> io::Result<()> {
    Err(io::Error::new(
        io::ErrorKind::Unsupported,
        format!("{}: MCAP writer not available yet", path.display()),
    ))
}
