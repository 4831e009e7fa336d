//! u-blox UBX streams (NAV-PVT, HNR-PVT) as GPS fixes.
//!
//! A UBX frame is `0xB5 0x62 class id length(u16 LE) payload ck_a ck_b`,
//! the checksum an 8-bit Fletcher sum over class..payload. Two messages
//! are fixes (layouts from the u-blox M8 interface description, checked
//! against pyubx2's and the `ublox` crate's definitions):
//!
//! - NAV-PVT (`0x01 0x07`, 92 bytes; the 84-byte form of protocol 14 has
//!   the same fields up to the heading of motion and is read too): the
//!   navigation solution, at the navigation rate.
//! - HNR-PVT (`0x28 0x00`, 72 bytes): the high-rate solution of the
//!   dead-reckoning receivers (NEO-M8L/U), up to 30 Hz. When the stream has
//!   any, they are the fixes (their rate is the higher) and the NAV-PVT
//!   solutions are only counted in a note.
//!
//! Of each: UTC from the date and time fields plus `nano` (which may be
//! negative), latitude and longitude (1e-7°), altitude `hMSL` (above mean
//! sea level, mm), ground speed `gSpeed` (mm/s) and course `headMot`
//! (1e-5°). `valid` is a 2D, 3D or GNSS + dead-reckoning fix type with
//! `gnssFixOK` set and the date and time marked valid. `Fix::t_s` is the
//! fix's UTC time since [`Source::start_utc`], the first fix whose date
//! and time are marked valid (the first fix if none is).
//!
//! Everything else in the stream: other UBX messages are counted in a
//! note; NMEA sentences between the frames (`$…*hh` and a line end) go to
//! [`Source::nmea`] with their byte offset as `line`; any other bytes are
//! [`DamageCause::BadRecord`] entries: a frame whose checksum fails is one
//! (one message lost), the noise after it another, adjacent noise bytes
//! coalesced into one entry (messages lost unknown), and reading resumes
//! at the next place where a frame with a good checksum or an NMEA line
//! starts. A frame or line the end of the file cuts is a
//! [`DamageCause::Truncated`] entry. A frame with a good checksum whose
//! payload is not the length its message has, or whose position is off
//! the globe, is a [`DamageCause::BadMessage`].
//!
//! Hand-written, not the `ublox` crate (0.10): its parser is one for a
//! serial port, which drops the bytes it cannot frame without saying
//! where or how many, reports a failed checksum without the frame's
//! offset, and keeps a frame cut at the end waiting for more data, so the
//! damage ledger's byte ranges and the fixes' `byte N` places would have to
//! be rebuilt from its buffer's fill level; it reads NAV-PVT in one
//! protocol version per parser (84 or 92 bytes); and it needs Rust 1.88
//! where this workspace promises 1.85. The two messages read here are fixed
//! layouts of a few fields. Checksums come from prefix sums, so that
//! looking for a frame at every byte of a long run of noise stays linear in
//! the file's size.
use super::gpsd_json::{place_damage_in_time, seconds_between};
use super::{Fix, Source, SourceFormat};
use crate::capture::damage::{quote_bytes, DamageCause, DamageEntry, Loss};
use crate::capture::NmeaLine;
use chrono::{DateTime, NaiveDate, TimeDelta, Utc};
use std::collections::BTreeMap;

const SYNC_1: u8 = 0xB5;
const SYNC_2: u8 = 0x62;
/// Sync, class, id and length.
const HEADER: usize = 6;
/// Header and checksum.
const OVERHEAD: usize = 8;
/// The longest line taken for an NMEA sentence (NMEA 0183 says 82
/// characters; u-blox's PUBX sentences run longer).
const NMEA_MAX: usize = 255;
/// How far into `head` [`looks_like_ubx`] looks for a frame's start.
const SNIFF_STARTS: usize = 8192;

