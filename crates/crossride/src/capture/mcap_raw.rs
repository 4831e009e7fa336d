//! The raw MCAP layer: record framing and the few record bodies a capture
//! needs, parsed with bounds checks from the spec
//! (<https://mcap.dev/spec>), borrowing from the input. Nothing here
//! allocates more than the bytes it was given, so a crafted length field
//! cannot make the reader reserve gigabytes.
//!
//! Main types: [`RecordRef`] (one framed record), [`ChunkHeader`],
//! [`ChannelRec`], [`MessageRec`].

/// MCAP magic bytes at both ends of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Opcodes used here.
pub mod op {
    /// Header.
    pub const HEADER: u8 = 0x01;
    /// Footer.
    pub const FOOTER: u8 = 0x02;
    /// Schema.
    pub const SCHEMA: u8 = 0x03;
    /// Channel.
    pub const CHANNEL: u8 = 0x04;
    /// Message.
    pub const MESSAGE: u8 = 0x05;
    /// Chunk.
    pub const CHUNK: u8 = 0x06;
    /// Metadata.
    pub const METADATA: u8 = 0x0C;
    /// Data end.
    pub const DATA_END: u8 = 0x0F;
    /// Highest opcode the spec defines.
    pub const LAST: u8 = 0x0F;
}

/// The end of an MCAP without a summary: a DataEnd record (data section
/// CRC 0: not computed) and a Footer (summary and summary offsets at 0:
/// none; CRC 0), then the magic. What a file cut short at a record
/// boundary needs to be whole again.
pub fn end_without_summary() -> Vec<u8> {
    let mut t = Vec::with_capacity(50);
    t.push(op::DATA_END);
    t.extend(4u64.to_le_bytes());
    t.extend(0u32.to_le_bytes());
    t.push(op::FOOTER);
    t.extend(20u64.to_le_bytes());
    t.extend([0u8; 20]);
    t.extend(MAGIC);
    t
}

/// A bounds-checked little-endian cursor.
pub struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// Start reading `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Cursor { buf, pos: 0 }
    }

    /// Bytes consumed so far.
    pub fn pos(&self) -> usize {
        self.pos
    }

    /// The next `n` bytes.
    pub fn bytes(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.buf.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    /// Everything left.
    pub fn rest(&mut self) -> &'a [u8] {
        let s = &self.buf[self.pos.min(self.buf.len())..];
        self.pos = self.buf.len();
        s
    }

    /// u16 LE.
    pub fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.bytes(2)?.try_into().ok()?))
    }

    /// u32 LE.
    pub fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.bytes(4)?.try_into().ok()?))
    }

    /// u64 LE.
    pub fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.bytes(8)?.try_into().ok()?))
    }

    /// A u32-length-prefixed UTF-8 string (lossy).
    pub fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        Some(String::from_utf8_lossy(self.bytes(n)?).into_owned())
    }

    /// A u32-byte-length-prefixed map of strings.
    pub fn string_map(&mut self) -> Option<Vec<(String, String)>> {
        let n = self.u32()? as usize;
        let mut inner = Cursor::new(self.bytes(n)?);
        let mut out = Vec::new();
        while inner.pos < inner.buf.len() {
            out.push((inner.string()?, inner.string()?));
        }
        Some(out)
    }
}

/// One framed record: opcode and body.
#[derive(Clone, Copy, Debug)]
pub struct RecordRef<'a> {
    /// Opcode.
    pub opcode: u8,
    /// Offset of the opcode byte in the input.
    pub offset: u64,
    /// The body (possibly cut short when `complete` is false).
    pub body: &'a [u8],
    /// Length the record claims.
    pub claimed_len: u64,
    /// Whether the whole body is present.
    pub complete: bool,
}

