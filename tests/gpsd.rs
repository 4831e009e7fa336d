//! The NMEA layer against gpsd's own regression logs
//! (`shared/realdata/gpsd/*.log`, BSD, from the gpsd project) and the TPV
//! reports gpsd produced from them (`*.log.chk`).
//!
//! Every log must decode without panicking. Where gpsd reports a fix with a
//! time (a TPV with `time` and `lat`), our valid fix of that UTC instant must
//! exist and agree: time exactly, lat/lon within 1e-6°, speed within
//! 0.01 m/s when the TPV's speed is the receiver's own (an RMC of its time
//! came before it, or it carries a `track`); a TPV made from a GGA before
//! the epoch's RMC holds a speed gpsd computed from successive positions,
//! which no sentence holds.
//! Every disagreement must be in [`EXCEPTIONS`] with its reason, and every
//! exception must still occur, so the list cannot rot.

use chrono::{DateTime, Duration, Utc};
use crossride::capture::nmea::{decode, parse_log, Fix, WEEK_ROLLOVER_DAYS};
use std::collections::BTreeMap;
use std::path::PathBuf;

mod common;

use common::gpsd_dir;

fn logs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(gpsd_dir())
        .expect("gpsd logs folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "log"))
        .collect();
    v.sort();
    v
}

fn read_lossy(p: &PathBuf) -> String {
    String::from_utf8_lossy(&std::fs::read(p).expect("read log")).into_owned()
}

/// What kind of disagreement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Diff {
    /// gpsd has a fix at this time, we have no valid fix there.
    Missing,
    /// Position differs by more than 1e-6°.
    Position,
    /// RMC speed differs by more than 0.01 m/s.
    Speed,
}

/// Known, explained differences: (log, gpsd time or `*` for every time,
/// kind, why).
const EXCEPTIONS: &[(&str, &str, Diff, &str)] = &[(
    "telit-he910",
    "2019-03-12T10:51:53.408Z",
    Diff::Missing,
    "the receiver stepped its clock back 0.302 s (10:51:53.710 then 10:51:53.408); \
         we drop the epoch that goes back in time, gpsd reports both",
)];

/// gpsd reports times of the april6_2019 log 1024 weeks in the past (it does
/// not correct the 2019 week rollover there); we do. Compared after moving
/// gpsd's time forward by the same 1024 weeks.
fn gpsd_time_shift(log: &str) -> Duration {
    match log {
        "april6_2019" => Duration::days(WEEK_ROLLOVER_DAYS),
        _ => Duration::zero(),
    }
}

#[derive(Debug)]
struct Tpv {
    time: DateTime<Utc>,
    lat: f64,
    lon: f64,
    speed: Option<f64>,
    /// Whether its speed is the receiver's: the TPV has a `track`, or an
    /// RMC of its time of day came before it in the .chk.
    receiver_speed: bool,
}

/// The TPVs of a .chk file that carry a time and a position.
fn tpvs(chk: &str) -> Vec<Tpv> {
    let mut out = Vec::new();
    // Times of day (the RMC's first field as written) of the RMCs seen so far.
    let mut rmc_tods = std::collections::BTreeSet::new();
    for line in chk.lines() {
        if let Some(s) = line.strip_prefix('$') {
            let mut f = s.trim_start_matches('$').split(',');
            if f.next().and_then(|a| a.get(2..)) == Some("RMC") {
                if let Some(tod) = f.next().and_then(|t| t.parse::<f64>().ok()) {
                    rmc_tods.insert((tod * 1000.0).round() as i64);
                }
            }
            continue;
        }
        if !line.contains("\"class\":\"TPV\"") {
            continue;
        }
        let v: serde_json::Value = serde_json::from_str(line).expect("TPV json");
        let (Some(t), Some(lat), Some(lon)) =
            (v["time"].as_str(), v["lat"].as_f64(), v["lon"].as_f64())
        else {
            continue;
        };
        let time = DateTime::parse_from_rfc3339(t)
            .expect("TPV time")
            .with_timezone(&Utc);
        // hhmmss.sss as the number the RMC writes, in ms.
        let hhmmss = time
            .format("%H%M%S%.3f")
            .to_string()
            .parse::<f64>()
            .unwrap();
        let rmc_before = rmc_tods.contains(&((hhmmss * 1000.0).round() as i64));
        out.push(Tpv {
            time,
            lat,
            lon,
            speed: v["speed"].as_f64(),
            receiver_speed: rmc_before || v["track"].is_number(),
        });
    }
    out
}

