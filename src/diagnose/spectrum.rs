//! The floor's spectrum on the approach road, where a tire's footprint
//! shows: [`ApproachSpectrum`] (one event's measured PSD and the band it is
//! judged on) and [`floor_gain2`] (the base car's |H(f)|² from road height
//! to floor acceleration).
//!
//! Why the spectrum: on a crossing the deterministic rail hits carry only a
//! few per cent of the measured energy (the random crossing surface is
//! unknown), so a time-domain residual barely sees what an enveloping tire
//! changes there. On the random road before each pass the whole signal is
//! informative: the floor PSD is `|H(f)|²·Gd(f/v)/v·|E(f/v)|²`, where the
//! vehicle's `H` depends on the temporal frequency and the footprint's
//! averaging `E(n) = sinc(π n L)` on the spatial one. Passes at several
//! speeds tell the two apart; the road's level and slope (`Gd ∝ n^−w`) are
//! fitted per pass, so neither the roughness class nor an ISO 8608
//! waviness other than 2 is mistaken for a footprint.

use crate::road::welch;
use crate::vehicle::QuarterCarParams;
use nalgebra::{Complex, SMatrix, SVector};

/// Welch segment, samples (about 2 Hz resolution at 1000 Hz).
const NPERSEG: usize = 1024;
/// Judged band, Hz: above the 2 Hz high-pass of the crossing events and
/// the body modes, below where the road response sinks into sensor noise.
const BAND_HZ: (f64, f64) = (4.0, 120.0);
/// A bin is used while the measured PSD exceeds the noise floor this many times.
const SNR_MIN: f64 = 10.0;
/// The noise floor is the median PSD over this band, Hz (the road's
/// response there is orders of magnitude below the sensor noise).
const NOISE_BAND_HZ: (f64, f64) = (300.0, 480.0);

/// One event's approach-road floor spectrum.
#[derive(Clone, Debug)]
pub struct ApproachSpectrum {
    /// Bin frequencies, Hz.
    pub f_hz: Vec<f64>,
    /// ln(measured PSD − noise floor) at each bin.
    pub log_psd: Vec<f64>,
    /// Pass speed, m/s.
    pub speed_mps: f64,
}

impl ApproachSpectrum {
    /// The spectrum of `floor_mps2` (the approach road only), sampled at
    /// `fs_hz`; None when too short or too close to the noise.
    pub fn new(floor_mps2: &[f64], fs_hz: f64, speed_mps: f64) -> Option<ApproachSpectrum> {
        let psd = welch(floor_mps2, 1.0 / fs_hz, NPERSEG).ok()?;
        if psd.segments < 4 {
            return None;
        }
        let mut noise: Vec<f64> = psd
            .n_cpm
            .iter()
            .zip(&psd.gd_m3)
            .filter(|(f, _)| **f >= NOISE_BAND_HZ.0 && **f <= NOISE_BAND_HZ.1)
            .map(|(_, p)| *p)
            .collect();
        noise.sort_by(f64::total_cmp);
        let n0 = noise.get(noise.len() / 2).copied().unwrap_or(0.0);
        let (mut f_hz, mut log_psd) = (Vec::new(), Vec::new());
        for (f, p) in psd.n_cpm.iter().zip(&psd.gd_m3) {
            if *f < BAND_HZ.0 || *f > BAND_HZ.1 || *p <= SNR_MIN * n0 || *p <= 0.0 {
                continue;
            }
            f_hz.push(*f);
            log_psd.push((p - n0).ln());
        }
        (f_hz.len() >= 12).then_some(ApproachSpectrum {
            f_hz,
            log_psd,
            speed_mps,
        })
    }

