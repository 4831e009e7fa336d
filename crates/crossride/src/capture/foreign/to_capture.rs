//! A foreign [`Source`] as the one [`Capture`] model: the vertical found
//! from gravity, the samples put on a uniform clock, the fixes written as
//! the NMEA sentences a receiver would have sent.
//!
//! Why NMEA: every later stage (the track, the latency, the passes) reads
//! the capture's stamped sentences, and an RMC + GGA pair carries all a
//! fix has (time to the millisecond, position to 1e-9° with seven decimals
//! of minutes, speed, course, altitude). One track builder then serves
//! every source, and `convert` writes a capture any reader of the
//! documented format opens.

use super::{Accel3, Fix, Source};
use crate::capture::damage::DamageEntry;
use crate::capture::model::{
    Block, Capture, ChannelName, Defect, DefectKind, Metadata, NmeaLine, Sensor, G_MPS2,
};
use chrono::{DateTime, Datelike, Timelike, Utc};
use serde::Serialize;

/// Where the device sat, and the clock to put its samples on.
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    /// The accelerometer's place: the floor (sprung mass; a phone in a
    /// holder, an IMU on the body) or the seat surface.
    pub location: ChannelName,
    /// The uniform rate, Hz (default: the source's median rate, rounded).
    pub rate_hz: Option<f64>,
}

impl Default for Mapping {
    fn default() -> Self {
        Mapping {
            location: ChannelName::Floor,
            rate_hz: None,
        }
    }
}

/// Window over which gravity's direction is estimated, s: long against
/// the ride's vertical motion (1–20 Hz), short against the device being
/// moved or the car pitching on a slope.
pub const GRAVITY_WINDOW_S: f64 = 4.0;

/// A device direction this far from its stretch's, held for
/// [`MOVED_FOR_S`], is a device moved in its holder, degrees.
pub const MOVED_DEG: f64 = 5.0;

/// How long a new direction must hold to be a move, not a turn, s.
pub const MOVED_FOR_S: f64 = 20.0;

/// The span given a sensor whose span the source does not state, ±g:
/// nothing is taken as clipped (finite, so the documented metadata can
/// hold it).
pub const UNKNOWN_RANGE_G: f64 = 1000.0;

/// A step longer than this many median steps is a dropout, not jitter.
pub const GAP_STEPS: f64 = 3.0;

/// How a foreign source was mapped, for `info` and the outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Default)]
pub struct Origin {
    /// The source's format (`ros2-mcap`, `phyphox`, ...).
    pub format: String,
    /// The GPS source paired with it, if another file.
    pub gps_file: Option<String>,
    /// The channel the device became.
    pub channel: String,
    /// How the vertical was found.
    pub vertical: Option<Vertical>,
    /// The source's sample clock before resampling.
    pub timing: Option<Timing>,
    /// The Nyquist frequency when it is below Wk's band limit (100 Hz): an a_w
    /// from this capture misses the band above it.
    pub bandwidth_limited_hz: Option<f64>,
    /// Whether the start's UTC time was known (else the sentences are
    /// dated 2000-01-01 and only the capture's own times mean anything).
    pub start_utc_known: bool,
    /// What the reader and the mapping chose and why.
    pub notes: Vec<String>,
}

/// The vertical: gravity's direction in the device's frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Vertical {
    /// Mean specific force over the capture, m/s² (device frame): "up".
    pub mean_mps2: [f64; 3],
    /// The device axis nearest to it (`+y`, `-z`, ...).
    pub nearest_axis: String,
    /// Angle between the two, degrees.
    pub tilt_deg: f64,
    /// Largest angle of a stretch's "up" from the mean: how far the
    /// device was moved in its holder (0 with one stretch).
    pub moved_deg: f64,
    /// Stretches with their own "up".
    pub stretches: usize,
    /// Largest angle of one [`GRAVITY_WINDOW_S`] block's specific force
    /// from the mean (turns and braking tilt it; they are not followed).
    pub largest_block_tilt_deg: f64,
    /// How it was found.
    pub method: String,
}

