//! Metrics of a frequency-weighted signal (ISO 2631-1 §6): [`rms`] (a_w),
//! [`vdv`] (m/s^1.75), [`mtvv`] (running 1 s r.m.s., linear) and [`mtvv_exp`]
//! (exponential, τ = 1 s), [`peak`], [`crest_factor`], and [`Metrics`], all of
//! them at once.
//!
//! ```
//! use crossride::comfort::metrics::{rms, vdv};
//! let x = vec![1.0; 1000];
//! assert_eq!(rms(&x), 1.0);
//! assert!((vdv(&x, 1000.0) - 1.0).abs() < 1e-12); // (1 s · 1⁴)^(1/4)
//! ```
use serde::Serialize;
use std::ops::Range;

/// Root mean square; 0 for an empty slice.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Vibration dose value `(∫ a⁴ dt)^(1/4)`, m/s^1.75 for a in m/s².
pub fn vdv(x: &[f64], fs_hz: f64) -> f64 {
    (x.iter().map(|v| (v * v) * (v * v)).sum::<f64>() / fs_hz).powf(0.25)
}

/// Maximum transient vibration value, linear integration: the largest r.m.s.
/// over any 1 s stretch of consecutive samples (`round(fs)` samples). A record
/// shorter than 1 s gives its overall r.m.s.
pub fn mtvv(x: &[f64], fs_hz: f64) -> f64 {
    mtvv_in(x, fs_hz, 0..x.len())
}

/// [`mtvv`] of a window inside a longer weighted record: the largest r.m.s.
/// over any 1 s stretch lying entirely inside `window` (the record is weighted
/// as a whole, so the filter has its history, but no vibration from before the
/// window enters a stretch). A window shorter than 1 s gives its own r.m.s.
pub fn mtvv_in(x: &[f64], fs_hz: f64, window: Range<usize>) -> f64 {
    running_rms_max_in(x, (fs_hz.round() as usize).max(1), window)
}

/// The largest r.m.s. over any `n` consecutive samples; a record shorter than
/// `n` gives its overall r.m.s.
pub fn running_rms_max(x: &[f64], n: usize) -> f64 {
    let n = n.max(1);
    if x.len() < n {
        return rms(x);
    }
    let sq = |i: usize| x[i] * x[i];
    let mut sum: f64 = (0..n).map(sq).sum();
    let mut best = sum;
    for i in n..x.len() {
        if i % n == 0 {
            // Recompute exactly once per window length: the add/subtract
            // recursion drifts after a large shock leaves the window.
            sum = (i + 1 - n..=i).map(sq).sum();
        } else {
            sum += sq(i) - sq(i - n);
        }
        best = best.max(sum);
    }
    (best.max(0.0) / n as f64).sqrt()
}

/// The largest r.m.s. over `n` consecutive samples lying entirely inside
/// `window` (clipped to the record); a window shorter than `n` gives its r.m.s.
pub fn running_rms_max_in(x: &[f64], n: usize, window: Range<usize>) -> f64 {
    let hi = window.end.min(x.len());
    let lo = window.start.min(hi);
    running_rms_max(&x[lo..hi], n)
}

/// Maximum transient vibration value, exponential integration (ISO 2631-1
/// eq. 2, τ = 1 s): `max_t0 sqrt(1/τ ∫_{0}^{t0} a² e^{(t−t0)/τ} dt)`, the
/// integral taken by the rectangle rule from the first sample.
pub fn mtvv_exp(x: &[f64], fs_hz: f64) -> f64 {
    mtvv_exp_in(x, fs_hz, 1.0, 0..x.len())
}

/// [`mtvv_exp`] with time constant `tau_s` of the window `window` of a longer
/// weighted record: the exponential integrator starts from zero at the
/// window's first sample (ISO 2631-1 §6.3.1 integrates over the measurement
/// period, and the window is the measurement period here), so vibration
/// before the window does not carry into its maximum. The weighting itself
/// ran over the whole record.
pub fn mtvv_exp_in(x: &[f64], fs_hz: f64, tau_s: f64, window: Range<usize>) -> f64 {
    let hi = window.end.min(x.len());
    let lo = window.start.min(hi);
    let alpha = (-1.0 / (fs_hz * tau_s)).exp();
    let gain = 1.0 / (fs_hz * tau_s);
    let mut y = 0.0f64;
    let mut best = 0.0f64;
    for v in &x[lo..hi] {
        y = alpha * y + gain * v * v;
        best = best.max(y);
    }
    best.sqrt()
}

/// Largest |a|; 0 for an empty slice.
pub fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Peak / r.m.s. (above 9 ISO 2631-1 says the r.m.s. method understates);
/// 0 when the r.m.s. is 0.
pub fn crest_factor(x: &[f64]) -> f64 {
    let r = rms(x);
    if r > 0.0 {
        peak(x) / r
    } else {
        0.0
    }
}

