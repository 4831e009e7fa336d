//! gpsd JSON reports (`TPV`) as GPS fixes.
//!
//! What `gpspipe -w` writes, and what gpsd's regression suite keeps as its
//! own decoding of a receiver log: one JSON object per line, each with a
//! `"class"` naming the report (see gpsd's `gpsd_json(5)`). Only `TPV`
//! (time-position-velocity) reports are fixes:
//!
//! - `time`: ISO 8601 UTC (`2024-01-30T15:31:52.100Z`); the seconds since
//!   the Unix epoch that protocol 3.1 wrote are read too.
//! - `lat`, `lon`: degrees.
//! - altitude: `altMSL` (above mean sea level), else `alt` (gpsd's
//!   deprecated name for it), else `altHAE` (above the ellipsoid, which
//!   differs from MSL by the geoid separation, tens of metres); a note says
//!   how many fixes took each.
//! - `speed` m/s, `track` degrees from true north.
//! - `mode`: 2 (2D) and 3 (3D) are fixes the receiver vouches for; 0 (no
//!   mode seen yet) and 1 (no fix) are kept with `valid: false`.
//!
//! A `TPV` without `time` or without `lat`/`lon` is not a fix: gpsd emits
//! them before the receiver has one, so they are counted in a note, not in
//! the damage ledger. Every other class (`SKY`, `IMU`, `ATT`, `VERSION`,
//! `DEVICES`, `WATCH`, …) is counted in a note. gpsd may report one epoch
//! more than once (once per sentence or message of the cycle) and, with a
//! receiver that gives both a high-rate and a navigation solution, out of
//! time order: every fix is kept in file order and the notes say how many
//! repeat or go back.
//!
//! Lines that are not reports: an empty line is skipped; a line starting
//! with `$` or `!` is an NMEA sentence (`gpspipe -r -w` interleaves them)
//! and goes to [`Source::nmea`] with its line number; a line starting with
//! `#` is a comment (gpsd's test logs start with some) and is counted. Any
//! other line that is not a JSON object is a [`DamageCause::BadRow`]; a
//! last line with no line end that is not one is the cut of a
//! [`DamageCause::Truncated`] file. A `TPV` whose `time`, `lat` or `lon`
//! is there but cannot be read (not a time, not a finite number in range)
//! is a [`DamageCause::BadValue`].
//!
//! `Fix::t_s` is the fix's UTC time since the first fix's, and
//! [`Source::start_utc`] that first fix's time.
use super::{Fix, Source, SourceFormat};
use crate::capture::damage::{quote, DamageCause, DamageEntry, Loss};
use crate::capture::NmeaLine;
use chrono::{DateTime, Utc};
use serde_json::{Map, Value};
use std::collections::{BTreeMap, HashSet};

/// Whether `head` (the first bytes of a file) is gpsd JSON: its first
/// non-empty line parses as a JSON object with a `"class"` key. When the
/// line is longer than `head` (a `SKY` report with its satellites can be
/// kilobytes), the cut line is accepted if it starts the way gpsd starts
/// every report, `{"class":`.
pub fn looks_like_gpsd_json(head: &[u8]) -> bool {
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let mut rest = head;
    loop {
        let (line, complete, after) = match rest.iter().position(|&b| b == b'\n') {
            Some(p) => (&rest[..p], true, &rest[p + 1..]),
            None => (rest, false, &rest[rest.len()..]),
        };
        let trimmed = line.trim_ascii();
        if trimmed.is_empty() {
            if !complete {
                return false;
            }
            rest = after;
            continue;
        }
        if complete {
            return serde_json::from_slice::<Value>(trimmed)
                .ok()
                .and_then(|v| v.as_object().map(|o| o.contains_key("class")))
                .unwrap_or(false);
        }
        // a line cut by the end of `head`
        let compact: Vec<u8> = trimmed
            .iter()
            .copied()
            .filter(|b| !b.is_ascii_whitespace())
            .take(9)
            .collect();
        return compact == b"{\"class\":";
    }
}