/// The source's sample clock.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Timing {
    /// Samples read.
    pub samples: usize,
    /// Median step, s.
    pub median_step_s: f64,
    /// Standard deviation of the steps (gaps left out), s.
    pub jitter_std_s: f64,
    /// Largest step that was not a gap, s.
    pub max_step_s: f64,
    /// Steps longer than [`GAP_STEPS`] median steps (dropouts).
    pub gaps: usize,
    /// The uniform rate the samples were put on, Hz.
    pub rate_hz: f64,
    /// How.
    pub method: String,
}

/// `src` as a capture (`file` its source in messages).
pub fn to_capture(src: &Source, map: &Mapping) -> Capture {
    let mut origin = Origin {
        format: src.format.as_str().into(),
        channel: map.location.as_str().into(),
        start_utc_known: src.start_utc.is_some(),
        notes: src.notes.clone(),
        ..Origin::default()
    };
    let start = src.start_utc.unwrap_or_else(|| {
        DateTime::parse_from_rfc3339("2000-01-01T00:00:00Z")
            .unwrap()
            .into()
    });
    let mut cap = Capture {
        source: src.file.clone(),
        format: src.format.as_str().into(),
        meta: Metadata {
            logger_start_utc: start.to_rfc3339_opts(chrono::SecondsFormat::Millis, true),
            ..Metadata::default()
        },
        damage: src.damage.clone(),
        ..Capture::default()
    };
    if let Some(a) = src.accel.as_ref().filter(|a| a.t_s.len() >= 2) {
        let (vertical, up) = vertical(a);
        let (timing, runs) = uniform(&a.t_s, &up, map.rate_hz, GAP_STEPS);
        let rate = timing.rate_hz;
        cap.meta.sample_rate_hz = rate;
        // the bound `awz` and `passes` use: Nyquist below Wk's band limit
        origin.bandwidth_limited_hz = crate::comfort::Weighting::wk().band_limited_hz(rate);
        let sensor = Sensor {
            // the samples are stored in g: 1000 mV/g about 0 V
            axis: "vertical".into(),
            ..Sensor::new(1000.0, 0.0, UNKNOWN_RANGE_G, location_name(map.location))
        };
        match map.location {
            ChannelName::Seat => cap.seat = Some(sensor),
            ChannelName::Floor => cap.floor = Some(sensor),
        }
        for (t0, v) in runs {
            let g: Vec<f64> = v.iter().map(|x| x / G_MPS2).collect();
            let b = match map.location {
                ChannelName::Seat => Block::new(t0, g, Vec::new()),
                ChannelName::Floor => Block::new(t0, Vec::new(), g),
            };
            push_run(&mut cap, &src.file, b, rate);
        }
        origin.vertical = Some(vertical);
        origin.timing = Some(timing);
    } else {
        origin
            .notes
            .push("no accelerometer samples: a GPS-only source".into());
    }
    let (fixes, repeated) = one_per_epoch(&src.fixes);
    if repeated > 0 {
        origin.notes.push(format!(
            "{repeated} fixes repeat an epoch already reported: the last report of each epoch kept"
        ));
    }
    cap.nmea = fixes_to_nmea(&fixes, &start, 0.0);
    cap.nmea.extend(src.nmea.iter().cloned());
    cap.origin = Some(origin);
    cap
}

/// The fixes with one per UTC epoch, in time order: gpsd reports an
/// epoch again (even after a later one) as more of its sentences arrive,
/// the last report the most complete. Fixes with no UTC time follow in
/// their order.
fn one_per_epoch(fixes: &[Fix]) -> (Vec<Fix>, usize) {
    let mut by_time: std::collections::BTreeMap<DateTime<Utc>, Fix> = Default::default();
    let mut untimed = Vec::new();
    let mut repeated = 0;
    for f in fixes {
        match f.utc {
            Some(u) => repeated += usize::from(by_time.insert(u, f.clone()).is_some()),
            None => untimed.push(f.clone()),
        }
    }
    let mut out: Vec<Fix> = by_time.into_values().collect();
    out.extend(untimed);
    (out, repeated)
}

