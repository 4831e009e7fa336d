//! Reading an MCAP capture from bytes ([`read_mcap_bytes`]), leniently, and
//! accounting for every byte that did not become data in the damage ledger
//! ([`super::damage`]):
//! - a file cut by a power loss gives every complete message before the cut;
//! - a record that does not frame (a bad length, an unknown opcode), at the
//!   top level or inside a chunk, is skipped and reading resumes at the next
//!   record that parses;
//! - every CRC the file carries is checked: each chunk's (of any
//!   compression), the data section's and the summary's. A chunk that fails
//!   its CRC is still read as far as its records parse, and its samples are
//!   marked suspect;
//! - a damaged or missing summary is not used: the data section is scanned,
//!   and records there win over their summary copies;
//! - messages on channels that no record declares are ledger entries; other
//!   topics are kept as they are ([`ForeignChannel`]) for a conversion to
//!   copy.
//!
//! Top-level framing and record bodies are parsed by [`super::mcap_raw`];
//! chunks are decompressed with the `zstd` and `lz4` crates the `mcap` crate
//! itself uses, in parallel windows on rayon, up to the damage when they are
//! damaged.
use super::assemble::{Assembler, Place, Run};
use super::damage::{quote, DamageCause, DamageEntry, Loss};
use super::error::{CaptureError, CaptureResult};
use super::json::{parse_accel_into, parse_nmea, AccelHead, MAX_BLOCK};
use super::mcap_raw::{self as raw, op, RecordRef};
use super::meta;
use super::model::{Capture, ForeignChannel, ForeignMessage, NmeaLine};
use std::collections::{BTreeMap, HashMap};

/// Largest decompressed chunk accepted (a crafted size cannot make the
/// decoder buffer more).
pub const MAX_CHUNK: usize = 256 << 20;

/// Most samples per channel reserved up front from size estimates.
const MAX_RESERVE: usize = 20_000_000;

/// Topic and schema names of a capture.
pub const ACCEL_TOPIC: &str = "/accel";
/// NMEA topic.
pub const NMEA_TOPIC: &str = "/gps/nmea";
/// Metadata record name.
pub const META_NAME: &str = "crossride.capture";
/// The decoded fixes this project writes (derived from the NMEA, so not
/// kept as a foreign channel: a writer makes it again).
const FIX_TOPIC: &str = "/gps/fix";

#[derive(Clone, Debug)]
struct Chan {
    topic: String,
    schema_id: u16,
    encoding: String,
    metadata: Vec<(String, String)>,
    /// Where the record is, for messages.
    offset: u64,
    /// From the summary, not the data section: a data record replaces it.
    from_summary: bool,
}

#[derive(Clone, Debug)]
struct Schema {
    name: String,
    encoding: String,
    data: Vec<u8>,
    from_summary: bool,
}

#[derive(Default, Clone)]
struct Registry {
    schemas: HashMap<u16, Schema>,
    channels: HashMap<u16, Chan>,
}

impl Registry {
    /// Learn a schema or channel record. Records of the data section
    /// replace copies from the summary (a damaged summary must not hide a
    /// good data section); otherwise the first definition stays.
    fn record(&mut self, opcode: u8, body: &[u8], offset: u64, from_summary: bool) {
        match opcode {
            op::SCHEMA => {
                if let Some(s) = raw::schema(body) {
                    let v = Schema {
                        name: s.name,
                        encoding: s.encoding,
                        data: s.data,
                        from_summary,
                    };
                    learn(&mut self.schemas, s.id, v, |o| o.from_summary);
                }
            }
            op::CHANNEL => {
                if let Some(c) = raw::channel(body) {
                    let v = Chan {
                        topic: c.topic,
                        schema_id: c.schema_id,
                        encoding: c.message_encoding,
                        metadata: c.metadata,
                        offset,
                        from_summary,
                    };
                    learn(&mut self.channels, c.id, v, |o| o.from_summary);
                }
            }
            _ => {}
        }
    }

    fn kind(&self, id: u16) -> Option<Kind> {
        let c = self.channels.get(&id)?;
        Some(match c.topic.as_str() {
            ACCEL_TOPIC => Kind::Accel,
            NMEA_TOPIC => Kind::Nmea,
            FIX_TOPIC
                if self.schemas.get(&c.schema_id).map(|s| s.name.as_str())
                    == Some("foxglove.LocationFix") =>
            {
                Kind::Derived
            }
            _ => Kind::Other,
        })
    }

    fn topics(&self) -> Vec<String> {
        let mut t: Vec<String> = self
            .channels
            .values()
            .map(|c| {
                let schema = self
                    .schemas
                    .get(&c.schema_id)
                    .map_or("", |s| s.name.as_str());
                format!("{} ({}, {})", c.topic, schema, c.encoding)
            })
            .collect();
        t.sort();
        t.dedup();
        t
    }

    /// A capture topic in an encoding this reader does not decode.
    fn unsupported(&self, file: &str) -> Option<CaptureError> {
        let mut chans: Vec<(&u16, &Chan)> = self.channels.iter().collect();
        chans.sort_by_key(|(id, _)| **id);
        chans.into_iter().find_map(|(id, c)| {
            let ours = c.topic == ACCEL_TOPIC || c.topic == NMEA_TOPIC;
            (ours && c.encoding != "json").then(|| CaptureError::BadMcap {
                file: file.to_string(),
                offset: c.offset,
                detail: format!(
                    "channel {id} ({}) has message encoding \"{}\"; a capture's is json",
                    c.topic,
                    quote(&c.encoding, 80)
                ),
            })
        })
    }
}

