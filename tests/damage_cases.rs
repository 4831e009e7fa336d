//! The damage a hostile user reported in issue #15, each made again on
//! files written by the `mcap` crate or by another implementation of the
//! format, and what the reader must do with it now.
mod common;

use common::{crossride, shared_bytes};
use crossride::capture::{read_mcap_bytes, Capture, DamageCause, Loss};
use std::collections::BTreeMap;

type McapWriter = mcap::Writer<std::io::Cursor<Vec<u8>>>;

/// The sample (written by another implementation), rewritten by the mcap
/// crate's own writer with the given options, plus the messages `extra`
/// adds on channels of its own.
fn rewrite(
    opts: mcap::WriteOptions,
    extra: &dyn Fn(&mut McapWriter, u64),
    accel_encoding: &str,
) -> Vec<u8> {
    let src = shared_bytes("samples/sample-30kmh.mcap");
    let mut w = opts.create(std::io::Cursor::new(Vec::new())).unwrap();
    let summary = mcap::Summary::read(&src).unwrap().unwrap();
    for m in mcap::read::LinearReader::new(&src).unwrap() {
        if let mcap::records::Record::Metadata(md) = m.unwrap() {
            w.write_metadata(&md).unwrap();
        }
    }
    let mut ids = BTreeMap::new();
    for (id, c) in &summary.channels {
        let s = c.schema.as_ref().unwrap();
        let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
        let enc = if c.topic == "/accel" {
            accel_encoding
        } else {
            c.message_encoding.as_str()
        };
        ids.insert(*id, w.add_channel(sid, &c.topic, enc, &c.metadata).unwrap());
    }
    let mut last = 0;
    for m in mcap::MessageStream::new(&src).unwrap() {
        let m = m.unwrap();
        let h = mcap::records::MessageHeader {
            channel_id: ids[&m.channel.id],
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&h, &m.data).unwrap();
        last = m.log_time;
    }
    extra(&mut w, last);
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// The sample as the mcap crate writes it with zstd chunks.
fn zstd_sample() -> Vec<u8> {
    let opts = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd));
    rewrite(opts, &|_, _| {}, "json")
}

fn read(b: &[u8]) -> Capture {
    read_mcap_bytes(b, "case.mcap").unwrap()
}

fn samples_lost(c: &Capture) -> u64 {
    c.damage.iter().filter_map(|e| e.samples_lost.exact()).sum()
}

/// Offset of the first record inside the first chunk (uncompressed).
fn first_inner_record(b: &[u8]) -> usize {
    let chunk = crossride::capture::mcap_raw::records(&b[8..], 8)
        .into_iter()
        .find(|r| r.opcode == crossride::capture::mcap_raw::op::CHUNK)
        .unwrap();
    let h = crossride::capture::mcap_raw::chunk_header(chunk.body).unwrap();
    chunk.offset as usize + 9 + h.header_len
}

#[test]
fn a_crafted_record_length_inside_a_chunk_loses_nothing_after_it() {
    let b = rewrite(
        mcap::WriteOptions::new().compression(None),
        &|_, _| {},
        "json",
    );
    let whole = read(&b);
    let at = first_inner_record(&b);
    let mut m = b.clone();
    m[at + 1..at + 9].copy_from_slice(&(1u64 << 32).to_le_bytes());
    let c = read(&m);
    // the record was skipped and reading resumed: every sample is there
    assert_eq!(c.samples(), whole.samples());
    assert!(c
        .damage
        .iter()
        .any(|e| e.cause == DamageCause::BadRecord && e.bytes.is_some_and(|r| r[0] == at as u64)));
    // the chunk's CRC fails: its samples are read but not vouched for
    assert!(c
        .damage
        .iter()
        .any(|e| e.cause == DamageCause::ChunkCrc && e.samples_suspect > 0));
}

