//! The survey's files: `report.json` ([`Survey`] as JSON, schema
//! `schemas/report.schema.json`), `passes.csv` (the `passes --csv` columns),
//! `crossings.csv` (one row per crossing), `crossings.geojson` (RFC 7946
//! FeatureCollection of points, WGS84, lon/lat order, severity, k and
//! advisory as properties) and `report.html` ([`super::html`]).
//!
//! [`write_all`] writes them into a folder; each writer also exists as a
//! function returning the text, so tests need no files. Errors are
//! [`ReportError`], naming the file.

use crate::comfort::classes::label_of;
use crate::places::table::csv_field;
use crate::survey::{CrossingReport, Survey, MODEL_SPEEDS_KMH};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A report file that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Writing a file or making the folder.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: String,
        /// What happened.
        message: String,
    },
}

/// The file names [`write_all`] writes, in order.
pub const FILES: [&str; 5] = [
    "report.json",
    "passes.csv",
    "crossings.csv",
    "crossings.geojson",
    "report.html",
];

fn opt(x: Option<f64>, digits: usize) -> String {
    x.filter(|v| v.is_finite())
        .map_or(String::new(), |v| format!("{v:.digits$}"))
}

/// `report.json`.
pub fn report_json(r: &Survey) -> String {
    // NaN is not JSON: serde_json writes null for non-finite floats.
    serde_json::to_string_pretty(r).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}")) + "\n"
}

/// `passes.csv`: the columns of `crossride passes --csv`.
pub fn passes_csv(r: &Survey) -> String {
    let mut s = String::from(crate::places::table::CSV_HEADER);
    s.push('\n');
    for p in &r.passes {
        s += &crate::places::table::csv_row(p);
        s.push('\n');
    }
    s
}

/// Header of `crossings.csv`.
pub fn crossings_csv_header() -> String {
    let mut h: Vec<String> = [
        "id",
        "name",
        "tracks",
        "lon_deg",
        "lat_deg",
        "rated_severity",
        "estimated_severity",
        "k",
        "k_ci95_lo",
        "k_ci95_hi",
        "k_source",
        "k_model",
        "passes_used",
        "passes_rejected",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for v in MODEL_SPEEDS_KMH {
        h.push(format!("awz_{v:.0}_kmh"));
        h.push(format!("awz_sd_{v:.0}_kmh"));
        h.push(format!("comfort_{v:.0}_kmh"));
    }
    h.extend(
        [
            "advisory_a_little_kmh",
            "advisory_fairly_kmh",
            "advisory_model_a_little_kmh",
            "advisory_model_fairly_kmh",
            "priority_rank",
        ]
        .map(String::from),
    );
    h.join(",")
}

fn crossing_row(c: &CrossingReport) -> String {
    let mut f = vec![
        csv_field(&c.id),
        csv_field(&c.name),
        c.tracks.to_string(),
        format!("{}", c.lon_deg),
        format!("{}", c.lat_deg),
        c.rated_severity.map_or("", |s| s.as_str()).to_string(),
        c.estimated_severity.map_or("", |s| s.as_str()).to_string(),
        opt(c.k, 4),
        opt(c.k_ci95.map(|x| x[0]), 4),
        opt(c.k_ci95.map(|x| x[1]), 4),
        c.k_source.as_str().to_string(),
        opt(c.k_model, 4),
        c.passes_used.to_string(),
        c.passes_rejected.to_string(),
    ];
    for v in MODEL_SPEEDS_KMH {
        let m = c.model.iter().find(|m| m.speed_kmh == v);
        f.push(opt(m.map(|m| m.awz_mean_mps2), 4));
        f.push(opt(m.map(|m| m.awz_sd_mps2), 4));
        f.push(m.map_or(String::new(), |m| label_of(m.comfort_class).to_string()));
    }
    f.push(opt(c.advisory_kmh.a_little_uncomfortable_kmh, 1));
    f.push(opt(c.advisory_kmh.fairly_uncomfortable_kmh, 1));
    f.push(opt(c.advisory_model_kmh.a_little_uncomfortable_kmh, 1));
    f.push(opt(c.advisory_model_kmh.fairly_uncomfortable_kmh, 1));
    f.push(c.priority_rank.to_string());
    f.join(",")
}

/// `crossings.csv`.
pub fn crossings_csv(r: &Survey) -> String {
    let mut s = crossings_csv_header();
    s.push('\n');
    for c in &r.crossings {
        s += &crossing_row(c);
        s.push('\n');
    }
    s
}

fn num(x: Option<f64>) -> Value {
    x.filter(|v| v.is_finite()).map_or(Value::Null, Value::from)
}

/// `crossings.geojson`: RFC 7946 FeatureCollection, one Point per crossing
/// at the catalogue's coordinates (`[lon, lat]`, WGS84; no `crs` member).
pub fn crossings_geojson(r: &Survey) -> Value {
    let features: Vec<Value> = r
        .crossings
        .iter()
        .map(|c| {
            let at = |speed_kmh: f64| {
                num(c
                    .model
                    .iter()
                    .find(|m| m.speed_kmh == speed_kmh)
                    .map(|m| m.awz_mean_mps2))
            };
            json!({
                "type": "Feature",
                "id": c.id,
                "geometry": {"type": "Point", "coordinates": [c.lon_deg, c.lat_deg]},
                "properties": {
                    "id": c.id,
                    "name": c.name,
                    "tracks": c.tracks,
                    "rated_severity": c.rated_severity,
                    "estimated_severity": c.estimated_severity,
                    "severity": c.estimated_severity.or(c.rated_severity),
                    "k": num(c.k),
                    "k_ci95_lo": num(c.k_ci95.map(|x| x[0])),
                    "k_ci95_hi": num(c.k_ci95.map(|x| x[1])),
                    "advisory_a_little_kmh": num(c.advisory_kmh.a_little_uncomfortable_kmh),
                    "advisory_fairly_kmh": num(c.advisory_kmh.fairly_uncomfortable_kmh),
                    "advisory_model_a_little_kmh": num(c.advisory_model_kmh.a_little_uncomfortable_kmh),
                    "advisory_model_fairly_kmh": num(c.advisory_model_kmh.fairly_uncomfortable_kmh),
                    "awz_30_kmh": at(30.0),
                    "passes_used": c.passes_used,
                    "priority_rank": c.priority_rank,
                }
            })
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

fn write(dir: &Path, name: &str, text: &str) -> Result<PathBuf, ReportError> {
    let p = dir.join(name);
    crate::safe_io::atomic_write(&p, text.as_bytes()).map_err(|e| ReportError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    })?;
    Ok(p)
}

/// Write every file of [`FILES`] into `dir` (created if missing), each
/// atomically: an earlier report's file is replaced whole or not at all.
/// Whether `dir` may be written (it holds no input, no earlier report unless
/// forced) is the caller's check: see `crossride survey`.
///
/// # Errors
/// [`ReportError::Io`] naming the file or folder.
pub fn write_all(dir: &Path, r: &Survey) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let geo = serde_json::to_string_pretty(&crossings_geojson(r)).unwrap_or_default() + "\n";
    Ok(vec![
        write(dir, FILES[0], &report_json(r))?,
        write(dir, FILES[1], &passes_csv(r))?,
        write(dir, FILES[2], &crossings_csv(r))?,
        write(dir, FILES[3], &geo)?,
        write(dir, FILES[4], &super::html::render(r))?,
    ])
}
