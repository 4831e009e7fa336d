//! Phone exports: phyphox (`Accelerometer.csv`, `Location.csv`,
//! `meta/time.csv`) and Sensor Logger (`Accelerometer.csv` with
//! nanosecond epochs, `Location.csv`). The parser takes the export's files
//! by name and does no I/O; [`super::files`] reads a folder or a zip.
//!
//! phyphox writes either "CSV (comma, decimal point)" or "CSV (semicolon,
//! decimal comma)" by the user's choice, with the built-in experiment's
//! headers (`"Acceleration x (m/s^2)"`) or a custom one's (`"X (m/s^2)"`).
//! Its times are seconds since the experiment's start; `meta/time.csv`
//! ties that start to the phone's system clock when it is there.

use super::{Accel3, Fix, Source, SourceFormat};
use crate::capture::damage::{DamageCause, DamageEntry, Loss};
use crate::capture::error::{CaptureError, CaptureResult};
use chrono::{DateTime, TimeZone, Utc};

/// One file of an export: its path inside the export and its text.
pub struct ExportFile {
    /// Path inside the export, `/`-separated (`meta/time.csv`).
    pub name: String,
    /// The file's text.
    pub text: String,
}

/// Which app wrote an export, from its accelerometer file's header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhoneApp {
    /// phyphox.
    Phyphox,
    /// Sensor Logger (`time,seconds_elapsed,z,y,x`).
    SensorLogger,
}

/// The app that wrote `accel_head` (the first line of `Accelerometer.csv`).
pub fn app_of(accel_head: &str) -> Option<PhoneApp> {
    let h = header(accel_head.lines().next()?);
    if h.iter().any(|c| c == "seconds_elapsed") && h.iter().any(|c| c == "z") {
        return Some(PhoneApp::SensorLogger);
    }
    let has = |want: &str| h.iter().any(|c| axis_of(c) == Some(want));
    (h.first().is_some_and(|c| c.starts_with("time")) && has("x") && has("y") && has("z"))
        .then_some(PhoneApp::Phyphox)
}

/// The lower-cased, unquoted header cells of `line` (comma or semicolon).
fn header(line: &str) -> Vec<String> {
    let sep = if line.contains(';') { ';' } else { ',' };
    line.trim_start_matches('\u{feff}')
        .split(sep)
        .map(|c| c.trim().trim_matches('"').trim().to_lowercase())
        .collect()
}

/// `x`, `y` or `z` for a phyphox acceleration header
/// (`acceleration x (m/s^2)` or `x (m/s^2)`).
fn axis_of(cell: &str) -> Option<&'static str> {
    if !cell.contains("(m/s^2)") {
        return None;
    }
    let name = cell.split('(').next()?.trim();
    let name = name.strip_prefix("acceleration").unwrap_or(name).trim();
    match name {
        "x" => Some("x"),
        "y" => Some("y"),
        "z" => Some("z"),
        _ => None,
    }
}

/// The gyroscope's rows (time on the accelerometer's clock, rad/s) put
/// onto the accelerometer's sample times by linear interpolation (the
/// phone samples the two sensors apart); none where they do not cover the
/// accelerometer's span.
fn gyro_onto(a: &mut Accel3, rows: &[(f64, [f64; 3])], name: &str, notes: &mut Vec<String>) {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return;
    };
    let (Some(&t0), Some(&t1)) = (a.t_s.first(), a.t_s.last()) else {
        return;
    };
    // a second either side is as far as a gyroscope that starts late or
    // ends early is stretched
    if first.0 > t0 + 1.0 || last.0 < t1 - 1.0 || rows.windows(2).any(|w| w[1].0 < w[0].0) {
        notes.push(format!(
            "{name} does not cover the accelerometer's span in order: not used"
        ));
        return;
    }
    let mut j = 0;
    a.gyro_radps = a
        .t_s
        .iter()
        .map(|&t| {
            while j + 1 < rows.len() && rows[j + 1].0 < t {
                j += 1;
            }
            match rows.get(j + 1) {
                Some(&(tb, wb)) if tb > rows[j].0 => {
                    let f = ((t - rows[j].0) / (tb - rows[j].0)).clamp(0.0, 1.0);
                    std::array::from_fn(|k| rows[j].1[k] + f * (wb[k] - rows[j].1[k]))
                }
                _ => rows[j].1,
            }
        })
        .collect();
    notes.push(format!(
        "{} gyroscope rows from {name}, interpolated onto the accelerometer's times",
        rows.len()
    ));
}

