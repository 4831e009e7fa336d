//! The capture formats against a capture written by another implementation
//! (`shared/samples/sample-30kmh.*`), lossless round trips between the forms,
//! and the JSON Schemas of `schemas/` against real messages.
mod common;

use common::{sample_stem, shared, shared_bytes};
use crossride::capture::csv::{accel_csv_bytes, nmea_bytes};
use crossride::capture::{
    self, read_csv_text, read_mcap_bytes, write_mcap_bytes, Capture, ChannelName, McapCompression,
    McapWriteOptions,
};
use std::collections::BTreeMap;

/// Blocks equal (without dumping a million numbers when they are not).
fn same_blocks(a: &Capture, b: &Capture) -> bool {
    a.blocks == b.blocks
}

fn sample_csv() -> Capture {
    capture::read(&format!("{}.accel.csv", sample_stem())).unwrap()
}

fn sample_mcap() -> Capture {
    capture::read(&format!("{}.mcap", sample_stem())).unwrap()
}

/// (topic, sequence, log_time, publish_time, payload) of every message, read
/// by the `mcap` crate (not by our reader).
type Msg = (String, u32, u64, u64, Vec<u8>);

fn messages(bytes: &[u8]) -> Vec<Msg> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.into_owned(),
            )
        })
        .collect()
}

fn metadata(bytes: &[u8]) -> BTreeMap<String, String> {
    let s = mcap::Summary::read(bytes).unwrap().unwrap();
    let idx = s
        .metadata_indexes
        .iter()
        .find(|i| i.name == "crossride.capture")
        .unwrap();
    mcap::read::metadata(bytes, idx).unwrap().metadata
}

