//! The gpsd JSON and UBX readers on real files (`realdata/gpsd-json`,
//! `realdata/ubx`), checked against decodings written here from the
//! formats' descriptions, not against the readers' own code: the TPV
//! fields read with `serde_json::Value`; the UBX frames walked and the
//! NAV-PVT and HNR-PVT fields taken at the offsets of the u-blox interface
//! description. The strongest check: `gpsd_ublox-neo-m8l.jsonl` is gpsd's
//! own decoding of the receiver log that `gpsd_ublox-neo-m8l.ubx` holds the
//! frames of, so the UBX fixes must be gpsd's TPV reports of the same UTC
//! time to 1e-7°.
mod common;

use chrono::{DateTime, NaiveDate, Utc};
use crossride::capture::foreign::gpsd_json::{looks_like_gpsd_json, read_gpsd_json};
use crossride::capture::foreign::ubx::{looks_like_ubx, read_ubx};
use crossride::capture::foreign::{Fix, Source, SourceFormat};
use crossride::capture::{DamageCause, Loss};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap, HashSet};

const M8L_JSON: &str = "realdata/gpsd-json/gpsd_ublox-neo-m8l.jsonl";
const ZEUS_JSON: &str = "realdata/gpsd-json/gpsd_bundg_zeus_9.jsonl";
const M8L_UBX: &str = "realdata/ubx/gpsd_ublox-neo-m8l.ubx";
const M8U_UBX: &str = "realdata/ubx/gpsd_ublox-neo-m8u.ubx";
const MIXED: &str = "realdata/ubx/pyubx2_pygpsdata-MIXED.log";
const NAV: &str = "realdata/ubx/pyubx2_pygpsdata-NAV.log";

fn text(rel: &str) -> String {
    String::from_utf8(common::shared_bytes(rel)).unwrap()
}

/// A UTC time as milliseconds since the epoch, rounded.
fn ms(t: DateTime<Utc>) -> i64 {
    (t.timestamp_micros() as f64 / 1000.0).round() as i64
}

// ---------------------------------------------------------------- gpsd JSON

/// One TPV report with a time and a position, as read here.
#[derive(Debug)]
struct Tpv {
    line: usize,
    time: String,
    lat: f64,
    lon: f64,
    alt: Option<f64>,
    speed: Option<f64>,
    track: Option<f64>,
    mode: Option<i64>,
}

/// Every line of a gpsd JSON file read with serde_json: the TPV reports
/// with a time and a position, the count of TPV reports without, and the
/// other classes.
fn tpv_reports(text: &str) -> (Vec<Tpv>, usize, BTreeMap<String, usize>) {
    let mut tpv = Vec::new();
    let mut without = 0;
    let mut other = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).unwrap();
        let class = v["class"].as_str().unwrap().to_string();
        if class != "TPV" {
            *other.entry(class).or_insert(0) += 1;
            continue;
        }
        match (v["time"].as_str(), v["lat"].as_f64(), v["lon"].as_f64()) {
            (Some(t), Some(lat), Some(lon)) => tpv.push(Tpv {
                line: i + 1,
                time: t.to_string(),
                lat,
                lon,
                alt: v["altMSL"]
                    .as_f64()
                    .or(v["alt"].as_f64())
                    .or(v["altHAE"].as_f64()),
                speed: v["speed"].as_f64(),
                track: v["track"].as_f64(),
                mode: v["mode"].as_i64(),
            }),
            _ => without += 1,
        }
    }
    (tpv, without, other)
}

