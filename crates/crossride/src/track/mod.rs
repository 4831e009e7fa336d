//! GPS fixes to a track on the logger's sample clock.
//!
//! Main types: [`GpsFix`] (one decoded fix, the input), [`GateConfig`] and
//! [`GateReason`] (which fixes are refused and why), [`LocalFrame`] (WGS84 to
//! a local east/north tangent plane), [`ClockMap`] (UTC to logger time) and
//! [`Track`] (the accepted fixes with distance along the drive, and
//! position/distance/speed at any logger time by cubic Hermite interpolation
//! that uses the measured speeds as derivatives).
//!
//! Timing: a fix carries the logger stamp of its arrival (`t_s`) and its UTC
//! instant. The logger↔UTC offset is the median of `t_s − utc` over all fixes,
//! so a fix's logger time is its UTC instant plus that offset. The offset
//! includes the receiver's output latency; the alignment stage
//! ([`crate::places`]) measures the latency and subtracts it.
//!
//! ```
//! use crossride::track::{GpsFix, GateConfig, Track};
//! use chrono::{TimeZone, Utc};
//! let t0 = Utc.with_ymd_and_hms(2021, 6, 14, 9, 30, 0).unwrap();
//! let fixes: Vec<GpsFix> = (0..10)
//!     .map(|i| GpsFix::new(t0 + chrono::Duration::seconds(i), Some(i as f64 + 0.5),
//!          37.0, 30.0 + i as f64 * 10.0 / 88_000.0, Some(10.0), Some(90.0)))
//!     .collect();
//! let track = Track::build(&fixes, &GateConfig::default(), None).unwrap();
//! let p = track.at(4.0).unwrap();
//! assert!((p.speed_mps - 10.0).abs() < 1e-9);
//! ```

pub mod frame;
mod hermite;

pub use frame::LocalFrame;

use chrono::{DateTime, Utc};
use serde::Serialize;

/// One GPS fix as decoded from NMEA (the fields the track needs).
#[derive(Clone, Debug, PartialEq)]
pub struct GpsFix {
    /// UTC instant of the fix (from the sentence).
    pub utc: DateTime<Utc>,
    /// Logger stamp of the sentence's arrival, s (None for a plain log).
    pub t_s: Option<f64>,
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Speed over ground, m/s.
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees clockwise from north.
    pub course_deg: Option<f64>,
    /// GGA fix quality (0 = no fix).
    pub quality: u8,
    /// Satellites in use.
    pub satellites: Option<u32>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// RMC status `A` (true) or `V`.
    pub valid: bool,
}

impl GpsFix {
    /// A valid quality-1 fix with the given essentials (tests, examples).
    pub fn new(
        utc: DateTime<Utc>,
        t_s: Option<f64>,
        lat_deg: f64,
        lon_deg: f64,
        speed_mps: Option<f64>,
        course_deg: Option<f64>,
    ) -> Self {
        GpsFix {
            utc,
            t_s,
            lat_deg,
            lon_deg,
            speed_mps,
            course_deg,
            quality: 1,
            satellites: Some(8),
            hdop: Some(1.0),
            valid: true,
        }
    }
}

impl From<&crate::capture::nmea::Fix> for GpsFix {
    fn from(f: &crate::capture::nmea::Fix) -> Self {
        GpsFix {
            utc: f.utc,
            t_s: f.t_s,
            lat_deg: f.lat_deg,
            lon_deg: f.lon_deg,
            speed_mps: f.speed_mps,
            course_deg: f.course_deg,
            quality: f.quality,
            satellites: f.satellites,
            hdop: f.hdop,
            valid: f.valid,
        }
    }
}

/// Thresholds of fix gating.
#[derive(Clone, Debug, PartialEq)]
pub struct GateConfig {
    /// Fixes with a larger HDOP are refused.
    pub max_hdop: f64,
    /// Fastest plausible car speed, m/s.
    pub max_speed_mps: f64,
    /// Position error allowed on top of the motion between two fixes, m.
    pub jump_slack_m: f64,
    /// Accepted fixes further apart than this are a GPS gap, s.
    pub gap_s: f64,
}

