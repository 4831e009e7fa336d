//! Decimal numbers as the formats write them: a fast, correctly rounded
//! parser that also reports the number's shape (its decimals, whether it is
//! plain fixed-point), and writers that reproduce that text.
//!
//! The parser is the hot path of both readers. It takes Clinger's fast path
//! (an integer mantissa below 2^53 scaled by an exact power of ten is rounded
//! once, so the result is the correctly rounded f64) and falls back to the
//! standard library's parser otherwise; the tests check it against
//! `str::parse::<f64>` bit for bit.
use super::model::NumFormat;
use std::io::Write;

/// Exact powers of ten as f64 (10^0 ..= 10^22).
pub(crate) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A parsed number and the shape of its text.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parsed {
    /// The value, correctly rounded.
    pub value: f64,
    /// Digits after the decimal point.
    pub decimals: u8,
    /// Whether `format!("{:.decimals$}", value)` gives back the text exactly
    /// (no exponent, no `+`, no superfluous leading zero, at most 15
    /// significant digits).
    pub fixed: bool,
    /// The digits as an integer in units of 10^-decimals, when fixed and it fits.
    pub ticks: Option<i64>,
}

impl Parsed {
    /// The format hint of this text.
    pub fn format(&self) -> NumFormat {
        if self.fixed {
            NumFormat::Fixed(self.decimals)
        } else {
            NumFormat::Shortest
        }
    }
}

/// Parse a decimal number. `json` applies JSON's grammar (no `+`, no leading
/// zeros, digits on both sides of the point); otherwise a leading `+`, and
/// `.5` / `5.` are accepted. Returns None for anything that is not a finite
/// number.
pub fn parse_number(s: &[u8], json: bool) -> Option<Parsed> {
    let mut i = 0;
    let n = s.len();
    let mut neg = false;
    let mut plus = false;
    if i < n && s[i] == b'-' {
        neg = true;
        i += 1;
    } else if !json && i < n && s[i] == b'+' {
        plus = true;
        i += 1;
    }
    let mut mant: u64 = 0;
    let mut sig = 0u32; // significant digits seen (after leading zeros)
    let mut overflow = false;
    let int_start = i;
    while i < n && s[i].is_ascii_digit() {
        push_digit(&mut mant, &mut sig, &mut overflow, s[i]);
        i += 1;
    }
    let int_len = i - int_start;
    let mut frac_len = 0usize;
    let mut has_point = false;
    if i < n && s[i] == b'.' {
        has_point = true;
        i += 1;
        let fs = i;
        while i < n && s[i].is_ascii_digit() {
            push_digit(&mut mant, &mut sig, &mut overflow, s[i]);
            i += 1;
        }
        frac_len = i - fs;
    }
    if int_len + frac_len == 0 {
        return None;
    }
    let leading_zero = int_len > 1 && s[int_start] == b'0';
    if json && (int_len == 0 || (has_point && frac_len == 0) || leading_zero) {
        return None;
    }
    let mut exp: i64 = 0;
    let mut has_exp = false;
    if i < n && (s[i] == b'e' || s[i] == b'E') {
        has_exp = true;
        i += 1;
        let mut eneg = false;
        if i < n && (s[i] == b'+' || s[i] == b'-') {
            eneg = s[i] == b'-';
            i += 1;
        }
        let es = i;
        while i < n && s[i].is_ascii_digit() {
            if exp < 100_000 {
                exp = exp * 10 + i64::from(s[i] - b'0');
            }
            i += 1;
        }
        if i == es {
            return None;
        }
        if eneg {
            exp = -exp;
        }
    }
    if i != n {
        return None;
    }
    let scale = exp - frac_len as i64;
    let value = if !overflow && mant <= (1u64 << 53) && scale.abs() <= 22 {
        let m = mant as f64;
        let v = if scale >= 0 {
            m * POW10[scale as usize]
        } else {
            m / POW10[(-scale) as usize]
        };
        if neg {
            -v
        } else {
            v
        }
    } else {
        let text = std::str::from_utf8(s).ok()?;
        let v: f64 = text.parse().ok()?;
        if !v.is_finite() {
            return None;
        }
        v
    };
    let fixed = !has_exp
        && !plus
        && !leading_zero
        && int_len > 0
        && (!has_point || frac_len > 0)
        && sig <= 15
        && frac_len <= 20;
    let ticks = if fixed && !overflow && mant <= i64::MAX as u64 {
        Some(if neg { -(mant as i64) } else { mant as i64 })
    } else {
        None
    };
    Some(Parsed {
        value,
        decimals: frac_len.min(255) as u8,
        fixed,
        ticks,
    })
}