/// Keep `v` under `id` unless a definition is there already; one from the
/// summary gives way to one from the data section.
fn learn<T>(map: &mut HashMap<u16, T>, id: u16, v: T, from_summary: impl Fn(&T) -> bool) {
    let replace = map
        .get(&id)
        .is_none_or(|old| from_summary(old) && !from_summary(&v));
    if replace {
        map.insert(id, v);
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Accel,
    Nmea,
    Derived,
    Other,
}

enum Item {
    /// A block's head, the message's place and payload size.
    Accel(AccelHead, MsgPlace, usize),
    /// Stamp, its text, the sentence.
    Nmea(f64, String, String),
    /// A message of a channel not known when its chunk was decoded.
    Unresolved(u16, Vec<u8>, MsgPlace, u64),
    /// A message of another topic, kept as it is.
    Foreign(u16, ForeignMessage),
    /// A message whose payload did not parse: why, where, on which kind.
    Bad(String, MsgPlace, Kind),
    /// Bytes that did not frame as records.
    Skipped([u64; 2]),
    /// A message of a topic derived from the others (made again by writers).
    Derived,
}

/// Where a message is: its record's bytes (or its chunk's, when the chunk
/// is compressed), its sequence number and log time.
#[derive(Clone, Copy, Debug)]
struct MsgPlace {
    bytes: [u64; 2],
    chunk: Option<u64>,
    sequence: u32,
    log_time: u64,
}

/// Samples of a chunk's blocks (seat, floor), one allocation per chunk.
type Buffers = (Vec<f64>, Vec<f64>);

/// What one chunk (or the top-level messages) gave.
struct ChunkOut {
    samples: Buffers,
    offset: u64,
    end: u64,
    header: Option<raw::ChunkHeader>,
    records: Vec<(u8, Vec<u8>, u64)>,
    items: Vec<Item>,
    /// The chunk could not be (wholly) decoded: why. What decoded before
    /// the failure is in `items`.
    error: Option<String>,
    /// The chunk's records do not match its CRC.
    crc_bad: bool,
    /// The input ended inside the chunk.
    cut: bool,
}

impl ChunkOut {
    fn new(offset: u64, end: u64) -> Self {
        ChunkOut {
            samples: Default::default(),
            offset,
            end,
            header: None,
            records: Vec::new(),
            items: Vec::new(),
            error: None,
            crc_bad: false,
            cut: false,
        }
    }
}

fn message_item(reg: &Registry, m: raw::MessageRec, at: MsgPlace, bufs: &mut Buffers) -> Item {
    match reg.kind(m.channel_id) {
        Some(Kind::Accel) => match parse_accel_into(m.data, &mut bufs.0, &mut bufs.1) {
            Ok(a) => Item::Accel(a, at, m.data.len()),
            Err(e) => Item::Bad(e, at, Kind::Accel),
        },
        Some(Kind::Nmea) => match parse_nmea(m.data) {
            Ok((t, text, s)) => Item::Nmea(t, text, s),
            Err(e) => Item::Bad(e, at, Kind::Nmea),
        },
        Some(Kind::Other) => Item::Foreign(
            m.channel_id,
            ForeignMessage {
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: m.data.to_vec(),
            },
        ),
        Some(Kind::Derived) => Item::Derived,
        None => Item::Unresolved(m.channel_id, m.data.to_vec(), at, m.publish_time),
    }
}

/// The records of one chunk, framed with resync. The schema and channel
/// records of a chunk that failed its CRC do not replace copies already
/// known (the summary's, verified by its own CRC).
fn inner_records(out: &mut ChunkOut, reg: &mut Registry, data: &[u8], base: Option<u64>) {
    let trusted = !out.crc_bad && out.error.is_none();
    let accept = |o: u8, b: &[u8]| {
        matches!(o, op::SCHEMA | op::CHANNEL | op::MESSAGE) && raw::plausible(o, b)
    };
    let f = raw::frame_resync(data, base.unwrap_or(0), &accept);
    let chunk_bytes = [out.offset, out.end];
    let place = |a: u64, b: u64| base.map_or(chunk_bytes, |_| [a, b]);
    let mut skipped = f.skipped.iter().peekable();
    for r in &f.records {
        while let Some(s) = skipped.next_if(|s| s[1] <= r.offset) {
            out.items.push(Item::Skipped(place(s[0], s[1])));
        }
        match r.opcode {
            op::SCHEMA | op::CHANNEL => {
                reg.record(r.opcode, r.body, out.offset, !trusted);
                out.records.push((r.opcode, r.body.to_vec(), out.offset));
            }
            op::MESSAGE => {
                let m = raw::message(r.body).expect("plausible: 22 bytes or more");
                let at = MsgPlace {
                    bytes: place(r.offset, r.offset + 9 + r.claimed_len),
                    chunk: Some(out.offset),
                    sequence: m.sequence,
                    log_time: m.log_time,
                };
                let item = message_item(reg, m, at, &mut out.samples);
                out.items.push(item);
            }
            _ => {}
        }
    }
    for s in skipped {
        out.items.push(Item::Skipped(place(s[0], s[1])));
    }
    if let Some(c) = f.cut {
        if out.cut || out.error.is_some() {
            // the file's cut, or where the decompressor stopped: the
            // truncation or the chunk's entry accounts for it
        } else {
            let end = base.map_or(out.end, |b| b + data.len() as u64);
            out.items.push(Item::Skipped(place(c, end)));
        }
    }
}

/// Decompress a chunk's records, as far as they decompress: the bytes, and
/// the decoder's error if it stopped early.
///
/// A zstd chunk is first decoded in one call into a buffer of its
/// `uncompressed_size`, with a decoder context kept per thread: no stream
/// buffers, no copy through `read`. Only when that fails (damage, or more
/// bytes than the header says) does [`decompress_stream`] run, which gives
/// what decodes before the damage; a chunk that decodes whole gives the
/// same bytes either way (tested: `bulk_zstd_equals_the_stream`).
fn decompress(h: &raw::ChunkHeader, data: &[u8]) -> (Vec<u8>, Option<String>) {
    if h.compression == "zstd" && super::numfmt::fast_paths() {
        let limit = (h.uncompressed_size as usize).min(MAX_CHUNK);
        if let Some(out) = zstd_bulk(data, limit) {
            return (out, None);
        }
    }
    decompress_stream(h, data)
}

thread_local! {
    /// One zstd decoder context per thread, reused from chunk to chunk.
    static ZSTD_DCTX: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> =
        const { std::cell::RefCell::new(None) };
}

/// `data` decoded whole in one call, when it decodes to at most `limit`
/// bytes; None on any failure (the stream decoder then says what it is).
/// Empty input or output is left to the stream decoder too: the one-call
/// decoder reads no bytes as no frames, where the stream decoder reports
/// an incomplete frame (a chunk cut before its data).
fn zstd_bulk(data: &[u8], limit: usize) -> Option<Vec<u8>> {
    if data.is_empty() {
        return None;
    }
    ZSTD_DCTX
        .with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.is_none() {
                *slot = zstd::bulk::Decompressor::new().ok();
            }
            slot.as_mut()?.decompress(data, limit).ok()
        })
        .filter(|out| !out.is_empty())
}

