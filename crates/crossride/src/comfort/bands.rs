//! The paper's one-third-octave band method (Kırbaş & Karaşahin 2021, Formula 1):
//! `a_w = sqrt(Σ (w_i · a_i)²)`, a_i the r.m.s. of band i from a Butterworth
//! band-pass filter, w_i the weighting factor of band i. [`Band`] is one band
//! (nominal and exact centre, factor), [`bands_for`] the bands of a weighting at
//! a sample rate, [`band_levels`] the band r.m.s. values ([`BandLevel`]).
//!
//! Bands are the base-10 one-third octaves 0.1–400 Hz (exact centres
//! `10^(n/10)`, edges `centre · 10^(±1/20)`) whose upper edge lies below the
//! Nyquist frequency. Each band filter is the analog sixth-order (third-order
//! prototype, the usual 6-pole one-third-octave filter) Butterworth band-pass,
//! applied exactly in the frequency domain (complex response, so causal) to the
//! zero-padded record. A third-order Butterworth band has an effective noise
//! bandwidth of π/3 = 1.047 times its nominal width, so unscaled bands read
//! broadband signals 2.3 % high; each band is scaled by √(3/π)
//! ([`NOISE_BANDWIDTH_SCALE`]) so that its effective bandwidth is the nominal one
//! (the IEC 61260 criterion) and the set conserves broadband power. Factors: for
//! Wk the printed ISO 2631-1 Table 3 values; for the other weightings |H| at the
//! nominal band centre, the convention the table follows.
//!
//! Known bias on tonal signals: a tone at a band centre passes its band with
//! gain √(3/π) (−2.3 %) and leaks into both neighbours (|B|² = 1/(1 + 2.013⁶) =
//! 0.0148 each, +1.5 % where the weighting is flat), so it reads about 0.8 % low;
//! a tone between two centres is weighted by the table's steps instead of the
//! continuous curve and by the band shapes' crossover (up to several % on the
//! steep slopes, 2–5 Hz and above 12.5 Hz; measured figures in
//! `docs/comfort.md`). On broadband signals both effects average out.
//!
//! Known limit on short windows: narrow low bands ring for seconds (τ = 2/(πB):
//! 5.5 s at 0.5 Hz, 27.6 s at 0.1 Hz), so a transient's band energy lands
//! largely after a 0.9 s window and the band method reads such windows far low,
//! and it needs a lead-in of 10 τ (276 s) to be free of start-up. It is a method
//! for long stationary records.
use super::fft::{good_size, response_fn};
use super::weighting::{band_centre_hz, Weighting, WK_TABLE, WK_TABLE_FIRST_BAND};
use rustfft::num_complex::Complex64;
use serde::Serialize;
use std::ops::Range;

/// One one-third-octave band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Band {
    /// Nominal centre frequency, Hz (as printed: 0.315, 31.5 ...).
    pub nominal_hz: f64,
    /// Exact centre `10^(n/10)`, Hz.
    pub centre_hz: f64,
    /// Weighting factor w_i.
    pub factor: f64,
}

/// The r.m.s. of one band over the evaluated window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BandLevel {
    /// The band.
    #[serde(flatten)]
    pub band: Band,
    /// Unweighted band r.m.s. a_i, m/s².
    #[serde(rename = "rms")]
    pub rms_mps2: f64,
}

/// The bands of `w` usable at `fs_hz`.
pub fn bands_for(w: &Weighting, fs_hz: f64) -> Vec<Band> {
    let is_wk = *w == Weighting::wk();
    let h = response_fn(w);
    WK_TABLE
        .iter()
        .enumerate()
        .map(|(i, &(nominal_hz, wk_milli))| {
            let centre_hz = band_centre_hz(WK_TABLE_FIRST_BAND + i as i32);
            let factor = if is_wk {
                wk_milli / 1000.0
            } else {
                h(nominal_hz).norm()
            };
            Band {
                nominal_hz,
                centre_hz,
                factor,
            }
        })
        .filter(|b| b.centre_hz * 10f64.powf(0.05) < 0.5 * fs_hz)
        .collect()
}

/// Scale applied to every band filter so that its effective noise bandwidth
/// equals the nominal one-third-octave width: √(3/π).
pub const NOISE_BANDWIDTH_SCALE: f64 = 0.977_205_023_805_839_8;

/// The complex response at `f_hz` of the (unscaled) Butterworth band-pass of the
/// one-third octave centred on `centre_hz` (third-order low-pass prototype
/// through `p = (s² + ω0²)/(s·B)`).
pub fn band_filter(centre_hz: f64, f_hz: f64) -> Complex64 {
    if f_hz == 0.0 {
        return Complex64::new(0.0, 0.0);
    }
    let edge = 10f64.powf(0.05);
    let bw = centre_hz * (edge - 1.0 / edge);
    // s = jf in Hz units (the 2π cancels in p).
    let s = Complex64::new(0.0, f_hz);
    let p = (s * s + centre_hz * centre_hz) / (s * bw);
    1.0 / ((p + 1.0) * (p * p + p + 1.0))
}

