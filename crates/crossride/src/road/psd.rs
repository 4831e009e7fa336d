//! Welch displacement PSD of a profile and its ISO 8608 class fit.
//!
//! [`welch`] returns the one-sided PSD `Gd(n)` in m³ (m² per cycle/m) with
//! scipy's conventions (Hann window, 50 % overlap, mean removed per segment,
//! `scaling="density"`). [`fit_class`] fits `Gd(n) = Gd(n0)·(n/n0)^−w` by least
//! squares in log–log coordinates over ISO 8608's band (0.011–2.83 cycles/m,
//! clipped to what the profile resolves), both with w free and with w = 2 (the
//! classification ISO 8608 uses), and reports the paper's k and the class of the
//! w = 2 level.

use super::iso8608::{k_from_gd_n0, IsoClass, N0_CPM};
use super::profile::RoadProfile;
use super::RoadError;
use rustfft::num_complex::Complex64;
use serde::Serialize;

/// A one-sided displacement PSD.
#[derive(Clone, Debug, PartialEq)]
pub struct Psd {
    /// Spatial frequencies, cycles/m (0, Δ, 2Δ, ... Nyquist).
    pub n_cpm: Vec<f64>,
    /// Gd(n), m³.
    pub gd_m3: Vec<f64>,
    /// Number of segments averaged.
    pub segments: usize,
}

/// The ISO 8608 fit of a PSD.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassFit {
    /// Gd(n0) with the exponent free, m³.
    pub gd_n0_m3: f64,
    /// Fitted exponent w (ISO 8608 nominal: 2).
    pub w: f64,
    /// Gd(n0) with w fixed at 2, m³ (what the classes are defined on).
    pub gd_n0_w2_m3: f64,
    /// The paper's k of `gd_n0_w2_m3`.
    pub k: f64,
    /// ISO 8608 class of `gd_n0_w2_m3`.
    pub class: IsoClass,
    /// Fitted band, cycles/m.
    pub band_cpm: (f64, f64),
}

/// Welch PSD of `heights_m` sampled every `dx_m`, segments of `nperseg`.
///
/// # Errors
/// [`RoadError::TooShort`] when there are fewer samples than one segment or
/// `nperseg < 8`.
pub fn welch(heights_m: &[f64], dx_m: f64, nperseg: usize) -> Result<Psd, RoadError> {
    if nperseg < 8 || heights_m.len() < nperseg {
        return Err(RoadError::TooShort {
            samples: heights_m.len(),
            needed: nperseg.max(8),
        });
    }
    let win: Vec<f64> = (0..nperseg)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / nperseg as f64).cos())
        .collect();
    let wss: f64 = win.iter().map(|w| w * w).sum();
    let fft = crate::plans::forward(nperseg);
    let step = nperseg / 2;
    let nbins = nperseg / 2 + 1;
    let mut acc = vec![0.0; nbins];
    let mut buf = vec![Complex64::new(0.0, 0.0); nperseg];
    let mut segments = 0;
    let mut start = 0;
    while start + nperseg <= heights_m.len() {
        let seg = &heights_m[start..start + nperseg];
        let mean = seg.iter().sum::<f64>() / nperseg as f64;
        for (b, (h, w)) in buf.iter_mut().zip(seg.iter().zip(&win)) {
            *b = Complex64::new((h - mean) * w, 0.0);
        }
        fft.process(&mut buf);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let scale = dx_m / (wss * segments as f64);
    let gd_m3 = acc
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let one_sided = if i == 0 || 2 * i == nperseg { 1.0 } else { 2.0 };
            a * scale * one_sided
        })
        .collect();
    let df = 1.0 / (nperseg as f64 * dx_m);
    Ok(Psd {
        n_cpm: (0..nbins).map(|i| i as f64 * df).collect(),
        gd_m3,
        segments,
    })
}

/// Fit ISO 8608's straight line to `psd` over `[n_lo_cpm, n_hi_cpm]` cycles/m.
///
/// # Errors
/// [`RoadError::TooShort`] when fewer than 3 positive PSD bins fall in the band.
pub fn fit_class(psd: &Psd, n_lo_cpm: f64, n_hi_cpm: f64) -> Result<ClassFit, RoadError> {
    let pts: Vec<(f64, f64)> = psd
        .n_cpm
        .iter()
        .zip(&psd.gd_m3)
        .filter(|(n, g)| **n >= n_lo_cpm && **n <= n_hi_cpm && **g > 0.0)
        .map(|(n, g)| ((n / N0_CPM).ln(), g.ln()))
        .collect();
    if pts.len() < 3 {
        return Err(RoadError::TooShort {
            samples: pts.len(),
            needed: 3,
        });
    }
    let m = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / m;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / m;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let gd_n0_m3 = (my - slope * mx).exp();
    // w fixed at 2: ln Gd0 = mean(ln G + 2 ln(n/n0)).
    let gd_n0_w2_m3 = (my + 2.0 * mx).exp();
    Ok(ClassFit {
        gd_n0_m3,
        w: -slope,
        gd_n0_w2_m3,
        k: k_from_gd_n0(gd_n0_w2_m3),
        class: IsoClass::of_gd_n0(gd_n0_w2_m3),
        band_cpm: (n_lo_cpm, n_hi_cpm),
    })
}

/// Welch PSD and class fit of a profile with defaults: segments of the largest
/// power of two not above an eighth of the profile (at least 16 samples), band
/// ISO 8608's 0.011–2.83 cycles/m clipped to [4 bins, half Nyquist].
///
/// # Errors
/// [`RoadError::TooShort`] for profiles under 128 samples or bands left empty.
pub fn fit_profile(profile: &RoadProfile) -> Result<ClassFit, RoadError> {
    let n = profile.heights_m.len();
    if n < 128 {
        return Err(RoadError::TooShort {
            samples: n,
            needed: 128,
        });
    }
    let nperseg = 1usize << ((n / 8).max(16) as f64).log2().floor() as u32;
    let psd = welch(&profile.heights_m, profile.dx_m, nperseg)?;
    let df = 1.0 / (nperseg as f64 * profile.dx_m);
    let lo = (4.0 * df).max(0.011);
    let hi = (0.25 / profile.dx_m).min(2.83);
    fit_class(&psd, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    #[test]
    fn white_noise_has_flat_psd_of_the_right_level() {
        // Independent: white noise of variance σ² sampled every dx has one-sided
        // PSD 2σ²·dx.
        let mut s = Stream::new(1, 0);
        let h: Vec<f64> = (0..1 << 16).map(|_| s.normal()).collect();
        let psd = welch(&h, 0.5, 256).unwrap();
        let mid: Vec<f64> = psd.gd_m3[5..120].to_vec();
        let mean = mid.iter().sum::<f64>() / mid.len() as f64;
        assert!((mean / 1.0 - 1.0).abs() < 0.03, "{mean}");
    }

    #[test]
    fn too_short_is_an_error() {
        assert!(welch(&[0.0; 10], 0.1, 16).is_err());
        let p = RoadProfile {
            dx_m: 0.1,
            heights_m: vec![0.0; 50],
        };
        assert!(fit_profile(&p).is_err());
    }
}
