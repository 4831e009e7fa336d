//! The `simulate`, `profile`, `iri` and `replicate-paper` commands end to end.
mod common;

use common::crossride;

#[test]
fn simulate_json_has_the_documented_keys() {
    let (code, out, err) = crossride(&[
        "simulate",
        "--tracks",
        "1",
        "--k",
        "6",
        "--speed-kmh",
        "40",
        "--runs",
        "64",
        "--seed",
        "3",
        "--groove-depth-m",
        "0.02",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "awz_mean",
        "awz_sd",
        "awz_p05",
        "awz_p95",
        "ks_p_value",
        "window_m",
    ] {
        assert!(v[key].is_f64(), "{key} missing in {out}");
    }
    assert_eq!(v["runs"], 64);
    assert_eq!(v["window_m"], 8.5);
    let (p05, mean, p95) = (
        v["awz_p05"].as_f64().unwrap(),
        v["awz_mean"].as_f64().unwrap(),
        v["awz_p95"].as_f64().unwrap(),
    );
    assert!(p05 < mean && mean < p95);
}

#[test]
fn table_with_single_cell_flags_is_refused() {
    let (code, out, err) = crossride(&[
        "simulate",
        "--table",
        "--tracks",
        "1",
        "--k",
        "5",
        "--speed-kmh",
        "30",
    ]);
    assert_eq!(code, 2, "{out}");
    assert!(err.contains("cannot be used with"), "{err}");
    assert!(out.is_empty(), "{out}");
}

#[test]
fn too_few_runs_for_ks_omit_it_and_say_so() {
    let (code, out, err) = crossride(&["simulate", "--runs", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("NaN"), "{out}");
    assert!(
        out.contains("KS normality: not run (2 runs; needs at least 8)"),
        "{out}"
    );
    let (code, out, err) = crossride(&["simulate", "--runs", "7", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["ks_p_value"].is_null() && v["ks_d"].is_null(), "{out}");
    assert!(
        v["ks_method"].as_str().unwrap().starts_with("not run"),
        "{out}"
    );
    // At the threshold the test is run and its numbers are real.
    let (code, out, err) = crossride(&["simulate", "--runs", "8", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let p = v["ks_p_value"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p), "{out}");
    // Fewer than 2 runs stay refused.
    let (code, _, err) = crossride(&["simulate", "--runs", "1"]);
    assert_eq!(code, 2);
    assert!(err.contains("--runs 1"), "{err}");
}

#[test]
fn bad_simulate_input_exits_2() {
    let (code, _, err) = crossride(&["simulate", "--tracks", "3"]);
    assert_eq!(code, 2);
    assert!(err.contains("--tracks 3"), "{err}");
    let (code, _, _) = crossride(&["simulate", "--speed-kmh", "NaN"]);
    assert_eq!(code, 2);
    let (code, _, err) = crossride(&["simulate", "--speed-kmh", "1", "--lead-m", "9000"]);
    assert_eq!(code, 2);
    assert!(err.contains("exceeds"), "{err}");
}

#[test]
fn profile_then_iri() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.csv");
    let (code, csv, err) = crossride(&[
        "profile",
        "--k",
        "4",
        "--length-m",
        "400",
        "--dx-m",
        "0.1",
        "--seed",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(csv.starts_with("x_m,h_m\n"));
    assert_eq!(csv.lines().count(), 4001);
    std::fs::write(&path, &csv).unwrap();
    let (code, out, err) = crossride(&["iri", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let iri = v["iri_m_per_km"].as_f64().unwrap();
    // Class C geometric mean (k 4.5) is about 8.5 m/km, B (3.5) 4.2: k 4 in between.
    assert!(iri > 4.2 && iri < 8.5, "{iri}");
    assert!(
        (v["fit"]["k"].as_f64().unwrap() - 4.0).abs() < 0.25,
        "{out}"
    );
    // eq6 and fft give the same CSV for the same seed (to the printed digits).
    let (_, eq6, _) = crossride(&[
        "profile",
        "--k",
        "4",
        "--length-m",
        "40",
        "--dx-m",
        "0.1",
        "--method",
        "eq6",
    ]);
    let (_, fft, _) = crossride(&[
        "profile",
        "--k",
        "4",
        "--length-m",
        "40",
        "--dx-m",
        "0.1",
        "--method",
        "fft",
    ]);
    let diff = eq6
        .lines()
        .zip(fft.lines())
        .skip(1)
        .map(|(a, b)| {
            let h = |l: &str| l.split(',').nth(1).unwrap().parse::<f64>().unwrap();
            (h(a) - h(b)).abs()
        })
        .fold(0.0, f64::max);
    assert!(diff < 1e-12, "{diff}");
}

#[test]
fn iri_of_a_broken_csv_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, "x_m,h_m\n0,0\n0.1,0\n0.2,oops\n").unwrap();
    let (code, _, err) = crossride(&["iri", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.csv:4"), "{err}");
}

#[test]
fn replicate_paper_json_has_cells_and_best_k() {
    let (code, out, err) = crossride(&["replicate-paper", "--runs", "20", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 30);
    for c in cells {
        assert!(c["tracks"] == 1 || c["tracks"] == 2);
        assert!(["L", "M", "H"].contains(&c["severity"].as_str().unwrap()));
        let (p, o, r) = (
            c["paper"].as_f64().unwrap(),
            c["ours"].as_f64().unwrap(),
            c["ratio"].as_f64().unwrap(),
        );
        assert!((o / p - r).abs() < 1e-12);
        assert!(c["ours_sd"].as_f64().unwrap() > 0.0 && c["speed_kmh"].is_f64());
    }
    // The paper's double-track H at 50 km/h is 1.9594.
    let h50 = cells
        .iter()
        .find(|c| c["tracks"] == 2 && c["severity"] == "H" && c["speed_kmh"] == 50.0)
        .unwrap();
    assert_eq!(h50["paper"], 1.9594);
    let fits = v["best_k"].as_array().unwrap();
    assert_eq!(fits.len(), 3);
    // Best k rises with severity, but by less than the paper's 1 per step.
    let k: Vec<f64> = fits.iter().map(|f| f["k_best"].as_f64().unwrap()).collect();
    assert!(k[0] < k[1] && k[1] < k[2], "{k:?}");
    assert!(k[2] - k[0] < 2.0, "{k:?}");
}
