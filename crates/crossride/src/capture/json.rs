//! The JSON payloads of `/accel` (`crossride.AccelBlock`) and `/gps/nmea`
//! (`crossride.NmeaSentence`): a fast reader for the block layout loggers
//! write, checked against (and falling back to) serde_json, and the writers.
use super::model::NumFormat;
use super::numfmt::{fixed_digits, parse_number, write_num, FieldPlan, Parsed, Shape, POW10};
use serde::Deserialize;

/// Most samples a block may hold (the format allows 1 to 10000).
pub const MAX_BLOCK: usize = 10_000;

/// One `/accel` message.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelMsg {
    /// Stamp of the first sample, s.
    pub t0_s: f64,
    /// Its JSON text.
    pub t0_text: String,
    /// Its ticks when fixed-point.
    pub t0_ticks: Option<i64>,
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Seat volts.
    pub seat_v: Vec<f64>,
    /// Floor volts.
    pub floor_v: Vec<f64>,
    /// Seat text format.
    pub seat_fmt: NumFormat,
    /// Floor text format.
    pub floor_fmt: NumFormat,
}

struct P<'a> {
    s: &'a [u8],
    i: usize,
    /// Arrays take the tight loop for fixed-point elements.
    fast: bool,
}

impl<'a> P<'a> {
    fn ws(&mut self) {
        while self.i < self.s.len() && matches!(self.s[self.i], b' ' | b'\n' | b'\r' | b'\t') {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> Option<()> {
        self.ws();
        (self.s.get(self.i) == Some(&c)).then(|| self.i += 1)
    }
    fn key(&mut self) -> Option<&'a [u8]> {
        self.eat(b'"')?;
        let start = self.i;
        let end = start + memchr::memchr2(b'"', b'\\', &self.s[start..])?;
        if self.s[end] == b'\\' {
            return None;
        }
        self.i = end + 1;
        Some(&self.s[start..end])
    }
    fn number(&mut self) -> Option<(Parsed, &'a [u8])> {
        self.ws();
        let start = self.i;
        while self.i < self.s.len()
            && matches!(
                self.s[self.i],
                b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E'
            )
        {
            self.i += 1;
        }
        let t = &self.s[start..self.i];
        Some((parse_number(t, true)?, t))
    }
    fn array(&mut self, out: &mut Vec<f64>) -> Option<NumFormat> {
        let start = out.len();
        self.eat(b'[')?;
        let mut fmt: Option<NumFormat> = None;
        self.ws();
        if self.s.get(self.i) == Some(&b']') {
            self.i += 1;
            return Some(NumFormat::Shortest);
        }
        loop {
            if let (Some(NumFormat::Fixed(d)), true) = (fmt, self.fast) {
                if self.fixed_elements(out, start, usize::from(d))? {
                    return fmt;
                }
            }
            self.ws();
            let (p, used) = super::numfmt::scan_number(&self.s[self.i..], true)?;
            self.i += used;
            out.push(p.value);
            fmt = Some(match fmt {
                None => p.format(),
                Some(f) => super::assemble::join_format(f, p.format()),
            });
            if out.len() - start > MAX_BLOCK {
                return None;
            }
            self.ws();
            match self.s.get(self.i)? {
                b',' => self.i += 1,
                b']' => {
                    self.i += 1;
                    return fmt;
                }
                _ => return None,
            }
        }
    }
}

impl P<'_> {
    /// Elements that continue an array in the fixed shape of `d` decimals,
    /// each followed directly by `,` or `]` (as writers write them): pushed
    /// with the value [`super::numfmt::scan_number`] gives them, in a tight
    /// loop. Some(true) past the `]`; Some(false) before an element of any
    /// other shape (or spacing), which the general loop then reads; None
    /// when the array holds more than [`MAX_BLOCK`] numbers.
    #[inline(always)]
    fn fixed_elements(&mut self, out: &mut Vec<f64>, start: usize, d: usize) -> Option<bool> {
        if d > 15 {
            return Some(false);
        }
        let div = POW10[d];
        // the last element's shape: the next is read as it first
        let mut plan: Option<FieldPlan> = None;
        loop {
            let s = &self.s[self.i..];
            if let (Some(p), true) = (plan, s.len() >= 16) {
                let len = p.shape.len();
                if let (Some(mag), c @ (b',' | b']')) = (p.digits(s), s[len]) {
                    let v = mag as f64 / div;
                    out.push(if p.shape.neg { -v } else { v });
                    if out.len() - start > MAX_BLOCK {
                        return None;
                    }
                    self.i += len + 1;
                    if c == b']' {
                        return Some(true);
                    }
                    continue;
                }
            }
            let Some((mag, neg, len)) = fixed_digits(s, d) else {
                return Some(false);
            };
            let end = match s.get(len) {
                Some(b']') => true,
                Some(b',') => false,
                _ => return Some(false),
            };
            let v = mag as f64 / div;
            out.push(if neg { -v } else { v });
            if out.len() - start > MAX_BLOCK {
                return None;
            }
            self.i += len + 1;
            if end {
                return Some(true);
            }
            plan = Shape::of(neg, len, d).and_then(FieldPlan::of);
        }
    }
}

