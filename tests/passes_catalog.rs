//! `schemas/catalog.schema.json` and the library's catalogue checks agree:
//! what one accepts the other accepts, on the sample, the fixtures and a
//! set of broken features.

mod common;

use common::{root, shared_dir};
use crossride::places::Catalog;
use serde_json::{json, Value};

fn validator() -> jsonschema::Validator {
    common::schema_validator("catalog.schema.json")
}

#[test]
fn real_catalogues_pass_both() {
    let v = validator();
    for p in [
        shared_dir().join("samples/crossings.geojson"),
        root().join("fixtures/fieldday.catalog.geojson"),
    ] {
        let text = std::fs::read_to_string(&p).unwrap();
        let doc: Value = serde_json::from_str(&text).unwrap();
        assert!(v.is_valid(&doc), "{}", p.display());
        assert!(Catalog::parse(&text, "x").is_ok(), "{}", p.display());
    }
}

fn with_props(props: Value) -> Value {
    json!({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [30.0, 37.0]}, "properties": props}
    ]})
}

#[test]
fn broken_features_fail_both() {
    let v = validator();
    let bad = [
        json!({"id": "A", "kind": "crossing", "road_bearing_deg": 10, "tracks": 3}),
        json!({"id": "A", "kind": "crossing", "road_bearing_deg": 10}),
        json!({"id": "A", "kind": "crossing", "road_bearing_deg": 360, "tracks": 1}),
        json!({"id": "A", "kind": "crossing", "road_bearing_deg": 1, "tracks": 1, "severity": "X"}),
        json!({"id": "A", "kind": "crossing", "road_bearing_deg": 1, "tracks": 1, "gauge_m": 0}),
        json!({"id": "", "kind": "crossing", "road_bearing_deg": 1, "tracks": 1}),
        json!({"kind": "bump", "road_bearing_deg": 1, "chord_m": 1, "height_m": 0.1}),
        json!({"id": "B", "kind": "bump", "road_bearing_deg": 1, "height_m": 0.1}),
        json!({"id": "B", "kind": "bump", "road_bearing_deg": 1, "chord_m": 1, "height_m": 0.1, "shape": "sine"}),
        json!({"id": "K", "kind": "tunnel", "road_bearing_deg": 1}),
        json!({"id": "K", "kind": "bump", "road_bearing_deg": "north", "chord_m": 1, "height_m": 0.1}),
    ];
    for props in bad {
        let doc = with_props(props.clone());
        assert!(!v.is_valid(&doc), "schema accepts {props}");
        assert!(
            Catalog::parse(&doc.to_string(), "x").is_err(),
            "library accepts {props}"
        );
    }
    let good = with_props(
        json!({"id": "G", "kind": "bump", "road_bearing_deg": 0, "chord_m": 3.7, "height_m": 0.08, "extra": "kept"}),
    );
    assert!(v.is_valid(&good) && Catalog::parse(&good.to_string(), "x").is_ok());
    let mut pt = good.clone();
    pt["features"][0]["geometry"]["coordinates"] = json!([30.0, 91.0]);
    assert!(!v.is_valid(&pt) && Catalog::parse(&pt.to_string(), "x").is_err());
}