/// [`decompress`] by the stream decoders: everything before the damage of a
/// damaged chunk, and the reference the one-call zstd path is tested against.
fn decompress_stream(h: &raw::ChunkHeader, data: &[u8]) -> (Vec<u8>, Option<String>) {
    use std::io::Read;
    let limit = (h.uncompressed_size as usize).min(MAX_CHUNK);
    let mut out = Vec::with_capacity(limit.min(64 << 20));
    let res = match h.compression.as_str() {
        "zstd" => zstd::stream::read::Decoder::new(data)
            .and_then(|d| d.take(limit as u64 + 1).read_to_end(&mut out)),
        "lz4" => {
            lz4::Decoder::new(data).and_then(|d| d.take(limit as u64 + 1).read_to_end(&mut out))
        }
        other => {
            return (
                Vec::new(),
                Some(format!("unknown compression \"{}\"", quote(other, 80))),
            )
        }
    };
    let mut err = res.err().map(|e| format!("{} decoder: {e}", h.compression));
    if out.len() > limit {
        out.truncate(limit);
        err.get_or_insert_with(|| {
            format!(
                "decompresses past its uncompressed_size {}",
                h.uncompressed_size
            )
        });
    }
    (out, err)
}

/// Room for the samples `records_len` bytes of records hold in the
/// logger's layout (a sample is about 16 bytes of `/accel` JSON: two
/// numbers of 7 characters and their commas), so that the chunk's sample
/// buffers are not grown and copied message by message (shorter numbers
/// only grow them as before).
fn reserve_samples(out: &mut ChunkOut, records_len: usize) {
    let n = records_len / 16;
    out.samples.0.reserve(n);
    out.samples.1.reserve(n);
}

fn decode_chunk(rec: RecordRef, known: &Registry) -> ChunkOut {
    let end = rec.offset + 9 + rec.body.len() as u64;
    let mut out = ChunkOut::new(rec.offset, end);
    out.cut = !rec.complete;
    out.header = raw::chunk_header(rec.body);
    let Some(h) = out.header.clone() else {
        out.error = Some("chunk header cut or malformed".into());
        return out;
    };
    let mut reg = known.clone();
    let avail = rec.body.len().saturating_sub(h.header_len);
    let n = (h.compressed_size.min(avail as u64)) as usize;
    let data = &rec.body[h.header_len..h.header_len + n];
    if h.compression.is_empty() {
        let base = rec.offset + 9 + h.header_len as u64;
        if rec.complete && h.uncompressed_crc != 0 {
            out.crc_bad = crc32fast::hash(data) != h.uncompressed_crc;
        }
        reserve_samples(&mut out, data.len());
        inner_records(&mut out, &mut reg, data, Some(base));
        return out;
    }
    let (bytes, err) = decompress(&h, data);
    reserve_samples(&mut out, bytes.len());
    if err.is_none() && h.uncompressed_crc != 0 {
        out.crc_bad = crc32fast::hash(&bytes) != h.uncompressed_crc;
    }
    if err.is_some() && !out.cut {
        out.error = err;
    }
    inner_records(&mut out, &mut reg, &bytes, None);
    out
}

/// Read an MCAP capture from its bytes (no I/O). `name` names the file in
/// messages.
///
/// # Errors
/// [`CaptureError::BadMcap`] when the bytes are not MCAP, or a capture
/// topic has an encoding other than json; [`CaptureError::NotACapture`]
/// when no `/accel` channel or no `crossride.capture` metadata was found;
/// metadata errors as for CSV.
pub fn read_mcap_bytes(bytes: &[u8], name: &str) -> CaptureResult<Capture> {
    read_mcap_with(bytes, name, &mut |_| {})
}

/// Read an MCAP capture from a file: mapped, and each stretch of the file
/// given back to the OS once its chunks are merged, so that the peak memory
/// is the decoded samples and a window of chunks, not the file as well.
///
/// # Errors
/// As [`read_mcap_bytes`], and the file's I/O errors.
pub fn read_mcap_file(path: &str) -> CaptureResult<Capture> {
    let f = crate::safe_io::open_regular(path).map_err(|e| CaptureError::io(path, e))?;
    let len = f.metadata().map_err(|e| CaptureError::io(path, e))?.len();
    if len == 0 {
        return read_mcap_bytes(&[], path);
    }
    // SAFETY: the map is read-only and private; a file truncated by another
    // process while it is read would fault (SIGBUS), as with any mapped
    // reader: the loggers this reads append, and never truncate.
    let map = unsafe { memmap2::Mmap::map(&f) }.map_err(|e| CaptureError::io(path, e))?;
    let mut released = super::mapped::Released::new();
    let mut release = |to: u64| released.upto(&map, to as usize);
    read_mcap_with(&map, path, &mut release)
}

