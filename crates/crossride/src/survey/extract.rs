//! The survey's map step: a capture read, its passes found, and only the
//! stretches of record around them kept, as a [`PassExtract`] that the
//! reduce step ([`super::reduce`]) turns into the same survey as the whole
//! capture would have given. Captures are independent until the
//! calibration pools their passes, so the map runs anywhere (another
//! process, another machine) and only the extracts travel.
//!
//! The extract file is MCAP (`crossride.extract/1`, docs/survey.md#extracts):
//! a `crossride.extract` metadata record, one CBOR message on
//! `/extract/header` (the capture's survey entry, its passes, what the
//! reduce needs of the capture besides its samples) and one CBOR message
//! per kept stretch on `/extract/stretch`. CBOR, not JSON, because every
//! f64 must come back bit for bit, NaN included: the reduce's result is
//! compared with the one-process survey's for equality.
//! [`to_mcap_bytes`] and [`from_mcap_bytes`] do no I/O; [`write`] and
//! [`read`] are the file wrappers.

use super::record::CaptureEntry;
use crate::calibrate::inputs::{STAT_POST_S, STAT_PRE_S};
use crate::calibrate::vehicle_fit::{SEGMENT_POST_S, SEGMENT_PRE_S};
use crate::capture::{Block, Capture, Metadata, NmeaLine, ReadOptions, Sensor};
use crate::places::{analyze, Catalog, CatalogError, PassRecord};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The extract format this code writes; a file of another major version is
/// refused.
pub const EXTRACT_FORMAT: &str = "crossride.extract/1";
/// Name of the MCAP metadata record that marks a file as an extract.
pub const EXTRACT_META: &str = "crossride.extract";
/// The topic of the header message.
pub const HEADER_TOPIC: &str = "/extract/header";
/// The topic of the stretch messages.
pub const STRETCH_TOPIC: &str = "/extract/stretch";
/// The suffix `crossride extract` gives its files, and `survey
/// --from-extracts` looks for.
pub const EXTRACT_SUFFIX: &str = ".extract.mcap";

/// Record kept beyond what the later stages read, s: their segments are
/// cut at whole samples around the times they ask for.
const SLACK_S: f64 = 0.1;

/// Seconds of record the later stages read before a pass's window start:
/// the largest lead of the calibration's crossing statistics, its bump
/// segments and the diagnosis's events.
pub fn lead_s() -> f64 {
    [STAT_PRE_S, SEGMENT_PRE_S, crate::diagnose::events::PRE_S]
        .into_iter()
        .fold(0.0, f64::max)
        + SLACK_S
}

/// Seconds of record the later stages read after a pass's window end.
pub fn tail_s() -> f64 {
    [STAT_POST_S, SEGMENT_POST_S, crate::diagnose::events::POST_S]
        .into_iter()
        .fold(0.0, f64::max)
        + SLACK_S
}

/// A capture's contribution to a survey: its entry in the report, its
/// passes, and its record cut to the stretches around them.
#[derive(Clone, Debug, PartialEq)]
pub struct PassExtract {
    /// The capture's entry in the report (path, read, error, duration,
    /// summary with the damage ledger and the latency model).
    pub entry: CaptureEntry,
    /// Every pass found, ok or rejected.
    pub passes: Vec<PassRecord>,
    /// Closest the track came to each catalogue place, m (the summary's
    /// `closest_m`, which `report.json` does not carry).
    pub closest_m: Vec<Option<f64>>,
    /// The record cut to the stretches (`None` when the capture could not
    /// be read). Its blocks keep their run's `t0_s` with a
    /// [`Block::first_index`]: only the segment cutters
    /// ([`Capture::segment_each_mps2`]) and the GPS sentences are meant to
    /// be used on it, not the pass analysis.
    pub record: Option<Capture>,
    /// CRC-32 of the catalogue file's bytes the passes were found with.
    pub catalog_crc32: u32,
}

/// An extract that could not be read or does not fit the survey.
#[derive(Debug, thiserror::Error)]
pub enum ExtractError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        source: std::io::Error,
    },
    /// The file is not a readable extract.
    #[error("{path}: {place}: {message}")]
    Format {
        /// The file.
        path: String,
        /// Where in it (a record, a message).
        place: String,
        /// What is wrong.
        message: String,
    },
    /// The extract was made against another catalogue than the survey's.
    #[error("{path}: made with another catalogue (CRC-32 {found:08x}, the survey's {wanted:08x}): its passes are not this catalogue's")]
    Catalog {
        /// The file.
        path: String,
        /// The extract's catalogue CRC.
        found: u32,
        /// The survey's.
        wanted: u32,
    },
}