/// Split `data` (records without magic, starting at input offset `base`)
/// into records. Stops after the footer (the end magic follows it), or at
/// the first record that does not fit; that one is returned with
/// `complete = false`, its body cut at the end of the input.
pub fn records(data: &[u8], base: u64) -> Vec<RecordRef<'_>> {
    let mut out = Vec::new();
    let mut pos = 0usize;
    while pos < data.len() {
        let offset = base + pos as u64;
        if data.len() - pos < 9 {
            out.push(RecordRef {
                opcode: data[pos],
                offset,
                body: &[],
                claimed_len: 0,
                complete: false,
            });
            break;
        }
        let opcode = data[pos];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&data[pos + 1..pos + 9]);
        let len = u64::from_le_bytes(len_bytes);
        let start = pos + 9;
        let avail = (data.len() - start) as u64;
        if len > avail {
            out.push(RecordRef {
                opcode,
                offset,
                body: &data[start..],
                claimed_len: len,
                complete: false,
            });
            break;
        }
        let end = start + len as usize;
        out.push(RecordRef {
            opcode,
            offset,
            body: &data[start..end],
            claimed_len: len,
            complete: true,
        });
        pos = end;
        if opcode == op::FOOTER {
            break;
        }
    }
    out
}

/// The fixed part of a chunk record.
#[derive(Clone, Debug)]
pub struct ChunkHeader {
    /// Earliest message log time, ns.
    pub message_start_time: u64,
    /// Latest message log time, ns.
    pub message_end_time: u64,
    /// Size of the records once decompressed.
    pub uncompressed_size: u64,
    /// CRC-32 of the decompressed records (0: none).
    pub uncompressed_crc: u32,
    /// `""`, `zstd`, `lz4`.
    pub compression: String,
    /// Size of the compressed records.
    pub compressed_size: u64,
    /// Length of the header part of the body (records start there).
    pub header_len: usize,
}

/// Parse a chunk header from (the start of) a chunk body.
pub fn chunk_header(body: &[u8]) -> Option<ChunkHeader> {
    let mut c = Cursor::new(body);
    let message_start_time = c.u64()?;
    let message_end_time = c.u64()?;
    let uncompressed_size = c.u64()?;
    let uncompressed_crc = c.u32()?;
    let compression = c.string()?;
    let compressed_size = c.u64()?;
    Some(ChunkHeader {
        message_start_time,
        message_end_time,
        uncompressed_size,
        uncompressed_crc,
        compression,
        compressed_size,
        header_len: c.pos(),
    })
}

/// A schema record.
#[derive(Clone, Debug)]
pub struct SchemaRec {
    /// Id.
    pub id: u16,
    /// Name (e.g. `crossride.AccelBlock`).
    pub name: String,
    /// Encoding (e.g. `jsonschema`).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// Parse a schema record body.
pub fn schema(body: &[u8]) -> Option<SchemaRec> {
    let mut c = Cursor::new(body);
    let id = c.u16()?;
    let name = c.string()?;
    let encoding = c.string()?;
    let n = c.u32()? as usize;
    let data = c.bytes(n)?.to_vec();
    Some(SchemaRec {
        id,
        name,
        encoding,
        data,
    })
}

/// A channel record.
#[derive(Clone, Debug)]
pub struct ChannelRec {
    /// Id.
    pub id: u16,
    /// Schema id (0: none).
    pub schema_id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (e.g. `json`).
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: Vec<(String, String)>,
}

/// Parse a channel record body.
pub fn channel(body: &[u8]) -> Option<ChannelRec> {
    let mut c = Cursor::new(body);
    Some(ChannelRec {
        id: c.u16()?,
        schema_id: c.u16()?,
        topic: c.string()?,
        message_encoding: c.string()?,
        metadata: c.string_map().unwrap_or_default(),
    })
}

/// The footer: where the summary starts and its CRC.
#[derive(Clone, Copy, Debug)]
pub struct FooterRec {
    /// Offset of the summary section (0: none).
    pub summary_start: u64,
    /// Offset of the summary offset section (0: none).
    pub summary_offset_start: u64,
    /// CRC-32 of the summary up to and including `summary_offset_start`.
    pub summary_crc: u32,
}

/// Parse a footer body.
pub fn footer(body: &[u8]) -> Option<FooterRec> {
    let mut c = Cursor::new(body);
    Some(FooterRec {
        summary_start: c.u64()?,
        summary_offset_start: c.u64()?,
        summary_crc: c.u32()?,
    })
}

/// Whether a record body is well formed for its opcode, as far as can be
/// told without context: what resynchronisation takes as a record.
pub fn plausible(opcode: u8, body: &[u8]) -> bool {
    match opcode {
        op::CHUNK => chunk_header(body).is_some_and(|h| {
            (h.header_len as u64).checked_add(h.compressed_size) == Some(body.len() as u64)
                && matches!(h.compression.as_str(), "" | "zstd" | "lz4")
        }),
        op::MESSAGE => body.len() >= 22,
        op::SCHEMA => schema(body).is_some_and(|s| printable(&s.name) && printable(&s.encoding)),
        op::CHANNEL => channel(body).is_some_and(|c| printable(&c.topic)),
        op::FOOTER => body.len() == 20,
        op::DATA_END => body.len() == 4,
        op::HEADER => Cursor::new(body).string().is_some(),
        op::METADATA => metadata(body).is_some(),
        o => (0x01..=op::LAST).contains(&o),
    }
}

fn printable(s: &str) -> bool {
    s.len() <= 1024 && !s.chars().any(char::is_control)
}

/// Framing of a stretch of records that resynchronises after damage.
#[derive(Debug, Default)]
pub struct Framed<'a> {
    /// The records that framed, in order.
    pub records: Vec<RecordRef<'a>>,
    /// Stretches that did not frame, `[start, end)` input offsets, each
    /// with the offset of the record that should have started there.
    pub skipped: Vec<[u64; 2]>,
    /// Where the input ends inside a record (the file was cut there).
    pub cut: Option<u64>,
}

