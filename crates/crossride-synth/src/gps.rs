//! The GPS receiver and its serial line: 1 Hz fixes at whole UTC seconds, RMC,
//! GGA and VTG sentences with correct checksums, stamped by the logger when
//! their last byte arrives.
//!
//! [`Receiver`] reports the antenna (on the roof, [`ANTENNA_BEHIND_FRONT_M`]
//! behind the front axle, in the lane centre) with a first-order Gauss–Markov
//! position error (by default σ 1.5 m per axis, τ 30 s: [`Config::wander`])
//! and white speed noise (σ 0.05 m/s).
//! The RMC stamp is the fix instant plus the output latency (± 2 ms jitter); GGA
//! and VTG follow at the serial line's pace (9600 baud, 10 bits per byte).
//! Before the first fix (3–6 s) and during outages the receiver emits its
//! no-fix sentences. Damaged lines (a flipped character or a cut) are an option.

use super::config::{Config, GpsSpeed, Span};
use super::geo::Street;
use super::plan::Trajectory;
use super::scenario::{ANTENNA_BEHIND_FRONT_M, LANE_OFFSET_M};
use crossride::capture::NmeaLine;
use crossride::rng::Stream;

const STREAM_GPS: u64 = 23;
const STREAM_DAMAGE: u64 = 24;
const SPEED_SD_MPS: f64 = 0.05;
const BAUD: f64 = 9600.0;
const JITTER_S: f64 = 0.002;
const MPS_TO_KNOTS: f64 = 3600.0 / 1852.0;

/// XOR checksum of the characters between `$` and `*`.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |a, b| a ^ b)
}

/// `$BODY*CS`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

/// Antenna pose on the street at time `t_s`: along-street x and lateral
/// offset right of +x. Turning round, it moves linearly from one pose to the
/// other (the facing goes from +1 to -1 or back).
pub fn antenna_pose(traj: &Trajectory, t_s: f64) -> (f64, f64) {
    let i = ((t_s * traj.rate_hz).floor().max(0.0) as usize).min(traj.x_m.len() - 1);
    let f = traj.facing[i] as f64;
    (
        traj.x_at(t_s) - f * ANTENNA_BEHIND_FRONT_M,
        f * LANE_OFFSET_M,
    )
}

/// East/north of the antenna at `t_s`.
fn antenna_en(street: &Street, traj: &Trajectory, t_s: f64) -> (f64, f64) {
    let (x, y) = antenna_pose(traj, t_s);
    street.en_offset(x, y)
}

/// What the receiver knows at one fix instant.
#[derive(Clone, Debug)]
pub struct Fix {
    /// Whole UTC seconds since the day's midnight.
    pub utc_s: i64,
    /// The fix instant on the car's clock (logger clock + offset), s.
    pub t_logger_s: f64,
    /// Valid fix?
    pub valid: bool,
    /// Reported lat, lon, degrees.
    pub lat_deg: f64,
    /// Reported longitude, degrees.
    pub lon_deg: f64,
    /// Reported speed, m/s.
    pub speed_mps: f64,
    /// Reported course, degrees.
    pub course_deg: f64,
    /// Altitude, m.
    pub alt_m: f64,
    /// Satellites used.
    pub sats: u32,
    /// HDOP.
    pub hdop: f64,
}

/// The GPS receiver and logger serial line.
pub struct Receiver<'a> {
    /// The street.
    pub street: &'a Street,
    /// The drive.
    pub traj: &'a Trajectory,
    /// UTC (s since midnight) at the car's t = 0.
    pub utc0_s: f64,
    /// The logger clock starts this long after the car's, s.
    pub t_offset_s: f64,
    /// Date `ddmmyy` for RMC.
    pub date_ddmmyy: String,
    /// Output latency, s.
    pub latency_s: f64,
    /// First fix after power-up, logger s.
    pub first_fix_s: f64,
}

fn dm(angle_deg: f64, deg_digits: usize) -> String {
    let a = angle_deg.abs();
    let d = a.floor();
    let mut m = (a - d) * 60.0;
    let mut d = d as i64;
    if (m * 1e5).round() >= 6e6 {
        m = 0.0;
        d += 1;
    }
    format!("{:0w$}{:08.5}", d, m, w = deg_digits)
}