    /// Misfit of the model `ln|H|² + ln|E_L|²` (`log_h2` at this event's
    /// bins, footprint `contact_m`): the residual sum of squares after the
    /// road's level and slope in ln f are fitted by least squares.
    pub fn misfit(&self, log_h2: &[f64], contact_m: f64) -> f64 {
        let r: Vec<f64> = self
            .f_hz
            .iter()
            .zip(&self.log_psd)
            .zip(log_h2)
            .map(|((f, p), h)| p - h - log_envelope2(f / self.speed_mps, contact_m))
            .collect();
        let x: Vec<f64> = self.f_hz.iter().map(|f| f.ln()).collect();
        let n = r.len() as f64;
        let (mx, mr) = (x.iter().sum::<f64>() / n, r.iter().sum::<f64>() / n);
        let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let sxr: f64 = x.iter().zip(&r).map(|(a, b)| (a - mx) * (b - mr)).sum();
        let b = if sxx > 0.0 { sxr / sxx } else { 0.0 };
        x.iter()
            .zip(&r)
            .map(|(a, c)| (c - mr - b * (a - mx)).powi(2))
            .sum()
    }
}

/// ln |sinc(π n L)|², floored so a null does not dominate a log misfit.
pub fn log_envelope2(n_cpm: f64, contact_m: f64) -> f64 {
    let x = std::f64::consts::PI * n_cpm * contact_m;
    let s = if x.abs() < 1e-9 { 1.0 } else { x.sin() / x };
    (s * s).max(1e-2).ln()
}

/// |H(f)|² from road height to floor (sprung mass) acceleration of the
/// quarter car with seat, (m/s²/m)², at each of `f_hz`.
pub fn floor_gain2(p: &QuarterCarParams, f_hz: &[f64]) -> Vec<f64> {
    let (a, b) = p.state_space();
    let a: SMatrix<Complex<f64>, 6, 6> = a.map(|v| Complex::new(v, 0.0));
    let b: SVector<Complex<f64>, 6> = b.map(|v| Complex::new(v, 0.0));
    f_hz.iter()
        .map(|f| {
            let w = std::f64::consts::TAU * f;
            let jw = Complex::new(0.0, w);
            let m = SMatrix::<Complex<f64>, 6, 6>::identity() * jw - a;
            match m.lu().solve(&b) {
                // Sprung-mass acceleration = (jω)² · its displacement.
                Some(x) => (x[1] * jw * jw).norm_sqr(),
                None => f64::NAN,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_gain_matches_a_simulated_sine() {
        // Steady-state amplitude of the floor under a 12 Hz road sine,
        // from the time-domain model, against |H(12 Hz)|.
        let p = QuarterCarParams::default();
        let (fs, f, amp) = (2000.0, 12.0, 0.001);
        let v = 10.0;
        let road: Vec<f64> = (0..(8.0 * fs) as usize)
            .map(|i| amp * (std::f64::consts::TAU * f * i as f64 / fs).sin())
            .collect();
        let out = crate::vehicle::extended::ModelSpec::base(p.clone())
            .simulate(&road, 1.0 / fs, v)
            .unwrap();
        let tail = &out.floor_acc_mps2[(6.0 * fs) as usize..];
        let rms = (tail.iter().map(|x| x * x).sum::<f64>() / tail.len() as f64).sqrt();
        let h = floor_gain2(&p, &[f])[0].sqrt();
        assert!(
            (rms * std::f64::consts::SQRT_2 / amp / h - 1.0).abs() < 0.01,
            "sim {} vs |H| {h}",
            rms * std::f64::consts::SQRT_2 / amp
        );
    }

    #[test]
    fn misfit_is_zero_for_the_true_footprint_and_grows_away() {
        // A synthetic spectrum with L = 0.25 m over a ln f slope.
        let p = QuarterCarParams::default();
        let f_hz: Vec<f64> = (4..120).map(f64::from).collect();
        let h2 = floor_gain2(&p, &f_hz);
        let log_h2: Vec<f64> = h2.iter().map(|h| h.ln()).collect();
        let v = 8.0;
        let s = ApproachSpectrum {
            log_psd: f_hz
                .iter()
                .zip(&log_h2)
                .map(|(f, h)| h + log_envelope2(f / v, 0.25) - 2.0 * f.ln() + 3.0)
                .collect(),
            f_hz,
            speed_mps: v,
        };
        assert!(s.misfit(&log_h2, 0.25) < 1e-18);
        assert!(s.misfit(&log_h2, 0.0) > 1.0);
        assert!(s.misfit(&log_h2, 0.2) > s.misfit(&log_h2, 0.24));
    }
}
