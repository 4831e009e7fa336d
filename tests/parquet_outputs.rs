//! `passes --parquet`: the pass table as Parquet, read back with the
//! parquet crate's Arrow reader and held cell by cell to the CSV (the
//! golden `passes.csv` of the bundled 35-minute day, and `--csv` of the
//! 4-minute CSV pair), its types, `t_start_utc` against the capture's
//! `logger_start_utc`, and the output checks (never over an input). The
//! survey's two Parquet files are held to its golden CSVs in
//! `golden_outputs.rs`, which runs that survey already.
mod common;
#[path = "common/parquet_csv.rs"]
mod parquet_csv;

use parquet_csv::{assert_matches_csv, passes_types, timestamps};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    common::root()
}

/// Run `crossride` from the crate root: (exit code, stdout, stderr).
fn crossride(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossride"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn passes_parquet_is_the_golden_csv_typed() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("passes.parquet");
    let (code, _, err) = crossride(&[
        "passes",
        "fixtures/fieldday.mcap",
        "--catalog",
        "fixtures/fieldday.catalog.geojson",
        "--parquet",
        &s(&pq),
    ]);
    assert_eq!(code, 0, "{err}");
    let golden = std::fs::read_to_string(root().join("tests/golden/fieldday/passes.csv")).unwrap();
    let batches = assert_matches_csv(&pq, &golden, passes_types, &["t_start_utc"]);
    // every pass of the day has a window start, so a UTC one too: the
    // capture's logger start (as `info` reads it) plus t_start_s
    let (code, info, err) = crossride(&["info", "fixtures/fieldday.mcap", "--json"]);
    assert_eq!(code, 0, "{err}");
    let info: serde_json::Value = serde_json::from_str(&info).unwrap();
    let start = chrono::DateTime::parse_from_rfc3339(info["logger_start_utc"].as_str().unwrap())
        .unwrap()
        .timestamp_millis();
    let (_, rows) = parquet_csv::parse_csv(&golden);
    let ts = timestamps(&batches, 19);
    assert_eq!(ts.len(), 101);
    for (row, t) in rows.iter().zip(&ts) {
        let want = start + (row[4].parse::<f64>().unwrap() * 1000.0).round() as i64;
        let got = t.expect("a UTC window start");
        assert!((got - want).abs() <= 1, "{got} vs {want} ({})", row[4]);
    }
}

/// The logger start of a CSV capture, read from its header line as text.
fn logger_start_ms(accel_csv: &Path) -> i64 {
    let text = std::fs::read_to_string(accel_csv).unwrap();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("# logger_start_utc="))
        .expect("a logger_start_utc line");
    chrono::DateTime::parse_from_rfc3339(line)
        .unwrap()
        .timestamp_millis()
}

#[test]
fn passes_parquet_of_a_csv_pair_matches_its_csv_and_its_start() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("p.parquet");
    let (code, csv, err) = crossride(&[
        "passes",
        "fixtures/fieldday-4min",
        "--catalog",
        "fixtures/fieldday-4min.catalog.geojson",
        "--csv",
        "--parquet",
        &s(&pq),
    ]);
    assert_eq!(code, 0, "{err}");
    let batches = assert_matches_csv(&pq, &csv, passes_types, &["t_start_utc"]);
    let start = logger_start_ms(&root().join("fixtures/fieldday-4min.accel.csv"));
    let (header, rows) = parquet_csv::parse_csv(&csv);
    let j = header.iter().position(|h| h == "t_start_s").unwrap();
    let ts = timestamps(&batches, header.len());
    assert_eq!(ts.len(), rows.len());
    for (row, t) in rows.iter().zip(&ts) {
        let t_s: f64 = row[j].parse().unwrap();
        let want = start + (t_s * 1000.0).round() as i64;
        // the CSV's 4 decimals against the exact start: within 1 ms
        let got = t.expect("a UTC window start");
        assert!((got - want).abs() <= 1, "{got} vs {want} ({})", row[j]);
    }
}