impl Default for GateConfig {
    fn default() -> Self {
        GateConfig {
            max_hdop: 5.0,
            max_speed_mps: 60.0,
            jump_slack_m: 20.0,
            gap_s: 2.5,
        }
    }
}

/// Why a fix was refused.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum GateReason {
    /// RMC status `V` (receiver says the fix is void).
    NotValid,
    /// GGA quality 0.
    NoFix,
    /// HDOP above the limit.
    HighHdop {
        /// The fix's HDOP.
        hdop: f64,
    },
    /// Latitude or longitude not a number or out of range.
    BadPosition,
    /// UTC time not after the previous accepted fix.
    TimeBackwards {
        /// How far back, s (0 for a repeated time).
        by_s: f64,
    },
    /// A position the car cannot have reached from its neighbours.
    Jump {
        /// Distance from the previous accepted fix, m.
        distance_m: f64,
        /// Time since it, s.
        dt_s: f64,
    },
}

/// A refused fix and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RejectedFix {
    /// Index of the fix in the input slice.
    pub index: usize,
    /// Its UTC time.
    pub utc: DateTime<Utc>,
    /// Why.
    #[serde(flatten)]
    pub reason: GateReason,
}

/// A stretch of logger time with no accepted fix.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gap {
    /// Logger time of the last fix before the gap, s.
    pub from_s: f64,
    /// Logger time of the first fix after it, s.
    pub to_s: f64,
}

/// How UTC maps to the logger clock.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ClockMap {
    /// Reference UTC instant (the first accepted fix), as Unix seconds.
    pub utc_ref_unix_s: f64,
    /// Logger time of the reference instant: logger = (utc − ref) + offset_s.
    pub offset_s: f64,
    /// Whether the offset comes from the fixes' stamps (true) or from the
    /// capture's `logger_start_utc` (false, plain NMEA logs).
    pub from_stamps: bool,
    /// Median absolute deviation of the stamps about the offset, s.
    pub stamp_mad_s: f64,
}

impl ClockMap {
    /// Logger time of a UTC instant.
    pub fn logger_s(&self, utc: &DateTime<Utc>) -> f64 {
        unix_s(utc) - self.utc_ref_unix_s + self.offset_s
    }
}

fn unix_s(utc: &DateTime<Utc>) -> f64 {
    utc.timestamp() as f64 + f64::from(utc.timestamp_subsec_nanos()) * 1e-9
}

/// An accepted fix in the local frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackFix {
    /// Index of the fix in the input slice.
    pub index: usize,
    /// Logger time of the fix's UTC instant (latency not removed), s.
    pub t_s: f64,
    /// East of the frame origin, m.
    pub e_m: f64,
    /// North of the frame origin, m.
    pub n_m: f64,
    /// Distance along the drive since the first fix, m.
    pub s_m: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// East component of the velocity, m/s.
    pub ve_mps: f64,
    /// North component of the velocity, m/s.
    pub vn_mps: f64,
}

/// Position, distance and speed at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    /// East, m.
    pub e_m: f64,
    /// North, m.
    pub n_m: f64,
    /// Distance along the drive, m.
    pub s_m: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
}

/// Why no track could be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrackError {
    /// Fewer than two fixes survive gating.
    #[error("only {accepted} of {total} GPS fixes are usable (need 2)")]
    TooFewFixes {
        /// Accepted fixes.
        accepted: usize,
        /// Input fixes.
        total: usize,
    },
    /// A plain NMEA log (no stamps) and no logger start time to map UTC.
    #[error("the fixes carry no logger stamps and no logger_start_utc was given")]
    NoClock,
}

