//! Damaged input: truncated and corrupt MCAP files, MCAP files that are not
//! captures, random bytes and damaged lines. Nothing may panic; what can be
//! read is read and what was lost is reported.
mod common;

use common::{shared, shared_bytes};
use crossride::capture::csv::parse_nmea_text;
use crossride::capture::mcap_raw::{self, op};
use crossride::capture::{
    read_csv_text, read_mcap_bytes, write_mcap_bytes, Capture, CaptureError, ChannelName,
    DamageCause, DefectKind, McapWriteOptions,
};
use proptest::prelude::*;
use std::sync::OnceLock;

/// The first `rows` rows of the sample CSV and the sentences stamped before
/// their end.
fn sample_prefix(rows: usize) -> (String, String) {
    let csv = String::from_utf8(shared_bytes("samples/sample-30kmh.accel.csv")).unwrap();
    let head: Vec<&str> = csv.lines().take(8 + rows).collect();
    let end_s = rows as f64 / 1000.0;
    let nmea = String::from_utf8(shared_bytes("samples/sample-30kmh.gps.nmea")).unwrap();
    let lines: Vec<&str> = nmea
        .lines()
        .filter(|l| l.split('\t').next().unwrap().parse::<f64>().unwrap() < end_s)
        .collect();
    (head.join("\n") + "\n", lines.join("\n") + "\n")
}

struct Small {
    cap: Capture,
    mcap: Vec<u8>,
    second_chunk: usize,
}

/// 20 s of the sample as MCAP in small chunks (many cut points).
fn small() -> &'static Small {
    static S: OnceLock<Small> = OnceLock::new();
    S.get_or_init(|| {
        let (csv, nmea) = sample_prefix(20_000);
        let cap = read_csv_text(csv.as_bytes(), Some(nmea.as_bytes()), "small").unwrap();
        let opts = McapWriteOptions {
            chunk_size: 16 * 1024,
            ..Default::default()
        };
        let mcap = write_mcap_bytes(&cap, &opts).unwrap();
        let second_chunk = mcap_raw::records(&mcap[8..], 8)
            .iter()
            .filter(|r| r.opcode == op::CHUNK)
            .nth(1)
            .unwrap()
            .offset as usize;
        Small {
            cap,
            mcap,
            second_chunk,
        }
    })
}

fn is_prefix(part: &[f64], whole: &[f64]) -> bool {
    part.len() <= whole.len()
        && part
            .iter()
            .zip(whole)
            .all(|(a, b)| a.to_bits() == b.to_bits())
}

fn check_cut(cut: usize) -> Result<(), TestCaseError> {
    let s = small();
    match read_mcap_bytes(&s.mcap[..cut], "cut.mcap") {
        Ok(c) => {
            // the footer (29 bytes) ends 8 bytes before the end
            prop_assert_eq!(c.truncated, cut < s.mcap.len() - 8, "cut {}", cut);
            for ch in [ChannelName::Seat, ChannelName::Floor] {
                prop_assert!(is_prefix(&c.channel_v(ch), &s.cap.channel_v(ch)));
            }
            prop_assert!(is_prefix(&c.times_s(), &s.cap.times_s()));
            prop_assert!(c.nmea.len() <= s.cap.nmea.len());
            prop_assert!(c
                .nmea
                .iter()
                .zip(&s.cap.nmea)
                .all(|(a, b)| a.sentence == b.sentence));
            if c.truncated {
                let last = c.times_s().last().copied();
                let report = c.damage.iter().find(|d| d.cause == DamageCause::Truncated);
                let report = report.expect("a truncation entry in the ledger");
                prop_assert_eq!(report.bytes.map(|b| b[1] as usize), Some(cut));
                prop_assert_eq!(report.t_s.map(|t| t[1]), last);
            } else {
                prop_assert_eq!(c.samples(), s.cap.samples());
            }
        }
        Err(e) => {
            // only before the first chunk is complete can the channels or
            // the metadata be missing
            prop_assert!(cut < s.second_chunk, "cut {}: {}", cut, e);
            let expected = matches!(
                e,
                CaptureError::NotACapture { .. } | CaptureError::BadMcap { .. }
            );
            prop_assert!(expected, "{}", e);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(common::seeded(48, 0x6d63_6170))]
    #[test]
    fn truncated_copies_give_a_prefix_and_a_report(frac in 0.0f64..1.0) {
        let n = small().mcap.len();
        check_cut((frac * n as f64) as usize)?;
    }

    #[test]
    fn flipped_bytes_never_panic(pos in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 1..6)) {
        let mut m = small().mcap.clone();
        let n = m.len();
        for (f, b) in pos {
            let i = ((f * n as f64) as usize).min(n - 1);
            m[i] ^= b | 1;
        }
        if let Ok(c) = read_mcap_bytes(&m, "flipped.mcap") {
            prop_assert!(c.samples() <= small().cap.samples() + 10_000);
        }
    }

    #[test]
    fn random_bytes_into_each_reader(bytes in proptest::collection::vec(any::<u8>(), 0..2000),
                                     magic in any::<bool>()) {
        let mut b = if magic { mcap_raw::MAGIC.to_vec() } else { Vec::new() };
        b.extend_from_slice(&bytes);
        let _ = read_mcap_bytes(&b, "random.mcap");
        let _ = read_csv_text(&bytes, Some(&bytes), "random");
        let _ = parse_nmea_text(&bytes);
    }
}

