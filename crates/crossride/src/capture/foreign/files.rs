//! The I/O side of the foreign readers: which format a path holds, found
//! by its content (not only its name), and the bytes handed to the parser.

use super::phone::{self, ExportFile};
use super::{ros2, Source, SourceFormat};
use crate::capture::error::{CaptureError, CaptureResult};
use std::path::Path;

/// What a foreign path holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ForeignPath {
    /// A ROS 2 bag: an `.mcap` file, or a rosbag2 folder's `.mcap` files.
    Ros2(Vec<String>),
    /// A phone export: a folder.
    PhoneFolder(String),
    /// A phone export: a zip.
    PhoneZip(String),
    /// A GPS-only source (gpsd JSON, UBX).
    Gps(String, SourceFormat),
}

/// The format of a regular file by its first bytes, if foreign.
pub fn sniff_file(path: &str, head: &[u8]) -> Option<ForeignPath> {
    if head.starts_with(crate::capture::mcap_raw::MAGIC) {
        return None; // decided on the whole file: see `is_ros2_file`
    }
    if head.starts_with(b"PK\x03\x04") {
        return Some(ForeignPath::PhoneZip(path.into()));
    }
    if super::ubx::looks_like_ubx(head) {
        return Some(ForeignPath::Gps(path.into(), SourceFormat::Ubx));
    }
    if super::gpsd_json::looks_like_gpsd_json(head) {
        return Some(ForeignPath::Gps(path.into(), SourceFormat::GpsdJson));
    }
    None
}

/// Whether the MCAP file at `path` is a ROS 2 bag (not a crossride
/// capture).
pub fn is_ros2_file(path: &str) -> bool {
    let Ok(f) = crate::safe_io::open_regular(path) else {
        return false;
    };
    // SAFETY: the map is read-only and dropped before returning; a file
    // changed under it gives wrong bytes, which the sniff tolerates.
    match unsafe { memmap2::Mmap::map(&f) } {
        Ok(m) => ros2::looks_like_ros2(&m),
        Err(_) => false,
    }
}

/// The format of a folder: a phone export (an `Accelerometer.csv`) or a
/// rosbag2 folder (`metadata.yaml` beside `.mcap` files).
pub fn sniff_dir(path: &str) -> Option<ForeignPath> {
    let p = Path::new(path);
    if p.join("Accelerometer.csv").is_file() {
        return Some(ForeignPath::PhoneFolder(path.into()));
    }
    if p.join("metadata.yaml").is_file() {
        let mut files: Vec<String> = std::fs::read_dir(p)
            .ok()?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|f| f.extension().is_some_and(|x| x == "mcap"))
            .map(|f| f.display().to_string())
            .collect();
        files.sort();
        if !files.is_empty() {
            return Some(ForeignPath::Ros2(files));
        }
    }
    None
}

/// How the foreign readers are steered.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForeignOptions {
    /// The bag's topics.
    pub topics: ros2::TopicChoice,
}

/// Read a foreign source.
///
/// # Errors
/// Unreadable files, and what the parsers refuse.
pub fn read_foreign(fp: &ForeignPath, opts: &ForeignOptions) -> CaptureResult<Source> {
    match fp {
        ForeignPath::Ros2(files) => {
            let mut parts = Vec::new();
            for f in files {
                let file = crate::safe_io::open_regular(f).map_err(|e| CaptureError::io(f, e))?;
                // SAFETY: read-only map, dropped at the end of the scope.
                let m = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| CaptureError::io(f, e))?;
                parts.push(ros2::read_ros2_bytes(&m, f, &opts.topics)?);
            }
            Ok(join(parts))
        }
        ForeignPath::PhoneFolder(dir) => {
            let mut files = Vec::new();
            for name in [
                "Accelerometer.csv",
                "Location.csv",
                "Gyroscope.csv",
                "TotalAcceleration.csv",
                "meta/time.csv",
            ] {
                let p = Path::new(dir).join(name);
                if p.is_file() {
                    let text = std::fs::read_to_string(&p)
                        .map_err(|e| CaptureError::io(p.display().to_string(), e))?;
                    files.push(ExportFile {
                        name: name.into(),
                        text,
                    });
                }
            }
            phone::read_phone(&files, dir)
        }
        ForeignPath::PhoneZip(zip) => phone::read_phone(&unzip(zip)?, zip),
        ForeignPath::Gps(f, format) => {
            let bytes = std::fs::read(f).map_err(|e| CaptureError::io(f, e))?;
            Ok(match format {
                SourceFormat::Ubx => super::ubx::read_ubx(&bytes, f),
                _ => super::gpsd_json::read_gpsd_json(&String::from_utf8_lossy(&bytes), f),
            })
        }
    }
}

