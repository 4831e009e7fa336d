use super::*;
use crate::rng::Stream;
use crate::track::{GateConfig, GpsFix, Track};
use chrono::{Duration, TimeZone, Utc};

fn shared_dir() -> std::path::PathBuf {
    if let Ok(d) = std::env::var("CROSSRIDE_SHARED") {
        return d.into();
    }
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared");
    if p.exists() {
        p
    } else {
        "/work/shared".into()
    }
}

fn feature(props: &str) -> String {
    format!(
        r#"{{"type":"Feature","geometry":{{"type":"Point","coordinates":[30.0,37.0]}},"properties":{props}}}"#
    )
}

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type":"FeatureCollection","features":[{}]}}"#,
        features.join(",")
    )
}

#[test]
fn sample_catalogue_windows_follow_the_documented_geometry() {
    let cat = Catalog::read(
        shared_dir()
            .join("samples/crossings.geojson")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(cat.places.len(), 10);
    let by = |id: &str| cat.places.iter().find(|p| p.id == id).unwrap();
    // 2·3.5 + 2·1.5 + 3.0 and 2·3.5 + 1.5 (capture-format.md); bumps 2·5 + chord.
    assert!((by("C1").window_m() - 13.0).abs() < 1e-12);
    assert!((by("C4").window_m() - 8.5).abs() < 1e-12);
    assert!((by("B1").window_m() - 13.7).abs() < 1e-12);
    assert!((by("B2").window_m() - 11.2).abs() < 1e-12);
    assert_eq!(by("C1").rails_m(), vec![3.5, 5.0, 8.0, 9.5]);
    let PlaceKind::Crossing(c) = &by("C7").kind else {
        panic!()
    };
    assert_eq!(
        (c.severity, c.groove_depth_m, c.groove_width_m),
        (None, 0.025, 0.10)
    );
    let PlaceKind::Crossing(c) = &by("C3").kind else {
        panic!()
    };
    assert_eq!(c.severity, Some(Severity::H));
}

#[test]
fn surface_has_grooves_inside_each_track_and_an_arc_bump() {
    let f = feature(r#"{"id":"X","kind":"crossing","road_bearing_deg":0,"tracks":1}"#);
    let c = &Catalog::parse(&collection(&[f]), "t").unwrap().places[0];
    assert_eq!(c.surface_m(3.45), 0.0);
    assert_eq!(c.surface_m(3.55), -0.03); // inner side of the first rail
    assert_eq!(c.surface_m(4.95), -0.03); // inner side of the second
    assert_eq!(c.surface_m(5.05), 0.0);
    let f =
        feature(r#"{"id":"B","kind":"bump","road_bearing_deg":0,"chord_m":3.0,"height_m":0.1}"#);
    let b = &Catalog::parse(&collection(&[f]), "t").unwrap().places[0];
    assert!((b.surface_m(6.5) - 0.1).abs() < 1e-12);
    // Circle through the chord ends: R = (1.5² + 0.1²)/0.2 = 11.3; 0.5 m off centre.
    let r: f64 = 11.3;
    assert!((b.surface_m(7.0) - ((r * r - 0.25).sqrt() - (r - 0.1))).abs() < 1e-12);
    assert_eq!(b.surface_m(4.99), 0.0);
}

fn expect_err(props: &str, index_of_bad: usize, property: &str) {
    let good = feature(r#"{"id":"G","kind":"crossing","road_bearing_deg":10,"tracks":2}"#);
    let mut fs = vec![good];
    fs.insert(index_of_bad, feature(props));
    let e = Catalog::parse(&collection(&fs), "cat.geojson").unwrap_err();
    match &e {
        CatalogError::Feature {
            index,
            property: p,
            file,
            ..
        } => {
            assert_eq!(
                (*index, p.as_str(), file.as_str()),
                (index_of_bad, property, "cat.geojson"),
                "{e}"
            );
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains(&format!("feature {index_of_bad}")) && msg.contains(property),
        "{msg}"
    );
}

#[test]
fn catalogue_errors_name_feature_and_property() {
    expect_err(
        r#"{"id":"T3","kind":"crossing","road_bearing_deg":10,"tracks":3}"#,
        1,
        "tracks",
    );
    expect_err(
        r#"{"id":"K","kind":"tunnel","road_bearing_deg":10}"#,
        0,
        "kind",
    );
    expect_err(
        r#"{"id":"B","kind":"bump","road_bearing_deg":10,"height_m":0.1}"#,
        1,
        "chord_m",
    );
    expect_err(
        r#"{"id":"R","kind":"crossing","road_bearing_deg":360,"tracks":1}"#,
        1,
        "road_bearing_deg",
    );
    expect_err(
        r#"{"id":"S","kind":"crossing","road_bearing_deg":1,"tracks":1,"severity":"X"}"#,
        1,
        "severity",
    );
    expect_err(
        r#"{"id":"A","kind":"crossing","road_bearing_deg":1,"tracks":1,"gauge_m":-1}"#,
        1,
        "gauge_m",
    );
    expect_err(
        r#"{"id":"G","kind":"crossing","road_bearing_deg":1,"tracks":1}"#,
        1,
        "id",
    );
    expect_err(
        r#"{"id":"H","kind":"bump","road_bearing_deg":1,"chord_m":1,"height_m":0.6}"#,
        1,
        "height_m",
    );
    expect_err(
        r#"{"kind":"bump","road_bearing_deg":1,"chord_m":1,"height_m":0.1}"#,
        1,
        "id",
    );
    let e = Catalog::parse(
        &collection(&[
            feature(r#"{"id":"Q","kind":"crossing","road_bearing_deg":1,"tracks":2}"#)
                .replace("[30.0,37.0]", "[37.0,95.0]"),
        ]),
        "c",
    )
    .unwrap_err();
    assert!(
        matches!(e, CatalogError::Feature { ref id, ref property, .. } if id == "Q" && property == "geometry.coordinates"),
        "{e}"
    );
    assert!(matches!(
        Catalog::parse("{\"type\":\"Feature\"}", "c"),
        Err(CatalogError::NotCollection { .. })
    ));
    assert!(matches!(
        Catalog::parse("{\"type\":", "c"),
        Err(CatalogError::Json { line: 1, .. })
    ));
}

// ---- detection on hand-made drives ----

const LAT: f64 = 37.0;

fn m_per_deg_lon() -> f64 {
    let (a, e2) = (6_378_137.0_f64, 6.694_379_990_14e-3_f64);
    let s2 = LAT.to_radians().sin().powi(2);
    a / (1.0 - e2 * s2).sqrt() * LAT.to_radians().cos() * std::f64::consts::PI / 180.0
}

/// A drive along the parallel `LAT`, east position `e(t)` m from lon 30.
fn drive(n: usize, e: impl Fn(f64) -> f64, v: impl Fn(f64) -> f64) -> Track {
    let t0 = Utc.with_ymd_and_hms(2021, 6, 14, 9, 30, 0).unwrap();
    let fixes: Vec<GpsFix> = (0..n)
        .map(|i| {
            let t = i as f64;
            GpsFix::new(
                t0 + Duration::seconds(i as i64),
                Some(t + 0.4),
                LAT,
                30.0 + e(t) / m_per_deg_lon(),
                Some(v(t).abs()),
                Some(if v(t) >= 0.0 { 90.0 } else { 270.0 }),
            )
        })
        .collect();
    Track::build(&fixes, &GateConfig::default(), None).unwrap()
}

/// A double-track crossing `at_m` east of lon 30, road running east.
fn crossing_at(at_m: f64) -> Catalog {
    let f = format!(
        r#"{{"type":"Feature","geometry":{{"type":"Point","coordinates":[{},{LAT}]}},
        "properties":{{"id":"C","kind":"crossing","road_bearing_deg":90,"tracks":2}}}}"#,
        30.0 + at_m / m_per_deg_lon()
    );
    Catalog::parse(&collection(&[f]), "t").unwrap()
}

#[test]
fn straight_drive_both_ways_finds_one_pass_each_with_gps_window() {
    let cat = crossing_at(200.0);
    // East at 10 m/s from e = 0, fixes stamped 0.4 s after their second.
    let tr = drive(40, |t| 10.0 * t, |_| 10.0);
    let c = detect(&tr, 0, &cat.places[0], &DetectConfig::default());
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].direction, Direction::Forward);
    // Window start at 200 − 6.5 m: t = 19.35 s after the first fix, + 0.4.
    assert!((c[0].t_start_s.unwrap() - 19.75).abs() < 1e-3, "{:?}", c[0]);
    assert!((c[0].t_end_s.unwrap() - 21.05).abs() < 1e-3);
    assert!((c[0].speed_mps.unwrap() - 10.0).abs() < 1e-6);
    assert!(c[0].problem.is_none());
    let back = drive(40, |t| 390.0 - 10.0 * t, |_| -10.0);
    let c = detect(&back, 0, &cat.places[0], &DetectConfig::default());
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].direction, Direction::Backward);
    // Entering at 206.5 m: 18.35 s.
    assert!((c[0].t_start_s.unwrap() - 18.75).abs() < 1e-3);
}