#[test]
fn cuts_near_every_record_boundary() {
    let s = small();
    let recs = mcap_raw::records(&s.mcap[8..], 8);
    for r in recs.iter().take(40) {
        for d in [0usize, 1, 9, 30] {
            let cut = (r.offset as usize + d).min(s.mcap.len());
            check_cut(cut).unwrap();
        }
    }
    check_cut(s.mcap.len()).unwrap();
}

#[test]
fn committed_sample_cut_inside_a_chunk_keeps_its_complete_messages() {
    let full = shared_bytes("samples/sample-30kmh.mcap");
    let whole = read_mcap_bytes(&full, "s").unwrap();
    // chunk 3 of the sample starts at byte 599098 and holds t = 122.0 s on;
    // cut 200 kB into it: its first complete zstd blocks are read
    let c = read_mcap_bytes(&full[..800_000], "cut").unwrap();
    assert!(c.truncated);
    assert!(c.samples() > 122_000 && c.samples() < whole.samples());
    assert!(is_prefix(
        &c.channel_v(ChannelName::Seat),
        &whole.channel_v(ChannelName::Seat)
    ));
}

#[test]
fn corrupt_chunk_is_skipped_and_its_span_reported() {
    let mut bytes = shared_bytes("samples/sample-30kmh.mcap");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = summary.chunk_indexes[1].clone();
    let mid = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let c = read_mcap_bytes(&bytes, "corrupt.mcap").unwrap();
    let start_ns = 1_623_663_002_000_000_000u64; // logger_start_utc 09:30:02.000Z
    let entry = c
        .damage
        .iter()
        .find(|d| d.bytes.is_some_and(|b| b[0] == ci.chunk_start_offset))
        .expect("a ledger entry for the damaged chunk");
    assert!(
        matches!(
            entry.cause,
            DamageCause::ChunkUndecodable | DamageCause::ChunkCrc
        ),
        "{entry:?}"
    );
    let [a, b] = entry.t_s.unwrap();
    assert!((a - (ci.message_start_time - start_ns) as f64 * 1e-9).abs() < 1e-9);
    assert!(b >= (ci.message_end_time - start_ns) as f64 * 1e-9 - 1e-9);
    // what the chunk lost is charged to it exactly: the samples around it
    // count them; nothing of it is called a dropout of the logger
    let lost: u64 = c
        .damage
        .iter()
        .map(|d| d.samples_lost.exact().expect("exact"))
        .sum();
    assert!(lost > 0);
    assert_eq!(c.samples() as u64 + lost, 240_587);
    assert!(!c
        .defects
        .iter()
        .any(|d| matches!(d.kind, DefectKind::Dropout { .. })));
    assert!(!c.truncated);
    // the blocks of the chunk that were read before the damage are the
    // original's, at the original's times
    let whole = read_mcap_bytes(&shared_bytes("samples/sample-30kmh.mcap"), "s").unwrap();
    let (t, s) = (c.times_s(), c.channel_v(ChannelName::Seat));
    let (tw, sw) = (whole.times_s(), whole.channel_v(ChannelName::Seat));
    // the same sample on two block splits may differ in the last bit of
    // its computed time: key on the millisecond tick
    let tick = |x: f64| (x * 1000.0).round() as i64;
    let index: std::collections::HashMap<i64, usize> =
        tw.iter().enumerate().map(|(i, x)| (tick(*x), i)).collect();
    for (x, v) in t.iter().zip(&s) {
        let i = *index
            .get(&tick(*x))
            .unwrap_or_else(|| panic!("t_s {x} not in the original"));
        assert_eq!(sw[i].to_bits(), v.to_bits());
    }
}

fn topics_of(path: &str) -> Vec<String> {
    let s = mcap::Summary::read(&shared_bytes(path)).unwrap().unwrap();
    let mut t: Vec<String> = s.channels.values().map(|c| c.topic.clone()).collect();
    t.sort();
    t
}

#[test]
fn foreign_mcaps_say_which_topics_they_have_and_lack() {
    for f in [
        "realdata/mcap/compressed.mcap",
        "realdata/mcap/ros2-talker.mcap",
    ] {
        let e = read_mcap_bytes(&shared_bytes(f), f).unwrap_err();
        let CaptureError::NotACapture { has, lacks, .. } = &e else {
            panic!("{f}: {e}");
        };
        let expected = topics_of(f);
        assert_eq!(has.len(), expected.len(), "{f}: {e}");
        for t in &expected {
            assert!(
                has.iter().any(|h| h.starts_with(&format!("{t} "))),
                "{t} in {e}"
            );
        }
        assert!(lacks.iter().any(|l| l.starts_with("/accel")), "{e}");
        assert!(e.to_string().contains("/accel"));
    }
}