/// Whether `head` (the first bytes of a file) is a UBX stream: a frame
/// with a good checksum starts in its first 8 KiB and ends within `head`.
pub fn looks_like_ubx(head: &[u8]) -> bool {
    let head = &head[..head.len().min(SNIFF_STARTS + OVERHEAD + 65_535)];
    let sums = Fletcher::new(head);
    (0..head.len().min(SNIFF_STARTS)).any(|i| frame_at(head, &sums, i).is_some())
}

/// Fletcher sums of every prefix: the checksum of any stretch in O(1).
struct Fletcher {
    /// `a[k]`: the sum of the first `k` bytes, mod 256.
    a: Vec<u8>,
    /// `b[k]`: the sum of `a[1..=k]`, mod 256.
    b: Vec<u8>,
}

impl Fletcher {
    fn new(bytes: &[u8]) -> Fletcher {
        let mut a = Vec::with_capacity(bytes.len() + 1);
        let mut b = Vec::with_capacity(bytes.len() + 1);
        let (mut x, mut y) = (0u8, 0u8);
        a.push(0);
        b.push(0);
        for &v in bytes {
            x = x.wrapping_add(v);
            y = y.wrapping_add(x);
            a.push(x);
            b.push(y);
        }
        Fletcher { a, b }
    }

    /// `(ck_a, ck_b)` of `bytes[s..e]`.
    fn over(&self, s: usize, e: usize) -> (u8, u8) {
        let ck_a = self.a[e].wrapping_sub(self.a[s]);
        // ck_b sums the running ck_a: over k in s+1..=e, a[k] - a[s]
        let ck_b = self.b[e]
            .wrapping_sub(self.b[s])
            .wrapping_sub(((e - s) as u8).wrapping_mul(self.a[s]));
        (ck_a, ck_b)
    }
}

/// A UBX header at `i`: (class, id, payload length).
fn header_at(bytes: &[u8], i: usize) -> Option<(u8, u8, usize)> {
    let h = bytes.get(i..i + HEADER)?;
    (h[0] == SYNC_1 && h[1] == SYNC_2)
        .then(|| (h[2], h[3], usize::from(u16::from_le_bytes([h[4], h[5]]))))
}

/// A whole frame with a good checksum at `i`: (class, id, its end).
fn frame_at(bytes: &[u8], sums: &Fletcher, i: usize) -> Option<(u8, u8, usize)> {
    let (class, id, len) = header_at(bytes, i)?;
    let end = i + OVERHEAD + len;
    if end > bytes.len() {
        return None;
    }
    let (a, b) = sums.over(i + 2, end - 2);
    (a == bytes[end - 2] && b == bytes[end - 1]).then_some((class, id, end))
}

/// An NMEA line at `i` (`$`, printable ASCII, `*hh`, then CR LF, LF or
/// the end of the file): (the sentence's end, where the next thing starts).
fn nmea_at(bytes: &[u8], i: usize) -> Option<(usize, usize)> {
    if bytes.get(i) != Some(&b'$') {
        return None;
    }
    let limit = bytes.len().min(i + NMEA_MAX);
    let mut j = i + 1;
    let (end, next) = loop {
        if j == bytes.len() {
            break (j, j);
        }
        if j >= limit {
            return None;
        }
        match bytes[j] {
            b'\r' if bytes.get(j + 1) == Some(&b'\n') => break (j, j + 2),
            b'\n' => break (j, j + 1),
            0x20..=0x7E => j += 1,
            _ => return None,
        }
    };
    let s = &bytes[i..end];
    let ok = s.len() >= 6
        && s[s.len() - 3] == b'*'
        && s[s.len() - 2..].iter().all(u8::is_ascii_hexdigit);
    ok.then_some((end, next))
}

/// A position solution, decoded.
struct Pvt {
    utc: Option<DateTime<Utc>>,
    /// Date and time marked valid.
    time_valid: bool,
    /// Fix type 2D, 3D or GNSS + DR, and `gnssFixOK`.
    fix_ok: bool,
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f64,
    speed_mps: f64,
    course_deg: f64,
}

