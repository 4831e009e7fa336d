//! `crossride awz` end to end: plain signals, a small CSV capture, bad input.
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

fn awz(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossride"))
        .arg("awz")
        .args(args)
        .output()
        .expect("run crossride");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A 5 Hz sine of amplitude 1 m/s² for `secs` at 1000 Hz: Wk(5 Hz) = 1.039
/// (ISO 2631-1 Table 3), so a_w = 1.039/√2 = 0.7347 once the start has settled.
fn sine(i: usize) -> f64 {
    (2.0 * PI * 5.0 * i as f64 / 1000.0).sin()
}

fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout).expect("valid JSON")
}

#[test]
fn one_column_signal_json() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.txt");
    let text: String = (0..30_000)
        .map(|i| format!("{}\n", 9.81 + sine(i)))
        .collect();
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap();
    for method in ["iir", "fft", "bands"] {
        let (code, out, err) = awz(&[
            "--signal",
            p,
            "--rate-hz",
            "1000",
            "--json",
            "--method",
            method,
            "--from-s",
            "10",
            "--to-s",
            "30",
        ]);
        assert_eq!(code, 0, "{err}");
        let v = json(&out);
        for key in [
            "a_w",
            "vdv",
            "mtvv",
            "peak",
            "crest_factor",
            "comfort",
            "comfort_iso",
            "method",
            "weighting",
            "duration_s",
        ] {
            assert!(v.get(key).is_some(), "{method}: missing {key}");
        }
        let a = v["a_w"].as_f64().unwrap();
        assert!(
            (a / (1.039 / 2f64.sqrt()) - 1.0).abs() < 0.01,
            "{method}: {a}"
        );
        assert_eq!(v["method"], method);
        assert_eq!(v["weighting"], "Wk");
        assert_eq!(v["comfort"], "fairly uncomfortable");
        assert_eq!(
            v["comfort_iso"],
            serde_json::json!(["fairly uncomfortable"])
        );
        assert!((v["duration_s"].as_f64().unwrap() - 20.0).abs() < 1e-9);
    }
}

