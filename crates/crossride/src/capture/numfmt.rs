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

/// Set: the readers take their slower reference paths (byte-at-a-time
/// decimals, the general JSON array loop, zstd through the stream decoder),
/// so that a test can hold the fast paths' results against them on whole
/// files. Off in normal use.
static REFERENCE_PATHS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether the fast paths are on (see [`REFERENCE_PATHS`]).
#[inline]
pub(crate) fn fast_paths() -> bool {
    !REFERENCE_PATHS.load(std::sync::atomic::Ordering::Relaxed)
}

/// Make the capture readers take their reference paths (`true`) or their
/// fast paths (`false`, the default) from now on, in every thread. For the
/// tests that compare the two; never needed otherwise.
#[doc(hidden)]
pub fn use_reference_paths(on: bool) {
    REFERENCE_PATHS.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// Exact powers of ten as integers (10^0 ..= 10^15), for fixed-point digits.
pub(crate) const POW10_U64: [u64; 16] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
    10_000_000_000,
    100_000_000_000,
    1_000_000_000_000,
    10_000_000_000_000,
    100_000_000_000_000,
    1_000_000_000_000_000,
];

/// A plain fixed-point field of exactly `d` decimals at the start of `s`:
/// an optional `-`, 1 to 15 integer digits without a superfluous leading
/// zero, and, when `d > 0`, a point and `d` digits, at most 15 digits in
/// all (the shape [`scan_number`] calls fixed). Returns its digits as one
/// integer, its sign (kept apart so `-0.000` stays negative zero) and its
/// length; None for any other shape, which the caller's general path then
/// judges. What follows the field is the caller's to check.
///
/// The decimals (up to 8) are read as one 8-byte word and turned into their
/// integer with three multiplications (the digits of a row are most of a
/// capture's bytes); [`fixed_digits_bytewise`] is the plain reference it is
/// tested against, and the path taken where fewer than 8 bytes remain.
#[inline(always)]
pub(crate) fn fixed_digits(s: &[u8], d: usize) -> Option<(u64, bool, usize)> {
    let neg = s.first() == Some(&b'-');
    let int_start = usize::from(neg);
    let mut i = int_start;
    let mut int: u64 = 0;
    while let Some(c) = s.get(i).filter(|c| c.is_ascii_digit()) {
        int = int * 10 + u64::from(c - b'0');
        i += 1;
        if i - int_start > 15 {
            return None;
        }
    }
    let int_len = i - int_start;
    if int_len == 0 || int_len + d > 15 || (int_len > 1 && s[int_start] == b'0') {
        return None;
    }
    if d == 0 {
        return Some((int, neg, i));
    }
    if s.get(i) != Some(&b'.') {
        return None;
    }
    let f = i + 1;
    let Some(word) = s.get(f..f + 8).filter(|_| d <= 8) else {
        return fixed_digits_bytewise(s, d);
    };
    let x = u64::from_le_bytes(word.try_into().expect("8 bytes"));
    // the d bytes of the decimals: the first in the lowest byte
    let mask = if d == 8 {
        u64::MAX
    } else {
        (1u64 << (8 * d)) - 1
    };
    let v = x.wrapping_sub(0x3030_3030_3030_3030);
    // every byte of the decimals is '0'..='9': each of v's bytes below 10
    // (no borrow into its high half, and adding 6 does not reach 16)
    let high = 0xF0F0_F0F0_F0F0_F0F0u64;
    if (x & high & mask) != (0x3030_3030_3030_3030 & mask)
        || (v.wrapping_add(0x0606_0606_0606_0606) & high & mask) != 0
    {
        return None;
    }
    // digits moved to the top bytes, zeros (leading digits 0) below them
    let mut y = (v & mask) << (8 * (8 - d));
    y = (y.wrapping_mul(10) + (y >> 8)) & 0x00FF_00FF_00FF_00FF;
    y = (y.wrapping_mul(100) + (y >> 16)) & 0x0000_FFFF_0000_FFFF;
    y = y.wrapping_mul(10000) + (y >> 32);
    let frac = y & 0xFFFF_FFFF;
    Some((int * POW10_U64[d] + frac, neg, f + d))
}

