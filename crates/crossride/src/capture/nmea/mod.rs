//! The NMEA layer: GPS sentences as the logger recorded them -> one [`Fix`]
//! per receiver epoch, with every unusable line accounted for.
//!
//! Main types: [`Fix`] (one epoch: RMC + GGA + VTG of the same UTC instant
//! merged), [`NmeaReport`] (fixes, sentence counts by kind, [`DroppedLine`]s
//! with a [`DropReason`], [`GpsGap`]s, date corrections), and
//! [`DecodeOptions`]. Entry points: [`parse_log`] reads a `.nmea` file (stamped
//! or plain) into [`NmeaLine`]s, [`decode`] / [`decode_with`] turn lines into a
//! report, [`decode_capture`] does so for a [`Capture`] with its logger clock
//! as reference; [`distance_m`] sums the distance driven.
//!
//! What real receivers emit and how it is handled (details in `docs/nmea.md`):
//! bad checksums, cut and spliced lines, `$$` prefixes and start-up junk are
//! found in [`sentence::frame`]; proprietary and other sentences are counted
//! and dropped as `unsupported`; lowercase hemispheres are accepted;
//! no-fix placeholders (empty fields, mtk-3301's `8960.000000,N` and
//! `050180`) give no position; dates come from RMC, carried forward over
//! GGA-only epochs and advanced at midnight; a date 1024 weeks in the past
//! (GPS week rollover) is moved forward; epochs going back in time are
//! dropped. Epochs are merged by exact UTC time of day, so 2 Hz and 5 Hz
//! receivers give one fix per epoch.
//!
//! ```
//! use crossride::capture::nmea::{decode, parse_log};
//! let log = "$GPGGA,093012.00,3959.1234,N,03245.6789,E,1,09,0.9,912.3,M,36.1,M,,*6A\n\
//!            $GPRMC,093012.00,A,3959.1234,N,03245.6789,E,16.2,91.3,140621,,,A*5B\n";
//! let report = decode(&parse_log(log, "drive.gps.nmea"));
//! assert_eq!(report.fixes.len(), 1);
//! assert_eq!(report.fixes[0].satellites, Some(9));
//! ```

mod epoch;
pub mod sentence;

use super::{Capture, Defect, DefectKind, NmeaLine};
use chrono::{DateTime, NaiveDate, Utc};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

/// Days in 1024 GPS weeks: the span of the 10-bit week counter.
pub const WEEK_ROLLOVER_DAYS: i64 = 1024 * 7;

/// Why a line did not become part of a fix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// The checksum does not match the sentence (or is not hex).
    BadChecksum,
    /// Cut off before its checksum.
    Truncated,
    /// No sentence in the line (start-up noise, binary, empty address).
    Junk,
    /// A valid sentence of a kind the layer does not use (GSV, GSA, `$P...`).
    Unsupported,
    /// A field that cannot be read (letters in a number, bad time).
    BadField,
    /// An epoch without a usable position (receiver has no fix yet).
    NoFix,
    /// An epoch whose date cannot be known (no RMC date anywhere).
    NoDate,
    /// An epoch earlier than the one before it.
    TimeBackwards,
    /// An epoch whose time is far (> 60 s) from both neighbouring fixes,
    /// which agree with each other: a damaged time or date.
    TimeJump,
    /// A second sentence of the same kind for the same epoch.
    Duplicate,
    /// A VTG with no timed sentence before it to attach to.
    Orphan,
}

impl DropReason {
    /// The reason key used in reports (`bad_checksum`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            DropReason::BadChecksum => "bad_checksum",
            DropReason::Truncated => "truncated",
            DropReason::Junk => "junk",
            DropReason::Unsupported => "unsupported",
            DropReason::BadField => "bad_field",
            DropReason::NoFix => "no_fix",
            DropReason::NoDate => "no_date",
            DropReason::TimeBackwards => "time_backwards",
            DropReason::TimeJump => "time_jump",
            DropReason::Duplicate => "duplicate",
            DropReason::Orphan => "orphan",
        }
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One receiver epoch: the RMC, GGA and VTG of one UTC instant merged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fix {
    /// UTC instant of the fix (RFC 3339 in JSON).
    pub utc: DateTime<Utc>,
    /// Logger stamp of the epoch's first sentence, s (None in a plain log).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_s: Option<f64>,
    /// Latitude, degrees north (RMC's, else GGA's).
    #[serde(rename = "lat")]
    pub lat_deg: f64,
    /// Longitude, degrees east.
    #[serde(rename = "lon")]
    pub lon_deg: f64,
    /// Speed over ground, m/s (RMC, else VTG).
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees true (RMC, else VTG).
    pub course_deg: Option<f64>,
    /// GGA fix quality (0 none, 1 GPS, 2 DGPS, ...); from RMC status when
    /// there is no GGA (A -> 1, D -> 2, V -> 0).
    pub quality: u8,
    /// Satellites in use (GGA).
    pub satellites: Option<u32>,
    /// Horizontal dilution of precision (GGA).
    pub hdop: Option<f64>,
    /// Altitude above mean sea level, m (GGA).
    pub alt_m: Option<f64>,
    /// Whether every sentence of the epoch calls it a fix (RMC status A/D
    /// and mode not N, GGA quality 1..=5).
    pub valid: bool,
}