#[test]
fn out_and_back_past_the_place_gives_two_passes() {
    let cat = crossing_at(100.0);
    // Turns at e = 200 m (t = 20): passes at ~10 s and ~30 s.
    let tr = drive(41, |t| 200.0 - (t - 20.0).powi(2) / 2.0, |t| -(t - 20.0));
    let c = detect(&tr, 0, &cat.places[0], &DetectConfig::default());
    assert_eq!(c.len(), 2, "{c:?}");
    assert_eq!(
        (c[0].direction, c[1].direction),
        (Direction::Forward, Direction::Backward)
    );
    assert!(c.iter().all(|c| c.problem.is_none()));
}

#[test]
fn u_turn_inside_the_window_is_rejected_with_reason() {
    let cat = crossing_at(198.0);
    // Turns at e = 200 m, 2 m past the centre, inside the 13 m window.
    let tr = drive(41, |t| 200.0 - (t - 20.0).powi(2) / 2.0, |t| -(t - 20.0));
    let c = detect(&tr, 0, &cat.places[0], &DetectConfig::default());
    assert_eq!(c.len(), 1, "{c:?}");
    assert_eq!(c[0].problem.map(|r| r.as_str()), Some("u_turn_in_window"));
}

#[test]
fn stop_on_the_crossing_is_rejected_with_reason() {
    let cat = crossing_at(100.0);
    // 10 m/s to e = 100 at t = 10, stand 10 s, go on.
    let e = |t_s: f64| (10.0 * t_s).min(100.0) + (10.0 * (t_s - 20.0)).max(0.0);
    let v = |t_s: f64| {
        if (10.0..20.0).contains(&t_s) {
            0.0
        } else {
            10.0
        }
    };
    let tr = drive(40, e, v);
    let c = detect(&tr, 0, &cat.places[0], &DetectConfig::default());
    assert_eq!(c.len(), 1, "{c:?}");
    assert_eq!(c[0].problem.map(|r| r.as_str()), Some("stopped_in_window"));
}

