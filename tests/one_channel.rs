//! Captures with one accelerometer (a phone or an IMU on the floor, a
//! logger with only the seat pad) and captures sampled at 100 Hz, against
//! the same data with both channels at 1000 Hz: what each still gives,
//! and that it says what it could not measure.
//!
//! The one-channel captures are the bundled day read through a column map
//! that keeps one of its columns, so both sides hold the same samples.
mod common;
use crossride::calibrate::calibration::{calibrate, CalibrateConfig, CaptureData};
use serde_json::Value;

const FLOOR: &str = "t_s=t_s,floor=floor_v,unit=V,range_g=4,mv_per_g=486.1,zero_g_v=2.4902";
const SEAT: &str = "t_s=t_s,seat=seat_v,unit=V,range_g=4,mv_per_g=508.0,zero_g_v=2.5051";
const BOTH: &str = "t_s=t_s,seat=seat_v,floor=floor_v,unit=V,range_g=4,seat_mv_per_g=508.0,seat_zero_g_v=2.5051,floor_mv_per_g=486.1,floor_zero_g_v=2.4902";

fn day() -> (String, String, String) {
    let stem = common::fixture("fieldday-4min").display().to_string();
    let cat = common::fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string();
    let gps = format!("{stem}.gps.nmea");
    (stem, cat, gps)
}