/// Scan a number at the start of `s` and return it with the index just
/// past it; the caller checks what follows. Plain fixed-point texts of at
/// most 15 digits (the formats' usual `3.01559`, `3599.999`) take a one-pass
/// path; anything else is delimited and handed to [`parse_number`].
#[inline(always)]
pub fn scan_number(s: &[u8], json: bool) -> Option<(Parsed, usize)> {
    let n = s.len();
    let mut i = 0;
    let neg = n > 0 && s[0] == b'-';
    i += usize::from(neg);
    let int_start = i;
    let mut mant: u64 = 0;
    while i < n && s[i].is_ascii_digit() {
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(s[i] - b'0'));
        i += 1;
    }
    let int_len = i - int_start;
    let mut frac_len = 0;
    if i < n && s[i] == b'.' {
        i += 1;
        let fs = i;
        while i < n && s[i].is_ascii_digit() {
            mant = mant.wrapping_mul(10).wrapping_add(u64::from(s[i] - b'0'));
            i += 1;
        }
        frac_len = i - fs;
        if frac_len == 0 {
            return slow_scan(s, json);
        }
    }
    let exotic = i < n && matches!(s[i], b'e' | b'E' | b'+' | b'.');
    if exotic || int_len == 0 || int_len + frac_len > 15 || (int_len > 1 && s[int_start] == b'0') {
        return slow_scan(s, json);
    }
    let v = mant as f64 / POW10[frac_len];
    let ticks = mant as i64;
    Some((
        Parsed {
            value: if neg { -v } else { v },
            decimals: frac_len as u8,
            fixed: true,
            ticks: Some(if neg { -ticks } else { ticks }),
        },
        i,
    ))
}

