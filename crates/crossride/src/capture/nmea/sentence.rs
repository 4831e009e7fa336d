//! One NMEA 0183 sentence: framing, checksum, and the fields of RMC, GGA and
//! VTG.
//!
//! [`frame`] finds the sentence inside a line (after start-up junk, a `$$`
//! prefix, or the cut-off head of a spliced line), verifies its checksum and
//! splits it into an address and fields. [`parse`] turns a framed RMC, GGA or
//! VTG into a [`Sentence`]: first through the `nmea` crate, on a normalised
//! copy (upper-case hemispheres), and by hand where the crate refuses a valid
//! variant. Dates are always read here, never by the crate (it maps year 80
//! to 2080 and refuses the `-1` year of rolled-over Telit receivers).

use super::DropReason;
use chrono::{NaiveDate, NaiveTime};

/// Knots to m/s (1852 m per nautical mile).
pub const KNOT_MPS: f64 = 1852.0 / 3600.0;

/// A sentence whose checksum verified, split at its commas.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame<'a> {
    /// The address field: talker + kind (`GPRMC`), or a proprietary address
    /// (`PMTK001`).
    pub address: &'a str,
    /// The data fields between the address and the `*`.
    pub fields: Vec<&'a str>,
    /// Whether something stood before the sentence's `$` in its line.
    pub salvaged: bool,
    /// The sentence text, `$` to checksum.
    pub text: &'a str,
}

impl Frame<'_> {
    /// The sentence kind: `RMC`, `GGA`... for standard sentences, the whole
    /// address (`PMTK001`, `PSTI`) for proprietary ones.
    pub fn kind(&self) -> &str {
        if self.is_proprietary() || self.address.len() != 5 {
            self.address
        } else {
            &self.address[2..]
        }
    }

    /// Whether this is a manufacturer's sentence (`$P...`).
    pub fn is_proprietary(&self) -> bool {
        self.address.starts_with('P')
    }
}

/// XOR of the bytes between `$` and `*`, as NMEA 0183 defines the checksum.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |c, b| c ^ b)
}

/// Find, verify and split the sentence(s) of one line.
///
/// A line can hold several sentences when the logger glued them (a lost
/// newline); each `$` starts a candidate. Returns the good frames, or the
/// reason the line is unusable when none is good.
pub fn frame(line: &str) -> Result<Vec<Frame<'_>>, DropReason> {
    let line = line.trim_matches(|c: char| c.is_ascii_whitespace());
    if line.starts_with('!') {
        // AIS and other encapsulated sentences: not positions.
        return Err(DropReason::Unsupported);
    }
    let starts: Vec<usize> = line
        .char_indices()
        .filter(|&(i, c)| c == '$' && !line[i + 1..].starts_with('$'))
        .map(|(i, _)| i)
        .collect();
    if starts.is_empty() {
        return Err(DropReason::Junk);
    }
    let mut frames = Vec::new();
    let mut last_err = DropReason::Junk;
    for (n, &s) in starts.iter().enumerate() {
        let end = starts.get(n + 1).copied().unwrap_or(line.len());
        let salvaged = !line[..s].bytes().all(|b| b == b'$');
        match frame_one(&line[s + 1..end], salvaged).map(|f| Frame {
            text: line[s..end].trim_end(),
            ..f
        }) {
            Ok(f) => frames.push(f),
            Err(r) => last_err = r,
        }
    }
    if frames.is_empty() {
        Err(last_err)
    } else {
        Ok(frames)
    }
}

/// Frame the text after one `$`.
fn frame_one(body: &str, salvaged: bool) -> Result<Frame<'_>, DropReason> {
    let Some(star) = body.rfind('*') else {
        // Manufacturers' sentences often carry no checksum (mtk's `$POLYN`):
        // unused either way, but not damaged.
        return Err(if body.starts_with('P') {
            DropReason::Unsupported
        } else {
            DropReason::Truncated
        });
    };
    let (data, sum) = (&body[..star], &body[star + 1..]);
    if !data.is_ascii() || data.bytes().any(|b| b < 0x20 || b == 0x7f) {
        return Err(DropReason::Junk);
    }
    let sum = sum.trim_end();
    if sum.len() < 2 {
        return Err(DropReason::Truncated);
    }
    if sum.len() > 2 || !sum.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(DropReason::BadChecksum);
    }
    let found = u8::from_str_radix(sum, 16).map_err(|_| DropReason::BadChecksum)?;
    if found != checksum(data.as_bytes()) {
        return Err(DropReason::BadChecksum);
    }
    let mut parts = data.split(',');
    let address = parts.next().unwrap_or("");
    if address.is_empty() || !address.bytes().all(|b| b.is_ascii_alphanumeric()) {
        return Err(DropReason::Junk);
    }
    if !address.starts_with('P') && address.len() != 5 {
        return Err(DropReason::Junk);
    }
    Ok(Frame {
        address,
        fields: parts.collect(),
        salvaged,
        text: "",
    })
}

