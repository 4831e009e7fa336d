//! From sentences to epochs to fixes: merging by UTC time of day, dating,
//! ordering, gaps.

use super::sentence::{self, Decoder, Gga, Rmc, Sentence, Vtg, KNOT_MPS};
use super::{DecodeOptions, DropReason, DroppedLine, Fix, GpsGap, NmeaReport, WEEK_ROLLOVER_DAYS};
use crate::capture::NmeaLine;
use chrono::{DateTime, Duration, NaiveDate, NaiveTime, Timelike, Utc};

/// Half a day: a time of day that falls by more than this has crossed midnight.
const HALF_DAY_S: i64 = 12 * 3600;

/// The first day of GPS time; earlier RMC dates are placeholders.
fn gps_epoch() -> NaiveDate {
    NaiveDate::from_ymd_opt(1980, 1, 6).unwrap_or_default()
}

/// The sentences of one UTC instant.
#[derive(Debug, Default)]
struct Epoch {
    tod: Option<NaiveTime>,
    /// Indices into the input lines.
    lines: Vec<usize>,
    rmc: Option<Rmc>,
    gga: Option<Gga>,
    vtg: Option<Vtg>,
    date: Option<NaiveDate>,
}

pub(super) fn decode(lines: &[NmeaLine], opts: &DecodeOptions) -> NmeaReport {
    let mut rep = NmeaReport {
        lines: lines.len(),
        ..NmeaReport::default()
    };
    let mut epochs = group(lines, &mut rep);
    date_epochs(&mut epochs, opts, &mut rep);
    build_fixes(&epochs, lines, &mut rep);
    rep.gaps = gaps(&rep.fixes);
    rep.dropped.sort_by_key(|d| d.line);
    rep
}

fn note(rep: &mut NmeaReport, what: &str) {
    *rep.corrections.entry(what.to_string()).or_insert(0) += 1;
}

fn drop_line(rep: &mut NmeaReport, l: &NmeaLine, reason: DropReason) {
    rep.dropped.push(DroppedLine {
        line: l.line,
        reason,
        text: l.sentence.clone(),
    });
}

/// Frame and parse every line; consecutive sentences with the same time of
/// day form one epoch, a VTG joins the epoch before it.
fn group(lines: &[NmeaLine], rep: &mut NmeaReport) -> Vec<Epoch> {
    let mut epochs: Vec<Epoch> = Vec::new();
    for (idx, l) in lines.iter().enumerate() {
        let frames = match sentence::frame(&l.sentence) {
            Ok(f) => f,
            Err(r) => {
                drop_line(rep, l, r);
                continue;
            }
        };
        for f in frames {
            *rep.sentences_by_kind
                .entry(f.kind().to_string())
                .or_insert(0) += 1;
            if f.salvaged {
                note(rep, "salvaged");
            }
            match sentence::parse(&f) {
                Ok(None) => drop_line(rep, l, DropReason::Unsupported),
                Err(r) => drop_line(rep, l, r),
                Ok(Some((s, how))) => {
                    if how == Decoder::Hand {
                        note(rep, "hand_parsed");
                    }
                    if let Err(r) = place(&mut epochs, idx, s) {
                        drop_line(rep, l, r);
                    }
                }
            }
        }
    }
    epochs
}

/// Put one sentence into the current epoch or open a new one.
fn place(epochs: &mut Vec<Epoch>, idx: usize, s: Sentence) -> Result<(), DropReason> {
    let tod = match &s {
        Sentence::Rmc(r) => r.time,
        Sentence::Gga(g) => g.time,
        Sentence::Vtg(_) => None,
    };
    let is_vtg = matches!(s, Sentence::Vtg(_));
    if !is_vtg && tod.is_none() {
        // A timeless RMC/GGA is the receiver saying it has nothing yet.
        return Err(DropReason::NoFix);
    }
    let same = epochs.last().is_some_and(|e| is_vtg || e.tod == tod);
    if !same {
        if is_vtg {
            return Err(DropReason::Orphan);
        }
        epochs.push(Epoch {
            tod,
            ..Epoch::default()
        });
    }
    let e = epochs.last_mut().ok_or(DropReason::Orphan)?;
    let taken = match s {
        Sentence::Rmc(r) => e.rmc.replace(r).is_some(),
        Sentence::Gga(g) => e.gga.replace(g).is_some(),
        Sentence::Vtg(v) => e.vtg.replace(v).is_some(),
    };
    if taken {
        return Err(DropReason::Duplicate);
    }
    e.lines.push(idx);
    Ok(())
}