/// Where a solution's fields are in its payload.
struct Layout {
    nano: usize,
    fix_type: usize,
    flags: usize,
    lon: usize,
    lat: usize,
    h_msl: usize,
    g_speed: usize,
    head_mot: usize,
}

/// NAV-PVT (`0x01 0x07`).
const NAV_PVT: Layout = Layout {
    nano: 16,
    fix_type: 20,
    flags: 21,
    lon: 24,
    lat: 28,
    h_msl: 36,
    g_speed: 60,
    head_mot: 64,
};

/// HNR-PVT (`0x28 0x00`).
const HNR_PVT: Layout = Layout {
    nano: 12,
    fix_type: 16,
    flags: 17,
    lon: 20,
    lat: 24,
    h_msl: 32,
    g_speed: 36,
    head_mot: 44,
};

fn i32_at(p: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}

/// Both messages start iTOW u32, year u16, month, day, hour, min, sec,
/// valid u8.
fn pvt(p: &[u8], l: &Layout) -> Pvt {
    let year = u16::from_le_bytes([p[4], p[5]]);
    let (month, day, hour, min, sec, valid) = (p[6], p[7], p[8], p[9], p[10], p[11]);
    let nano = i32_at(p, l.nano);
    let utc = NaiveDate::from_ymd_opt(i32::from(year), u32::from(month), u32::from(day))
        .and_then(|d| d.and_hms_opt(u32::from(hour), u32::from(min), u32::from(sec.min(59))))
        .filter(|_| sec <= 60)
        .map(|t| {
            // a leap second (…:59:60) is read as the next second's start
            let t = t
                + TimeDelta::seconds(i64::from(sec == 60))
                + TimeDelta::nanoseconds(i64::from(nano));
            t.and_utc()
        });
    let fix_type = p[l.fix_type];
    Pvt {
        utc,
        time_valid: valid & 0x03 == 0x03,
        fix_ok: (2..=4).contains(&fix_type) && p[l.flags] & 0x01 != 0,
        lat_deg: f64::from(i32_at(p, l.lat)) / 1e7,
        lon_deg: f64::from(i32_at(p, l.lon)) / 1e7,
        alt_m: f64::from(i32_at(p, l.h_msl)) / 1e3,
        speed_mps: f64::from(i32_at(p, l.g_speed)) / 1e3,
        course_deg: f64::from(i32_at(p, l.head_mot)) / 1e5,
    }
}

/// A solution read, with the offset of its frame.
struct Solution {
    at: usize,
    end: usize,
    pvt: Pvt,
}

/// A name for a message, where it is a common one.
fn message_name(class: u8, id: u8) -> String {
    let class_name = match class {
        0x01 => "NAV",
        0x02 => "RXM",
        0x04 => "INF",
        0x05 => "ACK",
        0x06 => "CFG",
        0x09 => "UPD",
        0x0A => "MON",
        0x0B => "AID",
        0x0D => "TIM",
        0x10 => "ESF",
        0x13 => "MGA",
        0x21 => "LOG",
        0x27 => "SEC",
        0x28 => "HNR",
        _ => return format!("0x{class:02X} 0x{id:02X}"),
    };
    let id_name = match (class, id) {
        (0x01, 0x01) => "POSECEF",
        (0x01, 0x02) => "POSLLH",
        (0x01, 0x03) => "STATUS",
        (0x01, 0x04) => "DOP",
        (0x01, 0x05) => "ATT",
        (0x01, 0x06) => "SOL",
        (0x01, 0x07) => "PVT",
        (0x01, 0x09) => "ODO",
        (0x01, 0x11) => "VELECEF",
        (0x01, 0x12) => "VELNED",
        (0x01, 0x13) => "HPPOSECEF",
        (0x01, 0x14) => "HPPOSLLH",
        (0x01, 0x20) => "TIMEGPS",
        (0x01, 0x21) => "TIMEUTC",
        (0x01, 0x22) => "CLOCK",
        (0x01, 0x23) => "TIMEGLO",
        (0x01, 0x24) => "TIMEBDS",
        (0x01, 0x25) => "TIMEGAL",
        (0x01, 0x26) => "TIMELS",
        (0x01, 0x30) => "SVINFO",
        (0x01, 0x32) => "SBAS",
        (0x01, 0x34) => "ORB",
        (0x01, 0x35) => "SAT",
        (0x01, 0x36) => "COV",
        (0x01, 0x3C) => "RELPOSNED",
        (0x01, 0x3D) => "EELL",
        (0x01, 0x43) => "SIG",
        (0x01, 0x61) => "EOE",
        (0x02, 0x13) => "SFRBX",
        (0x02, 0x15) => "RAWX",
        (0x05, 0x00) => "NAK",
        (0x05, 0x01) => "ACK",
        (0x0A, 0x04) => "VER",
        (0x0A, 0x09) => "HW",
        (0x10, 0x02) => "MEAS",
        (0x10, 0x03) => "RAW",
        (0x10, 0x10) => "STATUS",
        (0x10, 0x14) => "ALG",
        (0x10, 0x15) => "INS",
        (0x28, 0x00) => "PVT",
        (0x28, 0x01) => "ATT",
        (0x28, 0x02) => "INS",
        _ => return format!("{class_name}-0x{id:02X}"),
    };
    format!("{class_name}-{id_name}")
}

