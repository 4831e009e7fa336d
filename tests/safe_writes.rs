//! Outputs never damage inputs or leave partial files, and inputs that are
//! not regular files are refused at once (issue #15), end to end through
//! the CLI on the 4-minute CSV fixture.
mod common;
use common::crossride;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::fixture;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The fixture's CSV pair copied to `dir/NAME.*`; the stem.
fn copy_pair(dir: &Path, name: &str) -> PathBuf {
    for ext in ["accel.csv", "gps.nmea"] {
        std::fs::copy(
            fixture(&format!("fieldday-4min.{ext}")),
            dir.join(format!("{name}.{ext}")),
        )
        .unwrap();
    }
    dir.join(name)
}

/// The fixture converted to `dir/NAME.mcap`.
fn mcap_in(dir: &Path, name: &str) -> PathBuf {
    let stem = copy_pair(dir, "src");
    let out = dir.join(format!("{name}.mcap"));
    let (code, _, err) = crossride(&["convert", s(&stem), s(&out)]);
    assert_eq!(code, 0, "{err}");
    out
}

/// Names in `dir` that look like a writer's temporary.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn convert_onto_a_hard_link_of_its_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let input = mcap_in(d.path(), "s");
    let before = std::fs::read(&input).unwrap();
    let link = d.path().join("h.mcap");
    std::fs::hard_link(&input, &link).unwrap();
    let (code, _, err) = crossride(&["convert", s(&input), s(&link), "--force"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("h.mcap") && err.contains("input"), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before, "input rewritten");

    // the CSV pair: either file of the output a link of the input's
    let stem = copy_pair(d.path(), "c");
    std::fs::hard_link(d.path().join("c.gps.nmea"), d.path().join("o.gps.nmea")).unwrap();
    let nmea_before = std::fs::read(d.path().join("c.gps.nmea")).unwrap();
    let out = d.path().join("o");
    let (code, _, err) = crossride(&["convert", s(&stem), s(&out), "--force"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(
        std::fs::read(d.path().join("c.gps.nmea")).unwrap(),
        nmea_before
    );
    assert!(
        !d.path().join("o.accel.csv").exists(),
        "written before the check"
    );
}

#[test]
fn concurrent_forced_converts_leave_a_whole_output() {
    let d = tempfile::tempdir().unwrap();
    let stem = copy_pair(d.path(), "s");
    let out = d.path().join("o.mcap");
    std::fs::write(&out, b"an earlier, unrelated file").unwrap();
    let bin = env!("CARGO_BIN_EXE_crossride");
    let racing: Vec<_> = (0..2)
        .map(|_| {
            std::process::Command::new(bin)
                .args(["convert", s(&stem), s(&out), "--force"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for k in racing {
        let o = k.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (code, mcap, err) = crossride(&["info", s(&out), "--json"]);
    assert_eq!(code, 0, "{err}");
    let (code, csv, err) = crossride(&["info", s(&stem), "--json"]);
    assert_eq!(code, 0, "{err}");
    let (m, c): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&mcap).unwrap(),
        serde_json::from_str(&csv).unwrap(),
    );
    assert_eq!(m["samples"], c["samples"]);
    assert_eq!(m["warnings"], c["warnings"], "the output is damaged");
    assert!(
        temporaries(d.path()).is_empty(),
        "{:?}",
        temporaries(d.path())
    );
}

/// A 64 KiB tmpfs, unmounted on drop; None where mounting is not allowed.
struct SmallDisk {
    at: PathBuf,
    // removed after the unmount, which Drop does first
    _dir: tempfile::TempDir,
}

impl SmallDisk {
    fn mount() -> Option<SmallDisk> {
        let d = tempfile::tempdir().ok()?;
        let at = d.path().join("disk");
        std::fs::create_dir(&at).ok()?;
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs", s(&at)])
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|st| st.success());
        ok.then_some(SmallDisk { at, _dir: d })
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.at).status();
    }
}

#[test]
fn a_full_disk_leaves_the_earlier_output_and_no_partial_file() {
    let Some(disk) = SmallDisk::mount() else {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let src = tempfile::tempdir().unwrap();
    let stem = copy_pair(src.path(), "s");
    for (out, file) in [("o.mcap", "o.mcap"), ("o", "o.accel.csv")] {
        let target = disk.at.join(file);
        std::fs::write(&target, b"the earlier output").unwrap();
        let out = disk.at.join(out);
        let (code, _, err) = crossride(&["convert", s(&stem), s(&out), "--force"]);
        // a failed write is not the input's fault: exit 1, not 2
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(s(&target)),
            "error does not name the output: {err}"
        );
        assert!(
            !err.contains(&format!("/.{file}.")),
            "error names the temporary: {err}"
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"the earlier output");
        assert!(
            temporaries(&disk.at).is_empty(),
            "{:?}",
            temporaries(&disk.at)
        );
    }
}

#[test]
fn an_output_that_cannot_be_written_exits_1_and_unusable_input_exits_2() {
    // The outputs' folder is a regular file: creating anything under it
    // fails (ENOTDIR) whoever runs the test, root included.
    let d = tempfile::tempdir().unwrap();
    let plain = d.path().join("plain");
    std::fs::write(&plain, b"not a folder").unwrap();
    let stem = copy_pair(d.path(), "s");
    for out in ["o.mcap", "o"] {
        let out = plain.join(out);
        let (code, _, err) = crossride(&["convert", s(&stem), s(&out)]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(s(&plain)),
            "error does not name the output: {err}"
        );
    }
    let (code, err) = survey(
        &fixture("fieldday-4min.catalog.geojson"),
        s(&plain.join("report")),
        &[],
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(s(&plain)),
        "error does not name the output: {err}"
    );
    // The input's fault stays exit 2: no such capture, a file that is not
    // one, an unreadable catalogue.
    let out = d.path().join("o.mcap");
    let missing = d.path().join("missing.mcap");
    for input in [&missing, &plain] {
        let (code, _, err) = crossride(&["convert", s(input), s(&out)]);
        assert_eq!(code, 2, "{err}");
    }
    let (code, err) = survey(&plain, s(&d.path().join("report")), &[]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists() && !d.path().join("report").exists());
}

/// Run the survey on the fixture with `extra` arguments.
fn survey(catalog: &Path, out: &str, extra: &[&str]) -> (i32, String) {
    let stem = fixture("fieldday-4min");
    let mut args = vec![
        "survey",
        s(&stem),
        "--catalog",
        s(catalog),
        "--out",
        out,
        "--quiet",
        "--runs",
        "20",
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = crossride(&args);
    (code, err)
}

#[test]
fn survey_refuses_an_out_holding_its_catalogue_or_empty() {
    let d = tempfile::tempdir().unwrap();
    // the catalogue under the name the report's GeoJSON takes
    let cat = d.path().join("crossings.geojson");
    std::fs::copy(fixture("fieldday-4min.catalog.geojson"), &cat).unwrap();
    let before = std::fs::read(&cat).unwrap();
    for extra in [&[][..], &["--force"][..]] {
        let t = Instant::now();
        let (code, err) = survey(&cat, s(d.path()), extra);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("crossings.geojson"), "{err}");
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "refused after the work"
        );
        assert_eq!(std::fs::read(&cat).unwrap(), before);
    }
    // under another name, or a hard link of it under the report's name
    let other = tempfile::tempdir().unwrap();
    let cat2 = other.path().join("cat.geojson");
    std::fs::rename(&cat, &cat2).unwrap();
    std::fs::hard_link(&cat2, &cat).unwrap();
    let (code, err) = survey(&cat2, s(d.path()), &["--force"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read(&cat2).unwrap(), before);
    std::fs::remove_file(&cat).unwrap();
    let (code, err) = survey(&cat2, s(other.path()), &["--force"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cat.geojson"), "{err}");

    let (code, err) = survey(&fixture("fieldday-4min.catalog.geojson"), "", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--out"), "{err}");
}

#[test]
fn survey_replaces_an_earlier_report_only_with_force() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("report");
    let cat = fixture("fieldday-4min.catalog.geojson");
    let (code, err) = survey(&cat, s(&out), &[]);
    assert!(code == 0 || code == 3, "{err}");
    let report = out.join("report.json");
    let first = std::fs::read(&report).unwrap();

    let t = Instant::now();
    let (code, err) = survey(&cat, s(&out), &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "refused after the work"
    );
    assert_eq!(std::fs::read(&report).unwrap(), first);

    let (code, err) = survey(&cat, s(&out), &["--force"]);
    assert!(code == 0 || code == 3, "{err}");
    let second: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert!(second["crossings"].is_array());
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
}

/// Run `f` in a thread, failing the test if it has not returned in 20 s
/// (a FIFO opened for reading blocks until a writer comes).
fn within_20_s<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20))
        .expect("still running after 20 s: it blocked or read without end")
}

#[cfg(unix)]
#[test]
fn info_refuses_a_fifo_without_blocking() {
    let d = tempfile::tempdir().unwrap();
    for name in ["fifo", "f.mcap", "p.accel.csv"] {
        let f = d.path().join(name);
        let st = std::process::Command::new("mkfifo").arg(&f).status();
        assert!(st.is_ok_and(|s| s.success()), "mkfifo");
        let arg = s(&f).to_string();
        let (code, _, err) = within_20_s(move || crossride(&["info", &arg]));
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("FIFO") && err.contains(name), "{err}");
    }
}

#[cfg(unix)]
#[test]
fn device_inputs_are_refused_without_reading() {
    let d = tempfile::tempdir().unwrap();
    for name in ["zero", "zero.mcap"] {
        let z = d.path().join(name);
        std::os::unix::fs::symlink("/dev/zero", &z).unwrap();
        let arg = s(&z).to_string();
        let (code, _, err) = within_20_s(move || crossride(&["info", &arg]));
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("character device") && err.contains(name),
            "{err}"
        );
    }
    let out = d.path().join("r").display().to_string();
    let stem = fixture("fieldday-4min").display().to_string();
    let (code, _, err) = within_20_s(move || {
        crossride(&[
            "survey",
            &stem,
            "--catalog",
            "/dev/zero",
            "--out",
            &out,
            "--quiet",
        ])
    });
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("character device"),
        "{err}"
    );
    let cat = fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string();
    let out = d.path().join("r2").display().to_string();
    let stem = fixture("fieldday-4min").display().to_string();
    let (code, _, err) = within_20_s(move || {
        crossride(&[
            "survey",
            &stem,
            "--catalog",
            &cat,
            "--calibration",
            "/dev/zero",
            "--out",
            &out,
            "--quiet",
        ])
    });
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("character device"),
        "{err}"
    );
}

#[test]
fn calibrate_refuses_an_out_that_is_one_of_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("c.geojson");
    std::fs::copy(fixture("fieldday-4min.catalog.geojson"), &cat).unwrap();
    let before = std::fs::read(&cat).unwrap();
    let stem = copy_pair(dir.path(), "day");
    let accel = format!("{}.accel.csv", stem.display());
    let link = dir.path().join("link.json");
    std::fs::hard_link(&accel, &link).unwrap();
    for out in [s(&cat), s(&link)] {
        let (code, _, err) =
            crossride(&["calibrate", s(&stem), "--catalog", s(&cat), "--out", out]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("refusing to overwrite an input"), "{err}");
    }
    assert_eq!(std::fs::read(&cat).unwrap(), before);
}
