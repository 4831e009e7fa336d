//! `crossride info` and `crossride convert` end to end, on the sample
//! capture and the foreign MCAP files.
mod common;

use common::{sample_stem, shared};
use std::process::Command;

fn crossride(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossride"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn info_json(capture: &str) -> serde_json::Value {
    let (code, out, err) = crossride(&["info", capture, "--json"]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn info_agrees_between_the_two_forms_of_the_sample() {
    let stem = sample_stem();
    let m = info_json(&format!("{stem}.mcap"));
    let c = info_json(&stem);
    for key in [
        "duration_s",
        "sample_rate_hz",
        "samples",
        "dropouts",
        "clipped",
        "truncated",
        "gps",
        "warnings",
        "channels",
    ] {
        assert_eq!(m[key], c[key], "{key}");
    }
    assert_eq!(
        (m["format"].as_str(), c["format"].as_str()),
        (Some("mcap"), Some("csv"))
    );
    assert_eq!(m["samples"], 240_587);
    assert_eq!(m["truncated"], false);
    let g = &m["gps"];
    for key in [
        "sentences",
        "bad_checksum",
        "fixes",
        "valid_fixes",
        "first_utc",
        "last_utc",
    ] {
        assert!(!g[key].is_null(), "gps.{key}");
    }
    // 720 lines in sample-30kmh.gps.nmea, the first RMC at 09:30:01, the last at 09:34:00
    assert_eq!(g["sentences"], 720);
    assert_eq!(g["first_utc"], "2021-06-14T09:30:01.000Z");
    assert_eq!(g["last_utc"], "2021-06-14T09:34:00.000Z");
    // a car at rest reads +1 g within the sensor's calibration
    let level = m["channels"][0]["static_level_mps2"].as_f64().unwrap();
    assert!((level - 9.80665).abs() < 0.05, "{level}");
}

#[test]
fn foreign_mcap_exits_2_naming_its_topics() {
    let f = shared("realdata/mcap/ros2-talker.mcap");
    let (code, out, err) = crossride(&["info", f.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(
        err.contains("/rosout") && err.contains("lacks") && err.contains("/accel"),
        "{err}"
    );
}

#[test]
fn convert_both_ways_and_back_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let csv_out = dir.path().join("back");
    let mcap_out = dir.path().join("s.mcap");
    let stem = sample_stem();
    let (code, _, err) = crossride(&["convert", &stem, mcap_out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = crossride(&[
        "convert",
        mcap_out.to_str().unwrap(),
        csv_out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["samples"], 240_587);
    let a = std::fs::read(format!("{}.accel.csv", csv_out.display())).unwrap();
    let b = std::fs::read(format!("{stem}.accel.csv")).unwrap();
    assert!(a == b, "CSV -> MCAP -> CSV differs");
    let a = std::fs::read(format!("{}.gps.nmea", csv_out.display())).unwrap();
    let b = std::fs::read(format!("{stem}.gps.nmea")).unwrap();
    assert!(a == b);
    let (code, _, err) = crossride(&["convert", &stem, "x.mcap", "--compression", "brotli"]);
    assert_eq!(code, 2);
    assert!(err.contains("brotli"));
}

#[test]
fn missing_capture_exits_2() {
    let (code, _, err) = crossride(&["info", "/nonexistent/run"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/run"), "{err}");
}