/// Append the run `b` (at `rate_hz`) to `cap`'s blocks; the gap from the
/// block before it is a dropout, listed as a logger's is.
pub(super) fn push_run(cap: &mut Capture, file: &str, b: Block, rate_hz: f64) {
    if let Some(last) = cap.blocks.last() {
        let end = last.t0_s + (last.len() as f64 - 1.0) / rate_hz;
        cap.defects.push(Defect {
            file: file.to_string(),
            position: format!("t_s {end:.3}"),
            kind: DefectKind::Dropout {
                from_s: end,
                to_s: b.t0_s,
                missing: ((b.t0_s - end) * rate_hz).round().max(1.0) as u64 - 1,
            },
        });
    }
    cap.blocks.push(b);
}

fn location_name(ch: ChannelName) -> &'static str {
    match ch {
        ChannelName::Seat => "seat_surface",
        ChannelName::Floor => "floor",
    }
}

/// Pair `cap` with the fixes of a GPS-only source `gps`: its sentences
/// replace the capture's, stamped at their UTC time on the capture's
/// clock (`logger_start_utc` is `t_s = 0`).
pub fn pair_gps(cap: &mut Capture, gps: &Source) {
    let start: DateTime<Utc> = DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .map(Into::into)
        .unwrap_or_default();
    let mut fixes = gps.fixes.clone();
    let mut dropped = 0;
    fixes.retain(|f| {
        let keep = f.utc.is_some();
        dropped += usize::from(!keep);
        keep
    });
    for f in &mut fixes {
        if let Some(u) = f.utc {
            f.t_s = (u - start).num_nanoseconds().unwrap_or(0) as f64 * 1e-9;
        }
    }
    let (fixes, repeated) = one_per_epoch(&fixes);
    cap.nmea = fixes_to_nmea(&fixes, &start, 0.0);
    let mut nmea: Vec<NmeaLine> = gps.nmea.clone();
    for l in &mut nmea {
        l.t_s = None;
    }
    cap.nmea.extend(nmea);
    cap.damage
        .extend(gps.damage.iter().cloned().map(|mut d: DamageEntry| {
            d.t_s = None;
            d
        }));
    let o = cap.origin.get_or_insert_with(Origin::default);
    o.gps_file = Some(gps.file.clone());
    o.notes.extend(gps.notes.iter().cloned());
    if repeated > 0 {
        o.notes.push(format!(
            "{repeated} fixes repeat an epoch already reported: the last report of each epoch kept"
        ));
    }
    if dropped > 0 {
        o.notes.push(format!(
            "{dropped} fixes without a UTC time could not be paired"
        ));
    }
}