/// What one TPV report gave.
enum Tpv {
    Fix(Box<Fix>, AltFrom),
    /// No time or no position: gpsd's report before a fix.
    NoFix,
    /// A field there but unreadable: (field, what it held).
    Bad(&'static str, String),
}

/// Which field the altitude came from.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum AltFrom {
    Msl,
    Alt,
    Hae,
    None,
}

/// Read gpsd JSON `text` (`file` names it in the notes and the damage
/// ledger). Never fails: what cannot be read is in [`Source::damage`].
pub fn read_gpsd_json(text: &str, file: &str) -> Source {
    let mut src = Source::new(SourceFormat::GpsdJson, file);
    let mut lines_of_fixes: Vec<u64> = Vec::new();
    let mut classes: BTreeMap<String, u64> = BTreeMap::new();
    let mut tpv_reports = 0u64;
    let mut tpv_no_fix = 0u64;
    let mut no_class = 0u64;
    let mut comments = 0u64;
    let mut alt_from: BTreeMap<AltFrom, u64> = BTreeMap::new();

    let mut lines = text.split('\n').enumerate().peekable();
    while let Some((i, raw)) = lines.next() {
        let n = i as u64 + 1;
        let last_cut = lines.peek().is_none() && !raw.is_empty();
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if trimmed.starts_with('$') || trimmed.starts_with('!') {
            src.nmea.push(NmeaLine {
                t_s: None,
                t_text: None,
                sentence: trimmed.to_string(),
                line: n as usize,
            });
            continue;
        }
        if trimmed.starts_with('#') {
            comments += 1;
            continue;
        }
        let obj = match serde_json::from_str::<Value>(trimmed) {
            Ok(Value::Object(o)) => o,
            Ok(other) => {
                let what = match other {
                    Value::Array(_) => "an array",
                    Value::String(_) => "a string",
                    Value::Number(_) => "a number",
                    Value::Bool(_) => "a boolean",
                    _ => "null",
                };
                src.damage.push(bad_row(
                    file,
                    n,
                    &format!("JSON {what}, not a report object"),
                    line,
                ));
                continue;
            }
            Err(e) if last_cut && e.is_eof() => {
                let mut d = DamageEntry::new(
                    DamageCause::Truncated,
                    file,
                    format!(
                        "the last line has no line end and its JSON stops short (the file was cut in it): {}",
                        quote(line, 80)
                    ),
                );
                d.lines = Some([n, n]);
                d.sentences_lost = Loss::Unknown;
                src.damage.push(d);
                continue;
            }
            Err(e) => {
                src.damage
                    .push(bad_row(file, n, &format!("not JSON ({e})"), line));
                continue;
            }
        };
        let class = match obj.get("class") {
            Some(Value::String(c)) => c.as_str(),
            _ => {
                no_class += 1;
                continue;
            }
        };
        if class != "TPV" {
            *classes.entry(class.to_string()).or_default() += 1;
            continue;
        }
        tpv_reports += 1;
        match tpv(&obj, n) {
            Tpv::Fix(fix, from) => {
                *alt_from.entry(from).or_default() += 1;
                src.fixes.push(*fix);
                lines_of_fixes.push(n);
            }
            Tpv::NoFix => tpv_no_fix += 1,
            Tpv::Bad(field, held) => {
                let mut d = DamageEntry::new(
                    DamageCause::BadValue,
                    file,
                    format!("TPV with an unreadable {field}: {}", quote(&held, 80)),
                );
                d.lines = Some([n, n]);
                d.sentences_lost = Loss::Exact(1);
                src.damage.push(d);
            }
        }
    }

    // times since the first fix
    src.start_utc = src.fixes.first().and_then(|f| f.utc);
    if let Some(t0) = src.start_utc {
        for f in &mut src.fixes {
            if let Some(u) = f.utc {
                f.t_s = seconds_between(t0, u);
            }
        }
    }
    place_damage_in_time(&mut src.damage, &src.fixes, &lines_of_fixes);

    // the notes
    let n_fix = src.fixes.len();
    src.notes.push(format!(
        "{n_fix} fixes from {tpv_reports} TPV reports; {tpv_no_fix} TPV reports without a time or a position (gpsd emits them before a fix) are not fixes"
    ));
    if n_fix > 0 {
        let parts: Vec<String> = alt_from
            .iter()
            .map(|(k, v)| {
                let what = match k {
                    AltFrom::Msl => "altMSL (above mean sea level)",
                    AltFrom::Alt => "alt (gpsd's older name for altMSL)",
                    AltFrom::Hae => {
                        "altHAE (above the WGS 84 ellipsoid, not MSL: they differ by the geoid separation)"
                    }
                    AltFrom::None => "none (no altitude)",
                };
                format!("{what} for {v}")
            })
            .collect();
        src.notes.push(format!("altitude: {}", parts.join(", ")));
    }
    let no_fix_mode = src.fixes.iter().filter(|f| !f.valid).count();
    if no_fix_mode > 0 {
        src.notes.push(format!(
            "{no_fix_mode} fixes with mode 0 or 1 (no fix) or no mode: kept as not valid"
        ));
    }
    let mut seen = HashSet::new();
    let mut repeats = 0usize;
    let mut repeated_times = HashSet::new();
    let mut backwards = 0usize;
    let mut prev: Option<DateTime<Utc>> = None;
    for u in src.fixes.iter().filter_map(|f| f.utc) {
        if !seen.insert(u) {
            repeats += 1;
            repeated_times.insert(u);
        }
        if prev.is_some_and(|p| u < p) {
            backwards += 1;
        }
        prev = Some(u);
    }
    if repeats > 0 {
        src.notes.push(format!(
            "{repeats} fixes repeat the time of an earlier fix ({} times reported more than once, {} distinct times; gpsd may report one epoch more than once): all kept",
            repeated_times.len(),
            seen.len()
        ));
    }
    if backwards > 0 {
        src.notes.push(format!(
            "{backwards} fixes have a time before the fix above them (gpsd reported them out of time order): kept in file order"
        ));
    }
    if !classes.is_empty() {
        let parts: Vec<String> = classes.iter().map(|(c, k)| format!("{c} ×{k}")).collect();
        src.notes
            .push(format!("other reports, not fixes: {}", parts.join(", ")));
    }
    if no_class > 0 {
        src.notes.push(format!(
            "{no_class} JSON objects without a \"class\": not gpsd reports, skipped"
        ));
    }
    if !src.nmea.is_empty() {
        src.notes.push(format!(
            "{} NMEA sentences between the reports (kept as sentences)",
            src.nmea.len()
        ));
    }
    if comments > 0 {
        src.notes
            .push(format!("{comments} comment lines (#) skipped"));
    }
    src
}