/// The reader's fixes are the TPV reports read here, one for one.
fn check_gpsd_file(rel: &str) -> (Source, Vec<Tpv>) {
    let text = text(rel);
    let src = read_gpsd_json(&text, rel);
    let (tpv, without, other) = tpv_reports(&text);
    assert_eq!(src.format, SourceFormat::GpsdJson);
    assert!(src.damage.is_empty(), "{:?}", src.damage);
    assert_eq!(src.fixes.len(), tpv.len(), "{rel}");
    let t0: DateTime<Utc> = DateTime::parse_from_rfc3339(&tpv[0].time).unwrap().into();
    assert_eq!(src.start_utc, Some(t0));
    for (f, r) in src.fixes.iter().zip(&tpv) {
        let at = format!("{rel} line {}", r.line);
        assert_eq!(f.position, format!("line {}", r.line));
        let utc = f.utc.unwrap();
        assert_eq!(
            utc.format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
            r.time,
            "{at}"
        );
        assert!((f.lat_deg - r.lat).abs() < 1e-9, "{at}");
        assert!((f.lon_deg - r.lon).abs() < 1e-9, "{at}");
        assert_eq!(f.alt_m, r.alt, "{at}");
        assert_eq!((f.speed_mps, f.course_deg), (r.speed, r.track), "{at}");
        assert_eq!(f.valid, matches!(r.mode, Some(2 | 3)), "{at}");
        let t_s = (utc - t0).num_milliseconds() as f64 / 1000.0;
        assert!((f.t_s - t_s).abs() < 1e-6, "{at}: {} {t_s}", f.t_s);
    }
    let notes = src.notes.join("\n");
    let parts: Vec<String> = other.iter().map(|(c, n)| format!("{c} ×{n}")).collect();
    assert!(
        notes.contains(&format!("other reports, not fixes: {}", parts.join(", "))),
        "{notes}"
    );
    assert!(
        notes.contains(&format!("{without} TPV reports without a time")),
        "{notes}"
    );
    let mut seen = HashSet::new();
    let repeats = tpv.iter().filter(|r| !seen.insert(&r.time)).count();
    if repeats > 0 {
        assert!(
            notes.contains(&format!("{repeats} fixes repeat the time")),
            "{notes}"
        );
    }
    eprintln!(
        "{rel}: {} fixes ({without} TPV without a fix, {repeats} repeated times), others {other:?}; first {} {:.7} {:.7}, last {} {:.7} {:.7}",
        tpv.len(),
        tpv[0].time,
        tpv[0].lat,
        tpv[0].lon,
        tpv[tpv.len() - 1].time,
        tpv[tpv.len() - 1].lat,
        tpv[tpv.len() - 1].lon
    );
    (src, tpv)
}

fn first_last(src: &Source) -> [(String, f64, f64); 2] {
    let f = |x: &Fix| {
        (
            x.utc.unwrap().format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
            (x.lat_deg * 1e7).round() / 1e7,
            (x.lon_deg * 1e7).round() / 1e7,
        )
    };
    [f(&src.fixes[0]), f(src.fixes.last().unwrap())]
}

#[test]
fn gpsd_json_of_the_neo_m8l_is_its_tpv_reports() {
    let (src, _) = check_gpsd_file(M8L_JSON);
    assert_eq!(src.fixes.len(), 207);
    assert_eq!(
        first_last(&src),
        [
            ("2024-01-30T15:31:52.100Z".into(), 48.7409605, 9.3117328),
            ("2024-01-30T15:32:10.900Z".into(), 48.7409443, 9.3117523),
        ]
    );
    let notes = src.notes.join("\n");
    assert!(
        notes.contains("altMSL (above mean sea level) for 207"),
        "{notes}"
    );
    // gpsd reports the 1 Hz NAV-PVT epochs after the 10 Hz ones around them
    assert!(notes.contains("18 fixes have a time before"), "{notes}");
}

#[test]
fn gpsd_json_of_the_zeus_9_is_its_tpv_reports() {
    let (src, tpv) = check_gpsd_file(ZEUS_JSON);
    assert_eq!(src.fixes.len(), 1465);
    let distinct: HashSet<&str> = tpv.iter().map(|r| r.time.as_str()).collect();
    assert_eq!(distinct.len(), 147);
    assert_eq!(
        first_last(&src),
        [
            ("2018-08-20T09:47:37.000Z".into(), 52.85014, 5.3135817),
            ("2018-08-20T09:50:04.000Z".into(), 52.8478817, 5.3084567),
        ]
    );
    let notes = src.notes.join("\n");
    assert!(notes.contains("3 TPV reports without a time"), "{notes}");
    assert!(
        notes.contains("altMSL (above mean sea level) for 1152")
            && notes.contains("none (no altitude) for 313"),
        "{notes}"
    );
    assert!(notes.contains("1318 fixes repeat the time"), "{notes}");
}

