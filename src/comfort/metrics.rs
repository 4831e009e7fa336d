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
    running_rms_max(x, (fs_hz.round() as usize).max(1))
}

/// The largest r.m.s. over any `n` consecutive samples.
pub fn running_rms_max(x: &[f64], n: usize) -> f64 {
    if x.len() <= n {
        return rms(x);
    }
    let mut sum: f64 = x[..n].iter().map(|v| v * v).sum();
    let mut best = sum;
    for i in n..x.len() {
        let start = i + 1 - n;
        if start % n == 0 {
            // Recompute exactly once per window length: the add/subtract
            // recursion drifts after a large shock leaves the window.
            sum = x[start..=i].iter().map(|v| v * v).sum();
        } else {
            sum += x[i] * x[i] - x[i - n] * x[i - n];
        }
        best = best.max(sum);
    }
    (best.max(0.0) / n as f64).sqrt()
}

/// Maximum transient vibration value, exponential integration (ISO 2631-1
/// eq. 2, τ = 1 s): `max_t0 sqrt(1/τ ∫_{0}^{t0} a² e^{(t−t0)/τ} dt)`, the
/// integral taken by the rectangle rule from the first sample.
pub fn mtvv_exp(x: &[f64], fs_hz: f64) -> f64 {
    mtvv_exp_tau(x, fs_hz, 1.0)
}

/// [`mtvv_exp`] with a chosen time constant `tau_s`.
pub fn mtvv_exp_tau(x: &[f64], fs_hz: f64, tau_s: f64) -> f64 {
    let alpha = (-1.0 / (fs_hz * tau_s)).exp();
    let gain = 1.0 / (fs_hz * tau_s);
    let mut y = 0.0f64;
    let mut best = 0.0f64;
    for v in x {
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
    /// r.m.s., m/s².
    pub a_w: f64,
    /// VDV, m/s^1.75.
    pub vdv: f64,
    /// MTVV (linear, 1 s), m/s².
    pub mtvv: f64,
    /// MTVV (exponential, τ = 1 s), m/s².
    pub mtvv_exp: f64,
    /// Largest |a_w|, m/s².
    pub peak: f64,
    /// Peak / r.m.s.
    pub crest_factor: f64,
    /// Length of the evaluated signal, s.
    pub duration_s: f64,
}

impl Metrics {
    /// Every metric of `x` sampled at `fs_hz`.
    pub fn of(x: &[f64], fs_hz: f64) -> Metrics {
        Metrics {
            a_w: rms(x),
            vdv: vdv(x, fs_hz),
            mtvv: mtvv(x, fs_hz),
            mtvv_exp: mtvv_exp(x, fs_hz),
            peak: peak(x),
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
    fn empty_is_zero() {
        assert_eq!(rms(&[]), 0.0);
        assert_eq!(peak(&[]), 0.0);
        assert_eq!(crest_factor(&[0.0; 4]), 0.0);
        assert_eq!(mtvv(&[], 1000.0), 0.0);
    }
}