fn read_mcap_with(
    bytes: &[u8],
    name: &str,
    release: &mut dyn FnMut(u64),
) -> CaptureResult<Capture> {
    if bytes.len() < 8 || &bytes[..8] != raw::MAGIC {
        return Err(CaptureError::BadMcap {
            file: name.into(),
            offset: 0,
            detail: "not an MCAP file (no MCAP magic)".into(),
        });
    }
    let framed = raw::frame_resync(&bytes[8..], 8, &raw::plausible);
    let recs = &framed.records;
    let data_end = recs.iter().position(|r| r.opcode == op::DATA_END);
    let footer = recs
        .iter()
        .find(|r| r.opcode == op::FOOTER)
        .and_then(|r| Some((r.offset, raw::footer(r.body)?)));
    let mut st = ReadState::new(name);
    // The summary is used only when its CRC holds (or it has none) and it
    // is whole; its records then fill in what the data section lacks.
    let summary_ok = summary_check(bytes, data_end.map(|i| &recs[i]), footer, &framed, &mut st);
    let mut reg = Registry::default();
    let mut meta_map: Option<BTreeMap<String, String>> = None;
    let in_data = |i: usize| data_end.is_none_or(|d| i < d);
    for (i, r) in recs.iter().enumerate() {
        match r.opcode {
            op::SCHEMA | op::CHANNEL if in_data(i) => reg.record(r.opcode, r.body, r.offset, false),
            op::SCHEMA | op::CHANNEL if summary_ok => reg.record(r.opcode, r.body, r.offset, true),
            op::METADATA if in_data(i) => {
                if let Some((n, pairs)) = raw::metadata(r.body) {
                    if n == META_NAME && meta_map.is_none() {
                        meta_map = Some(pairs.into_iter().collect());
                    }
                }
            }
            _ => {}
        }
    }
    if let Some(e) = reg.unsupported(name) {
        return Err(e);
    }
    st.meta_map = meta_map;
    let chunks: Vec<&RecordRef> = recs
        .iter()
        .enumerate()
        .filter(|(i, r)| r.opcode == op::CHUNK && in_data(*i))
        .map(|(_, r)| r)
        .collect();
    st.records_bytes = chunks
        .iter()
        .filter_map(|r| raw::chunk_header(r.body))
        .fold(bytes.len() as u64, |a, h| {
            a.saturating_add(h.uncompressed_size.min(MAX_CHUNK as u64))
        });
    let cut_chunk = framed.cut.and_then(|c| {
        let at = c as usize;
        (bytes[at] == op::CHUNK).then_some(())?;
        Some(RecordRef {
            opcode: op::CHUNK,
            offset: c,
            body: bytes.get(at + 9..)?,
            claimed_len: u64::from_le_bytes(bytes.get(at + 1..at + 9)?.try_into().ok()?),
            complete: false,
        })
    });
    // Chunks and the top-level stretches between them (loose messages of
    // unchunked files, bytes that did not frame), in file order.
    let mut units: Vec<Unit> = loose_units(&framed, &reg, data_end)
        .into_iter()
        .map(Unit::Loose)
        .collect();
    units.extend(chunks.iter().map(|r| Unit::Chunk(**r)));
    units.extend(cut_chunk.map(Unit::Chunk));
    units.sort_by_key(Unit::offset);
    // The data section's CRC is taken as the merge goes, so that each
    // stretch of the file is touched once and can then be given back.
    let crc_to = data_end.map_or(0, |i| recs[i].offset as usize);
    let mut crc = crc32fast::Hasher::new();
    let mut hashed = 0usize;
    decode_in_order(units, &mut reg, |out, reg| {
        let end = (out.end as usize).min(crc_to);
        if end > hashed {
            crc.update(&bytes[hashed..end]);
            hashed = end;
        }
        let at = out.end;
        st.take(out, reg);
        release(at);
    });
    if crc_to > hashed {
        crc.update(&bytes[hashed..crc_to]);
    }
    data_crc_check(crc.finalize(), data_end.map(|i| &recs[i]), &mut st);
    if let Some(e) = reg.unsupported(name) {
        return Err(e);
    }
    st.finish(
        reg,
        data_end.is_some(),
        footer.is_some(),
        framed.cut,
        bytes.len() as u64,
    )
}

/// What the merge takes in file order: a chunk to decode, or top-level
/// items already gathered.
enum Unit<'a> {
    Chunk(RecordRef<'a>),
    Loose(ChunkOut),
}

impl Unit<'_> {
    fn offset(&self) -> u64 {
        match self {
            Unit::Chunk(r) => r.offset,
            Unit::Loose(o) => o.offset,
        }
    }
}

/// Top-level items of the data section, grouped into one unit per stretch
/// between chunks: loose messages (unchunked files) and stretches that did
/// not frame.
fn loose_units(framed: &raw::Framed, reg: &Registry, data_end: Option<usize>) -> Vec<ChunkOut> {
    let mut reg = reg.clone();
    let mut units: Vec<ChunkOut> = Vec::new();
    let mut cur: Option<ChunkOut> = None;
    let mut skipped = framed.skipped.iter().peekable();
    let end = data_end.map_or(u64::MAX, |d| framed.records[d].offset);
    fn unit(cur: &mut Option<ChunkOut>, at: u64) -> &mut ChunkOut {
        cur.get_or_insert_with(|| ChunkOut::new(at, at))
    }
    for r in framed.records.iter().take_while(|r| r.offset < end) {
        while let Some(s) = skipped.next_if(|s| s[1] <= r.offset) {
            unit(&mut cur, s[0]).items.push(Item::Skipped(*s));
        }
        match r.opcode {
            op::MESSAGE => {
                let m = raw::message(r.body).expect("plausible: 22 bytes or more");
                let at = MsgPlace {
                    bytes: [r.offset, r.offset + 9 + r.claimed_len],
                    chunk: None,
                    sequence: m.sequence,
                    log_time: m.log_time,
                };
                let u = unit(&mut cur, r.offset);
                let item = message_item(&reg, m, at, &mut u.samples);
                u.items.push(item);
            }
            op::SCHEMA | op::CHANNEL => reg.record(r.opcode, r.body, r.offset, false),
            op::CHUNK => units.extend(cur.take()),
            _ => {}
        }
    }
    for s in skipped.filter(|s| s[0] < end) {
        unit(&mut cur, s[0]).items.push(Item::Skipped(*s));
    }
    units.extend(cur);
    units
}

