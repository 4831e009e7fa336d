//! Reading an MCAP capture from bytes ([`read_mcap_bytes`]), leniently: a
//! file cut by a power loss gives every complete message before the cut and
//! a [`DefectKind::Truncated`]; a chunk that fails to decode (bad CRC,
//! corrupt compressed data) is skipped with a [`DefectKind::CorruptRecord`]
//! naming the time span lost; a file that is not a capture gives
//! [`CaptureError::NotACapture`] listing its topics.
//!
//! Top-level framing and record bodies are parsed by [`super::mcap_raw`];
//! compressed chunks are decoded by the `mcap` crate's sans-io
//! [`LinearReader`](mcap::sans_io::LinearReader), which streams records out of
//! a chunk (so a cut chunk still yields its complete records) and caps record
//! sizes. Chunks are decoded in parallel windows with rayon.
use super::assemble::{Assembler, Run};
use super::error::{CaptureError, CaptureResult};
use super::json::{parse_accel_into, parse_nmea, AccelHead};
use super::mcap_raw::{self as raw, op, RecordRef};
use super::meta;
use super::model::{Capture, Defect, DefectKind, NmeaLine};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::{BTreeMap, HashMap};

/// Largest record accepted inside a chunk (a crafted length cannot make the
/// decoder buffer more).
pub const MAX_RECORD: usize = 64 << 20;

/// Most samples per channel reserved up front from size estimates.
const MAX_RESERVE: usize = 20_000_000;

/// Topic and schema names of a capture.
pub const ACCEL_TOPIC: &str = "/accel";
/// NMEA topic.
pub const NMEA_TOPIC: &str = "/gps/nmea";
/// Metadata record name.
pub const META_NAME: &str = "crossride.capture";

#[derive(Clone, Debug)]
struct Chan {
    topic: String,
    schema_id: u16,
    encoding: String,
}

#[derive(Default, Clone)]
struct Registry {
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, Chan>,
}

impl Registry {
    fn record(&mut self, opcode: u8, body: &[u8]) {
        match opcode {
            op::SCHEMA => {
                if let Some(s) = raw::schema(body) {
                    self.schemas.entry(s.id).or_insert(s.name);
                }
            }
            op::CHANNEL => {
                if let Some(c) = raw::channel(body) {
                    self.channels.entry(c.id).or_insert(Chan {
                        topic: c.topic,
                        schema_id: c.schema_id,
                        encoding: c.message_encoding,
                    });
                }
            }
            _ => {}
        }
    }

    fn kind(&self, id: u16) -> Option<Kind> {
        let c = self.channels.get(&id)?;
        Some(match c.topic.as_str() {
            ACCEL_TOPIC if c.encoding == "json" => Kind::Accel,
            NMEA_TOPIC if c.encoding == "json" => Kind::Nmea,
            _ => Kind::Other,
        })
    }