#[test]
fn a_garbage_line_in_gpsd_json_is_one_bad_row() {
    let clean = text(M8L_JSON);
    let mut lines: Vec<&str> = clean.lines().collect();
    lines.insert(99, "GARBAGE {\"class\":\"TPV\" not json");
    let damaged = lines.join("\n") + "\n";
    let a = read_gpsd_json(&clean, "m8l.jsonl");
    let b = read_gpsd_json(&damaged, "m8l.jsonl");
    assert_eq!(b.damage.len(), 1, "{:?}", b.damage);
    let d = &b.damage[0];
    assert_eq!(d.cause, DamageCause::BadRow);
    assert_eq!(d.lines, Some([100, 100]));
    assert_eq!(d.sentences_lost, Loss::Exact(1));
    assert!(d.detail.contains("GARBAGE"), "{}", d.detail);
    assert!(d.detail.chars().count() < 160, "{}", d.detail);
    assert!(d.t_s.is_some());
    assert_eq!(a.fixes.len(), b.fixes.len());
    for (x, y) in a.fixes.iter().zip(&b.fixes) {
        let n: usize = x.position[5..].parse().unwrap();
        let moved = if n >= 100 { n + 1 } else { n };
        assert_eq!(y.position, format!("line {moved}"));
        assert_eq!((x.utc, x.lat_deg, x.lon_deg), (y.utc, y.lat_deg, y.lon_deg));
    }
}

// ---------------------------------------------------------------------- UBX

/// A frame as walked here.
struct Frame {
    at: usize,
    class: u8,
    id: u8,
    payload: Vec<u8>,
}

/// Walk a clean stream: UBX frames (checksums verified) and NMEA lines
/// (`$…\r\n`); any other byte fails the test.
fn walk(bytes: &[u8]) -> (Vec<Frame>, Vec<(usize, String)>) {
    let mut frames = Vec::new();
    let mut nmea = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == 0xB5 && bytes[i + 1] == 0x62 {
            let len = bytes[i + 4] as usize | (bytes[i + 5] as usize) << 8;
            let end = i + 8 + len;
            let (mut a, mut b) = (0u8, 0u8);
            for &x in &bytes[i + 2..end - 2] {
                a = a.wrapping_add(x);
                b = b.wrapping_add(a);
            }
            assert_eq!([a, b], bytes[end - 2..end], "checksum of the frame at {i}");
            frames.push(Frame {
                at: i,
                class: bytes[i + 2],
                id: bytes[i + 3],
                payload: bytes[i + 6..end - 2].to_vec(),
            });
            i = end;
        } else if bytes[i] == b'$' {
            let end = i + bytes[i..].windows(2).position(|w| w == b"\r\n").unwrap();
            nmea.push((i, String::from_utf8(bytes[i..end].to_vec()).unwrap()));
            i = end + 2;
        } else {
            panic!("byte {i} ({:#04x}) starts no frame and no line", bytes[i]);
        }
    }
    (frames, nmea)
}

/// A position solution from the interface description's offsets.
#[derive(Debug)]
struct Pvt {
    at: usize,
    utc: DateTime<Utc>,
    lat_e7: i32,
    lon_e7: i32,
    h_msl_mm: i32,
    g_speed_mm_s: i32,
    head_mot_e5: i32,
    valid: bool,
}

fn le_i32(p: &[u8], o: usize) -> i32 {
    i32::from_le_bytes(p[o..o + 4].try_into().unwrap())
}

/// NAV-PVT: iTOW 0, year 4, month 6, day 7, hour 8, min 9, sec 10, valid
/// 11, tAcc 12, nano 16, fixType 20, flags 21, flags2 22, numSV 23, lon
/// 24, lat 28, height 32, hMSL 36, hAcc 40, vAcc 44, velN 48, velE 52,
/// velD 56, gSpeed 60, headMot 64. HNR-PVT: the same to valid 11, nano
/// 12, gpsFix 16, flags 17, reserved 18, lon 20, lat 24, height 28, hMSL
/// 32, gSpeed 36, speed 40, headMot 44.
fn solution(f: &Frame) -> Option<Pvt> {
    let p = &f.payload;
    let (nano, fix, flags, lon, lat, h_msl, g_speed, head_mot) = match (f.class, f.id) {
        (0x01, 0x07) => {
            assert_eq!(p.len(), 92);
            (16, 20, 21, 24, 28, 36, 60, 64)
        }
        (0x28, 0x00) => {
            assert_eq!(p.len(), 72);
            (12, 16, 17, 20, 24, 32, 36, 44)
        }
        _ => return None,
    };
    let year = u16::from_le_bytes([p[4], p[5]]) as i32;
    let utc = NaiveDate::from_ymd_opt(year, p[6].into(), p[7].into())
        .unwrap()
        .and_hms_opt(p[8].into(), p[9].into(), p[10].into())
        .unwrap()
        .and_utc()
        + chrono::TimeDelta::nanoseconds(le_i32(p, nano).into());
    Some(Pvt {
        at: f.at,
        utc,
        lat_e7: le_i32(p, lat),
        lon_e7: le_i32(p, lon),
        h_msl_mm: le_i32(p, h_msl),
        g_speed_mm_s: le_i32(p, g_speed),
        head_mot_e5: le_i32(p, head_mot),
        valid: (2..=4).contains(&p[fix]) && p[flags] & 1 == 1 && p[11] & 3 == 3,
    })
}

