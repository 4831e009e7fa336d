//! `crossride diagnose`: JSON keys, human output, exit codes.
mod common;
use common::crossride;

#[test]
fn json_has_the_issue_keys_on_the_fixture_head() {
    // The 4-minute CSV fixture: few passes, so either a diagnosis with every
    // key or exit 2 naming the shortage; both are checked.
    let (code, out, err) = crossride(&[
        "diagnose",
        "fixtures/fieldday-4min",
        "--catalog",
        "fixtures/fieldday-4min.catalog.geojson",
        "--json",
    ]);
    if code == 2 {
        assert!(err.contains("too few usable passes"), "{err}");
        return;
    }
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "cause",
        "parameter",
        "evidence",
        "candidates",
        "gain",
        "heldout_passes",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for c in v["candidates"].as_array().unwrap() {
        for k in ["cause", "heldout_gain", "significance", "selected"] {
            assert!(c.get(k).is_some(), "candidate missing {k}");
        }
    }
}

#[test]
fn unusable_input_is_exit_2() {
    let (code, _, err) = crossride(&[
        "diagnose",
        "no/such.mcap",
        "--catalog",
        "fixtures/fieldday.catalog.geojson",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no/such"), "{err}");
    let (code, _, err) = crossride(&[
        "diagnose",
        "fixtures/fieldday.mcap",
        "--catalog",
        "no/such.geojson",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no/such.geojson"), "{err}");
    let (code, _, err) = crossride(&[
        "diagnose",
        "fixtures/fieldday.mcap",
        "--catalog",
        "fixtures/fieldday.catalog.geojson",
        "--calibration",
        "no/such-calibration.json",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no/such-calibration.json"), "{err}");
}