/// An `/accel` message whose samples were appended to caller's buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelHead {
    /// Stamp of the first sample, s.
    pub t0_s: f64,
    /// Its JSON text.
    pub t0_text: String,
    /// Its ticks when fixed-point.
    pub t0_ticks: Option<i64>,
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Seat text format.
    pub seat_fmt: NumFormat,
    /// Floor text format.
    pub floor_fmt: NumFormat,
    /// Index of the first sample in the buffers.
    pub start: usize,
    /// Samples.
    pub len: usize,
}

fn fast_accel(data: &[u8], seat: &mut Vec<f64>, floor: &mut Vec<f64>) -> Option<AccelHead> {
    let mut p = P {
        s: data,
        i: 0,
        fast: super::numfmt::fast_paths(),
    };
    p.eat(b'{')?;
    let start = seat.len();
    let mut t0: Option<(Parsed, String)> = None;
    let mut rate: Option<f64> = None;
    let (mut sf, mut ff) = (None, None);
    loop {
        let k = p.key()?;
        p.eat(b':')?;
        match k {
            b"t0_s" => {
                let (n, t) = p.number()?;
                t0 = Some((n, String::from_utf8_lossy(t).into_owned()));
            }
            b"rate_hz" => rate = Some(p.number()?.0.value),
            b"seat_v" if sf.is_none() => sf = Some(p.array(seat)?),
            b"floor_v" if ff.is_none() => ff = Some(p.array(floor)?),
            _ => return None,
        }
        p.ws();
        match p.s.get(p.i)? {
            b',' => p.i += 1,
            b'}' => {
                p.i += 1;
                break;
            }
            _ => return None,
        }
    }
    p.ws();
    if p.i != data.len() {
        return None;
    }
    let (t0, t0_text) = t0?;
    Some(AccelHead {
        t0_s: t0.value,
        t0_ticks: if t0.fixed { t0.ticks } else { None },
        t0_text,
        rate_hz: rate?,
        seat_fmt: sf?,
        floor_fmt: ff?,
        start,
        len: seat.len() - start,
    })
}

#[derive(Deserialize)]
struct AccelSerde {
    t0_s: f64,
    rate_hz: f64,
    seat_v: Vec<f64>,
    floor_v: Vec<f64>,
}

/// Parse an `/accel` payload.
pub fn parse_accel(data: &[u8]) -> Result<AccelMsg, String> {
    let (mut seat, mut floor) = (Vec::new(), Vec::new());
    let h = parse_accel_into(data, &mut seat, &mut floor)?;
    Ok(AccelMsg {
        t0_s: h.t0_s,
        t0_text: h.t0_text,
        t0_ticks: h.t0_ticks,
        rate_hz: h.rate_hz,
        seat_v: seat,
        floor_v: floor,
        seat_fmt: h.seat_fmt,
        floor_fmt: h.floor_fmt,
    })
}

