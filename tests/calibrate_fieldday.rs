//! Calibration on the committed synthesized field day (`fixtures/fieldday.*`,
//! no hidden effect), end to end: capture → passes stage → calibrate. The
//! expected values come from the synthesizer's truth file, which only the
//! tests read.

mod common;

use crossride::calibrate::calibration::{
    calibrate, collect_inputs, CalibrateConfig, CalibrateError, Calibration, CaptureData,
};
use crossride::calibrate::vehicle_fit::{fit_vehicle, FitConfig, Param, DEFAULT_FREE};
use crossride::capture::Capture;
use crossride::places::{analyze, Catalog, PassConfig, PassRecord};
use serde_json::Value;
use std::sync::OnceLock;

struct Day {
    cap: Capture,
    catalog: Catalog,
    passes: Vec<PassRecord>,
    truth: Value,
}

fn fixture(name: &str) -> String {
    common::fixture(name).display().to_string()
}

fn day() -> &'static Day {
    static DAY: OnceLock<Day> = OnceLock::new();
    DAY.get_or_init(|| {
        let cap = crossride::capture::read(&fixture("fieldday.mcap")).unwrap();
        let catalog = Catalog::read(&fixture("fieldday.catalog.geojson")).unwrap();
        let (passes, _) = analyze(&cap, &catalog, &PassConfig::default());
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(fixture("fieldday.truth.json")).unwrap())
                .unwrap();
        Day {
            cap,
            catalog,
            passes,
            truth,
        }
    })
}

fn quick() -> CalibrateConfig {
    CalibrateConfig {
        bootstrap: 60,
        table_runs: 6,
        table_speeds_kmh: vec![10.0, 50.0],
        ..CalibrateConfig::default()
    }
}

fn run(passes: &[PassRecord], cfg: &CalibrateConfig) -> Result<Calibration, CalibrateError> {
    let d = day();
    let data = [CaptureData {
        capture: &d.cap,
        passes,
        latency: None,
    }];
    calibrate(&data, &d.catalog, cfg)
}

fn full() -> &'static Calibration {
    static CAL: OnceLock<Calibration> = OnceLock::new();
    CAL.get_or_init(|| run(&day().passes, &CalibrateConfig::default()).unwrap())
}

fn truth_param(t: &Value, p: Param) -> f64 {
    let key = match p {
        Param::Kse => "kse_n_per_m",
        Param::Cse => "cse_ns_per_m",
        Param::K1 => "k1_n_per_m",
        Param::C1 => "c1_ns_per_m",
        Param::K2 => "k2_n_per_m",
        Param::Mse => "mse_kg",
        Param::M1 => "m1_kg",
        Param::M2 => "m2_kg",
    };
    t["vehicle"][key].as_f64().unwrap()
}

#[test]
fn identifiable_vehicle_parameters_within_5_percent_of_the_truth() {
    let cal = full();
    let t = &day().truth;
    let f = &cal.fit;
    // A mass the passes cannot tell from its start (Table 2's, here the
    // truth) is held there, and said so.
    let held: Vec<_> = DEFAULT_FREE
        .into_iter()
        .filter(|p| !cal.vehicle[p.name()].free)
        .collect();
    for p in &held {
        assert!(p.is_mass(), "{} held", p.name());
        let note = format!("{} not told from its start", p.name());
        assert!(
            cal.not_fitted.iter().any(|n| n.contains(&note)),
            "{:?}",
            cal.not_fitted
        );
    }
    // Every free parameter is either identifiable or listed with its numbers.
    assert_eq!(
        f.identifiable.len() + f.not_identifiable.len(),
        DEFAULT_FREE.len() - held.len(),
        "{f:?}"
    );
    for p in DEFAULT_FREE.into_iter().filter(|p| !held.contains(p)) {
        let e = &cal.vehicle[p.name()];
        assert!(e.free);
        let truth = truth_param(t, p);
        let err = e.value / truth - 1.0;
        eprintln!(
            "{}: {:.1} [{:.1}, {:.1}], truth {truth}, error {:+.2} %",
            p.name(),
            e.value,
            e.ci95[0],
            e.ci95[1],
            100.0 * err
        );
        // The interval is honest for all, identifiable or not.
        assert!(
            e.ci95[0] < truth && truth < e.ci95[1],
            "{}: {e:?} vs {truth}",
            p.name()
        );
        if f.identifiable.iter().any(|n| n == p.name()) {
            assert!(
                err.abs() < 0.05,
                "{}: {} vs truth {truth}",
                p.name(),
                e.value
            );
        } else {
            let n = f
                .not_identifiable
                .iter()
                .find(|n| n.name == p.name())
                .unwrap();
            assert!(n.ci_half_width > 0.05 || n.reason == "unseparable", "{n:?}");
            // The profile likelihood agrees: ±10 % of the estimate is still
            // inside its 95 % profile interval (Δχ² < 3.84), so no 5 % claim
            // can be made.
            assert_eq!(n.profile.len(), 2, "{n:?}");
            assert!(n.profile.iter().all(|[_, c]| *c < 3.84), "{n:?}");
            assert!(cal.not_fitted.iter().any(|s| s.contains(p.name())));
        }
    }
    // On bumps at four speeds K1, c1, K2 and cse are pinned down; Kse (the
    // overdamped seat: cse·ω dominates Kse at 1–3 Hz) is the weak one.
    assert!(f.identifiable.len() >= 4, "{f:?}");
}

