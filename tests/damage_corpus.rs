//! The damage ledger over a seeded corpus of mutated captures of both
//! formats: cuts, flipped bytes, inserted bytes, zeroed ranges, crafted
//! record lengths and bad values. For every mutant:
//! - nothing panics, and a read that fails is one of the documented errors
//!   (exit 2);
//! - conservation: every sample of the original that the mutant does not
//!   give back is in the ledger (exactly, within a bound, or as unknown
//!   after a cut) or is a dropout the mutant shows; the ledger never claims
//!   more lost than is missing;
//! - no silent change: a sample the mutant gives that is not the original's
//!   (another value, or a time the original has no sample at) lies inside a
//!   ledger entry's time range. The one exception is a CSV voltage whose
//!   digits changed into other digits: a CSV row carries no checksum, so
//!   nothing can tell it (docs/capture.md, Damage).
//!
//! The original is the sample written by another implementation of the
//! format; the mutations are drawn from a fixed seed, so a failure names a
//! mutant that can be made again.
mod common;

use common::{crossride, shared_bytes};
use crossride::capture::{
    mcap_raw, read_csv_text, read_mcap_bytes, write_mcap_bytes, Capture, CaptureError, ChannelName,
    DefectKind, Loss, McapCompression, McapWriteOptions,
};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::collections::HashMap;

const RATE_HZ: f64 = 1000.0;

fn tick(t_s: f64) -> i64 {
    (t_s * RATE_HZ).round() as i64
}

/// Samples by their tick: (seat, floor) bits.
fn samples_by_tick(c: &Capture) -> HashMap<i64, (u64, u64)> {
    let t = c.times_s();
    let s = c.channel_v(ChannelName::Seat);
    let f = c.channel_v(ChannelName::Floor);
    t.iter()
        .zip(s.iter().zip(&f))
        .map(|(t, (s, f))| (tick(*t), (s.to_bits(), f.to_bits())))
        .collect()
}

/// The first 20 s of the sample (20 000 samples, 60 sentences) as a CSV pair.
fn original_csv() -> (String, String) {
    let csv = String::from_utf8(shared_bytes("samples/sample-30kmh.accel.csv")).unwrap();
    let rows = 20_000;
    let head: Vec<&str> = csv.lines().take(8 + rows).collect();
    let nmea = String::from_utf8(shared_bytes("samples/sample-30kmh.gps.nmea")).unwrap();
    let lines: Vec<&str> = nmea
        .lines()
        .filter(|l| l.split('\t').next().unwrap().parse::<f64>().unwrap() < 20.0)
        .collect();
    (head.join("\n") + "\n", lines.join("\n") + "\n")
}

fn mcap_opts(compression: McapCompression) -> McapWriteOptions {
    McapWriteOptions {
        compression,
        chunk_size: 16 * 1024,
        ..Default::default()
    }
}

#[derive(Default, Debug)]
struct Tally {
    mutants: usize,
    refused: usize,
    empty_ledger: usize,
    exact: usize,
    bounded: usize,
    unknown: usize,
    csv_value_changes: usize,
}

/// What the ledger says was lost, against what is missing.
struct Account {
    missing: u64,
    exact: u64,
    at_most: u64,
    unknown: usize,
    dropped: u64,
}

fn account(c: &Capture, orig: &HashMap<i64, (u64, u64)>) -> Account {
    let got = samples_by_tick(c);
    let missing = orig.keys().filter(|k| !got.contains_key(k)).count() as u64;
    let (mut exact, mut at_most, mut unknown) = (0, 0, 0);
    for e in &c.damage {
        match e.samples_lost {
            Loss::Exact(n) => exact += n,
            Loss::AtMost(n) => at_most += n,
            Loss::Unknown => unknown += 1,
        }
    }
    let dropped = c
        .defects
        .iter()
        .map(|d| match d.kind {
            DefectKind::Dropout { missing, .. } => missing,
            _ => 0,
        })
        .sum();
    Account {
        missing,
        exact,
        at_most,
        unknown,
        dropped,
    }
}

