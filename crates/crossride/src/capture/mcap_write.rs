//! Writing a capture as MCAP ([`write_mcap`], [`write_mcap_bytes`]): chunked,
//! zstd by default, the JSON Schemas of `schemas/` embedded, the
//! `crossride.capture` metadata, `/accel` blocks of 100 samples and
//! `/gps/nmea` sentences in log-time order, and `/gps/fix`
//! (`foxglove.LocationFix`, JSON) from the valid fixes of the NMEA layer so
//! that Foxglove's map shows the drive.
use super::assemble::{sample_time, stamp_text};
use super::csv::check_block;
use super::error::{CaptureError, CaptureResult};
use super::json::{write_accel, write_nmea};
use super::mcap_read::{ACCEL_TOPIC, META_NAME, NMEA_TOPIC};
use super::meta;
use super::model::{Block, Capture};
use super::numfmt::parse_number;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

/// JSON Schema of `/accel` messages.
pub const ACCEL_SCHEMA: &str = include_str!("../../../../schemas/crossride.AccelBlock.json");
/// JSON Schema of `/gps/nmea` messages.
pub const NMEA_SCHEMA: &str = include_str!("../../../../schemas/crossride.NmeaSentence.json");
/// JSON Schema of the `crossride.capture` metadata (as a JSON object).
pub const META_SCHEMA: &str = include_str!("../../../../schemas/crossride.capture-metadata.json");
/// Foxglove's published `foxglove.LocationFix` JSON Schema.
pub const LOCATION_FIX_SCHEMA: &str = include_str!("../../../../schemas/foxglove.LocationFix.json");

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum McapCompression {
    /// zstd (default).
    #[default]
    Zstd,
    /// lz4.
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// How to write an MCAP capture.
#[derive(Clone, Debug, PartialEq)]
pub struct McapWriteOptions {
    /// Chunk compression.
    pub compression: McapCompression,
    /// Target uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// Samples per `/accel` message (1..=10000; the logger writes 100).
    pub block_samples: usize,
    /// Also write `/gps/fix` (`foxglove.LocationFix`) from the decoded fixes.
    pub gps_fix: bool,
}

impl Default for McapWriteOptions {
    fn default() -> Self {
        McapWriteOptions {
            compression: McapCompression::Zstd,
            chunk_size: 1 << 20,
            block_samples: 100,
            gps_fix: true,
        }
    }
}

fn mcap_err(file: &str, e: mcap::McapError) -> CaptureError {
    CaptureError::Unwritable {
        file: file.to_string(),
        detail: e.to_string(),
    }
}

/// Logger start as ns since the epoch (0 when it does not parse).
pub fn logger_start_ns(cap: &Capture) -> i128 {
    chrono::DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .ok()
        .and_then(|d| d.timestamp_nanos_opt())
        .map_or(0, i128::from)
}

/// `log_time` of a message at logger time `t_s`.
pub fn log_time_ns(start_ns: i128, t_s: f64) -> u64 {
    // float -> int casts saturate; the sum must not overflow either
    let ns = start_ns.saturating_add((t_s * 1e9).round() as i128);
    ns.clamp(0, i128::from(u64::MAX)) as u64
}

/// Topic of the decoded fixes.
pub const FIX_TOPIC: &str = "/gps/fix";

/// Assumed 1-sigma horizontal error at HDOP 1, m (the receiver's < 3 m
/// accuracy read as a 95 % radius: 3 / 2.45).
const UERE_M: f64 = 1.22;

/// One message to write, in time order.
enum Out<'a> {
    Accel {
        block: &'a Block,
        from: usize,
        to: usize,
    },
    Nmea(usize, f64),
    Fix(&'a super::nmea::Fix),
    /// A message of a foreign channel: channel index, message index.
    Foreign(usize, usize),
}

/// A `foxglove.LocationFix` message for a fix.
pub fn location_fix_json(f: &super::nmea::Fix) -> serde_json::Value {
    let (cov, cov_type) = match f.hdop {
        Some(h) => {
            let var_h = (h * UERE_M).powi(2);
            let var_v = (2.0 * h * UERE_M).powi(2);
            ([var_h, 0.0, 0.0, 0.0, var_h, 0.0, 0.0, 0.0, var_v], 1)
        }
        None => ([0.0; 9], 0),
    };
    let mut v = serde_json::json!({
        "timestamp": {
            "sec": f.utc.timestamp().max(0),
            "nsec": f.utc.timestamp_subsec_nanos().min(999_999_999),
        },
        "frame_id": "gps",
        "latitude": f.lat_deg,
        "longitude": f.lon_deg,
        "altitude": f.alt_m.unwrap_or(0.0),
        "position_covariance": cov,
        "position_covariance_type": cov_type,
    });
    if let Some(c) = f.course_deg {
        v["heading"] = serde_json::json!(c.to_radians());
    }
    v
}

fn plan<'a>(
    cap: &'a Capture,
    fixes: &'a [super::nmea::Fix],
    opts: &McapWriteOptions,
) -> CaptureResult<Vec<(f64, Out<'a>)>> {
    let rate = cap.meta.sample_rate_hz;
    let n = opts.block_samples.clamp(1, super::json::MAX_BLOCK);
    let mut out = Vec::new();
    for b in &cap.blocks {
        check_block(cap, b)?;
        for from in (0..b.len()).step_by(n) {
            let to = (from + n).min(b.len());
            out.push((
                sample_time(b.t0_s, from, rate),
                Out::Accel { block: b, from, to },
            ));
        }
    }
    for (i, t) in nmea_stamps(cap).into_iter().enumerate() {
        out.push((t, Out::Nmea(i, t)));
    }
    let start_ns = logger_start_ns(cap);
    for (ci, c) in cap.foreign.iter().enumerate() {
        for (mi, m) in c.messages.iter().enumerate() {
            let t = (i128::from(m.log_time) - start_ns) as f64 * 1e-9;
            out.push((t, Out::Foreign(ci, mi)));
        }
    }
    for f in fixes {
        if let (true, Some(t)) = (f.valid, f.t_s) {
            out.push((t, Out::Fix(f)));
        }
    }
    // stable: equal times keep accel before NMEA and file order
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// The logger stamp of every NMEA line, for MCAP's `/gps/nmea`, which
/// needs one: a line's own, else that of the nearest stamped line before it
/// (after it, at the start), else, in a plain log, the UTC time of day in
/// the sentence (or in the last sentence that had one) on the logger's
/// clock (`logger_start_utc`). [`unstamped_lines`] counts those given one.
pub fn nmea_stamps(cap: &Capture) -> Vec<f64> {
    let first = cap.nmea.iter().find_map(|l| l.t_s);
    let start = chrono::DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc).ok();
    let mut last: Option<f64> = None;
    cap.nmea
        .iter()
        .map(|l| {
            let t = match (l.t_s, last, first) {
                (Some(t), _, _) => t,
                (None, Some(t), _) => t,
                (None, None, Some(t)) => t,
                (None, None, None) => utc_stamp(&l.sentence, start).unwrap_or(0.0),
            };
            if l.t_s.is_some() || first.is_none() {
                last = Some(t);
            }
            t
        })
        .collect()
}

