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

impl Epoch {
    /// Whether its sentences report a position fix (RMC status A/D with a
    /// position, else GGA quality > 0).
    fn is_fix(&self) -> bool {
        match (&self.rmc, &self.gga) {
            (Some(r), _) => r.active && r.pos.is_some(),
            (None, Some(g)) => g.quality > 0 && g.pos.is_some(),
            (None, None) => false,
        }
    }

    /// Whether the epoch already holds a sentence of this kind.
    fn has(&self, s: &Sentence) -> bool {
        match s {
            Sentence::Rmc(_) => self.rmc.is_some(),
            Sentence::Gga(_) => self.gga.is_some(),
            Sentence::Vtg(_) => self.vtg.is_some(),
        }
    }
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

/// A line's frames, each with its decoding.
type Decoded<'a> = Result<Vec<(sentence::Frame<'a>, Parsed)>, DropReason>;

/// What [`sentence::parse`] gives a frame.
type Parsed = Result<Option<(Sentence, Decoder)>, DropReason>;

/// Frame and parse every line; consecutive sentences with the same time of
/// day form one epoch, a VTG joins the epoch before it.
///
/// Framing and decoding a line needs no other line, so it is done on all
/// cores first (most of the time of a long log, the `nmea` crate's parse);
/// counting and placing into epochs then goes in line order, as before.
fn group(lines: &[NmeaLine], rep: &mut NmeaReport) -> Vec<Epoch> {
    use rayon::prelude::*;
    let decoded: Vec<Decoded<'_>> = lines
        .par_iter()
        .with_min_len(512)
        .map(|l| {
            sentence::frame(&l.sentence).map(|frames| {
                frames
                    .into_iter()
                    .map(|f| {
                        let p = sentence::parse(&f);
                        (f, p)
                    })
                    .collect()
            })
        })
        .collect();
    let mut epochs: Vec<Epoch> = Vec::new();
    for (idx, (l, d)) in lines.iter().zip(decoded).enumerate() {
        let frames = match d {
            Ok(f) => f,
            Err(r) => {
                drop_line(rep, l, r);
                continue;
            }
        };
        // A line with several sentences (glued by the logger) is dropped
        // only when none of them is used, with the first one's reason.
        let outcomes: Vec<Result<(), DropReason>> = frames
            .into_iter()
            .map(|(f, p)| use_frame(&f, p, idx, &mut epochs, rep))
            .collect();
        if !outcomes.iter().any(Result::is_ok) {
            if let Some(Err(r)) = outcomes.first() {
                drop_line(rep, l, *r);
            }
        }
    }
    epochs
}

/// Count one framed sentence (decoded as `parsed`) and place it into an epoch.
fn use_frame(
    f: &sentence::Frame<'_>,
    parsed: Parsed,
    idx: usize,
    epochs: &mut Vec<Epoch>,
    rep: &mut NmeaReport,
) -> Result<(), DropReason> {
    *rep.sentences_by_kind
        .entry(f.kind().to_string())
        .or_insert(0) += 1;
    if f.salvaged {
        note(rep, "salvaged");
    }
    let (s, how) = parsed?.ok_or(DropReason::Unsupported)?;
    if how == Decoder::Hand {
        note(rep, "hand_parsed");
    }
    place(epochs, idx, s)
}