/// Metadata values compared as numbers where they are numbers (the two
/// forms of the sample write `507.3000` and `507.3`).
fn same_value(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

#[test]
fn sample_reads_the_same_from_mcap_and_csv() {
    let (m, c) = (sample_mcap(), sample_csv());
    assert_eq!((m.format.as_str(), c.format.as_str()), ("mcap", "csv"));
    // 240587 data rows in the CSV (wc -l minus the 8 header lines)
    assert_eq!(c.samples(), 240_587);
    assert!(same_blocks(&m, &c), "samples, stamps and their texts");
    assert_eq!(m.nmea.len(), 720);
    for (a, b) in m.nmea.iter().zip(&c.nmea) {
        assert_eq!(
            (a.t_s, &a.t_text, &a.sentence),
            (b.t_s, &b.t_text, &b.sentence)
        );
    }
    assert_eq!(m.meta.logger_start_utc, c.meta.logger_start_utc);
    assert_eq!(m.meta.sample_rate_hz, 1000.0);
    assert_eq!(m.meta.sample_rate_hz, c.meta.sample_rate_hz);
    assert_eq!(m.meta.vehicle, c.meta.vehicle);
    assert_eq!(m.meta.driver_mass_kg, Some(80.0));
    assert_eq!(m.meta.driver_mass_kg, c.meta.driver_mass_kg);
    for ch in [ChannelName::Seat, ChannelName::Floor] {
        let (a, b) = (m.sensor(ch).unwrap(), c.sensor(ch).unwrap());
        assert_eq!(
            (
                a.sensitivity_mv_per_g,
                a.zero_g_v,
                a.range_g,
                &a.axis,
                &a.location
            ),
            (
                b.sensitivity_mv_per_g,
                b.zero_g_v,
                b.range_g,
                &b.axis,
                &b.location
            )
        );
        assert!(m.channel_mps2(ch) == c.channel_mps2(ch));
    }
    assert_eq!(m.seat.as_ref().unwrap().sensitivity_mv_per_g, 507.3);
    assert!(m.defects.is_empty() && c.defects.is_empty());
    // first and last rows of the CSV, as printed by head/tail
    assert_eq!(c.blocks[0].seat_v[..2], [3.01559, 3.01582]);
    assert_eq!(*c.blocks[0].floor_v.last().unwrap(), 2.98347);
    assert_eq!(c.times_s()[240_586], 240.586);
}

#[test]
fn sample_mcap_converts_to_the_committed_csv() {
    let m = sample_mcap();
    let ours = String::from_utf8(accel_csv_bytes(&m).unwrap()).unwrap();
    let theirs = String::from_utf8(shared_bytes("samples/sample-30kmh.accel.csv")).unwrap();
    let (ol, tl): (Vec<&str>, Vec<&str>) = (ours.lines().collect(), theirs.lines().collect());
    assert_eq!(ol.len(), tl.len());
    for (i, (a, b)) in ol.iter().zip(&tl).enumerate() {
        if a.starts_with('#') && a != b {
            // a header line whose number texts differ: same keys, same values
            let kv = |l: &str| -> Vec<(String, String)> {
                l.split(' ')
                    .filter_map(|t| t.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            };
            let (ka, kb) = (kv(a), kv(b));
            assert_eq!(ka.len(), kb.len(), "line {}", i + 1);
            for ((k1, v1), (k2, v2)) in ka.iter().zip(&kb) {
                assert!(k1 == k2 && same_value(v1, v2), "line {}: {a} vs {b}", i + 1);
            }
        } else {
            assert_eq!(a, b, "line {}", i + 1);
        }
    }
    assert!(nmea_bytes(&m) == shared_bytes("samples/sample-30kmh.gps.nmea"));
}

#[test]
fn sample_csv_converts_to_the_committed_mcap_messages() {
    let c = sample_csv();
    let opts = McapWriteOptions {
        gps_fix: false,
        ..Default::default()
    };
    let ours = write_mcap_bytes(&c, &opts).unwrap();
    let theirs = shared_bytes("samples/sample-30kmh.mcap");
    let mine: Vec<Msg> = messages(&ours)
        .into_iter()
        .filter(|m| m.0 != "/gps/fix")
        .collect();
    let other = messages(&theirs);
    assert_eq!(other.len(), 3126);
    assert_eq!(mine.len(), other.len());
    for (a, b) in mine.iter().zip(&other) {
        assert_eq!(a, b, "message {} {}", b.0, b.1);
    }
    let (ma, mb) = (metadata(&ours), metadata(&theirs));
    assert_eq!(ma.keys().collect::<Vec<_>>(), mb.keys().collect::<Vec<_>>());
    for (k, v) in &ma {
        assert!(same_value(v, &mb[k]), "{k}: {v} vs {}", mb[k]);
    }
}

#[test]
fn csv_to_mcap_to_csv_is_bit_exact() {
    let csv = shared_bytes("samples/sample-30kmh.accel.csv");
    let nmea = shared_bytes("samples/sample-30kmh.gps.nmea");
    let c = read_csv_text(&csv, Some(&nmea), "sample").unwrap();
    for compression in [
        McapCompression::Zstd,
        McapCompression::Lz4,
        McapCompression::None,
    ] {
        let opts = McapWriteOptions {
            compression,
            chunk_size: 256 * 1024,
            ..Default::default()
        };
        let m = read_mcap_bytes(&write_mcap_bytes(&c, &opts).unwrap(), "x.mcap").unwrap();
        assert!(same_blocks(&m, &c), "{compression:?}");
        assert!(accel_csv_bytes(&m).unwrap() == csv, "{compression:?}");
        assert_eq!(nmea_bytes(&m), nmea);
    }
}

#[test]
fn mcap_to_csv_to_mcap_is_bit_exact() {
    let m = sample_mcap();
    let opts = McapWriteOptions::default();
    let direct = write_mcap_bytes(&m, &opts).unwrap();
    let csv = accel_csv_bytes(&m).unwrap();
    let nmea = nmea_bytes(&m);
    let c = read_csv_text(&csv, Some(&nmea), "via-csv").unwrap();
    let via_csv = write_mcap_bytes(&c, &opts).unwrap();
    assert_eq!(messages(&via_csv), messages(&direct));
    assert_eq!(metadata(&via_csv), metadata(&direct));
    let back = read_mcap_bytes(&via_csv, "back.mcap").unwrap();
    let bits = |c: &Capture| -> Vec<u64> {
        c.channel_v(ChannelName::Seat)
            .iter()
            .chain(&c.channel_v(ChannelName::Floor))
            .chain(&c.times_s())
            .map(|v| v.to_bits())
            .collect()
    };
    assert!(bits(&back) == bits(&m));
}

#[test]
fn written_files_read_back_from_disk() {
    let c = sample_csv();
    let dir = tempfile::tempdir().unwrap();
    let mcap_path = dir.path().join("run.mcap");
    capture::write_mcap(&c, &mcap_path, &McapWriteOptions::default()).unwrap();
    let (a, _) = capture::write_csv(&c, &dir.path().join("run")).unwrap();
    let from_mcap = capture::read(mcap_path.to_str().unwrap()).unwrap();
    let from_stem = capture::read(dir.path().join("run").to_str().unwrap()).unwrap();
    let from_csv = capture::read(&a).unwrap();
    assert!(same_blocks(&from_mcap, &c));
    assert!(same_blocks(&from_stem, &c));
    assert_eq!(from_csv.nmea, c.nmea);
    assert!(matches!(
        capture::read(dir.path().join("nothing").to_str().unwrap()),
        Err(capture::CaptureError::NotFound(_))
    ));
}

#[test]
fn messages_validate_against_the_schemas() {
    let accel = common::schema_validator("crossride.AccelBlock.json");
    let nmea = common::schema_validator("crossride.NmeaSentence.json");
    let meta = common::schema_validator("crossride.capture-metadata.json");
    let fix = common::schema_validator("foxglove.LocationFix.json");
    let ours = write_mcap_bytes(&sample_csv(), &McapWriteOptions::default()).unwrap();
    let theirs = shared_bytes("samples/sample-30kmh.mcap");
    for bytes in [&ours, &theirs] {
        let (mut n, mut fixes) = (0, 0);
        for (topic, _, _, _, data) in messages(bytes) {
            let v: serde_json::Value = serde_json::from_slice(&data).unwrap();
            match topic.as_str() {
                "/accel" => assert!(accel.is_valid(&v), "{v}"),
                "/gps/nmea" => assert!(nmea.is_valid(&v), "{v}"),
                "/gps/fix" => {
                    assert!(fix.is_valid(&v), "{v}");
                    fixes += 1;
                    continue;
                }
                _ => continue,
            }
            n += 1;
        }
        assert_eq!(n, 3126);
        // one LocationFix per RMC of the sample (240, all status A)
        assert_eq!(fixes, if bytes == &ours { 240 } else { 0 });
        let m = serde_json::to_value(metadata(bytes)).unwrap();
        assert!(meta.is_valid(&m), "{m}");
    }
    // and the schemas do reject what the format forbids
    let bad = serde_json::json!({"t0_s": 1.0, "rate_hz": 1000, "seat_v": [3.0]});
    assert!(!accel.is_valid(&bad));
    let bad = serde_json::json!({"t_s": "1.0", "sentence": "$GP"});
    assert!(!nmea.is_valid(&bad));
    let mut m = metadata(&theirs);
    m.remove("seat.zero_g_v");
    assert!(!meta.is_valid(&serde_json::to_value(&m).unwrap()));
    // the embedded LocationFix schema rejects what Foxglove would
    let ok = serde_json::json!({"timestamp": {"sec": 1, "nsec": 0}, "frame_id": "gps",
        "latitude": 37.7, "longitude": 30.5, "altitude": 1013.8,
        "position_covariance": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "position_covariance_type": 0});
    assert!(fix.is_valid(&ok));
    assert!(!fix.is_valid(&serde_json::json!({"latitude": 1.0})));
}

#[test]
fn mcap_log_times_follow_the_logger_clock() {
    // log_time = logger_start_utc + t (the sample's first block: 09:30:02.000Z)
    let ours = write_mcap_bytes(&sample_csv(), &McapWriteOptions::default()).unwrap();
    let first = &messages(&ours)[0];
    assert_eq!(first.0, "/accel");
    assert_eq!(first.2, 1_623_663_002_000_000_000);
    assert!(shared("samples/sample-30kmh.mcap").is_file());
}
