//! The lines of the two live streams (docs/live.md, `schemas/`): the
//! logger's accelerometer stream, one JSON object per line (a header with
//! the capture's metadata, then `crossride.AccelBlock`s exactly as on the
//! MCAP `/accel` topic), and the receiver's NMEA, one sentence per line.
//! Parsers of one line each; the caller reads the lines.
use crate::capture::json::{parse_accel, write_accel, AccelMsg};
use crate::capture::mcap_write::metadata_map;
use crate::capture::{meta, Block, Capture};
use std::collections::BTreeMap;

/// Longest line either stream may send, bytes: a block of 10 000 samples
/// of two channels fits several times; a longer line is damage, not data.
pub const MAX_LINE: usize = 1 << 20;

/// Longest NMEA sentence taken, bytes (NMEA 0183 allows 82; receivers'
/// proprietary sentences run longer, but not this long).
pub const MAX_SENTENCE: usize = 1024;

/// The header line's one key.
pub const HEADER_KEY: &str = "crossride.capture";

/// A line of the accelerometer stream.
#[derive(Clone, Debug, PartialEq)]
pub enum AccelLine {
    /// The header: the `crossride.capture` metadata, key by key (as the
    /// MCAP metadata record holds it).
    Header(BTreeMap<String, String>),
    /// A block of samples.
    Block(AccelMsg),
}

fn trim(line: &[u8]) -> &[u8] {
    let end = line
        .iter()
        .rposition(|c| !c.is_ascii_whitespace())
        .map_or(0, |i| i + 1);
    let start = line[..end]
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(end);
    &line[start..end]
}

/// Parse one line of the accelerometer stream.
///
/// # Errors
/// A line that is neither a header nor a block, with the reason.
pub fn parse_accel_line(line: &[u8]) -> Result<AccelLine, String> {
    let l = trim(line);
    if l.len() > MAX_LINE {
        return Err(format!("line of {} bytes (at most {MAX_LINE})", l.len()));
    }
    if l.starts_with(b"{\"crossride.capture\"") {
        let v: serde_json::Value =
            serde_json::from_slice(l).map_err(|e| format!("bad header JSON: {e}"))?;
        let obj = v[HEADER_KEY]
            .as_object()
            .ok_or("the header's crossride.capture is not an object")?;
        let mut map = BTreeMap::new();
        for (k, v) in obj {
            let text = match v {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Number(n) => n.to_string(),
                _ => return Err(format!("header key {k} is not a string or number")),
            };
            map.insert(k.clone(), text);
        }
        return Ok(AccelLine::Header(map));
    }
    parse_accel(l).map(AccelLine::Block)
}

/// Parse one line of the NMEA stream: the sentence, without its line
/// end. Whether it is a good sentence (checksum, fields) the NMEA layer
/// judges later, as for a file log; here only what is not a sentence at
/// all is refused.
///
/// # Errors
/// An empty line, one not starting with `$` or `!`, not ASCII, or longer
/// than [`MAX_SENTENCE`].
pub fn parse_nmea_line(line: &[u8]) -> Result<String, String> {
    let l = trim(line);
    if l.is_empty() {
        return Err("empty line".into());
    }
    if l.len() > MAX_SENTENCE {
        return Err(format!(
            "line of {} bytes (at most {MAX_SENTENCE})",
            l.len()
        ));
    }
    if !(l[0] == b'$' || l[0] == b'!') || !l.is_ascii() || l.iter().any(|c| c.is_ascii_control()) {
        return Err("not an NMEA sentence".into());
    }
    Ok(String::from_utf8_lossy(l).into_owned())
}

/// The header line of `cap`'s accelerometer stream (no line end).
pub fn header_line(cap: &Capture) -> String {
    let map = metadata_map(cap);
    serde_json::json!({ HEADER_KEY: map }).to_string()
}

/// The line of samples `from..to` of `block` (no line end): the bytes
/// the MCAP writer gives the `/accel` message.
pub fn block_line(cap: &Capture, block: &Block, from: usize, to: usize) -> Vec<u8> {
    let rate = cap.meta.sample_rate_hz;
    let mut t0 = Vec::with_capacity(32);
    crate::capture::assemble::stamp_text(&mut t0, block, from, rate);
    let mut out = Vec::with_capacity(32 * (to - from) + 64);
    write_accel(
        &mut out,
        &t0,
        &meta::rate_text(&cap.meta),
        (&block.seat_v[from..to], block.seat_fmt),
        (&block.floor_v[from..to], block.floor_fmt),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_and_a_block_read_back() {
        let cap = crate::capture::read_csv_text(
            b"# crossride capture v1\n# logger_start_utc=2024-06-14T08:01:12.245Z\n# sample_rate_hz=1000\n# channel=seat sensitivity_mv_per_g=508.0 zero_g_v=2.5051 range_g=4 axis=z location=seat_surface\n# channel=floor sensitivity_mv_per_g=486.1 zero_g_v=2.4902 range_g=4 axis=z location=floor\nt_s,seat_v,floor_v\n0.000,2.5051,2.9902\n0.001,2.51,2.99\n",
            None,
            "x",
        )
        .unwrap();
        match parse_accel_line(header_line(&cap).as_bytes()).unwrap() {
            AccelLine::Header(m) => {
                assert_eq!(m["sample_rate_hz"], "1000");
                assert_eq!(m["seat.sensitivity_mv_per_g"], "508.0");
            }
            other => panic!("{other:?}"),
        }
        let line = block_line(&cap, &cap.blocks[0], 0, 2);
        match parse_accel_line(&line).unwrap() {
            AccelLine::Block(b) => {
                assert_eq!(b.seat_v, cap.blocks[0].seat_v);
                assert_eq!(b.floor_v, cap.blocks[0].floor_v);
                assert_eq!(b.t0_text, "0.000");
            }
            other => panic!("{other:?}"),
        }
        assert!(parse_accel_line(b"{\"t0_s\":1}").is_err());
        assert!(parse_accel_line(b"garbage").is_err());
    }

    #[test]
    fn nmea_lines_are_sentences_or_refused() {
        assert_eq!(
            parse_nmea_line(b"$GPRMC,1,2*00\r\n").unwrap(),
            "$GPRMC,1,2*00"
        );
        assert!(parse_nmea_line(b"\r\n").is_err());
        assert!(parse_nmea_line(b"{\"class\":\"TPV\"}").is_err());
        assert!(parse_nmea_line(&[b'$'; 2000]).is_err());
        assert!(parse_nmea_line(b"$GP\x01RMC").is_err());
    }
}
