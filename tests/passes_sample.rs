//! The independent sample capture (`shared/samples/`) and its catalogue:
//! every crossing and bump found, in both directions.

use crossride::capture::{Block, Capture, Metadata, NmeaLine, Sensor};
use crossride::places::{analyze, Catalog, PassConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn shared_dir() -> PathBuf {
    if let Ok(d) = std::env::var("CROSSRIDE_SHARED") {
        return d.into();
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if p.exists() {
        p
    } else {
        "/work/shared".into()
    }
}

fn kv(line: &str) -> BTreeMap<String, String> {
    line.trim_start_matches("# ")
        .split(' ')
        .filter_map(|p| p.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// A minimal reader of the documented CSV pair, enough for this test
/// (the project's reader lives in `capture`).
fn read_csv_pair(stem: &str) -> Capture {
    let text = std::fs::read_to_string(format!("{stem}.accel.csv")).unwrap();
    let mut cap = Capture {
        source: stem.into(),
        format: "csv".into(),
        ..Default::default()
    };
    let mut meta = Metadata::default();
    let mut block = Block {
        t0_s: f64::NAN,
        t0_text: String::new(),
        seat_v: vec![],
        floor_v: vec![],
    };
    let mut last = f64::NAN;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("# ") {
            let m = kv(h);
            if let Some(c) = m.get("channel") {
                let s = Sensor {
                    sensitivity_mv_per_g: m["sensitivity_mv_per_g"].parse().unwrap(),
                    zero_g_v: m["zero_g_v"].parse().unwrap(),
                    range_g: m["range_g"].parse().unwrap(),
                    axis: "z".into(),
                    location: m["location"].clone(),
                    raw: BTreeMap::new(),
                };
                if c == "seat" {
                    cap.seat = Some(s)
                } else {
                    cap.floor = Some(s)
                }
            }
            if let Some(v) = m.get("logger_start_utc") {
                meta.logger_start_utc = v.clone();
            }
            if let Some(v) = m.get("sample_rate_hz") {
                meta.sample_rate_hz = v.parse().unwrap();
            }
            continue;
        }
        let mut it = line.split(',');
        let (Some(t), Some(a), Some(b)) = (it.next(), it.next(), it.next()) else {
            continue;
        };
        let Ok(t) = t.parse::<f64>() else { continue };
        if block.seat_v.is_empty() {
            block.t0_s = t;
        } else if t - last > 1.5e-3 {
            cap.blocks.push(std::mem::replace(
                &mut block,
                Block {
                    t0_s: t,
                    t0_text: String::new(),
                    seat_v: vec![],
                    floor_v: vec![],
                },
            ));
        }
        last = t;
        block.seat_v.push(a.parse().unwrap());
        block.floor_v.push(b.parse().unwrap());
    }
    cap.blocks.push(block);
    cap.meta = meta;
    let nmea = std::fs::read_to_string(format!("{stem}.gps.nmea")).unwrap();
    cap.nmea = nmea
        .lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let (t, s) = l.split_once('\t')?;
            Some(NmeaLine {
                t_s: t.parse().ok(),
                t_text: Some(t.into()),
                sentence: s.into(),
                line: i + 1,
            })
        })
        .collect();
    cap
}

#[test]
fn sample_capture_every_place_found_both_directions() {
    let dir = shared_dir().join("samples");
    let cat = Catalog::read(dir.join("crossings.geojson").to_str().unwrap()).unwrap();
    let cap = read_csv_pair(dir.join("sample-30kmh").to_str().unwrap());
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    for p in &passes {
        eprintln!(
            "{} {:?} {} t={:?} v={:?}/{:?} shift={:?} rho={:?} awz={:?} flags={:?} reason={:?}",
            p.place_id,
            p.direction,
            p.status,
            p.t_start_s,
            p.speed_kmh,
            p.speed_gps_kmh,
            p.alignment_shift_m,
            p.alignment_rho,
            p.awz_seat,
            p.flags,
            p.reason
        );
    }
    eprintln!("{summary:?}");
    for place in &cat.places {
        for dir in ["forward", "backward"] {
            let n = passes
                .iter()
                .filter(|p| {
                    p.place_id == place.id && format!("{:?}", p.direction).to_lowercase() == dir
                })
                .count();
            assert_eq!(n, 1, "{} {dir}", place.id);
        }
    }
    assert!(passes.iter().all(|p| p.status == "ok"), "all measurable");
    assert!(passes.iter().all(|p| !p.flags.contains(&"weak_alignment")));
}