fn hms(utc_s: i64) -> String {
    let s = utc_s.rem_euclid(86_400);
    format!("{:02}{:02}{:02}.00", s / 3600, s / 60 % 60, s % 60)
}

impl Receiver<'_> {
    /// The fixes the receiver computes over the capture.
    pub fn fixes(&self, cfg: &Config) -> Vec<Fix> {
        let mut rng = Stream::new(cfg.seed, STREAM_GPS);
        let dur_s = self.traj.x_m.len() as f64 / self.traj.rate_hz;
        let (sd_m, tau_s) = (cfg.wander.sd_m, cfg.wander.tau_s);
        let phi = (-1.0 / tau_s).exp();
        let kn = sd_m * (1.0 - phi * phi).sqrt();
        let (mut ee, mut en, mut ea) =
            (rng.normal_with(0.0, sd_m), rng.normal_with(0.0, sd_m), 0.0);
        let alt0 = 800.0 + 400.0 * rng.uniform();
        let mut hdop = 0.9;
        let mut course = self.street.heading_at(self.traj.x_m[0]);
        let mut last_reported: Option<(f64, f64)> = None;
        let mut out = Vec::new();
        let mut utc = (self.utc0_s).ceil() as i64;
        loop {
            let t = utc as f64 - self.utc0_s;
            if t + self.latency_s + 0.3 >= dur_s {
                break;
            }
            ee = phi * ee + kn * rng.normal();
            en = phi * en + kn * rng.normal();
            ea = phi * ea + 2.0 * kn * rng.normal();
            hdop = (hdop + 0.05 * rng.normal()).clamp(0.7, 1.4);
            let sats = 7 + (rng.uniform() * 6.0) as u32;
            let v_noise = rng.normal_with(0.0, SPEED_SD_MPS);
            let c_noise = rng.normal_with(0.0, 0.5);
            let (e0, n0) = antenna_en(self.street, self.traj, t - 0.05);
            let (e1, n1) = antenna_en(self.street, self.traj, t + 0.05);
            let (ve, vn) = ((e1 - e0) / 0.1, (n1 - n0) / 0.1);
            let speed = (ve * ve + vn * vn).sqrt();
            if speed > 0.5 {
                course = (ve.atan2(vn).to_degrees() + c_noise).rem_euclid(360.0);
            }
            let (e, n) = antenna_en(self.street, self.traj, t);
            let (lat, lon) = self.street.latlon(e + ee, n + en);
            // A receiver without Doppler speeds reports the chord from its
            // previous reported position: the wander is in its speeds too.
            let reported = (e + ee, n + en);
            let (speed, course) = match (cfg.gps_speed, last_reported) {
                (GpsSpeed::Positions, Some((pe, pn))) => {
                    let (de, dn): (f64, f64) = (reported.0 - pe, reported.1 - pn);
                    let v = de.hypot(dn);
                    let c = if v > 0.5 {
                        de.atan2(dn).to_degrees().rem_euclid(360.0)
                    } else {
                        course
                    };
                    (v, c)
                }
                _ => (speed, course),
            };
            last_reported = Some(reported);
            let out_of_fix =
                t < self.first_fix_s || in_spans(&cfg.gps_outages, t - self.t_offset_s);
            out.push(Fix {
                utc_s: utc,
                t_logger_s: t,
                valid: !out_of_fix,
                lat_deg: lat,
                lon_deg: lon,
                speed_mps: (speed + v_noise).max(0.0),
                course_deg: course,
                alt_m: alt0 + ea,
                sats,
                hdop,
            });
            utc += 1;
        }
        out
    }

    /// The three sentences of a fix.
    pub fn sentences(&self, f: &Fix) -> [String; 3] {
        let t = hms(f.utc_s);
        if !f.valid {
            return [
                sentence(&format!("GPRMC,{t},V,,,,,,,{},,,N", self.date_ddmmyy)),
                sentence(&format!("GPGGA,{t},,,,,0,00,99.99,,,,,,")),
                sentence("GPVTG,,T,,M,,N,,K,N"),
            ];
        }
        let lat = dm(f.lat_deg, 2);
        let lon = dm(f.lon_deg, 3);
        let ns = if f.lat_deg >= 0.0 { 'N' } else { 'S' };
        let ew = if f.lon_deg >= 0.0 { 'E' } else { 'W' };
        let kn = f.speed_mps * MPS_TO_KNOTS;
        let kmh = f.speed_mps * 3.6;
        let c = f.course_deg;
        [
            sentence(&format!(
                "GPRMC,{t},A,{lat},{ns},{lon},{ew},{kn:.2},{c:.1},{},,,A",
                self.date_ddmmyy
            )),
            sentence(&format!(
                "GPGGA,{t},{lat},{ns},{lon},{ew},1,{:02},{:.1},{:.1},M,36.1,M,,",
                f.sats, f.hdop, f.alt_m
            )),
            sentence(&format!("GPVTG,{c:.1},T,,M,{kn:.2},N,{kmh:.2},K,A")),
        ]
    }

    /// Every NMEA line the logger records, in stamp order.
    pub fn lines(&self, cfg: &Config) -> Vec<NmeaLine> {
        let mut jit = Stream::new(cfg.seed, STREAM_GPS + 100);
        let mut raw: Vec<(f64, String)> = vec![(0.412, sentence("GPTXT,01,01,02,ANTSTATUS=OK"))];
        let dur_s = self.traj.x_m.len() as f64 / self.traj.rate_hz - self.t_offset_s;
        for f in self.fixes(cfg) {
            let mut stamp = f.t_logger_s - self.t_offset_s
                + self.latency_s
                + jit.uniform_in(-JITTER_S, JITTER_S);
            for (k, s) in self.sentences(&f).into_iter().enumerate() {
                if k > 0 {
                    stamp += (s.len() + 2) as f64 * 10.0 / BAUD;
                }
                if stamp > 0.0 && stamp < dur_s {
                    raw.push((stamp, s));
                }
            }
        }
        damage(cfg, &mut raw);
        raw.into_iter()
            .enumerate()
            .map(|(i, (t, s))| {
                let text = format!("{t:.3}");
                NmeaLine {
                    t_s: Some(text.parse().expect("formatted float")),
                    t_text: Some(text),
                    sentence: s,
                    line: i + 1,
                }
            })
            .collect()
    }
}

