//! `passes` and `survey` carry each capture's damage ledger: on a copy of
//! the 4-minute fixture with a few seat values made unreadable inside one
//! pass's window, the ledger lists those rows, exactly the passes whose
//! window overlaps them are flagged `damaged_input`, and the result is
//! partial (exit 3). A catalogue place far from the drive is listed as
//! unreached with the closest the drive came to it.
mod common;
use common::{crossride, root};
use crossride::capture::damage::DamageEntry;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(ext: &str) -> PathBuf {
    common::fixture(&format!("fieldday-4min.{ext}"))
}

fn catalog_path() -> String {
    fixture("catalog.geojson").display().to_string()
}

/// A copy of the fixture pair in a fresh folder; its stem.
fn copy_fixture(dir: &Path) -> String {
    for ext in ["accel.csv", "gps.nmea"] {
        std::fs::copy(fixture(ext), dir.join(format!("day.{ext}"))).unwrap();
    }
    dir.join("day").display().to_string()
}

fn passes_json(stem: &str, catalog: &str) -> (i32, Value, String) {
    let (code, out, err) = crossride(&["passes", stem, "--catalog", catalog, "--json"]);
    let v = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    (code, v, err)
}

/// A pass's window on the logger clock. (Without one the code falls back
/// on the GPS-only window, whose end the output does not carry: the
/// checks below assert that every pass of the fixture has a window.)
fn window(p: &Value) -> Option<(f64, f64)> {
    Some((p["t_start_s"].as_f64()?, p["t_end_s"].as_f64()?))
}

fn flagged(p: &Value) -> bool {
    p["flags"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "damaged_input")
}

/// Replace the seat value of the data rows with `t_s` in `[a, b]` by `abc`;
/// the 1-based lines changed and their stamps.
fn damage_rows(csv: &Path, a: f64, b: f64) -> Vec<(u64, f64)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut hit = Vec::new();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            match f.first().and_then(|t| t.parse::<f64>().ok()) {
                Some(t) if f.len() == 3 && t >= a && t <= b => {
                    hit.push((i as u64 + 1, t));
                    format!("{},abc,{}", f[0], f[2])
                }
                _ => l.to_string(),
            }
        })
        .collect();
    std::fs::write(csv, lines.join("\n") + "\n").unwrap();
    hit
}