/// Parse an `/accel` payload, appending its samples to `seat` and `floor`
/// (on error they are left as they were). The fast path handles the
/// documented layout (any key order and whitespace); anything else (escapes,
/// extra keys) goes through serde_json, keeping the values but not their texts.
pub fn parse_accel_into(
    data: &[u8],
    seat: &mut Vec<f64>,
    floor: &mut Vec<f64>,
) -> Result<AccelHead, String> {
    let (s0, f0) = (seat.len(), floor.len());
    let fast = fast_accel(data, seat, floor);
    let undo = |seat: &mut Vec<f64>, floor: &mut Vec<f64>| {
        seat.truncate(s0);
        floor.truncate(f0);
    };
    let h = match fast {
        Some(h) => h,
        None => {
            undo(seat, floor);
            let s: AccelSerde =
                serde_json::from_slice(data).map_err(|e| format!("bad /accel JSON: {e}"))?;
            seat.extend_from_slice(&s.seat_v);
            floor.extend_from_slice(&s.floor_v);
            AccelHead {
                t0_s: s.t0_s,
                t0_text: format!("{}", s.t0_s),
                t0_ticks: None,
                rate_hz: s.rate_hz,
                seat_fmt: NumFormat::Shortest,
                floor_fmt: NumFormat::Shortest,
                start: s0,
                len: s.seat_v.len(),
            }
        }
    };
    let (n, nf) = (seat.len() - s0, floor.len() - f0);
    if n != nf || n == 0 || n > MAX_BLOCK || s0 != f0 {
        undo(seat, floor);
        return Err(format!(
            "block of {n} seat and {nf} floor samples (the format allows 1 to {MAX_BLOCK}, equal)"
        ));
    }
    if !h.t0_s.is_finite() || h.rate_hz.is_nan() || h.rate_hz <= 0.0 {
        undo(seat, floor);
        return Err(format!("block with t0_s={} rate_hz={}", h.t0_s, h.rate_hz));
    }
    Ok(h)
}

#[derive(Deserialize)]
struct NmeaSerde {
    t_s: f64,
    sentence: String,
}

/// Parse a `/gps/nmea` payload: stamp, its text, sentence.
pub fn parse_nmea(data: &[u8]) -> Result<(f64, String, String), String> {
    let m: NmeaSerde =
        serde_json::from_slice(data).map_err(|e| format!("bad /gps/nmea JSON: {e}"))?;
    let text = stamp_text_of(data)
        .filter(|p| p.0.value == m.t_s)
        .map_or_else(|| format!("{}", m.t_s), |p| p.1);
    Ok((m.t_s, text, m.sentence))
}

fn stamp_text_of(data: &[u8]) -> Option<(Parsed, String)> {
    let k = memchr::memmem::find(data, b"\"t_s\"")?;
    let mut p = P {
        s: data,
        i: k + 5,
        fast: false,
    };
    p.eat(b':')?;
    let (n, t) = p.number()?;
    Some((n, String::from_utf8_lossy(t).into_owned()))
}

/// Append an `/accel` payload in the compact layout:
/// `{"t0_s":12.300,"rate_hz":1000,"seat_v":[...],"floor_v":[...]}`.
pub fn write_accel(
    out: &mut Vec<u8>,
    t0_text: &[u8],
    rate_text: &str,
    seat: (&[f64], NumFormat),
    floor: (&[f64], NumFormat),
) {
    out.extend_from_slice(b"{\"t0_s\":");
    out.extend_from_slice(t0_text);
    out.extend_from_slice(b",\"rate_hz\":");
    out.extend_from_slice(rate_text.as_bytes());
    out.extend_from_slice(b",\"seat_v\":");
    write_array(out, seat.0, seat.1);
    out.extend_from_slice(b",\"floor_v\":");
    write_array(out, floor.0, floor.1);
    out.push(b'}');
}

fn write_array(out: &mut Vec<u8>, v: &[f64], f: NumFormat) {
    out.push(b'[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        write_num(out, *x, f);
    }
    out.push(b']');
}