/// Check one mutant that was read; `csv`: value changes are allowed.
fn check_read(
    name: &str,
    c: &Capture,
    orig_cap: &Capture,
    orig: &HashMap<i64, (u64, u64)>,
    csv: bool,
    tally: &mut Tally,
) {
    let a = account(c, orig);
    let covered = |t_s: f64| {
        c.damage
            .iter()
            .any(|e| e.overlaps(t_s - 0.5 / RATE_HZ, t_s + 0.5 / RATE_HZ))
    };
    // no silent change
    let times = c.times_s();
    let (seat, floor) = (
        c.channel_v(ChannelName::Seat),
        c.channel_v(ChannelName::Floor),
    );
    let last_t = times.last().copied();
    for (i, t) in times.iter().enumerate() {
        let here = (seat[i].to_bits(), floor[i].to_bits());
        match orig.get(&tick(*t)) {
            Some(o) if *o == here => {}
            Some(_) if csv => tally.csv_value_changes += 1,
            Some(_) => assert!(covered(*t), "{name}: t_s {t}: value changed, no entry"),
            None => {
                // a last stamp made later than it was cannot be told from a
                // dropout of the logger before it: the dropout says it
                let after_dropout = Some(*t) == last_t && a.dropped > 0;
                assert!(
                    covered(*t) || after_dropout,
                    "{name}: sample at t_s {t} the original does not have, no entry: {:?}",
                    c.damage
                );
            }
        }
    }
    // A CSV cut just after a line end is a whole, shorter file: it cannot
    // say that rows followed. What it holds must be a prefix.
    let cut_at_line_end = csv && c.damage.is_empty() && name.contains(": cut at ");
    if cut_at_line_end {
        let l = last_t.map_or(i64::MIN, tick);
        assert!(
            orig.keys().all(|k| c_has(c, *k) || *k > l),
            "{name}: not a prefix"
        );
        tally.empty_ledger += 1;
        return;
    }
    // conservation
    assert!(
        a.exact <= a.missing,
        "{name}: the ledger says {} lost but {} are missing: {:?}",
        a.exact,
        a.missing,
        c.damage
    );
    if a.unknown == 0 {
        assert!(
            a.missing <= a.exact + a.at_most + a.dropped,
            "{name}: {} missing, ledger {} exact + {} at most, dropouts {}: {:?}",
            a.missing,
            a.exact,
            a.at_most,
            a.dropped,
            c.damage
        );
    }
    if c.damage.is_empty() {
        tally.empty_ledger += 1;
        assert_eq!(
            a.missing, a.dropped,
            "{name}: samples gone without an entry"
        );
        if !csv {
            let s: Vec<&str> = c.nmea.iter().map(|l| l.sentence.as_str()).collect();
            let o: Vec<&str> = orig_cap.nmea.iter().map(|l| l.sentence.as_str()).collect();
            assert_eq!(s, o, "{name}: sentences changed without an entry");
        }
    } else if a.unknown > 0 {
        tally.unknown += 1;
    } else if a.at_most > 0 {
        tally.bounded += 1;
    } else {
        assert_eq!(a.missing, a.exact + a.dropped, "{name}: {:?}", c.damage);
        tally.exact += 1;
    }
}

fn c_has(c: &Capture, k: i64) -> bool {
    c.times_s().binary_search_by(|t| tick(*t).cmp(&k)).is_ok()
}

fn check_refused(name: &str, e: &CaptureError, tally: &mut Tally) {
    let documented = matches!(
        e,
        CaptureError::BadMcap { .. }
            | CaptureError::NotACapture { .. }
            | CaptureError::Metadata { .. }
            | CaptureError::Malformed { .. }
    );
    assert!(documented, "{name}: {e}");
    assert!(e.to_string().len() < 600, "{name}: a long message: {e}");
    tally.refused += 1;
}