/// Move a date by 1024 weeks while that brings it nearer the reference (or
/// above `not_before` without one). Returns the date and whether it moved.
pub(super) fn unroll_week(d: NaiveDate, opts: &DecodeOptions) -> (NaiveDate, bool) {
    let step = Duration::days(WEEK_ROLLOVER_DAYS);
    let mut out = d;
    for _ in 0..4 {
        let next = out + step;
        let better = match opts.reference_utc {
            Some(r) => (next - r.date_naive()).abs() < (out - r.date_naive()).abs(),
            None => out < opts.not_before,
        };
        if !better {
            break;
        }
        out = next;
    }
    (out, out != d)
}

fn secs(t: NaiveTime) -> i64 {
    i64::from(t.num_seconds_from_midnight())
}

/// Give every epoch a date: RMC's own (unrolled, placeholders ignored, a
/// stale one advanced at midnight), else the previous epoch's (advanced
/// when the time of day wraps), else back-filled from the next dated one,
/// else the reference's.
fn date_epochs(epochs: &mut [Epoch], opts: &DecodeOptions, rep: &mut NmeaReport) {
    // The reference only dates logs with no date at all (in `backfill`).
    let mut last: Option<(NaiveDate, NaiveTime)> = None;
    for e in epochs.iter_mut() {
        let Some(tod) = e.tod else { continue };
        let own = e
            .rmc
            .as_ref()
            .and_then(|r| sentence::rmc_date(&r.date_text));
        let own = own.filter(|d| *d >= gps_epoch()).map(|d| {
            let (d, moved) = unroll_week(d, opts);
            if moved {
                note(rep, "week_rollover");
            }
            d
        });
        let wrapped = last.is_some_and(|(_, t)| secs(tod) + HALF_DAY_S < secs(t));
        e.date = match (own, last) {
            (Some(d), Some((ld, _))) if d == ld && wrapped => {
                note(rep, "stale_date");
                Some(d + Duration::days(1))
            }
            (Some(d), _) => Some(d),
            (None, Some((ld, _))) if wrapped => {
                note(rep, "midnight");
                Some(ld + Duration::days(1))
            }
            (None, Some((ld, _))) => {
                note(rep, "date_carried");
                Some(ld)
            }
            (None, None) => None,
        };
        if let Some(d) = e.date {
            last = Some((d, tod));
        }
    }
    backfill(epochs, opts, rep);
}

/// Date the epochs before the first dated one from the one after them, or
/// from the reference when nothing in the log carries a date.
fn backfill(epochs: &mut [Epoch], opts: &DecodeOptions, rep: &mut NmeaReport) {
    let mut next: Option<(NaiveDate, NaiveTime)> = None;
    for e in epochs.iter_mut().rev() {
        let Some(tod) = e.tod else { continue };
        if let Some(d) = e.date {
            next = Some((d, tod));
            continue;
        }
        let anchor = next.or_else(|| opts.reference_utc.map(|r| (r.date_naive(), r.time())));
        if let Some((d, t)) = anchor {
            let before_midnight = secs(tod) > secs(t) + HALF_DAY_S;
            let day = if before_midnight {
                d - Duration::days(1)
            } else {
                d
            };
            e.date = Some(day);
            note(rep, "date_backfilled");
            next = Some((day, tod));
        }
    }
}