/// A table: header cells and rows of numbers, with the rows that were not.
#[derive(Default)]
struct Table {
    cols: Vec<String>,
    rows: Vec<(usize, Vec<f64>)>,
}

/// Parse `text` (comma with decimal point, or semicolon with decimal
/// comma); a row that does not read as numbers goes to `damage`.
fn table(text: &str, file: &str, damage: &mut Vec<DamageEntry>, what: Which) -> Option<Table> {
    let mut lines = text.lines().enumerate();
    let (_, head) = lines.next()?;
    let semicolon = head.contains(';');
    let cols = header(head);
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = if semicolon {
            line.split(';').collect()
        } else {
            line.split(',').collect()
        };
        let parse = |c: &str| -> Option<f64> {
            let c = c.trim().trim_matches('"');
            let v = if semicolon {
                c.replace(',', ".").parse::<f64>().ok()
            } else {
                c.parse::<f64>().ok()
            };
            v.filter(|v| v.is_finite())
        };
        let vals: Option<Vec<f64>> = (cells.len() == cols.len())
            .then(|| cells.iter().map(|c| parse(c)).collect())
            .flatten();
        match vals {
            Some(v) => rows.push((i + 1, v)),
            None => {
                let cause = if cells.len() == cols.len() {
                    DamageCause::BadValue
                } else {
                    DamageCause::BadRow
                };
                let mut e = DamageEntry::new(cause, file, line);
                let n = (i + 1) as u64;
                e.lines = Some([n, n]);
                match what {
                    Which::Samples => e.samples_lost = Loss::Exact(1),
                    Which::Fixes => e.sentences_lost = Loss::Exact(1),
                }
                merge(damage, e);
            }
        }
    }
    Some(Table { cols, rows })
}

/// What a table's rows are, for the ledger's cost of a bad row.
#[derive(Clone, Copy)]
enum Which {
    Samples,
    Fixes,
}

/// Add `e` to the ledger, joined to the last entry when it continues it
/// (the same cause on the next line of the same file).
fn merge(damage: &mut Vec<DamageEntry>, e: DamageEntry) {
    if let Some(last) = damage.last_mut() {
        if let (Some([_, b]), Some([a, b2])) = (last.lines.as_mut(), e.lines) {
            if last.file == e.file && last.cause == e.cause && *b + 1 == a {
                *b = b2;
                last.samples_lost = add(last.samples_lost, e.samples_lost);
                last.sentences_lost = add(last.sentences_lost, e.sentences_lost);
                return;
            }
        }
    }
    damage.push(e);
}

fn add(a: Loss, b: Loss) -> Loss {
    match (a.exact(), b.exact()) {
        (Some(x), Some(y)) => Loss::Exact(x + y),
        _ => Loss::Unknown,
    }
}

fn col(t: &Table, pred: impl Fn(&str) -> bool) -> Option<usize> {
    t.cols.iter().position(|c| pred(c))
}

/// Read a phone export given its files. `origin` names the export (the
/// folder or the zip) in messages.
///
/// # Errors
/// [`CaptureError::Malformed`] when `Accelerometer.csv` is missing or its
/// header is neither app's.
pub fn read_phone(files: &[ExportFile], origin: &str) -> CaptureResult<Source> {
    let find = |name: &str| {
        files
            .iter()
            .find(|f| f.name.rsplit('/').next() == Some(name) || f.name == name)
    };
    let accel = find("Accelerometer.csv").ok_or_else(|| CaptureError::Malformed {
        file: origin.to_string(),
        line: 0,
        detail: "a phone export needs Accelerometer.csv".into(),
    })?;
    let app = app_of(&accel.text).ok_or_else(|| CaptureError::Malformed {
        file: format!("{origin}/{}", accel.name),
        line: 1,
        detail: format!(
            "header {:?} is neither phyphox's (\"Time (s)\",\"X (m/s^2)\",...) nor Sensor Logger's (time,seconds_elapsed,z,y,x)",
            accel.text.lines().next().unwrap_or("")
        ),
    })?;
    match app {
        PhoneApp::Phyphox => phyphox(files, origin, accel, &find),
        PhoneApp::SensorLogger => sensor_logger(origin, accel, &find),
    }
}