/// How many NMEA lines have no logger stamp of their own.
pub fn unstamped_lines(cap: &Capture) -> usize {
    cap.nmea.iter().filter(|l| l.t_s.is_none()).count()
}

/// The time of day of a sentence (`hhmmss.ss` in its first field) as
/// seconds after `logger_start_utc`, within the day.
fn utc_stamp(sentence: &str, start: Option<chrono::DateTime<chrono::FixedOffset>>) -> Option<f64> {
    use chrono::Timelike;
    let field = sentence.split(',').nth(1)?;
    let tod = super::nmea::sentence::time_of_day(field).ok()??;
    let start = start?.with_timezone(&chrono::Utc);
    let s = f64::from(tod.num_seconds_from_midnight()) + f64::from(tod.nanosecond()) * 1e-9;
    let s0 = f64::from(start.num_seconds_from_midnight()) + f64::from(start.nanosecond()) * 1e-9;
    Some((s - s0).rem_euclid(86_400.0))
}

fn metadata_record(cap: &Capture) -> mcap::records::Metadata {
    mcap::records::Metadata {
        name: META_NAME.into(),
        metadata: metadata_map(cap),
    }
}

/// The `crossride.capture` metadata of `cap` as its key/value pairs (the
/// MCAP metadata record's, and the live accelerometer stream's header).
pub fn metadata_map(cap: &Capture) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let version = cap.meta.raw.get("format_version").cloned();
    m.insert(
        "format_version".into(),
        version.unwrap_or_else(|| "1".into()),
    );
    for (k, v) in meta::meta_pairs(&cap.meta) {
        m.insert(k, v);
    }
    for (name, s) in [("seat", &cap.seat), ("floor", &cap.floor)] {
        if let Some(s) = s {
            for (k, v) in meta::sensor_pairs(s, false) {
                m.insert(format!("{name}.{k}"), v);
            }
        }
    }
    m
}

