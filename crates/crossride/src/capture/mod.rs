//! Capture model, readers and writers of the measurement set's formats
//! (`../shared/capture-format.md`): MCAP, and CSV + NMEA pairs.
//!
//! Main types: [`Capture`] (the model, [`model`]), [`CaptureError`],
//! [`McapWriteOptions`], [`Info`] (the `info` summary). Entry points:
//! [`read`] (a path or stem), [`read_mcap_bytes`] and [`read_csv_text`]
//! (parsers that do no I/O), [`write_mcap`], [`write_csv`].
//!
//! ```no_run
//! use crossride::capture::{self, ChannelName};
//! let cap = capture::read("survey/run1").unwrap(); // run1.accel.csv + run1.gps.nmea
//! let seat = cap.channel_mps2(ChannelName::Seat);
//! let t = cap.times_s();
//! assert_eq!(seat.len(), t.len());
//! capture::write_mcap(&cap, "run1.mcap".as_ref(), &Default::default()).unwrap();
//! ```
//!
//! Conversion is lossless: voltages are kept as the f64 their text reads as,
//! and each [`Block`] keeps how its numbers were written ([`NumFormat`]), so a
//! capture converts between the formats and back bit for bit.
pub mod assemble;
pub mod csv;
pub mod damage;
pub mod error;
pub mod info;
pub mod json;
pub mod mcap_raw;
pub mod mcap_read;
pub mod mcap_write;
pub mod meta;
pub mod model;
pub mod nmea;
pub mod numfmt;
pub mod series;

pub use csv::{read_csv_files, read_csv_text, write_csv};
pub use damage::{DamageCause, DamageEntry, Loss};
pub use error::{CaptureError, CaptureResult};
pub use info::{damage_warnings, info, Info};
pub use mcap_read::{read_mcap_bytes, read_mcap_file};
pub use mcap_write::{write_mcap, write_mcap_bytes, McapCompression, McapWriteOptions};
pub use model::*;

use std::path::Path;

/// How a capture argument resolved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CapturePath {
    /// An MCAP file.
    Mcap(String),
    /// A CSV pair, by stem (`STEM.accel.csv` + `STEM.gps.nmea`).
    CsvStem(String),
}

/// Resolve a capture argument: an `.mcap` file, a `NAME.accel.csv` (or
/// `NAME.gps.nmea`) path, or the `NAME` stem of either form.
pub fn resolve(path_or_stem: &str) -> CaptureResult<CapturePath> {
    let p = path_or_stem;
    let exists = |f: &str| Path::new(f).exists();
    if p.ends_with(".mcap") {
        if !exists(p) {
            return Err(CaptureError::NoSuchFile(p.to_string()));
        }
        return Ok(CapturePath::Mcap(p.to_string()));
    }
    for suffix in [".accel.csv", ".gps.nmea"] {
        if let Some(stem) = p.strip_suffix(suffix) {
            // the accelerometer file is the one a pair cannot do without
            if !exists(p) && !exists(&format!("{stem}.accel.csv")) {
                return Err(CaptureError::NoSuchFile(p.to_string()));
            }
            return Ok(CapturePath::CsvStem(stem.to_string()));
        }
    }
    if Path::new(p).is_file() {
        use std::io::Read;
        let mut head = [0u8; 8];
        let mut f = crate::safe_io::open_regular(p).map_err(|e| CaptureError::io(p, e))?;
        if f.read_exact(&mut head).is_ok() && &head == mcap_raw::MAGIC {
            return Ok(CapturePath::Mcap(p.to_string()));
        }
    }
    if Path::new(&format!("{p}.accel.csv")).is_file() {
        return Ok(CapturePath::CsvStem(p.to_string()));
    }
    if Path::new(&format!("{p}.mcap")).is_file() {
        return Ok(CapturePath::Mcap(format!("{p}.mcap")));
    }
    if Path::new(p).is_file() {
        return Err(CaptureError::NotACaptureFile(p.to_string()));
    }
    // after the stem forms: `run1` may be a folder beside `run1.accel.csv`
    if let Some(e) = crate::safe_io::refuse_non_regular(Path::new(p)) {
        return Err(CaptureError::io(p, e));
    }
    if Path::new(p).extension().is_some() {
        // a file name, not a stem: say plainly that it is not there
        return Err(CaptureError::NoSuchFile(p.to_string()));
    }
    Err(CaptureError::NotFound(p.to_string()))
}

/// Read a capture from disk: an `.mcap` file, a `NAME.accel.csv` path, or
/// the `NAME` stem (CSV pair first, then `NAME.mcap`).
///
/// # Errors
/// Missing files, malformed input (with file and line or byte), an MCAP file
/// that is not a capture (with its topics).
pub fn read(path_or_stem: &str) -> CaptureResult<Capture> {
    match resolve(path_or_stem)? {
        // a capture is as large as the day was long: no cap beyond being a
        // regular file
        CapturePath::Mcap(p) => mcap_read::read_mcap_file(&p),
        CapturePath::CsvStem(s) => read_csv_files(&s),
    }
}