fn bad_row(file: &str, n: u64, why: &str, line: &str) -> DamageEntry {
    let mut d = DamageEntry::new(
        DamageCause::BadRow,
        file,
        format!("{why}: {}", quote(line, 80)),
    );
    d.lines = Some([n, n]);
    d.sentences_lost = Loss::Exact(1);
    d
}

/// Seconds from `a` to `b`.
pub(super) fn seconds_between(a: DateTime<Utc>, b: DateTime<Utc>) -> f64 {
    let d = b - a;
    match d.num_nanoseconds() {
        Some(ns) => ns as f64 * 1e-9,
        None => d.num_milliseconds() as f64 * 1e-3,
    }
}

/// Give each damage entry the source times of the fixes on either side of
/// it (`places[i]` is where fix `i` is, in the unit of the entries'
/// `lines` or `bytes`).
pub(super) fn place_damage_in_time(damage: &mut [DamageEntry], fixes: &[Fix], places: &[u64]) {
    for d in damage {
        // lines are inclusive, bytes end before `b`
        let Some([a, b]) = d
            .lines
            .or(d.bytes.map(|[a, b]| [a, b.saturating_sub(1).max(a)]))
        else {
            continue;
        };
        let before = places.iter().rposition(|&p| p < a).map(|i| fixes[i].t_s);
        let after = places.iter().position(|&p| p > b).map(|i| fixes[i].t_s);
        d.t_s = match (before, after) {
            (Some(x), Some(y)) => Some([x.min(y), x.max(y)]),
            (Some(x), None) | (None, Some(x)) => Some([x, x]),
            (None, None) => None,
        };
    }
}