/// Recommended minimum data.
#[derive(Debug, Clone, PartialEq)]
pub struct Rmc {
    /// UTC time of day.
    pub time: Option<NaiveTime>,
    /// Status `A`/`D` (true) or `V` (false).
    pub active: bool,
    /// Position, degrees (None when empty or malformed).
    pub pos: Option<(f64, f64)>,
    /// Speed over ground, knots.
    pub speed_kn: Option<f64>,
    /// Course over ground, degrees true.
    pub course_deg: Option<f64>,
    /// The date field as written (`ddmmyy`), read by [`rmc_date`].
    pub date_text: String,
    /// FAA mode indicator (NMEA 2.3+), `N` = not valid.
    pub mode: Option<char>,
}

/// Fix data.
#[derive(Debug, Clone, PartialEq)]
pub struct Gga {
    /// UTC time of day.
    pub time: Option<NaiveTime>,
    /// Position, degrees.
    pub pos: Option<(f64, f64)>,
    /// Fix quality 0..8 (0 = no fix).
    pub quality: u8,
    /// Satellites in use.
    pub satellites: Option<u32>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Altitude above mean sea level, m.
    pub alt_m: Option<f64>,
}

/// Course and speed over ground.
#[derive(Debug, Clone, PartialEq)]
pub struct Vtg {
    /// Course over ground, degrees true.
    pub course_deg: Option<f64>,
    /// Speed over ground, m/s.
    pub speed_mps: Option<f64>,
    /// FAA mode indicator, `N` = not valid.
    pub mode: Option<char>,
}

/// A decoded position sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum Sentence {
    /// RMC.
    Rmc(Rmc),
    /// GGA.
    Gga(Gga),
    /// VTG.
    Vtg(Vtg),
}

/// Which decoder produced a [`Sentence`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoder {
    /// The `nmea` crate accepted the (normalised) sentence.
    Crate,
    /// The crate refused it; the hand parser read it.
    Hand,
}

/// Decode a framed RMC, GGA or VTG. `Ok(None)` for any other kind.
pub fn parse(f: &Frame<'_>) -> Result<Option<(Sentence, Decoder)>, DropReason> {
    if f.is_proprietary() || !matches!(f.kind(), "RMC" | "GGA" | "VTG") {
        return Ok(None);
    }
    let fields = normalise(f);
    if f.kind() == "VTG" && vtg_empty(&fields) {
        return Err(DropReason::NoFix);
    }
    if let Some(s) = via_crate(f, &fields) {
        return Ok(Some((s, Decoder::Crate)));
    }
    by_hand(f.kind(), &fields).map(|s| Some((s, Decoder::Hand)))
}

/// The `nmea` crate's reading of a framed RMC/GGA/VTG (None when it
/// refuses it). Public so tests can hold it against [`hand_decode`].
pub fn crate_decode(f: &Frame<'_>) -> Option<Sentence> {
    via_crate(f, &normalise(f))
}

/// The hand parser's reading of a framed RMC/GGA/VTG.
pub fn hand_decode(f: &Frame<'_>) -> Result<Sentence, DropReason> {
    by_hand(f.kind(), &normalise(f))
}

/// Upper-case the hemisphere fields (some receivers write `n`/`e`),
/// without allocating: a one-letter field maps to a static upper-case one.
fn normalise<'a>(f: &Frame<'a>) -> Vec<&'a str> {
    let hemi: &[usize] = match f.kind() {
        "RMC" => &[3, 5, 10],
        "GGA" => &[2, 4],
        _ => &[],
    };
    let upper = |v: &'a str| -> &'a str {
        match v {
            "n" => "N",
            "s" => "S",
            "e" => "E",
            "w" => "W",
            _ => v,
        }
    };
    f.fields
        .iter()
        .enumerate()
        .map(|(i, &v)| if hemi.contains(&i) { upper(v) } else { v })
        .collect()
}