/// A line that did not become part of a fix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DroppedLine {
    /// Its line number (or message index) from [`NmeaLine::line`].
    pub line: usize,
    /// Why.
    pub reason: DropReason,
    /// The line as recorded.
    pub text: String,
}

/// Missing epochs between two valid fixes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GpsGap {
    /// The last valid fix before the gap.
    pub after_utc: DateTime<Utc>,
    /// The first valid fix after it.
    pub before_utc: DateTime<Utc>,
    /// Their logger stamps, when stamped.
    pub after_t_s: Option<f64>,
    /// Logger stamp of the fix after the gap.
    pub before_t_s: Option<f64>,
    /// Epochs missing at the receiver's own rate.
    pub missing: usize,
}

/// Settings of [`decode_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeOptions {
    /// The logger's idea of UTC (a capture's `logger_start_utc`). When set,
    /// a date is moved by 1024 weeks when that brings it nearer to this
    /// reference (GPS week rollover), and an undated log takes its date.
    pub reference_utc: Option<DateTime<Utc>>,
    /// Without a reference, dates before this day are taken as rolled over
    /// and moved forward by 1024 weeks until they are not.
    pub not_before: NaiveDate,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        DecodeOptions {
            reference_utc: None,
            // No survey predates 2000; a receiver hit by the 2019 rollover
            // reports 1999-08-22 onwards, by the 1999 one 1980 onwards.
            not_before: NaiveDate::from_ymd_opt(2000, 1, 1).unwrap_or_default(),
        }
    }
}

/// Everything [`decode`] found in a list of NMEA lines.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct NmeaReport {
    /// One fix per epoch with a position, in time order.
    pub fixes: Vec<Fix>,
    /// Sentences whose checksum verified, by kind (`RMC`, `GSV`, `PMTK001`).
    pub sentences_by_kind: BTreeMap<String, usize>,
    /// Every line that is not part of a fix, with the reason.
    pub dropped: Vec<DroppedLine>,
    /// Missing epochs between valid fixes.
    pub gaps: Vec<GpsGap>,
    /// How often each correction was applied: `week_rollover`,
    /// `stale_date`, `date_carried`, `midnight`, `date_backfilled`,
    /// `salvaged` (a sentence found after junk in its line), `hand_parsed`
    /// (the `nmea` crate refused a valid variant).
    pub corrections: BTreeMap<String, usize>,
    /// Lines read.
    pub lines: usize,
}

impl NmeaReport {
    /// Dropped lines counted by reason.
    pub fn dropped_by_reason(&self) -> BTreeMap<DropReason, usize> {
        let mut m = BTreeMap::new();
        for d in &self.dropped {
            *m.entry(d.reason).or_insert(0) += 1;
        }
        m
    }

    /// Number of dropped lines with this reason.
    pub fn dropped_count(&self, reason: DropReason) -> usize {
        self.dropped.iter().filter(|d| d.reason == reason).count()
    }

    /// Number of fixes with `valid` set.
    pub fn valid_fixes(&self) -> usize {
        self.fixes.iter().filter(|f| f.valid).count()
    }

    /// Total sentences whose checksum verified.
    pub fn sentences(&self) -> usize {
        self.sentences_by_kind.values().sum()
    }