/// Check the summary: whole, and matching its CRC. Records a ledger entry
/// when it is damaged or missing (the data section is then scanned, which
/// costs nothing).
fn summary_check(
    bytes: &[u8],
    data_end: Option<&RecordRef>,
    footer: Option<(u64, raw::FooterRec)>,
    framed: &raw::Framed,
    st: &mut ReadState,
) -> bool {
    let Some(de) = data_end else {
        return false;
    };
    let summary_from = de.offset + 9 + de.claimed_len;
    let mut e = DamageEntry::new(DamageCause::SummaryDamaged, &st.file, "");
    let detail = match footer {
        None => {
            // the end of the file is missing: the truncation entry says so
            return false;
        }
        Some((fo, f)) => {
            let damaged = framed.skipped.iter().any(|s| s[1] > summary_from);
            let crc_end = fo + 1 + 8 + 16;
            let crc_bad = f.summary_crc != 0
                && f.summary_start != 0
                && bytes
                    .get(f.summary_start as usize..crc_end as usize)
                    .is_none_or(|b| crc32fast::hash(b) != f.summary_crc);
            if !damaged && !crc_bad {
                return true;
            }
            e.bytes = Some([summary_from, fo]);
            if crc_bad {
                "summary CRC does not match: the summary is not used, the data section was scanned"
            } else {
                "summary records do not frame: the summary is not used, the data section was scanned"
            }
        }
    };
    e.detail = detail.into();
    st.damage.push(e);
    false
}

/// Check the data section's CRC (from the file's start to the data end
/// record). A mismatch is an entry of its own: chunk CRCs tell which chunk
/// is damaged, this one covers the records between them.
fn data_crc_check(hash: u32, data_end: Option<&RecordRef>, st: &mut ReadState) {
    let Some(de) = data_end else {
        return;
    };
    let Some(crc) = raw::Cursor::new(de.body).u32() else {
        return;
    };
    if crc == 0 {
        return;
    }
    if hash != crc {
        let mut e = DamageEntry::new(
            DamageCause::DataCrc,
            &st.file,
            "data section CRC does not match: some record of the data section was changed",
        );
        e.bytes = Some([0, de.offset]);
        st.damage.push(e);
    }
}

/// Decode chunks on the rayon pool, a few ahead of the merge, and hand
/// them (and the loose units between them) to `merge` in file order. No
/// barrier: workers keep decoding while this thread merges, and this thread
/// sleeps (not spins) while it waits.
fn decode_in_order(
    units: Vec<Unit>,
    reg: &mut Registry,
    mut merge: impl FnMut(ChunkOut, &mut Registry),
) {
    let ahead = rayon::current_num_threads().max(1) * 2;
    let total = units.len();
    let (tx, rx) = std::sync::mpsc::channel::<(usize, ChunkOut)>();
    let mut units: Vec<Option<Unit>> = units.into_iter().map(Some).collect();
    rayon::in_place_scope(|scope| {
        let mut known = std::sync::Arc::new(reg.clone());
        let mut done: BTreeMap<usize, ChunkOut> = BTreeMap::new();
        let (mut next_spawn, mut next_merge) = (0, 0);
        while next_merge < total {
            while next_spawn < total && next_spawn < next_merge + ahead {
                let i = next_spawn;
                match units[i].take().expect("each unit once") {
                    Unit::Loose(out) => {
                        done.insert(i, out);
                    }
                    Unit::Chunk(rec) => {
                        let (tx, known) = (tx.clone(), known.clone());
                        scope.spawn(move |_| {
                            let _ = tx.send((i, decode_chunk(rec, &known)));
                        });
                    }
                }
                next_spawn += 1;
            }
            while !done.contains_key(&next_merge) {
                match rx.recv() {
                    Ok((i, out)) => {
                        done.insert(i, out);
                    }
                    Err(_) => return,
                }
            }
            let out = done.remove(&next_merge).expect("checked");
            let learned = !out.records.is_empty();
            merge(out, reg);
            if learned {
                known = std::sync::Arc::new(reg.clone());
            }
            next_merge += 1;
        }
    })
}

struct ReadState {
    file: String,
    meta_map: Option<BTreeMap<String, String>>,
    asm: Option<Assembler>,
    nmea: Vec<NmeaLine>,
    /// Ledger entries found before the assembler exists or that hold no
    /// samples.
    damage: Vec<DamageEntry>,
    foreign: BTreeMap<u16, Vec<ForeignMessage>>,
    start_ns: Option<i128>,
    expected: bool,
    records_bytes: u64,
    /// `sample_rate_hz` as read from the metadata, once (every block is
    /// held against it).
    rate_hz: Option<f64>,
}

impl ReadState {
    fn new(file: &str) -> Self {
        ReadState {
            file: file.to_string(),
            meta_map: None,
            asm: None,
            nmea: Vec::new(),
            damage: Vec::new(),
            foreign: BTreeMap::new(),
            start_ns: None,
            expected: false,
            records_bytes: 0,
            rate_hz: None,
        }
    }

    /// The assembler, made once the metadata gives the rate (None without
    /// usable metadata: the capture is refused at the end anyway).
    fn asm(&mut self) -> Option<&mut Assembler> {
        if self.asm.is_none() {
            let (m, _, _) = meta::from_map(&self.file, self.meta_map.as_ref()?).ok()?;
            self.asm = Some(Assembler::new(&self.file, m.sample_rate_hz));
        }
        self.asm.as_mut()
    }

    /// Record damage in file order; `holds_samples`: the samples missing
    /// around it are its cost.
    fn damage(&mut self, e: DamageEntry, holds_samples: bool) {
        if holds_samples {
            if let Some(a) = self.asm() {
                a.damage(e, true, None);
                return;
            }
        }
        self.damage.push(e);
    }