fn phyphox<'a>(
    _files: &[ExportFile],
    origin: &str,
    accel: &ExportFile,
    find: &dyn Fn(&str) -> Option<&'a ExportFile>,
) -> CaptureResult<Source> {
    let mut src = Source::new(SourceFormat::Phyphox, origin);
    let afile = format!("{origin}/{}", accel.name);
    let t = table(&accel.text, &afile, &mut src.damage, Which::Samples).unwrap_or_default();
    let it = col(&t, |c| c.starts_with("time")).unwrap_or(0);
    let axes: Vec<Option<usize>> = ["x", "y", "z"]
        .iter()
        .map(|a| col(&t, |c| axis_of(c) == Some(a)))
        .collect();
    let [Some(ix), Some(iy), Some(iz)] = axes[..] else {
        return Err(CaptureError::Malformed {
            file: afile,
            line: 1,
            detail: "no x, y and z acceleration columns".into(),
        });
    };
    let mut a = Accel3 {
        gyro_radps: Vec::new(),
        origin: accel.name.clone(),
        ..Accel3::default()
    };
    for (_, r) in &t.rows {
        a.t_s.push(r[it]);
        a.xyz_mps2.push([r[ix], r[iy], r[iz]]);
    }
    src.notes.push(format!(
        "phyphox export: {} accelerometer rows from {}",
        a.t_s.len(),
        accel.name
    ));
    if let Some(g) = find("Gyroscope.csv") {
        let gfile = format!("{origin}/{}", g.name);
        if let Some(gt) = table(&g.text, &gfile, &mut src.damage, Which::Samples) {
            let rad = |axis: &str| {
                col(&gt, |c| {
                    c.contains("(rad/s)")
                        && c.split('(')
                            .next()
                            .map(|n| n.trim().trim_start_matches("gyroscope").trim())
                            == Some(axis)
                })
            };
            if let (Some(it), Some(x), Some(y), Some(z)) = (
                col(&gt, |c| c.starts_with("time")),
                rad("x"),
                rad("y"),
                rad("z"),
            ) {
                let rows: Vec<(f64, [f64; 3])> = gt
                    .rows
                    .iter()
                    .map(|(_, r)| (r[it], [r[x], r[y], r[z]]))
                    .collect();
                gyro_onto(&mut a, &rows, &g.name, &mut src.notes);
            }
        }
    }
    src.accel = Some(a);
    if let Some(meta) = find("time.csv") {
        src.start_utc = start_of(&meta.text);
        match src.start_utc {
            Some(t) => src
                .notes
                .push(format!("start {} from {}", t.to_rfc3339(), meta.name)),
            None => src.notes.push(format!(
                "{} holds no START event: the start's UTC time is unknown",
                meta.name
            )),
        }
    } else {
        src.notes.push(
            "no meta/time.csv: the start's UTC time is unknown (times are the export's seconds)"
                .into(),
        );
    }
    if let Some(loc) = find("Location.csv") {
        let lfile = format!("{origin}/{}", loc.name);
        if let Some(t) = table(&loc.text, &lfile, &mut src.damage, Which::Fixes) {
            let it = col(&t, |c| c.starts_with("time"));
            let lat = col(&t, |c| c.starts_with("latitude"));
            let lon = col(&t, |c| c.starts_with("longitude"));
            // phyphox's "Location (GPS)" table has two sets of names:
            // `Height (m)` and `Velocity (m/s)` in older versions, and
            // `Altitude (m)` (above sea level, as NMEA's), `Altitude WGS84
            // (m)` (the ellipsoid's) and `Speed (m/s)` in the current one
            let h = col(&t, |c| c.starts_with("altitude ("))
                .or_else(|| col(&t, |c| c.starts_with("height")))
                .or_else(|| col(&t, |c| c.starts_with("altitude")));
            let v = col(&t, |c| c.starts_with("velocity") || c.starts_with("speed"));
            let dir = col(&t, |c| c.starts_with("direction"));
            if let (Some(it), Some(lat), Some(lon)) = (it, lat, lon) {
                for (line, r) in &t.rows {
                    // phyphox writes -1 for a speed or course it does not know
                    let known = |i: Option<usize>| i.map(|i| r[i]).filter(|v| *v >= 0.0);
                    src.fixes.push(Fix {
                        t_s: r[it],
                        utc: src
                            .start_utc
                            .map(|s| s + chrono::Duration::nanoseconds((r[it] * 1e9) as i64)),
                        lat_deg: r[lat],
                        lon_deg: r[lon],
                        alt_m: h.map(|i| r[i]),
                        speed_mps: known(v),
                        course_deg: known(dir),
                        valid: true,
                        position: format!("{} line {line}", loc.name),
                    });
                }
            }
        }
    } else {
        src.notes.push("no Location.csv: no GPS".into());
    }
    Ok(src)
}