/// The drive: accepted fixes on the logger clock with distance and speed.
#[derive(Clone, Debug)]
pub struct Track {
    /// Local frame about the first accepted fix.
    pub frame: LocalFrame,
    /// UTC -> logger clock.
    pub clock: ClockMap,
    /// Accepted fixes, in time order.
    pub fixes: Vec<TrackFix>,
    /// Refused fixes with reasons.
    pub rejected: Vec<RejectedFix>,
    /// Gaps between accepted fixes longer than the configured limit.
    pub gaps: Vec<Gap>,
}

impl Track {
    /// Gate the fixes, map them to the logger clock and the local frame and
    /// accumulate distance. `logger_start_utc` is used only when the fixes
    /// have no stamps.
    ///
    /// # Errors
    /// [`TrackError`] when fewer than two fixes survive or no clock exists.
    pub fn build(
        fixes: &[GpsFix],
        cfg: &GateConfig,
        logger_start_utc: Option<DateTime<Utc>>,
    ) -> Result<Track, TrackError> {
        let (kept, rejected) = gate(fixes, cfg);
        if kept.len() < 2 {
            return Err(TrackError::TooFewFixes {
                accepted: kept.len(),
                total: fixes.len(),
            });
        }
        let first = &fixes[kept[0]];
        let frame = LocalFrame::new(first.lat_deg, first.lon_deg);
        let clock = clock_map(fixes, &kept, logger_start_utc)?;
        let track_fixes = local_fixes(fixes, &kept, &frame, &clock);
        let gaps = find_gaps(&track_fixes, cfg.gap_s);
        Ok(Track {
            frame,
            clock,
            fixes: track_fixes,
            rejected,
            gaps,
        })
    }

    /// Logger time span covered by accepted fixes, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.fixes[0].t_s, self.fixes[self.fixes.len() - 1].t_s)
    }

    /// Index `k` of the fix interval `[k, k+1]` holding `t_s`, if inside.
    fn interval(&self, t_s: f64) -> Option<usize> {
        let (a, b) = self.span_s();
        if !(t_s >= a && t_s <= b) {
            return None;
        }
        let k = self.fixes.partition_point(|f| f.t_s <= t_s);
        Some(k.saturating_sub(1).min(self.fixes.len() - 2))
    }

    /// Position, distance and speed at a logger time (None outside the fixes).
    pub fn at(&self, t_s: f64) -> Option<TrackPoint> {
        let k = self.interval(t_s)?;
        let (f0, f1) = (&self.fixes[k], &self.fixes[k + 1]);
        let h = f1.t_s - f0.t_s;
        let x = (t_s - f0.t_s) / h;
        let (s_m, speed) = hermite::eval(f0.s_m, f0.speed_mps, f1.s_m, f1.speed_mps, h, x);
        let (e_m, _) = hermite::eval(f0.e_m, f0.ve_mps, f1.e_m, f1.ve_mps, h, x);
        let (n_m, _) = hermite::eval(f0.n_m, f0.vn_mps, f1.n_m, f1.vn_mps, h, x);
        Some(TrackPoint {
            e_m,
            n_m,
            s_m,
            speed_mps: speed.max(0.0),
        })
    }

    /// Distance and speed on a regular clock `t0_s + i / rate_hz`, `n`
    /// samples; NaN outside the fixes.
    pub fn distance_on_clock(&self, t0_s: f64, rate_hz: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut s = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        for i in 0..n {
            match self.at(t0_s + i as f64 / rate_hz) {
                Some(p) => {
                    s.push(p.s_m);
                    v.push(p.speed_mps);
                }
                None => {
                    s.push(f64::NAN);
                    v.push(f64::NAN);
                }
            }
        }
        (s, v)
    }

    /// Earliest logger time at which the drive has covered `s_m`, found on
    /// the interpolated distance (None outside the fixes).
    pub fn time_at_distance(&self, s_m: f64) -> Option<f64> {
        let last = self.fixes.last()?;
        if !(s_m >= self.fixes[0].s_m && s_m <= last.s_m) {
            return None;
        }
        let k = self.fixes.partition_point(|f| f.s_m < s_m).max(1) - 1;
        let (f0, f1) = (&self.fixes[k], &self.fixes[k + 1]);
        let h = f1.t_s - f0.t_s;
        // Bisection: the Hermite distance is monotone when both speeds are
        // non-negative and consistent with the step, nearly so otherwise.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            let (s, _) = hermite::eval(f0.s_m, f0.speed_mps, f1.s_m, f1.speed_mps, h, mid);
            if s < s_m {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(f0.t_s + 0.5 * (lo + hi) * h)
    }

    /// Whether a gap overlaps the logger-time interval `[a, b]`.
    pub fn gap_over(&self, a_s: f64, b_s: f64) -> bool {
        self.gaps.iter().any(|g| g.from_s < b_s && g.to_s > a_s)
    }
}