#[test]
fn two_column_signal_infers_the_rate_and_uses_its_times() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.csv");
    let mut text = String::from("t_s,a\n");
    for i in 0..20_000 {
        text += &format!("{:.3},{}\n", 100.0 + i as f64 / 1000.0, sine(i));
    }
    std::fs::write(&p, text).unwrap();
    let (code, out, err) = awz(&[
        "--signal",
        p.to_str().unwrap(),
        "--json",
        "--from-s",
        "110",
        "--to-s",
        "115",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert!((v["rate_hz"].as_f64().unwrap() - 1000.0).abs() < 1e-6);
    assert!((v["from_s"].as_f64().unwrap() - 110.0).abs() < 1e-9);
    assert!((v["a_w"].as_f64().unwrap() / 0.7347 - 1.0).abs() < 0.01);
}

#[test]
fn bad_input_exits_2_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.csv");
    std::fs::write(&p, "1.0\n2.0\nabc\n").unwrap();
    let p = p.to_str().unwrap();
    let (code, _, err) = awz(&["--signal", p, "--rate-hz", "1000"]);
    assert_eq!(code, 2);
    assert!(err.contains("line 3"), "{err}");
    let good = dir.path().join("good.csv");
    std::fs::write(&good, "1.0\n2.0\n").unwrap();
    let (code, _, err) = awz(&["--signal", good.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("rate"), "{err}");
    let (code, _, _) = awz(&["--signal", p, "--rate-hz", "1000", "--weighting", "wq"]);
    assert_eq!(code, 2);
    let (code, _, _) = awz(&["--signal", "/nonexistent/x.csv", "--rate-hz", "1000"]);
    assert_eq!(code, 2);
}

/// A CSV capture whose seat channel carries `1 g + sine` and floor half of
/// it, with a dropout of 0.5 s at 30 s when `dropout`.
fn write_capture(dir: &Path, dropout: bool) -> String {
    let stem = dir.join("cap");
    let (sens, zero) = (500.0, 2.5);
    let mut t = String::from(
        "# crossride capture v1\n# logger_start_utc=2021-06-14T09:30:00.000Z\n# sample_rate_hz=1000\n\
         # channel=seat sensitivity_mv_per_g=500 zero_g_v=2.5 range_g=4 axis=z location=seat_surface\n\
         # channel=floor sensitivity_mv_per_g=500 zero_g_v=2.5 range_g=4 axis=z location=floor\nt_s,seat_v,floor_v\n",
    );
    for i in 0..60_000 {
        if dropout && (30_000..30_500).contains(&i) {
            continue;
        }
        let g = 1.0 + sine(i) / 9.80665;
        let gf = 1.0 + 0.5 * sine(i) / 9.80665;
        t += &format!(
            "{:.3},{:.7},{:.7}\n",
            i as f64 / 1000.0,
            zero + g * sens / 1000.0,
            zero + gf * sens / 1000.0
        );
    }
    std::fs::write(format!("{}.accel.csv", stem.display()), t).unwrap();
    std::fs::write(format!("{}.gps.nmea", stem.display()), "").unwrap();
    stem.to_str().unwrap().to_string()
}

#[test]
fn capture_channels_and_dropouts() {
    let dir = tempfile::tempdir().unwrap();
    let stem = write_capture(dir.path(), false);
    let cap = format!("{stem}.accel.csv");
    let (code, out, err) = awz(&[&cap, "--json", "--from-s", "20", "--to-s", "40"]);
    assert_eq!(code, 0, "{err}");
    let seat = json(&out)["a_w"].as_f64().unwrap();
    let (_, out, _) = awz(&[
        &cap,
        "--json",
        "--channel",
        "floor",
        "--from-s",
        "20",
        "--to-s",
        "40",
    ]);
    let floor = json(&out)["a_w"].as_f64().unwrap();
    // 7 decimals of volts at 500 mV/g quantise to 2·10⁻⁴ m/s²: well below 0.5 %.
    assert!((seat / 0.7347 - 1.0).abs() < 0.005, "{seat}");
    assert!((floor / seat - 0.5).abs() < 0.002, "{floor} vs {seat}");

    let dir2 = tempfile::tempdir().unwrap();
    let stem = write_capture(dir2.path(), true);
    let (code, _, err) = awz(&[&stem]);
    assert_eq!(code, 2, "a record across a dropout must be refused");
    assert!(err.contains("dropout"), "{err}");
    let (code, out, err) = awz(&[&stem, "--json", "--from-s", "40", "--to-s", "50"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    // Only the stretch after the dropout (30.5 s on) is weighted: 9.5 s lead-in.
    assert!(
        (v["lead_in_s"].as_f64().unwrap() - 9.5).abs() < 1e-6,
        "{}",
        v["lead_in_s"]
    );
    assert!((v["a_w"].as_f64().unwrap() / 0.7347 - 1.0).abs() < 0.005);
}

#[test]
fn a_gap_in_the_t_s_column_exits_2_naming_the_line() {
    // 2 s of 1 kHz samples with a 0.5 s jump before sample 1000 (file line
    // 1002, after the header): not continuous, rate given or inferred.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("gap.csv");
    let mut text = String::from("t_s,a\n");
    for i in 0..2000 {
        let t = i as f64 / 1000.0 + if i >= 1000 { 0.5 } else { 0.0 };
        text += &format!("{t:.3},{}\n", sine(i));
    }
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap();
    for extra in [&[][..], &["--rate-hz", "1000"][..]] {
        let mut args = vec!["--signal", p];
        args.extend_from_slice(extra);
        let (code, _, err) = awz(&args);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("gap.csv") && err.contains("line 1002"),
            "{err}"
        );
    }
}

#[test]
fn a_rate_below_the_band_or_a_record_too_short_exits_2() {
    // 100 samples: at 1 Hz Nyquist is far below Wk's f2 = 100 Hz; at 1e12 Hz
    // the record lasts 1e-10 s, far less than one period of f2 (0.01 s).
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.txt");
    let text: String = (0..100).map(|i| format!("{}\n", sine(i))).collect();
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap();
    // below 2·f2 = 200 Hz Wk is applied up to Nyquist and flagged, down to
    // a quarter of f2 (25 Hz); below that the rate is refused
    let (code, _, err) = awz(&["--signal", p, "--rate-hz", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("25 Hz"), "{err}");
    let (code, out, err) = awz(&["--signal", p, "--rate-hz", "199", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["bandwidth_limited_hz"], 99.5);
    assert_eq!(v["method"], "fft");
    let (code, _, err) = awz(&["--signal", p, "--rate-hz", "1e12"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shorter"), "{err}");
    // Wf's band ends at 0.63 Hz: 100 samples at 2 Hz (50 s) are enough.
    let (code, _, err) = awz(&["--signal", p, "--rate-hz", "2", "--weighting", "wf"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_window_past_the_data_exits_2_naming_both_spans() {
    // 10 s at 1000 Hz: 0–10 s. A window 5–12 s or −1–3 s runs past the data.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.txt");
    let text: String = (0..10_000).map(|i| format!("{}\n", sine(i))).collect();
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap();
    for (from, to) in [("5", "12"), ("-1", "3"), ("11", "12")] {
        let (from, to) = (format!("--from-s={from}"), format!("--to-s={to}"));
        let (code, _, err) = awz(&["--signal", p, "--rate-hz", "1000", &from, &to]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("0.000–10.000 s") && err.contains("not covered"),
            "{err}"
        );
    }
    let (code, _, err) = awz(&[
        "--signal",
        p,
        "--rate-hz",
        "1000",
        "--from-s",
        "5",
        "--to-s",
        "10",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn channel_with_signal_or_rate_with_a_capture_exits_2() {
    let (code, _, err) = awz(&["--signal", "x.csv", "--channel", "floor"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--channel"), "{err}");
    let (code, _, err) = awz(&["c.mcap", "--rate-hz", "1000"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--rate-hz") || err.contains("--signal"),
        "{err}"
    );
}

#[test]
fn a_window_ending_at_the_last_sample_period_is_taken_to_half_a_period() {
    let dir = tempfile::tempdir().unwrap();
    // 60 s at 1000 Hz whose t_s column starts half a millisecond in: the
    // data span 0.0005–60.0005 s. The same ends rounded to milliseconds lie
    // half a period out, which rounding allows; a whole period does not.
    let p = dir.path().join("half.csv");
    let mut text = String::from("t_s,a\n");
    for i in 0..60_000 {
        text += &format!("{:.4},{}\n", 0.0005 + i as f64 / 1000.0, sine(i));
    }
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap();
    for (from, to) in [
        ("0.000", "60.001"),
        ("0.0005", "60.0005"),
        ("0.001", "60.000"),
    ] {
        let (code, _, err) = awz(&["--signal", p, "--from-s", from, "--to-s", to]);
        assert_eq!(code, 0, "{from}–{to}: {err}");
    }
    let (code, _, err) = awz(&["--signal", p, "--from-s", "30", "--to-s", "60.002"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("which span 0.0005–60.0005 s"), "{err}");

    // 241 713 samples at 2000 Hz end at 120.8565 s. The message shows that
    // end, not 120.856 (the last sample); the end itself is taken, while
    // 120.857 is a whole period (0.5 ms) past it.
    let p2 = dir.path().join("fast.txt");
    let text: String = (0..241_713)
        .map(|i| format!("{:.6}\n", sine(i / 2)))
        .collect();
    std::fs::write(&p2, text).unwrap();
    let p2 = p2.to_str().unwrap();
    let run = |to: &str| {
        awz(&[
            "--signal",
            p2,
            "--rate-hz",
            "2000",
            "--from-s",
            "60.428",
            "--to-s",
            to,
        ])
    };
    let (code, _, err) = run("120.8565");
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run("120.857");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("which span 0.000–120.8565 s"), "{err}");
}