/// The vertical acceleration of `a`: each sample projected on the
/// device's "up", the mean specific force over a stretch in which the
/// device sat still in the car. The car's own vertical is wanted (ISO
/// 2631-1's z is the body's axis), so a short tilt of the specific force
/// (a turn's centripetal pull, braking) must not move it: a new stretch
/// begins only where the direction over [`GRAVITY_WINDOW_S`] blocks stays
/// more than [`MOVED_DEG`] away for [`MOVED_FOR_S`] (the device turned in
/// its holder). A gyroscope would place the turn itself; the mounts these
/// sources come from move seldom, if at all.
fn vertical(a: &Accel3) -> (Vertical, Vec<f64>) {
    let n = a.xyz_mps2.len();
    let unit = |v: [f64; 3]| {
        let m = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if m > 0.0 {
            v.map(|x| x / m)
        } else {
            [0.0, 0.0, 1.0]
        }
    };
    let angle = |p: [f64; 3], q: [f64; 3]| {
        (p[0] * q[0] + p[1] * q[1] + p[2] * q[2])
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let mean_of = |r: std::ops::Range<usize>| {
        let c = r.len().max(1) as f64;
        let mut m = [0.0; 3];
        for v in &a.xyz_mps2[r] {
            for k in 0..3 {
                m[k] += v[k] / c;
            }
        }
        m
    };
    // blocks of GRAVITY_WINDOW_S and their directions
    let t0 = a.t_s[0];
    let mut blocks: Vec<std::ops::Range<usize>> = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || a.t_s[i] - t0 >= (blocks.len() + 1) as f64 * GRAVITY_WINDOW_S {
            blocks.push(start..i);
            start = i;
        }
    }
    let dirs: Vec<[f64; 3]> = blocks.iter().map(|r| unit(mean_of(r.clone()))).collect();
    let with_gyro = a.gyro_radps.len() == n;
    let (mut cuts, refs) = if with_gyro {
        gyro_cuts(a, &blocks, &dirs)
    } else {
        let sustain = (MOVED_FOR_S / GRAVITY_WINDOW_S).ceil() as usize;
        // stretches: a new one where the next `sustain` blocks all sit more
        // than MOVED_DEG from the current stretch's first direction
        // (the new stretch's reference is where the device settled: the run's
        // last block, not a block the move falls inside)
        let mut cuts = vec![0usize];
        let mut refs = vec![dirs[0]];
        let mut b = 1;
        while b < dirs.len() {
            let end = (b + sustain).min(dirs.len());
            let here = refs[refs.len() - 1];
            if end - b == sustain && (b..end).all(|k| angle(dirs[k], here) > MOVED_DEG) {
                cuts.push(b);
                refs.push(dirs[end - 1]);
                b = end;
            } else {
                b += 1;
            }
        }
        (cuts, refs)
    };
    cuts.push(dirs.len());
    let mut up = Vec::with_capacity(n);
    let mut stretch_dirs = Vec::new();
    for (w, reference) in cuts.windows(2).zip(&refs) {
        let r = blocks[w[0]].start..blocks[w[1] - 1].end;
        // its "up" from the blocks near its reference: a turn's blocks
        // would tilt the mean by their share of the stretch
        let mut sum = [0.0; 3];
        for k in w[0]..w[1] {
            if angle(dirs[k], *reference) <= MOVED_DEG {
                for v in &a.xyz_mps2[blocks[k].clone()] {
                    for c in 0..3 {
                        sum[c] += v[c];
                    }
                }
            }
        }
        let g = if sum == [0.0; 3] {
            unit(mean_of(r.clone()))
        } else {
            unit(sum)
        };
        stretch_dirs.push(g);
        for v in &a.xyz_mps2[r] {
            up.push(v[0] * g[0] + v[1] * g[1] + v[2] * g[2]);
        }
    }
    let mean = mean_of(0..n);
    let um = unit(mean);
    let moved = stretch_dirs
        .iter()
        .map(|d| angle(*d, um))
        .fold(0.0, f64::max);
    let turned = dirs.iter().map(|d| angle(*d, um)).fold(0.0, f64::max);
    let (k, _) = um.iter().enumerate().fold(
        (0, 0.0),
        |b, (k, v)| if v.abs() > b.1 { (k, v.abs()) } else { b },
    );
    let sign = if um[k] >= 0.0 { "+" } else { "-" };
    let vert = Vertical {
        mean_mps2: mean,
        nearest_axis: format!("{sign}{}", ["x", "y", "z"][k]),
        tilt_deg: um[k].abs().clamp(0.0, 1.0).acos().to_degrees(),
        moved_deg: moved,
        stretches: stretch_dirs.len(),
        largest_block_tilt_deg: turned,
        method: if with_gyro {
            format!(
                "each sample projected on the mean specific force of its stretch; a new stretch where the gyroscope turned the device over {MOVED_DEG}° about a horizontal axis within {GRAVITY_WINDOW_S} s"
            )
        } else {
            format!(
                "each sample projected on the mean specific force of its stretch; a new stretch where the {GRAVITY_WINDOW_S} s direction stays over {MOVED_DEG}° off for {MOVED_FOR_S} s"
            )
        },
    };
    (vert, up)
}