/// Run the `nmea` crate on a re-checksummed copy of the normalised sentence.
fn via_crate(f: &Frame<'_>, fields: &[&str]) -> Option<Sentence> {
    let rebuilt;
    let text = if fields == f.fields.as_slice() && !f.text.starts_with("$$") {
        f.text
    } else {
        let data = format!("{},{}", f.address, fields.join(","));
        rebuilt = format!("${}*{:02X}", data, checksum(data.as_bytes()));
        rebuilt.as_str()
    };
    let pos = |i: usize| lat_lon(fields, i).ok().flatten();
    // The crate rounds the seconds through an f64; the text read as decimal
    // digits is exact (and cannot round 59.9999999995 up to a leap second).
    let time = time_of_day(fields.first().copied().unwrap_or(""))
        .ok()
        .flatten();
    match nmea::parse_str(text).ok()? {
        nmea::ParseResult::RMC(d) => Some(Sentence::Rmc(Rmc {
            time: time.filter(|_| d.fix_time.is_some()),
            active: !matches!(
                d.status_of_fix,
                nmea::sentences::rmc::RmcStatusOfFix::Invalid
            ),
            // Positions are checked here (minutes < 60): the crate accepts
            // the mtk-3301 placeholder 8960.000 as 90°.
            pos: d.lat.zip(d.lon).filter(|_| pos(2).is_some()),
            speed_kn: d.speed_over_ground.and_then(f32_decimal),
            course_deg: d.true_course.and_then(f32_decimal),
            date_text: fields.get(8).map_or_else(String::new, |v| v.to_string()),
            mode: fields.get(11).and_then(|m| m.chars().next()),
        })),
        nmea::ParseResult::GGA(d) => Some(Sentence::Gga(Gga {
            time: time.filter(|_| d.fix_time.is_some()),
            pos: d.latitude.zip(d.longitude).filter(|_| pos(1).is_some()),
            quality: fix_quality(d.fix_type?),
            satellites: d.fix_satellites,
            hdop: d.hdop.and_then(f32_decimal),
            alt_m: d.altitude.and_then(f32_decimal),
        })),
        nmea::ParseResult::VTG(d) => Some(Sentence::Vtg(Vtg {
            course_deg: d.true_course.and_then(f32_decimal),
            // The crate never reads the km/h field (it does not consume the
            // comma after `N`): take it from the text when knots are empty.
            speed_mps: match d.speed_over_ground.and_then(f32_decimal) {
                Some(k) => Some(k * KNOT_MPS),
                None => number(fields.get(6).copied().unwrap_or(""))
                    .ok()
                    .flatten()
                    .map(|v| v / 3.6),
            },
            mode: fields.get(8).and_then(|m| m.chars().next()),
        })),
        _ => None,
    }
}

/// The crate stores speeds, HDOP and altitude as f32; its shortest decimal
/// text is the field as written (up to 7 significant digits), so going
/// through it gives the f64 of the text, not 0.8999999761 for `0.9`.
/// Non-finite values (`inf`, or a number overflowing f32) are missing.
fn f32_decimal(v: f32) -> Option<f64> {
    v.is_finite()
        .then(|| v.to_string().parse().unwrap_or(f64::from(v)))
}

fn fix_quality(t: nmea::sentences::FixType) -> u8 {
    use nmea::sentences::FixType::*;
    match t {
        Invalid => 0,
        Gps => 1,
        DGps => 2,
        Pps => 3,
        Rtk => 4,
        FloatRtk => 5,
        Estimated => 6,
        Manual => 7,
        Simulation => 8,
    }
}

/// The reference decoder: positional fields, every one optional.
pub fn by_hand(kind: &str, f: &[&str]) -> Result<Sentence, DropReason> {
    let get = |i: usize| f.get(i).copied().unwrap_or("");
    let mode = |i: usize| get(i).chars().next();
    match kind {
        "RMC" => Ok(Sentence::Rmc(Rmc {
            time: time_of_day(get(0))?,
            active: matches!(get(1), "A" | "D"),
            pos: lat_lon(f, 2)?,
            speed_kn: number(get(6))?,
            course_deg: number(get(7))?,
            date_text: get(8).to_string(),
            mode: mode(11),
        })),
        "GGA" => Ok(Sentence::Gga(Gga {
            time: time_of_day(get(0))?,
            pos: lat_lon(f, 1)?,
            quality: match get(5) {
                "" => 0,
                q => q.parse().map_err(|_| DropReason::BadField)?,
            },
            satellites: number(get(6))?.map(|n| n as u32),
            hdop: number(get(7))?,
            alt_m: number(get(8))?,
        })),
        "VTG" => Ok(Sentence::Vtg(vtg_by_hand(f)?)),
        _ => Err(DropReason::Unsupported),
    }
}