struct Decoded {
    nav: Vec<Pvt>,
    hnr: Vec<Pvt>,
    /// Frames that are neither.
    other: usize,
    nmea: Vec<(usize, String)>,
    frames: Vec<Frame>,
}

fn decode(bytes: &[u8]) -> Decoded {
    let (frames, nmea) = walk(bytes);
    let (mut nav, mut hnr, mut other) = (Vec::new(), Vec::new(), 0);
    for f in &frames {
        match solution(f) {
            Some(s) if f.class == 0x01 => nav.push(s),
            Some(s) => hnr.push(s),
            None => other += 1,
        }
    }
    Decoded {
        nav,
        hnr,
        other,
        nmea,
        frames,
    }
}

/// The reader's fixes are `expect`, one for one; its notes count the
/// other messages and its NMEA lines are the ones walked here.
fn check_ubx(src: &Source, d: &Decoded, expect: &[Pvt]) {
    assert_eq!(src.format, SourceFormat::Ubx);
    assert!(src.damage.is_empty(), "{:?}", src.damage);
    assert_eq!(src.fixes.len(), expect.len());
    let t0 = expect.iter().find(|p| p.valid).unwrap_or(&expect[0]).utc;
    assert_eq!(src.start_utc, Some(t0));
    for (f, p) in src.fixes.iter().zip(expect) {
        let at = format!("{} byte {}", src.file, p.at);
        assert_eq!(f.position, format!("byte {}", p.at));
        assert_eq!(f.utc, Some(p.utc), "{at}");
        assert!((f.lat_deg - p.lat_e7 as f64 * 1e-7).abs() < 1e-12, "{at}");
        assert!((f.lon_deg - p.lon_e7 as f64 * 1e-7).abs() < 1e-12, "{at}");
        assert!(
            (f.alt_m.unwrap() - p.h_msl_mm as f64 * 1e-3).abs() < 1e-9,
            "{at}"
        );
        assert!(
            (f.speed_mps.unwrap() - p.g_speed_mm_s as f64 * 1e-3).abs() < 1e-9,
            "{at}"
        );
        assert!(
            (f.course_deg.unwrap() - p.head_mot_e5 as f64 * 1e-5).abs() < 1e-9,
            "{at}"
        );
        assert_eq!(f.valid, p.valid, "{at}");
        let t_s = (p.utc - t0).num_nanoseconds().unwrap() as f64 * 1e-9;
        assert!((f.t_s - t_s).abs() < 1e-9, "{at}");
    }
    let nmea: Vec<(usize, String)> = src
        .nmea
        .iter()
        .map(|l| (l.line, l.sentence.clone()))
        .collect();
    assert_eq!(nmea, d.nmea);
    assert!(src
        .nmea
        .iter()
        .all(|l| l.t_s.is_none() && l.t_text.is_none()));
    // the note on the other messages adds up to the frames that are not fixes
    let notes = src.notes.join("\n");
    let counted: usize = src
        .notes
        .iter()
        .filter_map(|n| n.strip_prefix("other UBX messages, not fixes: "))
        .flat_map(|n| n.split(", "))
        .map(|part| part.rsplit('×').next().unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(counted, d.other, "{notes}");
    let counts = format!(
        "{} NAV-PVT, {} HNR-PVT, {} others, {} NMEA",
        d.nav.len(),
        d.hnr.len(),
        d.other,
        d.nmea.len()
    );
    let first = &src.fixes[0];
    let last = src.fixes.last().unwrap();
    eprintln!(
        "{}: {counts}; {} fixes, first {} {:.7} {:.7}, last {} {:.7} {:.7}",
        src.file,
        src.fixes.len(),
        first.utc.unwrap(),
        first.lat_deg,
        first.lon_deg,
        last.utc.unwrap(),
        last.lat_deg,
        last.lon_deg
    );
}

#[test]
fn ubx_of_the_neo_m8l_gives_its_hnr_pvt_and_gpsd_agrees() {
    let bytes = common::shared_bytes(M8L_UBX);
    let src = read_ubx(&bytes, M8L_UBX);
    let d = decode(&bytes);
    assert_eq!((d.nav.len(), d.hnr.len()), (19, 189));
    check_ubx(&src, &d, &d.hnr);
    let notes = src.notes.join("\n");
    assert!(
        notes.contains("fixes from HNR-PVT") && notes.contains("the 19 NAV-PVT solutions"),
        "{notes}"
    );
    assert!(notes.contains("ESF-MEAS ×612"), "{notes}");

    // gpsd's own decoding of the same log: its TPV reports by UTC time
    let (tpv, _, _) = tpv_reports(&text(M8L_JSON));
    let mut by_time: HashMap<i64, Vec<(f64, f64)>> = HashMap::new();
    for r in &tpv {
        let t: DateTime<Utc> = DateTime::parse_from_rfc3339(&r.time).unwrap().into();
        by_time.entry(ms(t)).or_default().push((r.lat, r.lon));
    }
    let agrees = |t: i64, lat: f64, lon: f64| {
        by_time.get(&t).is_some_and(|v| {
            v.iter()
                .any(|&(a, b)| (a - lat).abs() < 0.6e-7 && (b - lon).abs() < 0.6e-7)
        })
    };
    let matched = src
        .fixes
        .iter()
        .filter(|f| agrees(ms(f.utc.unwrap()), f.lat_deg, f.lon_deg))
        .count();
    // the NAV-PVT solutions decoded here, against gpsd too: gpsd reported
    // no TPV for the first (15:31:52.000), and its TPV at 15:32:00.000
    // carries the position of the HNR-PVT of 15:32:00.500
    let nav_matched = d
        .nav
        .iter()
        .filter(|p| agrees(ms(p.utc), p.lat_e7 as f64 * 1e-7, p.lon_e7 as f64 * 1e-7))
        .count();
    eprintln!(
        "neo-m8l: {matched} of {} HNR-PVT fixes are gpsd TPV reports of the same time to 1e-7°; NAV-PVT decoded here: {nav_matched} of {}",
        src.fixes.len(),
        d.nav.len()
    );
    assert_eq!(matched, 189);
    assert_eq!(nav_matched, 17);
    // and every gpsd TPV report is one of these solutions
    let ours: HashSet<i64> = src
        .fixes
        .iter()
        .map(|f| ms(f.utc.unwrap()))
        .chain(d.nav.iter().map(|p| ms(p.utc)))
        .collect();
    assert!(by_time.keys().all(|t| ours.contains(t)));
}

#[test]
fn ubx_of_the_neo_m8u_gives_its_nav_pvt() {
    let bytes = common::shared_bytes(M8U_UBX);
    let src = read_ubx(&bytes, M8U_UBX);
    let d = decode(&bytes);
    assert_eq!((d.nav.len(), d.hnr.len()), (3, 0));
    check_ubx(&src, &d, &d.nav);
    let notes = src.notes.join("\n");
    assert!(notes.contains("fixes from NAV-PVT"), "{notes}");
    assert!(notes.contains("ESF-RAW ×29"), "{notes}");
}

#[test]
fn ubx_mixed_with_nmea_gives_the_fixes_and_the_sentences() {
    let bytes = common::shared_bytes(MIXED);
    let src = read_ubx(&bytes, MIXED);
    let d = decode(&bytes);
    assert_eq!((d.nav.len(), d.hnr.len(), d.nmea.len()), (39, 0, 8));
    check_ubx(&src, &d, &d.nav);
}

#[test]
fn ubx_of_one_of_each_nav_message_gives_one_fix() {
    let bytes = common::shared_bytes(NAV);
    let src = read_ubx(&bytes, NAV);
    let d = decode(&bytes);
    assert_eq!((d.nav.len(), d.other), (1, 27));
    check_ubx(&src, &d, &d.nav);
}

#[test]
fn the_readers_know_their_own_files() {
    let head = |rel: &str| {
        let b = common::shared_bytes(rel);
        b[..b.len().min(4096)].to_vec()
    };
    for rel in [M8L_JSON, ZEUS_JSON] {
        assert!(looks_like_gpsd_json(&head(rel)), "{rel}");
        assert!(!looks_like_ubx(&head(rel)), "{rel}");
    }
    for rel in [M8L_UBX, M8U_UBX, MIXED, NAV] {
        assert!(looks_like_ubx(&head(rel)), "{rel}");
        assert!(!looks_like_gpsd_json(&head(rel)), "{rel}");
    }
    // NMEA logs and gpsd's decodings of them (NMEA first) are neither
    for rel in ["realdata/gpsd/bu353s4.log", "realdata/gpsd/bu353s4.log.chk"] {
        assert!(!looks_like_ubx(&head(rel)), "{rel}");
        assert!(!looks_like_gpsd_json(&head(rel)), "{rel}");
    }
}

// ------------------------------------------------------------ UBX damage

#[test]
fn a_flipped_byte_costs_its_frame_and_its_fix() {
    for (rel, kind, k) in [(M8L_UBX, (0x28, 0x00), 50), (MIXED, (0x01, 0x07), 20)] {
        let clean = common::shared_bytes(rel);
        let d = decode(&clean);
        let f = d
            .frames
            .iter()
            .filter(|f| (f.class, f.id) == kind)
            .nth(k)
            .unwrap();
        let (start, end) = (f.at, f.at + 8 + f.payload.len());
        let mut bytes = clean.clone();
        bytes[start + 6 + 26] ^= 0x04; // a byte of the position
        let a = read_ubx(&clean, rel);
        let b = read_ubx(&bytes, rel);
        assert_eq!(b.damage.len(), 1, "{rel}: {:?}", b.damage);
        let e = &b.damage[0];
        assert_eq!(e.cause, DamageCause::BadRecord, "{rel}");
        assert_eq!(e.bytes, Some([start as u64, end as u64]), "{rel}");
        assert_eq!(e.sentences_lost, Loss::Exact(1), "{rel}");
        assert!(e.t_s.is_some(), "{rel}");
        let lost = format!("byte {start}");
        let kept: Vec<&Fix> = a.fixes.iter().filter(|x| x.position != lost).collect();
        assert_eq!(kept.len(), a.fixes.len() - 1, "{rel}");
        assert_eq!(b.fixes.iter().collect::<Vec<_>>(), kept, "{rel}");
        assert_eq!(b.nmea, a.nmea, "{rel}");
        eprintln!(
            "{rel}: flipped in the frame at {start}..{end}: {}",
            e.human()
        );
    }
}

#[test]
fn a_cut_file_ends_in_a_truncated_entry() {
    // in the last HNR-PVT frame of the neo-m8l, and in an NMEA line of the
    // mixed log
    let m8l = common::shared_bytes(M8L_UBX);
    let last = decode(&m8l).hnr.last().unwrap().at;
    let mixed = common::shared_bytes(MIXED);
    let line = decode(&mixed).nmea[4].0;
    for (rel, clean, at) in [(M8L_UBX, &m8l, last), (MIXED, &mixed, line)] {
        let cut = &clean[..at + 10];
        let a = read_ubx(clean, rel);
        let b = read_ubx(cut, rel);
        assert_eq!(b.damage.len(), 1, "{rel}: {:?}", b.damage);
        let e = &b.damage[0];
        assert_eq!(e.cause, DamageCause::Truncated, "{rel}");
        assert_eq!(e.bytes, Some([at as u64, at as u64 + 10]), "{rel}");
        assert_eq!(e.sentences_lost, Loss::Unknown);
        let before: Vec<&Fix> = a
            .fixes
            .iter()
            .filter(|f| f.position[5..].parse::<usize>().unwrap() < at)
            .collect();
        assert_eq!(b.fixes.iter().collect::<Vec<_>>(), before, "{rel}");
        eprintln!(
            "{rel}: {} of {} fixes before the cut; {}",
            b.fixes.len(),
            a.fixes.len(),
            e.human()
        );
    }
}

#[test]
fn noise_between_frames_is_one_entry_and_costs_no_fix() {
    let clean = common::shared_bytes(MIXED);
    let d = decode(&clean);
    let at = d.frames[30].at;
    let noise = b"\x00\xB5\x62\x01junk$GP\xB5\xB5\x62";
    let bytes = [&clean[..at], &noise[..], &clean[at..]].concat();
    let a = read_ubx(&clean, MIXED);
    let b = read_ubx(&bytes, MIXED);
    assert_eq!(b.damage.len(), 1, "{:?}", b.damage);
    let e = &b.damage[0];
    assert_eq!(e.cause, DamageCause::BadRecord);
    assert_eq!(e.bytes, Some([at as u64, (at + noise.len()) as u64]));
    assert_eq!(b.fixes.len(), a.fixes.len());
    assert_eq!(b.nmea.len(), a.nmea.len());
    eprintln!("{}", e.human());
}
