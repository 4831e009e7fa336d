//! The three a_w methods against each other on broadband random signals, and
//! against ISO 8041-style saw-tooth bursts whose weighted values are computed
//! here from an analytic Fourier series through the analog Wk.
use crossride::comfort::{a_w, evaluate, Method, Weighting};
use crossride::rng::Stream;
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

const FS: f64 = 1000.0;

fn white(seed: u64, n: usize) -> Vec<f64> {
    let mut s = Stream::new(seed, 0);
    (0..n).map(|_| s.normal()).collect()
}

/// White noise through a two-mode "car" (body 1.2 Hz, wheel hop 11 Hz),
/// integrated by simple second-order resonators written here.
fn car_like(seed: u64, n: usize) -> Vec<f64> {
    let x = white(seed, n);
    let reson = |x: &[f64], f: f64, zeta: f64| {
        let w = 2.0 * PI * f / FS;
        let r = (-zeta * w).exp();
        let (a1, a2) = (-2.0 * r * (w * (1.0 - zeta * zeta).sqrt()).cos(), r * r);
        let mut y = vec![0.0; x.len()];
        for i in 2..x.len() {
            y[i] = x[i] - a1 * y[i - 1] - a2 * y[i - 2];
        }
        y
    };
    let b = reson(&x, 1.2, 0.3);
    let h = reson(&x, 11.0, 0.3);
    let sb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let sh = h.iter().map(|v| v * v).sum::<f64>().sqrt();
    b.iter()
        .zip(&h)
        .map(|(b, h)| 9.81 + b / sb * 300.0 + h / sh * 100.0)
        .collect()
}

#[test]
fn three_methods_agree_within_2_percent_on_broadband_60_s() {
    let wk = Weighting::wk();
    for (name, x) in [
        ("white 1", white(1, 60_000)),
        ("white 2", white(2, 60_000)),
        ("car-like 3", car_like(3, 60_000)),
    ] {
        let fft = a_w(&x, FS, &wk, Method::Fft).unwrap();
        let iir = a_w(&x, FS, &wk, Method::Iir).unwrap();
        let bands = a_w(&x, FS, &wk, Method::Bands).unwrap();
        eprintln!(
            "{name}: fft {fft:.5} iir {:+.3} % bands {:+.3} %",
            100.0 * (iir / fft - 1.0),
            100.0 * (bands / fft - 1.0)
        );
        assert!(
            (iir / fft - 1.0).abs() < 0.005,
            "{name}: iir {iir} fft {fft}"
        );
        assert!(
            (bands / fft - 1.0).abs() < 0.02,
            "{name}: bands {bands} fft {fft}"
        );
    }
}

#[test]
fn white_noise_a_w_matches_the_integral_of_h_squared() {
    // For unit-variance white noise at fs, E[a_w²] = (2/fs) ∫₀^{fs/2} |H(f)|² df.
    let wk = Weighting::wk();
    let n = 200_000;
    let df = 0.01;
    let integral: f64 = (0..(FS / 2.0 / df) as usize)
        .map(|i| wk.magnitude((i as f64 + 0.5) * df).powi(2) * df)
        .sum();
    let want = (2.0 * integral / FS).sqrt();
    let got = a_w(&white(9, n), FS, &wk, Method::Fft).unwrap();
    // Sampling error of an r.m.s. over 200 s of noise: well under 1 %.
    assert!((got / want - 1.0).abs() < 0.01, "{got} vs {want}");
}

/// One period (10 s) of a burst of `cycles` cycles of the ±1 m/s² saw-tooth at
/// 100 rad/s (rising through zero at the burst start, so the burst begins and
/// ends at 0), as Fourier coefficients c_k for k = 1..=k_max, f_k = k/10 Hz.
fn burst_coefficients(cycles: usize, k_max: usize) -> Vec<Complex64> {
    let p = 10.0;
    let t0 = 2.0 * PI / 100.0;
    let alpha = 2.0 / t0;
    let j = Complex64::i();
    (1..=k_max)
        .map(|k| {
            let w = 2.0 * PI * k as f64 / p;
            // ∫ u e^{−jωu} du = e^{−jωu} (j u/ω + 1/ω²)
            let f = |u: f64| (-j * w * u).exp() * (j * u / w + 1.0 / (w * w));
            let mut c = Complex64::new(0.0, 0.0);
            for m in 0..=cycles {
                let tau = m as f64 * t0;
                let lo = if m == 0 { 0.0 } else { -t0 / 2.0 };
                let hi = if m == cycles { 0.0 } else { t0 / 2.0 };
                c += alpha * (-j * w * tau).exp() * (f(hi) - f(lo));
            }
            c / p
        })
        .collect()
}