/// Read the UBX stream `bytes` (`file` names it in the notes and the
/// damage ledger). Never fails: what cannot be read is in
/// [`Source::damage`].
pub fn read_ubx(bytes: &[u8], file: &str) -> Source {
    let mut src = Source::new(SourceFormat::Ubx, file);
    let sums = Fletcher::new(bytes);
    let mut nav: Vec<Solution> = Vec::new();
    let mut hnr: Vec<Solution> = Vec::new();
    let mut nav_short = 0u64;
    let mut other: BTreeMap<(u8, u8), u64> = BTreeMap::new();
    let mut unread: Option<usize> = None;
    let mut i = 0;
    while i < bytes.len() {
        if let Some((class, id, end)) = frame_at(bytes, &sums, i) {
            if let Some(s) = unread.take() {
                unread_entries(bytes, s, i, false, file, &mut src.damage);
            }
            let p = &bytes[i + HEADER..end - 2];
            let read = match (class, id) {
                (0x01, 0x07) if p.len() == 92 || p.len() == 84 => {
                    nav_short += u64::from(p.len() == 84);
                    nav.push(Solution {
                        at: i,
                        end,
                        pvt: pvt(p, &NAV_PVT),
                    });
                    true
                }
                (0x28, 0x00) if p.len() == 72 => {
                    hnr.push(Solution {
                        at: i,
                        end,
                        pvt: pvt(p, &HNR_PVT),
                    });
                    true
                }
                (0x01, 0x07) | (0x28, 0x00) => false,
                _ => {
                    *other.entry((class, id)).or_default() += 1;
                    true
                }
            };
            if !read {
                let mut d = DamageEntry::new(
                    DamageCause::BadMessage,
                    file,
                    format!(
                        "UBX {} at byte {i} has a {}-byte payload, not {}",
                        message_name(class, id),
                        p.len(),
                        if class == 0x01 { "92 (or 84)" } else { "72" }
                    ),
                );
                d.bytes = Some([i as u64, end as u64]);
                d.sentences_lost = Loss::Exact(1);
                src.damage.push(d);
            }
            i = end;
        } else if let Some((end, next)) = nmea_at(bytes, i) {
            if let Some(s) = unread.take() {
                unread_entries(bytes, s, i, false, file, &mut src.damage);
            }
            src.nmea.push(NmeaLine {
                t_s: None,
                t_text: None,
                sentence: String::from_utf8_lossy(&bytes[i..end]).into_owned(),
                line: i,
            });
            i = next;
        } else {
            unread.get_or_insert(i);
            i += 1;
        }
    }
    if let Some(s) = unread {
        unread_entries(bytes, s, bytes.len(), true, file, &mut src.damage);
    }

    let (n_nav, n_hnr) = (nav.len(), hnr.len());
    let (used, name) = if hnr.is_empty() {
        (nav, "NAV-PVT")
    } else {
        (hnr, "HNR-PVT")
    };
    let (dated, undated): (Vec<Solution>, Vec<Solution>) =
        used.into_iter().partition(|s| s.pvt.utc.is_some());
    let first_valid = dated.iter().position(|s| s.pvt.time_valid);
    src.start_utc = dated.get(first_valid.unwrap_or(0)).and_then(|s| s.pvt.utc);
    let mut places = Vec::with_capacity(dated.len());
    for s in &dated {
        let p = &s.pvt;
        let utc = p.utc.expect("dated");
        let in_range = p.lat_deg.abs() <= 90.0 && p.lon_deg.abs() <= 180.0;
        if !in_range {
            let mut d = DamageEntry::new(
                DamageCause::BadMessage,
                file,
                format!(
                    "UBX {name} at byte {} gives a position off the globe ({:.7}, {:.7})",
                    s.at, p.lat_deg, p.lon_deg
                ),
            );
            d.bytes = Some([s.at as u64, s.end as u64]);
            d.sentences_lost = Loss::Exact(1);
            src.damage.push(d);
            continue;
        }
        src.fixes.push(Fix {
            t_s: src.start_utc.map_or(0.0, |t0| seconds_between(t0, utc)),
            utc: Some(utc),
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m: Some(p.alt_m),
            speed_mps: Some(p.speed_mps),
            course_deg: Some(p.course_deg),
            valid: p.fix_ok && p.time_valid,
            position: format!("byte {}", s.at),
        });
        places.push(s.at as u64);
    }
    src.damage.sort_by_key(|d| d.bytes.map(|[a, _]| a));
    place_damage_in_time(&mut src.damage, &src.fixes, &places);

    // the notes
    src.notes.push(if n_hnr > 0 {
        format!(
            "fixes from HNR-PVT (0x28 0x00, the high-rate solution): {n_hnr} messages; the {n_nav} NAV-PVT solutions (0x01 0x07) are counted, not used"
        )
    } else {
        format!("fixes from NAV-PVT (0x01 0x07): {n_nav} messages (no HNR-PVT in the stream)")
    });
    if !src.fixes.is_empty() {
        src.notes
            .push("altitude is hMSL (above mean sea level)".to_string());
    }
    if nav_short > 0 {
        src.notes.push(format!(
            "{nav_short} NAV-PVT of the 84-byte form (UBX protocol 14)"
        ));
    }
    if !undated.is_empty() {
        src.notes.push(format!(
            "{} {name} solutions whose date fields are no date (month 0, …): not fixes",
            undated.len()
        ));
    }
    let not_valid = src.fixes.iter().filter(|f| !f.valid).count();
    if not_valid > 0 {
        src.notes.push(format!(
            "{not_valid} fixes not vouched for (fix type not 2D, 3D or GNSS + dead reckoning, gnssFixOK clear, or date and time not marked valid): kept as not valid"
        ));
    }
    match first_valid {
        Some(k) if k > 0 => src.notes.push(format!(
            "start_utc is the first fix whose date and time are marked valid (fix {}); the {k} fixes before it have negative t_s",
            k + 1
        )),
        None if !src.fixes.is_empty() => src.notes.push(
            "no fix has its date and time marked valid: start_utc is the first fix's unconfirmed time"
                .to_string(),
        ),
        _ => {}
    }
    if !other.is_empty() {
        let parts: Vec<String> = other
            .iter()
            .map(|(&(c, m), k)| format!("{} ×{k}", message_name(c, m)))
            .collect();
        src.notes.push(format!(
            "other UBX messages, not fixes: {}",
            parts.join(", ")
        ));
    }
    if !src.nmea.is_empty() {
        src.notes.push(format!(
            "{} NMEA sentences between the UBX frames (kept as sentences, `line` their byte offset)",
            src.nmea.len()
        ));
    }
    src
}

