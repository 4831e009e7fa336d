//! Writing a field day's files into a directory: the capture through the
//! library's writers (`crossride::capture::{write_csv, write_mcap_bytes}`), the
//! catalogue and the truth.
//!
//! The MCAP file is what the logger writes: zstd chunks of 1 MiB, 100-sample
//! `/accel` blocks, `/gps/nmea`, no extra channels. A power cut
//! (`--power-cut T`) keeps the chunks written whole before logger time T and
//! the opening header of the chunk being filled at T; see [`mcap_bytes`].

use super::config::Format;
use super::generate::FieldDay;
use super::output::{capture_files, catalogue, json_text, truth, PowerCut};
use crossride::capture::{write_csv, write_mcap_bytes, McapCompression, McapWriteOptions};
use std::fs;
use std::io;
use std::path::Path;

fn io_err(e: impl std::fmt::Display) -> io::Error {
    io::Error::other(e.to_string())
}

/// The logger's MCAP options.
pub fn logger_options() -> McapWriteOptions {
    McapWriteOptions {
        compression: McapCompression::Zstd,
        chunk_size: 1 << 20,
        block_samples: 100,
        gps_fix: false,
    }
}

/// The MCAP bytes of a field day, cut off when a power cut is configured.
///
/// The power-cut model: the logger fills a chunk in memory and compresses and
/// writes it (with its message index records) when it is full, i.e. at the time
/// of its last message; when it opens a chunk it has already put down the chunk
/// record's opcode, length and header. A cut at logger time T therefore leaves
/// every chunk whose last message is before T, whole, followed by the opening
/// header of the chunk being filled at T and none of that chunk's records (they
/// were still in memory). When T is after the last chunk, only the summary and
/// footer are lost.
///
/// The truth comes from the writer's own chunk and message indexes (the first
/// `/accel` message that was still in memory at T) and from the capture's own
/// sample times, never from a reader of the cut file.
pub fn mcap_bytes(fd: &FieldDay) -> io::Result<(Vec<u8>, Option<PowerCut>)> {
    let mut bytes = write_mcap_bytes(&fd.capture, &logger_options()).map_err(io_err)?;
    let Some(t_cut) = fd.cfg.power_cut_s else {
        return Ok((bytes, None));
    };
    let summary = mcap::read::Summary::read(&bytes)
        .map_err(io_err)?
        .ok_or_else(|| io_err("MCAP without summary"))?;
    let start_ns = crossride::capture::mcap_write::logger_start_ns(&fd.capture);
    let t_of = |ns: u64| (ns as i128 - start_ns) as f64 / 1e9;
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    let k = chunks
        .iter()
        .position(|c| t_of(c.message_end_time) >= t_cut);
    let offset = match k.map(|k| &chunks[k]) {
        Some(c) => c.chunk_start_offset + c.chunk_length - c.compressed_size,
        None => mcap::read::footer(&bytes).map_err(io_err)?.summary_start,
    };
    let first_lost_s = match k {
        Some(k) => first_accel_time(&summary, &bytes, &chunks[k..])?.map(t_of),
        None => None,
    };
    bytes.truncate(offset as usize);
    let complete = k.unwrap_or(chunks.len());
    let (samples_kept, last_sample) = samples_before(&fd.capture, first_lost_s);
    Ok((
        bytes,
        Some(PowerCut {
            requested_s: t_cut,
            byte_offset: offset,
            complete_chunks: complete,
            last_complete_chunk_end_s: complete
                .checked_sub(1)
                .map(|j| t_of(chunks[j].message_end_time)),
            first_lost_accel_s: first_lost_s,
            samples_kept,
            last_sample_readable_s: last_sample,
        }),
    ))
}

/// Log time of the first `/accel` message in `chunks` (in file order), from
/// the message index records the writer put after each chunk.
fn first_accel_time(
    summary: &mcap::read::Summary,
    bytes: &[u8],
    chunks: &[mcap::records::ChunkIndex],
) -> io::Result<Option<u64>> {
    for c in chunks {
        let idx = summary.read_message_indexes(bytes, c).map_err(io_err)?;
        let first = idx
            .iter()
            .filter(|(ch, _)| ch.topic == "/accel")
            .flat_map(|(_, e)| e.iter().map(|m| m.log_time))
            .min();
        if first.is_some() {
            return Ok(first);
        }
    }
    Ok(None)
}

/// Samples of the capture logged before `first_lost_s` (all when None) and
/// the last one's time, from the capture's own block start times and rate.
fn samples_before(
    cap: &crossride::capture::Capture,
    first_lost_s: Option<f64>,
) -> (usize, Option<f64>) {
    let rate = cap.meta.sample_rate_hz;
    // Half a sample below the lost message's stamp: its own first sample is lost.
    let limit = first_lost_s.map_or(f64::INFINITY, |t| t - 0.5 / rate);
    let (mut n, mut last) = (0usize, None);
    for b in &cap.blocks {
        let kept = (0..b.seat_v.len())
            .take_while(|&i| b.t0_s + i as f64 / rate < limit)
            .count();
        if kept > 0 {
            last = Some(b.t0_s + (kept - 1) as f64 / rate);
        }
        n += kept;
    }
    (n, last)
}

/// Write the capture, the catalogue and the truth as `dir/NAME.*`; returns the
/// file names written (the truth file last).
pub fn write_all(fd: &FieldDay, dir: &Path, name: &str, format: Format) -> io::Result<Vec<String>> {
    fs::create_dir_all(dir)?;
    let mut names = Vec::new();
    let mut cut = None;
    for path in capture_files(dir, name, format) {
        let file = path
            .file_name()
            .and_then(|f| f.to_str())
            .unwrap_or_default()
            .to_string();
        if file.ends_with(".mcap") {
            let (bytes, c) = mcap_bytes(fd)?;
            fs::write(&path, bytes)?;
            cut = c;
        } else if file.ends_with(".accel.csv") {
            write_csv(&fd.capture, &dir.join(name)).map_err(io_err)?;
        } else {
            continue; // the .gps.nmea comes with the .accel.csv
        }
        names.push(file);
    }
    if matches!(format, Format::Csv | Format::Both) {
        names.push(format!("{name}.gps.nmea"));
    }
    let cat = format!("{name}.catalog.geojson");
    fs::write(dir.join(&cat), json_text(&catalogue(&fd.scenario)))?;
    names.push(cat);
    let tname = format!("{name}.truth.json");
    fs::write(
        dir.join(&tname),
        json_text(&truth(fd, name, &names, cut.as_ref())),
    )?;
    names.push(tname);
    Ok(names)
}