#[test]
fn heldout_bump_passes_are_predicted_with_r2_at_least_0_98() {
    let f = &full().fit;
    assert!(f.passes_fit >= 4 && f.passes_heldout >= 4, "{f:?}");
    let r2 = f.r2_awz_heldout.unwrap();
    assert!(r2 >= 0.98, "held-out R² {r2}");
    // Held-out speeds are not fitted speeds.
    for v in &f.speeds_heldout_kmh {
        assert!(
            f.speeds_fit_kmh.iter().all(|w| (v - w).abs() > 4.0),
            "{f:?}"
        );
    }
    assert!(
        f.nrmse_seat.unwrap() < 0.5 && f.nrmse_floor.unwrap() < 0.5,
        "{f:?}"
    );
}

#[test]
fn k_per_severity_within_0_15_of_the_truth() {
    let cal = full();
    let sk = &day().truth["severity_k"];
    for s in ["L", "M", "H"] {
        let truth = sk[s]["mean_k"].as_f64().unwrap();
        let k = &cal.roughness[s];
        assert!(
            (k.k - truth).abs() <= 0.15,
            "{s}: k {} vs truth {truth}",
            k.k
        );
        assert!(k.ci95[0] <= k.k && k.k <= k.ci95[1], "{s}: {k:?}");
    }
}

#[test]
fn every_crossing_gets_its_true_severity() {
    let cal = full();
    for p in day().truth["places"].as_array().unwrap() {
        if p["kind"] != "crossing" {
            continue;
        }
        let id = p["id"].as_str().unwrap();
        let est = &cal.crossings[id];
        assert_eq!(
            est.severity,
            p["severity_true"].as_str().unwrap(),
            "{id}: {est:?}"
        );
    }
}

#[test]
fn every_crossings_surface_k_is_within_0_15_of_the_truth() {
    // the surface's k from its passes' spectra; the a_wz match beside it
    // is the model's and is allowed a surface's luck (issue #18 and #23
    // ask ±0.15 of the truth at every crossing)
    let cal = full();
    for p in day().truth["places"].as_array().unwrap() {
        if p["kind"] != "crossing" {
            continue;
        }
        let id = p["id"].as_str().unwrap();
        let truth = p["k"].as_f64().unwrap();
        let est = &cal.crossings[id];
        assert_eq!(
            est.k_method,
            crossride::calibrate::surface_k::KMethod::Spectrum,
            "{id}"
        );
        assert!((est.k - truth).abs() <= 0.15, "{id}: {est:?} vs {truth}");
        assert!(
            est.ci95[0] <= est.k && est.k <= est.ci95[1],
            "{id}: {est:?}"
        );
        let (k_awz, ci) = est.model_k();
        assert!(ci[0] <= k_awz && k_awz <= ci[1], "{id}: {est:?}");
    }
}

#[test]
fn perturbed_starting_points_converge_to_the_same_vehicle() {
    let d = day();
    let inp = collect_inputs(
        &[CaptureData {
            capture: &d.cap,
            passes: &d.passes,
            latency: None,
        }],
        &d.catalog,
        None,
    );
    let fit_with = |scale: [f64; 6]| {
        let mut cfg = FitConfig::default();
        for (p, s) in DEFAULT_FREE.iter().zip(scale) {
            let v = p.get(&cfg.start);
            p.set(&mut cfg.start, v * s);
        }
        fit_vehicle(&inp.bumps, &cfg).unwrap()
    };
    let a = fit_with([1.3, 0.7, 1.25, 0.75, 1.2, 1.2]);
    let b = fit_with([0.75, 1.4, 0.8, 1.3, 0.85, 0.8]);
    assert!(a.converged && b.converged);
    for p in DEFAULT_FREE {
        let (x, y) = (p.get(&a.params), p.get(&b.params));
        assert!((x / y - 1.0).abs() < 2e-3, "{}: {x} vs {y}", p.name());
    }
}