#[test]
fn parquet_onto_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat.geojson");
    std::fs::copy(root().join("fixtures/fieldday-4min.catalog.geojson"), &cat).unwrap();
    let before = std::fs::read(&cat).unwrap();
    // the catalogue itself, and a hard link to it under another name
    let link = dir.path().join("link.parquet");
    std::fs::hard_link(&cat, &link).unwrap();
    for out in [&cat, &link] {
        let (code, _, err) = crossride(&[
            "passes",
            "fixtures/fieldday-4min",
            "--catalog",
            &s(&cat),
            "--parquet",
            &s(out),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("refusing to overwrite an input"), "{err}");
        assert_eq!(std::fs::read(&cat).unwrap(), before);
    }
    // a capture's file (the stem's accelerometer CSV)
    let stem = dir.path().join("day");
    for ext in ["accel.csv", "gps.nmea"] {
        std::fs::copy(
            root().join(format!("fixtures/fieldday-4min.{ext}")),
            dir.path().join(format!("day.{ext}")),
        )
        .unwrap();
    }
    let accel = dir.path().join("day.accel.csv");
    let accel_before = std::fs::read(&accel).unwrap();
    let (code, _, err) = crossride(&[
        "passes",
        &s(&stem),
        "--catalog",
        &s(&cat),
        "--parquet",
        &s(&accel),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the input"), "{err}");
    assert_eq!(std::fs::read(&accel).unwrap(), accel_before);
    // a folder that does not exist: refused before any work, nothing made
    let missing = dir.path().join("no/such/p.parquet");
    let (code, _, err) = crossride(&[
        "passes",
        &s(&stem),
        "--catalog",
        &s(&cat),
        "--parquet",
        &s(&missing),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not exist"), "{err}");
    assert!(!dir.path().join("no").exists());
}

/// The comparison itself fails where it should: a changed number, a value
/// where the CSV is empty, a category where text is expected, a column
/// missing (a file written with the library's table, against a CSV
/// written by hand).
#[test]
fn the_comparison_catches_a_changed_cell_a_null_and_a_type() {
    use crossride::columns::Table;
    use parquet_csv::Want;
    type Row = (&'static str, Option<f64>, Option<f64>);
    let csv = "name,x,y\nn1,1.25,\nn2,,0.5\n";
    let want = |c: &str| if c == "name" { Want::Text } else { Want::Float };
    let dir = tempfile::tempdir().unwrap();
    let write = |t: Table<'static, Row>, rows: &[Row]| {
        let p = dir.path().join("t.parquet");
        std::fs::write(&p, t.parquet(rows).unwrap()).unwrap();
        p
    };
    let table = || {
        Table::new()
            .text("name", |r: &Row| r.0.to_string())
            .float("x", Some(2), |r: &Row| r.1)
            .float("y", Some(1), |r: &Row| r.2)
    };
    let right = [("n1", Some(1.25), None), ("n2", None, Some(0.5))];
    assert_matches_csv(&write(table(), &right), csv, want, &[]);
    let fails =
        |p: PathBuf| std::panic::catch_unwind(|| assert_matches_csv(&p, csv, want, &[])).is_err();
    // 1.26 against the CSV's 1.25 (two decimals: 0.005 allowed)
    let changed = [("n1", Some(1.26), None), ("n2", None, Some(0.5))];
    assert!(fails(write(table(), &changed)));
    // a number where the CSV cell is empty
    let filled = [("n1", Some(1.25), Some(0.0)), ("n2", None, Some(0.5))];
    assert!(fails(write(table(), &filled)));
    // name as a category instead of text
    let cat = Table::new()
        .category("name", vec!["n1", "n2"], |r: &Row| Some(r.0))
        .float("x", Some(2), |r: &Row| r.1)
        .float("y", Some(1), |r: &Row| r.2);
    assert!(fails(write(cat, &right)));
    // a column left out
    let short =
        Table::new()
            .text("name", |r: &Row| r.0.to_string())
            .float("x", Some(2), |r: &Row| r.1);
    assert!(fails(write(short, &right)));
}