/// One fix per dated epoch with a position, in time order; the lines of the
/// others are dropped with the reason.
fn build_fixes(epochs: &[Epoch], lines: &[NmeaLine], rep: &mut NmeaReport) {
    let mut prev: Option<DateTime<Utc>> = None;
    for e in epochs {
        let fix = match to_fix(e, lines) {
            Ok(f) => f,
            Err(r) => {
                drop_epoch(rep, e, lines, r);
                continue;
            }
        };
        if let Some(p) = prev {
            if fix.utc < p {
                drop_epoch(rep, e, lines, DropReason::TimeBackwards);
                continue;
            }
            if fix.utc == p {
                drop_epoch(rep, e, lines, DropReason::Duplicate);
                continue;
            }
        }
        prev = Some(fix.utc);
        rep.fixes.push(fix);
    }
}

fn drop_epoch(rep: &mut NmeaReport, e: &Epoch, lines: &[NmeaLine], r: DropReason) {
    for &i in &e.lines {
        if let Some(l) = lines.get(i) {
            drop_line(rep, l, r);
        }
    }
}

/// Merge the epoch's sentences into a fix.
fn to_fix(e: &Epoch, lines: &[NmeaLine]) -> Result<Fix, DropReason> {
    let (rmc, gga, vtg) = (e.rmc.as_ref(), e.gga.as_ref(), e.vtg.as_ref());
    let pos = rmc.and_then(|r| r.pos).or_else(|| gga.and_then(|g| g.pos));
    let (lat_deg, lon_deg) = pos.ok_or(DropReason::NoFix)?;
    let tod = e.tod.ok_or(DropReason::NoFix)?;
    let date = e.date.ok_or(DropReason::NoDate)?;
    let utc = date.and_time(tod).and_utc();
    let rmc_ok = rmc.is_none_or(|r| r.active && r.mode != Some('N'));
    let gga_ok = gga.is_none_or(|g| (1..=5).contains(&g.quality));
    let quality = match (gga, rmc) {
        (Some(g), _) => g.quality,
        (None, Some(r)) if r.active => 1,
        _ => 0,
    };
    Ok(Fix {
        utc,
        t_s: e
            .lines
            .first()
            .and_then(|&i| lines.get(i))
            .and_then(|l| l.t_s),
        lat_deg,
        lon_deg,
        speed_mps: rmc
            .and_then(|r| r.speed_kn.map(|k| k * KNOT_MPS))
            .or_else(|| vtg.and_then(|v| v.speed_mps)),
        course_deg: rmc
            .and_then(|r| r.course_deg)
            .or_else(|| vtg.and_then(|v| v.course_deg)),
        quality,
        satellites: gga.and_then(|g| g.satellites),
        hdop: gga.and_then(|g| g.hdop),
        alt_m: gga.and_then(|g| g.alt_m),
        valid: rmc_ok && gga_ok,
    })
}

/// Gaps between valid fixes longer than 1.5 times the receiver's own
/// interval (the median interval of the log).
fn gaps(fixes: &[Fix]) -> Vec<GpsGap> {
    let valid: Vec<&Fix> = fixes.iter().filter(|f| f.valid).collect();
    let mut dts: Vec<f64> = valid
        .windows(2)
        .map(|w| (w[1].utc - w[0].utc).as_seconds_f64())
        .filter(|d| *d > 0.0)
        .collect();
    if dts.is_empty() {
        return Vec::new();
    }
    dts.sort_by(f64::total_cmp);
    let nominal = dts[dts.len() / 2];
    valid
        .windows(2)
        .filter_map(|w| {
            let dt = (w[1].utc - w[0].utc).as_seconds_f64();
            (dt > 1.5 * nominal).then(|| GpsGap {
                after_utc: w[0].utc,
                before_utc: w[1].utc,
                after_t_s: w[0].t_s,
                before_t_s: w[1].t_s,
                missing: ((dt / nominal).round() as usize).saturating_sub(1),
            })
        })
        .collect()
}