fn passes(args: &[&str]) -> Value {
    let (code, out, err) = common::crossride(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

/// `passes --json` of the bundled day through the column map `map` of the
/// accelerometer file `accel`.
fn mapped(accel: &str, map: &str) -> Value {
    let (_, cat, gps) = day();
    passes(&[
        "passes",
        accel,
        "--catalog",
        &cat,
        "--json",
        "--columns",
        map,
        "--gps",
        &gps,
    ])
}

fn native() -> Value {
    let (stem, cat, _) = day();
    passes(&["passes", &stem, "--catalog", &cat, "--json"])
}

fn list(v: &Value) -> &Vec<Value> {
    v["passes"].as_array().unwrap()
}

fn f(p: &Value, k: &str) -> f64 {
    p[k].as_f64().unwrap_or_else(|| panic!("{k} in {p}"))
}

fn flags(p: &Value) -> Vec<&str> {
    p["flags"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect()
}

#[test]
fn a_floor_only_capture_gets_the_seat_from_the_seat_model_flagged_as_an_estimate() {
    let (stem, ..) = day();
    let (a, b) = (native(), mapped(&format!("{stem}.accel.csv"), FLOOR));
    let s = &b["captures"][0];
    assert_eq!(s["seat_source"], "floor_model");
    assert_eq!(s["alignment_channel"], "floor");
    assert_eq!(a["captures"][0]["seat_source"], "measured");
    assert_eq!(list(&a).len(), list(&b).len());
    let mut worst: f64 = 0.0;
    for (x, y) in list(&a).iter().zip(list(&b)) {
        // the floor is the same record: the same windows, the same floor
        assert_eq!(x["t_start_s"], y["t_start_s"], "{y}");
        assert_eq!(x["aw_floor"], y["aw_floor"], "{y}");
        assert_eq!(y["status"], "ok", "{y}");
        assert!(flags(y).contains(&"seat_from_floor_model"), "{y}");
        assert!(!flags(x).contains(&"seat_from_floor_model"), "{x}");
        // the bundled day's car has Table 2's seat, which the estimate
        // uses: the estimate is the seat's measured a_wz but for the seat
        // sensor's own noise
        let rel = f(y, "awz_seat") / f(x, "awz_seat") - 1.0;
        worst = worst.max(rel.abs());
    }
    eprintln!(
        "floor only: worst seat a_wz estimate error {:.2} %",
        100.0 * worst
    );
    assert!(worst < 0.01, "{worst}");
}

#[test]
fn a_seat_only_capture_aligns_on_the_seat_and_has_no_floor_figure() {
    let (stem, ..) = day();
    let (a, b) = (native(), mapped(&format!("{stem}.accel.csv"), SEAT));
    let s = &b["captures"][0];
    assert_eq!(s["seat_source"], "measured");
    assert_eq!(s["alignment_channel"], "seat");
    assert_eq!(list(&a).len(), list(&b).len());
    let mut strong = 0;
    for (x, y) in list(&a).iter().zip(list(&b)) {
        assert_eq!(x["place_id"], y["place_id"]);
        assert_eq!(y["status"], "ok", "{y}");
        assert!(y["aw_floor"].is_null(), "{y}");
        // where the seat's smoothed rail hits still place the window, it
        // is the floor's window to a few samples and the a_wz follows
        if !flags(y).contains(&"weak_alignment") {
            strong += 1;
            let dt = f(y, "t_start_s") - f(x, "t_start_s");
            assert!(dt.abs() < 0.03, "{dt} s: {y}");
            let rel = f(y, "awz_seat") / f(x, "awz_seat") - 1.0;
            assert!(rel.abs() < 0.01, "{rel}: {y}");
        }
    }
    eprintln!(
        "seat only: {strong} of {} windows aligned on the seat",
        list(&b).len()
    );
    assert!(strong >= 3, "{strong}");
}

/// The day's accelerometer file averaged over each 10 samples (a boxcar
/// anti-alias filter and decimation, as a 100 Hz logger would record).
fn decimated(dir: &std::path::Path) -> String {
    let (stem, ..) = day();
    let text = std::fs::read_to_string(format!("{stem}.accel.csv")).unwrap();
    let rows: Vec<[f64; 3]> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("t_s"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let mut out = String::from("t_s,seat_v,floor_v\n");
    for c in rows.chunks_exact(10) {
        let mean = |k: usize| c.iter().map(|r| r[k]).sum::<f64>() / 10.0;
        out += &format!("{:.4},{:.6},{:.6}\n", mean(0), mean(1), mean(2));
    }
    let path = dir.join("day100.csv");
    std::fs::write(&path, out).unwrap();
    path.display().to_string()
}

#[test]
fn at_100_hz_every_pass_is_found_and_flagged_bandwidth_limited() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (native(), mapped(&decimated(dir.path()), BOTH));
    let s = &b["captures"][0];
    assert_eq!(s["bandwidth_limited_hz"], 50.0);
    assert!(a["captures"][0]["bandwidth_limited_hz"].is_null());
    assert_eq!(list(&a).len(), list(&b).len());
    let (mut dt_worst, mut awz_worst): (f64, f64) = (0.0, 0.0);
    for (x, y) in list(&a).iter().zip(list(&b)) {
        assert_eq!(y["status"], "ok", "{y}");
        assert!(flags(y).contains(&"bandwidth_limited"), "{y}");
        dt_worst = dt_worst.max((f(y, "t_start_s") - f(x, "t_start_s")).abs());
        // Wk above 50 Hz is lost: a_wz can only fall (the boxcar also
        // takes a little below)
        let rel = f(y, "awz_seat") / f(x, "awz_seat") - 1.0;
        assert!(rel < 0.005, "{rel}: {y}");
        awz_worst = awz_worst.max(rel.abs());
    }
    eprintln!(
        "100 Hz: windows within {:.1} ms, seat a_wz within {:.2} %",
        1e3 * dt_worst,
        100.0 * awz_worst
    );
    // ten samples of 10 ms smear each rail edge over the groove: the
    // windows move by a few samples (33 ms measured on 2026-12-22)
    assert!(dt_worst < 0.05, "{dt_worst}");
    assert!(awz_worst < 0.05, "{awz_worst}");
}

#[test]
fn a_floor_only_day_calibrates_to_the_same_severities_with_the_seat_held() {
    let day = common::synth_day_of(41, "15", &[]);
    let cfg = CalibrateConfig::default();
    let pc = crossride::survey::pass_config();
    let (p_both, s_both) = crossride::places::analyze(&day.cap, &day.cat, &pc);
    let mut floor_only = day.cap.clone();
    floor_only.seat = None;
    for b in &mut floor_only.blocks {
        b.seat_v.clear();
    }
    let (p_floor, s_floor) = crossride::places::analyze(&floor_only, &day.cat, &pc);
    let run = |cap, passes, s: &crossride::places::CaptureSummary| {
        let data = [CaptureData {
            capture: cap,
            passes,
            latency: s.latency_fit.as_ref(),
        }];
        calibrate(&data, &day.cat, &cfg).unwrap()
    };
    let both = run(&day.cap, &p_both, &s_both);
    let floor = run(&floor_only, &p_floor, &s_floor);
    // the seat is not fitted: it stays the start's, and the notes say so
    let start = &cfg.fit.start;
    assert_eq!(floor.vehicle_params.k_se_n_per_m, start.k_se_n_per_m);
    assert_eq!(floor.vehicle_params.c_se_ns_per_m, start.c_se_ns_per_m);
    assert!(
        floor
            .not_fitted
            .iter()
            .any(|n| n.contains("no seat channel")),
        "{:?}",
        floor.not_fitted
    );
    assert_ne!(both.vehicle_params.k_se_n_per_m, start.k_se_n_per_m);
    // the roughness follows: the same severity for every crossing, and k
    // per severity within 0.1 of the two-channel calibration's
    assert_eq!(both.crossings.len(), floor.crossings.len());
    for (id, c) in &both.crossings {
        assert_eq!(c.severity, floor.crossings[id].severity, "{id}");
    }
    for (sev, k) in &both.roughness {
        let d = floor.roughness[sev].k - k.k;
        eprintln!(
            "floor only: k {sev:?} {:.3} vs {:.3}",
            floor.roughness[sev].k, k.k
        );
        assert!(d.abs() < 0.1, "{sev:?}: {d}");
    }
}