fn basic_reason(f: &GpsFix, cfg: &GateConfig) -> Option<GateReason> {
    if !f.valid {
        return Some(GateReason::NotValid);
    }
    if f.quality == 0 {
        return Some(GateReason::NoFix);
    }
    if let Some(h) = f.hdop {
        if h.is_nan() || h > cfg.max_hdop {
            return Some(GateReason::HighHdop { hdop: h });
        }
    }
    let ok = f.lat_deg.is_finite()
        && f.lon_deg.is_finite()
        && f.lat_deg.abs() <= 90.0
        && f.lon_deg.abs() <= 180.0;
    (!ok).then_some(GateReason::BadPosition)
}

/// Whether `b` is reachable from `a`: within the fastest car plus slack,
/// and, when both speeds are known, near the distance they imply.
fn reachable(a: &GpsFix, b: &GpsFix, cfg: &GateConfig) -> (bool, f64, f64) {
    let dt = unix_s(&b.utc) - unix_s(&a.utc);
    let d = frame::haversine_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg);
    let mut ok = d <= cfg.max_speed_mps * dt + cfg.jump_slack_m;
    if let (Some(va), Some(vb)) = (a.speed_mps, b.speed_mps) {
        // 5 m/s² of unreported acceleration over dt, plus position error.
        let expect = 0.5 * (va + vb) * dt;
        ok &= (d - expect).abs() <= cfg.jump_slack_m + 2.5 * dt * dt;
    }
    (ok, d, dt)
}

