//! `simulate --calibration`: the calibrated vehicle and fitted k are used,
//! and bad calibration files are refused with the file named.
mod common;

use common::crossride;
use crossride::calibrate::calibration::{Calibration, FitFigures, GeometryNotes, FORMAT};
use crossride::calibrate::monte_carlo;
use crossride::calibrate::paper::GridOptions;
use crossride::calibrate::roughness::KFit;
use crossride::places::Severity;
use crossride::vehicle::QuarterCarParams;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("crossride-calcli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn kfit(k: f64) -> KFit {
    KFit {
        k,
        ci95: [k - 0.1, k + 0.1],
        k_int: k.round() as i64,
        iso_class: "C".into(),
        gd_n0_m3: 2f64.powf(2.0 * k - 1.0) * 1e-6,
        passes: 3,
    }
}

/// Table 2 with K1 tripled, and fitted k for L and M only.
fn stiff_params() -> QuarterCarParams {
    QuarterCarParams {
        k1_n_per_m: 3.0 * QuarterCarParams::default().k1_n_per_m,
        ..QuarterCarParams::default()
    }
}

const K_L: f64 = 4.5;
const K_M: f64 = 6.25;

fn calibration() -> Calibration {
    Calibration {
        format: FORMAT.into(),
        vehicle: BTreeMap::new(),
        vehicle_params: stiff_params(),
        fit: FitFigures::default(),
        roughness: [(Severity::L, kfit(K_L)), (Severity::M, kfit(K_M))].into(),
        crossings: BTreeMap::new(),
        table: Vec::new(),
        geometry: GeometryNotes {
            groove_width_m: 0.075,
            groove_depth_m: 0.0,
            bump_road_k: 5.0,
            bump_road_share: None,
            approach: "test".into(),
            table_grooves_m: BTreeMap::new(),
        },
        not_fitted: vec!["H: no passes".into()],
        model: None,
        gps: Vec::new(),
    }
}

fn write_calibration(name: &str) -> String {
    let path = tmp_dir(name).join("calibration.json");
    let path = path.to_str().unwrap().to_string();
    calibration().save(&path).unwrap();
    path
}