/// The stretches of [`vertical`] from a gyroscope: a new one begins at the
/// block in which (or over which and the next) the device turned by more
/// than [`MOVED_DEG`] about a horizontal axis, its reference the first
/// block after the turn. The rotation about "up" (a car's curve, however
/// long) leaves "up" where it is and is not counted; the ride's shaking
/// integrates to little over a block. Block indices of the cuts, and
/// each stretch's reference direction.
fn gyro_cuts(
    a: &Accel3,
    blocks: &[std::ops::Range<usize>],
    dirs: &[[f64; 3]],
) -> (Vec<usize>, Vec<[f64; 3]>) {
    let horizontal = |w: [f64; 3], u: [f64; 3]| {
        let along = w[0] * u[0] + w[1] * u[1] + w[2] * u[2];
        [
            w[0] - along * u[0],
            w[1] - along * u[1],
            w[2] - along * u[2],
        ]
    };
    // Block b's rotation about axes horizontal for `u` (rad). `u` is the
    // stretch's "up", not the block's specific force, which a curve's pull
    // tilts (the yaw would then seem to have a horizontal part). No bias is
    // taken out: the capture's mean rate holds the turns' yaw too, and a
    // phone's bias (under 0.01 rad/s) turns less than 5° in two blocks.
    let rot = |b: usize, u: [f64; 3]| {
        let mut v = [0.0; 3];
        for i in blocks[b].clone().filter(|&i| i > 0) {
            let dt = a.t_s[i] - a.t_s[i - 1];
            let h = horizontal(a.gyro_radps[i], u);
            for k in 0..3 {
                v[k] += h[k] * dt;
            }
        }
        v
    };
    let deg = |v: [f64; 3]| {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            .sqrt()
            .to_degrees()
    };
    let (mut cuts, mut refs) = (vec![0usize], vec![dirs[0]]);
    let mut b = 0;
    while b + 1 < dirs.len() {
        let u = refs[refs.len() - 1];
        let one = rot(b, u);
        let span = if deg(one) > MOVED_DEG {
            1
        } else if b + 2 < dirs.len() && {
            let two = rot(b + 1, u);
            deg([one[0] + two[0], one[1] + two[1], one[2] + two[2]]) > MOVED_DEG
        } {
            2
        } else {
            b += 1;
            continue;
        };
        if b > 0 {
            cuts.push(b);
            refs.push(dirs[b + span]);
        } else {
            refs[0] = dirs[span];
        }
        b += span + 1;
    }
    (cuts, refs)
}

/// `v` at times `t_s` put on a uniform clock by linear interpolation,
/// split at gaps (steps over `gap_steps` median steps): the runs (first time, samples) and the timing found.
/// Linear interpolation is a low-pass (its gain is sinc² of f / rate:
/// −0.9 dB at a quarter of the rate); the rate is the source's own, so
/// nothing is invented above its Nyquist frequency.
pub(super) fn uniform(
    t_s: &[f64],
    v: &[f64],
    rate_hz: Option<f64>,
    gap_steps: f64,
) -> (Timing, Vec<(f64, Vec<f64>)>) {
    let mut steps: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2].max(1e-9);
    let gap = gap_steps * median;
    let gaps = steps.iter().filter(|s| **s > gap).count();
    steps.retain(|s| *s <= gap && *s > 0.0);
    let mean = steps.iter().sum::<f64>() / steps.len().max(1) as f64;
    // the rate from the mean step: a phone's steps can alternate (6 and
    // 14 ms about 10), where the median is one of the two
    let rate = rate_hz.unwrap_or_else(|| (1.0 / mean.max(1e-9)).round().max(1.0));
    let std =
        (steps.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / steps.len().max(1) as f64).sqrt();
    let max = steps.iter().copied().fold(0.0, f64::max);
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=t_s.len() {
        if i == t_s.len() || t_s[i] - t_s[i - 1] > gap {
            let (ts, vs) = (&t_s[start..i], &v[start..i]);
            let t0 = ts[0];
            // (a hair over the product: 0.007 s × 1000 Hz can come out 6.999…)
            let n = ((ts[ts.len() - 1] - t0) * rate + 1e-6).floor() as usize + 1;
            let mut out = Vec::with_capacity(n);
            let mut j = 0;
            for k in 0..n {
                let t = t0 + k as f64 / rate;
                while j + 1 < ts.len() && ts[j + 1] < t {
                    j += 1;
                }
                let x = if j + 1 < ts.len() && ts[j + 1] > ts[j] {
                    let w = ((t - ts[j]) / (ts[j + 1] - ts[j])).clamp(0.0, 1.0);
                    vs[j] + w * (vs[j + 1] - vs[j])
                } else {
                    vs[j]
                };
                out.push(x);
            }
            runs.push((t0, out));
            start = i;
        }
    }
    let timing = Timing {
        samples: t_s.len(),
        median_step_s: median,
        jitter_std_s: std,
        max_step_s: max,
        gaps,
        rate_hz: rate,
        method: "linear interpolation onto t0 + k / rate within each run; no sample across a gap"
            .into(),
    };
    (timing, runs)
}