/// The catalogue and the CRC-32 of its file's bytes, from one read: the
/// CRC is what an extract carries, so that the reduce refuses extracts of
/// another catalogue.
///
/// # Errors
/// [`CatalogError`] as [`Catalog::read`] gives it.
pub fn read_catalog(path: &str) -> Result<(Catalog, u32), CatalogError> {
    let text = crate::safe_io::read_text(path).map_err(|e| CatalogError::NotCollection {
        file: path.into(),
        detail: format!("cannot read: {e}"),
    })?;
    Ok((
        Catalog::parse(&text, path)?,
        crc32fast::hash(text.as_bytes()),
    ))
}

/// The span of logger time `[a, b]` a pass's later stages read.
fn span_s(p: &PassRecord, catalog: &Catalog) -> Option<(f64, f64)> {
    let t0 = p.t_start_s?;
    let mut end = p.t_end_s.unwrap_or(t0);
    let window_m = catalog
        .places
        .iter()
        .find(|x| x.id == p.place_id)
        .map(|x| x.window_m());
    if let (Some(w), Some(v)) = (window_m, p.speed_kmh.map(|k| k / 3.6)) {
        // the stages use no pass slower than 0.5 m/s
        end = end.max(t0 + w / v.max(0.5));
    }
    Some((t0 - lead_s(), end + tail_s()))
}

/// `cap` cut to the stretches of its runs that the passes' later stages
/// read: each stretch a [`Block`] with its run's `t0_s` and
/// [`Block::first_index`], overlapping spans merged.
pub fn crop(cap: &Capture, passes: &[PassRecord], catalog: &Catalog) -> Capture {
    let fs = cap.rate_hz();
    let mut spans: Vec<(f64, f64)> = passes.iter().filter_map(|p| span_s(p, catalog)).collect();
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut blocks = Vec::new();
    for b in &cap.blocks {
        let (first, n) = (b.first_index, b.len());
        let mut ranges: Vec<(usize, usize)> = Vec::new();
        for &(a_s, b_s) in &spans {
            let lo = ((a_s - b.t0_s) * fs).floor() - 1.0;
            let hi = ((b_s - b.t0_s) * fs).ceil() + 2.0;
            let lo = (lo.max(first as f64) as usize).min(first + n);
            let hi = (hi.max(first as f64) as usize).min(first + n);
            if lo >= hi || !(a_s.is_finite() && b_s.is_finite()) {
                continue;
            }
            match ranges.last_mut() {
                Some(r) if lo <= r.1 => r.1 = r.1.max(hi),
                _ => ranges.push((lo, hi)),
            }
        }
        for (lo, hi) in ranges {
            let cut = |v: &[f64]| {
                v.get(lo - first..hi - first)
                    .map_or(Vec::new(), <[f64]>::to_vec)
            };
            blocks.push(Block {
                t0_s: b.t0_s,
                first_index: lo,
                seat_v: cut(&b.seat_v),
                floor_v: cut(&b.floor_v),
                ..Block::default()
            });
        }
    }
    Capture {
        source: cap.source.clone(),
        format: cap.format.clone(),
        meta: cap.meta.clone(),
        seat: cap.seat.clone(),
        floor: cap.floor.clone(),
        blocks,
        nmea: cap.nmea.clone(),
        ..Capture::default()
    }
}

/// The map step of one capture: read it, find its passes, keep the
/// stretches. An unreadable capture is an extract too, with its error in
/// the entry and no record, so the reduce reports it as the survey would.
pub fn map(path: &str, read: &ReadOptions, catalog: &Catalog, catalog_crc32: u32) -> PassExtract {
    match crate::capture::read_with(path, read) {
        Ok(cap) => {
            let (passes, summary) = analyze(&cap, catalog, &super::pass_config());
            let closest_m = summary.closest_m.clone();
            PassExtract {
                entry: CaptureEntry {
                    path: path.to_string(),
                    read: true,
                    error: summary.error.clone(),
                    duration_s: super::duration_s(&cap),
                    summary: Some(summary),
                },
                record: Some(crop(&cap, &passes, catalog)),
                passes,
                closest_m,
                catalog_crc32,
            }
        }
        Err(e) => PassExtract {
            entry: CaptureEntry {
                path: path.to_string(),
                read: false,
                error: Some(e.to_string()),
                duration_s: None,
                summary: None,
            },
            passes: Vec::new(),
            closest_m: Vec::new(),
            record: None,
            catalog_crc32,
        },
    }
}