#[test]
fn damaged_rows_are_in_the_ledger_and_flag_exactly_the_passes_over_them() {
    let dir = tempfile::tempdir().unwrap();
    let stem = copy_fixture(dir.path());
    let (code, clean, err) = passes_json(&stem, &catalog_path());
    assert_eq!(code, 0, "{err}");
    assert_eq!(clean["captures"][0]["damage"], serde_json::json!([]));
    let passes = clean["passes"].as_array().unwrap();
    assert!(passes.iter().all(|p| !flagged(p) && window(p).is_some()));
    // An accepted pass well clear of every other pass's window: damage three
    // rows in its middle.
    let wins: Vec<(f64, f64)> = passes.iter().filter_map(window).collect();
    let target = passes
        .iter()
        .filter(|p| p["status"] == "ok")
        .filter_map(|p| Some((p, window(p)?)))
        .find(|(_, (a, b))| {
            let mid = 0.5 * (a + b);
            wins.iter()
                .filter(|(c, d)| *c <= mid + 2.0 && *d >= mid - 2.0)
                .count()
                == 1
        })
        .expect("a pass clear of the others");
    let (a, b) = target.1;
    // On a sample stamp (1 kHz), so that the range holds 3 rows.
    let mid = (0.5 * (a + b) * 1000.0).round() / 1000.0;
    let hit = damage_rows(
        &dir.path().join("day.accel.csv"),
        mid - 0.0001,
        mid + 0.0021,
    );
    assert_eq!(hit.len(), 3, "{hit:?}");
    let (t_lo, t_hi) = (hit[0].1, hit[2].1);
    // Expected from the undamaged run: the passes whose window holds the
    // damaged stamps.
    let expected: Vec<(String, String)> = passes
        .iter()
        .filter(|p| window(p).is_some_and(|(c, d)| c <= t_hi && d >= t_lo))
        .map(|p| (p["place_id"].to_string(), p["direction"].to_string()))
        .collect();
    assert_eq!(expected.len(), 1);

    let (code, r, err) = passes_json(&stem, &catalog_path());
    assert_eq!(code, 3, "damaged input is a partial result: {err}");
    assert!(err.contains("input damaged"), "{err}");
    let cap = &r["captures"][0];
    let damage = cap["damage"].as_array().unwrap();
    let bad: Vec<&Value> = damage
        .iter()
        .filter(|e| e["cause"] == "bad_value")
        .collect();
    // Every damaged row is in a bad_value entry's lines, and nothing else is.
    let lines_of = |e: &Value| {
        let l = e["lines"].as_array().unwrap();
        (l[0].as_u64().unwrap(), l[1].as_u64().unwrap())
    };
    for (line, _) in &hit {
        assert!(
            bad.iter().any(|e| {
                let (x, y) = lines_of(e);
                x <= *line && *line <= y
            }),
            "line {line} not in the ledger: {damage:?}"
        );
    }
    let covered: u64 = bad.iter().map(|e| lines_of(e).1 - lines_of(e).0 + 1).sum();
    assert_eq!(covered, 3, "{damage:?}");
    let lost: u64 = bad
        .iter()
        .map(|e| e["samples_lost"]["exact"].as_u64().unwrap())
        .sum();
    assert_eq!(lost, 3, "{damage:?}");
    assert_eq!(cap["damage_totals"]["samples_lost_exact"], 3);
    // Their logger times are the damaged rows' (one sample period of slack).
    let spans: Vec<(f64, f64)> = damage
        .iter()
        .filter_map(|e| Some((e["t_s"][0].as_f64()?, e["t_s"][1].as_f64()?)))
        .collect();
    assert!(!spans.is_empty());
    for (x, y) in &spans {
        assert!(*x >= t_lo - 0.0011 && *y <= t_hi + 0.0011, "{x} {y}");
    }

    let got: Vec<(String, String)> = r["passes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| flagged(p))
        .map(|p| (p["place_id"].to_string(), p["direction"].to_string()))
        .collect();
    assert_eq!(got, expected);
    // Lost samples split the record: the damaged pass is rejected as a
    // dropout, as before the ledger; the flag is added to that.
    let damaged = r["passes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| flagged(p))
        .unwrap();
    assert_eq!(damaged["status"], "rejected", "{damaged}");
    assert_eq!(cap["passes_damaged_input"], 1);
    // And in the damaged run itself, a pass is flagged exactly when its
    // window overlaps an entry's logger time.
    for p in r["passes"].as_array().unwrap() {
        let (c, d) = window(p).unwrap();
        let over = spans.iter().any(|(x, y)| *x <= d && *y >= c);
        assert_eq!(flagged(p), over, "{p}");
    }
    assert_eq!(
        r["passes"].as_array().unwrap().len(),
        passes.len(),
        "the damage costs no pass"
    );

    // The CSV carries the flag in its flags column; the human output lists
    // the ledger under the capture.
    let (code, csv, _) = crossride(&["passes", &stem, "--catalog", &catalog_path(), "--csv"]);
    assert_eq!(code, 3);
    let flagged_rows: Vec<&str> = csv
        .lines()
        .filter(|l| l.contains("damaged_input"))
        .collect();
    assert_eq!(flagged_rows.len(), 1, "{csv}");
    assert!(flagged_rows[0].contains(&expected[0].0.replace('"', "")));
    let (code, human, _) = crossride(&["passes", &stem, "--catalog", &catalog_path()]);
    assert_eq!(code, 3);
    assert!(
        human.contains(&format!(
            ": {} entries, 3 samples lost, 0 suspect; 1 passes flagged damaged_input",
            damage.len()
        )),
        "{human}"
    );
    // A line per entry, as the library words it.
    for e in damage {
        let e: DamageEntry = serde_json::from_value(e.clone()).unwrap();
        assert!(human.contains(&format!("    {}\n", e.human())), "{human}");
    }
}

/// WGS84 degrees of an NMEA `ddmm.mmmm` field.
fn nmea_deg(v: &str, hemi: &str) -> Option<f64> {
    let x: f64 = v.parse().ok()?;
    let d = (x / 100.0).trunc();
    let deg = d + (x - 100.0 * d) / 60.0;
    Some(if hemi == "S" || hemi == "W" {
        -deg
    } else {
        deg
    })
}

/// Every GGA fix with a position in the fixture's NMEA log.
fn fixes() -> Vec<(f64, f64)> {
    std::fs::read_to_string(fixture("gps.nmea"))
        .unwrap()
        .lines()
        .filter_map(|l| {
            let s = l.split('\t').next_back()?;
            let f: Vec<&str> = s.split(',').collect();
            if !f[0].ends_with("GGA") || f.len() < 7 || f[6] == "0" {
                return None;
            }
            Some((nmea_deg(f[2], f[3])?, nmea_deg(f[4], f[5])?))
        })
        .collect()
}

/// Great-circle distance, m (a sphere of 6371 km: good to 0.5 %).
fn haversine(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (p1, p2) = (a.0.to_radians(), b.0.to_radians());
    let (dp, dl) = (p2 - p1, (b.1 - a.1).to_radians());
    let h = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * 6_371_000.0 * h.sqrt().asin()
}

fn catalog_with(edit: impl FnOnce(&mut Vec<Value>)) -> (tempfile::TempDir, String) {
    let mut cat: Value =
        serde_json::from_str(&std::fs::read_to_string(catalog_path()).unwrap()).unwrap();
    edit(cat["features"].as_array_mut().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cat.geojson");
    std::fs::write(&p, serde_json::to_string(&cat).unwrap()).unwrap();
    (dir, p.display().to_string())
}

#[test]
fn a_place_far_from_the_drive_is_unreached_with_its_closest_distance() {
    let fx = fixes();
    assert!(fx.len() > 100);
    // 3 km north of the drive's northernmost fix.
    let north = fx
        .iter()
        .copied()
        .fold((f64::MIN, 0.0), |m, f| if f.0 > m.0 { f } else { m });
    let far = (north.0 + 0.027, north.1);
    let want = fx
        .iter()
        .map(|&f| haversine(f, far))
        .fold(f64::INFINITY, f64::min);
    assert!(want > 2500.0, "{want}");
    let (_keep, cat) = catalog_with(|fs| {
        let mut c9 = fs[1].clone();
        c9["properties"]["id"] = "C9".into();
        c9["geometry"]["coordinates"] = serde_json::json!([far.1, far.0]);
        fs.push(c9);
    });
    let stem = root().join("fixtures/fieldday-4min").display().to_string();
    let (code, r, err) = passes_json(&stem, &cat);
    assert_eq!(code, 0, "{err}");
    let un = r["unreached"].as_array().unwrap();
    assert_eq!(un.len(), 1, "{un:?}");
    assert_eq!(un[0]["place_id"], "C9");
    assert_eq!(un[0]["kind"], fs_kind(&cat));
    assert_eq!(un[0]["capture"], stem.as_str());
    let got = un[0]["closest_m"].as_f64().unwrap();
    assert!(
        (got - want).abs() <= 0.01 * want,
        "closest {got} m, haversine {want} m"
    );
    let (_, human, _) = crossride(&["passes", &stem, "--catalog", &cat]);
    assert!(
        human.contains(&format!(
            "no pass: {} C9: the drive came within",
            fs_kind(&cat)
        )),
        "{human}"
    );
    assert!(!human.contains("right catalogue"), "{human}");
}

fn fs_kind(cat: &str) -> String {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(cat).unwrap()).unwrap();
    v["features"][1]["properties"]["kind"]
        .as_str()
        .unwrap()
        .to_string()
}

#[test]
fn a_catalogue_far_from_every_drive_gets_a_hint() {
    // Every place moved 0.2° (22 km) north: no pass at all.
    let (_keep, cat) = catalog_with(|fs| {
        for f in fs.iter_mut() {
            let c = f["geometry"]["coordinates"].as_array_mut().unwrap();
            c[1] = (c[1].as_f64().unwrap() + 0.2).into();
        }
    });
    let stem = root().join("fixtures/fieldday-4min").display().to_string();
    let (_, r, _) = passes_json(&stem, &cat);
    assert_eq!(r["passes"], serde_json::json!([]));
    let n = r["unreached"].as_array().unwrap().len();
    assert_eq!(n, 10);
    let (_, human, _) = crossride(&["passes", &stem, "--catalog", &cat]);
    let hint = human
        .lines()
        .find(|l| l.contains("is this the right catalogue?"))
        .unwrap_or_else(|| panic!("{human}"));
    assert!(hint.starts_with("no pass: the closest the drive came to any catalogued place is "));
}

#[test]
fn a_survey_of_a_damaged_capture_is_partial_and_names_the_damage() {
    let dir = tempfile::tempdir().unwrap();
    let stem = copy_fixture(dir.path());
    // Three seat values in the second minute, wherever the passes are.
    let hit = damage_rows(&dir.path().join("day.accel.csv"), 70.0, 70.0025);
    assert_eq!(hit.len(), 3);
    let out = dir.path().join("report");
    let out_s = out.display().to_string();
    let (code, stdout, stderr) = crossride(&[
        "survey",
        &stem,
        "--catalog",
        &catalog_path(),
        "--out",
        &out_s,
        "--quiet",
        "--runs",
        "8",
    ]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let s: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("schemas/report.schema.json")).unwrap(),
    )
    .unwrap();
    let v = jsonschema::validator_for(&s).unwrap();
    let errors: Vec<String> = v
        .iter_errors(&r)
        .map(|e| format!("{e} at {}", e.instance_path))
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(r["complete"], false);
    let summary = &r["captures"][0]["summary"];
    assert_eq!(summary["damage_totals"]["samples_lost_exact"], 3);
    let n_flagged = r["passes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| flagged(p))
        .count();
    assert_eq!(summary["passes_damaged_input"], n_flagged as u64);
    let m = r["missing"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["what"] == "damage")
        .unwrap_or_else(|| panic!("{}", r["missing"]));
    assert_eq!(m["which"], stem.as_str());
    assert!(m["why"].as_str().unwrap().contains("bad_value"), "{m}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Damaged input"));
    assert!(html.contains(&format!("line {}", hit[0].0)));
}