/// Analog Wk, complex, from domain.md §2 (independent of the library).
fn wk_complex(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    let w = |f: f64| 2.0 * PI * f;
    let q1 = 1.0 / 2f64.sqrt();
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    s * s / (s * s + s * w1 / q1 + w1 * w1) * (w2 * w2) / (s * s + s * w2 / q1 + w2 * w2)
        * (1.0 + s / w3)
        / (1.0 + s / (0.63 * w4) + s * s / (w4 * w4))
        * (s * s + s * w5 / 0.91 + w5 * w5)
        / (s * s + s * w6 / 0.91 + w6 * w6)
}

/// One 10 s period sampled at FS of the input `2 Re Σ c_k e^{jω_k t}` and of
/// its weighted version `2 Re Σ c_k H(f_k) e^{jω_k t}`.
fn synthesise(c: &[Complex64]) -> (Vec<f64>, Vec<f64>) {
    let n = (10.0 * FS) as usize;
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    for (i, ck) in c.iter().enumerate() {
        let f = (i + 1) as f64 / 10.0;
        let a = 2.0 * ck;
        let b = a * wk_complex(f);
        let step = Complex64::from_polar(1.0, 2.0 * PI * f / FS);
        let mut ph = Complex64::new(1.0, 0.0);
        for (xv, yv) in x.iter_mut().zip(y.iter_mut()) {
            *xv += a.re * ph.re - a.im * ph.im;
            *yv += b.re * ph.re - b.im * ph.im;
            ph *= step;
        }
    }
    (x, y)
}

struct Expected {
    rms: f64,
    vdv: f64,
    mtvv: f64,
}