/// Gate fixes: indices kept, and the refused ones with reasons.
fn gate(fixes: &[GpsFix], cfg: &GateConfig) -> (Vec<usize>, Vec<RejectedFix>) {
    let mut kept: Vec<usize> = Vec::new();
    let mut rejected = Vec::new();
    let mut refuse = |i: usize, reason| {
        rejected.push(RejectedFix {
            index: i,
            utc: fixes[i].utc,
            reason,
        })
    };
    let candidates: Vec<usize> = (0..fixes.len())
        .filter(|&i| match basic_reason(&fixes[i], cfg) {
            Some(r) => {
                refuse(i, r);
                false
            }
            None => true,
        })
        .collect();
    let mut jumps_in_row = 0;
    for (ci, &i) in candidates.iter().enumerate() {
        let Some(&last) = kept.last() else {
            kept.push(i);
            continue;
        };
        let by_s = unix_s(&fixes[last].utc) - unix_s(&fixes[i].utc);
        if by_s >= 0.0 {
            refuse(i, GateReason::TimeBackwards { by_s });
            continue;
        }
        let (ok_prev, d, dt) = reachable(&fixes[last], &fixes[i], cfg);
        // A spike disagrees with both neighbours; after three refusals in a
        // row the earlier fix is the odd one, so start afresh.
        let ok_next = candidates
            .get(ci + 1)
            .map(|&j| {
                unix_s(&fixes[j].utc) > unix_s(&fixes[i].utc)
                    && reachable(&fixes[i], &fixes[j], cfg).0
            })
            .unwrap_or(false);
        if ok_prev || (jumps_in_row >= 3 && ok_next) {
            kept.push(i);
            jumps_in_row = 0;
        } else {
            jumps_in_row += 1;
            refuse(
                i,
                GateReason::Jump {
                    distance_m: d,
                    dt_s: dt,
                },
            );
        }
    }
    rejected.sort_by_key(|r| r.index);
    (kept, rejected)
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

fn clock_map(
    fixes: &[GpsFix],
    kept: &[usize],
    logger_start_utc: Option<DateTime<Utc>>,
) -> Result<ClockMap, TrackError> {
    let utc_ref = unix_s(&fixes[kept[0]].utc);
    // All fixes with a stamp count, refused ones too: the stamp is the
    // arrival time whatever the fix's quality.
    let d: Vec<f64> = fixes
        .iter()
        .filter_map(|f| f.t_s.map(|t| t - (unix_s(&f.utc) - utc_ref)))
        .filter(|x| x.is_finite())
        .collect();
    if !d.is_empty() {
        let offset_s = median(d.clone());
        let mad = median(d.iter().map(|x| (x - offset_s).abs()).collect());
        return Ok(ClockMap {
            utc_ref_unix_s: utc_ref,
            offset_s,
            from_stamps: true,
            stamp_mad_s: mad,
        });
    }
    let start = logger_start_utc.ok_or(TrackError::NoClock)?;
    Ok(ClockMap {
        utc_ref_unix_s: utc_ref,
        offset_s: utc_ref - unix_s(&start),
        from_stamps: false,
        stamp_mad_s: 0.0,
    })
}

fn local_fixes(
    fixes: &[GpsFix],
    kept: &[usize],
    frame: &LocalFrame,
    clock: &ClockMap,
) -> Vec<TrackFix> {
    let mut out: Vec<TrackFix> = Vec::with_capacity(kept.len());
    for &i in kept {
        let f = &fixes[i];
        let (e, n) = frame.to_en(f.lat_deg, f.lon_deg);
        out.push(TrackFix {
            index: i,
            t_s: clock.logger_s(&f.utc),
            e_m: e,
            n_m: n,
            s_m: 0.0,
            speed_mps: f.speed_mps.unwrap_or(f64::NAN),
            ve_mps: f64::NAN,
            vn_mps: f64::NAN,
        });
    }
    fill_speeds(&mut out, fixes);
    accumulate_distance(&mut out);
    out
}

/// Speeds missing from the sentences come from the neighbouring positions;
/// the velocity direction from the course, else from the positions.
fn fill_speeds(out: &mut [TrackFix], fixes: &[GpsFix]) {
    let n = out.len();
    for k in 0..n {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let (de, dn) = (out[b].e_m - out[a].e_m, out[b].n_m - out[a].n_m);
        let dt = out[b].t_s - out[a].t_s;
        if !out[k].speed_mps.is_finite() {
            out[k].speed_mps = if dt > 0.0 { de.hypot(dn) / dt } else { 0.0 };
        }
        let course = fixes[out[k].index]
            .course_deg
            .filter(|c| c.is_finite())
            .map(f64::to_radians)
            .unwrap_or_else(|| de.atan2(dn));
        out[k].ve_mps = out[k].speed_mps * course.sin();
        out[k].vn_mps = out[k].speed_mps * course.cos();
    }
}

/// Distance along the drive: the integral of the measured speed (the
/// trapezoid is exact for the Hermite interpolant's mean slope), which
/// unlike chord sums does not grow with position noise while standing.
fn accumulate_distance(out: &mut [TrackFix]) {
    for k in 1..out.len() {
        let dt = out[k].t_s - out[k - 1].t_s;
        let step = 0.5 * (out[k].speed_mps + out[k - 1].speed_mps) * dt;
        out[k].s_m = out[k - 1].s_m + step;
    }
}

fn find_gaps(fixes: &[TrackFix], gap_s: f64) -> Vec<Gap> {
    fixes
        .windows(2)
        .filter(|w| w[1].t_s - w[0].t_s > gap_s)
        .map(|w| Gap {
            from_s: w[0].t_s,
            to_s: w[1].t_s,
        })
        .collect()
}

#[cfg(test)]
mod tests;
