//! `crossride info` and `crossride convert` end to end, on the sample
//! capture and the foreign MCAP files.
mod common;

use common::{crossride, sample_stem, shared};

fn info_json(capture: &str) -> serde_json::Value {
    let (code, out, err) = crossride(&["info", capture, "--json"]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn info_agrees_between_the_two_forms_of_the_sample() {
    let stem = sample_stem();
    let m = info_json(&format!("{stem}.mcap"));
    let c = info_json(&stem);
    for key in [
        "duration_s",
        "sample_rate_hz",
        "samples",
        "dropouts",
        "clipped",
        "truncated",
        "gps",
        "warnings",
        "channels",
    ] {
        assert_eq!(m[key], c[key], "{key}");
    }
    assert_eq!(
        (m["format"].as_str(), c["format"].as_str()),
        (Some("mcap"), Some("csv"))
    );
    assert_eq!(m["samples"], 240_587);
    assert_eq!(m["truncated"], false);
    let g = &m["gps"];
    for key in [
        "sentences",
        "bad_checksum",
        "fixes",
        "valid_fixes",
        "first_utc",
        "last_utc",
    ] {
        assert!(!g[key].is_null(), "gps.{key}");
    }
    // 720 lines in sample-30kmh.gps.nmea, the first RMC at 09:30:01, the last at 09:34:00
    assert_eq!(g["sentences"], 720);
    assert_eq!(g["first_utc"], "2021-06-14T09:30:01.000Z");
    assert_eq!(g["last_utc"], "2021-06-14T09:34:00.000Z");
    // a car at rest reads +1 g within the sensor's calibration
    let level = m["channels"][0]["static_level_mps2"].as_f64().unwrap();
    assert!((level - 9.80665).abs() < 0.05, "{level}");
}

#[test]
fn foreign_mcap_exits_2_naming_its_topics() {
    let f = shared("realdata/mcap/ros2-talker.mcap");
    let (code, out, err) = crossride(&["info", f.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(
        err.contains("/rosout") && err.contains("lacks") && err.contains("/accel"),
        "{err}"
    );
}

#[test]
fn convert_both_ways_and_back_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let csv_out = dir.path().join("back");
    let mcap_out = dir.path().join("s.mcap");
    let stem = sample_stem();
    let (code, _, err) = crossride(&["convert", &stem, mcap_out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = crossride(&[
        "convert",
        mcap_out.to_str().unwrap(),
        csv_out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["samples"], 240_587);
    let a = std::fs::read(format!("{}.accel.csv", csv_out.display())).unwrap();
    let b = std::fs::read(format!("{stem}.accel.csv")).unwrap();
    assert!(a == b, "CSV -> MCAP -> CSV differs");
    let a = std::fs::read(format!("{}.gps.nmea", csv_out.display())).unwrap();
    let b = std::fs::read(format!("{stem}.gps.nmea")).unwrap();
    assert!(a == b);
    let (code, _, err) = crossride(&["convert", &stem, "x.mcap", "--compression", "brotli"]);
    assert_eq!(code, 2);
    assert!(err.contains("brotli"));
}

#[test]
fn missing_capture_exits_2() {
    let (code, _, err) = crossride(&["info", "/nonexistent/run"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/run"), "{err}");
}

/// A copy of the sample MCAP in a fresh directory.
fn sample_copy(dir: &std::path::Path, name: &str) -> String {
    let p = dir.join(name);
    std::fs::copy(format!("{}.mcap", sample_stem()), &p).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn convert_refuses_to_overwrite_its_own_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample_copy(dir.path(), "s.mcap");
    let before = std::fs::read(&input).unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let same = dir.path().join("sub/../s.mcap");
    let same = same.to_str().unwrap();
    for extra in [&[][..], &["--force"][..]] {
        let mut args = vec!["convert", &input, same, "--compression", "none"];
        args.extend_from_slice(extra);
        let (code, _, err) = crossride(&args);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(&input) && err.contains(same), "{err}");
    }
    assert!(std::fs::read(&input).unwrap() == before, "input changed");
    // a CSV pair named by its stem, written to its own `.accel.csv`
    let stem = dir.path().join("pair");
    let stem = stem.to_str().unwrap();
    let (code, _, err) = crossride(&["convert", &input, stem]);
    assert_eq!(code, 0, "{err}");
    let accel = format!("{stem}.accel.csv");
    let before = std::fs::read(&accel).unwrap();
    let other = dir.path().join("sub/../pair.accel.csv");
    let (code, _, err) = crossride(&["convert", stem, other.to_str().unwrap(), "--force"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pair.accel.csv"), "{err}");
    assert!(std::fs::read(&accel).unwrap() == before, "input changed");
}

#[test]
fn convert_refuses_a_missing_output_directory() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample_copy(dir.path(), "s.mcap");
    let missing = dir.path().join("no/such/dir");
    let out = missing.join("x.mcap");
    let (code, _, err) = crossride(&["convert", &input, out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(missing.to_str().unwrap()), "{err}");
    assert!(!dir.path().join("no").exists(), "the directory was created");
}

#[test]
fn convert_refuses_an_existing_output_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample_copy(dir.path(), "s.mcap");
    let out = dir.path().join("o.mcap");
    std::fs::write(&out, b"keep me").unwrap();
    let out = out.to_str().unwrap();
    let (code, _, err) = crossride(&["convert", &input, out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(out) && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(out).unwrap(), b"keep me");
    let (code, _, err) = crossride(&["convert", &input, out, "--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read(out).unwrap().starts_with(b"\x89MCAP0\r\n"));
}

#[test]
fn convert_of_a_damaged_capture_reports_the_damage_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::read(format!("{}.mcap", sample_stem())).unwrap();
    // cut inside a chunk, as a power loss would
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &full[..800_000]).unwrap();
    let out = dir.path().join("o.mcap");
    let (code, _, err) = crossride(&["convert", cut.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("warning:") && err.contains("byte 800000"),
        "{err}"
    );
    let (code, stdout, err) = crossride(&[
        "convert",
        cut.to_str().unwrap(),
        out.to_str().unwrap(),
        "--json",
        "--force",
    ]);
    assert_eq!(code, 3, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["damaged"], true);
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("byte 800000")),
        "{v}"
    );
    // a corrupt chunk in the middle: skipped, named by its offset
    let mut bytes = full.clone();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = summary.chunk_indexes[1].clone();
    let mid = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let bad = dir.path().join("corrupt.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let (code, _, err) = crossride(&[
        "convert",
        bad.to_str().unwrap(),
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 3, "{err}");
    let at = format!("bytes {}-", ci.chunk_start_offset);
    assert!(
        err.contains("chunk_undecodable") && err.contains(&at),
        "{err}"
    );
    // the undamaged sample still converts with exit 0 and no warning
    let (code, _, err) = crossride(&[
        "convert",
        &sample_copy(dir.path(), "s.mcap"),
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn info_names_a_missing_gps_nmea_beside_the_accel_csv() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("nogps");
    std::fs::copy(
        format!("{}.accel.csv", sample_stem()),
        format!("{}.accel.csv", stem.display()),
    )
    .unwrap();
    let v = info_json(stem.to_str().unwrap());
    let want = format!("{}.gps.nmea", stem.display());
    let w = v["warnings"].as_array().unwrap();
    assert!(w.iter().any(|w| w.as_str().unwrap().contains(&want)), "{v}");
    // an empty NAME.gps.nmea is there: no GPS, but nothing missing
    std::fs::write(&want, "").unwrap();
    let v = info_json(stem.to_str().unwrap());
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter().all(|w| !w.as_str().unwrap().contains("not found")),
        "{v}"
    );
    assert!(
        w.iter().any(|w| w.as_str().unwrap().contains("no GPS")),
        "{v}"
    );
}

#[test]
fn a_file_of_another_kind_is_named_as_not_a_capture() {
    let geojson = shared("samples/crossings.geojson");
    let (code, _, err) = crossride(&["info", geojson.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("file exists but is not a capture") && !err.contains("no such"),
        "{err}"
    );
    for missing in [
        "/nonexistent/run.mcap",
        "/nonexistent.nmea",
        "/nonexistent/x.accel.csv",
    ] {
        let (code, _, err) = crossride(&["info", missing]);
        assert_eq!(code, 2);
        assert!(err.contains(&format!("no such file: {missing}")), "{err}");
    }
    let (code, _, err) = crossride(&["gps", "/nonexistent.nmea"]);
    assert_eq!(code, 2);
    assert!(err.contains("no such file: /nonexistent.nmea"), "{err}");
}

#[test]
fn info_counts_truncated_nmea_lines_apart_from_bad_checksums() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("cut");
    std::fs::copy(
        format!("{}.accel.csv", sample_stem()),
        format!("{}.accel.csv", stem.display()),
    )
    .unwrap();
    let nmea = std::fs::read_to_string(format!("{}.gps.nmea", sample_stem())).unwrap();
    let mut lines: Vec<String> = nmea.lines().take(40).map(String::from).collect();
    // 3 lines cut before their '*', 2 with one checksum digit left, 4 with a wrong checksum
    for (k, l) in lines.iter_mut().enumerate().take(9) {
        let star = l.rfind('*').unwrap();
        *l = match k {
            0..=2 => l[..star - 3].to_string(),
            3 | 4 => l[..star + 2].to_string(),
            _ => {
                let sum = u8::from_str_radix(&l[star + 1..star + 3], 16).unwrap();
                format!("{}{:02X}", &l[..star + 1], sum ^ 0x11)
            }
        };
    }
    std::fs::write(
        format!("{}.gps.nmea", stem.display()),
        lines.join("\n") + "\n",
    )
    .unwrap();
    let v = info_json(stem.to_str().unwrap());
    assert_eq!(v["gps"]["sentences"], 40);
    assert_eq!(v["gps"]["truncated"], 5, "{}", v["gps"]);
    assert_eq!(v["gps"]["bad_checksum"], 4, "{}", v["gps"]);
}

#[test]
fn a_bad_accel_message_is_placed_by_chunk_message_and_log_time() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.mcap");
    let (code, _, err) = crossride(&[
        "convert",
        &sample_stem(),
        plain.to_str().unwrap(),
        "--compression",
        "none",
    ]);
    assert_eq!(code, 0, "{err}");
    let mut bytes = std::fs::read(&plain).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = summary.chunk_indexes[1].clone();
    let accel_id = summary
        .channels
        .values()
        .find(|c| c.topic == "/accel")
        .unwrap()
        .id;
    let m = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.id == accel_id && m.log_time >= ci.message_start_time)
        .unwrap();
    let (seq, log_time, data) = (m.sequence, m.log_time, m.data.to_vec());
    let start = ci.chunk_start_offset as usize;
    let at = start
        + bytes[start..]
            .windows(data.len())
            .position(|w| w == &data[..])
            .unwrap();
    bytes[at] = b'#'; // no JSON value starts with '#'
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let v = info_json(bad.to_str().unwrap());
    let want = format!(
        "chunk at byte {}, message {seq} (log time {log_time} ns",
        ci.chunk_start_offset
    );
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| w.as_str().unwrap().contains(&want)),
        "{want}: {v}"
    );
}

#[test]
fn a_missing_shared_folder_is_named_with_what_to_do() {
    let e = common::find_shared(Some("/nonexistent/shared")).unwrap_err();
    assert!(
        e.starts_with(
            "shared data folder not found: set CROSSRIDE_SHARED or put shared/ beside the checkout"
        ) && e.contains("/nonexistent/shared"),
        "{e}"
    );
    assert!(common::find_shared(None).is_ok());
}