/// VTG in its NMEA 2.3 form (`c,T,m,M,kn,N,kmh,K,mode`) or the old form
/// without unit letters (`c,m,kn,kmh`).
fn vtg_by_hand(f: &[&str]) -> Result<Vtg, DropReason> {
    let get = |i: usize| f.get(i).copied().unwrap_or("");
    let old = get(1) != "T" && f.len() == 4;
    let (course, kn, kmh, mode) = if old { (0, 2, 3, 99) } else { (0, 4, 6, 8) };
    let speed_mps = match (number(get(kn))?, number(get(kmh))?) {
        (Some(k), _) => Some(k * KNOT_MPS),
        (None, Some(v)) => Some(v / 3.6),
        _ => None,
    };
    Ok(Vtg {
        course_deg: number(get(course))?,
        speed_mps,
        mode: get(mode).chars().next(),
    })
}

/// A VTG with no course and no speed (`,T,,M,,N,,K,N`): no fix yet.
fn vtg_empty(f: &[&str]) -> bool {
    let units = ["T", "M", "N", "K", ""];
    f.iter().take(8).all(|v| units.contains(v))
}

/// An optional decimal field.
fn number(s: &str) -> Result<Option<f64>, DropReason> {
    if s.is_empty() {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(DropReason::BadField),
    }
}

/// `hhmmss[.fff]` read exactly (the fraction as decimal digits, to the ns).
pub fn time_of_day(s: &str) -> Result<Option<NaiveTime>, DropReason> {
    if s.is_empty() {
        return Ok(None);
    }
    let (hms, frac) = s.split_once('.').unwrap_or((s, ""));
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    if hms.len() != 6 || !digits(hms) || !(frac.is_empty() || digits(frac)) || frac.len() > 9 {
        return Err(DropReason::BadField);
    }
    let n = |a: usize| hms[a..a + 2].parse::<u32>().unwrap_or(99);
    let nanos = if frac.is_empty() {
        0
    } else {
        format!("{frac:0<9}").parse::<u32>().unwrap_or(0)
    };
    NaiveTime::from_hms_nano_opt(n(0), n(2), n(4), nanos)
        .map(Some)
        .ok_or(DropReason::BadField)
}

/// `ddmm.mmm,N,dddmm.mmm,E` at fields `i..i+4`, hemispheres in any case.
/// Empty -> None; out of range (minutes >= 60, |lat| > 90) -> None too: the
/// no-fix placeholders some receivers emit (mtk-3301: `8960.000000,N`).
pub fn lat_lon(f: &[&str], i: usize) -> Result<Option<(f64, f64)>, DropReason> {
    let get = |k: usize| f.get(i + k).copied().unwrap_or("");
    if get(0).is_empty() || get(2).is_empty() {
        return Ok(None);
    }
    let lat = angle(get(0), get(1), 'N', 'S')?;
    let lon = angle(get(2), get(3), 'E', 'W')?;
    Ok(lat
        .zip(lon)
        .filter(|(a, o)| a.abs() <= 90.0 && o.abs() <= 180.0))
}

/// `[d]ddmm.mmm` and its hemisphere letter as signed degrees.
fn angle(v: &str, hemi: &str, pos: char, neg: char) -> Result<Option<f64>, DropReason> {
    let sign = match hemi.to_ascii_uppercase().as_str() {
        h if h == pos.to_string() => 1.0,
        h if h == neg.to_string() => -1.0,
        _ => return Err(DropReason::BadField),
    };
    let dot = v.find('.').unwrap_or(v.len());
    if dot < 3 || !v.is_ascii() {
        return Err(DropReason::BadField);
    }
    let deg: f64 = v[..dot - 2].parse().map_err(|_| DropReason::BadField)?;
    let min: f64 = v[dot - 2..].parse().map_err(|_| DropReason::BadField)?;
    if !(0.0..60.0).contains(&min) || deg < 0.0 {
        return Ok(None);
    }
    Ok(Some(sign * (deg + min / 60.0)))
}

