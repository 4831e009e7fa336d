//! The capture readers' fast paths (decimals eight bytes at a time, the
//! tight loop over a JSON array's fixed-point elements, zstd chunks decoded
//! in one call) against the slower reference paths they replaced
//! (`capture::use_reference_paths`), on whole files: the sample and the
//! real files of the shared folder, and damaged copies of the sample (cut,
//! flipped, zeroed, with bad values). Every read must give the same capture,
//! bit for bit (f64s compared by their bits through `Debug`), the same damage
//! ledger, or the same error.
//!
//! One test only: the switch is global, and the test binary's other tests
//! would otherwise run beside it.
mod common;

use crossride::capture::{self, read_csv_text, read_mcap_bytes, CaptureResult};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::path::{Path, PathBuf};

/// A read's outcome as text: `Debug` prints every f64 in its shortest
/// round-trip form, so equal texts are equal bits (`-0.0` included).
fn outcome(r: CaptureResult<capture::Capture>) -> String {
    match r {
        Ok(c) => format!("{c:?}"),
        Err(e) => format!("error: {e}"),
    }
}

/// The same read with the fast paths and with the reference paths.
fn both(what: &str, read: impl Fn() -> String) {
    capture::use_reference_paths(false);
    let fast = read();
    capture::use_reference_paths(true);
    let slow = read();
    capture::use_reference_paths(false);
    assert!(fast == slow, "{what}: the fast paths read differently");
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// A damaged copy of `b`: cut, bytes flipped, a range zeroed, or (text)
/// a digit or a field changed.
fn mutate(b: &[u8], rng: &mut ChaCha8Rng, kind: usize, text: bool) -> Vec<u8> {
    let mut pick = |n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    let mut m = b.to_vec();
    let at = pick(m.len());
    match kind % 5 {
        0 => m.truncate(at),
        1 => {
            for _ in 0..1 + pick(7) {
                let i = pick(m.len());
                m[i] ^= 1 << pick(8);
            }
        }
        2 => {
            let end = (at + 1 + pick(4096)).min(m.len());
            m[at..end].fill(0);
        }
        3 if text => {
            // a digit turned into something a number cannot hold
            let i = (at..m.len()).find(|&i| m[i].is_ascii_digit()).unwrap_or(at);
            m[i] = b":/e.-+ "[pick(7)];
        }
        _ => {
            let i = pick(m.len());
            let byte = pick(256) as u8;
            m.insert(i, byte);
        }
    }
    m
}

#[test]
fn fast_paths_read_what_the_reference_paths_read() {
    let shared = common::shared_dir();
    let samples = shared.join("samples");
    // whole files, through `capture::read` (its file readers, the foreign
    // readers for the real files that are not captures)
    let mut files = Vec::new();
    files_under(&samples, &mut files);
    files_under(&shared.join("realdata"), &mut files);
    let mut read_files = 0;
    for f in &files {
        let name = f.to_string_lossy().into_owned();
        let ok = [
            ".mcap",
            ".accel.csv",
            ".csv",
            ".nmea",
            ".log",
            ".json",
            ".ubx",
            ".zip",
        ]
        .iter()
        .any(|s| name.ends_with(s));
        if !ok || std::fs::metadata(f).map_or(true, |m| m.len() > 64 << 20) {
            continue;
        }
        both(&name, || outcome(capture::read(&name)));
        read_files += 1;
    }
    assert!(read_files >= 5, "only {read_files} files read");

    // damaged copies of the sample, both forms, every MCAP compression
    let mcap = std::fs::read(samples.join("sample-30kmh.mcap")).expect("the sample MCAP");
    let csv = std::fs::read(samples.join("sample-30kmh.accel.csv")).expect("the sample CSV");
    let nmea = std::fs::read(samples.join("sample-30kmh.gps.nmea")).expect("the sample NMEA");
    let cap = read_mcap_bytes(&mcap, "sample.mcap").expect("the sample reads");
    let mut mcaps = vec![("zstd (committed)", mcap.clone())];
    for (label, c) in [
        ("lz4", capture::McapCompression::Lz4),
        ("none", capture::McapCompression::None),
        ("zstd", capture::McapCompression::Zstd),
    ] {
        let opts = capture::McapWriteOptions {
            compression: c,
            // small chunks: many of them, so mutants hit chunk bodies
            chunk_size: 64 << 10,
            ..Default::default()
        };
        mcaps.push((
            label,
            capture::write_mcap_bytes(&cap, &opts).expect("writes"),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0x696e_6765_7374);
    for (label, m) in &mcaps {
        both(&format!("{label} MCAP"), || {
            outcome(read_mcap_bytes(m, "m.mcap"))
        });
        for k in 0..40 {
            let d = mutate(m, &mut rng, k, false);
            both(&format!("{label} MCAP mutant {k}"), || {
                outcome(read_mcap_bytes(&d, "m.mcap"))
            });
        }
    }
    both("CSV", || outcome(read_csv_text(&csv, Some(&nmea), "s")));
    for k in 0..60 {
        let d = mutate(&csv, &mut rng, k, true);
        both(&format!("CSV mutant {k}"), || {
            outcome(read_csv_text(&d, Some(&nmea), "s"))
        });
    }
}