/// RMC + GGA sentences for `fixes`, stamped at their `t_s` (+ `offset_s`)
/// on the capture's clock; a fix with no UTC time is dated `start` + t_s.
pub fn fixes_to_nmea(fixes: &[Fix], start: &DateTime<Utc>, offset_s: f64) -> Vec<NmeaLine> {
    let mut out = Vec::with_capacity(2 * fixes.len());
    for (i, f) in fixes.iter().enumerate() {
        if !(f.lat_deg.is_finite() && f.lon_deg.is_finite()) {
            continue;
        }
        let utc = f.utc.unwrap_or_else(|| {
            *start + chrono::Duration::nanoseconds((f.t_s * 1e9).round() as i64)
        });
        let t = format!(
            "{:02}{:02}{:02}.{:03}",
            utc.hour(),
            utc.minute(),
            utc.second(),
            utc.timestamp_subsec_millis().min(999)
        );
        let date = format!("{:02}{:02}{:02}", utc.day(), utc.month(), utc.year() % 100);
        let (lat, ns) = dm(f.lat_deg, 2, 'N', 'S');
        let (lon, ew) = dm(f.lon_deg, 3, 'E', 'W');
        let status = if f.valid { 'A' } else { 'V' };
        let kn = f
            .speed_mps
            .map_or(String::new(), |v| format!("{:.3}", v / 0.514_444));
        let course = f.course_deg.map_or(String::new(), |c| format!("{c:.2}"));
        let rmc = format!("GPRMC,{t},{status},{lat},{ns},{lon},{ew},{kn},{course},{date},,,A");
        let quality = if f.valid { 1 } else { 0 };
        let alt = f.alt_m.map_or(String::new(), |a| format!("{a:.3}"));
        let gga = format!("GPGGA,{t},{lat},{ns},{lon},{ew},{quality},,,{alt},M,,M,,");
        let stamp = f.t_s + offset_s;
        for (k, s) in [rmc, gga].into_iter().enumerate() {
            out.push(NmeaLine {
                t_s: Some(stamp),
                t_text: Some(format!("{stamp:.3}")),
                sentence: format!("${s}*{:02X}", checksum(&s)),
                line: 2 * i + k + 1,
            });
        }
    }
    out
}

/// `deg` as NMEA's degrees and minutes (`ddmm.mmmmmmm`, seven decimals of
/// minutes: 1.7e-9°) and its hemisphere.
fn dm(deg: f64, width: usize, pos: char, neg: char) -> (String, char) {
    let a = deg.abs();
    let mut d = a.floor();
    let mut m = (a - d) * 60.0;
    if (m * 1e7).round() >= 60.0 * 1e7 {
        d += 1.0;
        m = 0.0;
    }
    (
        format!("{:0width$}{:010.7}", d as u64, m),
        if deg < 0.0 { neg } else { pos },
    )
}

fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |a, b| a ^ b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::foreign::SourceFormat;

    #[test]
    fn a_gyroscope_tells_a_long_curve_from_a_device_turned_in_its_holder() {
        // 160 s at 100 Hz: the device tilted 20°, a 5 Hz ride along the
        // world's vertical, a 40 s curve (3 m/s² sideways, the car yawing
        // about the vertical) from 40 s, and the device turned 25° about
        // its x axis (horizontal) from 100 to 101 s
        use std::f64::consts::PI;
        let (fs, n) = (100.0, 16_000);
        let rot_x = |v: [f64; 3], deg: f64| {
            let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
            [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]
        };
        let up0 = [0.0, 20f64.to_radians().sin(), 20f64.to_radians().cos()];
        let (mut t, mut xyz, mut gyro, mut truth) = (vec![], vec![], vec![], vec![]);
        for i in 0..n {
            let ts = i as f64 / fs;
            // the world's up in the device frame turns the other way
            let turned = 25.0 * ((ts - 100.0).clamp(0.0, 1.0));
            let up = rot_x(up0, -turned);
            let ride = (2.0 * PI * 5.0 * ts).sin();
            let side = if (40.0..80.0).contains(&ts) { 3.0 } else { 0.0 };
            let yaw = if (40.0..80.0).contains(&ts) { 0.2 } else { 0.0 };
            let turn = if (100.0..101.0).contains(&ts) {
                25f64.to_radians()
            } else {
                0.0
            };
            t.push(ts);
            xyz.push([
                side + (G_MPS2 + ride) * up[0],
                (G_MPS2 + ride) * up[1],
                (G_MPS2 + ride) * up[2],
            ]);
            gyro.push([turn + yaw * up[0], yaw * up[1], yaw * up[2]]);
            truth.push(G_MPS2 + ride);
        }
        let err = |up: &[f64], from_s: f64, to_s: f64| {
            let r = (from_s * fs) as usize..(to_s * fs) as usize;
            r.clone().map(|i| (up[i] - truth[i]).abs()).sum::<f64>() / r.len() as f64
        };
        let mut a = Accel3 {
            t_s: t,
            xyz_mps2: xyz,
            gyro_radps: gyro,
            origin: "a".into(),
        };
        let (v, up) = vertical(&a);
        assert_eq!(v.stretches, 2, "{v:?}");
        assert!(v.method.contains("gyroscope"), "{}", v.method);
        // the curve's sideways pull is not "up"; the turned device is
        // followed from the block of its turn (4 s blocks)
        assert!(err(&up, 44.0, 80.0) < 0.01, "{}", err(&up, 44.0, 80.0));
        assert!(err(&up, 104.0, 160.0) < 0.01, "{}", err(&up, 104.0, 160.0));
        // without the gyroscope a 40 s curve looks like a move
        a.gyro_radps.clear();
        let (v, up) = vertical(&a);
        assert!(v.stretches > 2, "{v:?}");
        assert!(err(&up, 44.0, 80.0) > 0.2, "{}", err(&up, 44.0, 80.0));
    }

    #[test]
    fn a_tilted_device_gives_the_vertical_and_names_its_axis() {
        // gravity mostly on +y, tilted 10° towards +z; a 5 Hz vertical
        // ride signal of 1 m/s² along gravity
        let th = 10f64.to_radians();
        let g = [0.0, th.cos(), th.sin()];
        let n = 2000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let ride: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 5.0 * t).sin())
            .collect();
        let a = Accel3 {
            t_s: t.clone(),
            xyz_mps2: ride.iter().map(|r| g.map(|c| c * (G_MPS2 + r))).collect(),
            gyro_radps: Vec::new(),
            origin: "a".into(),
        };
        let (v, up) = vertical(&a);
        assert_eq!(v.nearest_axis, "+y");
        assert!((v.tilt_deg - 10.0).abs() < 0.01, "{}", v.tilt_deg);
        assert_eq!(v.stretches, 1);
        assert!(v.moved_deg < 1e-9);
        for (u, r) in up.iter().zip(&ride) {
            assert!((u - G_MPS2 - r).abs() < 1e-6);
        }
    }

    #[test]
    fn a_turn_is_not_followed_but_a_device_moved_in_its_holder_is() {
        // 100 Hz for 120 s: gravity on +z; from 30 to 36 s a turn adds
        // 2 m/s² on x; from 70 s the device sits turned 20° about y
        let dt = 0.01;
        let mut a = Accel3::default();
        for i in 0..12_000 {
            let t = i as f64 * dt;
            let th: f64 = if t >= 70.0 { 20f64.to_radians() } else { 0.0 };
            let lat = if (30.0..36.0).contains(&t) { 2.0 } else { 0.0 };
            a.t_s.push(t);
            a.xyz_mps2
                .push([G_MPS2 * th.sin() + lat, 0.0, G_MPS2 * th.cos()]);
        }
        let (v, up) = vertical(&a);
        assert_eq!(v.stretches, 2, "{v:?}");
        assert!(v.largest_block_tilt_deg > 10.0);
        // before the move and after it, at rest, the vertical reads g
        for (i, u) in up.iter().enumerate() {
            let t = i as f64 * dt;
            if t < 28.0 || (38.0..68.0).contains(&t) || t > 72.0 {
                assert!((u - G_MPS2).abs() < 1e-6, "t {t}: {u}");
            }
        }
    }

    #[test]
    fn uneven_samples_go_on_a_uniform_clock_and_a_gap_splits_them() {
        // 100 Hz with ±2 ms jitter, a 0.5 s gap after 1 s; a ramp, which
        // linear interpolation reproduces exactly
        let mut t = Vec::new();
        for i in 0..300 {
            let j = if i % 2 == 0 { 0.002 } else { -0.002 };
            let base = i as f64 * 0.01 + if i >= 100 { 0.5 } else { 0.0 };
            t.push(base + j);
        }
        let v: Vec<f64> = t.iter().map(|t| 3.0 * t).collect();
        let (tm, runs) = uniform(&t, &v, None, GAP_STEPS);
        assert_eq!(tm.rate_hz, 100.0);
        assert_eq!(tm.gaps, 1);
        assert_eq!(runs.len(), 2);
        assert!(
            (tm.jitter_std_s - 0.004).abs() < 1e-4,
            "{}",
            tm.jitter_std_s
        );
        for (t0, xs) in &runs {
            for (k, x) in xs.iter().enumerate() {
                let tk = t0 + k as f64 / 100.0;
                assert!((x - 3.0 * tk).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn fixes_become_sentences_the_nmea_layer_reads_back() {
        let start: DateTime<Utc> = DateTime::parse_from_rfc3339("2021-06-14T09:30:00Z")
            .unwrap()
            .into();
        let fix = Fix {
            t_s: 12.25,
            utc: None,
            lat_deg: 47.697_040_53,
            lon_deg: -17.642_693_09,
            alt_m: Some(115.86),
            speed_mps: Some(10.0),
            course_deg: Some(91.5),
            valid: true,
            position: "line 2".into(),
        };
        let lines = fixes_to_nmea(&[fix], &start, 0.0);
        assert_eq!(lines.len(), 2);
        assert!(lines
            .iter()
            .all(|l| crate::capture::info::checksum_ok(&l.sentence)));
        let mut src = Source::new(SourceFormat::Phyphox, "x");
        src.start_utc = Some(start);
        let mut cap = to_capture(&src, &Mapping::default());
        cap.nmea = lines;
        let rep = cap.gps_report();
        let f = &rep.fixes[0];
        assert!((f.lat_deg - 47.697_040_53).abs() < 1e-8, "{}", f.lat_deg);
        assert!((f.lon_deg + 17.642_693_09).abs() < 1e-8, "{}", f.lon_deg);
        assert_eq!(f.t_s, Some(12.25));
        let want = start + chrono::Duration::milliseconds(12_250);
        assert_eq!(f.utc, want);
        assert!((f.speed_mps.unwrap() - 10.0).abs() < 1e-3);
    }
}