#[test]
fn a_parallel_road_is_not_a_pass() {
    let cat = crossing_at(100.0);
    let t0 = Utc.with_ymd_and_hms(2021, 6, 14, 9, 30, 0).unwrap();
    // 40 m north of the place.
    let fixes: Vec<GpsFix> = (0..30)
        .map(|i| {
            GpsFix::new(
                t0 + Duration::seconds(i),
                Some(i as f64),
                LAT + 40.0 / 111_000.0,
                30.0 + 10.0 * i as f64 / m_per_deg_lon(),
                Some(10.0),
                Some(90.0),
            )
        })
        .collect();
    let tr = Track::build(&fixes, &GateConfig::default(), None).unwrap();
    assert!(detect(&tr, 0, &cat.places[0], &DetectConfig::default()).is_empty());
}

// ---- alignment on a simulated quarter car ----

/// Floor acceleration of the paper's quarter car with seat (Table 2) over
/// `road(x)` at constant speed, RK4 at 20 kHz, sampled at 1 kHz, plus
/// sensor noise of s.d. `noise_mps2`. Window start at `t_start_s`, record
/// from 0.
fn floor_record(
    road: &dyn Fn(f64) -> f64,
    v_mps: f64,
    t_start_s: f64,
    n: usize,
    noise_mps2: f64,
) -> Vec<f64> {
    let (mse, m1, m2, kse, k1, k2, cse, c1) = (
        110.0, 274.0, 41.1, 8000.0, 17344.2, 178_922.0, 3000.0, 1644.0,
    );
    let f = |s: &[f64; 6], zr_m: f64| -> [f64; 6] {
        let [zs, z1, z2, vs, v1, v2] = *s;
        let fse = kse * (zs - z1) + cse * (vs - v1);
        let f1 = k1 * (z1 - z2) + c1 * (v1 - v2);
        [
            vs,
            v1,
            v2,
            -fse / mse,
            (fse - f1) / m1,
            (f1 - k2 * (z2 - zr_m)) / m2,
        ]
    };
    let acc1 = |s: &[f64; 6], zr_m: f64| f(s, zr_m)[4];
    let sub = 20;
    let h = 1e-3 / f64::from(sub);
    let mut s = [0.0; 6];
    let mut rng = Stream::new(7, 1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 * 1e-3;
        out.push(acc1(&s, road(v_mps * (t - t_start_s))) + 9.80665 + noise_mps2 * rng.normal());
        for j in 0..sub {
            let tt = t + f64::from(j) * h;
            let zr0 = road(v_mps * (tt - t_start_s));
            let zrm = road(v_mps * (tt + h / 2.0 - t_start_s));
            let zr1 = road(v_mps * (tt + h - t_start_s));
            let add = |a: &[f64; 6], b: &[f64; 6], dt_s: f64| {
                let mut r = *a;
                r.iter_mut().zip(b).for_each(|(x, y)| *x += dt_s * y);
                r
            };
            let k1v = f(&s, zr0);
            let k2v = f(&add(&s, &k1v, h / 2.0), zrm);
            let k3v = f(&add(&s, &k2v, h / 2.0), zrm);
            let k4v = f(&add(&s, &k3v, h), zr1);
            for q in 0..6 {
                s[q] += h / 6.0 * (k1v[q] + 2.0 * k2v[q] + 2.0 * k3v[q] + k4v[q]);
            }
        }
    }
    out
}