/// A `/gps/nmea` payload: `{"t_s": 12.874, "sentence": "$GPRMC,..."}`.
pub fn write_nmea(out: &mut Vec<u8>, t_text: &str, sentence: &str) {
    out.extend_from_slice(b"{\"t_s\": ");
    out.extend_from_slice(t_text.as_bytes());
    out.extend_from_slice(b", \"sentence\": ");
    // serde_json's string escaping; a String always serialises.
    out.extend_from_slice(
        serde_json::to_string(sentence)
            .unwrap_or_else(|_| "\"\"".into())
            .as_bytes(),
    );
    out.push(b'}');
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn fast_path_reads_the_documented_block() {
        let d = br#"{"t0_s": 12.300, "rate_hz": 1000, "seat_v": [3.00012, 3.00020], "floor_v": [2.99950, 2.99941]}"#;
        let m = parse_accel(d).unwrap();
        assert_eq!(m.t0_text, "12.300");
        assert_eq!(m.t0_ticks, Some(12300));
        assert_eq!(m.seat_v, vec![3.00012, 3.00020]);
        assert_eq!(m.floor_fmt, NumFormat::Fixed(5));
        let mut o = Vec::new();
        write_accel(
            &mut o,
            b"12.300",
            "1000",
            (&m.seat_v, m.seat_fmt),
            (&m.floor_v, m.floor_fmt),
        );
        assert_eq!(
            o,
            br#"{"t0_s":12.300,"rate_hz":1000,"seat_v":[3.00012,3.00020],"floor_v":[2.99950,2.99941]}"#
        );
    }

    #[test]
    fn unusual_json_goes_through_serde() {
        let d = br#"{"t0_s":1.5,"rate_hz":1000,"note":"x","seat_v":[1e0],"floor_v":[2]}"#;
        let m = parse_accel(d).unwrap();
        assert_eq!((m.seat_v[0], m.floor_v[0], m.t0_s), (1.0, 2.0, 1.5));
        assert!(parse_accel(br#"{"t0_s":1,"rate_hz":1000,"seat_v":[1],"floor_v":[]}"#).is_err());
        assert!(parse_accel(b"{").is_err());
    }

    #[test]
    fn nmea_payload_round_trips() {
        let mut o = Vec::new();
        write_nmea(&mut o, "0.647", "$GPVTG,78.0,T*3E");
        assert_eq!(o, br#"{"t_s": 0.647, "sentence": "$GPVTG,78.0,T*3E"}"#);
        let (t, text, s) = parse_nmea(&o).unwrap();
        assert_eq!(
            (t, text.as_str(), s.as_str()),
            (0.647, "0.647", "$GPVTG,78.0,T*3E")
        );
    }

    proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 300,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6a73_6f6e),
            failure_persistence: None,
            ..Default::default()
        })]
        /// The fast path and serde_json agree on every value they both read.
        #[test]
        fn fast_path_agrees_with_serde(xs in proptest::collection::vec(-1e4f64..1e4, 1..50),
                                       d in 0u8..8, ws in "[ \n]{0,2}") {
            let text: Vec<String> = xs.iter().map(|x| format!("{:.*}", d as usize, x)).collect();
            let arr = format!("[{}]", text.join(&format!(",{ws}")));
            let json = format!("{{{ws}\"floor_v\":{arr},\"t0_s\":{ws}0.5,\"rate_hz\":1000,\"seat_v\":{arr}}}");
            let fast = parse_accel(json.as_bytes()).unwrap();
            prop_assert_eq!(fast.seat_fmt, NumFormat::Fixed(d));
            let slow: AccelSerde = serde_json::from_str(&json).unwrap();
            prop_assert_eq!(fast.seat_v, slow.seat_v);
            prop_assert_eq!(fast.floor_v, slow.floor_v);
        }

        /// The tight loop over fixed-point elements against the general
        /// loop alone: the same values (bits), format, end and refusals, on
        /// arrays of mostly one shape with other shapes, spacing and damage.
        #[test]
        fn fixed_elements_agree_with_the_general_loop(
            xs in proptest::collection::vec((-1e4f64..1e4, 0u8..12), 0..40),
            d in 0u8..9, tail in "[\\],x ]{0,2}",
        ) {
            let mut text = String::from("[");
            for (i, (x, k)) in xs.iter().enumerate() {
                if i > 0 {
                    text.push_str(if *k == 1 { ", " } else { "," });
                }
                match k {
                    2 => text.push_str(&format!("{:.*}", usize::from(d) + 1, x)),
                    3 => text.push_str(&format!("{x:e}")),
                    4 => text.push_str(&format!("0{:.*}", usize::from(d), x.abs())),
                    5 => text.push_str(&format!("-{:.*}", usize::from(d), x.abs())),
                    6 => text.push_str(&format!("{:.*} ", usize::from(d), x)),
                    _ => text.push_str(&format!("{:.*}", usize::from(d), x)),
                }
            }
            text.push_str(&tail);
            let run = |fast: bool| {
                let mut p = P { s: text.as_bytes(), i: 0, fast };
                let mut out = Vec::new();
                let f = p.array(&mut out);
                (f, p.i, out.iter().map(|v| v.to_bits()).collect::<Vec<u64>>())
            };
            let (fast, slow) = (run(true), run(false));
            prop_assert_eq!(fast.0, slow.0, "{}", text);
            if fast.0.is_some() {
                prop_assert_eq!(fast, slow, "{}", text);
            }
        }

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse_accel(&bytes);
            let _ = parse_nmea(&bytes);
        }
    }
}
