//! `crossride record` fed by `crossride replay` (and by the test itself on
//! stdin), on loopback only: the recorded capture against its source, a
//! recorder killed mid-drive, and streams that drop.
mod common;
use crossride::capture::Capture;
use rand_core::{RngCore, SeedableRng};
use std::io::Write;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_crossride");

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn fixture() -> String {
    common::fixture("fieldday-4min").display().to_string()
}

fn replay(extra: &[&str]) -> (Child, u16, u16) {
    let (pa, pg) = (free_port(), free_port());
    let child = Command::new(BIN)
        .args(["replay", &fixture(), "--rate", "20"])
        .args(["--accel-listen", &format!("127.0.0.1:{pa}")])
        .args(["--gps-listen", &format!("127.0.0.1:{pg}")])
        .args(extra)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    (child, pa, pg)
}

fn catalog() -> String {
    common::fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string()
}

/// Record from a replay until it has been idle for 2 s: the file and the
/// recorder's JSON events.
fn record_replay(extra: &[&str], dir: &std::path::Path) -> (String, Vec<serde_json::Value>) {
    record_replay_with(extra, &[], dir)
}

/// [`record_replay`] with `rec_extra` given to the recorder.
fn record_replay_with(
    extra: &[&str],
    rec_extra: &[&str],
    dir: &std::path::Path,
) -> (String, Vec<serde_json::Value>) {
    let (mut rp, pa, pg) = replay(extra);
    let out = dir.join("live.mcap").display().to_string();
    let rec = Command::new(BIN)
        .args(["record", "--json", "--stop-after-idle", "2", "--out", &out])
        .args(rec_extra)
        .args(["--accel", &format!("tcp://127.0.0.1:{pa}")])
        .args(["--gps", &format!("tcp://127.0.0.1:{pg}")])
        .output()
        .unwrap();
    let _ = rp.wait();
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let events = String::from_utf8_lossy(&rec.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (out, events)
}

fn samples(c: &Capture) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let rate = c.meta.sample_rate_hz;
    let (mut t, mut s, mut f) = (vec![], vec![], vec![]);
    for b in &c.blocks {
        t.extend((0..b.len()).map(|i| b.t0_s + i as f64 / rate));
        s.extend(&b.seat_v);
        f.extend(&b.floor_v);
    }
    (t, s, f)
}