fn slow_scan(s: &[u8], json: bool) -> Option<(Parsed, usize)> {
    let end = s
        .iter()
        .position(|c| !matches!(c, b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E'))
        .unwrap_or(s.len());
    Some((parse_number(&s[..end], json)?, end))
}

fn push_digit(mant: &mut u64, sig: &mut u32, overflow: &mut bool, c: u8) {
    let d = u64::from(c - b'0');
    if *sig == 0 && d == 0 {
        return;
    }
    *sig += 1;
    if *sig > 19 {
        *overflow = true;
        return;
    }
    *mant = *mant * 10 + d;
}

/// Append `v` written in format `f` (see [`NumFormat`]).
pub fn write_num(out: &mut Vec<u8>, v: f64, f: NumFormat) {
    match f {
        NumFormat::Shortest => {
            // Writing into a Vec cannot fail.
            let _ = write!(out, "{v}");
        }
        NumFormat::Fixed(d) => write_fixed(out, v, d),
    }
}

/// Append `v` with `d` decimals, the same text as `format!("{:.d$}", v)`.
pub fn write_fixed(out: &mut Vec<u8>, v: f64, d: u8) {
    let du = usize::from(d);
    if du < POW10.len() && v.is_finite() && v.abs() < 1e15 / POW10[du] {
        let scaled = v * POW10[du];
        let r = scaled.round();
        // Away from a half the product's rounding cannot move the result, so
        // the integer is the exactly rounded digit string.
        if (scaled - r).abs() < 0.25 {
            write_ticks(out, r.abs() as u64, v.is_sign_negative(), d);
            return;
        }
    }
    let _ = write!(out, "{:.*}", du, v);
}

/// Append an integer count of 10^-d units as fixed-point text.
pub fn write_ticks(out: &mut Vec<u8>, mag: u64, neg: bool, d: u8) {
    let mut buf = [0u8; 48];
    let mut len = 0;
    let mut m = mag;
    let du = usize::from(d).min(40);
    loop {
        if len == du && du > 0 {
            buf[len] = b'.';
            len += 1;
        }
        buf[len] = b'0' + (m % 10) as u8;
        len += 1;
        m /= 10;
        if m == 0 && len > du {
            break;
        }
    }
    if neg {
        out.push(b'-');
    }
    out.extend(buf[..len].iter().rev());
}

/// The text of sample `i`'s stamp in a block whose first stamp reads
/// `t0_text` (see [`super::model::Block`]).
pub fn stamp_format(t0_text: &str) -> NumFormat {
    if t0_text.is_empty() {
        return NumFormat::Fixed(3);
    }
    match parse_number(t0_text.as_bytes(), false) {
        Some(p) if p.fixed => NumFormat::Fixed(p.decimals),
        _ => NumFormat::Shortest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fixed_text(v: f64, f: NumFormat) -> String {
        let mut o = Vec::new();
        write_num(&mut o, v, f);
        String::from_utf8(o).unwrap()
    }

    #[test]
    fn parses_plain_decimals_with_shape() {
        let p = parse_number(b"3.00012", true).unwrap();
        assert_eq!(p.value, 3.00012);
        assert_eq!((p.decimals, p.fixed, p.ticks), (5, true, Some(300012)));
        let p = parse_number(b"-0.050", true).unwrap();
        assert_eq!((p.value, p.decimals, p.ticks), (-0.05, 3, Some(-50)));
        assert!(!parse_number(b"1e3", true).unwrap().fixed);
        assert!(!parse_number(b"+1.5", false).unwrap().fixed);
        assert_eq!(
            parse_number(b"4", true).unwrap().format(),
            NumFormat::Fixed(0)
        );
    }

    #[test]
    fn rejects_what_json_rejects() {
        for bad in [
            "", "-", ".5", "5.", "01", "1e", "1e+", "+1", "nan", "inf", "1.2.3", "1,2", " 1",
        ] {
            assert!(parse_number(bad.as_bytes(), true).is_none(), "{bad}");
        }
        assert!(parse_number(b".5", false).is_some());
        assert!(parse_number(b"1e999", false).is_none());
    }

    #[test]
    fn writes_fixed_like_std() {
        for (v, d) in [
            (3.00012, 5u8),
            (0.0, 3),
            (-0.0, 3),
            (240.586, 3),
            (12.5, 0),
            (-1.5, 1),
        ] {
            assert_eq!(
                fixed_text(v, NumFormat::Fixed(d)),
                format!("{:.*}", d as usize, v)
            );
        }
        let mut o = Vec::new();
        write_ticks(&mut o, 5, false, 3);
        assert_eq!(o, b"0.005");
    }

    proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 2000,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6e75_6d66),
            failure_persistence: None,
            ..Default::default()
        })]
        #[test]
        fn parse_matches_std(int in 0u64..100_000, frac in 0u64..10_000_000_000, d in 0usize..11,
                             neg in any::<bool>(), e in proptest::option::of(-30i32..30)) {
            let frac_s = format!("{:010}", frac);
            let mut s = format!("{}{}", if neg { "-" } else { "" }, int);
            if d > 0 { s.push('.'); s.push_str(&frac_s[..d]); }
            if let Some(e) = e { s.push_str(&format!("e{e}")); }
            let p = parse_number(s.as_bytes(), true).unwrap();
            let std: f64 = s.parse().unwrap();
            prop_assert_eq!(p.value.to_bits(), std.to_bits(), "{}", s);
            if p.fixed {
                prop_assert_eq!(fixed_text(p.value, p.format()), s);
            }
        }

        #[test]
        fn scan_agrees_with_parse(int in 0u64..100_000, frac in 0u64..10_000_000_000, d in 0usize..11,
                                  neg in any::<bool>(), tail in "[,\\] \n]?") {
            let frac_s = format!("{:010}", frac);
            let mut s = format!("{}{}", if neg { "-" } else { "" }, int);
            if d > 0 { s.push('.'); s.push_str(&frac_s[..d]); }
            let (p, end) = scan_number(format!("{s}{tail}").as_bytes(), true).unwrap();
            prop_assert_eq!(end, s.len());
            prop_assert_eq!(Some(p), parse_number(s.as_bytes(), true));
        }

        #[test]
        fn scan_of_rows_in_a_buffer(a in 0u64..10_000, b in 0u64..100_000, c in 0u64..1_000_000_000_000,
                                    bytes in proptest::collection::vec(any::<u8>(), 0..12)) {
            // numbers followed by arbitrary bytes: the scanner must stop at
            // the first byte that cannot continue a number
            let text = format!("{a}.{b:05},{c}");
            let mut buf = text.clone().into_bytes();
            buf.extend_from_slice(&bytes);
            let (p, end) = scan_number(&buf, false).unwrap();
            prop_assert_eq!(end, text.find(',').unwrap());
            prop_assert_eq!(p.value, format!("{a}.{b:05}").parse::<f64>().unwrap());
            let (q, end2) = scan_number(&buf[end + 1..], false).unwrap_or((p, usize::MAX));
            let digits = buf[end + 1..].iter().take_while(|x| x.is_ascii_digit()).count();
            let tail_ok = !matches!(buf.get(end + 1 + digits), Some(b'.' | b'e' | b'E' | b'+' | b'-'));
            if tail_ok && digits <= 15 {
                let want: f64 = std::str::from_utf8(&buf[end + 1..end + 1 + digits]).unwrap().parse().unwrap();
                prop_assert_eq!((q.value, end2), (want, digits));
            }
        }

        #[test]
        fn random_bits_round_trip_shortest(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let t = fixed_text(v, NumFormat::Shortest);
            let p = parse_number(t.as_bytes(), true).unwrap();
            prop_assert_eq!(p.value.to_bits(), v.to_bits());
        }

        #[test]
        fn fixed_writer_matches_std(v in -1e6f64..1e6, d in 0u8..9) {
            prop_assert_eq!(fixed_text(v, NumFormat::Fixed(d)), format!("{:.*}", d as usize, v));
        }
    }
}