/// A capture written message by message ([`write_mcap_to`] writes a whole
/// capture with it; the live recorder, as the data arrive): the
/// metadata, schemas and channels first, then `/accel` blocks and
/// `/gps/nmea` sentences with exactly the bytes [`write_mcap_to`] gives
/// them. [`StreamWriter::cut_chunk`] ends the chunk being filled and
/// flushes the writer, so a reader gets everything up to there whatever
/// happens to the writer afterwards.
pub struct StreamWriter<W: Write + Seek> {
    wr: mcap::Writer<W>,
    file: String,
    start_ns: i128,
    rate_hz: f64,
    rate_text: String,
    accel: u16,
    nmea: u16,
    fix: u16,
    foreign: Vec<u16>,
    seq: [u32; 3],
    buf: Vec<u8>,
    t0: Vec<u8>,
}

impl<W: Write + Seek> StreamWriter<W> {
    /// Start a capture with `cap`'s metadata, sensors and foreign channels
    /// (its samples and sentences are not written); `fix_channel` adds
    /// `/gps/fix`.
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn begin(
        cap: &Capture,
        w: W,
        opts: &McapWriteOptions,
        fix_channel: bool,
    ) -> CaptureResult<Self> {
        let file = cap.source.clone();
        let e = |x| mcap_err(&file, x);
        let compression = match opts.compression {
            McapCompression::Zstd => Some(mcap::Compression::Zstd),
            McapCompression::Lz4 => Some(mcap::Compression::Lz4),
            McapCompression::None => None,
        };
        let mut wr = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(opts.chunk_size))
            .profile("")
            .library(concat!("crossride/", env!("CARGO_PKG_VERSION")))
            .create(w)
            .map_err(e)?;
        wr.write_metadata(&metadata_record(cap)).map_err(e)?;
        let none = BTreeMap::new();
        let accel_schema = wr
            .add_schema(
                "crossride.AccelBlock",
                "jsonschema",
                ACCEL_SCHEMA.as_bytes(),
            )
            .map_err(e)?;
        let accel = wr
            .add_channel(accel_schema, ACCEL_TOPIC, "json", &none)
            .map_err(e)?;
        let nmea_schema = wr
            .add_schema(
                "crossride.NmeaSentence",
                "jsonschema",
                NMEA_SCHEMA.as_bytes(),
            )
            .map_err(e)?;
        let nmea = wr
            .add_channel(nmea_schema, NMEA_TOPIC, "json", &none)
            .map_err(e)?;
        let fix = if fix_channel {
            let id = wr
                .add_schema(
                    "foxglove.LocationFix",
                    "jsonschema",
                    LOCATION_FIX_SCHEMA.as_bytes(),
                )
                .map_err(e)?;
            wr.add_channel(id, FIX_TOPIC, "json", &none).map_err(e)?
        } else {
            0
        };
        let mut foreign = Vec::with_capacity(cap.foreign.len());
        for c in &cap.foreign {
            let schema = match &c.schema {
                Some((name, enc, data)) => wr.add_schema(name, enc, data).map_err(e)?,
                None => 0,
            };
            foreign.push(
                wr.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                    .map_err(e)?,
            );
        }
        Ok(StreamWriter {
            wr,
            start_ns: logger_start_ns(cap),
            rate_hz: cap.meta.sample_rate_hz,
            rate_text: meta::rate_text(&cap.meta),
            file,
            accel,
            nmea,
            fix,
            foreign,
            seq: [0; 3],
            buf: Vec::with_capacity(4096),
            t0: Vec::with_capacity(32),
        })
    }

    fn err(&self, x: mcap::McapError) -> CaptureError {
        mcap_err(&self.file, x)
    }

    fn put(&mut self, k: usize, channel_id: u16, t_s: f64) -> CaptureResult<()> {
        let t = log_time_ns(self.start_ns, t_s);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.seq[k],
            log_time: t,
            publish_time: t,
        };
        self.seq[k] += 1;
        let r = self.wr.write_to_known_channel(&header, &self.buf);
        r.map_err(|x| self.err(x))
    }

    /// One `/accel` message: samples `from..to` of `block`.
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn accel(&mut self, block: &Block, from: usize, to: usize) -> CaptureResult<()> {
        self.buf.clear();
        self.t0.clear();
        stamp_text(&mut self.t0, block, from, self.rate_hz);
        let t_s = text_value(&self.t0).unwrap_or(sample_time(block.t0_s, from, self.rate_hz));
        write_accel(
            &mut self.buf,
            &self.t0,
            &self.rate_text,
            (&block.seat_v[from..to], block.seat_fmt),
            (&block.floor_v[from..to], block.floor_fmt),
        );
        self.put(0, self.accel, t_s)
    }

    /// One `/gps/nmea` message, stamped `t_text` (its value `t_s`).
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn nmea(&mut self, t_text: &str, t_s: f64, sentence: &str) -> CaptureResult<()> {
        self.buf.clear();
        write_nmea(&mut self.buf, t_text, sentence);
        self.put(1, self.nmea, t_s)
    }

    /// One `/gps/fix` message (needs the channel: [`StreamWriter::begin`]).
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn fix(&mut self, f: &super::nmea::Fix) -> CaptureResult<()> {
        self.buf.clear();
        self.buf
            .extend_from_slice(location_fix_json(f).to_string().as_bytes());
        self.put(2, self.fix, f.t_s.unwrap_or(0.0))
    }

    /// A foreign channel's message, as it was: its own times and sequence.
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn foreign(
        &mut self,
        channel: usize,
        m: &super::model::ForeignMessage,
    ) -> CaptureResult<()> {
        let header = mcap::records::MessageHeader {
            channel_id: self.foreign[channel],
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        let r = self.wr.write_to_known_channel(&header, &m.data);
        r.map_err(|x| self.err(x))
    }

    /// End the chunk being filled and flush the writer (a file wrapper
    /// whose `flush` syncs makes the chunk durable).
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn cut_chunk(&mut self) -> CaptureResult<()> {
        let r = self.wr.flush();
        r.map_err(|x| self.err(x))
    }

    /// Write the summary and footer; the writer back.
    ///
    /// # Errors
    /// [`CaptureError::Unwritable`] when the writer fails.
    pub fn finish(mut self) -> CaptureResult<W> {
        let r = self.wr.finish();
        r.map_err(|x| self.err(x))?;
        Ok(self.wr.into_inner())
    }
}

