//! A generic CSV read through a column map (`--columns`), checked against
//! the capture reader on the same data: the other implementation's sample
//! pair, whose accelerometer file is a CSV like any logger's, with its
//! NMEA log paired by `--gps`.
mod common;
use serde_json::Value;

const MAP: &str = "t_s=t_s,seat=seat_v,floor=floor_v,unit=V,range_g=4,seat_mv_per_g=507.3,seat_zero_g_v=2.5076,floor_mv_per_g=487.8,floor_zero_g_v=2.4956";

fn json(args: &[&str]) -> Value {
    let (code, out, err) = common::crossride(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn a_mapped_csv_reads_as_the_capture_reader_reads_the_pair() {
    let stem = common::sample_stem();
    let accel = format!("{stem}.accel.csv");
    let gps = format!("{stem}.gps.nmea");
    let mapped = ["--columns", MAP, "--gps", &gps];
    let a = json(&[&["info", &accel, "--json"][..], &mapped].concat());
    let b = json(&["info", &stem, "--json"]);
    assert_eq!(a["format"], "csv-mapped");
    for k in [
        "samples",
        "sample_rate_hz",
        "duration_s",
        "channels",
        "dropouts",
    ] {
        assert_eq!(a[k], b[k], "{k}");
    }
    assert_eq!(a["gps"]["fixes"], b["gps"]["fixes"]);
    // the values as read (an even clock is not interpolated): a_w equal
    for ch in ["seat", "floor"] {
        let x = json(&[&["awz", &accel, "--channel", ch, "--json"][..], &mapped].concat());
        let y = json(&["awz", &stem, "--channel", ch, "--json"]);
        assert_eq!(x["a_w"], y["a_w"], "{ch}");
        assert_eq!(x["vdv"], y["vdv"], "{ch}");
    }
    // a bad map is refused with the key
    let (code, _, err) = common::crossride(&["info", &accel, "--columns", "t_s=t_s,sat=x"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--columns") && err.contains("unknown key"),
        "{err}"
    );
    let (code, _, err) = common::crossride(&["info", &accel, "--columns", "t_s=time,seat=z"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no column \"time\""), "{err}");
}

#[test]
fn a_mapped_two_channel_capture_converts_to_the_documented_mcap() {
    let stem = common::sample_stem();
    let accel = format!("{stem}.accel.csv");
    let gps = format!("{stem}.gps.nmea");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.mcap").display().to_string();
    let (code, _, err) =
        common::crossride(&["convert", &accel, &out, "--columns", MAP, "--gps", &gps]);
    assert_eq!(code, 0, "{err}");
    let a = json(&["info", &out, "--json"]);
    let b = json(&["info", &stem, "--json"]);
    assert_eq!(a["format"], "mcap");
    for k in ["samples", "sample_rate_hz", "channels"] {
        assert_eq!(a[k], b[k], "{k}");
    }
    assert_eq!(a["gps"]["fixes"], b["gps"]["fixes"]);
}

#[test]
fn its_passes_are_the_capture_readers_passes() {
    // every pass, every column but the capture's path, the same text
    let stem = common::sample_stem();
    let accel = format!("{stem}.accel.csv");
    let gps = format!("{stem}.gps.nmea");
    let cat = common::shared("samples/crossings.geojson")
        .display()
        .to_string();
    let rows = |args: &[&str]| -> Vec<String> {
        let (code, out, err) = common::crossride(args);
        assert_eq!(code, 0, "{err}");
        out.lines()
            .map(|l| l.split_once(',').map_or(l, |(_, rest)| rest).to_string())
            .collect()
    };
    let mapped = rows(&[
        "passes",
        &accel,
        "--catalog",
        &cat,
        "--csv",
        "--columns",
        MAP,
        "--gps",
        &gps,
    ]);
    let native = rows(&["passes", &stem, "--catalog", &cat, "--csv"]);
    assert!(native.len() > 5, "{} rows", native.len());
    assert_eq!(mapped, native);
}

#[test]
fn a_floor_only_capture_without_a_seat_model_lists_every_pass_rejected_for_its_missing_seat() {
    // the library's default has no seat model: nothing carries the floor
    // to the seat (the front ends give the paper's seat: tests/one_channel.rs)
    use crossride::places::{analyze, Catalog, PassConfig};
    let stem = common::sample_stem();
    let mut cap = crossride::capture::read(&stem).unwrap();
    let cat = Catalog::read(
        common::shared("samples/crossings.geojson")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let (native, _) = analyze(&cap, &cat, &PassConfig::default());
    cap.seat = None;
    for b in &mut cap.blocks {
        b.seat_v.clear();
    }
    let (floor, summary) = analyze(&cap, &cat, &PassConfig::default());
    assert_eq!(summary.seat_source, crossride::places::SeatSource::None);
    assert_eq!(floor.len(), native.len());
    assert!(native.iter().all(|p| p.status == "ok"));
    for p in &floor {
        assert_eq!(p.status, "rejected", "{p:?}");
        assert_eq!(
            p.reason.map(|r| r.as_str()),
            Some("no_seat_channel"),
            "{p:?}"
        );
        assert!(p.aw_floor_mps2.is_none() && p.awz_seat_mps2.is_none());
    }
}
