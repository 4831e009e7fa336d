//! Crossing panels raised or settled on synthesized field days
//! (`--effect level_step:H`): the calibration fits each crossing's panel
//! steps beside k from its passes, never seeing the truth file. Only this
//! test compares.
//!
//! The bounds are what the estimator reaches today on these days (issue
//! #18 asks for ±5 mm and ±0.15 in k, which it does not reach at every
//! crossing; docs/calibrate.md gives the figures).
mod common;
use crossride::calibrate::calibration::{calibrate, CaptureData};
use crossride::calibrate::record::CalibrateConfig;
use crossride::places::{analyze, Catalog, PassConfig};
use serde_json::Value;

struct Day {
    truth: Value,
    cal: crossride::calibrate::calibration::Calibration,
}

fn day(seed: u64, effect: Option<&str>) -> Day {
    let dir = tempfile::tempdir().unwrap();
    let seed = seed.to_string();
    let mut args = vec!["--seed", &seed, "--minutes", "35", "--format", "mcap"];
    args.extend(["--name", "d", "--out", dir.path().to_str().unwrap()]);
    if let Some(e) = effect {
        args.extend(["--effect", e]);
    }
    common::synth(args);
    let path = |f: &str| dir.path().join(f).display().to_string();
    let cap = crossride::capture::read(&path("d.mcap")).unwrap();
    let cat = Catalog::read(&path("d.catalog.geojson")).unwrap();
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(path("d.truth.json")).unwrap()).unwrap();
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    let data = [CaptureData {
        capture: &cap,
        passes: &passes,
        latency: summary.latency_fit.as_ref(),
    }];
    let cal = calibrate(&data, &cat, &CalibrateConfig::default()).unwrap();
    Day { truth, cal }
}

/// One crossing: id, truth k, truth level at the low-x and high-x edge,
/// the fitted levels (along the bearing) and the fitted k.
type Row = (String, f64, [f64; 2], [f64; 2], f64);

fn crossings(d: &Day) -> Vec<Row> {
    d.truth["places"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["kind"] == "crossing")
        .map(|p| {
            let id = p["id"].as_str().unwrap().to_string();
            let fit = &d.cal.crossings[&id];
            let panel = fit.panel.as_ref().expect("a panel fitted");
            let t = [
                p["panel"]["height_lo_x_m"].as_f64().unwrap(),
                p["panel"]["height_hi_x_m"].as_f64().unwrap(),
            ];
            // the synthesizer's lane 0 drives towards high x, along the
            // catalogue's road bearing
            (
                id,
                p["k"].as_f64().unwrap(),
                t,
                [panel.start_m, panel.end_m],
                fit.k,
            )
        })
        .collect()
}

#[test]
fn flush_and_stepped_panels_are_told_apart() {
    std::thread::scope(|s| {
        let flush = s.spawn(|| day(2024, None));
        let stepped = day(7, Some("level_step:0.04"));
        let flush = flush.join().unwrap();
        for (id, _, t, f, _) in crossings(&flush) {
            assert_eq!(t, [0.0, 0.0]);
            // measured: 11 mm at worst (C6, k 7.0)
            for v in f {
                assert!(v.abs() < 0.015, "{id}: flush panel fitted at {f:?}");
            }
        }
        let mut stepped_seen = 0;
        for (id, k_true, t, f, k) in crossings(&stepped) {
            if t[0] == 0.0 {
                assert!(f.iter().all(|v| v.abs() < 0.015), "{id}: {f:?}");
                continue;
            }
            stepped_seen += 1;
            // measured: within 2 mm at k 5.1, 8 mm at k 7.1
            for (a, b) in t.iter().zip(&f) {
                assert!(a * b > 0.0, "{id}: truth {t:?}, fitted {f:?}");
                assert!((a - b).abs() < 0.010, "{id}: truth {t:?}, fitted {f:?}");
            }
            // the step is not read as roughness
            assert!((k - k_true).abs() < 0.15, "{id}: k {k} truth {k_true}");
        }
        assert!(stepped_seen >= 1);
    });
}
