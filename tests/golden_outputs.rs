//! The CLI's outputs on the bundled 35-minute fixture, byte for byte against
//! files written by the code before the typed-records change (issue #16):
//! `passes --json`, `passes --csv`, `calibrate --out`, `calibrate --passes`
//! (the passes JSON read back), `diagnose --json` and every file of
//! `survey --out` (report.json, report.html, passes.csv, crossings.csv,
//! crossings.geojson), and the survey's `passes.parquet` and
//! `crossings.parquet` cell by cell against its golden CSVs.
//!
//! One field is normalised: the `timings_s` object of report.json (wall-clock
//! seconds of each stage), whose numbers are replaced by 0 on both sides
//! before comparing. Everything else, paths included, is compared as
//! written: the commands are run from the crate root with relative paths, as
//! the golden files were made.
//!
//! To rewrite the golden files (only when an output is meant to change):
//! `CROSSRIDE_BLESS=1 cargo test --test golden_outputs`.
mod common;
#[path = "common/parquet_csv.rs"]
mod parquet_csv;

use std::path::{Path, PathBuf};
use std::process::Command;

const CAPTURE: &str = "fixtures/fieldday.mcap";
const CATALOG: &str = "fixtures/fieldday.catalog.geojson";

use common::root;

fn golden(rel: &str) -> PathBuf {
    root().join("tests/golden/fieldday").join(rel)
}

/// Run `crossride` from the crate root: (exit code, stdout bytes, stderr).
fn run(args: &[&str]) -> (i32, Vec<u8>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossride"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        out.stdout,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn run_ok(args: &[&str]) -> Vec<u8> {
    let (code, so, se) = run(args);
    assert_eq!(code, 0, "crossride {args:?}: exit {code}, stderr:\n{se}");
    so
}

/// Replace the numbers inside report.json's `"timings_s": { ... }` object
/// with 0 (one `"name": number` per line, as the report writes it).
fn normalise_timings(text: &[u8]) -> Vec<u8> {
    let s = String::from_utf8(text.to_vec()).expect("report.json is UTF-8");
    let mut out = String::with_capacity(s.len());
    let mut inside = false;
    for line in s.split_inclusive('\n') {
        if inside {
            let t = line.trim_start();
            if t.starts_with('}') {
                inside = false;
            } else if let Some(colon) = line.find("\": ") {
                let comma = if line.trim_end().ends_with(',') {
                    ","
                } else {
                    ""
                };
                let nl = if line.ends_with('\n') { "\n" } else { "" };
                out.push_str(&line[..colon + 3]);
                out.push('0');
                out.push_str(comma);
                out.push_str(nl);
                continue;
            }
        } else if line.trim_start().starts_with("\"timings_s\": {") {
            inside = true;
        }
        out.push_str(line);
    }
    out.into_bytes()
}

/// Compare `actual` with the golden file `rel`, reporting the first
/// differing line; with `CROSSRIDE_BLESS` set, write the golden file instead.
fn check(rel: &str, actual: &[u8], normalise: fn(&[u8]) -> Vec<u8>) {
    let path = golden(rel);
    if std::env::var_os("CROSSRIDE_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let want = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (want, got) = (normalise(&want), normalise(actual));
    if want == got {
        return;
    }
    let (wl, gl): (Vec<&[u8]>, Vec<&[u8]>) = (
        want.split(|b| *b == b'\n').collect(),
        got.split(|b| *b == b'\n').collect(),
    );
    let i = wl
        .iter()
        .zip(&gl)
        .position(|(a, b)| a != b)
        .unwrap_or(wl.len().min(gl.len()));
    let show = |l: Option<&&[u8]>| match l {
        Some(l) => {
            let s = String::from_utf8_lossy(l);
            if s.chars().count() > 400 {
                format!("{}…", s.chars().take(400).collect::<String>())
            } else {
                s.into_owned()
            }
        }
        None => "<end of file>".into(),
    };
    panic!(
        "{rel} differs from {} (actual {} bytes, golden {}); first difference at line {}:\n  golden: {}\n  actual: {}",
        path.display(),
        got.len(),
        want.len(),
        i + 1,
        show(wl.get(i)),
        show(gl.get(i)),
    );
}

fn same(b: &[u8]) -> Vec<u8> {
    b.to_vec()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn passes_json_and_csv() {
    let json = run_ok(&["passes", CAPTURE, "--catalog", CATALOG, "--json"]);
    check("passes.json", &json, same);
    let csv = run_ok(&["passes", CAPTURE, "--catalog", CATALOG, "--csv"]);
    check("passes.csv", &csv, same);
}

#[test]
fn survey_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("survey");
    let out_s = out.display().to_string();
    run_ok(&[
        "survey",
        CAPTURE,
        "--catalog",
        CATALOG,
        "--out",
        &out_s,
        "--quiet",
    ]);
    for f in [
        "report.json",
        "report.html",
        "passes.csv",
        "crossings.csv",
        "crossings.geojson",
    ] {
        let normalise = if f == "report.json" {
            normalise_timings
        } else {
            same
        };
        check(&format!("survey/{f}"), &read(&out.join(f)), normalise);
    }
    // The Parquet files are not golden bytes (the writer's version is in
    // them): their cells are held to the golden CSVs.
    let csv = |f: &str| String::from_utf8(read(&golden(&format!("survey/{f}")))).unwrap();
    let passes = parquet_csv::assert_matches_csv(
        &out.join("passes.parquet"),
        &csv("passes.csv"),
        parquet_csv::passes_types,
        &["t_start_utc"],
    );
    assert!(parquet_csv::timestamps(&passes, 19)
        .iter()
        .all(Option::is_some));
    parquet_csv::assert_matches_csv(
        &out.join("crossings.parquet"),
        &csv("crossings.csv"),
        parquet_csv::crossings_types,
        &[],
    );
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "crossings.csv",
            "crossings.geojson",
            "crossings.parquet",
            "passes.csv",
            "passes.parquet",
            "report.html",
            "report.json"
        ]
    );
}

#[test]
fn calibrate_from_captures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal.json");
    let out_s = out.display().to_string();
    run_ok(&["calibrate", CAPTURE, "--catalog", CATALOG, "--out", &out_s]);
    check("cal.json", &read(&out), same);
}

#[test]
fn calibrate_from_passes_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal.json");
    let out_s = out.display().to_string();
    run_ok(&[
        "calibrate",
        CAPTURE,
        "--catalog",
        CATALOG,
        "--passes",
        "tests/golden/fieldday/passes.json",
        "--out",
        &out_s,
    ]);
    check("cal-from-passes.json", &read(&out), same);
}

#[test]
fn diagnose_json() {
    let json = run_ok(&["diagnose", CAPTURE, "--catalog", CATALOG, "--json"]);
    check("diagnose.json", &json, same);
}

#[test]
fn normalise_timings_zeroes_only_the_timings() {
    let text = b"{\n  \"a\": 1.5,\n  \"timings_s\": {\n    \"x\": 0.25,\n    \"y\": 3e-5\n  },\n  \"b\": 2\n}\n";
    let want =
        b"{\n  \"a\": 1.5,\n  \"timings_s\": {\n    \"x\": 0,\n    \"y\": 0\n  },\n  \"b\": 2\n}\n";
    assert_eq!(
        String::from_utf8(normalise_timings(text)).unwrap(),
        String::from_utf8(want.to_vec()).unwrap()
    );
}