/// Band r.m.s. values of `x` (sampled at `fs_hz`) over the samples `window`,
/// each band filtered over the whole record (from the settled start, as in
/// [`super::fft::weight_fft`]).
pub fn band_levels(x: &[f64], fs_hz: f64, bands: &[Band], window: Range<usize>) -> Vec<BandLevel> {
    // Ringing that wraps around lands first in the lead-in before the window,
    // which is discarded: only the rest must come from zero padding.
    let pad = band_padding(bands, fs_hz).saturating_sub(window.start);
    let len = good_size(x.len() + pad.max(fs_hz.ceil() as usize));
    let x0 = x.first().copied().unwrap_or(0.0);
    let mut spec: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v - x0, 0.0)).collect();
    spec.resize(len, Complex64::new(0.0, 0.0));
    crate::plans::forward(len).process(&mut spec);
    let inverse = crate::plans::inverse(len);
    let mut levels = Vec::with_capacity(bands.len());
    // Two bands per inverse transform: band i in the real part, band j in the
    // imaginary part (both filters are real).
    for pair in bands.chunks(2) {
        let mut buf = spec.clone();
        let (b0, b1) = (pair[0], pair.get(1).copied());
        apply_pair(&mut buf, fs_hz, b0.centre_hz, b1.map(|b| b.centre_hz));
        inverse.process(&mut buf);
        let seg = &buf[window.clone()];
        let n = seg.len().max(1) as f64;
        let re = (seg.iter().map(|c| c.re * c.re).sum::<f64>() / n).sqrt();
        let im = (seg.iter().map(|c| c.im * c.im).sum::<f64>() / n).sqrt();
        levels.push(BandLevel {
            band: b0,
            rms_mps2: re,
        });
        if let Some(b) = b1 {
            levels.push(BandLevel {
                band: b,
                rms_mps2: im,
            });
        }
    }
    levels
}

/// Multiply a spectrum by the band filter centred at `c0_hz` for the real part
/// of the output and the one at `c1_hz` for the imaginary part: `H0 + jH1` at
/// positive bins, `conj H0 + j conj H1` at the mirrored ones, and by 1/len.
fn apply_pair(spec: &mut [Complex64], fs_hz: f64, c0_hz: f64, c1_hz: Option<f64>) {
    let len = spec.len();
    let scale = NOISE_BANDWIDTH_SCALE / len as f64;
    let df_hz = fs_hz / len as f64;
    let zero = Complex64::new(0.0, 0.0);
    spec[0] = zero;
    // Outside [fc/16, 16·fc] a band's |B| < 3·10⁻⁶: those bins are zeroed
    // rather than evaluated.
    let near = |c_hz: f64, f_hz: f64| f_hz > c_hz / 16.0 && f_hz < c_hz * 16.0;
    let filt = |c_hz: f64, f_hz: f64| {
        if near(c_hz, f_hz) {
            band_filter(c_hz, f_hz)
        } else {
            zero
        }
    };
    for k in 1..=len / 2 {
        let f_hz = k as f64 * df_hz;
        let h = filt(c0_hz, f_hz) * scale;
        let g = c1_hz.map_or(zero, |c_hz| filt(c_hz, f_hz)) * scale;
        if 2 * k == len {
            spec[k] *= h.re + Complex64::i() * g.re;
        } else {
            spec[k] *= h + Complex64::i() * g;
            spec[len - k] *= h.conj() + Complex64::i() * g.conj();
        }
    }
}

/// The slowest envelope time constant of the band filters, s:
/// τ = 2/(π·B) of the narrowest band (27.6 s for the 0.1 Hz band).
pub fn slowest_time_constant_s(bands: &[Band]) -> f64 {
    let bw_min = bands
        .iter()
        .map(|b| b.centre_hz * (10f64.powf(0.05) - 10f64.powf(-0.05)))
        .fold(f64::INFINITY, f64::min);
    2.0 / (std::f64::consts::PI * bw_min)
}

/// Zero padding long enough for the slowest band filter to ring down.
fn band_padding(bands: &[Band], fs_hz: f64) -> usize {
    // The band-pass poles sit at ±jω0 + p·πB (p the prototype poles, the
    // slowest with Re p = −1/2), so the envelope decays with τ = 2/(πB);
    // 15 of them leave e⁻¹⁵ = 3·10⁻⁷.
    let bw_min = bands
        .iter()
        .map(|b| b.centre_hz * (10f64.powf(0.05) - 10f64.powf(-0.05)))
        .fold(f64::INFINITY, f64::min);
    if bw_min.is_finite() {
        (15.0 * 2.0 / (std::f64::consts::PI * bw_min) * fs_hz).ceil() as usize
    } else {
        0
    }
}

/// Formula 1: `sqrt(Σ (w_i a_i)²)`.
pub fn a_w_from_levels(levels: &[BandLevel]) -> f64 {
    levels
        .iter()
        .map(|l| (l.band.factor * l.rms_mps2).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_filter_edges_are_minus_3_db() {
        let c = 10.0;
        let e = 10f64.powf(0.05);
        assert!((band_filter(c, c).norm() - 1.0).abs() < 1e-12);
        for f in [c * e, c / e] {
            assert!((band_filter(c, f).norm_sqr() - 0.5).abs() < 1e-9);
        }
        // Neighbour leakage quoted in the module docs.
        let leak = band_filter(c * 10f64.powf(0.1), c).norm_sqr();
        assert!(
            (leak - 1.0 / (1.0 + 2.0133f64.powi(6))).abs() < 2e-4,
            "{leak}"
        );
    }

    #[test]
    fn scale_is_root_3_over_pi() {
        assert!((NOISE_BANDWIDTH_SCALE - (3.0 / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn wk_uses_the_printed_table() {
        let b = bands_for(&Weighting::wk(), 1000.0);
        assert_eq!(b.len(), 37);
        assert_eq!(b[10].nominal_hz, 1.0);
        assert_eq!(b[10].factor, 0.482);
        // At 250 Hz only bands with an upper edge below 125 Hz remain.
        assert_eq!(
            bands_for(&Weighting::wk(), 250.0)
                .last()
                .unwrap()
                .nominal_hz,
            100.0
        );
    }
}