#[test]
fn a_replay_at_20x_records_the_same_capture() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog();
    let plan = ["--catalog", &cat, "--plan", "10,20,30,40,50x1"];
    let (out, events) = record_replay_with(&[], &plan, dir.path());
    let src = crossride::capture::read(&fixture()).unwrap();
    let got = crossride::capture::read(&out).unwrap();
    assert!(!got.truncated && got.damage.is_empty(), "{:?}", got.damage);
    assert_eq!(got.meta.logger_start_utc, src.meta.logger_start_utc);
    let k = |s: &Option<crossride::capture::Sensor>| {
        s.as_ref().map(|s| {
            (
                s.sensitivity_mv_per_g,
                s.zero_g_v,
                s.range_g,
                s.location.clone(),
            )
        })
    };
    assert_eq!((k(&got.seat), k(&got.floor)), (k(&src.seat), k(&src.floor)));
    // every voltage, bit for bit
    let (a, b) = (samples(&src), samples(&got));
    assert_eq!(a.1.len(), b.1.len());
    assert!(a
        .1
        .iter()
        .zip(&b.1)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a
        .2
        .iter()
        .zip(&b.2)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(a.0, b.0);
    // every sentence, in order, stamped on the logger's clock from its
    // arrival: at 20× a millisecond of scheduling is 20 ms of logger time
    // (53 and 86 ms measured, the second with a build beside it)
    assert_eq!(src.nmea.len(), got.nmea.len());
    let mut worst: f64 = 0.0;
    for (x, y) in src.nmea.iter().zip(&got.nmea) {
        assert_eq!(x.sentence, y.sentence);
        worst = worst.max((x.t_s.unwrap() - y.t_s.unwrap()).abs());
    }
    eprintln!(
        "sentence stamps within {:.1} ms of the source's",
        1e3 * worst
    );
    assert!(worst < 0.25, "{worst}");
    let summary = events.iter().find(|e| e["event"] == "summary").unwrap();
    assert_eq!(summary["samples"], a.1.len());
    assert!(summary["gaps"].as_array().unwrap().is_empty(), "{summary}");
    // /gps/fix: each epoch's fix written as it completed, the same
    // messages convert writes from the source
    let converted = crossride::capture::write_mcap_bytes(
        &src,
        &crossride::capture::mcap_write::McapWriteOptions::default(),
    )
    .unwrap();
    let (want, have) = (
        fix_messages(&converted),
        fix_messages(&std::fs::read(&out).unwrap()),
    );
    assert!(want.len() > 200, "{}", want.len());
    assert_eq!(want.len(), have.len());
    assert!(want == have, "the live /gps/fix differ from convert's");
    assert_eq!(summary["fixes"], want.len(), "{summary}");
    // the passes are the source's, and the live ones told while recording
    let cat = catalog();
    let passes = |c: &str| -> Vec<serde_json::Value> {
        let (code, o, e) = common::crossride(&["passes", c, "--catalog", &cat, "--json"]);
        assert_eq!(code, 0, "{e}");
        let v: serde_json::Value = serde_json::from_str(&o).unwrap();
        v["passes"].as_array().unwrap().clone()
    };
    let (p, q) = (passes(&fixture()), passes(&out));
    let live: Vec<&serde_json::Value> = events.iter().filter(|e| e["event"] == "pass").collect();
    assert_eq!(p.len(), q.len());
    assert_eq!(p.len(), live.len(), "{live:?}");
    let mut worst: f64 = 0.0;
    for ((x, y), z) in p.iter().zip(&q).zip(&live) {
        for w in [y, *z] {
            assert_eq!(
                (&x["place_id"], &x["direction"], &x["status"]),
                (&w["place_id"], &w["direction"], &w["status"])
            );
            let rel = w["awz_seat"].as_f64().unwrap() / x["awz_seat"].as_f64().unwrap() - 1.0;
            assert!(rel.abs() < 0.01, "{rel}: {x} / {w}");
        }
        let rel = z["awz_seat"].as_f64().unwrap() / y["awz_seat"].as_f64().unwrap() - 1.0;
        worst = worst.max(rel.abs());
    }
    eprintln!(
        "live passes' a_wz within {:.3} % of the recorded file's",
        100.0 * worst
    );
    // the status: one a second of logger time, the speed of the fix and,
    // driving towards a place, a distance that shrinks by about a
    // second's driving from one status to the next
    let st: Vec<&serde_json::Value> = events.iter().filter(|e| e["event"] == "status").collect();
    let span = summary["span_s"][1].as_f64().unwrap();
    assert!(
        st.len() as f64 > span - 5.0 && st.len() as f64 <= span + 1.0,
        "{} status events over {span} s",
        st.len()
    );
    let (mut closing, mut named) = (0, 0);
    for w in st.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = b["t_s"].as_f64().unwrap() - a["t_s"].as_f64().unwrap();
        assert!(dt > 0.5 && dt < 1.5, "{a} {b}");
        named += usize::from(a["next_place"].is_string());
        // between the two statuses' fixes (at 20x a sentence can come just
        // after the block that ticks the status: the same fix twice)
        let (Some(da), Some(db), Some(v), Some(fa), Some(fb)) = (
            a["distance_m"].as_f64(),
            b["distance_m"].as_f64(),
            b["speed_kmh"].as_f64(),
            a["fix_t_s"].as_f64(),
            b["fix_t_s"].as_f64(),
        ) else {
            continue;
        };
        let dt = fb - fa;
        if dt < 0.5 {
            continue;
        }
        if a["next_place"] == b["next_place"] && v > 15.0 && da > 30.0 {
            let driven = da - db;
            let v_mps = v / 3.6;
            assert!(
                driven > 0.4 * v_mps * dt && driven < 1.6 * v_mps * dt + 3.0,
                "{a} {b}"
            );
            closing += 1;
        }
    }
    assert!(named > st.len() / 2, "{named} of {}", st.len());
    assert!(closing > 20, "{closing}");
    // the plan: every good pass of this day is near one of its speeds
    let cov = events.iter().find(|e| e["event"] == "coverage").unwrap();
    let rows = cov["rows"].as_array().unwrap();
    let done: u64 = rows.iter().map(|r| r["done"].as_u64().unwrap()).sum();
    let ok = p.iter().filter(|x| x["status"] == "ok").count() as u64;
    assert_eq!(done, ok, "{cov}");
}