    fn rate(&mut self) -> f64 {
        if let Some(r) = self.rate_hz {
            return r;
        }
        let r = self
            .meta_map
            .as_ref()
            .and_then(|m| m.get("sample_rate_hz"))
            .and_then(|t| t.trim().parse().ok())
            .unwrap_or(f64::NAN);
        // the metadata is known before the first chunk is merged
        if self.meta_map.is_some() {
            self.rate_hz = Some(r);
        }
        r
    }

    fn take(&mut self, out: ChunkOut, reg: &mut Registry) {
        let trusted = !out.crc_bad && out.error.is_none();
        for (opcode, body, offset) in &out.records {
            reg.record(*opcode, body, *offset, !trusted);
        }
        let span = out.header.as_ref().map(|h| {
            let a = self.logger_s(h.message_start_time);
            let b = self.logger_s(h.message_end_time);
            (a, b)
        });
        let span = span
            .and_then(|(a, b)| Some([a?, b?]))
            .filter(|[a, b]| a <= b);
        let bytes = [out.offset, out.end];
        // a chunk that stopped decoding is damage after what it gave
        let mut after = None;
        if out.crc_bad || out.error.is_some() {
            // What the chunk still gave is kept, as suspect: count it.
            let n: u64 = out
                .items
                .iter()
                .map(|i| match i {
                    Item::Accel(a, ..) => a.len as u64,
                    _ => 0,
                })
                .sum();
            let t = out.items.iter().fold(span, |acc, i| match i {
                Item::Accel(a, ..) => {
                    let end = a.t0_s + (a.len as f64 - 1.0) / a.rate_hz;
                    let r = [a.t0_s, end];
                    (r[0].is_finite() && r[1].is_finite())
                        .then(|| match acc {
                            Some([x, y]) => [x.min(r[0]), y.max(r[1])],
                            None => r,
                        })
                        .or(acc)
                }
                _ => acc,
            });
            let (cause, detail) = if out.crc_bad {
                (
                    DamageCause::ChunkCrc,
                    "chunk records do not match its CRC".to_string(),
                )
            } else {
                let e = out.error.clone().unwrap_or_default();
                (
                    DamageCause::ChunkUndecodable,
                    format!("chunk not decoded past the damage: {}", quote(&e, 120)),
                )
            };
            let mut e = DamageEntry::new(cause, &self.file, detail);
            e.bytes = Some(bytes);
            e.t_s = t;
            e.samples_suspect = if out.crc_bad { n } else { 0 };
            if out.error.is_some() {
                // the part after the damage is lost: charged by the gap
                // after it, bounded by the chunk's span when nothing follows
                e.samples_lost = self.bound_after(span);
                after = Some(e);
            } else {
                self.damage.push(e);
            }
        }
        let mut samples = out.samples;
        for item in out.items {
            self.item(item, reg, &mut samples);
        }
        if let Some(e) = after {
            self.damage(e, true);
        }
    }

    /// The samples that may be lost after the last one read, up to the end
    /// of a chunk's span: a bound when nothing follows.
    fn bound_after(&mut self, span_s: Option<[f64; 2]>) -> Loss {
        let rate = self.rate();
        let last = self.asm.as_ref().and_then(Assembler::last_t_s);
        match (span_s, last) {
            (Some([_, b]), Some(l)) if rate.is_finite() && b >= l => {
                Loss::AtMost(((b - l) * rate).ceil() as u64 + MAX_BLOCK as u64)
            }
            (Some([a, b]), None) if rate.is_finite() => {
                Loss::AtMost(((b - a) * rate).ceil() as u64 + MAX_BLOCK as u64)
            }
            _ => Loss::Unknown,
        }
    }

    fn logger_s(&mut self, ns: u64) -> Option<f64> {
        if self.start_ns.is_none() {
            let t = self.meta_map.as_ref()?.get("logger_start_utc")?;
            let dt = chrono::DateTime::parse_from_rfc3339(t).ok()?;
            self.start_ns = Some(i128::from(dt.timestamp_nanos_opt()?));
        }
        Some((i128::from(ns) - self.start_ns?) as f64 * 1e-9)
    }

    fn item(&mut self, item: Item, reg: &Registry, samples: &mut Buffers) {
        match item {
            Item::Unresolved(ch, data, at, publish_time) => {
                let m = raw::MessageRec {
                    channel_id: ch,
                    sequence: at.sequence,
                    log_time: at.log_time,
                    publish_time,
                    data: &data,
                };
                match reg.kind(ch) {
                    Some(_) => {
                        let mut bufs: Buffers = Default::default();
                        let i = message_item(reg, m, at, &mut bufs);
                        self.item(i, reg, &mut bufs);
                    }
                    None => self.undeclared(ch, at),
                }
            }
            Item::Bad(detail, at, kind) => {
                let t = self.logger_s(at.log_time);
                let time = match t {
                    Some(t_s) => format!("{} ns, t_s={t_s:.3}", at.log_time),
                    None => format!("{} ns", at.log_time),
                };
                let place = match at.chunk {
                    Some(c) => format!("chunk at byte {c}, message {}", at.sequence),
                    None => format!("message {}", at.sequence),
                };
                let mut e = DamageEntry::new(
                    DamageCause::BadMessage,
                    &self.file,
                    format!(
                        "{place} (log time {time}) on {}: {}",
                        kind_topic(kind),
                        quote(&detail, 120)
                    ),
                );
                e.bytes = Some(at.bytes);
                e.t_s = t.map(|t| [t, t]);
                if kind == Kind::Nmea {
                    e.sentences_lost = Loss::Exact(1);
                    self.damage.push(e);
                } else {
                    e.samples_lost = Loss::AtMost(MAX_BLOCK as u64);
                    self.damage(e, true);
                }
            }
            Item::Derived => {}
            Item::Skipped(bytes) => {
                let mut e = DamageEntry::new(
                    DamageCause::BadRecord,
                    &self.file,
                    "bytes that do not frame as records; reading resumed at the next record that parses",
                );
                e.bytes = Some(bytes);
                e.samples_lost = Loss::Unknown;
                self.damage(e, true);
            }
            Item::Foreign(ch, m) => self.foreign.entry(ch).or_default().push(m),
            Item::Nmea(t_s, t_text, sentence) => {
                let line = self.nmea.len() + 1;
                self.nmea.push(NmeaLine {
                    t_s: Some(t_s),
                    t_text: Some(t_text),
                    sentence,
                    line,
                });
            }
            Item::Accel(a, at, len) => {
                let r = a.start..a.start + a.len;
                let (Some(seat), Some(floor)) = (samples.0.get(r.clone()), samples.1.get(r)) else {
                    return;
                };
                self.accel(&a, (seat, floor), at, len);
            }
        }
    }

