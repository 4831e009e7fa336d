//! The survey as a library call: `crossride::survey::run` gives what
//! `crossride survey` writes, reports its stages in order to the front
//! end's `Progress`, and decides completeness itself.

mod common;

use common::{crossride, fixture};
use crossride::survey::{run, CalibrationSource, Progress, Stage, SurveyConfig};
use serde_json::Value;

/// Every call a front end would see.
#[derive(Default)]
struct Recorder {
    begun: Vec<(Stage, Option<usize>)>,
    items: Vec<(String, bool)>,
    ended: Vec<(Stage, f64)>,
}

impl Progress for Recorder {
    fn begin(&mut self, stage: Stage, items: Option<usize>, _what: &str) {
        self.begun.push((stage, items));
    }
    fn item(&mut self, what: &str, done: bool) {
        self.items.push((what.to_string(), done));
    }
    fn end(&mut self, stage: Stage, elapsed_s: f64) {
        self.ended.push((stage, elapsed_s));
    }
}

fn without_timings(mut v: Value) -> Value {
    v.as_object_mut()
        .expect("report.json is an object")
        .remove("timings_s");
    v
}

#[test]
fn the_library_call_is_the_command() {
    let capture = fixture("fieldday-4min").display().to_string();
    let catalog = fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string();
    let mut cfg = SurveyConfig {
        captures: vec![capture.clone()],
        catalog: catalog.clone(),
        calibration: CalibrationSource::Fit,
        model: Default::default(),
        calibrate: Default::default(),
        diagnose: Default::default(),
        read: Default::default(),
    };
    cfg.model.runs = 20;
    let mut rec = Recorder::default();
    let survey = run(&cfg, &mut rec).expect("the fixture surveys");

    // Stages in order, each begun and ended once; the counted ones count.
    let order = [
        Stage::ReadAndPasses,
        Stage::Calibration,
        Stage::CrossingModels,
        Stage::BumpTraces,
        Stage::Diagnosis,
        Stage::Assembly,
    ];
    let begun: Vec<Stage> = rec.begun.iter().map(|b| b.0).collect();
    let ended: Vec<Stage> = rec.ended.iter().map(|e| e.0).collect();
    assert_eq!(begun, order);
    assert_eq!(ended, order);
    assert_eq!(rec.begun[0].1, Some(1), "one capture");
    let crossings = survey.crossings.len();
    assert_eq!(rec.begun[2].1, Some(crossings));
    let done = rec.items.iter().filter(|i| i.1).count();
    assert_eq!(
        done,
        1 + crossings,
        "each capture and crossing finished once"
    );
    for s in order {
        let t = survey.timings_s[s.as_str()];
        let told = rec.ended.iter().find(|e| e.0 == s).unwrap().1;
        assert!(t >= 0.0 && t == told, "{}: {t} vs {told}", s.as_str());
    }
    assert_eq!(survey.complete, survey.missing.is_empty());

    // The same survey through the command, byte for byte but the timings.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let (code, _, err) = crossride(&[
        "survey",
        &capture,
        "--catalog",
        &catalog,
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "20",
        "--quiet",
    ]);
    assert_eq!(code, if survey.complete { 0 } else { 3 }, "{err}");
    let written: Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let ours: Value =
        serde_json::from_str(&crossride::report::files::report_json(&survey)).unwrap();
    assert_eq!(without_timings(written), without_timings(ours));
}

#[test]
fn an_unreadable_catalogue_is_an_error_and_a_missing_capture_a_partial_survey() {
    let mut cfg = SurveyConfig {
        captures: vec!["/nonexistent/capture.mcap".into()],
        catalog: "/nonexistent/catalog.geojson".into(),
        calibration: CalibrationSource::Fit,
        model: Default::default(),
        calibrate: Default::default(),
        diagnose: Default::default(),
        read: Default::default(),
    };
    let e = run(&cfg, &mut crossride::survey::NoProgress).unwrap_err();
    assert!(
        e.to_string().contains("/nonexistent/catalog.geojson"),
        "{e}"
    );
    cfg.catalog = fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string();
    let s = run(&cfg, &mut crossride::survey::NoProgress).unwrap();
    assert!(!s.complete);
    assert!(!s.captures[0].read);
    assert!(s
        .missing
        .iter()
        .any(|m| m.what.as_str() == "capture" && m.which == "/nonexistent/capture.mcap"));
}