    fn topics(&self) -> Vec<String> {
        let mut t: Vec<String> = self
            .channels
            .values()
            .map(|c| {
                let schema = self.schemas.get(&c.schema_id).map_or("", String::as_str);
                format!("{} ({}, {})", c.topic, schema, c.encoding)
            })
            .collect();
        t.sort();
        t.dedup();
        t
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Accel,
    Nmea,
    Other,
}

enum Item {
    Accel(AccelHead, u32, usize),
    Nmea(f64, String, String),
    Unresolved(u16, Vec<u8>, u32, u64),
    /// Why, sequence number, log time (ns).
    Bad(String, u32, u64),
}

/// Samples of a chunk's blocks (seat, floor), one allocation per chunk.
type Buffers = (Vec<f64>, Vec<f64>);

/// What one chunk (or the top-level messages) gave.
struct ChunkOut {
    samples: Buffers,
    offset: u64,
    header: Option<raw::ChunkHeader>,
    records: Vec<(u8, Vec<u8>)>,
    items: Vec<Item>,
    /// The chunk failed to decode: why.
    error: Option<String>,
    /// The input ended inside the chunk.
    cut: bool,
}

fn message_item(reg: &Registry, m: raw::MessageRec, bufs: &mut Buffers) -> Option<Item> {
    Some(match reg.kind(m.channel_id) {
        Some(Kind::Accel) => match parse_accel_into(m.data, &mut bufs.0, &mut bufs.1) {
            Ok(a) => Item::Accel(a, m.sequence, m.data.len()),
            Err(e) => Item::Bad(e, m.sequence, m.log_time),
        },
        Some(Kind::Nmea) => match parse_nmea(m.data) {
            Ok((t, text, s)) => Item::Nmea(t, text, s),
            Err(e) => Item::Bad(e, m.sequence, m.log_time),
        },
        Some(Kind::Other) => return None,
        None => Item::Unresolved(m.channel_id, m.data.to_vec(), m.sequence, m.log_time),
    })
}

/// Handle one record found inside a chunk.
fn inner_record(out: &mut ChunkOut, reg: &mut Registry, opcode: u8, data: &[u8]) {
    match opcode {
        op::SCHEMA | op::CHANNEL => {
            reg.record(opcode, data);
            out.records.push((opcode, data.to_vec()));
        }
        op::MESSAGE => match raw::message(data) {
            Some(m) => {
                let item = message_item(reg, m, &mut out.samples);
                out.items.extend(item);
            }
            None => out
                .items
                .push(Item::Bad("short message record".into(), 0, 0)),
        },
        _ => {}
    }
}

fn decode_chunk(rec: RecordRef, known: &Registry) -> ChunkOut {
    let mut out = ChunkOut {
        samples: Default::default(),
        offset: rec.offset,
        header: raw::chunk_header(rec.body),
        records: Vec::new(),
        items: Vec::new(),
        error: None,
        cut: !rec.complete,
    };
    let Some(h) = out.header.clone() else {
        out.error = Some("chunk header cut or malformed".into());
        return out;
    };
    let mut reg = Registry {
        schemas: known.schemas.clone(),
        channels: known.channels.clone(),
    };
    let records_len = rec.body.len().saturating_sub(h.header_len);
    if h.compression.is_empty() {
        let start = h.header_len;
        let end = start.saturating_add(h.compressed_size.min(records_len as u64) as usize);
        let data = rec.body.get(start..end).unwrap_or(&[]);
        for r in raw::records(data, 0) {
            if r.complete {
                inner_record(&mut out, &mut reg, r.opcode, r.body);
            } else {
                out.cut = true;
            }
        }
        return out;
    }
    // Feed the chunk record as written (opcode, claimed length, body) to the
    // sans-io reader; a panic inside it must not take the program down.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        stream_chunk(&rec, &mut out, &mut reg)
    }));
    match result {
        Ok(Ok(())) => {}
        Ok(Err(e)) if out.cut && matches!(e, mcap::McapError::UnexpectedEof) => {}
        Ok(Err(e)) => out.error = Some(e.to_string()),
        Err(_) => out.error = Some("chunk decoder failed".into()),
    }
    out
}

fn stream_chunk(rec: &RecordRef, out: &mut ChunkOut, reg: &mut Registry) -> mcap::McapResult<()> {
    let mut framed = Vec::with_capacity(9);
    framed.push(op::CHUNK);
    framed.extend_from_slice(&rec.claimed_len.to_le_bytes());
    let mut input: [&[u8]; 2] = [&framed, rec.body];
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(MAX_RECORD),
    );
    while let Some(ev) = reader.next_event() {
        match ev? {
            LinearReadEvent::ReadRequest(n) => {
                let src = if input[0].is_empty() {
                    &mut input[1]
                } else {
                    &mut input[0]
                };
                let k = n.min(src.len());
                reader.insert(k).copy_from_slice(&src[..k]);
                reader.notify_read(k);
                *src = &src[k..];
            }
            LinearReadEvent::Record { opcode, data } => inner_record(out, reg, opcode, data),
        }
    }
    Ok(())
}