/// The shape of a plain fixed-point field: its sign, its integer digits
/// and its decimals. Rows of a capture repeat their fields' shapes, so a
/// reader can guess the next row's from the last one and check it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shape {
    /// A leading `-`.
    pub neg: bool,
    /// Integer digits (1 or more).
    pub int_len: u8,
    /// Digits after the point (no point when 0).
    pub decimals: u8,
}

impl Shape {
    /// The shape of a field [`fixed_digits`] read as `len` bytes, when
    /// [`FieldPlan`] can plan for it (the field and the byte after it
    /// within 16 bytes).
    #[inline(always)]
    pub fn of(neg: bool, len: usize, decimals: usize) -> Option<Shape> {
        let point = usize::from(decimals > 0);
        let int_len = len.checked_sub(usize::from(neg) + point + decimals)?;
        (int_len >= 1 && len < 16).then_some(Shape {
            neg,
            int_len: int_len as u8,
            decimals: decimals as u8,
        })
    }

    /// Bytes of a field of this shape.
    #[inline(always)]
    pub fn len(self) -> usize {
        let d = usize::from(self.decimals);
        usize::from(self.neg) + usize::from(self.int_len) + usize::from(d > 0) + d
    }
}

/// Eight digit values (0..=9, one a byte, the first in the lowest byte) as
/// their integer.
#[inline(always)]
fn swar8(x: u64) -> u64 {
    let x = (x.wrapping_mul(10) + (x >> 8)) & 0x00FF_00FF_00FF_00FF;
    let x = (x.wrapping_mul(100) + (x >> 16)) & 0x0000_FFFF_0000_FFFF;
    (x.wrapping_mul(10000) + (x >> 32)) & 0xFFFF_FFFF
}

/// How to read a field of one [`Shape`] whose digits and point fit in 8
/// bytes (`3.01470`, `3599.999`): the masks and shifts worked out once
/// for a run of rows, so that each field is one 8-byte load, a few masks
/// and three multiplications.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FieldPlan {
    /// The shape read.
    pub shape: Shape,
    /// Bytes of the sign (0 or 1).
    sign: usize,
    /// The integer digits' bytes of the word.
    lo: u64,
    /// The decimals' bytes, once the word is moved down past the point.
    hi: u64,
    /// Where the point is, in bits from the word's start.
    point_bits: u32,
    /// How far the digits move up to stand as 8 digits, in bits.
    up: u32,
    /// Several integer digits: the first must not be 0.
    multi: bool,
}

impl FieldPlan {
    /// A plan for `shape`; None when its digits and point need more than 8
    /// bytes or it has no decimals (read by [`fixed_digits`] then).
    pub fn of(shape: Shape) -> Option<FieldPlan> {
        let (ni, d) = (usize::from(shape.int_len), usize::from(shape.decimals));
        if ni == 0 || d == 0 || ni + 1 + d > 8 {
            return None;
        }
        let bytes = |n: usize| {
            if n >= 8 {
                u64::MAX
            } else {
                (1u64 << (8 * n)) - 1
            }
        };
        Some(FieldPlan {
            shape,
            sign: usize::from(shape.neg),
            lo: bytes(ni),
            hi: bytes(ni + d) & !bytes(ni),
            point_bits: (8 * ni) as u32,
            up: (8 * (8 - ni - d)) as u32,
            multi: ni > 1,
        })
    }

    /// The field at the start of `s` (at least `shape.len() + 8` bytes)
    /// followed by the byte `then`: its digits as one integer, what
    /// [`fixed_digits`] gives for the same bytes; None when the bytes are
    /// not of this shape.
    #[inline(always)]
    pub fn read(&self, s: &[u8], then: u8) -> Option<u64> {
        if s[self.shape.len()] != then {
            return None;
        }
        self.digits(s)
    }

