//! Writing a field day's files into a directory: the capture through the
//! library's writers (`crossride::capture::{write_csv, write_mcap_bytes}`), the
//! catalogue and the truth.
//!
//! The MCAP file is what the logger writes: zstd chunks of 1 MiB, 100-sample
//! `/accel` blocks, `/gps/nmea`, no extra channels. A power cut
//! (`--power-cut T`) keeps the file up to the middle of the chunk that holds
//! logger time T and drops everything after it, summary included.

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
        .position(|c| t_of(c.message_end_time) >= t_cut)
        .unwrap_or(chunks.len() - 1);
    let c = &chunks[k];
    let offset = c.chunk_start_offset + c.chunk_length / 2;
    bytes.truncate(offset as usize);
    let survived_s = if k == 0 {
        None
    } else {
        Some(t_of(chunks[k - 1].message_end_time))
    };
    // What a lenient reader still gets out of the cut chunk.
    let readable = crossride::capture::read_mcap_bytes(&bytes, "power-cut")
        .ok()
        .and_then(|c| {
            c.blocks
                .last()
                .map(|b| b.t0_s + (b.seat_v.len() as f64 - 1.0) / 1000.0)
        });
    Ok((
        bytes,
        Some(PowerCut {
            requested_s: t_cut,
            byte_offset: offset,
            last_complete_chunk_end_s: survived_s,
            last_sample_readable_s: readable,
        }),
    ))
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