fn pick(rng: &mut ChaCha8Rng, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

/// Offsets of every record's length field, top level and inside
/// uncompressed chunks.
fn length_fields(m: &[u8]) -> Vec<(usize, u64)> {
    let mut out = Vec::new();
    for r in mcap_raw::records(&m[8..], 8) {
        out.push((r.offset as usize + 1, r.claimed_len));
        if r.opcode == mcap_raw::op::CHUNK {
            if let Some(h) = mcap_raw::chunk_header(r.body) {
                if h.compression.is_empty() {
                    let base = r.offset + 9 + h.header_len as u64;
                    let data = &r.body[h.header_len..];
                    for i in mcap_raw::records(data, base) {
                        out.push((i.offset as usize + 1, i.claimed_len));
                    }
                }
            }
        }
    }
    out
}

/// A mutant of `m` and its name.
fn mutate(
    m: &[u8],
    rng: &mut ChaCha8Rng,
    kind: usize,
    fields: &[(usize, u64)],
) -> (String, Vec<u8>) {
    let n = m.len();
    let mut b = m.to_vec();
    match kind {
        0 => {
            let at = pick(rng, n);
            b.truncate(at);
            (format!("cut at {at}"), b)
        }
        1 => {
            let k = 1 + pick(rng, 3);
            let mut at = Vec::new();
            for _ in 0..k {
                let i = pick(rng, n);
                b[i] ^= (rng.next_u32() as u8) | 1;
                at.push(i);
            }
            (format!("flip {at:?}"), b)
        }
        2 => {
            let at = pick(rng, n);
            let len = 1 + pick(rng, 16);
            let ins: Vec<u8> = (0..len).map(|_| rng.next_u32() as u8).collect();
            b.splice(at..at, ins);
            (format!("insert {len} at {at}"), b)
        }
        3 => {
            let at = pick(rng, n);
            let len = (1 + pick(rng, 256)).min(n - at);
            b[at..at + len].fill(0);
            (format!("zero {len} at {at}"), b)
        }
        _ => {
            let (at, len) = fields[pick(rng, fields.len())];
            let lens = [1u64 << 32, u64::MAX, 0, len + 1, len.saturating_sub(1)];
            let v = lens[pick(rng, lens.len())];
            b[at..at + 8].copy_from_slice(&v.to_le_bytes());
            (format!("length at {at} = {v}"), b)
        }
    }
}

#[test]
fn mcap_mutants_keep_the_ledger_honest() {
    let (csv, nmea) = original_csv();
    let cap = read_csv_text(csv.as_bytes(), Some(nmea.as_bytes()), "orig").unwrap();
    let orig = samples_by_tick(&cap);
    let mut tally = Tally::default();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for compression in [
        McapCompression::None,
        McapCompression::Zstd,
        McapCompression::Lz4,
    ] {
        let m = write_mcap_bytes(&cap, &mcap_opts(compression)).unwrap();
        let whole = read_mcap_bytes(&m, "whole.mcap").unwrap();
        assert!(whole.damage.is_empty(), "{:?}", whole.damage);
        let fields = length_fields(&m);
        for i in 0..75 {
            let (what, b) = mutate(&m, &mut rng, i % 5, &fields);
            let name = format!("{compression:?} mutant {i}: {what}");
            tally.mutants += 1;
            let r = std::panic::catch_unwind(|| read_mcap_bytes(&b, "mutant.mcap"));
            match r.unwrap_or_else(|_| panic!("{name}: panicked")) {
                Ok(c) => check_read(&name, &c, &cap, &orig, false, &mut tally),
                Err(e) => check_refused(&name, &e, &mut tally),
            }
        }
    }
    // bad values where damage puts them: one block's stamp text changed in
    // place (same length, so the file still frames) to -1 s, 1e308 s, a
    // time back, or far ahead
    let m = write_mcap_bytes(&cap, &mcap_opts(McapCompression::None)).unwrap();
    for (i, bad) in ["-1.00", "1e308", "3.000", "9.999", "99999"]
        .into_iter()
        .enumerate()
    {
        let k = 5_000 + 1_000 * i;
        let was = format!("\"t0_s\":{}.{:03},", k / 1000, k % 1000);
        let at = m
            .windows(was.len())
            .position(|w| w == was.as_bytes())
            .unwrap()
            + 7;
        let mut b = m.clone();
        b[at..at + 5].copy_from_slice(bad.as_bytes());
        let name = format!("block at {k} stamped {bad}");
        tally.mutants += 1;
        let r = read_mcap_bytes(&b, "bad.mcap").unwrap();
        check_read(&name, &r, &cap, &orig, false, &mut tally);
        let a = account(&r, &orig);
        assert_eq!((a.missing, a.exact), (100, 100), "{name}: {:?}", r.damage);
    }
    eprintln!("mcap corpus: {tally:?}");
    // the corpus reaches each kind of outcome
    assert!(
        tally.exact > 20 && tally.unknown > 5 && tally.refused > 0,
        "{tally:?}"
    );
}

/// A CSV mutant: the same kinds as MCAP, plus bad values, repeated rows and
/// stamps moved back.
fn mutate_csv(text: &str, rng: &mut ChaCha8Rng, kind: usize) -> (String, Vec<u8>) {
    let lines: Vec<&str> = text.lines().collect();
    let row = 9 + pick(rng, lines.len() - 9); // a data row (1-based line)
    let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let joined = |l: &[String]| (l.join("\n") + "\n").into_bytes();
    match kind {
        0..=3 => mutate(text.as_bytes(), rng, kind, &[]),
        4 => {
            let bad = ["NaN", "", "abc", "1e400", "-", "inf", "\u{0}\u{0}"][pick(rng, 7)];
            let mut f: Vec<&str> = lines[row - 1].split(',').collect();
            let col = pick(rng, 3);
            f[col] = bad;
            l[row - 1] = f.join(",");
            (format!("line {row} field {col} = {bad:?}"), joined(&l))
        }
        5 => {
            l.insert(row, lines[row - 1].to_string());
            (format!("line {row} repeated"), joined(&l))
        }
        _ => {
            let back = lines[row - 1 - pick(rng, 5).min(row - 10)]
                .split(',')
                .next()
                .unwrap();
            let rest = lines[row - 1].split_once(',').unwrap().1;
            l[row - 1] = format!("{back},{rest}");
            (format!("line {row} stamped {back}"), joined(&l))
        }
    }
}

#[test]
fn csv_mutants_keep_the_ledger_honest() {
    let (csv, nmea) = original_csv();
    let cap = read_csv_text(csv.as_bytes(), Some(nmea.as_bytes()), "orig").unwrap();
    assert!(cap.damage.is_empty());
    let orig = samples_by_tick(&cap);
    let mut tally = Tally::default();
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for i in 0..140 {
        let (what, b) = mutate_csv(&csv, &mut rng, i % 7);
        let name = format!("csv mutant {i}: {what}");
        tally.mutants += 1;
        let r = std::panic::catch_unwind(|| read_csv_text(&b, Some(nmea.as_bytes()), "mutant"));
        match r.unwrap_or_else(|_| panic!("{name}: panicked")) {
            Ok(c) => check_read(&name, &c, &cap, &orig, true, &mut tally),
            Err(e) => {
                // only damage in the header may cost the capture
                let header_bytes = csv.lines().take(8).map(|l| l.len() + 1).sum::<usize>();
                let in_header = what
                    .split(' ')
                    .filter_map(|w| {
                        w.trim_matches(|c: char| !c.is_ascii_digit())
                            .parse::<usize>()
                            .ok()
                    })
                    .any(|at| at <= header_bytes);
                assert!(in_header, "{name}: a data row cost the capture: {e}");
                check_refused(&name, &e, &mut tally);
            }
        }
    }
    eprintln!("csv corpus: {tally:?}");
    assert!(tally.exact > 30 && tally.unknown > 5, "{tally:?}");
}

/// `info` and `convert` agree on mutants: convert exits 3 exactly when the
/// ledger `info` prints is not empty, and what it wrote reads back to the
/// samples `info` counted, with no damage of its own.
#[test]
fn info_and_convert_agree_on_mutants() {
    let (csv, nmea) = original_csv();
    let cap = read_csv_text(csv.as_bytes(), Some(nmea.as_bytes()), "orig").unwrap();
    let m = write_mcap_bytes(&cap, &mcap_opts(McapCompression::Zstd)).unwrap();
    let fields = length_fields(&m);
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut damaged = 0;
    for i in 0..24 {
        let (what, b) = mutate(&m, &mut rng, i % 5, &fields);
        let input = dir.path().join(format!("m{i}.mcap"));
        std::fs::write(&input, &b).unwrap();
        let input = input.to_str().unwrap();
        let (code, out, err) = crossride(&["info", input, "--json"]);
        if code == 2 {
            let (code, _, _) = crossride(&["convert", input, &format!("{input}.out.mcap")]);
            assert_eq!(code, 2, "{what}: info refused it, convert must too: {err}");
            continue;
        }
        assert_eq!(code, 0, "{what}: {err}");
        let info: serde_json::Value = serde_json::from_str(&out).unwrap();
        let ledger = info["damage"].as_array().unwrap().len();
        let output = format!("{input}.out.mcap");
        let (code, _, err) = crossride(&["convert", input, &output]);
        assert_eq!(code, if ledger > 0 { 3 } else { 0 }, "{what}: {err}");
        damaged += usize::from(ledger > 0);
        let (code, out, err) = crossride(&["info", &output, "--json"]);
        assert_eq!(code, 0, "{what}: {err}");
        let back: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(back["samples"], info["samples"], "{what}");
        assert_eq!(
            back["damage"].as_array().unwrap().len(),
            0,
            "{what}: {back}"
        );
    }
    assert!(damaged > 5, "{damaged}");
    // the same for CSV pairs, converted to MCAP
    let mut damaged = 0;
    for i in 0..21 {
        let (what, b) = mutate_csv(&csv, &mut rng, i % 7);
        let stem = dir.path().join(format!("c{i}"));
        let stem = stem.to_str().unwrap();
        std::fs::write(format!("{stem}.accel.csv"), &b).unwrap();
        std::fs::write(format!("{stem}.gps.nmea"), &nmea).unwrap();
        let (code, out, err) = crossride(&["info", stem, "--json"]);
        assert_eq!(code, 0, "{what}: {err}");
        let info: serde_json::Value = serde_json::from_str(&out).unwrap();
        let ledger = info["damage"].as_array().unwrap().len();
        let output = format!("{stem}.out.mcap");
        let (code, _, err) = crossride(&["convert", stem, &output]);
        assert_eq!(code, if ledger > 0 { 3 } else { 0 }, "{what}: {err}");
        damaged += usize::from(ledger > 0);
        let (_, out, _) = crossride(&["info", &output, "--json"]);
        let back: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(back["samples"], info["samples"], "{what}");
    }
    assert!(damaged > 5, "{damaged}");
}