    /// The damaged lines and GPS gaps as capture [`Defect`]s of `file`.
    /// Unsupported sentences and no-fix epochs are not defects.
    pub fn defects(&self, file: &str) -> Vec<Defect> {
        let bad = self
            .dropped
            .iter()
            .filter(|d| !matches!(d.reason, DropReason::Unsupported | DropReason::NoFix));
        let mut out: Vec<Defect> = bad
            .map(|d| Defect {
                file: file.to_string(),
                position: format!("line {}", d.line),
                kind: DefectKind::BadSentence {
                    reason: d.reason.as_str().to_string(),
                },
            })
            .collect();
        out.extend(self.gaps.iter().map(|g| Defect {
            file: file.to_string(),
            position: format!("utc {}", g.after_utc.to_rfc3339()),
            kind: DefectKind::GpsGap {
                from_s: g.after_t_s.unwrap_or(utc_s(&g.after_utc)),
                to_s: g.before_t_s.unwrap_or(utc_s(&g.before_utc)),
            },
        }));
        out
    }
}

/// Seconds since the Unix epoch.
fn utc_s(t: &DateTime<Utc>) -> f64 {
    t.timestamp() as f64 + f64::from(t.timestamp_subsec_nanos()) * 1e-9
}

/// Decode lines with the default [`DecodeOptions`].
pub fn decode(lines: &[NmeaLine]) -> NmeaReport {
    decode_with(lines, &DecodeOptions::default())
}

/// Decode lines into fixes, counting and listing every line dropped.
/// Never fails: damage is reported in [`NmeaReport::dropped`].
pub fn decode_with(lines: &[NmeaLine], opts: &DecodeOptions) -> NmeaReport {
    epoch::decode(lines, opts)
}

/// Decode a capture's GPS lines with its logger clock
/// (`logger_start_utc`) as the reference for the week rollover and for
/// dating a log that has no RMC date.
pub fn decode_capture(cap: &Capture) -> NmeaReport {
    decode_with(&cap.nmea, &capture_options(cap))
}

/// The options a capture's log is decoded with: its logger clock
/// (`logger_start_utc`) as the reference for the week rollover and for
/// dating a log that has no RMC date.
pub fn capture_options(cap: &Capture) -> DecodeOptions {
    let reference_utc = DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .ok()
        .map(|t| t.with_timezone(&Utc));
    DecodeOptions {
        reference_utc,
        ..DecodeOptions::default()
    }
}

/// Mean Earth radius, m (IUGG R1), for [`distance_m`].
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Distance driven, m: the sum of great-circle (haversine) steps between
/// consecutive valid fixes. A sphere is enough here: its error against the
/// WGS84 ellipsoid is below 0.5 %.
pub fn distance_m(fixes: &[Fix]) -> f64 {
    let valid: Vec<&Fix> = fixes.iter().filter(|f| f.valid).collect();
    valid
        .windows(2)
        .map(|w| haversine_m(w[0].lat_deg, w[0].lon_deg, w[1].lat_deg, w[1].lon_deg))
        .sum()
}

/// Great-circle distance between two points, m.
pub fn haversine_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    let (p1, p2) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let dp = p2 - p1;
    let dl = (lon2_deg - lon1_deg).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * EARTH_RADIUS_M * a.sqrt().min(1.0).asin()
}

/// Read a `.nmea` file's text: stamped lines (`<t_s>\t<sentence>`) or a plain
/// log. Blank lines and `#` comment lines (gpsd's test logs have them) are
/// skipped; any other line is kept, junk included, so that [`decode`] can
/// count it. `file` names the source; nothing here can fail, so it is only
/// kept for symmetry with the capture readers.
pub fn parse_log(text: &str, file: &str) -> Vec<NmeaLine> {
    let _ = file;
    text.split('\n')
        .enumerate()
        .filter_map(|(i, raw)| {
            let l = raw.trim_end_matches('\r');
            if l.trim().is_empty() || l.starts_with('#') {
                return None;
            }
            Some(split_stamp(l, i + 1))
        })
        .collect()
}

/// One line, with its logger stamp when it has one.
fn split_stamp(l: &str, line: usize) -> NmeaLine {
    if let Some((stamp, sentence)) = l.split_once('\t') {
        if let Ok(t) = stamp.trim().parse::<f64>() {
            if t.is_finite() {
                return NmeaLine {
                    t_s: Some(t),
                    t_text: Some(stamp.to_string()),
                    sentence: sentence.to_string(),
                    line,
                };
            }
        }
    }
    NmeaLine {
        t_s: None,
        t_text: None,
        sentence: l.to_string(),
        line,
    }
}