/// What the header message holds.
#[derive(Serialize, Deserialize)]
struct Header {
    format: String,
    catalog_crc32: u32,
    entry: CaptureEntry,
    passes: Vec<PassRecord>,
    closest_m: Vec<Option<f64>>,
    record: Option<RecordHead>,
}

/// The record less its samples.
#[derive(Serialize, Deserialize)]
struct RecordHead {
    source: String,
    format: String,
    meta: Metadata,
    seat: Option<Sensor>,
    floor: Option<Sensor>,
    nmea: Vec<NmeaLine>,
    stretches: usize,
}

/// One kept stretch of a run.
#[derive(Serialize, Deserialize)]
struct Stretch {
    t0_s: f64,
    first_index: usize,
    seat_v: Vec<f64>,
    floor_v: Vec<f64>,
}

fn cbor<T: Serialize>(x: &T, what: &str) -> Result<Vec<u8>, ExtractError> {
    let mut out = Vec::new();
    ciborium::into_writer(x, &mut out).map_err(|e| ExtractError::Format {
        path: String::new(),
        place: what.into(),
        message: e.to_string(),
    })?;
    Ok(out)
}

/// The extract as MCAP bytes (zstd chunks).
///
/// # Errors
/// [`ExtractError::Format`] when encoding fails (it does not for a valid
/// extract).
pub fn to_mcap_bytes(x: &PassExtract) -> Result<Vec<u8>, ExtractError> {
    let fail = |place: &str, e: mcap::McapError| ExtractError::Format {
        path: x.entry.path.clone(),
        place: place.into(),
        message: e.to_string(),
    };
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(concat!("crossride/", env!("CARGO_PKG_VERSION")))
        .create(std::io::Cursor::new(Vec::new()))
        .map_err(|e| fail("header", e))?;
    let meta = BTreeMap::from([
        ("format".to_string(), EXTRACT_FORMAT.to_string()),
        ("capture".to_string(), x.entry.path.clone()),
        ("passes".to_string(), x.passes.len().to_string()),
    ]);
    w.write_metadata(&mcap::records::Metadata {
        name: EXTRACT_META.into(),
        metadata: meta,
    })
    .map_err(|e| fail("metadata", e))?;
    let none = BTreeMap::new();
    let hc = w
        .add_channel(0, HEADER_TOPIC, "cbor", &none)
        .map_err(|e| fail("header channel", e))?;
    let sc = w
        .add_channel(0, STRETCH_TOPIC, "cbor", &none)
        .map_err(|e| fail("stretch channel", e))?;
    let record = x.record.as_ref();
    let header = Header {
        format: EXTRACT_FORMAT.into(),
        catalog_crc32: x.catalog_crc32,
        entry: x.entry.clone(),
        passes: x.passes.clone(),
        closest_m: x.closest_m.clone(),
        record: record.map(|c| RecordHead {
            source: c.source.clone(),
            format: c.format.clone(),
            meta: c.meta.clone(),
            seat: c.seat.clone(),
            floor: c.floor.clone(),
            nmea: c.nmea.clone(),
            stretches: c.blocks.len(),
        }),
    };
    let msg = |seq: u32, t_s: f64| mcap::records::MessageHeader {
        channel_id: 0,
        sequence: seq,
        // logger time, ns, so that a viewer lays the stretches out in time
        log_time: (t_s.max(0.0) * 1e9) as u64,
        publish_time: (t_s.max(0.0) * 1e9) as u64,
    };
    let bytes = cbor(&header, "header")?;
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: hc,
            ..msg(0, 0.0)
        },
        &bytes,
    )
    .map_err(|e| fail("header", e))?;
    if let Some(c) = record {
        let fs = c.rate_hz();
        for (i, b) in c.blocks.iter().enumerate() {
            let s = Stretch {
                t0_s: b.t0_s,
                first_index: b.first_index,
                seat_v: b.seat_v.clone(),
                floor_v: b.floor_v.clone(),
            };
            let bytes = cbor(&s, &format!("stretch {i}"))?;
            let t_s = b.t0_s + b.first_index as f64 / fs;
            let h = mcap::records::MessageHeader {
                channel_id: sc,
                ..msg(i as u32, if t_s.is_finite() { t_s } else { 0.0 })
            };
            w.write_to_known_channel(&h, &bytes)
                .map_err(|e| fail(&format!("stretch {i}"), e))?;
        }
    }
    w.finish().map_err(|e| fail("footer", e))?;
    Ok(w.into_inner().into_inner())
}