/// The exact metrics of the periodic weighted signal over a 60 s record.
fn expected(y: &[f64], c: &[Complex64]) -> Expected {
    let n = y.len();
    let rms = (y.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    // Parseval on the coefficients must give the same r.m.s.
    let parseval: f64 = c
        .iter()
        .enumerate()
        .map(|(i, ck)| 2.0 * (ck * wk_complex((i + 1) as f64 / 10.0)).norm_sqr())
        .sum::<f64>()
        .sqrt();
    assert!((rms / parseval - 1.0).abs() < 1e-6, "{rms} vs {parseval}");
    let vdv = (6.0 * y.iter().map(|v| v.powi(4)).sum::<f64>() / FS).powf(0.25);
    let m = FS as usize;
    let mtvv = (0..n)
        .map(|i| (0..m).map(|k| y[(i + n - k) % n].powi(2)).sum::<f64>() / m as f64)
        .fold(0.0, f64::max)
        .sqrt();
    Expected { rms, vdv, mtvv }
}

#[test]
fn sawtooth_bursts_match_the_analytic_series() {
    let wk = Weighting::wk();
    let k_max = 4500; // band-limited to 450 Hz, below Nyquist
    for cycles in [1, 2, 4, 8, 16] {
        let c = burst_coefficients(cycles, k_max);
        let (x1, y1) = synthesise(&c);
        let want = expected(&y1, &c);
        let x: Vec<f64> = (0..6).flat_map(|_| x1.iter().copied()).collect();
        for method in [Method::Iir, Method::Fft, Method::Bands] {
            let ev = evaluate(&x, FS, &wk, method, None).unwrap();
            let m = ev.metrics;
            let (tol_rms, tol_t) = match method {
                Method::Fft => (2e-4, 2e-4),
                Method::Iir => (0.001, 0.002),
                Method::Bands => (0.02, 2e-4),
            };
            let tag = format!("{cycles} cycles, {method:?}");
            eprintln!(
                "{tag}: a_w {:.5} ({:+.3} %), vdv {:.5} ({:+.3} %), mtvv {:.5} ({:+.3} %)",
                m.a_w_mps2,
                100.0 * (m.a_w_mps2 / want.rms - 1.0),
                m.vdv_m_s175,
                100.0 * (m.vdv_m_s175 / want.vdv - 1.0),
                m.mtvv_mps2,
                100.0 * (m.mtvv_mps2 / want.mtvv - 1.0)
            );
            assert!(
                (m.a_w_mps2 / want.rms - 1.0).abs() < tol_rms,
                "{tag}: rms {} vs {}",
                m.a_w_mps2,
                want.rms
            );
            assert!(
                (m.vdv_m_s175 / want.vdv - 1.0).abs() < tol_t,
                "{tag}: vdv {} vs {}",
                m.vdv_m_s175,
                want.vdv
            );
            assert!(
                (m.mtvv_mps2 / want.mtvv - 1.0).abs() < tol_t,
                "{tag}: mtvv {} vs {}",
                m.mtvv_mps2,
                want.mtvv
            );
        }
    }
}

/// Every metric of `[from, to)` of `x`, Wk by `method`.
fn window_metrics(x: &[f64], method: Method, from: f64, to: f64) -> crossride::comfort::Metrics {
    evaluate(x, FS, &Weighting::wk(), method, Some((from, to)))
        .unwrap()
        .metrics
}

#[test]
fn window_mtvv_never_exceeds_the_window_peak() {
    // An r.m.s. over samples inside the window is at most their largest |a|;
    // the exponential value at most peak²·g/(1−α) = peak²·(1 + 1/(2·fs·τ) + …),
    // 0.05 % above the peak at 1000 Hz.
    let x = car_like(7, 60_000);
    for method in [Method::Iir, Method::Fft] {
        for (from, len) in [(20.0, 0.5), (30.0, 1.0), (31.3, 2.7), (45.0, 10.0)] {
            let m = window_metrics(&x, method, from, from + len);
            assert!(
                m.mtvv_mps2 <= m.peak_mps2 * (1.0 + 1e-12),
                "{method:?} {from}: {m:?}"
            );
            assert!(
                m.mtvv_exp_mps2 <= m.peak_mps2 * 1.0006,
                "{method:?} {from}: {m:?}"
            );
        }
    }
}

#[test]
fn big_event_just_before_a_quiet_window_does_not_raise_its_mtvv() {
    // Quiet noise (σ = 0.05 m/s²), then a Hann-windowed 40 Hz burst of 50 m/s²
    // over 29.2–29.7 s, 0.3 s before the window 30–32 s. A Hann envelope has
    // almost nothing below 30 Hz, so the weighting rings little after it; the
    // window's MTVVs may grow a few per cent at most, not to the burst's level.
    let n = 60_000;
    let quiet: Vec<f64> = white(3, n).iter().map(|v| 9.81 + 0.05 * v).collect();
    let mut loud = quiet.clone();
    let (i0, len) = (29_200, 500);
    for k in 0..len {
        let hann = 0.5 - 0.5 * (2.0 * PI * k as f64 / len as f64).cos();
        loud[i0 + k] += 50.0 * hann * (2.0 * PI * 40.0 * k as f64 / FS).sin();
    }
    for method in [Method::Iir, Method::Fft] {
        let q = window_metrics(&quiet, method, 30.0, 32.0);
        let l = window_metrics(&loud, method, 30.0, 32.0);
        assert!(
            l.mtvv_mps2 <= q.mtvv_mps2 * 1.05,
            "{method:?}: {} vs {}",
            l.mtvv_mps2,
            q.mtvv_mps2
        );
        assert!(
            l.mtvv_exp_mps2 <= q.mtvv_exp_mps2 * 1.05,
            "{method:?}: {} vs {}",
            l.mtvv_exp_mps2,
            q.mtvv_exp_mps2
        );
        // The burst itself is far louder: the window before it sees it.
        let b = window_metrics(&loud, method, 29.0, 30.0);
        assert!(
            b.mtvv_mps2 > 50.0 * q.mtvv_mps2,
            "{method:?}: {} vs {}",
            b.mtvv_mps2,
            q.mtvv_mps2
        );
    }
}