#[derive(Debug, Default)]
struct Agreement {
    compared: usize,
    epochs: std::collections::BTreeSet<DateTime<Utc>>,
    /// Our valid fixes at a time gpsd reports no fix for (informational).
    ours_only: usize,
    speeds: usize,
    max_dlat: f64,
    max_dlon: f64,
    max_dspeed: f64,
    diffs: Vec<(String, Diff, String)>,
}

fn compare(log: &str, fixes: &[Fix], tpvs: &[Tpv]) -> Agreement {
    let by_time: BTreeMap<DateTime<Utc>, &Fix> = fixes
        .iter()
        .filter(|f| f.valid)
        .map(|f| (f.utc, f))
        .collect();
    let mut a = Agreement::default();
    let gpsd_times: std::collections::BTreeSet<DateTime<Utc>> =
        tpvs.iter().map(|t| t.time + gpsd_time_shift(log)).collect();
    a.ours_only = by_time.keys().filter(|t| !gpsd_times.contains(t)).count();
    for t in tpvs {
        let when = t.time + gpsd_time_shift(log);
        let stamp = t.time.to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        let Some(f) = by_time.get(&when) else {
            a.diffs.push((stamp, Diff::Missing, "no valid fix".into()));
            continue;
        };
        a.compared += 1;
        a.epochs.insert(when);
        let (dlat, dlon) = ((f.lat_deg - t.lat).abs(), (f.lon_deg - t.lon).abs());
        a.max_dlat = a.max_dlat.max(dlat);
        a.max_dlon = a.max_dlon.max(dlon);
        if dlat > 1e-6 || dlon > 1e-6 {
            let what = format!("ours {} {} gpsd {} {}", f.lat_deg, f.lon_deg, t.lat, t.lon);
            a.diffs.push((stamp.clone(), Diff::Position, what));
        }
        if let (true, Some(gs), Some(ours)) = (t.receiver_speed, t.speed, f.speed_mps) {
            a.speeds += 1;
            let d = (ours - gs).abs();
            a.max_dspeed = a.max_dspeed.max(d);
            if d > 0.01 {
                a.diffs
                    .push((stamp, Diff::Speed, format!("ours {ours} gpsd {gs}")));
            }
        }
    }
    a
}

#[test]
fn every_gpsd_log_decodes_without_panicking() {
    let logs = logs();
    assert!(
        logs.len() >= 14,
        "expected the 14 gpsd logs, found {}",
        logs.len()
    );
    for p in &logs {
        let text = read_lossy(p);
        let lines = parse_log(&text, &p.to_string_lossy());
        let r = decode(&lines);
        assert!(!lines.is_empty(), "{}: no lines", p.display());
        assert_eq!(r.lines, lines.len());
        // Every line is either in a fix or in the dropped list.
        assert!(r.dropped.len() <= lines.len() + r.sentences());
    }
}