fn awz_mean(args: &[&str]) -> (f64, serde_json::Value) {
    let (code, out, err) = crossride(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    (v["awz_mean"].as_f64().unwrap(), v)
}

const CELL: [&str; 8] = [
    "simulate",
    "--tracks",
    "1",
    "--speed-kmh",
    "30",
    "--runs",
    "24",
    "--json",
];

fn with(extra: &[&str]) -> Vec<String> {
    CELL.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run(extra: &[&str]) -> (f64, serde_json::Value) {
    let v = with(extra);
    let r: Vec<&str> = v.iter().map(|s| s.as_str()).collect();
    awz_mean(&r)
}

#[test]
fn severity_takes_the_fitted_k_and_the_calibrated_vehicle() {
    let f = write_calibration("sev");
    let (by_sev, v) = run(&["--seed", "5", "--calibration", &f, "--severity", "M"]);
    let (by_k, _) = run(&["--seed", "5", "--calibration", &f, "--k", "6.25"]);
    assert_eq!(by_sev, by_k, "--severity M must be --k {K_M}");
    assert_eq!(v["calibration"]["path"], f.as_str());
    assert_eq!(v["calibration"]["k"]["k"], K_M);
    assert_eq!(v["calibration"]["k"]["severity"], "M");

    // The same pass computed by the library with the altered vehicle.
    let opts = GridOptions {
        runs: 24,
        seed: 5,
        params: stiff_params(),
        ..GridOptions::default()
    };
    let lib = monte_carlo(&opts.config(1, K_M, 30.0), 24, 5).unwrap();
    // serde_json's default float parser may be one ulp off.
    assert!(
        ((by_sev - lib.mean) / lib.mean).abs() < 1e-12,
        "CLI {by_sev} vs library {}",
        lib.mean
    );

    // Table 2 at the same k and seed: a stiffer suspension passes more of the
    // road to the body, so the calibrated (K1 × 3) a_wz must be higher.
    let (table2, _) = run(&["--seed", "5", "--k", "6.25"]);
    assert!(by_sev > table2 * 1.05, "K1×3 {by_sev} vs Table 2 {table2}");
}

#[test]
fn unfitted_severity_is_refused_naming_the_file() {
    let f = write_calibration("unfitted");
    let v = with(&["--calibration", &f, "--severity", "h"]);
    let r: Vec<&str> = v.iter().map(|s| s.as_str()).collect();
    let (code, out, err) = crossride(&r);
    assert_eq!(code, 2, "{out}");
    assert!(
        err.contains(&f) && err.contains("severity H was not fitted"),
        "{err}"
    );
    assert!(err.contains("L, M"), "{err}");
}

#[test]
fn severity_conflicts_with_k_and_needs_a_calibration() {
    let f = write_calibration("conflict");
    let (code, _, err) = crossride(&[
        "simulate",
        "--calibration",
        &f,
        "--severity",
        "M",
        "--k",
        "6",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot be used with"), "{err}");
    let (code, _, err) = crossride(&["simulate", "--severity", "M"]);
    assert_eq!(code, 2);
    assert!(err.contains("--calibration"), "{err}");
}

#[test]
fn missing_and_bad_files_are_refused_naming_them() {
    let d = tmp_dir("bad");
    let missing = d.join("nope.json").to_str().unwrap().to_string();
    let garbage = d.join("garbage.json");
    std::fs::write(&garbage, "{\"format\": 3").unwrap();
    let wrong = d.join("wrong.json");
    let mut c = calibration();
    c.format = "something else".into();
    std::fs::write(&wrong, serde_json::to_string(&c).unwrap()).unwrap();
    let neg = d.join("neg.json");
    c.format = FORMAT.into();
    c.vehicle_params.k1_n_per_m = -1.0;
    std::fs::write(&neg, serde_json::to_string(&c).unwrap()).unwrap();
    for (path, what) in [
        (missing.clone(), "No such file"),
        (garbage.to_str().unwrap().to_string(), "line 1"),
        (
            wrong.to_str().unwrap().to_string(),
            "expected \"crossride calibration v1\"",
        ),
        (neg.to_str().unwrap().to_string(), "vehicle_params"),
    ] {
        for table in [false, true] {
            let mut args = vec!["simulate", "--calibration", &path, "--runs", "4"];
            if table {
                args.push("--table");
            }
            let (code, out, err) = crossride(&args);
            assert_eq!(code, 2, "{path}: {out}");
            assert!(err.contains(&path) && err.contains(what), "{path}: {err}");
            assert!(out.is_empty(), "{out}");
        }
    }
}

#[test]
fn table_uses_the_fitted_k_and_says_so() {
    let f = write_calibration("table");
    let (code, out, err) = crossride(&[
        "simulate",
        "--table",
        "--calibration",
        &f,
        "--runs",
        "4",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let cal = &v["calibration"];
    assert_eq!(cal["path"], f.as_str());
    assert_eq!(cal["k"]["L"]["k"], K_L);
    assert_eq!(cal["k"]["M"]["k"], K_M);
    assert_eq!(cal["k"]["H"]["fitted"], false);
    assert_eq!(cal["k"]["H"]["k"], 7.0);
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 30);
    for c in cells {
        let want = match c["severity"].as_str().unwrap() {
            "L" => K_L,
            "M" => K_M,
            _ => 7.0,
        };
        assert_eq!(c["k"], want, "{c}");
    }
    let (code, out, err) = crossride(&["simulate", "--table", "--calibration", &f, "--runs", "4"]);
    assert_eq!(code, 0, "{err}");
    let head = out.lines().next().unwrap();
    assert!(head.contains(&f) && head.contains("M k = 6.250"), "{head}");
    assert!(head.contains("H not fitted, paper k = 7"), "{head}");
    assert!(out.contains("single track, L (k = 4.500):"), "{out}");
}

#[test]
fn calibrate_with_no_usable_pass_or_an_unknown_parameter_is_exit_2() {
    let dir = tmp_dir("bad-input");
    let passes = dir.join("passes.json");
    std::fs::write(
        &passes,
        r#"{"passes": [{"place_id": "C1", "status": "rejected", "reason": "dropout_in_window"}]}"#,
    )
    .unwrap();
    let fx = |f: &str| format!("{}/fixtures/{f}", env!("CARGO_MANIFEST_DIR"));
    let out = dir.join("cal.json");
    let base = [
        "calibrate".to_string(),
        fx("fieldday-4min"),
        "--catalog".into(),
        fx("fieldday-4min.catalog.geojson"),
        "--out".into(),
        out.to_str().unwrap().into(),
    ];
    let mut a: Vec<String> = base.to_vec();
    a.extend(["--passes".into(), passes.to_str().unwrap().into()]);
    let args: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, _, err) = crossride(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nothing to calibrate"), "{err}");
    let mut a: Vec<String> = base.to_vec();
    a.extend(["--free".into(), "Kse,Kfoo".into()]);
    let args: Vec<&str> = a.iter().map(String::as_str).collect();
    let (code, _, err) = crossride(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("Kfoo"), "{err}");
}