/// Put one sentence into the current epoch or open a new one.
fn place(epochs: &mut Vec<Epoch>, idx: usize, s: Sentence) -> Result<(), DropReason> {
    let tod = match &s {
        Sentence::Rmc(r) => r.time,
        Sentence::Gga(g) => g.time,
        Sentence::Vtg(_) => None,
    };
    let is_vtg = matches!(s, Sentence::Vtg(_));
    // A timeless RMC/GGA (the receiver has nothing yet) still opens an
    // epoch, without time, so that the VTG after it is not put into the
    // epoch before; all its lines end up dropped as `no_fix`.
    let same = epochs
        .last()
        .is_some_and(|e| is_vtg || (e.tod == tod && (tod.is_some() || !e.has(&s))));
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
    if e.has(&s) {
        // The first of the epoch's sentences of a kind is kept.
        return Err(DropReason::Duplicate);
    }
    match s {
        Sentence::Rmc(r) => e.rmc = Some(r),
        Sentence::Gga(g) => e.gga = Some(g),
        Sentence::Vtg(v) => e.vtg = Some(v),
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
        // Only a real fix moves the anchor: the guessed clocks of a
        // receiver without fix (gp-320fw's 2006 dates) must not date the
        // epochs after them.
        if let Some(d) = e.date.filter(|_| e.is_fix()) {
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
            if e.is_fix() {
                next = Some((d, tod));
            }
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
    let jumps = time_jumps(epochs);
    let mut prev: Option<DateTime<Utc>> = None;
    for (i, e) in epochs.iter().enumerate() {
        if jumps.contains(&i) {
            drop_epoch(rep, e, lines, DropReason::TimeJump);
            continue;
        }
        let fix = match to_fix(e, lines) {
            Ok(f) => f,
            Err(r) => {
                drop_epoch(rep, e, lines, r);
                continue;
            }
        };
        if !fix.valid && fix.lat_deg == 0.0 && fix.lon_deg == 0.0 {
            // The no-fix placeholder of SiRF-style receivers: exactly 0°, 0°.
            drop_epoch(rep, e, lines, DropReason::NoFix);
            continue;
        }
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
        if fix.valid {
            // An invalid epoch's clock is often the receiver's guess: it
            // must not make the next good fix look backwards.
            prev = Some(fix.utc);
        }
        rep.fixes.push(fix);
    }
}

/// A jump of more than this from both neighbours, which agree with each
/// other, marks an epoch's time as damaged.
const JUMP_S: f64 = 60.0;

/// Fix epochs whose time is far from both neighbouring fixes while those two
/// are close: a damaged time or date that passed the checksum (1 in 256
/// damaged sentences does). Without this, one RMC dated 2091 would make
/// every later epoch look backwards.
fn time_jumps(epochs: &[Epoch]) -> Vec<usize> {
    let times: Vec<(usize, DateTime<Utc>)> = epochs
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_fix())
        .filter_map(|(i, e)| Some((i, e.date?.and_time(e.tod?).and_utc())))
        .collect();
    let far = |a: DateTime<Utc>, b: DateTime<Utc>| (a - b).as_seconds_f64().abs() > JUMP_S;
    times
        .windows(3)
        .filter(|w| far(w[1].1, w[0].1) && far(w[2].1, w[1].1) && !far(w[2].1, w[0].1))
        .map(|w| w[1].0)
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    fn day(y: i32, m: u32, d: u32) -> NaiveDate {
        NaiveDate::from_ymd_opt(y, m, d).unwrap()
    }

    #[test]
    fn unroll_week_without_reference_uses_not_before() {
        let o = DecodeOptions::default();
        // 1999-08-22 + 7168 days = 2019-04-07 (the 2019 rollover).
        assert_eq!(unroll_week(day(1999, 8, 22), &o), (day(2019, 4, 7), true));
        assert_eq!(
            unroll_week(day(2007, 12, 18), &o),
            (day(2007, 12, 18), false)
        );
        // 1980-01-06 (week 0) needs two steps: 1999-08-22, then 2019-04-07.
        assert_eq!(unroll_week(day(1980, 1, 6), &o), (day(2019, 4, 7), true));
    }

    #[test]
    fn unroll_week_with_reference_takes_the_nearest() {
        // Expected dates from Python: date(2002,3,1) + timedelta(7168).
        let at = |d: NaiveDate| DecodeOptions {
            reference_utc: Some(d.and_hms_opt(12, 0, 0).unwrap().and_utc()),
            ..DecodeOptions::default()
        };
        assert_eq!(
            unroll_week(day(2002, 3, 1), &at(day(2021, 10, 1))).0,
            day(2021, 10, 15)
        );
        assert_eq!(
            unroll_week(day(2002, 3, 1), &at(day(2002, 3, 1))).0,
            day(2002, 3, 1)
        );
    }
}
