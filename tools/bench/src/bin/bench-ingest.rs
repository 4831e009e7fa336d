//! Ingest benchmark: a one-hour capture (3.6 M samples per channel) read
//! from MCAP (zstd) and from CSV, samples per second, beside the Python peer
//! `ingest_peer.py` on the same files.
//!
//! ```text
//! bench-ingest                 generate into a temp dir, time both readers (best of 5)
//!                              and the peer (best of 2) on the same files
//! bench-ingest gen DIR         only write DIR/hour.mcap and DIR/hour.accel.csv + .gps.nmea
//! bench-ingest read FILE [N]   read FILE N times (for /usr/bin/time -v peak RSS)
//! ```
use crossride::capture::{self, Block, Capture, Metadata, NmeaLine, NumFormat, Sensor};
use crossride::rng::Stream;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SECONDS: usize = 3600;
const RATE: usize = 1000;

fn nmea_checksum(body: &str) -> String {
    format!("{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
}

fn sentence(body: String) -> String {
    let sum = nmea_checksum(&body);
    format!("${body}*{sum}")
}

/// A one-hour capture: seat and floor near +1 g with random-ish vibration,
/// voltages with 5 decimals as the logger writes them, 1 Hz RMC/GGA/VTG.
fn one_hour() -> Capture {
    let n = SECONDS * RATE;
    let mut rng = Stream::new(20260613, 0);
    let mut seat = Vec::with_capacity(n);
    let mut floor = Vec::with_capacity(n);
    let (mut s, mut f) = (0.0f64, 0.0f64);
    for _ in 0..n {
        // first-order filtered noise: smooth like a ride, not white
        s = 0.95 * s + 0.05 * rng.normal_with(0.0, 0.2);
        f = 0.9 * f + 0.1 * rng.normal_with(0.0, 0.3);
        seat.push(((3.0147 + s) * 1e5).round() / 1e5);
        floor.push(((2.9832 + f) * 1e5).round() / 1e5);
    }
    let mut block = Block::new(0.0, seat, floor);
    block.t0_text = "0.000".into();
    block.seat_fmt = NumFormat::Fixed(5);
    block.floor_fmt = NumFormat::Fixed(5);
    let mut nmea = Vec::new();
    for k in 0..SECONDS {
        let (h, m, sec) = (9 + (30 + k / 60) / 60, (30 + k / 60) % 60, k % 60);
        let t = format!("{h:02}{m:02}{sec:02}.00");
        let lat = format!("{:.5}", 3745.888 + k as f64 * 0.0005);
        let bodies = [
            format!("GPRMC,{t},A,{lat},N,03033.39506,E,16.20,78.0,140621,,,A"),
            format!("GPGGA,{t},{lat},N,03033.39506,E,1,09,0.9,1013.8,M,36.1,M,,"),
            "GPVTG,78.0,T,,M,16.20,N,30.00,K,A".to_string(),
        ];
        for (j, b) in bodies.into_iter().enumerate() {
            let t_s = format!("{:.3}", k as f64 + 0.647 + 0.017 * j as f64);
            nmea.push(NmeaLine {
                t_s: t_s.parse().ok(),
                t_text: Some(t_s),
                sentence: sentence(b),
                line: nmea.len() + 1,
            });
        }
    }
    let mut meta = Metadata {
        logger_start_utc: "2021-06-14T09:30:00.000Z".into(),
        sample_rate_hz: RATE as f64,
        vehicle: Some("C-segment passenger car".into()),
        driver_mass_kg: Some(80.0),
        ..Default::default()
    };
    meta.raw.insert("format_version".into(), "1".into());
    Capture {
        source: "hour".into(),
        format: "mcap".into(),
        meta,
        seat: Some(Sensor::new(507.3, 2.5076, 4.0, "seat_surface")),
        floor: Some(Sensor::new(487.8, 2.4956, 4.0, "floor")),
        blocks: vec![block],
        nmea,
        ..Default::default()
    }
}

fn generate(dir: &Path) -> (PathBuf, String) {
    std::fs::create_dir_all(dir).expect("create the output folder");
    let cap = one_hour();
    let mcap = dir.join("hour.mcap");
    capture::write_mcap(&cap, &mcap, &Default::default()).expect("write MCAP");
    let stem = dir.join("hour");
    capture::write_csv(&cap, &stem).expect("write CSV");
    (mcap, stem.to_string_lossy().into_owned())
}

/// Read a capture `runs` times; the best wall time and the sample count.
fn time_read(arg: &str, runs: usize) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let cap = capture::read(arg).unwrap_or_else(|e| panic!("{e}"));
        // volts to m/s² as the peer does, one channel at a time
        let mut len = usize::MAX;
        for ch in [capture::ChannelName::Seat, capture::ChannelName::Floor] {
            let a = cap.channel_mps2(ch);
            len = len.min(a.len());
            std::hint::black_box(&a);
        }
        best = best.min(t.elapsed().as_secs_f64());
        n = len;
    }
    (best, n)
}

/// The peer's best of `runs` (it prints `RESULT ... samples_per_s=N`).
fn peer_best(arg: &str, runs: usize) -> Option<f64> {
    (0..runs).filter_map(|_| peer(arg)).reduce(f64::max)
}

fn peer(arg: &str) -> Option<f64> {
    let script = [
        "/work/shared/peers/ingest_peer.py",
        "../shared/peers/ingest_peer.py",
    ]
    .into_iter()
    .find(|p| Path::new(p).is_file())?;
    let out = Command::new("python3").arg(script).arg(arg).output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with("RESULT"))?;
    let field = line
        .split(' ')
        .find_map(|kv| kv.strip_prefix("samples_per_s="))?;
    field.parse().ok()
}

fn bench(dir: &Path) {
    let t = Instant::now();
    let (mcap, stem) = generate(dir);
    println!(
        "generated one hour ({} s) in {:.1} s",
        SECONDS,
        t.elapsed().as_secs_f64()
    );
    for (label, arg) in [
        ("mcap (zstd)", mcap.to_string_lossy().into_owned()),
        ("csv", format!("{stem}.accel.csv")),
    ] {
        let size = std::fs::metadata(&arg).map(|m| m.len()).unwrap_or(0);
        let (secs, n) = time_read(&arg, 5);
        let ours = n as f64 / secs;
        let peer = peer_best(&arg, 2);
        println!(
            "RESULT format={} bytes={} samples={} seconds={:.3} samples_per_s={:.0} peer_samples_per_s={} ratio={}",
            label.split(' ').next().unwrap_or(label),
            size,
            n,
            secs,
            ours,
            peer.map_or("n/a".into(), |p| format!("{p:.0}")),
            peer.map_or("n/a".into(), |p| format!("{:.1}", ours / p)),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("gen") => {
            let dir = PathBuf::from(args.get(1).map_or(".", String::as_str));
            let (m, s) = generate(&dir);
            println!("{} {}.accel.csv", m.display(), s);
        }
        Some("read") => {
            let file = args.get(1).expect("bench-ingest read FILE [N]");
            let runs = args.get(2).and_then(|n| n.parse().ok()).unwrap_or(1);
            let (secs, n) = time_read(file, runs);
            println!(
                "RESULT samples={n} seconds={secs:.3} samples_per_s={:.0}",
                n as f64 / secs
            );
        }
        _ => {
            let dir = std::env::temp_dir().join(format!("crossride-bench-{}", std::process::id()));
            bench(&dir);
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
