//! What each fuzz target does with its input, and the invariants of a
//! capture a parser returned: one body per target, called by the target
//! (`fuzz/fuzz_targets/`) and by the regression test
//! (`tests/fuzz_regressions.rs`, which includes this file by path), so that
//! the test replays exactly what the fuzzer ran. Each check panics with
//! what broke.
#![allow(dead_code)]

use crossride::capture::Capture;
use crossride::comfort::{self, Method, Weighting};

/// Target `mcap`: an MCAP capture from bytes.
pub fn mcap(data: &[u8]) {
    if let Ok(cap) = crossride::capture::read_mcap_bytes(data, "fuzz.mcap") {
        capture_invariants(&cap);
    }
}

/// Target `csv`: the bytes as the accel CSV and the NMEA text, then split at
/// their first 0xFF byte into the two.
pub fn csv(data: &[u8]) {
    if let Ok(cap) = crossride::capture::read_csv_text(data, Some(data), "fuzz") {
        capture_invariants(&cap);
    }
    let (accel, nmea) = match data.iter().position(|&b| b == 0xFF) {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    if let Ok(cap) = crossride::capture::read_csv_text(accel, nmea, "fuzz") {
        capture_invariants(&cap);
    }
}

/// Target `nmea`: an NMEA text decoded; the report's views must not panic.
pub fn nmea(data: &[u8]) {
    let lines = crossride::capture::csv::parse_nmea_text(data);
    let report = crossride::capture::nmea::decode_with(&lines, &Default::default());
    let _ = report.dropped_by_reason();
    let _ = report.valid_fixes();
    let _ = report.sentences();
    let _ = report.defects("fuzz.gps.nmea");
    let _ = crossride::capture::nmea::distance_m(&report.fixes);
}

/// Target `catalog`: a GeoJSON catalogue (UTF-8 inputs) and each place's
/// geometry.
pub fn catalog(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cat) = crossride::places::catalog::Catalog::parse(text, "fuzz.geojson") {
        for p in &cat.places {
            let _ = p.kind_str();
            let _ = p.window_m();
            for x in p.rails_m() {
                let _ = p.surface_m(x);
            }
            let _ = p.surface_m(0.0);
        }
    }
}

/// Rates the `awz` target picks from: higher ones make one input cost
/// seconds under the sanitizer (the FFT pads 30 slowest time constants).
pub const AWZ_RATES_HZ: [f64; 2] = [250.0, 500.0];

/// Target `awz`: the first byte picks the weighting, the method (IIR or
/// FFT) and the rate; the rest is little-endian f64s (non-finite skipped).
pub fn awz(data: &[u8]) {
    let Some((&sel, rest)) = data.split_first() else {
        return;
    };
    let ws = Weighting::all();
    let w = &ws[usize::from(sel & 0x07) % ws.len()];
    let method = if sel & 0x08 == 0 {
        Method::Iir
    } else {
        Method::Fft
    };
    let fs_hz = AWZ_RATES_HZ[usize::from(sel >> 4) % AWZ_RATES_HZ.len()];
    let x: Vec<f64> = rest
        .chunks_exact(8)
        .filter_map(|c| {
            let v = f64::from_le_bytes(c.try_into().ok()?);
            v.is_finite().then_some(v)
        })
        .collect();
    if let Ok(a) = comfort::a_w(&x, fs_hz, w, method) {
        // a weighted r.m.s. of finite samples is never negative
        assert!(
            a.is_nan() || a >= 0.0,
            "a_w {a} < 0 ({} {:?} fs {fs_hz})",
            w.name,
            method
        );
    }
}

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
