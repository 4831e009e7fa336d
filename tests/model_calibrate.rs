//! `calibrate --model`: a field day synthesized with a tire that envelops the
//! road (its input is the road averaged over the contact length) is
//! calibrated with the base model and with the `tire_envelope` extension.
//! With the right extension the vehicle comes back (the base fit makes the
//! tire much softer to imitate the bridging) and the held-out bump passes
//! are predicted better; `simulate` reads the extension back from the
//! calibration.

mod common;
use common::crossride;
use serde_json::Value;

fn synth(dir: &std::path::Path, effect: &str) {
    common::synth([
        "--seed",
        "12",
        "--minutes",
        "24",
        "--format",
        "mcap",
        "--effect",
        effect,
        "--out",
        dir.to_str().unwrap(),
    ]);
}

fn calibrate(dir: &std::path::Path, model: &str) -> Value {
    let cap = dir.join("fieldday.mcap");
    let cat = dir.join("fieldday.catalog.geojson");
    let out = dir.join(format!("cal-{}.json", model.replace(':', "-")));
    let (code, _, err) = crossride(&[
        "calibrate",
        cap.to_str().unwrap(),
        "--catalog",
        cat.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--model",
        model,
    ]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn the_right_extension_brings_the_vehicle_back_and_predicts_better() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "tire_envelope:0.3");
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("fieldday.truth.json")).unwrap(),
    )
    .unwrap();
    let k2_true = truth["vehicle"]["k2_n_per_m"].as_f64().unwrap();
    let base = calibrate(dir.path(), "none");
    let ext = calibrate(dir.path(), "tire_envelope:0.3");
    let k2 = |c: &Value| c["vehicle"]["K2"]["value"].as_f64().unwrap();
    let err = |c: &Value| (k2(c) / k2_true - 1.0).abs();
    assert!(err(&ext) < 0.05, "extended K2 {} vs {k2_true}", k2(&ext));
    assert!(err(&base) > 0.10, "base K2 {} vs {k2_true}", k2(&base));
    let r2 = |c: &Value| c["fit"]["r2_awz_heldout"].as_f64().unwrap();
    assert!(
        r2(&ext) > r2(&base),
        "held-out R² {} vs base {}",
        r2(&ext),
        r2(&base)
    );
    assert_eq!(ext["model"]["extension"], "tire_envelope");
    assert!(
        base.get("model").is_none(),
        "the base calibration names no model"
    );

    // simulate takes the extension from the calibration (and says so).
    let cal = dir.path().join("cal-tire_envelope-0.3.json");
    let run = |extra: &[&str]| -> Value {
        let mut a = vec![
            "simulate",
            "--tracks",
            "1",
            "--k",
            "5",
            "--speed-kmh",
            "10",
            "--groove-depth-m",
            "0.03",
            "--runs",
            "50",
            "--json",
            "--calibration",
            cal.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let (code, out, err) = crossride(&a);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let with = run(&[]);
    let without = run(&["--model", "none"]);
    assert_eq!(with["model"]["extension"], "tire_envelope");
    // A 0.3 m footprint bridges 7–10 cm grooves: far less seat vibration at
    // walking pace.
    let (a, b) = (
        with["awz_mean"].as_f64().unwrap(),
        without["awz_mean"].as_f64().unwrap(),
    );
    assert!(a < 0.7 * b, "with envelope {a}, without {b}");
}