/// A rough road: Brownian heights (ISO 8608-like n⁻² spectrum), `sd_per_m`
/// metres of increment s.d. per √m, on a 5 mm grid.
fn brownian(seed: u64, sd_per_m: f64, len_m: f64) -> Vec<f64> {
    let mut r = Stream::new(seed, 2);
    let dx: f64 = 0.005;
    let mut h = vec![0.0];
    for _ in 0..(len_m / dx) as usize {
        let last = *h.last().unwrap_or(&0.0);
        h.push(last + sd_per_m * dx.sqrt() * r.normal());
    }
    h
}

fn check_alignment(cat: &Catalog, v_mps: f64, sd_per_m: f64, tol_m: f64, speed_tol: f64) {
    let place = &cat.places[0];
    let t_true = 3.2137;
    let rough = brownian(3, sd_per_m, 200.0);
    let road = |x_m: f64| {
        let i = ((x_m + 40.0) / 0.005).clamp(0.0, (rough.len() - 1) as f64) as usize;
        rough[i] + place.surface_m(x_m)
    };
    let n = (t_true * 1000.0) as usize + (place.window_m() / v_mps * 1000.0) as usize + 3000;
    let x = floor_record(&road, v_mps, t_true, n, 0.01);
    let s = Series {
        t0_s: 0.0,
        rate_hz: 1000.0,
        x: &x,
    };
    // GPS says 1.6 s late, 2 % slow.
    let tg = t_true + 1.6;
    let a = align(
        &s,
        place,
        v_mps * 0.98,
        None,
        tg - 2.5,
        tg + 1.0,
        &AlignConfig::default(),
    )
    .unwrap();
    let err_m = (a.t_start_s - t_true) * v_mps;
    assert!(
        err_m.abs() < tol_m,
        "start off by {err_m} m at {v_mps} m/s: {a:?}"
    );
    assert!(
        (a.speed_mps / v_mps - 1.0).abs() < speed_tol,
        "speed {} vs {v_mps}: {a:?}",
        a.speed_mps
    );
    assert!(!a.weak, "{a:?}");
}