/// Read an MCAP capture from its bytes (no I/O). `name` names the file in
/// messages.
///
/// # Errors
/// [`CaptureError::BadMcap`] when the bytes are not MCAP;
/// [`CaptureError::NotACapture`] when no `/accel` channel or no
/// `crossride.capture` metadata was found; metadata and time errors as for CSV.
pub fn read_mcap_bytes(bytes: &[u8], name: &str) -> CaptureResult<Capture> {
    if bytes.len() < 8 || &bytes[..8] != raw::MAGIC {
        return Err(CaptureError::BadMcap {
            file: name.into(),
            offset: 0,
            detail: "not an MCAP file (no MCAP magic)".into(),
        });
    }
    let recs = raw::records(&bytes[8..], 8);
    let mut reg = Registry::default();
    let mut meta_map: Option<BTreeMap<String, String>> = None;
    let mut footer = false;
    for r in recs.iter().filter(|r| r.complete) {
        match r.opcode {
            op::SCHEMA | op::CHANNEL => reg.record(r.opcode, r.body),
            op::METADATA => {
                if let Some((n, pairs)) = raw::metadata(r.body) {
                    if n == META_NAME && meta_map.is_none() {
                        meta_map = Some(pairs.into_iter().collect());
                    }
                }
            }
            op::FOOTER => footer = true,
            _ => {}
        }
    }
    let cut = recs.iter().find(|r| !r.complete).map(|r| r.offset);
    let mut st = ReadState::new(name);
    let chunks: Vec<&RecordRef> = recs.iter().filter(|r| r.opcode == op::CHUNK).collect();
    st.records_bytes = chunks
        .iter()
        .filter_map(|r| raw::chunk_header(r.body))
        .fold(bytes.len() as u64, |a, h| {
            a.saturating_add(h.uncompressed_size)
        });
    let loose = loose_messages(&recs, &reg);
    st.take(loose, &mut reg, meta_map.as_ref())?;
    decode_in_order(&chunks, &mut reg, |out, reg| {
        st.take(out, reg, meta_map.as_ref())
    })?;
    st.finish(reg, meta_map, footer, cut, bytes.len() as u64)
}

/// Decode chunks on the rayon pool, a few ahead of the merge, and hand
/// them to `merge` in file order. No barrier: workers keep decoding while
/// this thread merges, and this thread sleeps (not spins) while it waits.
fn decode_in_order(
    chunks: &[&RecordRef],
    reg: &mut Registry,
    mut merge: impl FnMut(ChunkOut, &mut Registry) -> CaptureResult<()>,
) -> CaptureResult<()> {
    let ahead = rayon::current_num_threads().max(1) * 2;
    let (tx, rx) = std::sync::mpsc::channel::<(usize, ChunkOut)>();
    rayon::in_place_scope(|scope| {
        let mut known = std::sync::Arc::new(reg.clone());
        let mut done: BTreeMap<usize, ChunkOut> = BTreeMap::new();
        let (mut next_spawn, mut next_merge) = (0, 0);
        while next_merge < chunks.len() {
            while next_spawn < chunks.len() && next_spawn < next_merge + ahead {
                let (tx, rec, known) = (tx.clone(), *chunks[next_spawn], known.clone());
                let i = next_spawn;
                scope.spawn(move |_| {
                    let _ = tx.send((i, decode_chunk(rec, &known)));
                });
                next_spawn += 1;
            }
            while !done.contains_key(&next_merge) {
                match rx.recv() {
                    Ok((i, out)) => {
                        done.insert(i, out);
                    }
                    Err(_) => return Ok(()),
                }
            }
            let out = done.remove(&next_merge).expect("checked");
            let learned = !out.records.is_empty();
            merge(out, reg)?;
            if learned {
                known = std::sync::Arc::new(reg.clone());
            }
            next_merge += 1;
        }
        Ok(())
    })
}

/// Messages outside chunks (unchunked files), as one pseudo-chunk.
fn loose_messages(recs: &[RecordRef], reg: &Registry) -> ChunkOut {
    let mut out = ChunkOut {
        samples: Default::default(),
        offset: 8,
        header: None,
        records: Vec::new(),
        items: Vec::new(),
        error: None,
        cut: false,
    };
    let mut reg = Registry {
        schemas: reg.schemas.clone(),
        channels: reg.channels.clone(),
    };
    for r in recs
        .iter()
        .filter(|r| r.complete && r.opcode == op::MESSAGE)
    {
        inner_record(&mut out, &mut reg, r.opcode, r.body);
    }
    out
}

struct ReadState {
    file: String,
    asm: Option<Assembler>,
    nmea: Vec<NmeaLine>,
    defects: Vec<Defect>,
    start_ns: Option<i128>,
    bad_messages: usize,
    expected: bool,
    records_bytes: u64,
}