/// Write a capture as MCAP into any seekable writer.
pub fn write_mcap_to<W: Write + Seek>(
    cap: &Capture,
    w: W,
    opts: &McapWriteOptions,
) -> CaptureResult<W> {
    let fixes = if opts.gps_fix {
        cap.gps_report().fixes
    } else {
        Vec::new()
    };
    let fix_channel = fixes.iter().any(|f| f.valid && f.t_s.is_some());
    let mut sw = StreamWriter::begin(cap, w, opts, fix_channel)?;
    for (_, item) in plan(cap, &fixes, opts)? {
        match item {
            Out::Accel { block, from, to } => sw.accel(block, from, to)?,
            Out::Nmea(i, t_s) => {
                let l = &cap.nmea[i];
                let text = match (&l.t_text, l.t_s) {
                    (Some(t), Some(_)) => t.clone(),
                    _ => format!("{t_s}"),
                };
                sw.nmea(&text, t_s, &l.sentence)?;
            }
            Out::Fix(f) => sw.fix(f)?,
            Out::Foreign(ci, mi) => sw.foreign(ci, &cap.foreign[ci].messages[mi])?,
        }
    }
    sw.finish()
}

fn text_value(t: &[u8]) -> Option<f64> {
    parse_number(t, true).map(|p| p.value)
}

/// The MCAP bytes of a capture.
pub fn write_mcap_bytes(cap: &Capture, opts: &McapWriteOptions) -> CaptureResult<Vec<u8>> {
    let c = write_mcap_to(cap, std::io::Cursor::new(Vec::new()), opts)?;
    Ok(c.into_inner())
}

/// Write a capture to an `.mcap` file.
pub fn write_mcap(cap: &Capture, path: &Path, opts: &McapWriteOptions) -> CaptureResult<()> {
    let name = path.to_string_lossy().into_owned();
    super::csv::create_parent(&name)?;
    let mut f = crate::safe_io::atomic_create(path).map_err(|e| CaptureError::io(&name, e))?;
    let written = write_mcap_to(
        cap,
        std::io::BufWriter::with_capacity(1 << 20, &mut f),
        opts,
    )
    .and_then(|w| {
        w.into_inner()
            .map(|_| ())
            .map_err(|e| CaptureError::io(&name, e.into_error()))
    });
    if let Err(e) = written {
        // the MCAP writer names the capture it was given, not the file that
        // failed: a disk error is the output's
        return Err(f.first_error().map_or(e, |io| CaptureError::io(&name, io)));
    }
    f.commit().map_err(|e| CaptureError::io(&name, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_time_is_logger_start_plus_stamp_and_saturates() {
        // 2021-06-14T09:30:02Z = 1623663002 s since the epoch
        let start = 1_623_663_002_000_000_000i128;
        assert_eq!(log_time_ns(start, 0.647), 1_623_663_002_647_000_000);
        assert_eq!(log_time_ns(start, 1e300), u64::MAX);
        assert_eq!(log_time_ns(0, -5.0), 0);
    }
}
