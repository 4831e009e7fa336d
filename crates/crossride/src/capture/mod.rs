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
pub mod foreign;
pub mod info;
pub mod json;
pub mod live;
mod mapped;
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
pub use numfmt::use_reference_paths;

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
/// the `NAME` stem (CSV pair first, then `NAME.mcap`); or a source in
/// another format ([`foreign`]: a ROS 2 bag, a phone export, a GPS-only
/// log), found by its content.
///
/// # Errors
/// Missing files, malformed input (with file and line or byte), an MCAP file
/// that is not a capture (with its topics).
pub fn read(path_or_stem: &str) -> CaptureResult<Capture> {
    read_with(path_or_stem, &ReadOptions::default())
}

/// How [`read_with`] reads what is not the measurement set's own format.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// A GPS source to pair with the capture (gpsd JSON, UBX or an NMEA
    /// log): its fixes replace the capture's, placed on its clock by UTC.
    pub gps: Option<String>,
    /// The foreign readers' choices (a bag's topics).
    pub foreign: foreign::files::ForeignOptions,
    /// Where a foreign source's single accelerometer sat.
    pub mapping: foreign::to_capture::Mapping,
    /// Read the file as a generic CSV with this column map (`--columns`).
    pub columns: Option<foreign::columns::ColumnMap>,
}

/// [`read`] with options.
///
/// # Errors
/// As [`read`], and for the GPS source.
pub fn read_with(path_or_stem: &str, opts: &ReadOptions) -> CaptureResult<Capture> {
    use foreign::files::{read_foreign, sniff_dir, sniff_file, ForeignPath};
    let p = path_or_stem;
    if let Some(map) = &opts.columns {
        let bytes =
            crate::safe_io::read_regular(p, u64::MAX).map_err(|e| CaptureError::io(p, e))?;
        let mut cap = foreign::columns::read_mapped_csv(&String::from_utf8_lossy(&bytes), p, map)?;
        if let Some(g) = &opts.gps {
            pair_gps_file(&mut cap, g)?;
        }
        return Ok(cap);
    }
    let sniffed = if Path::new(p).is_dir() {
        sniff_dir(p)
    } else if Path::new(p).is_file() {
        sniff_file(p, &head_of(p)?)
    } else {
        None
    };
    let mut cap = match sniffed {
        Some(fp) => {
            let src = read_foreign(&fp, &opts.foreign)?;
            foreign::to_capture::to_capture(&src, &opts.mapping)
        }
        None => match read_native(p) {
            // a ROS 2 bag is an MCAP file too: asked only once the
            // capture reader has refused it, so a capture costs nothing
            Err(CaptureError::NotACapture {
                file,
                has,
                lacks,
                note,
            }) if foreign::files::is_ros2_file(&file) => {
                match read_foreign(&ForeignPath::Ros2(vec![file.clone()]), &opts.foreign) {
                    Ok(src) => foreign::to_capture::to_capture(&src, &opts.mapping),
                    // neither reader can use it: say what each lacks
                    Err(CaptureError::NotACapture {
                        lacks: ros2_lacks,
                        note: ros2_note,
                        ..
                    }) => {
                        return Err(CaptureError::NotACapture {
                            file,
                            has,
                            lacks: lacks.into_iter().chain(ros2_lacks).collect(),
                            note: format!("{note}{ros2_note}"),
                        })
                    }
                    Err(e) => return Err(e),
                }
            }
            other => other?,
        },
    };
    if let Some(g) = &opts.gps {
        pair_gps_file(&mut cap, g)?;
    }
    Ok(cap)
}

/// The first 4 KiB of the file `p`.
fn head_of(p: &str) -> CaptureResult<Vec<u8>> {
    use std::io::Read;
    let f = crate::safe_io::open_regular(p).map_err(|e| CaptureError::io(p, e))?;
    let mut head = Vec::with_capacity(4096);
    f.take(4096)
        .read_to_end(&mut head)
        .map_err(|e| CaptureError::io(p, e))?;
    Ok(head)
}

/// Pair `cap` with the GPS source `g`: gpsd JSON or UBX by content, else
/// an NMEA log (stamped or plain).
fn pair_gps_file(cap: &mut Capture, g: &str) -> CaptureResult<()> {
    use foreign::files::{read_foreign, sniff_file, ForeignPath};
    if !Path::new(g).is_file() {
        return Err(CaptureError::NoSuchFile(g.to_string()));
    }
    match sniff_file(g, &head_of(g)?) {
        Some(fp @ ForeignPath::Gps(..)) => {
            let src = read_foreign(&fp, &Default::default())?;
            foreign::to_capture::pair_gps(cap, &src);
        }
        _ => {
            let text = std::fs::read_to_string(g).map_err(|e| CaptureError::io(g, e))?;
            cap.nmea = nmea::parse_log(&text, g);
            let o = cap
                .origin
                .get_or_insert_with(foreign::to_capture::Origin::default);
            o.gps_file = Some(g.to_string());
        }
    }
    Ok(())
}

/// The measurement set's own formats.
fn read_native(path_or_stem: &str) -> CaptureResult<Capture> {
    match resolve(path_or_stem)? {
        // a capture is as large as the day was long: no cap beyond being a
        // regular file
        CapturePath::Mcap(p) => mcap_read::read_mcap_file(&p),
        CapturePath::CsvStem(s) => read_csv_files(&s),
    }
}
