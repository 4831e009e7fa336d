//! Start-up: a gravity offset, a record that starts in the middle of a bump,
//! and a 0.9 s window inside a long record. The window's a_w must not depend on
//! where the record starts (given a lead-in), nor on a constant offset.
use crossride::comfort::{a_w, a_w_window, evaluate, metrics, Method, Sos, Weighting};
use crossride::rng::Stream;
use std::f64::consts::PI;

const FS: f64 = 1000.0;
const G: f64 = 9.80665;

fn noise(seed: u64, n: usize, sd: f64) -> Vec<f64> {
    let mut s = Stream::new(seed, 1);
    (0..n).map(|_| sd * s.normal()).collect()
}

/// Half-sine bumps of `amp` m/s², 0.25 s long, starting at each of `at_s`.
fn with_bumps(mut x: Vec<f64>, at_s: &[f64], amp: f64) -> Vec<f64> {
    for &t0 in at_s {
        let i0 = (t0 * FS) as usize;
        for k in 0..250 {
            if let Some(v) = x.get_mut(i0 + k) {
                *v += amp * (PI * k as f64 / 250.0).sin();
            }
        }
    }
    x
}

const METHODS: [Method; 3] = [Method::Iir, Method::Fft, Method::Bands];

#[test]
fn a_gravity_offset_changes_nothing() {
    let wk = Weighting::wk();
    let vib = with_bumps(noise(1, 40_000, 0.3), &[12.0, 31.0], 2.0);
    let with_g: Vec<f64> = vib.iter().map(|v| v + G).collect();
    // The pitfall, shown: a zero-state filter meets a 1 g step and rings.
    let naive = Sos::design(&wk, FS).sosfilt(&with_g);
    assert!(
        metrics::peak(&naive[..2000]) > 5.0,
        "{}",
        metrics::peak(&naive[..2000])
    );
    for m in METHODS {
        let a = a_w(&vib, FS, &wk, m).unwrap();
        let b = a_w(&with_g, FS, &wk, m).unwrap();
        assert!((a / b - 1.0).abs() < 1e-9, "{m:?}: {a} vs {b}");
        let wa = a_w_window(&vib, FS, &wk, m, 30.5, 31.4).unwrap();
        let wb = a_w_window(&with_g, FS, &wk, m, 30.5, 31.4).unwrap();
        assert!((wa / wb - 1.0).abs() < 1e-9, "{m:?} window: {wa} vs {wb}");
    }
}

#[test]
fn a_record_that_starts_mid_bump() {
    // Bumps at 20 s and 40.2 s; the window [40, 40.9) holds the second one.
    // Cutting the record 20.1 s in starts it in the middle of the first bump.
    let wk = Weighting::wk();
    let full: Vec<f64> = with_bumps(noise(2, 60_000, 0.2), &[20.0, 40.2], 3.0)
        .into_iter()
        .map(|v| v + G)
        .collect();
    for m in [Method::Iir, Method::Fft] {
        let want = a_w_window(&full, FS, &wk, m, 40.0, 40.9).unwrap();
        for cut_s in [20.1, 25.0, 30.0] {
            let i = (cut_s * FS) as usize;
            let got = a_w_window(&full[i..], FS, &wk, m, 40.0 - cut_s, 40.9 - cut_s).unwrap();
            // Wk settles with τ = 0.56 s: a 10 s lead-in leaves e⁻¹⁸.
            assert!(
                (got / want - 1.0).abs() < 1e-6,
                "{m:?} cut {cut_s}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn band_method_mid_bump_start_with_its_long_lead_in() {
    // The band filters ring for τ = 27.6 s (0.1 Hz band): with a 300 s lead-in
    // (> 10 τ) a record cut mid-bump gives the same window as the whole one.
    let fs = 250.0;
    let n = (400.0 * fs) as usize;
    let mut s = Stream::new(4, 1);
    let mut x: Vec<f64> = (0..n).map(|_| G + 0.2 * s.normal()).collect();
    for (t0, amp) in [(20.0, 3.0), (320.2, 2.0)] {
        let i0 = (t0 * fs) as usize;
        for k in 0..62 {
            x[i0 + k] += amp * (PI * k as f64 / 62.0).sin();
        }
    }
    let wk = Weighting::wk();
    let want = evaluate(&x, fs, &wk, Method::Bands, Some((320.0, 329.0))).unwrap();
    let i = (20.1 * fs) as usize;
    let got = evaluate(&x[i..], fs, &wk, Method::Bands, Some((299.9, 308.9))).unwrap();
    assert!(got.settled && want.settled);
    let r = got.metrics.a_w_mps2 / want.metrics.a_w_mps2 - 1.0;
    assert!(
        r.abs() < 1e-4,
        "{} vs {}",
        got.metrics.a_w_mps2,
        want.metrics.a_w_mps2
    );
}

#[test]
fn a_0_9_s_window_inside_a_long_record() {
    let wk = Weighting::wk();
    let x: Vec<f64> = with_bumps(noise(3, 120_000, 0.25), &[60.3], 2.5)
        .into_iter()
        .map(|v| v + G)
        .collect();
    let (from, to) = (60.0, 60.9);
    let reference = a_w_window(&x, FS, &wk, Method::Fft, from, to).unwrap();
    for m in [Method::Iir, Method::Fft] {
        for lead_s in [6.0, 20.0, 60.0] {
            let i = ((from - lead_s) * FS) as usize;
            let ev = evaluate(&x[i..], FS, &wk, m, Some((lead_s, lead_s + 0.9))).unwrap();
            assert!(ev.settled, "{lead_s} s lead-in should count as settled");
            assert!((ev.metrics.duration_s - 0.9).abs() < 1e-12);
            // The IIR realisation itself differs from the exact FFT by < 0.03 dB.
            let tol = if m == Method::Fft { 1e-6 } else { 2e-3 };
            let r = ev.metrics.a_w_mps2 / reference - 1.0;
            assert!(
                r.abs() < tol,
                "{m:?} lead {lead_s}: {} vs {reference}",
                ev.metrics.a_w_mps2
            );
        }
    }
    // The band method on a 0.9 s transient: its low bands ring past the window,
    // it reads far low, and it says it is not settled with a 60 s lead-in.
    let i = ((from - 60.0) * FS) as usize;
    let ev = evaluate(&x[i..], FS, &wk, Method::Bands, Some((60.0, 60.9))).unwrap();
    assert!(!ev.settled);
    eprintln!(
        "bands on the 0.9 s window: {} vs {reference}",
        ev.metrics.a_w_mps2
    );
    assert!(ev.metrics.a_w_mps2 < 0.8 * reference);
    // The pitfall, shown: weighting the window alone from zero state is far off.
    let i0 = (from * FS) as usize;
    let alone = Sos::design(&wk, FS).sosfilt(&x[i0..i0 + 900]);
    assert!(
        metrics::rms(&alone) > 2.0 * reference,
        "{} vs {reference}",
        metrics::rms(&alone)
    );
    // ... and a window with no lead-in is flagged.
    let ev = evaluate(&x[i0 - 1000..], FS, &wk, Method::Iir, Some((1.0, 1.9))).unwrap();
    assert!(!ev.settled);
}
