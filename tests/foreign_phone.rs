//! A real phone's drive (phyphox, `../shared/realdata/phyphox/`) read as a
//! capture: by folder and by zip, checked against the export's own rows
//! decoded here independently of the reader; and a GPS-only source paired
//! with a capture by `--gps`.
mod common;
use serde_json::Value;
use std::io::Write;

fn export() -> std::path::PathBuf {
    common::shared("realdata/phyphox/car-rsq_q3_01")
}

/// The export's `Location.csv` rows as (t_s, lat, lon), decoded here.
fn location_rows() -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(export().join("Location.csv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (c[0], c[1], c[2])
        })
        .collect()
}

fn info_json(args: &[&str]) -> Value {
    let (code, out, err) = common::crossride(args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn a_phyphox_folder_reads_as_a_one_channel_capture_with_its_fixes() {
    let dir = export().display().to_string();
    let info = info_json(&["info", &dir, "--json"]);
    assert_eq!(info["format"], "phyphox");
    // the accelerometer: its rows counted here, ~100 Hz, the phone flat
    let rows = std::fs::read_to_string(export().join("Accelerometer.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .count();
    let o = &info["origin"];
    assert_eq!(o["timing"]["samples"], rows);
    assert_eq!(o["timing"]["rate_hz"], 100.0);
    assert_eq!(o["vertical"]["nearest_axis"], "+z");
    assert_eq!(o["channel"], "floor");
    assert_eq!(o["bandwidth_limited_hz"], 50.0);
    let floor = info["channels"].as_array().unwrap()[1].clone();
    let g = floor["static_level_mps2"].as_f64().unwrap();
    assert!((g - 9.8).abs() < 0.2, "static level {g}");
    // the fixes: every Location row, to 1e-7° and 1 ms on the capture's clock
    let (code, out, err) = common::crossride(&["gps", &dir, "--json"]);
    assert_eq!(code, 0, "{err}");
    let fixes: Vec<Value> = serde_json::from_str(&out).unwrap();
    let want = location_rows();
    assert_eq!(fixes.len(), want.len());
    for (f, (t, lat, lon)) in fixes.iter().zip(&want) {
        assert!((f["lat"].as_f64().unwrap() - lat).abs() < 1e-7);
        assert!((f["lon"].as_f64().unwrap() - lon).abs() < 1e-7);
        assert!((f["t_s"].as_f64().unwrap() - t).abs() < 1e-3);
    }
    // a one-channel capture cannot be written in the two-channel format:
    // refused with the reason, nothing written
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("p.mcap").display().to_string();
    let (code, _, err) = common::crossride(&["convert", &dir, &out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("one accelerometer"), "{err}");
    assert!(!std::path::Path::new(&out).exists());
}

#[test]
fn its_zip_reads_as_the_folder_does() {
    let tmp = tempfile::tempdir().unwrap();
    let zip_path = tmp.path().join("drive.zip");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&zip_path).unwrap());
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for name in ["Accelerometer.csv", "Gyroscope.csv", "Location.csv"] {
        z.start_file(name, opts).unwrap();
        z.write_all(&std::fs::read(export().join(name)).unwrap())
            .unwrap();
    }
    z.finish().unwrap();
    let a = info_json(&["info", &export().display().to_string(), "--json"]);
    let b = info_json(&["info", &zip_path.display().to_string(), "--json"]);
    for k in ["samples", "sample_rate_hz", "duration_s", "channels", "gps"] {
        assert_eq!(a[k], b[k], "{k}");
    }
}

#[test]
fn a_gpsd_log_pairs_with_a_capture_by_utc() {
    // the bag's accelerometer with gpsd's fixes of another day: paired by
    // UTC, the fixes land where their times say on the bag's clock
    let gpsd = common::shared("realdata/gpsd-json/gpsd_ublox-neo-m8l.jsonl");
    let gpsd = gpsd.display().to_string();
    let alone = info_json(&["info", &gpsd, "--json"]);
    assert_eq!(alone["format"], "gpsd-json");
    let n = alone["gps"]["fixes"].as_u64().unwrap();
    assert!(n > 100, "{n} fixes");
    let phone = export().display().to_string();
    let paired = info_json(&["info", &phone, "--gps", &gpsd, "--json"]);
    assert_eq!(paired["gps"]["fixes"], n);
    assert_eq!(paired["origin"]["gps_file"], gpsd.as_str());
    assert_eq!(paired["samples"], alone_samples(&phone));
}

fn alone_samples(path: &str) -> Value {
    info_json(&["info", path, "--json"])["samples"].clone()
}