/// The RMC date `ddmmyy`, read by hand. Two-digit years 80..=99 are 19xx,
/// the rest 20xx (GPS time starts in 1980; the crate maps 80..=82 to
/// 2080..=2082). Telit receivers after the 2019 week rollover write the
/// year 1999 as `-1`: accepted as 1999. Returns None for an empty or
/// impossible date.
pub fn rmc_date(s: &str) -> Option<NaiveDate> {
    if s.len() < 5 || !s.is_ascii() {
        return None;
    }
    let day: u32 = s[0..2].parse().ok()?;
    let month: u32 = s[2..4].parse().ok()?;
    let year = match &s[4..] {
        "-1" => 1999,
        yy if yy.len() == 2 && yy.bytes().all(|b| b.is_ascii_digit()) => {
            let y: i32 = yy.parse().ok()?;
            if y >= 80 {
                1900 + y
            } else {
                2000 + y
            }
        }
        _ => return None,
    };
    NaiveDate::from_ymd_opt(year, month, day)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings<'a>(v: &[&'a str]) -> Vec<&'a str> {
        v.to_vec()
    }

    #[test]
    fn time_of_day_reads_the_fraction_exactly() {
        let t = time_of_day("212615.879").unwrap().unwrap();
        assert_eq!(t, NaiveTime::from_hms_milli_opt(21, 26, 15, 879).unwrap());
        assert_eq!(
            time_of_day("000000").unwrap(),
            NaiveTime::from_hms_opt(0, 0, 0)
        );
        assert_eq!(time_of_day("").unwrap(), None);
        for bad in [
            "2126",
            "246000",
            "126060.0",
            "12a000",
            "120000.x",
            "120000.1234567890",
        ] {
            assert_eq!(time_of_day(bad), Err(DropReason::BadField), "{bad}");
        }
    }

    #[test]
    fn lat_lon_in_degrees_and_minutes() {
        let f = strings(&["4829.0005", "N", "00022.0016", "w"]);
        let (lat, lon) = lat_lon(&f, 0).unwrap().unwrap();
        assert!((lat - (48.0 + 29.0005 / 60.0)).abs() < 1e-12);
        assert!((lon + 22.0016 / 60.0).abs() < 1e-12);
        assert_eq!(lat_lon(&strings(&["", "", "", ""]), 0), Ok(None));
        // Minutes of 60 are the mtk-3301 placeholder, not 90°.
        assert_eq!(
            lat_lon(&strings(&["8960.000000", "N", "00000.0", "E"]), 0),
            Ok(None)
        );
        assert_eq!(
            lat_lon(&strings(&["4829.0", "X", "00022.0", "E"]), 0),
            Err(DropReason::BadField)
        );
        assert_eq!(
            lat_lon(&strings(&["48x9.0", "N", "00022.0", "E"]), 0),
            Err(DropReason::BadField)
        );
    }

    #[test]
    fn frame_splits_address_and_fields() {
        let f = frame("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*30\r\n").unwrap();
        assert_eq!(f.len(), 1);
        assert_eq!((f[0].address, f[0].kind()), ("GPVTG", "VTG"));
        assert_eq!(
            f[0].fields,
            ["91.3", "T", "", "M", "16.2", "N", "30.0", "K", "A"]
        );
        assert!(!f[0].salvaged);
        assert_eq!(
            frame("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*31"),
            Err(DropReason::BadChecksum)
        );
        assert_eq!(
            frame("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*3"),
            Err(DropReason::Truncated)
        );
        assert_eq!(
            frame("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*3G"),
            Err(DropReason::BadChecksum)
        );
        assert_eq!(frame("no sentence here"), Err(DropReason::Junk));
    }

    #[test]
    fn rmc_dates() {
        assert_eq!(rmc_date("181207"), NaiveDate::from_ymd_opt(2007, 12, 18));
        assert_eq!(rmc_date("2208-1"), NaiveDate::from_ymd_opt(1999, 8, 22));
        assert_eq!(rmc_date("310221"), None, "31 February");
        assert_eq!(rmc_date(""), None);
        assert_eq!(rmc_date("0101"), None);
    }

    #[test]
    fn f32_fields_come_back_as_their_decimal_text() {
        assert_eq!(f32_decimal(0.9f32), Some(0.9));
        assert_eq!(f32_decimal(912.3f32), Some(912.3));
        assert_eq!(f32_decimal(f32::INFINITY), None);
    }
}
