//! Invariants of a capture that a parser returned, shared by the fuzz
//! targets (`fuzz/fuzz_targets/`) and the regression test
//! (`tests/fuzz_regressions.rs`), which includes this file by path.
//! Each check panics with what broke.
#![allow(dead_code)]

use crossride::capture::Capture;

/// The longest `DamageEntry::human()` line accepted. The detail is quoted
/// to 200 characters; file, position, cause and costs add about 200 more.
pub const HUMAN_MAX_CHARS: usize = 1024;

/// The invariants every capture read from MCAP (or CSV) must hold.
pub fn capture_invariants(cap: &Capture) {
    for (i, e) in cap.damage.iter().enumerate() {
        assert!(
            !e.cause.as_str().is_empty(),
            "damage entry {i} has no cause: {e:?}"
        );
        let line = e.human();
        let n = line.chars().count();
        assert!(
            n <= HUMAN_MAX_CHARS,
            "damage entry {i}: human() is {n} characters (max {HUMAN_MAX_CHARS}): {line:?}"
        );
        assert!(
            !line.contains('\n'),
            "damage entry {i}: human() is more than one line: {line:?}"
        );
    }
    let sum: usize = cap.blocks.iter().map(|b| b.len()).sum();
    assert_eq!(
        cap.samples(),
        sum,
        "samples() is not the sum of the block lengths"
    );
    for (i, b) in cap.blocks.iter().enumerate() {
        assert_eq!(
            b.seat_v.len(),
            b.floor_v.len(),
            "block {i} (t0 {}): seat and floor lengths differ",
            b.t0_text
        );
    }
    for (i, w) in cap.blocks.windows(2).enumerate() {
        assert!(
            w[0].t0_s < w[1].t0_s,
            "block {} starts at {} ({:?}), not after block {i} at {} ({:?})",
            i + 1,
            w[1].t0_s,
            w[1].t0_text,
            w[0].t0_s,
            w[0].t0_text
        );
    }
}