/// All metrics of one weighted signal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// r.m.s., m/s² (`_mps2`).
    #[serde(rename = "a_w")]
    pub a_w_mps2: f64,
    /// VDV, m/s^1.75 (`_m_s175`).
    #[serde(rename = "vdv")]
    pub vdv_m_s175: f64,
    /// MTVV (linear, 1 s), m/s² (`_mps2`).
    #[serde(rename = "mtvv")]
    pub mtvv_mps2: f64,
    /// MTVV (exponential, τ = 1 s), m/s² (`_mps2`).
    #[serde(rename = "mtvv_exp")]
    pub mtvv_exp_mps2: f64,
    /// Largest |a_w|, m/s² (`_mps2`).
    #[serde(rename = "peak")]
    pub peak_mps2: f64,
    /// Peak / r.m.s.
    pub crest_factor: f64,
    /// Length of the evaluated signal, s.
    pub duration_s: f64,
}

impl Metrics {
    /// Every metric of `x` sampled at `fs_hz`.
    pub fn of(x: &[f64], fs_hz: f64) -> Metrics {
        Self::of_window(x, fs_hz, 0..x.len())
    }

    /// Every metric of the samples `window` of a longer weighted record `y`:
    /// every metric over the window's samples of the weighted record; no
    /// vibration from before the window enters the MTVVs ([`mtvv_in`],
    /// [`mtvv_exp_in`]), so neither exceeds the window's peak.
    pub fn of_window(y: &[f64], fs_hz: f64, window: Range<usize>) -> Metrics {
        let x = &y[window.clone()];
        Metrics {
            a_w_mps2: rms(x),
            vdv_m_s175: vdv(x, fs_hz),
            mtvv_mps2: mtvv_in(y, fs_hz, window.clone()),
            mtvv_exp_mps2: mtvv_exp_in(y, fs_hz, 1.0, window),
            peak_mps2: peak(x),
            crest_factor: crest_factor(x),
            duration_s: x.len() as f64 / fs_hz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_rms_and_vdv() {
        // A unit sine: r.m.s. 1/√2, mean of sin⁴ = 3/8, so VDV = (3/8 · T)^(1/4).
        let fs = 1000.0;
        let x: Vec<f64> = (0..10_000)
            .map(|i| (2.0 * std::f64::consts::PI * 5.0 * i as f64 / fs).sin())
            .collect();
        assert!((rms(&x) - 0.5f64.sqrt()).abs() < 1e-9);
        assert!((vdv(&x, fs) - (0.375f64 * 10.0).powf(0.25)).abs() < 1e-9);
        assert!((crest_factor(&x) - 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn mtvv_of_a_one_second_burst() {
        // 1 s of amplitude 2 inside 20 s of zeros: linear MTVV = 2 exactly;
        // exponential = 2·sqrt(1 − e^{−1}) (the integrator charges for 1 s).
        let fs = 1000.0;
        let mut x = vec![0.0; 20_000];
        x[5000..6000].iter_mut().for_each(|v| *v = 2.0);
        assert!((mtvv(&x, fs) - 2.0).abs() < 1e-12);
        let want = 2.0 * (1.0 - (-1.0f64).exp()).sqrt();
        assert!(
            (mtvv_exp(&x, fs) - want).abs() < 2e-3,
            "{}",
            mtvv_exp(&x, fs)
        );
    }

    #[test]
    fn running_sum_survives_a_shock() {
        // A 1e6 spike then small noise: drift would leave garbage of order 1e-4.
        let mut x = vec![1e-3; 5000];
        x[10] = 1e6;
        let tail = running_rms_max(&x[2000..], 1000);
        assert!((tail - 1e-3).abs() < 1e-12);
        assert!(running_rms_max(&x, 1000) > 3e4);
    }

    #[test]
    fn window_mtvv_ignores_vibration_before_the_window() {
        // 0.5 s of ones ending 0.1 s before a silent window: the stretches
        // inside the window hold only zeros, so both MTVVs are 0.
        let fs = 1000.0;
        let mut x = vec![0.0; 10_000];
        x[4000..4500].iter_mut().for_each(|v| *v = 1.0);
        assert_eq!(mtvv_in(&x, fs, 4600..6000), 0.0);
        assert_eq!(mtvv_exp_in(&x, fs, 1.0, 4600..6000), 0.0);
        // A window covering half the burst: the best 1 s stretch inside
        // 4250..6000 holds 250 ones, sqrt(0.25); shorter than 1 s, its r.m.s.
        let m = mtvv_in(&x, fs, 4250..6000);
        assert!((m - 0.5).abs() < 1e-12, "{m}");
        let short = mtvv_in(&x, fs, 4250..4750);
        assert!((short - 0.5f64.sqrt()).abs() < 1e-12, "{short}");
        // Exponential: started at 4250, charged for 0.25 s.
        let want = (1.0 - (-0.25f64).exp()).sqrt();
        let e = mtvv_exp_in(&x, fs, 1.0, 4250..6000);
        assert!((e - want).abs() < 1e-3, "{e} vs {want}");
    }

    #[test]
    fn empty_is_zero() {
        assert_eq!(rms(&[]), 0.0);
        assert_eq!(peak(&[]), 0.0);
        assert_eq!(crest_factor(&[0.0; 4]), 0.0);
        assert_eq!(mtvv(&[], 1000.0), 0.0);
    }
}