#[test]
fn chunk_not_closed_is_reported_not_panicked() {
    let f = "realdata/mcap/chunk_not_closed.mcap";
    assert!(shared(f).is_file());
    let e = read_mcap_bytes(&shared_bytes(f), f).unwrap_err();
    let CaptureError::NotACapture { has, note, .. } = &e else {
        panic!("{e}");
    };
    assert!(has.is_empty());
    // the chunk record starts right after the 8-byte magic and the
    // 31-byte header record (1 + 8 + 22)
    assert!(note.contains("byte 39"), "{e}");
}

fn damage(line: &str, how: u8, at: usize, byte: u8) -> String {
    let at = at % (line.len() + 1);
    match how % 4 {
        0 => line[..at].to_string(),
        1 => {
            let mut b = line.as_bytes().to_vec();
            if at < b.len() {
                b[at] = byte;
            }
            String::from_utf8_lossy(&b).into_owned()
        }
        2 => format!("{}{}{}", &line[..at], byte as char, &line[at..]),
        _ => format!("{line},{line}"),
    }
}

/// A damaged data row costs at most its row, never the capture; when it
/// costs one, the ledger names its line.
fn check_damaged_csv_line(k: usize, how: u8, at: usize, byte: u8) -> Result<(), TestCaseError> {
    let (csv, nmea) = sample_prefix(300);
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    lines[k - 1] = damage(&lines[k - 1], how, at, byte);
    let text = lines.join("\n") + "\n";
    match read_csv_text(text.as_bytes(), Some(nmea.as_bytes()), "damaged") {
        Ok(c) => {
            prop_assert!(c.samples() == 300 || c.samples() == 299);
            // a row cut to nothing is a blank line: a one-sample dropout,
            // as a deleted row is (the file cannot tell them apart)
            let lost: u64 = c.damage.iter().filter_map(|d| d.samples_lost.exact()).sum();
            let dropped: u64 = c
                .defects
                .iter()
                .map(|d| match d.kind {
                    DefectKind::Dropout { missing, .. } => missing,
                    _ => 0,
                })
                .sum();
            prop_assert_eq!(c.samples() as u64 + lost + dropped, 300, "{:?}", c.damage);
            if c.samples() == 299 {
                let named = c.damage.iter().any(|d| {
                    d.lines
                        .is_some_and(|[a, b]| a <= k as u64 && k as u64 <= b + 1)
                });
                prop_assert!(named || dropped == 1, "{:?}", c.damage);
            }
        }
        Err(e) => prop_assert!(false, "a damaged row must not cost the capture: {}", e),
    }
    Ok(())
}

/// Cases the property found once, kept as cases of their own.
#[test]
fn damaged_csv_lines_found_before() {
    for (k, how, at, byte) in [
        (10, 0, 4654621538018181862, 32),
        (10, 85, 647357246725510684, 49),
        // a digit put into the stamp: "0.0275" half a step after 0.026's
        // successor; it takes one slot, and 0.028 is the next, not a
        // repeat followed by a missing sample
        (36, 146, 3554925114427361999, 53),
    ] {
        check_damaged_csv_line(k, how, at, byte).unwrap();
    }
}

proptest! {
    #![proptest_config(common::seeded(96, 0x6373_765f))]
    #[test]
    fn damaged_csv_line_is_read_or_named(k in 10usize..300, how in any::<u8>(),
                                         at in any::<usize>(), byte in 32u8..127) {
        check_damaged_csv_line(k, how, at, byte)?;
    }

    #[test]
    fn damaged_nmea_lines_are_kept_with_their_numbers(k in 0usize..60, how in any::<u8>(),
                                                      at in any::<usize>(), byte in 32u8..127) {
        let (_, nmea) = sample_prefix(20_000);
        let mut lines: Vec<String> = nmea.lines().map(String::from).collect();
        lines[k] = damage(&lines[k], how, at, byte);
        let text = lines.join("\n");
        let parsed = parse_nmea_text(text.as_bytes());
        let non_blank = lines.iter().filter(|l| !l.trim().is_empty()).count();
        prop_assert_eq!(parsed.len(), non_blank);
        prop_assert!(parsed.iter().all(|l| lines[l.line - 1].ends_with(&l.sentence)));
    }
}

#[test]
fn deleted_row_is_a_one_sample_dropout() {
    let (csv, _) = sample_prefix(300);
    let mut lines: Vec<&str> = csv.lines().collect();
    let removed = lines.remove(8 + 150); // the row of t_s = 0.150
    assert!(removed.starts_with("0.150,"));
    let c = read_csv_text((lines.join("\n") + "\n").as_bytes(), None, "d").unwrap();
    let d: Vec<&DefectKind> = c.defects.iter().map(|d| &d.kind).collect();
    assert_eq!(
        d,
        vec![&DefectKind::Dropout {
            from_s: 0.149,
            to_s: 0.151,
            missing: 1
        }]
    );
    assert_eq!(c.defects[0].position, "line 159");
}
