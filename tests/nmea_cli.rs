//! `crossride gps` end to end, on the independent sample capture and on a
//! gpsd log.
mod common;
use common::shared_dir;
use std::process::Command;

fn gps(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_crossride"))
        .arg("gps")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn json_of_the_sample_capture_stem() {
    let stem = shared_dir().join("samples/sample-30kmh");
    let nmea = std::fs::read_to_string(stem.with_extension("gps.nmea")).unwrap();
    let rmc_lines = nmea.lines().filter(|l| l.contains("RMC,")).count();
    let out = gps(&[stem.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let fixes = v.as_array().unwrap();
    // One fix per RMC epoch of this clean 1 Hz log.
    assert_eq!(fixes.len(), rmc_lines);
    let first_line = nmea.lines().next().unwrap();
    let stamp: f64 = first_line.split('\t').next().unwrap().parse().unwrap();
    assert_eq!(fixes[0]["t_s"].as_f64(), Some(stamp));
    for key in [
        "utc",
        "lat",
        "lon",
        "speed_mps",
        "course_deg",
        "quality",
        "satellites",
        "hdop",
        "alt_m",
    ] {
        assert!(fixes[0].get(key).is_some(), "missing {key}");
    }
}

#[test]
fn human_output_reports_drops_on_stderr() {
    let log = shared_dir().join("realdata/gpsd/firefly-II.log");
    let out = gps(&[log.to_str().unwrap()]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    // firefly-II's 23 GGA sentences all carry a wrong checksum (gpsd's .chk
    // shows none of them either).
    assert!(err.contains("bad_checksum 23"), "{err}");
    let listed = gps(&[log.to_str().unwrap(), "--dropped", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&listed.stdout).unwrap();
    let bad = v
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["reason"] == "bad_checksum")
        .count();
    assert_eq!(bad, 23);
}

#[test]
fn missing_file_is_unusable_input() {
    let out = gps(&["/nonexistent/drive.mcap"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/drive.mcap"));
}

#[test]
fn mcap_and_csv_forms_of_the_sample_give_the_same_fixes() {
    let stem = shared_dir().join("samples/sample-30kmh");
    let mcap = gps(&[stem.with_extension("mcap").to_str().unwrap(), "--json"]);
    let csv = gps(&[stem.with_extension("accel.csv").to_str().unwrap(), "--json"]);
    assert!(
        mcap.status.success(),
        "{}",
        String::from_utf8_lossy(&mcap.stderr)
    );
    assert!(
        csv.status.success(),
        "{}",
        String::from_utf8_lossy(&csv.stderr)
    );
    assert!(mcap.stdout.len() > 1000);
    assert_eq!(mcap.stdout, csv.stdout);
}

#[test]
fn foreign_mcap_is_unusable_input() {
    let f = shared_dir().join("realdata/mcap/compressed.mcap");
    let out = gps(&[f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn gps_of_a_truncated_capture_warns_of_the_cut() {
    let full = std::fs::read(shared_dir().join("samples/sample-30kmh.mcap")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &full[..800_000]).unwrap();
    let out = gps(&[cut.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning:") && err.contains("byte 800000"),
        "{err}"
    );
    // the whole sample: no warning
    let out = gps(&[shared_dir()
        .join("samples/sample-30kmh.mcap")
        .to_str()
        .unwrap()]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
}
