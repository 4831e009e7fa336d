//! Decode speed of the NMEA layer: a one-hour 1 Hz stamped log (RMC + GGA +
//! VTG, 10 800 lines, the size of one survey capture) and the 14 gpsd logs.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use crossride::capture::nmea::{decode, parse_log};
use std::path::PathBuf;

fn cs(body: &str) -> String {
    format!("${body}*{:02X}", body.bytes().fold(0u8, |c, b| c ^ b))
}

/// 3600 epochs of a car driving east at 13.9 m/s, stamped 0.35 s late.
fn hour_log() -> String {
    let mut out = String::new();
    for i in 0..3600u32 {
        let (h, m, s) = (9 + i / 3600, (i / 60) % 60, i % 60);
        let lon = 32.75 + f64::from(i) * 13.9 / (111_320.0 * 0.766);
        let lon_text = format!("{:03}{:07.4}", lon.trunc(), lon.fract() * 60.0);
        let t = f64::from(i) + 0.35;
        let tod = format!("{h:02}{m:02}{s:02}.00");
        out += &format!(
            "{t:.3}\t{}\n",
            cs(&format!(
                "GPRMC,{tod},A,3959.1234,N,{lon_text},E,27.0,90.0,140621,,,A"
            ))
        );
        out += &format!(
            "{:.3}\t{}\n",
            t + 0.03,
            cs(&format!(
                "GPGGA,{tod},3959.1234,N,{lon_text},E,1,09,0.9,912.3,M,36.1,M,,"
            ))
        );
        out += &format!(
            "{:.3}\t{}\n",
            t + 0.05,
            cs("GPVTG,90.0,T,,M,27.0,N,50.0,K,A")
        );
    }
    out
}

fn gpsd_logs() -> String {
    let dir = std::env::var("CROSSRIDE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("/work/shared"));
    let mut all = String::new();
    if let Ok(rd) = std::fs::read_dir(dir.join("realdata/gpsd")) {
        for e in rd.flatten() {
            if e.path().extension().is_some_and(|x| x == "log") {
                all += &String::from_utf8_lossy(&std::fs::read(e.path()).unwrap_or_default());
            }
        }
    }
    all
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("nmea");
    for (name, text) in [("hour_1hz", hour_log()), ("gpsd_logs", gpsd_logs())] {
        let n = parse_log(&text, name).len() as u64;
        if name == "hour_1hz" {
            let r = decode(&parse_log(&text, name));
            assert_eq!(
                (r.valid_fixes(), r.dropped.len()),
                (3600, 0),
                "{:?}",
                r.dropped.first()
            );
        }
        g.throughput(Throughput::Elements(n));
        g.bench_function(name, |b| {
            b.iter(|| decode(&parse_log(&text, name)).fixes.len())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