/// The damage entries of the unread bytes `s..e` (`at_end`: the file ends
/// at `e`).
fn unread_entries(
    bytes: &[u8],
    mut s: usize,
    e: usize,
    at_end: bool,
    file: &str,
    out: &mut Vec<DamageEntry>,
) {
    // a frame whose checksum fails, whole before `e`
    if let Some((class, id, len)) = header_at(bytes, s) {
        let end = s + OVERHEAD + len;
        if end <= e {
            let mut d = DamageEntry::new(
                DamageCause::BadRecord,
                file,
                format!(
                    "UBX {} frame at byte {s} ({len}-byte payload): bad checksum",
                    message_name(class, id)
                ),
            );
            d.bytes = Some([s as u64, end as u64]);
            d.sentences_lost = Loss::Exact(1);
            out.push(d);
            s = end;
        }
    }
    if s == e {
        return;
    }
    let cut = if at_end { cut_at(bytes, s, e) } else { None };
    let noise_end = cut.as_ref().map_or(e, |(p, _)| *p);
    if noise_end > s {
        let mut d = DamageEntry::new(
            DamageCause::BadRecord,
            file,
            format!(
                "{} bytes that are no UBX frame and no NMEA line: {}",
                noise_end - s,
                quote_bytes(&bytes[s..noise_end])
            ),
        );
        d.bytes = Some([s as u64, noise_end as u64]);
        // noise may have been messages whose sync bytes were hit
        d.sentences_lost = Loss::Unknown;
        out.push(d);
    }
    if let Some((p, what)) = cut {
        let mut d = DamageEntry::new(
            DamageCause::Truncated,
            file,
            format!("the file ends at byte {e}, inside {what}"),
        );
        d.bytes = Some([p as u64, e as u64]);
        d.sentences_lost = Loss::Unknown;
        out.push(d);
    }
}

