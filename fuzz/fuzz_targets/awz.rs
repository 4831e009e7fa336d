//! ISO 2631-1 frequency weighting (a_w) on arbitrary samples: the first
//! byte picks the weighting, the method (IIR or FFT) and the sample rate
//! (250 or 500 Hz), the rest is read as little-endian f64s (non-finite ones
//! skipped). The band method and higher rates are left out: with the FFT's
//! padding of 30 slowest time constants, one input costs seconds under the
//! sanitizer and the run would do a few dozen executions a minute.
#![no_main]

use crossride::comfort::{self, Method, Weighting};
use libfuzzer_sys::fuzz_target;

const RATES_HZ: [f64; 2] = [250.0, 500.0];

fuzz_target!(|data: &[u8]| {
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
    let fs_hz = RATES_HZ[usize::from(sel >> 4) % RATES_HZ.len()];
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
});
