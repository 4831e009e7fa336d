//! The survey's files: `report.json` ([`Survey`] as JSON, schema
//! `schemas/report.schema.json`), `passes.csv` (the `passes --csv` columns),
//! `crossings.csv` (one row per crossing), `passes.parquet` and
//! `crossings.parquet` (the two CSVs' columns, typed: one table definition
//! each, [`crate::columns`]), `crossings.geojson` (RFC 7946
//! FeatureCollection of points, WGS84, lon/lat order, severity, k and
//! advisory as properties) and `report.html` ([`super::html`]).
//!
//! [`write_all`] writes them into a folder; each writer also exists as a
//! function returning the text, so tests need no files. Errors are
//! [`ReportError`], naming the file.

use crate::columns::{Table, TableError};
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
pub const FILES: [&str; 7] = [
    "report.json",
    "passes.csv",
    "crossings.csv",
    "passes.parquet",
    "crossings.parquet",
    "crossings.geojson",
    "report.html",
];

/// `report.json`.
pub fn report_json(r: &Survey) -> String {
    // NaN is not JSON: serde_json writes null for non-finite floats.
    serde_json::to_string_pretty(r).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}")) + "\n"
}

/// `passes.csv`: the columns of `crossride passes --csv`.
pub fn passes_csv(r: &Survey) -> String {
    crate::places::table::passes_csv(&r.passes)
}

/// The crossings table's columns, defined once for `crossings.csv` and
/// `crossings.parquet` ([`crate::columns`]): catalogue fields, k, passes,
/// the model at each of [`MODEL_SPEEDS_KMH`] and the advisories. A number
/// that is not finite is an empty cell (a null).
pub fn crossings_table() -> Table<'static, CrossingReport> {
    use crate::comfort::classes::{label_of, ComfortClass};
    use crate::places::Severity;
    use crate::survey::KSource;
    let severities: Vec<&'static str> = Severity::ALL.iter().map(|s| s.as_str()).collect();
    // the labels of label_of: the classes' ISO names and "unknown"
    let comfort: Vec<&'static str> = ComfortClass::ALL
        .iter()
        .map(|&c| label_of(Some(c)))
        .chain([label_of(None)])
        .collect();
    let mut t = Table::new()
        .text("id", |c: &CrossingReport| c.id.clone())
        .text("name", |c: &CrossingReport| c.name.clone())
        .int("tracks", |c: &CrossingReport| i64::from(c.tracks))
        .float("lon_deg", None, |c: &CrossingReport| Some(c.lon_deg))
        .float("lat_deg", None, |c: &CrossingReport| Some(c.lat_deg))
        .category(
            "rated_severity",
            severities.clone(),
            |c: &CrossingReport| c.rated_severity.map(|s| s.as_str()),
        )
        .category("estimated_severity", severities, |c: &CrossingReport| {
            c.estimated_severity.map(|s| s.as_str())
        })
        .float("k", Some(4), |c: &CrossingReport| finite(c.k))
        .float("k_ci95_lo", Some(4), |c: &CrossingReport| {
            finite(c.k_ci95.map(|x| x[0]))
        })
        .float("k_ci95_hi", Some(4), |c: &CrossingReport| {
            finite(c.k_ci95.map(|x| x[1]))
        })
        .category(
            "k_source",
            KSource::ALL.iter().map(|s| s.as_str()).collect(),
            |c: &CrossingReport| Some(c.k_source.as_str()),
        )
        .float("k_model", Some(4), |c: &CrossingReport| finite(c.k_model))
        .int("passes_used", |c: &CrossingReport| c.passes_used as i64)
        .int("passes_rejected", |c: &CrossingReport| {
            c.passes_rejected as i64
        });
    for v in MODEL_SPEEDS_KMH {
        t = t
            .float(
                format!("awz_{v:.0}_kmh"),
                Some(4),
                move |c: &CrossingReport| finite(model_at(c, v).map(|m| m.awz_mean_mps2)),
            )
            .float(
                format!("awz_sd_{v:.0}_kmh"),
                Some(4),
                move |c: &CrossingReport| finite(model_at(c, v).map(|m| m.awz_sd_mps2)),
            )
            .category(
                format!("comfort_{v:.0}_kmh"),
                comfort.clone(),
                move |c: &CrossingReport| model_at(c, v).map(|m| label_of(m.comfort_class)),
            );
    }
    t.float("advisory_a_little_kmh", Some(1), |c: &CrossingReport| {
        finite(c.advisory_kmh.a_little_uncomfortable_kmh)
    })
    .float("advisory_fairly_kmh", Some(1), |c: &CrossingReport| {
        finite(c.advisory_kmh.fairly_uncomfortable_kmh)
    })
    .float(
        "advisory_model_a_little_kmh",
        Some(1),
        |c: &CrossingReport| finite(c.advisory_model_kmh.a_little_uncomfortable_kmh),
    )
    .float(
        "advisory_model_fairly_kmh",
        Some(1),
        |c: &CrossingReport| finite(c.advisory_model_kmh.fairly_uncomfortable_kmh),
    )
    .int("priority_rank", |c: &CrossingReport| c.priority_rank as i64)
}

fn model_at(c: &CrossingReport, speed_kmh: f64) -> Option<&crate::survey::record::ModelPoint> {
    c.model.iter().find(|m| m.speed_kmh == speed_kmh)
}

fn finite(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

/// Header of `crossings.csv`.
pub fn crossings_csv_header() -> String {
    crossings_table().csv_header()
}

/// `crossings.csv`.
pub fn crossings_csv(r: &Survey) -> String {
    crossings_table().csv(&r.crossings)
}

/// `crossings.parquet`: the columns of `crossings.csv`, typed.
///
/// # Errors
/// [`TableError`] from the encoder.
pub fn crossings_parquet(r: &Survey) -> Result<Vec<u8>, TableError> {
    crossings_table().parquet(&r.crossings)
}

/// `passes.parquet`: the columns of `passes.csv`, typed, and
/// `t_start_utc` ([`crate::places::table::passes_table`]).
///
/// # Errors
/// [`TableError`] from the encoder.
pub fn passes_parquet(r: &Survey) -> Result<Vec<u8>, TableError> {
    crate::places::table::passes_parquet(
        &r.passes,
        r.captures.iter().filter_map(|c| c.summary.as_ref()),
    )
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

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, ReportError> {
    let p = dir.join(name);
    crate::safe_io::atomic_write(&p, bytes).map_err(|e| ReportError::Io {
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
    // Encoded before anything is written: an encoder's refusal leaves the
    // folder as it was.
    let parquet = |name: &str, b: Result<Vec<u8>, TableError>| {
        b.map_err(|e| ReportError::Io {
            path: dir.join(name).display().to_string(),
            message: e.to_string(),
        })
    };
    let passes_pq = parquet(FILES[3], passes_parquet(r))?;
    let crossings_pq = parquet(FILES[4], crossings_parquet(r))?;
    Ok(vec![
        write(dir, FILES[0], report_json(r).as_bytes())?,
        write(dir, FILES[1], passes_csv(r).as_bytes())?,
        write(dir, FILES[2], crossings_csv(r).as_bytes())?,
        write(dir, FILES[3], &passes_pq)?,
        write(dir, FILES[4], &crossings_pq)?,
        write(dir, FILES[5], geo.as_bytes())?,
        write(dir, FILES[6], super::html::render(r).as_bytes())?,
    ])
}