/// Whether a record frames at `pos` of `data`: known opcode, a length that
/// fits and a plausible body. Returns its end.
fn frames_at(data: &[u8], pos: usize, accept: &dyn Fn(u8, &[u8]) -> bool) -> Option<usize> {
    let head = data.get(pos..pos.checked_add(9)?)?;
    let len = u64::from_le_bytes(head[1..9].try_into().ok()?);
    let end = (pos as u64 + 9).checked_add(len)?;
    if end > data.len() as u64 {
        return None;
    }
    let body = &data[pos + 9..end as usize];
    accept(head[0], body).then_some(end as usize)
}

/// Whether a chunk whose header agrees with its record length starts at
/// `pos` and runs past the end of the input: the file was cut inside it
/// (its records are not to be read as top-level ones).
fn cut_chunk_at(data: &[u8], pos: usize) -> bool {
    let Some(head) = data.get(pos..pos + 9) else {
        return false;
    };
    let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
    head[0] == op::CHUNK
        && (pos as u64 + 9).saturating_add(len) > data.len() as u64
        && chunk_header(&data[pos + 9..])
            .is_some_and(|h| (h.header_len as u64).checked_add(h.compressed_size) == Some(len))
}

/// Whether a record starts at `pos`: it frames, or its header names a
/// known opcode and a length that runs past the end of the input.
fn starts_at(data: &[u8], pos: usize, accept: &dyn Fn(u8, &[u8]) -> bool) -> bool {
    if frames_at(data, pos, accept).is_some() {
        return true;
    }
    let Some(head) = data.get(pos..pos + 9) else {
        return data.get(pos).is_some_and(|o| (0x01..=op::LAST).contains(o));
    };
    let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
    (0x01..=op::LAST).contains(&head[0]) && (pos as u64 + 9).saturating_add(len) > data.len() as u64
}