/// The CSV files of a phone export's zip (any folder depth: phyphox puts
/// them at the top, a re-zipped folder one level down).
fn unzip(path: &str) -> CaptureResult<Vec<ExportFile>> {
    let f = crate::safe_io::open_regular(path).map_err(|e| CaptureError::io(path, e))?;
    let bad = |e: zip::result::ZipError| CaptureError::Malformed {
        file: path.into(),
        line: 0,
        detail: format!("not a readable zip: {e}"),
    };
    let mut z = zip::ZipArchive::new(f).map_err(bad)?;
    let mut out = Vec::new();
    for i in 0..z.len() {
        let mut e = z.by_index(i).map_err(bad)?;
        let name = e.name().to_string();
        if !name.ends_with(".csv") {
            continue;
        }
        let mut text = String::new();
        use std::io::Read;
        e.read_to_string(&mut text)
            .map_err(|err| CaptureError::io(format!("{path}:{name}"), err))?;
        // `meta/time.csv` is found by its last two parts
        let short = name
            .rsplit('/')
            .take(2)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect::<Vec<_>>()
            .join("/");
        let name = if short.starts_with("meta/") {
            short
        } else {
            name.rsplit('/').next().unwrap_or(&name).to_string()
        };
        out.push(ExportFile { name, text });
    }
    Ok(out)
}

/// The sources of one bag's files as one, on the first file's clock
/// (each file's times are since its own first stamp; their UTC starts
/// place them).
fn join(mut parts: Vec<Source>) -> Source {
    if parts.len() == 1 {
        return parts.remove(0);
    }
    let start = parts.iter().filter_map(|p| p.start_utc).min();
    let mut out = Source::new(SourceFormat::Ros2Mcap, &parts[0].file);
    out.start_utc = start;
    let mut accel: Option<super::Accel3> = None;
    for p in parts {
        let off = match (start, p.start_utc) {
            (Some(a), Some(b)) => (b - a).num_nanoseconds().unwrap_or(0) as f64 * 1e-9,
            _ => 0.0,
        };
        if let Some(a) = p.accel {
            let acc = accel.get_or_insert_with(|| super::Accel3 {
                origin: a.origin.clone(),
                ..Default::default()
            });
            acc.t_s.extend(a.t_s.iter().map(|t| t + off));
            acc.xyz_mps2.extend(a.xyz_mps2);
            acc.gyro_radps.extend(a.gyro_radps);
        }
        out.fixes.extend(p.fixes.into_iter().map(|mut f| {
            f.t_s += off;
            f
        }));
        out.damage.extend(p.damage);
        out.notes.extend(p.notes);
    }
    // a gyroscope for the whole capture or none (a part without one)
    if let Some(a) = accel
        .as_mut()
        .filter(|a| a.gyro_radps.len() != a.xyz_mps2.len())
    {
        a.gyro_radps.clear();
    }
    out.accel = accel;
    out
}

/// Whether `path` is a foreign source found by its content (a folder, a
/// zip, gpsd JSON, UBX; a ROS 2 bag is an MCAP file and asked for apart).
pub fn is_foreign(path: &str) -> bool {
    let p = Path::new(path);
    if p.is_dir() {
        return sniff_dir(path).is_some();
    }
    let mut head = Vec::new();
    crate::safe_io::open_regular(path).is_ok_and(|f| {
        use std::io::Read;
        f.take(4096).read_to_end(&mut head).is_ok()
    }) && sniff_file(path, &head).is_some()
}