/// Where in the unread bytes `s..e`, which end the file, a frame or an
/// NMEA line starts that the end cuts, and what it is.
fn cut_at(bytes: &[u8], s: usize, e: usize) -> Option<(usize, String)> {
    (s..e).find_map(|p| {
        let rest = &bytes[p..e];
        if rest[0] == SYNC_1 && (rest.len() == 1 || rest[1] == SYNC_2) {
            return Some(match header_at(bytes, p) {
                Some((class, id, len)) if p + OVERHEAD + len > e => (
                    p,
                    format!(
                        "the UBX {} frame at byte {p}, {} of its {} bytes there",
                        message_name(class, id),
                        e - p,
                        OVERHEAD + len
                    ),
                ),
                Some(_) => return None,
                None => (p, format!("the header of the UBX frame at byte {p}")),
            });
        }
        let line = rest[0] == b'$'
            && rest.len() < NMEA_MAX
            && rest[1..].iter().all(|b| (0x20..=0x7E).contains(b));
        line.then(|| {
            (
                p,
                format!("the NMEA line at byte {p}: {}", quote_bytes(rest)),
            )
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(class: u8, id: u8, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![SYNC_1, SYNC_2, class, id];
        f.extend_from_slice(&(payload.len() as u16).to_le_bytes());
        f.extend_from_slice(payload);
        let (mut a, mut b) = (0u8, 0u8);
        for &x in &f[2..] {
            a = a.wrapping_add(x);
            b = b.wrapping_add(a);
        }
        f.extend([a, b]);
        f
    }

    /// A NAV-PVT payload at `sec` + `nano` of 2024-01-30 15:31.
    fn nav_pvt(sec: u8, nano: i32, lat: i32, lon: i32) -> Vec<u8> {
        let mut p = vec![0u8; 92];
        p[4..6].copy_from_slice(&2024u16.to_le_bytes());
        p[6..12].copy_from_slice(&[1, 30, 15, 31, sec, 0x07]);
        p[16..20].copy_from_slice(&nano.to_le_bytes());
        p[20] = 3;
        p[21] = 0x01;
        p[24..28].copy_from_slice(&lon.to_le_bytes());
        p[28..32].copy_from_slice(&lat.to_le_bytes());
        p[36..40].copy_from_slice(&263_610i32.to_le_bytes());
        p[60..64].copy_from_slice(&832i32.to_le_bytes());
        p[64..68].copy_from_slice(&25_090_908i32.to_le_bytes());
        p
    }

    #[test]
    fn prefix_sums_give_each_stretch_its_fletcher_checksum() {
        let bytes: Vec<u8> = (0..700u32).map(|i| (i * 37 + i * i / 5) as u8).collect();
        let sums = Fletcher::new(&bytes);
        for (s, e) in [(0, 0), (0, 1), (3, 300), (299, 700), (10, 11), (5, 266)] {
            let (mut a, mut b) = (0u8, 0u8);
            for &x in &bytes[s..e] {
                a = a.wrapping_add(x);
                b = b.wrapping_add(a);
            }
            assert_eq!(sums.over(s, e), (a, b), "{s}..{e}");
        }
    }

    #[test]
    fn reads_nav_pvt_nmea_noise_and_a_cut() {
        let mut s = frame(0x01, 0x07, &nav_pvt(52, -422_154, 487_409_646, 93_117_369));
        s.extend(b"$GNGGA,153152.00,4844.45788,N,00918.70421,E,1,12,0.8,263.6,M,46.1,M,,*7A\r\n");
        let noise_at = s.len();
        s.extend([0x00, 0xB5, 0x13, 0xFF]);
        let second = s.len();
        s.extend(frame(0x01, 0x07, &nav_pvt(60, 100_000_000, -1, -2)));
        s.extend(frame(0x0A, 0x04, b"ROM CORE 3.01"));
        let cut_at = s.len();
        s.extend(&frame(0x01, 0x07, &nav_pvt(1, 0, 0, 0))[..50]);
        let src = read_ubx(&s, "t.ubx");
        assert_eq!(src.fixes.len(), 2);
        let f = &src.fixes[0];
        assert_eq!(
            f.utc.unwrap().to_rfc3339(),
            "2024-01-30T15:31:51.999577846+00:00"
        );
        assert_eq!((f.lat_deg, f.lon_deg), (48.7409646, 9.3117369));
        assert_eq!((f.alt_m, f.speed_mps), (Some(263.61), Some(0.832)));
        assert!((f.course_deg.unwrap() - 250.90908).abs() < 1e-9);
        assert!(f.valid);
        assert_eq!(f.position, "byte 0");
        // a leap second is the next second's start
        let g = &src.fixes[1];
        assert_eq!(g.utc.unwrap().to_rfc3339(), "2024-01-30T15:32:00.100+00:00");
        assert_eq!(g.position, format!("byte {second}"));
        assert!((g.t_s - 8.100422154).abs() < 1e-9);
        assert_eq!(src.nmea.len(), 1);
        assert_eq!(src.nmea[0].line, 100);
        assert!(src.nmea[0].sentence.ends_with("*7A"));
        let d: Vec<_> = src.damage.iter().map(|d| (d.cause, d.bytes)).collect();
        assert_eq!(
            d,
            vec![
                (
                    DamageCause::BadRecord,
                    Some([noise_at as u64, second as u64])
                ),
                (
                    DamageCause::Truncated,
                    Some([cut_at as u64, s.len() as u64])
                ),
            ]
        );
        let notes = src.notes.join("\n");
        assert!(notes.contains("MON-VER ×1"), "{notes}");
        assert!(
            notes.contains("fixes from NAV-PVT (0x01 0x07): 2 messages"),
            "{notes}"
        );
    }

    #[test]
    fn a_bad_checksum_is_one_entry_and_one_message() {
        let a = frame(0x01, 0x07, &nav_pvt(52, 0, 1, 1));
        let mut b = frame(0x01, 0x07, &nav_pvt(53, 0, 2, 2));
        b[40] ^= 0x10;
        let c = frame(0x01, 0x07, &nav_pvt(54, 0, 3, 3));
        let s = [a.clone(), b.clone(), c].concat();
        let src = read_ubx(&s, "t.ubx");
        assert_eq!(src.fixes.len(), 2);
        assert_eq!(src.damage.len(), 1);
        let d = &src.damage[0];
        assert_eq!(d.cause, DamageCause::BadRecord);
        assert_eq!(d.bytes, Some([a.len() as u64, (a.len() + b.len()) as u64]));
        assert_eq!(d.sentences_lost, Loss::Exact(1));
        assert_eq!(d.t_s, Some([0.0, 2.0]));
    }

    #[test]
    fn hnr_pvt_is_preferred_and_sniffing_needs_a_good_checksum() {
        let mut h = vec![0u8; 72];
        h[4..6].copy_from_slice(&2024u16.to_le_bytes());
        h[6..12].copy_from_slice(&[1, 30, 15, 31, 52, 0x37]);
        h[12..16].copy_from_slice(&100_000_000i32.to_le_bytes());
        h[16] = 4;
        h[17] = 0x1D;
        h[20..24].copy_from_slice(&93_117_328i32.to_le_bytes());
        h[24..28].copy_from_slice(&487_409_605i32.to_le_bytes());
        h[32..36].copy_from_slice(&263_610i32.to_le_bytes());
        h[36..40].copy_from_slice(&832i32.to_le_bytes());
        h[44..48].copy_from_slice(&25_090_908i32.to_le_bytes());
        let mut s = frame(0x01, 0x07, &nav_pvt(52, 0, 5, 5));
        s.extend(frame(0x28, 0x00, &h));
        assert!(looks_like_ubx(&s));
        let src = read_ubx(&s, "t.ubx");
        assert_eq!(src.fixes.len(), 1);
        let f = &src.fixes[0];
        assert_eq!(
            (f.lat_deg, f.lon_deg, f.valid),
            (48.7409605, 9.3117328, true)
        );
        assert_eq!(f.utc.unwrap().to_rfc3339(), "2024-01-30T15:31:52.100+00:00");
        assert!(src.notes[0].contains("HNR-PVT"), "{:?}", src.notes);
        let mut bad = s.clone();
        bad[10] ^= 1;
        assert!(looks_like_ubx(&bad), "the second frame is still good");
        bad.truncate(100);
        assert!(!looks_like_ubx(&bad));
        assert!(!looks_like_ubx(b"$GPRMC,,V,,,,,,,,,,N*53\r\n"));
    }

    #[test]
    fn a_short_payload_is_a_bad_message_and_no_input_panics() {
        let mut s = frame(0x01, 0x07, &[0u8; 50]);
        s.extend(frame(0x01, 0x07, &nav_pvt(52, 0, 900_000_001, 0)));
        s.extend(b"$GPTXT,01,01,02,ANTSTATUS=OK*3B\r\n");
        s.extend(frame(0x01, 0x07, &nav_pvt(53, 0, 1, 1)));
        let src = read_ubx(&s, "t.ubx");
        let d: Vec<_> = src.damage.iter().map(|d| (d.cause, d.bytes)).collect();
        assert_eq!(
            d,
            vec![
                (DamageCause::BadMessage, Some([0, 58])),
                (DamageCause::BadMessage, Some([58, 158])),
            ]
        );
        assert_eq!(src.fixes.len(), 1);
        // every cut and every flipped bit: ranges in the file, in order
        let check = |b: &[u8]| {
            let r = read_ubx(b, "t");
            let mut last = 0;
            for e in &r.damage {
                let [x, y] = e.bytes.unwrap();
                assert!(x >= last && x < y && y <= b.len() as u64, "{:?}", r.damage);
                last = y;
            }
        };
        for n in 0..=s.len() {
            check(&s[..n]);
        }
        for i in 0..s.len() {
            for bit in [0x01, 0x80] {
                let mut b = s.clone();
                b[i] ^= bit;
                check(&b);
            }
        }
    }
}