#[test]
fn calibration_json_round_trips_with_the_required_keys() {
    let cal = full();
    let path = std::env::temp_dir().join(format!("crossride-cal-{}.json", std::process::id()));
    let path = path.to_str().unwrap();
    cal.save(path).unwrap();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for key in ["vehicle", "fit", "roughness", "crossings", "table"] {
        assert!(v.get(key).is_some(), "{key}");
    }
    for key in [
        "r2_awz",
        "nrmse_seat",
        "nrmse_floor",
        "passes_fit",
        "passes_heldout",
    ] {
        assert!(v["fit"].get(key).is_some(), "fit.{key}");
    }
    assert!(v["vehicle"]["K1"]["ci95"].is_array());
    assert!(v["roughness"]["L"]["iso_class"].is_string());
    // 5 speeds × 2 track types × 3 severities.
    assert_eq!(v["table"].as_array().unwrap().len(), 30);
    // serde_json reads floats back to within an ulp or so, not bit for bit.
    let back = Calibration::load(path).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(1.0);
    assert!(close(
        back.vehicle_params.k1_n_per_m,
        cal.vehicle_params.k1_n_per_m
    ));
    assert!(close(
        back.vehicle_params.c_se_ns_per_m,
        cal.vehicle_params.c_se_ns_per_m
    ));
    for (s, k) in &cal.roughness {
        assert!(close(back.roughness[s].k, k.k), "{s}");
    }
    assert_eq!(back.crossings.len(), cal.crossings.len());
    assert_eq!(back.table.len(), cal.table.len());
    std::fs::remove_file(path).ok();
    assert!(Calibration::load("/nonexistent/calibration.json").is_err());
}

#[test]
fn no_bump_passes_gives_a_reduced_calibration_that_says_so() {
    let crossings: Vec<PassRecord> = day()
        .passes
        .iter()
        .filter(|p| p.kind == "crossing")
        .cloned()
        .collect();
    let cal = run(&crossings, &quick()).unwrap();
    assert_eq!(cal.fit.passes_fit, 0);
    assert!(cal.vehicle.values().all(|e| !e.free));
    assert!(
        cal.not_fitted
            .iter()
            .any(|n| n.contains("no usable bump pass")),
        "{:?}",
        cal.not_fitted
    );
    assert_eq!(cal.roughness.len(), 3);
}

#[test]
fn one_speed_only_and_a_severity_without_passes_are_reported() {
    let d = day();
    let high: Vec<&str> = d
        .catalog
        .places
        .iter()
        .filter(|p| matches!(&p.kind, crossride::places::PlaceKind::Crossing(c) if c.severity == Some(crossride::places::Severity::H)))
        .map(|p| p.id.as_str())
        .collect();
    let some: Vec<PassRecord> = d
        .passes
        .iter()
        .filter(|p| {
            let v = p.speed_kmh.unwrap_or(0.0);
            (p.kind == "bump" && (25.0..35.0).contains(&v))
                || (p.kind == "crossing" && !high.contains(&p.place_id.as_str()))
        })
        .cloned()
        .collect();
    let cal = run(&some, &quick()).unwrap();
    assert!(
        cal.fit.passes_fit >= 2 && cal.fit.passes_heldout == 0,
        "{:?}",
        cal.fit
    );
    assert!(cal.fit.r2_awz_heldout.is_none());
    assert!(
        cal.not_fitted.iter().any(|n| n.contains("one speed only")),
        "{:?}",
        cal.not_fitted
    );
    assert!(!cal.roughness.contains_key("H"));
    assert!(
        cal.not_fitted.iter().any(|n| n.contains("rated H")),
        "{:?}",
        cal.not_fitted
    );
}

#[test]
fn nothing_usable_is_an_error() {
    match run(&[], &quick()) {
        Err(CalibrateError::NothingUsable { .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn table_uses_each_severitys_own_grooves_and_rises_with_speed() {
    let cal = full();
    let d = day();
    for (sev, s) in [
        ("L", crossride::places::Severity::L),
        ("M", crossride::places::Severity::M),
        ("H", crossride::places::Severity::H),
    ] {
        // Median depth of the catalogue's crossings rated so (computed here
        // from the catalogue, independently of the calibrator).
        let mut depths: Vec<f64> = d
            .catalog
            .places
            .iter()
            .filter_map(|p| match &p.kind {
                crossride::places::PlaceKind::Crossing(c) if c.severity == Some(s) => {
                    Some(c.groove_depth_m)
                }
                _ => None,
            })
            .collect();
        depths.sort_by(f64::total_cmp);
        let n = depths.len();
        let med = 0.5 * (depths[(n - 1) / 2] + depths[n / 2]);
        assert!(
            (cal.geometry.table_grooves_m[sev][1] - med).abs() < 1e-12,
            "{sev}"
        );
        for tracks in [1u8, 2] {
            let cells: Vec<&crossride::calibrate::table::TableCell> = cal
                .table
                .iter()
                .filter(|c| c.tracks == tracks && c.severity == sev)
                .collect();
            assert_eq!(cells.len(), 5);
            let row: Vec<f64> = cells.iter().map(|c| c.mean_awz_mps2).collect();
            // Standard error of the 10 km/h cell's mean (50 runs).
            let se = cells[0].sd_awz_mps2 / 50f64.sqrt();
            // 10 km/h no higher than 20 km/h beyond Monte Carlo noise, and
            // rising from 20 to 50 km/h (the L row at 10 km/h used to exceed
            // 20 km/h by 19 standard errors with one 32.5 mm groove for all).
            assert!(row[0] < row[1] + 3.0 * se, "{sev} {tracks}: {row:?}");
            assert!(
                row[1] < row[2] && row[2] < row[3] && row[3] < row[4],
                "{sev} {tracks}: {row:?}"
            );
        }
    }
}