/// Split records like [`records`], but after a record that does not frame
/// (unknown opcode, a length past the end, a body that does not parse),
/// resume at the next offset where two records frame in a row (or one ends
/// the input), recording the stretch between as skipped. `accept` judges a
/// record's opcode and body. A last record that is cut short is `cut`.
pub fn frame_resync<'a>(
    data: &'a [u8],
    base: u64,
    accept: &dyn Fn(u8, &[u8]) -> bool,
) -> Framed<'a> {
    let mut out = Framed::default();
    let mut pos = 0usize;
    while pos < data.len() {
        if let Some(end) = frames_at(data, pos, accept) {
            out.records.push(RecordRef {
                opcode: data[pos],
                offset: base + pos as u64,
                body: &data[pos + 9..end],
                claimed_len: (end - pos - 9) as u64,
                complete: true,
            });
            pos = end;
            if out.records.last().is_some_and(|r| r.opcode == op::FOOTER) {
                break;
            }
            continue;
        }
        if cut_chunk_at(data, pos) {
            out.cut = Some(base + pos as u64);
            break;
        }
        // A record followed by the input's end or the start of another
        // (whole, or cut by the end of the input) is taken as the place to
        // resume: a lone byte pattern that frames is too weak.
        let resume = (pos + 1..data.len()).find(|&q| {
            frames_at(data, q, accept)
                .is_some_and(|e| e == data.len() || starts_at(data, e, accept))
        });
        match resume {
            Some(q) => {
                out.skipped.push([base + pos as u64, base + q as u64]);
                pos = q;
            }
            None => {
                out.cut = Some(base + pos as u64);
                break;
            }
        }
    }
    out
}

/// A message record, borrowing its payload.
#[derive(Clone, Copy, Debug)]
pub struct MessageRec<'a> {
    /// Channel id.
    pub channel_id: u16,
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns since the epoch.
    pub log_time: u64,
    /// Publish time, ns since the epoch.
    pub publish_time: u64,
    /// Payload.
    pub data: &'a [u8],
}

/// Parse a message record body.
pub fn message(body: &[u8]) -> Option<MessageRec<'_>> {
    let mut c = Cursor::new(body);
    Some(MessageRec {
        channel_id: c.u16()?,
        sequence: c.u32()?,
        log_time: c.u64()?,
        publish_time: c.u64()?,
        data: c.rest(),
    })
}

/// Parse a metadata record body: name and pairs.
pub fn metadata(body: &[u8]) -> Option<(String, Vec<(String, String)>)> {
    let mut c = Cursor::new(body);
    Some((c.string()?, c.string_map()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_stops_at_a_cut_record() {
        let mut d = vec![op::HEADER];
        d.extend_from_slice(&3u64.to_le_bytes());
        d.extend_from_slice(b"abc");
        d.push(op::CHUNK);
        d.extend_from_slice(&u64::MAX.to_le_bytes());
        d.extend_from_slice(b"xy");
        let r = records(&d, 8);
        assert_eq!(r.len(), 2);
        assert!(r[0].complete && r[0].body == b"abc");
        assert_eq!(
            (r[1].offset, r[1].complete, r[1].body),
            (20, false, &b"xy"[..])
        );
    }

    fn rec(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut d = vec![opcode];
        d.extend_from_slice(&(body.len() as u64).to_le_bytes());
        d.extend_from_slice(body);
        d
    }

    #[test]
    fn framing_resumes_after_a_bad_length() {
        let any = |o: u8, b: &[u8]| plausible(o, b);
        let msg = [7u8; 30];
        let mut d = rec(op::MESSAGE, &msg);
        let bad_at = d.len();
        let mut bad = rec(op::SCHEMA, b"xyz");
        bad[1..9].copy_from_slice(&(1u64 << 32).to_le_bytes());
        d.extend_from_slice(&bad);
        let good_at = d.len();
        d.extend_from_slice(&rec(op::MESSAGE, &msg));
        d.extend_from_slice(&rec(op::MESSAGE, &msg));
        let f = frame_resync(&d, 0, &any);
        assert_eq!(f.records.len(), 3);
        assert_eq!(f.skipped, vec![[bad_at as u64, good_at as u64]]);
        assert_eq!(f.cut, None);
        // the same bytes cut inside the last record: a cut, not a skip
        let f = frame_resync(&d[..d.len() - 5], 0, &any);
        assert_eq!(f.records.len(), 2);
        assert!(f.cut.is_some());
    }

    #[test]
    fn short_bodies_are_none_not_panics() {
        assert!(message(&[1, 2, 3]).is_none());
        assert!(channel(&[1, 0, 1, 0, 255, 255, 255, 255]).is_none());
        assert!(chunk_header(&[0; 30]).is_none());
        let mut m = Vec::new();
        m.extend_from_slice(&1u32.to_le_bytes());
        m.push(b'n');
        m.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(metadata(&m).is_none());
    }
}