/// An extract from MCAP bytes; `file` names it in errors.
///
/// # Errors
/// [`ExtractError::Format`] naming the place: not MCAP, no header, another
/// format version, a message that does not decode, a stretch missing.
pub fn from_mcap_bytes(bytes: &[u8], file: &str) -> Result<PassExtract, ExtractError> {
    let bad = |place: &str, message: String| ExtractError::Format {
        path: file.into(),
        place: place.into(),
        message,
    };
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad("file", e.to_string()))?;
    let mut header: Option<Header> = None;
    let mut stretches: Vec<(u32, Stretch)> = Vec::new();
    for (i, m) in stream.enumerate() {
        let m = m.map_err(|e| bad(&format!("message {i}"), e.to_string()))?;
        match m.channel.topic.as_str() {
            HEADER_TOPIC => {
                let h: Header = ciborium::from_reader(&m.data[..])
                    .map_err(|e| bad(HEADER_TOPIC, e.to_string()))?;
                if h.format != EXTRACT_FORMAT {
                    return Err(bad(
                        HEADER_TOPIC,
                        format!(
                            "format {} (this crossride reads {EXTRACT_FORMAT})",
                            h.format
                        ),
                    ));
                }
                header = Some(h);
            }
            STRETCH_TOPIC => {
                let s: Stretch = ciborium::from_reader(&m.data[..])
                    .map_err(|e| bad(&format!("{STRETCH_TOPIC} {}", m.sequence), e.to_string()))?;
                stretches.push((m.sequence, s));
            }
            _ => {}
        }
    }
    let h = header.ok_or_else(|| {
        bad(
            "file",
            format!("no {HEADER_TOPIC} message: not a crossride extract"),
        )
    })?;
    stretches.sort_by_key(|(seq, _)| *seq);
    let record = match h.record {
        None => None,
        Some(r) => {
            if stretches.len() != r.stretches
                || stretches
                    .iter()
                    .enumerate()
                    .any(|(i, (seq, _))| *seq as usize != i)
            {
                return Err(bad(
                    STRETCH_TOPIC,
                    format!(
                        "{} of the header's {} stretches, or out of sequence",
                        stretches.len(),
                        r.stretches
                    ),
                ));
            }
            Some(Capture {
                source: r.source,
                format: r.format,
                meta: r.meta,
                seat: r.seat,
                floor: r.floor,
                nmea: r.nmea,
                blocks: stretches
                    .into_iter()
                    .map(|(_, s)| Block {
                        t0_s: s.t0_s,
                        first_index: s.first_index,
                        seat_v: s.seat_v,
                        floor_v: s.floor_v,
                        ..Block::default()
                    })
                    .collect(),
                ..Capture::default()
            })
        }
    };
    Ok(PassExtract {
        entry: h.entry,
        passes: h.passes,
        closest_m: h.closest_m,
        record,
        catalog_crc32: h.catalog_crc32,
    })
}