/// A number field: `Ok(None)` absent or null, `Err` there but not a
/// finite number.
fn num(o: &Map<String, Value>, k: &str) -> Result<Option<f64>, String> {
    match o.get(k) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Number(x)) => match x.as_f64() {
            Some(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(x.to_string()),
        },
        Some(other) => Err(other.to_string()),
    }
}

fn tpv(o: &Map<String, Value>, n: u64) -> Tpv {
    let utc = match o.get("time") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) => match DateTime::parse_from_rfc3339(s) {
            Ok(t) => Some(t.with_timezone(&Utc)),
            Err(_) => return Tpv::Bad("time", s.clone()),
        },
        // protocol 3.1: seconds since the Unix epoch
        Some(Value::Number(x)) => match x.as_f64().and_then(unix_seconds) {
            Some(t) => Some(t),
            None => return Tpv::Bad("time", x.to_string()),
        },
        Some(other) => return Tpv::Bad("time", other.to_string()),
    };
    let lat = match num(o, "lat") {
        Ok(Some(v)) if v.abs() <= 90.0 => Some(v),
        Ok(Some(v)) => return Tpv::Bad("lat", v.to_string()),
        Ok(None) => None,
        Err(s) => return Tpv::Bad("lat", s),
    };
    let lon = match num(o, "lon") {
        Ok(Some(v)) if v.abs() <= 180.0 => Some(v),
        Ok(Some(v)) => return Tpv::Bad("lon", v.to_string()),
        Ok(None) => None,
        Err(s) => return Tpv::Bad("lon", s),
    };
    let (Some(utc), Some(lat), Some(lon)) = (utc, lat, lon) else {
        return Tpv::NoFix;
    };
    // an unreadable optional field is left out rather than losing the fix
    let opt = |k: &str| num(o, k).ok().flatten();
    let (alt_m, from) = match (opt("altMSL"), opt("alt"), opt("altHAE")) {
        (Some(a), _, _) => (Some(a), AltFrom::Msl),
        (None, Some(a), _) => (Some(a), AltFrom::Alt),
        (None, None, Some(a)) => (Some(a), AltFrom::Hae),
        _ => (None, AltFrom::None),
    };
    let mode = o.get("mode").and_then(Value::as_i64);
    Tpv::Fix(
        Box::new(Fix {
            t_s: 0.0,
            utc: Some(utc),
            lat_deg: lat,
            lon_deg: lon,
            alt_m,
            speed_mps: opt("speed"),
            course_deg: opt("track"),
            valid: matches!(mode, Some(2 | 3)),
            position: format!("line {n}"),
        }),
        from,
    )
}