/// The UTC time of the experiment's start from phyphox's `meta/time.csv`
/// (`"event","experiment time","system time","system time text"`: the
/// START row's system time, Unix seconds, at its experiment time).
fn start_of(text: &str) -> Option<DateTime<Utc>> {
    for line in text.lines().skip(1) {
        let sep = if line.contains(';') { ';' } else { ',' };
        let cells: Vec<String> = line
            .split(sep)
            .map(|c| c.trim().trim_matches('"').to_string())
            .collect();
        if cells.first().map(String::as_str) != Some("START") || cells.len() < 3 {
            continue;
        }
        let num = |c: &str| -> Option<f64> {
            let c = if sep == ';' {
                c.replace(',', ".")
            } else {
                c.into()
            };
            c.parse::<f64>().ok().filter(|v| v.is_finite())
        };
        let (exp, sys) = (num(&cells[1])?, num(&cells[2])?);
        let t0 = sys - exp;
        let secs = t0.floor();
        let nanos = ((t0 - secs) * 1e9).round() as u32;
        return Utc
            .timestamp_opt(secs as i64, nanos.min(999_999_999))
            .single();
    }
    None
}

fn sensor_logger<'a>(
    origin: &str,
    accel: &ExportFile,
    find: &dyn Fn(&str) -> Option<&'a ExportFile>,
) -> CaptureResult<Source> {
    let mut src = Source::new(SourceFormat::SensorLogger, origin);
    let afile = format!("{origin}/{}", accel.name);
    let t = table(&accel.text, &afile, &mut src.damage, Which::Samples).unwrap_or_default();
    let need = |name: &str, t: &Table, file: &str| {
        col(t, |c| c == name).ok_or_else(|| CaptureError::Malformed {
            file: file.to_string(),
            line: 1,
            detail: format!("no {name} column"),
        })
    };
    let (itime, ix, iy, iz) = (
        need("time", &t, &afile)?,
        need("x", &t, &afile)?,
        need("y", &t, &afile)?,
        need("z", &t, &afile)?,
    );
    // `time` is the phone's Unix time in ns: the first row is the start,
    // and the sample times are taken from it (`seconds_elapsed` is
    // rounded in some versions)
    let t0_ns = t.rows.first().map(|(_, r)| r[itime]);
    src.start_utc = t0_ns.and_then(|ns| {
        let secs = (ns / 1e9).floor();
        Utc.timestamp_opt(
            secs as i64,
            (ns - secs * 1e9).round().clamp(0.0, 999_999_999.0) as u32,
        )
        .single()
    });
    // Accelerometer.csv is gravity removed in Sensor Logger (the user's
    // acceleration); TotalAcceleration.csv is the one with gravity, which
    // the vertical is found from
    let mut a = Accel3 {
        gyro_radps: Vec::new(),
        origin: accel.name.clone(),
        ..Accel3::default()
    };
    let (rows, name) = match find("TotalAcceleration.csv") {
        Some(tot) => {
            let f = format!("{origin}/{}", tot.name);
            let tt = table(&tot.text, &f, &mut src.damage, Which::Samples);
            (tt, tot.name.clone())
        }
        None => (None, accel.name.clone()),
    };
    let (t_used, ix, iy, iz, itime) = match rows {
        Some(tt) => {
            let f = format!("{origin}/{name}");
            let idx = (
                need("time", &tt, &f)?,
                need("x", &tt, &f)?,
                need("y", &tt, &f)?,
                need("z", &tt, &f)?,
            );
            (tt, idx.1, idx.2, idx.3, idx.0)
        }
        None => {
            src.notes.push(
                "no TotalAcceleration.csv: Accelerometer.csv has gravity removed, so the vertical cannot be found from it; its z axis is taken as vertical"
                    .into(),
            );
            (t, ix, iy, iz, itime)
        }
    };
    let t0 = t0_ns.unwrap_or(0.0);
    for (_, r) in &t_used.rows {
        a.t_s.push((r[itime] - t0) * 1e-9);
        a.xyz_mps2.push([r[ix], r[iy], r[iz]]);
    }
    a.origin = name;
    if let Some(g) = find("Gyroscope.csv") {
        let gfile = format!("{origin}/{}", g.name);
        if let Some(gt) = table(&g.text, &gfile, &mut src.damage, Which::Samples) {
            let c = |n: &str| col(&gt, |c| c == n);
            if let (Some(it), Some(x), Some(y), Some(z)) = (c("time"), c("x"), c("y"), c("z")) {
                let rows: Vec<(f64, [f64; 3])> = gt
                    .rows
                    .iter()
                    .map(|(_, r)| ((r[it] - t0) * 1e-9, [r[x], r[y], r[z]]))
                    .collect();
                gyro_onto(&mut a, &rows, &g.name, &mut src.notes);
            }
        }
    }
    src.accel = Some(a);
    if let Some(loc) = find("Location.csv") {
        let lfile = format!("{origin}/{}", loc.name);
        if let Some(t) = table(&loc.text, &lfile, &mut src.damage, Which::Fixes) {
            let c = |n: &str| col(&t, |c| c == n);
            if let (Some(it), Some(lat), Some(lon)) = (c("time"), c("latitude"), c("longitude")) {
                for (line, r) in &t.rows {
                    let known = |i: Option<usize>| i.map(|i| r[i]).filter(|v| *v >= 0.0);
                    let ns = r[it];
                    let secs = (ns / 1e9).floor();
                    src.fixes.push(Fix {
                        t_s: (ns - t0) * 1e-9,
                        utc: Utc
                            .timestamp_opt(
                                secs as i64,
                                (ns - secs * 1e9).round().clamp(0.0, 999_999_999.0) as u32,
                            )
                            .single(),
                        lat_deg: r[lat],
                        lon_deg: r[lon],
                        alt_m: c("altitude").map(|i| r[i]),
                        speed_mps: known(c("speed")),
                        course_deg: known(c("bearing")),
                        valid: true,
                        position: format!("{} line {line}", loc.name),
                    });
                }
            }
        }
    }
    Ok(src)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> ExportFile {
        ExportFile {
            name: name.into(),
            text: text.into(),
        }
    }

    #[test]
    fn both_phyphox_headers_and_both_separators_read_alike() {
        let comma = "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\",\"Acceleration z (m/s^2)\"\n0.0,0.1,0.2,9.8\n1.0E-2,0.1,0.2,9.7\n";
        let semi = "\"Time (s)\";\"X (m/s^2)\";\"Y (m/s^2)\";\"Z (m/s^2)\"\n0,0;0,1;0,2;9,8\n1,0E-2;0,1;0,2;9,7\n";
        let a = read_phone(&[file("Accelerometer.csv", comma)], "e").unwrap();
        let b = read_phone(&[file("Accelerometer.csv", semi)], "e").unwrap();
        assert_eq!(
            a.accel,
            Some(Accel3 {
                gyro_radps: Vec::new(),
                origin: "Accelerometer.csv".into(),
                ..b.accel.clone().unwrap()
            })
        );
        let acc = a.accel.unwrap();
        assert_eq!(acc.t_s, [0.0, 0.01]);
        assert_eq!(acc.xyz_mps2[1], [0.1, 0.2, 9.7]);
        assert!(a.damage.is_empty());
    }

    #[test]
    fn the_start_comes_from_meta_time_and_unknown_speeds_are_none() {
        let acc = "\"Time (s)\",\"X (m/s^2)\",\"Y (m/s^2)\",\"Z (m/s^2)\"\n0,0,0,9.8\n";
        let loc = "\"Time (s)\",\"Latitude (°)\",\"Longitude (°)\",\"Height (m)\",\"Velocity (m/s)\",\"Direction (°)\"\n0.5,47.1,17.6,115.0,-1,-1\n1.5,47.2,17.7,116.0,12.5,90\n";
        let time = "\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",0.000000000E0,1.600000000E9,\"2020-09-13 12:26:40.000 UTC+00:00\"\n";
        let s = read_phone(
            &[
                file("Accelerometer.csv", acc),
                file("Location.csv", loc),
                file("meta/time.csv", time),
            ],
            "e",
        )
        .unwrap();
        assert_eq!(s.start_utc.unwrap().timestamp(), 1_600_000_000);
        assert_eq!(s.fixes.len(), 2);
        assert_eq!(s.fixes[0].speed_mps, None);
        assert_eq!(s.fixes[1].speed_mps, Some(12.5));
        assert_eq!(
            s.fixes[1].utc.unwrap().timestamp_millis(),
            1_600_000_001_500
        );
    }

    #[test]
    fn the_current_location_headers_give_altitude_and_speed() {
        let acc = "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\",\"Acceleration z (m/s^2)\",\"Absolute acceleration (m/s^2)\"\n0.000000000E0,0.000000000E0,0.000000000E0,9.800000000E0,9.800000000E0\n";
        let loc = "\"Time (s)\",\"Latitude (°)\",\"Longitude (°)\",\"Altitude (m)\",\"Altitude WGS84 (m)\",\"Speed (m/s)\",\"Direction (°)\",\"Distance (km)\",\"Horizontal Accuracy (m)\",\"Vertical Accuracy (m)\",\"Satellites\"\n1.000000000E0,4.037214945E1,3.349421988E1,1.150000000E2,1.450000000E2,5.640000000E0,3.574000000E2,0.000000000E0,4.000000000E0,6.000000000E0,1.200000000E1\n";
        let s = read_phone(
            &[file("Accelerometer.csv", acc), file("Location.csv", loc)],
            "e",
        )
        .unwrap();
        assert!(s.damage.is_empty(), "{:?}", s.damage);
        assert_eq!(s.accel.unwrap().xyz_mps2, [[0.0, 0.0, 9.8]]);
        let f = &s.fixes[0];
        assert_eq!((f.lat_deg, f.lon_deg), (40.37214945, 33.49421988));
        assert_eq!(f.alt_m, Some(115.0), "above sea level, not the ellipsoid");
        assert_eq!(f.speed_mps, Some(5.64));
        assert_eq!(f.course_deg, Some(357.4));
    }

    #[test]
    fn a_bad_row_is_in_the_ledger_with_its_line() {
        let acc = "\"Time (s)\",\"X (m/s^2)\",\"Y (m/s^2)\",\"Z (m/s^2)\"\n0,0,0,9.8\n0.01,x,0,9.8\n0.02,0,0\n0.03,0,0,9.8\n";
        let s = read_phone(&[file("Accelerometer.csv", acc)], "e").unwrap();
        assert_eq!(s.accel.unwrap().t_s, [0.0, 0.03]);
        let causes: Vec<_> = s.damage.iter().map(|d| (d.cause, d.lines)).collect();
        assert_eq!(
            causes,
            [
                (DamageCause::BadValue, Some([3, 3])),
                (DamageCause::BadRow, Some([4, 4]))
            ]
        );
    }

    #[test]
    fn sensor_logger_times_are_nanosecond_epochs() {
        let acc = "time,seconds_elapsed,z,y,x\n1600000000000000000,0,0.1,0.2,0.3\n1600000000010000000,0.01,0.1,0.2,0.3\n";
        let tot = "time,seconds_elapsed,z,y,x\n1600000000000000000,0,9.8,0.2,0.3\n1600000000010000000,0.01,9.7,0.2,0.3\n";
        let s = read_phone(
            &[
                file("Accelerometer.csv", acc),
                file("TotalAcceleration.csv", tot),
            ],
            "e",
        )
        .unwrap();
        assert_eq!(s.format, SourceFormat::SensorLogger);
        assert_eq!(s.start_utc.unwrap().timestamp(), 1_600_000_000);
        let a = s.accel.unwrap();
        // an f64 holds a nanosecond epoch of 2020 to 256 ns
        assert!((a.t_s[1] - 0.01).abs() < 1e-6, "{}", a.t_s[1]);
        assert_eq!(a.xyz_mps2[1], [0.3, 0.2, 9.7]);
    }
}