/// Write an extract to `path`, atomically.
///
/// # Errors
/// [`ExtractError::Io`] when the file cannot be written.
pub fn write(x: &PassExtract, path: &Path) -> Result<(), ExtractError> {
    let bytes = to_mcap_bytes(x)?;
    crate::safe_io::atomic_write(path, &bytes).map_err(|source| ExtractError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Read an extract file.
///
/// # Errors
/// [`ExtractError::Io`] or [`ExtractError::Format`].
pub fn read(path: &Path) -> Result<PassExtract, ExtractError> {
    let file = path.display().to_string();
    let bytes = crate::safe_io::read_regular(path, 4 << 30).map_err(|source| ExtractError::Io {
        path: file.clone(),
        source,
    })?;
    from_mcap_bytes(&bytes, &file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> (Capture, Catalog, u32) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let cat_path = dir.join("fieldday-4min.catalog.geojson");
        let cap = crate::capture::read(dir.join("fieldday-4min").to_str().unwrap()).unwrap();
        let (cat, crc) = read_catalog(cat_path.to_str().unwrap()).unwrap();
        (cap, cat, crc)
    }

    #[test]
    fn the_margins_cover_every_stage_that_reads_the_record() {
        assert!(lead_s() > STAT_PRE_S && lead_s() > crate::diagnose::events::PRE_S);
        assert!(lead_s() > SEGMENT_PRE_S);
        assert!(tail_s() > STAT_POST_S && tail_s() > crate::diagnose::events::POST_S);
        assert!(tail_s() > SEGMENT_POST_S);
    }

    #[test]
    fn a_cut_record_gives_every_pass_segment_bit_for_bit() {
        let (cap, cat, _) = fixture();
        let (passes, _) = analyze(&cap, &cat, &super::super::pass_config());
        let cut = crop(&cap, &passes, &cat);
        assert!(cut.samples() < cap.samples(), "the cut keeps less");
        let mut n = 0;
        for p in &passes {
            let Some((a, b)) = span_s(p, &cat) else {
                continue;
            };
            // spans the stages ask for, and ones inside them
            for (x, y) in [
                (a + SLACK_S, b - SLACK_S),
                (a + 1.0, b - 0.7),
                (p.t_start_s.unwrap(), b - SLACK_S),
            ] {
                let whole = cap.segment_each_mps2(x, y);
                if whole.is_none() {
                    continue;
                }
                let part = cut.segment_each_mps2(x, y);
                let bits = |s: &Option<crate::capture::series::ChannelSegment>| {
                    s.as_ref().map(|(t, a, b)| {
                        let v = |c: &Option<Vec<f64>>| {
                            c.as_ref()
                                .map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                        };
                        (t.to_bits(), v(a), v(b))
                    })
                };
                assert_eq!(bits(&whole), bits(&part), "{} at {x}..{y}", p.place_id);
                n += 1;
            }
        }
        assert!(n > 20, "{n} segments compared");
    }

    /// The 4-minute fixture's extract, made here from its parts.
    fn fixture_extract() -> PassExtract {
        let (cap, cat, crc) = fixture();
        let (passes, summary) = analyze(&cap, &cat, &super::super::pass_config());
        PassExtract {
            entry: CaptureEntry {
                path: "fieldday-4min".into(),
                read: true,
                error: None,
                duration_s: Some(cap.duration_s()),
                summary: Some(summary.clone()),
            },
            record: Some(crop(&cap, &passes, &cat)),
            passes,
            closest_m: summary.closest_m.clone(),
            catalog_crc32: crc,
        }
    }

    #[test]
    fn an_extract_comes_back_from_its_file_as_it_was() {
        let x = fixture_extract();
        let bytes = to_mcap_bytes(&x).unwrap();
        let back = from_mcap_bytes(&bytes, "x.extract.mcap").unwrap();
        // PartialEq on f64 would call NaN unequal to itself: compare the
        // debug texts, which print every bit that differs. The record and
        // the passes come back whole; of the summary, what it serialises
        // (the latency model's covariance is the estimator's own and stays
        // behind, as in report.json), so its re-encoding is the same bytes.
        assert_eq!(format!("{:?}", back.record), format!("{:?}", x.record));
        assert_eq!(format!("{:?}", back.passes), format!("{:?}", x.passes));
        assert_eq!(back.closest_m, x.closest_m);
        assert_eq!(to_mcap_bytes(&back).unwrap(), bytes);
    }

    #[test]
    fn a_damaged_or_foreign_file_is_refused_with_its_place() {
        let bytes = to_mcap_bytes(&fixture_extract()).unwrap();
        let cut = &bytes[..bytes.len() / 2];
        let e = from_mcap_bytes(cut, "half.extract.mcap")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("half.extract.mcap: "), "{e}");
        let cap_bytes =
            crate::capture::write_mcap_bytes(&fixture().0, &Default::default()).unwrap();
        let e = from_mcap_bytes(&cap_bytes, "a-capture.mcap")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a crossride extract"), "{e}");
    }
}
