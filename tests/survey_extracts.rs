//! The survey split in two: `crossride extract` (the map step, one pass
//! extract per capture) and `survey --from-extracts` (the reduce) give the
//! same report as the one-process `survey`, file for file, over captures of
//! every kind the survey meets: a CSV pair, an MCAP day, a damaged copy of
//! it, a file that is no capture at all, and a real phone's export.

mod common;

use std::path::{Path, PathBuf};

const RUNS: &str = "24";

/// report.json less its wall-clock `timings_s`, which no two runs share.
fn without_timings(text: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    v.as_object_mut().unwrap().remove("timings_s");
    v
}

/// Five captures in `dir`, named so that their extracts sort in the order
/// given: the bundled 4-minute CSV pair, the first 6 minutes of its day as
/// MCAP, a copy of it cut at 70 % (the damage ledger), a text file, and a
/// real phone's drive.
fn captures(dir: &Path) -> Vec<String> {
    for ext in ["accel.csv", "gps.nmea"] {
        std::fs::copy(
            common::fixture(&format!("fieldday-4min.{ext}")),
            dir.join(format!("a.{ext}")),
        )
        .unwrap();
    }
    let made = dir.join("made");
    common::synth([
        // the bundled day's seed: its catalogue is the fixture's
        "--seed",
        "2024",
        "--minutes",
        "6",
        "--format",
        "mcap",
        "--name",
        "b",
        "--out",
        made.to_str().unwrap(),
    ]);
    let b = std::fs::read(made.join("b.mcap")).unwrap();
    std::fs::write(dir.join("b.mcap"), &b).unwrap();
    std::fs::write(dir.join("c.mcap"), &b[..b.len() * 7 / 10]).unwrap();
    std::fs::write(dir.join("d.mcap"), b"not a capture\n").unwrap();
    // a real phone's drive (phyphox export, ../shared/realdata): another
    // reader, another rate, no pass over this catalogue
    std::os::unix::fs::symlink(
        common::shared("realdata/phyphox/car-rsq_q3_01"),
        dir.join("e"),
    )
    .unwrap();
    ["a", "b.mcap", "c.mcap", "d.mcap", "e"]
        .iter()
        .map(|n| dir.join(n).display().to_string())
        .collect()
}

fn survey(args: &[&str], out: &Path) -> (i32, String) {
    let out_s = out.display().to_string();
    let mut all = vec!["survey"];
    all.extend(args);
    all.extend(["--out", &out_s, "--quiet", "--runs", RUNS]);
    let (code, _, err) = common::crossride(&all);
    (code, err)
}

#[test]
fn map_then_reduce_is_the_one_process_survey() {
    let dir = tempfile::tempdir().unwrap();
    let caps = captures(dir.path());
    let cat = common::fixture("fieldday-4min.catalog.geojson");
    let cat = cat.to_str().unwrap();

    let whole = dir.path().join("whole");
    let mut args: Vec<&str> = caps.iter().map(String::as_str).collect();
    args.extend(["--catalog", cat]);
    let (code, err) = survey(&args, &whole);
    assert_eq!(code, 3, "a capture is unreadable: partial: {err}");

    let x = dir.path().join("extracts");
    let x_s = x.display().to_string();
    let mut args: Vec<&str> = vec!["extract"];
    args.extend(caps.iter().map(String::as_str));
    args.extend(["--catalog", cat, "--out", &x_s, "--json"]);
    let (code, out, err) = common::crossride(&args);
    assert_eq!(
        code, 3,
        "the unreadable and the cut capture: partial: {err}"
    );
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert_eq!(lines[4]["read"], true, "the phone's export: {out}");
    assert_eq!(lines[3]["read"], false, "{out}");
    // the extract keeps the stretches around the passes, not the day
    let (kept, dur) = (
        lines[1]["kept_s"].as_f64().unwrap(),
        lines[1]["duration_s"].as_f64().unwrap(),
    );
    assert!(lines[1]["passes"].as_u64().unwrap() > 5, "{out}");
    assert!(kept > 10.0 && kept < 0.9 * dur, "kept {kept} s of {dur} s");

    let reduced = dir.path().join("reduced");
    let (code, err) = survey(&["--from-extracts", &x_s, "--catalog", cat], &reduced);
    assert_eq!(code, 3, "{err}");

    let read = |d: &PathBuf, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(
        without_timings(&read(&reduced, "report.json")),
        without_timings(&read(&whole, "report.json")),
        "report.json"
    );
    for f in [
        "passes.csv",
        "crossings.csv",
        "crossings.geojson",
        "report.html",
    ] {
        assert!(read(&reduced, f) == read(&whole, f), "{f} differs");
    }
    // and the survey saw what it should: every capture listed, the cut one
    // damaged, the text file unreadable, passes from three captures
    let r: serde_json::Value = serde_json::from_str(&read(&whole, "report.json")).unwrap();
    let c = r["captures"].as_array().unwrap();
    assert_eq!(c.len(), 5);
    assert_eq!(c[4]["read"], true);
    assert_eq!(c[3]["read"], false);
    assert!(!c[2]["summary"]["damage"].as_array().unwrap().is_empty());
    assert!(r["calibration"]["result"].is_object(), "calibrated");
}

#[test]
fn an_extract_of_another_catalogue_or_a_damaged_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cat = common::fixture("fieldday-4min.catalog.geojson");
    let x = dir.path().join("x");
    let x_s = x.display().to_string();
    let stem = common::fixture("fieldday-4min").display().to_string();
    let (code, _, err) = common::crossride(&[
        "extract",
        &stem,
        "--catalog",
        cat.to_str().unwrap(),
        "--out",
        &x_s,
    ]);
    assert_eq!(code, 0, "{err}");
    // refused again without --force: an extract is never replaced silently
    let (code, _, err) = common::crossride(&[
        "extract",
        &stem,
        "--catalog",
        cat.to_str().unwrap(),
        "--out",
        &x_s,
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("use --force"), "{err}");

    let other = dir.path().join("other.geojson");
    let mut text = std::fs::read_to_string(&cat).unwrap();
    text.push('\n');
    std::fs::write(&other, text).unwrap();
    let (code, err) = survey(
        &[
            "--from-extracts",
            &x_s,
            "--catalog",
            other.to_str().unwrap(),
        ],
        &dir.path().join("r1"),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("fieldday-4min.extract.mcap") && err.contains("another catalogue"),
        "{err}"
    );

    let f = x.join("fieldday-4min.extract.mcap");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 3]).unwrap();
    let (code, err) = survey(
        &["--from-extracts", &x_s, "--catalog", cat.to_str().unwrap()],
        &dir.path().join("r2"),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("fieldday-4min.extract.mcap: "), "{err}");

    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (code, err) = survey(
        &[
            "--from-extracts",
            empty.to_str().unwrap(),
            "--catalog",
            cat.to_str().unwrap(),
        ],
        &dir.path().join("r3"),
    );
    assert_eq!(code, 2);
    assert!(err.contains("no *.extract.mcap"), "{err}");
}