    /// A message on a channel no record declares: one ledger entry per run
    /// of such messages of one channel.
    fn undeclared(&mut self, ch: u16, at: MsgPlace) {
        let t = self.logger_s(at.log_time);
        let prefix = format!("messages on undeclared channel {ch}");
        let last = self.asm.as_mut().and_then(|a| a.damage.last_mut());
        if let Some(e) = last
            .filter(|e| e.cause == DamageCause::UndeclaredChannel && e.detail.starts_with(&prefix))
        {
            if let Some(b) = &mut e.bytes {
                b[1] = b[1].max(at.bytes[1]);
            }
            if let (Some(r), Some(t)) = (&mut e.t_s, t) {
                r[1] = r[1].max(t);
            }
            return;
        }
        let mut e = DamageEntry::new(DamageCause::UndeclaredChannel, &self.file, prefix);
        e.bytes = Some(at.bytes);
        e.t_s = t.map(|t| [t, t]);
        e.samples_lost = Loss::Unknown;
        self.damage(e, true);
    }

    fn accel(
        &mut self,
        a: &AccelHead,
        (seat_v, floor_v): (&[f64], &[f64]),
        at: MsgPlace,
        payload_len: usize,
    ) {
        let rate = self.rate();
        let position = move || match at.chunk {
            Some(c) => format!("chunk at byte {c}, message {}", at.sequence),
            None => format!("byte {}, message {}", at.bytes[0], at.sequence),
        };
        let mismatch = ((a.rate_hz - rate).abs() > 1e-9 * rate).then(|| {
            let mut e = DamageEntry::new(
                DamageCause::RateMismatch,
                &self.file,
                format!(
                    "{}: block rate_hz={} differs from sample_rate_hz={rate}",
                    position(),
                    a.rate_hz
                ),
            );
            e.bytes = Some(at.bytes);
            e.t_s = Some([a.t0_s, a.t0_s + (a.len as f64 - 1.0) / a.rate_hz])
                .filter(|r| r[0].is_finite() && r[1].is_finite());
            e
        });
        let (records_bytes, expected) = (self.records_bytes, self.expected);
        let Some(asm) = self.asm() else {
            return; // reported as missing metadata at the end
        };
        if !expected {
            // Reserve once: samples per record byte of this block times the
            // records' total size, bounded so a crafted size cannot reserve much.
            let per_byte = a.len as f64 / (payload_len + 40) as f64;
            let est = per_byte * records_bytes as f64 * 1.02;
            asm.expect_samples(est.min(MAX_RESERVE as f64) as usize);
        }
        if let Some(e) = mismatch {
            asm.damage(e, true, Some(a.len as u64));
        } else {
            let run = Run {
                t0_s: a.t0_s,
                t0_text: &a.t0_text,
                t0_ticks: a.t0_ticks,
                seat_v,
                floor_v,
                seat_fmt: a.seat_fmt,
                floor_fmt: a.floor_fmt,
            };
            asm.push(&run, &|| Place {
                position: position(),
                lines: None,
                bytes: Some(at.bytes),
            });
        }
        self.expected = true;
    }

