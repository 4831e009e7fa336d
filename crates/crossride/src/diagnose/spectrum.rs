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
    /// Bin frequencies, Hz (the judged band).
    pub f_hz: Vec<f64>,
    /// ln of the measured PSD at each bin, sensor noise included.
    pub log_psd: Vec<f64>,
    /// The sensor's noise floor, the same units as the PSD.
    pub noise_psd: f64,
    /// Pass speed, m/s.
    pub speed_mps: f64,
}

impl ApproachSpectrum {
    /// The spectrum of `floor_mps2` (the approach road only), sampled at
    /// `fs_hz`; None when too short or too close to the noise (fewer than
    /// 12 bins of the band `SNR_MIN` times above it).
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
        let mut strong = 0;
        for (f, p) in psd.n_cpm.iter().zip(&psd.gd_m3) {
            if *f < BAND_HZ.0 || *f > BAND_HZ.1 || *p <= 0.0 {
                continue;
            }
            strong += usize::from(*p > SNR_MIN * n0);
            f_hz.push(*f);
            log_psd.push(p.ln());
        }
        (strong >= 12).then_some(ApproachSpectrum {
            f_hz,
            log_psd,
            noise_psd: n0,
            speed_mps,
        })
    }

    /// Misfit of the model `PSD = exp(a + b·ln f)·|H|²·|E_L|² + noise`
    /// (`log_h2` at this event's bins, footprint `contact_m`): the residual
    /// sum of squares in ln PSD with the road's level `a` and slope `b`
    /// fitted (Gauss–Newton from the least-squares line through the bins
    /// well above the noise).
    ///
    /// Why the noise is in the model: near a footprint's nulls and at high
    /// frequency the road's response sinks into the sensor noise. Dropping
    /// those bins and subtracting the noise kept the bins where the noise
    /// happened to be high and put the nulls too high in frequency: on
    /// simulated class-A and B approaches the footprint came out 2–15 %
    /// short (most on class A at speed), and 3.5 % short on a synthesized
    /// field day with the true vehicle.
    pub fn misfit(&self, log_h2: &[f64], contact_m: f64) -> f64 {
        let n0 = self.noise_psd.max(0.0);
        let m: Vec<f64> = self
            .f_hz
            .iter()
            .zip(log_h2)
            .map(|(f, h)| h + log_envelope2(f / self.speed_mps, contact_m))
            .collect();
        let x: Vec<f64> = self.f_hz.iter().map(|f| f.ln()).collect();
        let mx = x.iter().sum::<f64>() / x.len() as f64;
        let x: Vec<f64> = x.iter().map(|a| a - mx).collect();
        // Start: the line through the strong bins, noise subtracted.
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for ((xi, lp), mi) in x.iter().zip(&self.log_psd).zip(&m) {
            let p = lp.exp();
            if p > SNR_MIN * n0 {
                let y = (p - n0).ln() - mi;
                sw += 1.0;
                sx += xi;
                sy += y;
                sxx += xi * xi;
                sxy += xi * y;
            }
        }
        if sw < 2.0 {
            return f64::NAN;
        }
        let det = sw * sxx - sx * sx;
        let mut b = if det.abs() > 1e-12 {
            (sw * sxy - sx * sy) / det
        } else {
            0.0
        };
        let mut a = (sy - b * sx) / sw;
        let rss = |a: f64, b: f64| -> f64 {
            x.iter()
                .zip(&self.log_psd)
                .zip(&m)
                .map(|((xi, lp), mi)| (lp - ((a + b * xi + mi).exp() + n0).ln()).powi(2))
                .sum()
        };
        let mut best = rss(a, b);
        for _ in 0..GN_ITERATIONS {
            // Normal equations of the linearised residuals.
            let (mut g11, mut g12, mut g22, mut h1, mut h2) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for ((xi, lp), mi) in x.iter().zip(&self.log_psd).zip(&m) {
                let s = (a + b * xi + mi).exp();
                let q = s / (s + n0);
                let r = lp - (s + n0).ln();
                g11 += q * q;
                g12 += q * q * xi;
                g22 += q * q * xi * xi;
                h1 += q * r;
                h2 += q * r * xi;
            }
            let det = g11 * g22 - g12 * g12;
            if det.abs() < 1e-300 {
                break;
            }
            let (da, db) = ((g22 * h1 - g12 * h2) / det, (g11 * h2 - g12 * h1) / det);
            let mut step = 1.0;
            let mut moved = false;
            for _ in 0..6 {
                let v = rss(a + step * da, b + step * db);
                if v < best {
                    best = v;
                    a += step * da;
                    b += step * db;
                    moved = true;
                    break;
                }
                step *= 0.5;
            }
            if !moved || (da.abs() + db.abs()) * step < 1e-9 {
                break;
            }
        }
        best
    }
}