impl ReadState {
    fn new(file: &str) -> Self {
        ReadState {
            file: file.to_string(),
            asm: None,
            nmea: Vec::new(),
            defects: Vec::new(),
            start_ns: None,
            bad_messages: 0,
            expected: false,
            records_bytes: 0,
        }
    }

    fn take(
        &mut self,
        out: ChunkOut,
        reg: &mut Registry,
        meta_map: Option<&BTreeMap<String, String>>,
    ) -> CaptureResult<()> {
        for (opcode, body) in &out.records {
            reg.record(*opcode, body);
        }
        if let Some(e) = &out.error {
            let span = out.header.as_ref().map(|h| {
                (
                    self.logger_s(h.message_start_time, meta_map),
                    self.logger_s(h.message_end_time, meta_map),
                )
            });
            self.defects.push(Defect {
                file: self.file.clone(),
                position: format!("byte {}", out.offset),
                kind: DefectKind::CorruptRecord {
                    offset: out.offset,
                    span_s: span.and_then(|(a, b)| Some((a?, b?))),
                    detail: format!("chunk skipped: {e}"),
                },
            });
            return Ok(());
        }
        let mut samples = out.samples;
        for item in out.items {
            self.item(item, reg, meta_map, out.offset, &mut samples)?;
        }
        Ok(())
    }

    fn logger_s(&mut self, ns: u64, meta_map: Option<&BTreeMap<String, String>>) -> Option<f64> {
        if self.start_ns.is_none() {
            let t = meta_map?.get("logger_start_utc")?;
            let dt = chrono::DateTime::parse_from_rfc3339(t).ok()?;
            self.start_ns = Some(i128::from(dt.timestamp_nanos_opt()?));
        }
        Some((i128::from(ns) - self.start_ns?) as f64 * 1e-9)
    }

    fn item(
        &mut self,
        item: Item,
        reg: &Registry,
        meta_map: Option<&BTreeMap<String, String>>,
        offset: u64,
        samples: &mut Buffers,
    ) -> CaptureResult<()> {
        match item {
            Item::Unresolved(ch, data, seq, log_time) => {
                let m = raw::MessageRec {
                    channel_id: ch,
                    sequence: seq,
                    log_time,
                    publish_time: 0,
                    data: &data,
                };
                if let Some(i) = message_item(reg, m, samples) {
                    if !matches!(i, Item::Unresolved(..)) {
                        return self.item(i, reg, meta_map, offset, samples);
                    }
                }
                Ok(())
            }
            Item::Bad(detail, seq, log_time) => {
                self.bad_messages += 1;
                let t = match self.logger_s(log_time, meta_map) {
                    Some(t_s) => format!("{log_time} ns, t_s={t_s:.3}"),
                    None => format!("{log_time} ns"),
                };
                self.defects.push(Defect {
                    file: self.file.clone(),
                    position: format!("chunk at byte {offset}, message {seq} (log time {t})"),
                    kind: DefectKind::CorruptRecord {
                        offset,
                        span_s: None,
                        detail,
                    },
                });
                Ok(())
            }
            Item::Nmea(t_s, t_text, sentence) => {
                let line = self.nmea.len() + 1;
                self.nmea.push(NmeaLine {
                    t_s: Some(t_s),
                    t_text: Some(t_text),
                    sentence,
                    line,
                });
                Ok(())
            }
            Item::Accel(a, seq, len) => {
                let seat = &samples.0[a.start..a.start + a.len];
                let floor = &samples.1[a.start..a.start + a.len];
                self.accel(&a, (seat, floor), (seq, len), meta_map, offset)
            }
        }
    }