#[test]
fn a_recorder_killed_mid_drive_leaves_a_file_missing_at_most_a_second() {
    // the test is the logger, on the recorder's stdin: it knows exactly
    // what was sent before the kill
    let src = crossride::capture::read(&fixture()).unwrap();
    let b = &src.blocks[0];
    let header = crossride::capture::live::stream::header_line(&src);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20_261_222);
    let dir = tempfile::tempdir().unwrap();
    for trial in 0..3 {
        let blocks = 30 + (rng.next_u32() % 200) as usize;
        let out = dir
            .path()
            .join(format!("cut{trial}.mcap"))
            .display()
            .to_string();
        let mut rec = Command::new(BIN)
            .args(["record", "--accel", "-", "--out", &out])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut stdin = rec.stdin.take().unwrap();
        writeln!(stdin, "{header}").unwrap();
        for k in 0..blocks {
            let line =
                crossride::capture::live::stream::block_line(&src, b, 100 * k, 100 * k + 100);
            stdin.write_all(&line).unwrap();
            stdin.write_all(b"\n").unwrap();
        }
        stdin.flush().unwrap();
        // give the recorder time to take everything in, then kill it
        let sent_s = b.t0_s + (100 * blocks) as f64 / src.meta.sample_rate_hz;
        std::thread::sleep(Duration::from_millis(500));
        rec.kill().unwrap();
        let _ = rec.wait();
        let got = crossride::capture::read(&out).unwrap();
        assert!(
            got.truncated,
            "trial {trial}: a killed recorder leaves no footer"
        );
        let (t, s, _) = samples(&got);
        let last = t.last().copied().unwrap_or(b.t0_s);
        let lost = sent_s - last;
        eprintln!("trial {trial}: {blocks} blocks sent, {lost:.3} s lost");
        assert!(lost <= 1.0 + 1e-9, "trial {trial}: {lost} s lost");
        // what is there is what was sent
        assert!(s
            .iter()
            .zip(&b.seat_v)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        let (code, o, _) = common::crossride(&["info", &out, "--json"]);
        assert!(code == 0 || code == 3, "{o}");
        let v: serde_json::Value = serde_json::from_str(&o).unwrap();
        assert_eq!(v["truncated"], true, "{o}");
    }
}

#[test]
fn streams_that_drop_leave_gaps_with_their_range_and_the_rest_intact() {
    let dir = tempfile::tempdir().unwrap();
    let (out, events) = record_replay(
        &["--disconnect", "accel:60:5", "--disconnect", "gps:120:10"],
        dir.path(),
    );
    let src = crossride::capture::read(&fixture()).unwrap();
    let got = crossride::capture::read(&out).unwrap();
    // the accelerometer's gap: a dropout covering 60–65 s, nothing else
    let (ts, ss, _) = samples(&src);
    let (tg, sg, _) = samples(&got);
    assert!(got.blocks.len() == 2, "{} blocks", got.blocks.len());
    let end0 = got.blocks[0].t0_s + got.blocks[0].len() as f64 / got.meta.sample_rate_hz;
    let start1 = got.blocks[1].t0_s;
    assert!(
        (59.0..=60.5).contains(&end0) && (64.5..=67.0).contains(&start1),
        "{end0} {start1}"
    );
    // both sides intact: every recorded sample is the source's at its time
    let rate = src.meta.sample_rate_hz;
    for (t, v) in tg.iter().zip(&sg) {
        let i = ((t - ts[0]) * rate).round() as usize;
        assert_eq!(v.to_bits(), ss[i].to_bits(), "at {t}");
    }
    // the GPS gap: no sentence between 120 and 130 s, some either side
    let stamps: Vec<f64> = got.nmea.iter().filter_map(|l| l.t_s).collect();
    assert!(!stamps.iter().any(|&t| (120.5..129.5).contains(&t)));
    assert!(stamps.iter().any(|&t| t < 120.0) && stamps.iter().any(|&t| t > 130.0));
    // the recording says so, with each gap's range on the logger's clock
    let summary = events.iter().find(|e| e["event"] == "summary").unwrap();
    let gaps = summary["gaps"].as_array().unwrap();
    let has = |stream: &str, a: f64, b: f64| {
        gaps.iter().any(|g| {
            g["stream"] == stream
                && g["from_s"].as_f64().is_some_and(|f| (f - a).abs() < 3.0)
                && g["to_s"].as_f64().is_some_and(|t| (t - b).abs() < 5.0)
        })
    };
    assert!(has("accel", 60.0, 65.0), "{gaps:?}");
    assert!(has("gps", 120.0, 130.0), "{gaps:?}");
}