#[test]
fn alignment_finds_a_double_crossing_on_a_rough_road() {
    let cat = crossing_at(0.0);
    for v in [20.0 / 3.6, 50.0 / 3.6] {
        check_alignment(&cat, v, 0.01, 0.05, 0.01);
    }
}

#[test]
fn alignment_finds_a_single_crossing_and_a_bump() {
    let f = feature(r#"{"id":"S","kind":"crossing","road_bearing_deg":0,"tracks":1}"#);
    check_alignment(
        &Catalog::parse(&collection(&[f]), "t").unwrap(),
        40.0 / 3.6,
        0.01,
        0.05,
        0.01,
    );
    let f =
        feature(r#"{"id":"B","kind":"bump","road_bearing_deg":0,"chord_m":3.7,"height_m":0.08}"#);
    // Class A roughness (ISO 8608 k = 3: ≈ 2.5 mm per √m); the bump's speed
    // is only good to its 1 % grid, so passes use the GPS speed for bumps.
    check_alignment(
        &Catalog::parse(&collection(&[f]), "t").unwrap(),
        30.0 / 3.6,
        0.0025,
        0.1,
        0.03,
    );
}

#[test]
fn alignment_on_noise_alone_is_weak() {
    let cat = crossing_at(0.0);
    let mut r = Stream::new(11, 3);
    let x: Vec<f64> = (0..8000).map(|_| 9.8 + 0.3 * r.normal()).collect();
    let s = Series {
        t0_s: 0.0,
        rate_hz: 1000.0,
        x: &x,
    };
    let a = align(
        &s,
        &cat.places[0],
        10.0,
        None,
        2.0,
        5.0,
        &AlignConfig::default(),
    )
    .unwrap();
    assert!(a.weak, "{a:?}");
    // A search outside the record is refused, not a panic.
    assert!(align(
        &s,
        &cat.places[0],
        10.0,
        None,
        20.0,
        25.0,
        &AlignConfig::default()
    )
    .is_none());
}

#[test]
fn closest_approach_is_to_the_polyline_between_fixes() {
    // East at 10 m/s for 59 s: fixes every 10 m from e = 0 to 590 m.
    let tr = drive(60, |t| 10.0 * t, |_| 10.0);
    let m_per_deg_lat = 111_000.0; // close enough: the check below is to 1 %
    let at = |e_m: f64, n_m: f64| {
        let f = format!(
            r#"{{"type":"Feature","geometry":{{"type":"Point","coordinates":[{},{}]}},"properties":{{"id":"P","kind":"crossing","road_bearing_deg":0,"tracks":1}}}}"#,
            30.0 + e_m / m_per_deg_lon(),
            LAT + n_m / m_per_deg_lat
        );
        Catalog::parse(&collection(&[f]), "t").unwrap().places[0].clone()
    };
    let d = closest_m(&tr, &at(305.0, 200.0)).unwrap();
    assert!((d - 200.0).abs() < 2.0, "{d}");
    // Abeam the middle of a segment: the perpendicular (3 m), not the
    // distance to the nearest fix (5.8 m).
    let near = closest_m(&tr, &at(305.0, 3.0)).unwrap();
    assert!((near - 3.0).abs() < 0.1, "{near}");
    // Beyond the last fix: the distance to it.
    let end = closest_m(&tr, &at(700.0, 0.0)).unwrap();
    assert!((end - 110.0).abs() < 0.5, "{end}");
}

#[test]
fn severity_keys_keep_the_name_order_and_lookup() {
    use std::collections::BTreeMap;
    let m: BTreeMap<Severity, u8> = Severity::ALL.into_iter().zip([1, 2, 3]).collect();
    assert_eq!(serde_json::to_string(&m).unwrap(), r#"{"H":3,"L":1,"M":2}"#);
    assert_eq!(m.get("M"), Some(&2));
    let back: BTreeMap<Severity, u8> = serde_json::from_str(r#"{"L":1,"H":3}"#).unwrap();
    assert_eq!(back.keys().map(|s| s.as_str()).collect::<String>(), "HL");
    assert_eq!(Severity::from_name("X"), None);
}

/// The bundled 4-minute field day and its catalogue.
fn fieldday_4min() -> (crate::capture::Capture, Catalog) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let cap = crate::capture::read(dir.join("fieldday-4min").to_str().unwrap()).unwrap();
    let cat = Catalog::read(dir.join("fieldday-4min.catalog.geojson").to_str().unwrap()).unwrap();
    (cap, cat)
}

fn metrics_of(p: &PassRecord) -> [Option<f64>; 5] {
    [
        p.awz_seat_mps2,
        p.aw_floor_mps2,
        p.vdv_seat_m_s175,
        p.mtvv_seat_mps2,
        p.crest_seat,
    ]
}

#[test]
fn a_bad_sample_rate_rejects_every_pass_it_would_measure() {
    let (cap, cat) = fieldday_4min();
    let (good, _) = analyze(&cap, &cat, &PassConfig::default());
    let measured: Vec<&PassRecord> = good.iter().filter(|p| p.status == PassStatus::Ok).collect();
    assert!(!measured.is_empty(), "the fixture has measured passes");
    // Infinite, NaN, zero, negative, or too slow for Wk (Nyquist below 2·f1).
    for bad in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -1000.0,
        0.5,
    ] {
        let mut cap = cap.clone();
        cap.meta.sample_rate_hz = bad;
        let (passes, _) = analyze(&cap, &cat, &PassConfig::default());
        assert_eq!(passes.len(), good.len(), "rate {bad}");
        for (p, g) in passes.iter().zip(&good) {
            assert_ne!(p.status, PassStatus::Ok, "rate {bad}: {p:?}");
            assert!(
                metrics_of(p).iter().all(Option::is_none),
                "rate {bad}: {p:?}"
            );
            // A pass rejected for its own reason keeps it; every other one
            // says the rate is the cause.
            let want = g.reason.map(|r| r.as_str()).unwrap_or("bad_sample_rate");
            assert_eq!(p.reason.map(|r| r.as_str()), Some(want), "rate {bad}");
        }
    }
}

#[test]
fn a_metric_that_is_not_finite_rejects_the_pass() {
    let (mut cap, cat) = fieldday_4min();
    let (good, _) = analyze(&cap, &cat, &PassConfig::default());
    let measured = good.iter().filter(|p| p.status == PassStatus::Ok).count();
    assert!(measured > 0, "the fixture has measured passes");
    // A seat sensitivity of 0 mV/g turns every seat sample into ±∞ m/s²:
    // the rate is fine, the seat figures are not.
    cap.seat.as_mut().unwrap().sensitivity_mv_per_g = 0.0;
    let (passes, _) = analyze(&cap, &cat, &PassConfig::default());
    assert!(!passes.is_empty());
    let mut rejected = 0;
    for p in &passes {
        assert_ne!(p.status, PassStatus::Ok, "{p:?}");
        assert!(metrics_of(p).iter().all(Option::is_none), "{p:?}");
        if p.reason.map(|r| r.as_str()) == Some("metric_not_finite") {
            rejected += 1;
        }
    }
    assert_eq!(rejected, measured, "{passes:?}");
}