    fn accel(
        &mut self,
        a: &AccelHead,
        (seat_v, floor_v): (&[f64], &[f64]),
        (seq, payload_len): (u32, usize),
        meta_map: Option<&BTreeMap<String, String>>,
        offset: u64,
    ) -> CaptureResult<()> {
        let Some(map) = meta_map else {
            return Ok(()); // reported as missing metadata at the end
        };
        if self.asm.is_none() {
            let (m, _, _) = meta::from_map(&self.file, map)?;
            self.asm = Some(Assembler::new(&self.file, m.sample_rate_hz));
        }
        let rate = self.rate(map);
        let asm = self.asm.as_mut().expect("set above");
        if !self.expected {
            // Reserve once: samples per record byte of this block times the
            // records' total size, bounded so a crafted size cannot reserve much.
            let per_byte = a.len as f64 / (payload_len + 40) as f64;
            let est = per_byte * self.records_bytes as f64 * 1.02;
            asm.expect_samples(est.min(MAX_RESERVE as f64) as usize);
            self.expected = true;
        }
        if (a.rate_hz - rate).abs() > 1e-9 * rate {
            self.defects.push(Defect {
                file: self.file.clone(),
                position: format!("chunk at byte {offset}, message {seq}"),
                kind: DefectKind::CorruptRecord {
                    offset,
                    span_s: Some((a.t0_s, a.t0_s + a.len as f64 / a.rate_hz)),
                    detail: format!(
                        "block rate_hz={} differs from sample_rate_hz={rate}",
                        a.rate_hz
                    ),
                },
            });
            return Ok(());
        }
        let run = Run {
            t0_s: a.t0_s,
            t0_text: &a.t0_text,
            t0_ticks: a.t0_ticks,
            seat_v,
            floor_v,
            seat_fmt: a.seat_fmt,
            floor_fmt: a.floor_fmt,
        };
        asm.push(&run, &|| format!("chunk at byte {offset}, message {seq}"))
    }

    fn rate(&self, map: &BTreeMap<String, String>) -> f64 {
        map.get("sample_rate_hz")
            .and_then(|t| t.trim().parse().ok())
            .unwrap_or(f64::NAN)
    }

    fn finish(
        mut self,
        reg: Registry,
        meta_map: Option<BTreeMap<String, String>>,
        footer: bool,
        cut: Option<u64>,
        file_len: u64,
    ) -> CaptureResult<Capture> {
        let has_accel = reg.channels.values().any(|c| {
            c.topic == ACCEL_TOPIC
                && reg.schemas.get(&c.schema_id).map(String::as_str) == Some("crossride.AccelBlock")
        });
        let mut lacks = Vec::new();
        if !has_accel {
            lacks.push(format!("{ACCEL_TOPIC} (crossride.AccelBlock, json)"));
        }
        if !reg.channels.values().any(|c| c.topic == NMEA_TOPIC) {
            lacks.push(format!("{NMEA_TOPIC} (crossride.NmeaSentence, json)"));
        }
        if meta_map.is_none() {
            lacks.push(format!("metadata record {META_NAME}"));
        }
        if !has_accel || meta_map.is_none() {
            let note = match cut {
                Some(o) => format!("; the file ends inside a record at byte {o}"),
                None => String::new(),
            };
            return Err(CaptureError::NotACapture {
                file: self.file,
                has: reg.topics(),
                lacks,
                note,
            });
        }
        let map = meta_map.expect("checked");
        let (meta, seat, floor) = meta::from_map(&self.file, &map)?;
        let (blocks, mut defects) = match self.asm.take() {
            Some(a) => a.finish(),
            None => (Vec::new(), Vec::new()),
        };
        defects.append(&mut self.defects);
        let truncated = !footer;
        let mut cap = Capture {
            source: self.file.clone(),
            format: "mcap".into(),
            meta,
            seat,
            floor,
            blocks,
            nmea: self.nmea,
            defects,
            truncated,
        };
        cap.finish_read();
        if truncated {
            let last = cap
                .blocks
                .last()
                .map(|b| b.t0_s + b.len().saturating_sub(1) as f64 / cap.meta.sample_rate_hz);
            let position = match cut {
                Some(o) => format!("byte {file_len}, inside the record at byte {o}"),
                None => format!("byte {file_len}, no summary"),
            };
            cap.defects.push(Defect {
                file: self.file,
                position,
                kind: DefectKind::Truncated {
                    offset: file_len,
                    last_t_s: last,
                },
            });
        }
        Ok(cap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_mcap_is_an_error() {
        assert!(matches!(
            read_mcap_bytes(b"hello", "x"),
            Err(CaptureError::BadMcap { .. })
        ));
    }

    #[test]
    fn empty_mcap_lacks_everything() {
        let e = read_mcap_bytes(raw::MAGIC, "x").unwrap_err().to_string();
        assert!(e.contains("lacks") && e.contains("/accel"), "{e}");
    }
}