fn in_spans(spans: &[Span], t_s: f64) -> bool {
    spans.iter().any(|s| t_s >= s.t_s && t_s < s.t_s + s.dur_s)
}

/// Damage a fraction of the lines: half get a flipped character (bad
/// checksum), half are cut off; a receiver start-up junk line comes first.
fn damage(cfg: &Config, raw: &mut Vec<(f64, String)>) {
    if cfg.damaged_fraction <= 0.0 {
        return;
    }
    let mut rng = Stream::new(cfg.seed, STREAM_DAMAGE);
    for (_, s) in raw.iter_mut() {
        if rng.uniform() >= cfg.damaged_fraction {
            continue;
        }
        let bytes = s.as_bytes();
        let pos = 1 + (rng.uniform() * (bytes.len() - 4) as f64) as usize;
        if rng.uniform() < 0.5 {
            let c = bytes[pos];
            let flipped = if c.is_ascii_digit() {
                b'0' + (c - b'0' + 1) % 10
            } else if c == b',' {
                b'.'
            } else {
                b'7'
            };
            let mut b = bytes.to_vec();
            b[pos] = flipped;
            *s = String::from_utf8(b).expect("ascii");
        } else {
            s.truncate(pos);
        }
    }
    raw.insert(0, (0.113, "\u{fffd}\u{fffd}$GPG".replace('\u{fffd}', "?")));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_match_the_format_examples() {
        // The RMC and VTG examples of the samples (written by another tool).
        assert_eq!(
            sentence("GPRMC,093001.00,A,3745.88801,N,03033.39506,E,0.05,78.0,140621,,,A"),
            "$GPRMC,093001.00,A,3745.88801,N,03033.39506,E,0.05,78.0,140621,,,A*59"
        );
        assert_eq!(
            sentence("GPVTG,78.0,T,,M,0.05,N,0.09,K,A"),
            "$GPVTG,78.0,T,,M,0.05,N,0.09,K,A*3E"
        );
    }

    #[test]
    fn degrees_minutes_format() {
        assert_eq!(dm(37.764800166, 2), "3745.88801");
        assert_eq!(dm(30.556584333, 3), "03033.39506");
        assert_eq!(dm(39.99999999999, 2), "4000.00000");
    }
}