#[test]
fn a_changed_digit_in_an_uncompressed_chunk_is_caught() {
    let b = rewrite(
        mcap::WriteOptions::new().compression(None),
        &|_, _| {},
        "json",
    );
    let at = first_inner_record(&b);
    let i = at
        + b[at..]
            .windows(10)
            .position(|w| w == b"\"seat_v\":[")
            .unwrap()
        + 10;
    let mut m = b.clone();
    m[i] = if m[i] == b'3' { b'4' } else { b'3' };
    let c = read(&m);
    let e = c
        .damage
        .iter()
        .find(|e| e.cause == DamageCause::ChunkCrc)
        .expect("CRC mismatch");
    let [t0, t1] = e.t_s.unwrap();
    assert!(t0 <= 0.0 + 1e-9 && t1 > 1.0, "{e:?}");
    // convert says so
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("digit.mcap");
    std::fs::write(&input, &m).unwrap();
    let out = dir.path().join("o.mcap");
    let (code, _, err) = crossride(&["convert", input.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("chunk_crc"), "{err}");
}

#[test]
fn a_zeroed_compression_name_costs_its_chunk_exactly() {
    let b = zstd_sample();
    let whole = read(&b);
    let recs = crossride::capture::mcap_raw::records(&b[8..], 8);
    let chunks: Vec<_> = recs.iter().filter(|r| r.opcode == 6).collect();
    assert!(chunks.len() > 2);
    // the second chunk: there are samples on both sides to count by
    let body = chunks[1].offset as usize + 9;
    let mut m = b.clone();
    m[body + 28..body + 32].fill(0);
    let c = read(&m);
    let lost = samples_lost(&c);
    assert!(lost > 1000, "{:?}", c.damage);
    assert_eq!(c.samples() as u64 + lost, whole.samples() as u64);
    // not a dropout of the logger
    assert!(c
        .defects
        .iter()
        .all(|d| !matches!(d.kind, crossride::capture::DefectKind::Dropout { .. })));
}

#[test]
fn a_damaged_summary_does_not_hide_intact_chunks() {
    let b = zstd_sample();
    let whole = read(&b);
    let recs = crossride::capture::mcap_raw::records(&b[8..], 8);
    let de = recs.iter().position(|r| r.opcode == 0x0F).unwrap();
    let schema = recs[de..].iter().find(|r| r.opcode == 3).unwrap();
    let mut m = b.clone();
    // a byte of the summary's schema copy (its name), then a cut inside the summary
    m[schema.offset as usize + 9 + 6] ^= 1;
    let last = recs.last().unwrap();
    m.truncate(last.offset as usize - 5);
    let c = read(&m);
    assert_eq!(c.samples(), whole.samples());
    assert_eq!(c.nmea.len(), whole.nmea.len());
    let t = c
        .damage
        .iter()
        .find(|e| e.cause == DamageCause::Truncated)
        .unwrap();
    assert_eq!(
        t.samples_lost,
        Loss::Exact(0),
        "cut after the data end: nothing lost"
    );
    // a summary whose CRC fails, not cut: scanned instead, and said
    let mut m = b.clone();
    m[schema.offset as usize + 9 + 6] ^= 1;
    let c = read(&m);
    assert_eq!(c.samples(), whole.samples());
    assert!(c
        .damage
        .iter()
        .any(|e| e.cause == DamageCause::SummaryDamaged));
}

#[test]
fn an_unknown_encoding_on_a_capture_topic_is_refused() {
    let b = rewrite(mcap::WriteOptions::new(), &|_, _| {}, "cbor");
    let e = read_mcap_bytes(&b, "cbor.mcap").unwrap_err().to_string();
    assert!(
        e.contains("cbor.mcap") && e.contains("/accel") && e.contains("cbor"),
        "{e}"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cbor.mcap");
    std::fs::write(&p, &b).unwrap();
    let (code, _, err) = crossride(&["info", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_foreign_topic_is_kept_by_convert() {
    let notes = |w: &mut McapWriter, t: u64| {
        let s = w.add_schema("notes.Note", "jsonschema", b"{}").unwrap();
        let mut md = BTreeMap::new();
        md.insert("who".to_string(), "driver".to_string());
        let ch = w.add_channel(s, "/notes", "json", &md).unwrap();
        for k in 0..3u32 {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k,
                log_time: t - u64::from(k) * 1_000_000_000,
                publish_time: t,
            };
            w.write_to_known_channel(&h, format!("{{\"note\":{k}}}").as_bytes())
                .unwrap();
        }
    };
    let b = rewrite(mcap::WriteOptions::new(), &notes, "json");
    let c = read(&b);
    assert!(
        c.damage.is_empty(),
        "another topic is not damage: {:?}",
        c.damage
    );
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("notes.mcap");
    std::fs::write(&input, &b).unwrap();
    let (code, out, err) = crossride(&["info", input.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["foreign_topics"][0]["topic"], "/notes");
    assert_eq!(v["foreign_topics"][0]["messages"], 3);
    let output = dir.path().join("o.mcap");
    let (code, _, err) = crossride(&["convert", input.to_str().unwrap(), output.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    // read back with the mcap crate: the same messages, schema and metadata
    let o = std::fs::read(&output).unwrap();
    let got: Vec<(u32, u64, Vec<u8>)> = mcap::MessageStream::new(&o)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/notes")
        .map(|m| {
            assert_eq!(m.channel.metadata["who"], "driver");
            assert_eq!(m.channel.schema.as_ref().unwrap().name, "notes.Note");
            (m.sequence, m.log_time, m.data.to_vec())
        })
        .collect();
    let want: Vec<(u32, u64, Vec<u8>)> = mcap::MessageStream::new(&b)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/notes")
        .map(|m| (m.sequence, m.log_time, m.data.to_vec()))
        .collect();
    let mut got = got;
    let mut want = want;
    got.sort();
    want.sort();
    assert_eq!(got, want);
    // to CSV they cannot go: said, and exit 3
    let (code, _, err) = crossride(&[
        "convert",
        input.to_str().unwrap(),
        dir.path().join("c").to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("/notes") && err.contains("3 messages"),
        "{err}"
    );
}

#[test]
fn messages_on_an_undeclared_channel_are_in_the_ledger() {
    let b = rewrite(
        mcap::WriteOptions::new().use_chunks(false),
        &|_, _| {},
        "json",
    );
    let whole = read(&b);
    // the 50th /accel message's channel id made one that nothing declares
    let recs = crossride::capture::mcap_raw::records(&b[8..], 8);
    let accel_id = mcap::Summary::read(&b)
        .unwrap()
        .unwrap()
        .channels
        .values()
        .find(|c| c.topic == "/accel")
        .unwrap()
        .id;
    let msg = recs
        .iter()
        .filter(|r| r.opcode == 5 && u16::from_le_bytes([r.body[0], r.body[1]]) == accel_id)
        .nth(50)
        .unwrap();
    let mut m = b.clone();
    let at = msg.offset as usize + 9;
    m[at..at + 2].copy_from_slice(&999u16.to_le_bytes());
    let c = read(&m);
    let e = c
        .damage
        .iter()
        .find(|e| e.cause == DamageCause::UndeclaredChannel)
        .expect("an entry");
    assert!(e.detail.contains("999"), "{e:?}");
    assert_eq!(e.bytes.unwrap()[0], msg.offset);
    // the block it held is missing, and charged to it, exactly
    assert_eq!(e.samples_lost, Loss::Exact(100));
    assert_eq!(c.samples() + 100, whole.samples());
}