/// Gauss–Newton iterations of the level and slope fit.
const GN_ITERATIONS: usize = 12;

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
            noise_psd: 0.0,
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

    /// Footprint estimated on one simulated approach: class-k road under a
    /// `contact_m` moving average, the base car at `speed_kmh`, 0.003 g noise.
    fn estimate_on_simulated_road(
        contact_m: f64,
        speed_kmh: f64,
        k: f64,
        seed: u64,
    ) -> Option<f64> {
        use crate::rng::Stream;
        use crate::road::geometry::Section;
        let (fs, v, dx) = (1000.0, speed_kmh / 3.6, 0.005);
        let p = QuarterCarParams::default();
        let road = Section::plain(80.0, k, 0.0)
            .sample(dx, &mut Stream::new(seed, 3))
            .ok()?
            .profile
            .heights_m;
        let mut prefix = vec![0.0; road.len() + 1];
        for (i, h) in road.iter().enumerate() {
            prefix[i + 1] = prefix[i] + h;
        }
        let half = ((contact_m / dx - 1.0) / 2.0).round() as usize;
        let width = (2 * half + 1) as f64;
        let ma = |i: usize| (prefix[i + half + 1] - prefix[i - half]) / width;
        let input: Vec<f64> = (0..6000)
            .map(|j| {
                let u = j as f64 * v / fs / dx + half as f64;
                let i = u as usize;
                let f = u - i as f64;
                ma(i) + f * (ma(i + 1) - ma(i))
            })
            .collect();
        let out = crate::vehicle::extended::ModelSpec::base(p.clone())
            .simulate(&input, 1.0 / fs, v)
            .ok()?;
        let mut noise = Stream::new(seed, 9);
        let floor: Vec<f64> = out.floor_acc_mps2[2000..6000]
            .iter()
            .map(|a| a + 0.003 * 9.80665 * noise.normal())
            .collect();
        let sp = ApproachSpectrum::new(&floor, fs, v)?;
        let log_h2: Vec<f64> = floor_gain2(&p, &sp.f_hz).iter().map(|h| h.ln()).collect();
        (0..=250)
            .map(|j| 0.1 + 0.001 * j as f64)
            .min_by(|a, b| sp.misfit(&log_h2, *a).total_cmp(&sp.misfit(&log_h2, *b)))
    }

    #[test]
    fn footprint_is_not_shortened_where_the_road_sinks_into_the_noise() {
        // Smooth (class A–B) approaches at speed: much of the band is near
        // the sensor noise. With the noise subtracted and weak bins dropped
        // (the code before this test) the mean came out 0.208 m for 0.225 m
        // at 40 km/h on class A.
        // The true footprint is 225 mm: 45 grid points of 5 mm.
        let contact_m = 0.225;
        for (k, kmh) in [(3.0, 40.0), (3.0, 20.0), (4.0, 30.0)] {
            let est: Vec<f64> = (0..16)
                .filter_map(|s| estimate_on_simulated_road(contact_m, kmh, k, s))
                .collect();
            assert!(est.len() >= 12, "k {k} {kmh} km/h: {} usable", est.len());
            let mean = est.iter().sum::<f64>() / est.len() as f64;
            assert!(
                (mean / contact_m - 1.0).abs() < 0.04,
                "k {k} at {kmh} km/h: mean {mean:.4} m over {} approaches",
                est.len()
            );
        }
    }
}