    /// [`Self::read`] without the byte after the field (the caller's to
    /// check): `s` holds at least `shape.len() + 8` bytes.
    #[inline(always)]
    pub fn digits(&self, s: &[u8]) -> Option<u64> {
        const ONES: u64 = 0x0101_0101_0101_0101;
        let w = u64::from_le_bytes(s[self.sign..self.sign + 8].try_into().expect("8 bytes"));
        let digits = (w & self.lo) | ((w >> 8) & self.hi);
        let mask = self.lo | self.hi;
        let v = digits.wrapping_sub(0x30 * ONES);
        // every digit byte '0'..='9' (high nibble 3, below 10 once '0' is
        // taken), the point and the byte after the field where they belong,
        // no superfluous leading zero
        let ok = (digits & (0xF0 * ONES) & mask) == ((0x30 * ONES) & mask)
            && (v.wrapping_add(0x06 * ONES) & (0xF0 * ONES) & mask) == 0
            && (w >> self.point_bits) as u8 == b'.'
            && (self.sign == 0 || s[0] == b'-')
            && !(self.multi && w as u8 == b'0');
        ok.then(|| swar8((v & mask) << self.up))
    }
}

/// [`fixed_digits`] one byte at a time: the reference it is tested against.
pub(crate) fn fixed_digits_bytewise(s: &[u8], d: usize) -> Option<(u64, bool, usize)> {
    let neg = s.first() == Some(&b'-');
    let mut i = usize::from(neg);
    let int_start = i;
    let mut mant: u64 = 0;
    while let Some(c) = s.get(i).filter(|c| c.is_ascii_digit()) {
        mant = mant * 10 + u64::from(c - b'0');
        i += 1;
        if i - int_start > 15 {
            return None;
        }
    }
    let int_len = i - int_start;
    if int_len == 0 || int_len + d > 15 || (int_len > 1 && s[int_start] == b'0') {
        return None;
    }
    if d > 0 {
        if s.get(i) != Some(&b'.') {
            return None;
        }
        let frac = s.get(i + 1..i + 1 + d)?;
        for &c in frac {
            if !c.is_ascii_digit() {
                return None;
            }
            mant = mant * 10 + u64::from(c - b'0');
        }
        i += 1 + d;
    }
    Some((mant, neg, i))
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

    /// `fast_float2`'s reading of a whole text, as the reference: None when
    /// it refuses the text or reads it as infinite or NaN (which the
    /// formats do not hold, so ours refuses them).
    fn reference(s: &str) -> Option<u64> {
        fast_float2::parse::<f64, _>(s.as_bytes())
            .ok()
            .filter(|v| v.is_finite())
            .map(f64::to_bits)
    }

    #[test]
    fn reference_crate_agrees_on_what_is_refused_and_read() {
        // refused by both (or read by the crate as non-finite only)
        for bad in [
            "", "-", "+", ".", "-.", "e5", "1e", "1e+", "1e-", "1.2.3", " 1", "1 ", "1,2", "0x10",
            "1_000", "--1", "+-1", "-+1", "1ee5", "1e5.5", "inf", "-inf", "nan", "NaN", "infinity",
            "Infinity", "1e999", "-1e400", "1d5", "١",
        ] {
            assert_eq!(parse_number(bad.as_bytes(), false), None, "{bad:?}");
            assert_eq!(parse_number(bad.as_bytes(), true), None, "{bad:?}");
            assert_eq!(reference(bad), None, "{bad:?} read by the crate");
        }
        // read by both outside JSON, refused by JSON's grammar
        for text in ["+1", ".5", "5.", "01", "-.5", "+0.25e1", "00.5"] {
            let p = parse_number(text.as_bytes(), false).expect(text);
            assert_eq!(Some(p.value.to_bits()), reference(text), "{text}");
            assert_eq!(parse_number(text.as_bytes(), true), None, "{text}");
        }
        // the logger's forms, and the edges of the fast path
        for text in [
            "3.00012",
            "-0.00000",
            "0.000",
            "3599.999",
            "2.49910",
            "9007199254740993",
            "123456789012345",
            "1234567890123456",
            "0.1234567890123456789",
            "4.9e-324",
            "1e-400",
            "1.7976931348623157e308",
            "2.2250738585072011e-308",
            "1E5",
            "1e+05",
            "-2.5E-3",
        ] {
            let p = parse_number(text.as_bytes(), false).expect(text);
            assert_eq!(Some(p.value.to_bits()), reference(text), "{text}");
        }
    }

    #[test]
    fn fixed_digits_edges() {
        for (text, d) in [
            ("3.01470,", 5),
            ("-0.00000\n", 5),
            ("3.0147", 4),
            ("12,", 0),
            ("0.12345678,1", 8),
            ("0.1234567,12", 7),
            ("03.00000,1234", 5),
            ("3.0:000,1234", 5),
            ("3.0/000,1234", 5),
            ("3.01470", 6),
            ("999999999999999", 0),
            ("9999999999.99999,", 5),
            ("99999999999.99999,", 5),
            ("-", 0),
            ("-.5000000", 7),
        ] {
            assert_eq!(
                fixed_digits(text.as_bytes(), d),
                fixed_digits_bytewise(text.as_bytes(), d),
                "{text} {d}"
            );
        }
        assert_eq!(fixed_digits(b"3.01470,2", 5), Some((301470, false, 7)));
        assert_eq!(fixed_digits(b"-0.00000\n", 5), Some((0, true, 8)));
    }

    proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 2000,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6666_6c74),
            failure_persistence: None,
            ..Default::default()
        })]
        /// The number forms a logger writes (fixed decimals, signs, an
        /// exponent), read by ours and by `fast_float2`: the same f64, bit
        /// for bit, and the same texts refused. The scanner over a row
        /// agrees with the crate's partial parse (value and length).
        #[test]
        fn parse_matches_the_reference_crate(sign in 0u8..4, int in 0u64..1_000_000, lead in 0u8..4,
                                             frac in 0u64..100_000_000_000, d in 0usize..12,
                                             point in any::<bool>(),
                                             e in proptest::option::of((-330i32..330, 0u8..4)),
                                             tail in "[,\\n\\]]") {
            let frac_s = format!("{:011}", frac);
            let mut s = String::from(["", "-", "+", "-"][usize::from(sign)]);
            if lead != 0 || int != 0 {
                s.push_str(&int.to_string());
            }
            if lead == 1 {
                s.insert(usize::from(sign % 2 == 1 || sign == 2), '0');
            }
            if d > 0 || point {
                s.push('.');
                s.push_str(&frac_s[..d.min(11)]);
            }
            if let Some((x, style)) = e {
                s.push_str(["e", "E", "e+", "E-"][usize::from(style)]);
                s.push_str(&x.unsigned_abs().to_string());
            }
            let want = reference(&s);
            for json in [false, true] {
                match parse_number(s.as_bytes(), json) {
                    Some(p) => prop_assert_eq!(Some(p.value.to_bits()), want, "{} json={}", s, json),
                    None if json => {}
                    None => prop_assert_eq!(want, None, "{} refused", s),
                }
            }
            let row = format!("{s}{tail}");
            if let Some((p, len)) = scan_number(row.as_bytes(), false) {
                let (v, n) = fast_float2::parse_partial::<f64, _>(row.as_bytes()).unwrap();
                prop_assert_eq!((p.value.to_bits(), len), (v.to_bits(), n), "{}", row);
            }
        }

        /// Random f64s in Rust's shortest and exponent forms: ours and the
        /// crate give the bits back.
        #[test]
        fn random_bits_match_the_reference_crate(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            for t in [format!("{v}"), format!("{v:e}"), format!("{v:.5}")] {
                let p = parse_number(t.as_bytes(), false).unwrap();
                prop_assert_eq!(Some(p.value.to_bits()), reference(&t), "{}", t);
            }
        }

        /// The eight-bytes-at-a-time decimals against the byte loop, on
        /// texts near the shape (digits, and the bytes beside '0' and '9').
        #[test]
        fn fixed_digits_matches_bytewise(text in "-?[0-9]{0,17}[.]?[0-9/:;?]{0,10}[,\\n]?[0-9]{0,8}",
                                         bytes in proptest::collection::vec(any::<u8>(), 0..20),
                                         d in 0usize..12) {
            prop_assert_eq!(fixed_digits(text.as_bytes(), d), fixed_digits_bytewise(text.as_bytes(), d), "{}", text);
            prop_assert_eq!(fixed_digits(&bytes, d), fixed_digits_bytewise(&bytes, d));
            let mut padded = text.clone().into_bytes();
            padded.extend_from_slice(&bytes);
            prop_assert_eq!(fixed_digits(&padded, d), fixed_digits_bytewise(&padded, d));
        }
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