fn unix_seconds(s: f64) -> Option<DateTime<Utc>> {
    if !(0.0..=1e11).contains(&s) {
        return None;
    }
    let whole = s.floor();
    // a double holds epoch seconds to about 0.2 µs: keep microseconds
    let nanos = ((s - whole) * 1e6).round().min(999_999.0) as u32 * 1000;
    DateTime::from_timestamp(whole as i64, nanos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniffs_reports_and_refuses_the_rest() {
        assert!(looks_like_gpsd_json(
            b"\n{\"class\":\"VERSION\",\"release\":\"3.25\"}\n{\"class\":\"TPV\"}"
        ));
        assert!(looks_like_gpsd_json(
            b"{\"class\":\"SKY\",\"satellites\":[{\"PRN\""
        ));
        assert!(!looks_like_gpsd_json(b"$GPRMC,,V,,,,,,,,,,N*53\r\n"));
        assert!(!looks_like_gpsd_json(b"{\"lat\":1}\n"));
        assert!(!looks_like_gpsd_json(b"[1,2]\n"));
        assert!(!looks_like_gpsd_json(b""));
        assert!(!looks_like_gpsd_json(b"\xB5\x62\x01\x07"));
    }

    #[test]
    fn reads_fixes_notes_and_damage() {
        let text = concat!(
            "{\"class\":\"VERSION\",\"release\":\"3.25\"}\n",
            "{\"class\":\"TPV\",\"mode\":1}\n",
            "{\"class\":\"TPV\",\"mode\":3,\"time\":\"2024-01-30T15:31:52.100Z\",\"lat\":48.5,\"lon\":9.25,\"altHAE\":311.2,\"altMSL\":263.6,\"speed\":0.8,\"track\":250.9}\n",
            "this is not json\n",
            "$GPRMC,,V,,,,,,,,,,N*53\n",
            "{\"class\":\"TPV\",\"mode\":2,\"time\":\"2024-01-30T15:31:52.600Z\",\"lat\":48.6,\"lon\":9.3,\"altHAE\":300.0}\n",
            "{\"class\":\"TPV\",\"mode\":1,\"time\":\"2024-01-30T15:31:52.600Z\",\"lat\":48.6,\"lon\":9.3}\n",
            "{\"class\":\"TPV\",\"mode\":3,\"time\":\"yesterday\",\"lat\":48.6,\"lon\":9.3}\n",
            "{\"class\":\"TPV\",\"mode\":3,\"time\":\"2024-01-30T15:3"
        );
        let s = read_gpsd_json(text, "t.jsonl");
        assert_eq!(s.fixes.len(), 3);
        let f = &s.fixes[0];
        assert_eq!(
            (
                f.lat_deg,
                f.lon_deg,
                f.alt_m,
                f.speed_mps,
                f.course_deg,
                f.valid
            ),
            (48.5, 9.25, Some(263.6), Some(0.8), Some(250.9), true)
        );
        assert_eq!(f.position, "line 3");
        assert_eq!(s.start_utc, f.utc);
        assert!((s.fixes[1].t_s - 0.5).abs() < 1e-9);
        assert_eq!(s.fixes[1].alt_m, Some(300.0));
        assert!(!s.fixes[2].valid);
        assert_eq!(s.nmea.len(), 1);
        assert_eq!(s.nmea[0].line, 5);
        let causes: Vec<_> = s.damage.iter().map(|d| (d.cause, d.lines)).collect();
        assert_eq!(
            causes,
            vec![
                (DamageCause::BadRow, Some([4, 4])),
                (DamageCause::BadValue, Some([8, 8])),
                (DamageCause::Truncated, Some([9, 9])),
            ]
        );
        assert_eq!(s.damage[0].t_s, Some([0.0, 0.5]));
        let notes = s.notes.join("\n");
        assert!(
            notes.contains("3 fixes from 5 TPV reports; 1 TPV reports without"),
            "{notes}"
        );
        assert!(
            notes.contains("altMSL (above mean sea level) for 1"),
            "{notes}"
        );
        assert!(notes.contains("altHAE"), "{notes}");
        assert!(notes.contains("1 fixes repeat the time"), "{notes}");
        assert!(notes.contains("VERSION ×1"), "{notes}");
    }

    #[test]
    fn reads_protocol_3_1_numeric_times() {
        let s = read_gpsd_json(
            "{\"class\":\"TPV\",\"mode\":3,\"time\":1253593085.47,\"lat\":38.8,\"lon\":-77.0}\n",
            "t",
        );
        let u = s.fixes[0].utc.unwrap();
        assert_eq!(u.to_rfc3339(), "2009-09-22T04:18:05.470+00:00");
    }
}