#[test]
fn garbage_and_oversized_lines_are_counted_and_the_blocks_kept() {
    // a logger gone mad on stdin: a 3 MiB line, a thousand lines of
    // garbage, then good blocks; memory stays bounded (a line is cut at
    // 1 MiB) and every bad line is counted
    let src = crossride::capture::read(&fixture()).unwrap();
    let b = &src.blocks[0];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("flood.mcap").display().to_string();
    let mut rec = Command::new(BIN)
        .args([
            "record",
            "--json",
            "--stop-after-idle",
            "1",
            "--accel",
            "-",
            "--out",
            &out,
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = rec.stdin.take().unwrap();
    let header = crossride::capture::live::stream::header_line(&src);
    writeln!(stdin, "{header}").unwrap();
    stdin.write_all(&vec![b'x'; 3 << 20]).unwrap();
    stdin.write_all(b"\n").unwrap();
    for k in 0..1000 {
        writeln!(stdin, "{{\"t0_s\": {k}, \"garbage\": true}}").unwrap();
    }
    for k in 0..50 {
        let line = crossride::capture::live::stream::block_line(&src, b, 100 * k, 100 * k + 100);
        stdin.write_all(&line).unwrap();
        stdin.write_all(b"\n").unwrap();
    }
    drop(stdin);
    let o = rec.wait_with_output().unwrap();
    assert!(o.status.success());
    let summary: serde_json::Value = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|e| e["event"] == "summary")
        .unwrap();
    assert_eq!(summary["bad_lines"][0], 1001, "{summary}");
    assert_eq!(summary["blocks"], 50, "{summary}");
    let got = crossride::capture::read(&out).unwrap();
    let (_, s, _) = samples(&got);
    assert_eq!(s.len(), 5000);
    assert!(s
        .iter()
        .zip(&b.seat_v)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}

fn socat() -> std::path::PathBuf {
    let found = || {
        ["/usr/bin/socat", "/usr/local/bin/socat"]
            .iter()
            .map(std::path::PathBuf::from)
            .find(|p| p.is_file())
    };
    found()
        .or_else(|| common::apt_install("socat").then(found).flatten())
        .unwrap_or_else(|| {
            panic!("socat not found: the serial test needs it to make a pseudo-terminal (apt-get install socat)")
        })
}

#[test]
fn a_receiver_on_a_serial_port_is_recorded_sentence_for_sentence() {
    // socat makes the pseudo-terminal a USB receiver would be and feeds it
    // replay's GPS stream; the recorder opens it as a serial port
    let socat = socat();
    let dir = tempfile::tempdir().unwrap();
    let (mut rp, pa, pg) = replay(&[]);
    let tty = dir.path().join("gps");
    let mut bridge = Command::new(socat)
        .arg(format!("pty,raw,echo=0,link={}", tty.display()))
        .arg(format!("TCP:127.0.0.1:{pg},retry=50,interval=0.1"))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    for _ in 0..100 {
        if tty.exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(tty.exists(), "socat made no pseudo-terminal");
    let out = dir.path().join("serial.mcap").display().to_string();
    let rec = Command::new(BIN)
        .args(["record", "--json", "--stop-after-idle", "2", "--out", &out])
        .args(["--accel", &format!("tcp://127.0.0.1:{pa}")])
        .args(["--gps", &format!("serial://{}?baud=9600", tty.display())])
        .output()
        .unwrap();
    let _ = rp.wait();
    let _ = bridge.kill();
    let _ = bridge.wait();
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let src = crossride::capture::read(&fixture()).unwrap();
    let got = crossride::capture::read(&out).unwrap();
    assert!(!got.truncated && got.damage.is_empty(), "{:?}", got.damage);
    let sent: Vec<&str> = src.nmea.iter().map(|s| s.sentence.as_str()).collect();
    let kept: Vec<&str> = got.nmea.iter().map(|s| s.sentence.as_str()).collect();
    // replay's clock starts when the recorder's accelerometer connection
    // comes, and the port is opened beside it: what the receiver sent
    // before the port was open is lost, as on a real line, and opening a
    // port flushes its input. At 20x a second of logger time is 50 ms:
    // at most the first second's sentences (3) may be missing, and from
    // there on every sentence, in order
    let missing = sent.len().saturating_sub(kept.len());
    assert!(missing <= 3, "{} sent, {} recorded", sent.len(), kept.len());
    let first_off = sent[missing..].iter().zip(&kept).position(|(a, b)| a != b);
    assert!(
        first_off.is_none(),
        "{} sentences sent, {} recorded, first different at {first_off:?}",
        sent.len(),
        kept.len()
    );
    eprintln!("{missing} of the first second's sentences before the port opened");
    assert_eq!(samples(&src).1.len(), samples(&got).1.len());
}

#[test]
fn a_source_that_could_never_connect_is_refused_before_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.mcap");
    for (accel, gps, says) in [
        ("udp://127.0.0.1:9", "-", "not a source"),
        ("tcp://127.0.0.1", "-", "HOST:PORT"),
        (
            "tcp://127.0.0.1:9",
            "serial:///dev/ttyUSB0?baud=fast",
            "baud=fast",
        ),
        (
            "tcp://127.0.0.1:9",
            "serial:///dev/ttyUSB0?parity=odd",
            "only baud",
        ),
    ] {
        let o = Command::new(BIN)
            .args(["record", "--accel", accel, "--gps", gps])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{accel} {gps}: {err}");
        assert!(err.contains(says), "{accel} {gps}: {err}");
        assert!(!out.exists(), "{accel} {gps}: wrote {}", out.display());
    }
}

/// Run `script` in a mount namespace of its own (as root, or as a user
/// mapped to root), where it can mount a small tmpfs: a disk that fills.
fn in_mount_namespace(script: &str) -> std::process::Output {
    for args in [&["--mount", "--map-root-user"][..], &["--mount"][..]] {
        let o = Command::new("unshare")
            .args(args)
            .args(["sh", "-c", script])
            .output()
            .unwrap_or_else(|e| panic!("unshare: {e} (util-linux is needed)"));
        let err = String::from_utf8_lossy(&o.stderr);
        if !err.contains("unshare failed") && !err.contains("Operation not permitted") {
            return o;
        }
    }
    panic!("no mount namespace here (unshare --mount): the disk-full test needs one to mount a small tmpfs");
}

#[test]
fn a_disk_that_fills_stops_the_recording_with_a_valid_file() {
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small");
    std::fs::create_dir(&small).unwrap();
    let out = small.join("full.mcap");
    let (mut rp, pa, pg) = replay(&[]);
    // the whole 4-minute recording is 1.6 MB: 600 kB fills at about 90 s,
    // and the file stays on the tmpfs only while it is mounted, so it is
    // copied out before the namespace ends
    let kept = dir.path().join("kept.mcap");
    let script = format!(
        "mount -t tmpfs -o size=600k none '{s}' && '{BIN}' record --json --stop-after-idle 2 --out '{o}' --accel tcp://127.0.0.1:{pa} --gps tcp://127.0.0.1:{pg}; rc=$?; cp '{o}' '{k}'; exit $rc",
        s = small.display(),
        o = out.display(),
        k = kept.display()
    );
    let o = in_mount_namespace(&script);
    let _ = rp.kill();
    let _ = rp.wait();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("last synced chunk"), "{err}");
    let events: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let summary = events.iter().find(|e| e["event"] == "summary").unwrap();
    assert_eq!(summary["stopped"], "disk_full", "{summary}");
    let stop = events.iter().find(|e| e["event"] == "stop").unwrap();
    assert_eq!(stop["why"], "disk_full", "{stop}");
    // a whole MCAP: read to its footer, nothing damaged, and what it holds
    // is what the summary says and the source's first stretch, bit for bit
    let got = crossride::capture::read(kept.to_str().unwrap()).unwrap();
    assert!(!got.truncated && got.damage.is_empty(), "{:?}", got.damage);
    let src = crossride::capture::read(&fixture()).unwrap();
    let (a, b) = (samples(&src), samples(&got));
    assert!(b.1.len() > 10_000 && b.1.len() < a.1.len(), "{}", b.1.len());
    assert_eq!(summary["samples"], b.1.len(), "{summary}");
    assert_eq!(summary["sentences"], got.nmea.len(), "{summary}");
    assert!(a
        .1
        .iter()
        .zip(&b.1)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(a.0[..b.0.len()], b.0[..]);
    let gaps = summary["gaps"].as_array().unwrap();
    assert!(
        gaps.iter().any(|g| g["reason"] == "disk_full"
            && g["stream"] == "accel"
            && g["to_s"].is_null()
            && (g["from_s"].as_f64().unwrap() - b.0.last().unwrap()).abs() < 1e-6),
        "{summary}"
    );
    // mcap's own reader agrees: every message, then the footer
    let bytes = std::fs::read(&kept).unwrap();
    let n = mcap::MessageStream::new(&bytes)
        .unwrap()
        .inspect(|m| assert!(m.is_ok(), "{m:?}"))
        .count();
    assert!(n as u64 > summary["blocks"].as_u64().unwrap(), "{n}");
    eprintln!(
        "disk full at {:.1} s of logger time: {} bytes kept",
        b.0.last().unwrap(),
        bytes.len()
    );
}

/// The `/gps/fix` payloads of an MCAP, in order.
fn fix_messages(bytes: &[u8]) -> Vec<Vec<u8>> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/gps/fix")
        .map(|m| m.data.into_owned())
        .collect()
}

#[test]
fn real_receivers_epochs_give_the_fixes_convert_writes() {
    // gpsd's logs of real receivers (RMC, GGA, GSA, GSV, GLL, VTG, ZDA and
    // proprietary sentences in each one's order) through a recording: the
    // fixes written as each epoch completes must be those convert writes
    // from the recorded file, where the whole log is decoded at once
    let src = crossride::capture::read(&fixture()).unwrap();
    let b = &src.blocks[0];
    let header = crossride::capture::live::stream::header_line(&src);
    let mut logs: Vec<std::path::PathBuf> = std::fs::read_dir(common::gpsd_dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "log"))
        .collect();
    logs.sort();
    let mut with_fixes = 0;
    let (mut total_same, mut total_want, mut total_live) = (0, 0, 0);
    for log in &logs {
        let text = String::from_utf8_lossy(&std::fs::read(log).unwrap()).into_owned();
        let lines = crossride::capture::nmea::parse_log(&text, &log.display().to_string());
        let mut rec = crossride::capture::live::Recording::new(
            std::io::Cursor::new(Vec::new()),
            "live",
            crossride::capture::McapWriteOptions {
                chunk_size: u64::MAX,
                ..Default::default()
            },
        );
        rec.accel_line(header.as_bytes(), 0.0).unwrap();
        // a block and a sentence every 0.1 s, as long as the fixture lasts
        for (k, l) in lines.iter().take(2300).enumerate() {
            let arrival = 0.1 * (k + 1) as f64;
            let from = 100 * k;
            rec.accel_line(
                &crossride::capture::live::stream::block_line(&src, b, from, from + 100),
                arrival,
            )
            .unwrap();
            rec.gps_line(l.sentence.as_bytes(), arrival).unwrap();
        }
        let (w, stats) = rec.finish().unwrap();
        let bytes = w.unwrap().into_inner();
        let mut live = fix_messages(&bytes);
        let back = crossride::capture::read_mcap_bytes(&bytes, "live").unwrap();
        let converted = crossride::capture::write_mcap_bytes(&back, &Default::default()).unwrap();
        let mut want = fix_messages(&converted);
        // the same fixes; an epoch that only a later sentence dates is
        // written late, so the order is checked on the field day alone
        live.sort();
        want.sort();
        assert_eq!(stats.fixes as usize, live.len(), "{}", log.display());
        // the fixes both wrote (sorted, so a merge), and those only one did
        let (mut i, mut j, mut same) = (0, 0, 0);
        while i < live.len() && j < want.len() {
            match live[i].cmp(&want[j]) {
                std::cmp::Ordering::Equal => {
                    same += 1;
                    i += 1;
                    j += 1;
                }
                std::cmp::Ordering::Less => i += 1,
                std::cmp::Ordering::Greater => j += 1,
            }
        }
        let name = log.file_name().unwrap().to_string_lossy().into_owned();
        if live.len() != same || want.len() != same {
            eprintln!(
                "{name}: {same} fixes the same, {} only live, {} only convert's",
                live.len() - same,
                want.len() - same
            );
        }
        total_same += same;
        total_want += want.len();
        total_live += live.len();
        with_fixes += usize::from(!want.is_empty());
    }
    eprintln!(
        "{} receivers' logs, {with_fixes} with fixes: {total_same} of convert's {total_want} fixes written live the same, {} more live",
        logs.len(),
        total_live - total_same
    );
    assert!(with_fixes >= 5, "{with_fixes}");
    // the live decoder sees 3 s of sentences where convert's sees the
    // whole log: where a judgement needs more (an epoch repeated with
    // another fraction of a second, a date only a later RMC gives), the
    // two may differ, and must stay rare
    assert!(
        total_same * 100 >= total_want * 99,
        "{total_same} of {total_want}"
    );
    assert!(
        (total_live - total_same) * 100 <= total_want,
        "{total_live} live"
    );
}