#[test]
fn valid_fixes_agree_with_gpsd_tpv_reports() {
    let mut unexplained = Vec::new();
    let mut used = vec![false; EXCEPTIONS.len()];
    let (mut checked, mut uncompared) = (0, Vec::new());
    println!("| log | fixes compared | TPVs compared | speeds compared | max Δlat ° | max Δlon ° | max Δspeed m/s | differences | our fixes gpsd lacks |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for p in logs() {
        let chk = p.with_extension("log.chk");
        if !chk.is_file() {
            continue;
        }
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let fixes = decode(&parse_log(&read_lossy(&p), &name)).fixes;
        let chk_text = read_lossy(&chk);
        let reports = tpvs(&chk_text);
        let a = compare(&name, &fixes, &reports);
        // a .chk with TPV reports of a fix must give TPVs, and some of them
        // must meet one of our fixes: an empty parse on either side fails
        if chk_text
            .lines()
            .any(|l| l.contains("\"class\":\"TPV\"") && l.contains("\"lat\""))
        {
            checked += 1;
            if a.compared == 0 {
                uncompared.push(format!(
                    "{name}: {} TPVs with a fix, {} fixes of ours, none compared",
                    reports.len(),
                    fixes.len()
                ));
            }
        }
        for (time, kind, what) in &a.diffs {
            let hit = EXCEPTIONS
                .iter()
                .position(|(l, t, k, _)| *l == name && (*t == time || *t == "*") && k == kind);
            match hit {
                Some(i) => used[i] = true,
                None => unexplained.push(format!("{name} {time} {kind:?}: {what}")),
            }
        }
        println!(
            "| {name} | {} | {} | {} | {:.1e} | {:.1e} | {:.4} | {} | {} |",
            a.epochs.len(),
            a.compared,
            a.speeds,
            a.max_dlat,
            a.max_dlon,
            a.max_dspeed,
            a.diffs.len(),
            a.ours_only
        );
    }
    assert!(checked > 0, "no .chk file with TPV fixes was found");
    assert!(uncompared.is_empty(), "{}", uncompared.join("\n"));
    assert!(
        unexplained.is_empty(),
        "unexplained differences:\n{}",
        unexplained.join("\n")
    );
    for (i, u) in used.iter().enumerate() {
        assert!(u, "exception no longer occurs: {:?}", EXCEPTIONS[i]);
    }
}

/// Standing receivers show the position error the latency estimate models:
/// a wander correlated over tens of seconds, not white noise. The
/// Gauss–Markov fit (`places::latency::wander`, the one `passes` uses) on
/// the positions of two logs recorded standing still (a DGPS receiver at
/// 1 Hz for 95 s, a Telit module at 5 Hz for 186 s): a size of decimetres
/// to a metre and a time constant of tens of seconds, as a plain lag-one
/// autocorrelation of the same positions also says.
#[test]
fn standing_receivers_wander_as_the_latency_model_assumes() {
    use crossride::places::latency::wander::{fit, Row};
    use crossride::track::LocalFrame;
    for (name, rate_hz) in [("skytraq-dgps", 1.0), ("telit-he910", 5.0)] {
        let p = gpsd_dir().join(format!("{name}.log"));
        let fixes: Vec<Fix> = decode(&parse_log(&read_lossy(&p), name))
            .fixes
            .into_iter()
            .filter(|f| f.valid)
            .collect();
        assert!(fixes.len() > 60, "{name}: {} fixes", fixes.len());
        let frame = LocalFrame::new(fixes[0].lat_deg, fixes[0].lon_deg);
        let t0 = fixes[0].utc;
        let mut rows = Vec::new();
        let (mut east, mut north) = (Vec::new(), Vec::new());
        for f in &fixes {
            let t_s = (f.utc - t0).num_milliseconds() as f64 / 1000.0;
            let (e, n) = frame.to_en(f.lat_deg, f.lon_deg);
            east.push(e);
            north.push(n);
            rows.push(Row {
                t_s,
                u_en: (1.0, 0.0),
                x: vec![1.0, 0.0],
                y: e,
            });
            rows.push(Row {
                t_s,
                u_en: (0.0, 1.0),
                x: vec![0.0, 1.0],
                y: n,
            });
        }
        let w = fit(&rows, 2, &[]).expect("a fit").wander;
        // Lag-one autocorrelation per axis, averaged: τ = −Δt / ln ρ.
        let rho = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            let d: Vec<f64> = x.iter().map(|v| v - m).collect();
            let c0: f64 = d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64;
            let c1: f64 = d.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (d.len() - 1) as f64;
            c1 / c0
        };
        let r = 0.5 * (rho(&east) + rho(&north));
        let tau_ac = -1.0 / rate_hz / r.ln();
        eprintln!(
            "{name}: wander {:.2} m, {:.0} s (lag-one autocorrelation {r:.3}: {tau_ac:.0} s)",
            w.sd_m, w.tau_s
        );
        assert!(w.sd_m > 0.1 && w.sd_m < 3.0, "{name}: {w:?}");
        // Correlated, not white: white noise would pick the grid's 3 s.
        assert!(w.tau_s >= 12.0, "{name}: {w:?}");
        // The lag-one figure is printed, not compared: over three minutes a
        // wander of a minute or more is a few cycles, and removing the
        // record's mean biases ρ low.
        assert!(tau_ac >= 10.0, "{name}: lag-one ρ {r}");
    }
}