    fn finish(
        mut self,
        reg: Registry,
        data_end: bool,
        footer: bool,
        cut: Option<u64>,
        file_len: u64,
    ) -> CaptureResult<Capture> {
        let has_accel = reg.channels.values().any(|c| {
            c.topic == ACCEL_TOPIC
                && reg.schemas.get(&c.schema_id).map(|s| s.name.as_str())
                    == Some("crossride.AccelBlock")
        });
        let mut lacks = Vec::new();
        if !has_accel {
            lacks.push(format!("{ACCEL_TOPIC} (crossride.AccelBlock, json)"));
        }
        if !reg.channels.values().any(|c| c.topic == NMEA_TOPIC) {
            lacks.push(format!("{NMEA_TOPIC} (crossride.NmeaSentence, json)"));
        }
        if self.meta_map.is_none() {
            lacks.push(format!("metadata record {META_NAME}"));
        }
        if !has_accel || self.meta_map.is_none() {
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
        let map = self.meta_map.take().expect("checked");
        let (meta, seat, floor) = meta::from_map(&self.file, &map)?;
        let truncated = !footer;
        let last_before_cut = self.asm.as_ref().and_then(Assembler::last_t_s);
        if truncated {
            let mut e = DamageEntry::new(
                DamageCause::Truncated,
                &self.file,
                match cut {
                    Some(o) => {
                        format!("the file ends at byte {file_len}, inside the record at byte {o}")
                    }
                    None => format!("the file ends at byte {file_len}, before its footer"),
                },
            );
            e.bytes = Some([cut.unwrap_or(file_len).min(file_len), file_len]);
            e.t_s = last_before_cut.map(|t| [t, t]);
            // a cut after the data end record lost nothing of the data
            e.samples_lost = if data_end {
                Loss::Exact(0)
            } else {
                Loss::Unknown
            };
            e.sentences_lost = e.samples_lost;
            match self.asm.as_mut() {
                Some(a) => a.damage(e, false, None),
                None => self.damage.push(e),
            }
        }
        let (blocks, defects, asm_damage) = match self.asm.take() {
            Some(a) => a.finish(),
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        // Every block contradicting the metadata's rate is a wrong rate in
        // the metadata, not damage of every block.
        if blocks.is_empty() {
            if let Some(e) = asm_damage
                .iter()
                .find(|e| e.cause == DamageCause::RateMismatch)
            {
                return Err(CaptureError::Metadata {
                    file: self.file,
                    detail: format!(
                        "sample_rate_hz={} is contradicted by every /accel block ({})",
                        meta.sample_rate_hz,
                        quote(&e.detail, 120)
                    ),
                });
            }
        }
        let mut damage = self.damage;
        damage.extend(asm_damage);
        // The data section's CRC adds nothing where a chunk's damage
        // already explains it.
        let explained = damage.iter().any(|e| {
            matches!(
                e.cause,
                DamageCause::ChunkCrc | DamageCause::ChunkUndecodable | DamageCause::BadRecord
            )
        });
        damage.retain(|e| !(explained && e.cause == DamageCause::DataCrc));
        damage.sort_by_key(|e| e.bytes.map_or(u64::MAX, |b| b[0]));
        let foreign = self
            .foreign
            .into_iter()
            .filter_map(|(id, messages)| {
                let c = reg.channels.get(&id)?;
                Some(ForeignChannel {
                    topic: c.topic.clone(),
                    message_encoding: c.encoding.clone(),
                    metadata: c.metadata.iter().cloned().collect(),
                    schema: reg
                        .schemas
                        .get(&c.schema_id)
                        .map(|s| (s.name.clone(), s.encoding.clone(), s.data.clone())),
                    messages,
                })
            })
            .collect();
        let mut cap = Capture {
            source: self.file.clone(),
            format: "mcap".into(),
            meta,
            seat,
            floor,
            blocks,
            nmea: self.nmea,
            defects,
            damage,
            truncated,
            foreign,
            origin: None,
        };
        cap.finish_read();
        Ok(cap)
    }
}

fn kind_topic(k: Kind) -> &'static str {
    match k {
        Kind::Accel => ACCEL_TOPIC,
        Kind::Nmea => NMEA_TOPIC,
        Kind::Derived => FIX_TOPIC,
        Kind::Other => "another topic",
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

    /// The zstd chunks of an MCAP file: header and compressed bytes.
    fn zstd_chunks(bytes: &[u8]) -> Vec<(raw::ChunkHeader, Vec<u8>)> {
        if bytes.len() < 8 {
            return Vec::new();
        }
        let framed = raw::frame_resync(&bytes[8..], 8, &raw::plausible);
        framed
            .records
            .iter()
            .filter(|r| r.opcode == op::CHUNK)
            .filter_map(|r| {
                let h = raw::chunk_header(r.body)?;
                let n = (h.compressed_size as usize).min(r.body.len() - h.header_len);
                let data = r.body[h.header_len..h.header_len + n].to_vec();
                (h.compression == "zstd").then_some((h, data))
            })
            .collect()
    }

    /// The one-call zstd decoding against the stream decoder it stands in
    /// front of: on every zstd chunk of the shared folder's MCAP files and
    /// of damaged copies of them, whenever it decodes a chunk it gives the
    /// stream decoder's bytes, and the stream decoder then finds no damage.
    #[test]
    fn bulk_zstd_equals_the_stream() {
        let shared = std::env::var("CROSSRIDE_SHARED").map_or_else(
            |_| std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
            std::path::PathBuf::from,
        );
        let shared = if shared.join("samples").is_dir() {
            shared
        } else {
            std::path::PathBuf::from("/work/shared")
        };
        let mut files = vec![shared.join("samples/sample-30kmh.mcap")];
        for dir in ["realdata/mcap", "realdata/ros2"] {
            if let Ok(rd) = std::fs::read_dir(shared.join(dir)) {
                files.extend(rd.filter_map(|e| e.ok().map(|e| e.path())));
            }
        }
        let mut chunks = 0;
        let mut damaged_decoded = 0;
        for f in files
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "mcap"))
        {
            let bytes = std::fs::read(f).unwrap();
            for (k, (h, data)) in zstd_chunks(&bytes).into_iter().enumerate() {
                let limit = (h.uncompressed_size as usize).min(MAX_CHUNK);
                let bulk = zstd_bulk(&data, limit).expect("a whole chunk decodes in one call");
                assert_eq!(
                    (bulk, None),
                    decompress_stream(&h, &data),
                    "{f:?} chunk {k}"
                );
                chunks += 1;
                // damaged copies: flipped bytes, a cut, a size too small
                for (j, at) in [0, 3, data.len() / 2, data.len() - 1]
                    .into_iter()
                    .enumerate()
                {
                    let mut d = data.clone();
                    d[at] ^= 0x41 << (j % 2);
                    let cut = &data[..at];
                    for (bad, lim) in [(&d[..], limit), (cut, limit), (&data[..], limit / 2)] {
                        let mut hh = h.clone();
                        hh.uncompressed_size = lim as u64;
                        if let Some(b) = zstd_bulk(bad, lim) {
                            damaged_decoded += 1;
                            assert_eq!((b, None), decompress_stream(&hh, bad), "{f:?} chunk {k}");
                        }
                    }
                }
            }
        }
        assert!(chunks >= 3, "only {chunks} zstd chunks found");
        // a flip in a literal may still decode; most damage must not
        assert!(
            damaged_decoded < chunks * 12,
            "{damaged_decoded} damaged chunks decoded"
        );
    }

    #[test]
    fn empty_mcap_lacks_everything() {
        let e = read_mcap_bytes(raw::MAGIC, "x").unwrap_err().to_string();
        assert!(e.contains("lacks") && e.contains("/accel"), "{e}");
    }
}
