//! Random road profiles of the paper's Eq. 6, by the published cosine sum and
//! by inverse FFT of the same line spectrum.
//!
//! [`ProfileSpec`] fixes the roughness `k`, the profile length L (Δn = 1/L, as
//! the paper says) and the sample spacing; [`random_phases`] draws the phases
//! φ_i; [`eq6_at`] / [`eq6_profile`] evaluate Eq. 6 term by term (O(N·M)) and
//! [`fft_profile`] synthesises the identical samples in O(N log N). Given the
//! same phases the two agree to rounding, so "statistically identical" holds in
//! the strongest sense; the tests also check their Welch PSDs.
//!
//! **Upper spatial frequency.** Eq. 6 sums `i = 1..N` with N "the number of
//! points", which would put harmonics above the Nyquist frequency 1/(2·dx) of
//! the sampled profile, where they alias back onto lower frequencies and add
//! power the spectrum does not have. We stop at the Nyquist frequency: M =
//! ⌊N/2⌋ harmonics of a profile of N samples, i.e. n_max = 1/(2·dx) (at the
//! paper's spacing v/1000 that is 500 Hz of travel, far above anything the
//! vehicle or Wk passes). [`ProfileSpec::n_max_cpm`] can lower it (ISO 8608
//! fits classes on 0.011–2.83 cycles/m). `i = 0` of the published sum is left
//! out: its amplitude is infinite (n0/(0·Δn)).
//!
//! ```
//! use crossride::road::profile::{ProfileSpec, random_phases, fft_profile};
//! use crossride::rng::Stream;
//! let spec = ProfileSpec::new(5.0, 100.0, 0.05).unwrap();
//! let phases = random_phases(&mut Stream::new(1, 0), spec.harmonics());
//! let p = fft_profile(&spec, &phases);
//! assert_eq!(p.heights_m.len(), 2000);
//! ```

use super::iso8608::N0_CPM;
use super::RoadError;
use crate::rng::Stream;
use rustfft::num_complex::Complex64;

/// Heights of a road sampled every `dx_m` from x = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadProfile {
    /// Sample spacing, m.
    pub dx_m: f64,
    /// Heights, m; sample i lies at x = i·dx_m.
    pub heights_m: Vec<f64>,
}

impl RoadProfile {
    /// Length covered, m (samples × spacing).
    pub fn length_m(&self) -> f64 {
        self.heights_m.len() as f64 * self.dx_m
    }
}

/// What Eq. 6 needs: roughness, length (Δn = 1/L) and sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileSpec {
    /// The paper's roughness coefficient k (Gd(n0) = 2^(2k−1)·10⁻⁶ m³).
    pub k: f64,
    /// Number of samples N; the profile length is N·dx_m exactly.
    pub samples: usize,
    /// Sample spacing, m.
    pub dx_m: f64,
    /// Highest spatial frequency summed, cycles/m (default: Nyquist).
    pub n_max_cpm: f64,
}

impl ProfileSpec {
    /// A profile of about `length_m` (rounded to whole samples) every `dx_m`.
    ///
    /// # Errors
    /// [`RoadError::BadProfile`] when the numbers give fewer than 2 samples or
    /// are not finite and positive.
    pub fn new(k: f64, length_m: f64, dx_m: f64) -> Result<Self, RoadError> {
        let bad = |why: &str| RoadError::BadProfile {
            k,
            length_m,
            dx_m,
            why: why.to_string(),
        };
        if !(dx_m.is_finite() && dx_m > 0.0 && length_m.is_finite() && length_m > 0.0) {
            return Err(bad("length and spacing must be finite and positive"));
        }
        if !k.is_finite() || !(-10.0..=20.0).contains(&k) {
            return Err(bad("k must lie in -10..=20"));
        }
        let n = (length_m / dx_m).round();
        if !(2.0..=1e8).contains(&n) {
            return Err(bad("need between 2 and 1e8 samples"));
        }
        Ok(ProfileSpec {
            k,
            samples: n as usize,
            dx_m,
            n_max_cpm: f64::INFINITY,
        })
    }

    /// Profile length L = N·dx, m.
    pub fn length_m(&self) -> f64 {
        self.samples as f64 * self.dx_m
    }

    /// Line spacing Δn = 1/L, cycles/m.
    pub fn dn_cpm(&self) -> f64 {
        1.0 / self.length_m()
    }

    /// Number of harmonics M summed (i = 1..=M): up to Nyquist or `n_max_cpm`.
    pub fn harmonics(&self) -> usize {
        let nyq = self.samples / 2;
        let cap = (self.n_max_cpm / self.dn_cpm()).floor();
        if cap < nyq as f64 {
            cap.max(0.0) as usize
        } else {
            nyq
        }
    }

    /// Amplitude of harmonic i (≥ 1), m: √Δn · 2^k · 10⁻³ · n0/(i·Δn).
    pub fn amplitude_m(&self, i: usize) -> f64 {
        let dn = self.dn_cpm();
        dn.sqrt() * 2f64.powf(self.k) * 1e-3 * N0_CPM / (i as f64 * dn)
    }
}

/// M random phases as unit vectors (cos φ_i, sin φ_i), φ_i uniform on [0, 2π).
///
/// Drawn without trigonometry: a point (u, v) uniform in the unit disc (by
/// rejection, both coordinates from one 64-bit draw, 32 bits each) has a
/// uniform angle α, and so has 2α mod 2π, whose cosine and sine are
/// (u² − v²)/r² and 2uv/r²: exact, no square root, the same law as `φ = 2π·U`.
pub fn random_phases(stream: &mut Stream, m: usize) -> Vec<(f64, f64)> {
    (0..m).map(|_| random_phase(stream)).collect()
}

/// One random phase as (cos φ, sin φ); see [`random_phases`].
#[inline]
pub fn random_phase(stream: &mut Stream) -> (f64, f64) {
    const SCALE: f64 = 1.0 / (1u64 << 31) as f64;
    loop {
        let r = stream.next_u64();
        // Centred 32-bit integers, half-odd so that 0 never occurs.
        let u = ((r >> 32) as f64 + 0.5) * SCALE - 1.0;
        let v = ((r & 0xffff_ffff) as f64 + 0.5) * SCALE - 1.0;
        let r2 = u * u + v * v;
        if r2 <= 1.0 {
            let inv = 1.0 / r2;
            return ((u * u - v * v) * inv, 2.0 * u * v * inv);
        }
    }
}

/// Eq. 6 evaluated at one position `x_m`, term by term.
pub fn eq6_at(spec: &ProfileSpec, phases: &[(f64, f64)], x_m: f64) -> f64 {
    let dn = spec.dn_cpm();
    let m = spec.harmonics().min(phases.len());
    (1..=m)
        .map(|i| {
            let (c, s) = phases[i - 1];
            let th = 2.0 * std::f64::consts::PI * i as f64 * dn * x_m;
            // cos(θ + φ) = cos θ cos φ − sin θ sin φ
            spec.amplitude_m(i) * (th.cos() * c - th.sin() * s)
        })
        .sum()
}

/// Eq. 6 at every sample x = j·dx, j = 0..N, term by term (the reference).
pub fn eq6_profile(spec: &ProfileSpec, phases: &[(f64, f64)]) -> RoadProfile {
    let heights_m = (0..spec.samples)
        .map(|j| eq6_at(spec, phases, j as f64 * spec.dx_m))
        .collect();
    RoadProfile {
        dx_m: spec.dx_m,
        heights_m,
    }
}

/// The same samples as [`eq6_profile`] by one inverse FFT of length N.
pub fn fft_profile(spec: &ProfileSpec, phases: &[(f64, f64)]) -> RoadProfile {
    let n = spec.samples;
    let mut buf = hermitian_spectrum(spec, phases);
    crate::plans::inverse(n).process(&mut buf);
    RoadProfile {
        dx_m: spec.dx_m,
        heights_m: buf.iter().map(|c| c.re).collect(),
    }
}

/// The complex line spectrum X (length N, Hermitian) whose unnormalised
/// inverse DFT is the Eq. 6 profile: X_i = A_i/2 · e^{jφ_i}, X_{N−i} its
/// conjugate, and a Nyquist line (N even) of A·cos φ.
pub fn hermitian_spectrum(spec: &ProfileSpec, phases: &[(f64, f64)]) -> Vec<Complex64> {
    let n = spec.samples;
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    let m = spec.harmonics().min(phases.len());
    for i in 1..=m {
        let a = spec.amplitude_m(i);
        let (c, s) = phases[i - 1];
        if 2 * i == n {
            buf[i] = Complex64::new(a * c, 0.0);
        } else {
            buf[i] = Complex64::new(0.5 * a * c, 0.5 * a * s);
            buf[n - i] = buf[i].conj();
        }
    }
    buf
}

/// A fresh random profile of `spec` from `stream`, by FFT.
pub fn random_profile(spec: &ProfileSpec, stream: &mut Stream) -> RoadProfile {
    let phases = random_phases(stream, spec.harmonics());
    fft_profile(spec, &phases)
}

/// Two fresh random profiles of `spec`, from `a` and from `b`, by one
/// inverse transform: the second's spectrum times j added to the first's
/// (each is Hermitian, so their profiles come back as the real and the
/// imaginary part). The same to rounding as [`random_profile`] of each.
pub fn random_profile_pair(
    spec: &ProfileSpec,
    a: &mut Stream,
    b: &mut Stream,
) -> (RoadProfile, RoadProfile) {
    let n = spec.samples;
    let sa = hermitian_spectrum(spec, &random_phases(a, spec.harmonics()));
    let sb = hermitian_spectrum(spec, &random_phases(b, spec.harmonics()));
    let mut buf: Vec<Complex64> = sa
        .iter()
        .zip(&sb)
        .map(|(x, y)| x + Complex64::new(-y.im, y.re))
        .collect();
    crate::plans::inverse(n).process(&mut buf);
    let profile = |h: Vec<f64>| RoadProfile {
        dx_m: spec.dx_m,
        heights_m: h,
    };
    (
        profile(buf.iter().map(|c| c.re).collect()),
        profile(buf.iter().map(|c| c.im).collect()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_in_one_transform_is_each_alone() {
        for n in [64usize, 65, 2311] {
            let spec = ProfileSpec::new(6.0, n as f64 * 0.01, 0.01).unwrap();
            let (a, b) = random_profile_pair(&spec, &mut Stream::new(4, 1), &mut Stream::new(4, 2));
            for (pair, r) in [(a, 1), (b, 2)] {
                let alone = random_profile(&spec, &mut Stream::new(4, r));
                let scale = alone.heights_m.iter().map(|h| h.abs()).fold(0.0, f64::max);
                assert_eq!(pair.heights_m.len(), alone.heights_m.len());
                for (x, y) in pair.heights_m.iter().zip(&alone.heights_m) {
                    assert!((x - y).abs() < 1e-12 * scale, "n {n}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn fft_equals_the_cosine_sum_sample_for_sample() {
        for n in [64usize, 65, 300] {
            let spec = ProfileSpec::new(6.0, n as f64 * 0.1, 0.1).unwrap();
            let ph = random_phases(&mut Stream::new(3, n as u64), spec.harmonics());
            let a = eq6_profile(&spec, &ph);
            let b = fft_profile(&spec, &ph);
            let scale = a.heights_m.iter().map(|h| h.abs()).fold(0.0, f64::max);
            for (x, y) in a.heights_m.iter().zip(&b.heights_m) {
                assert!((x - y).abs() < 1e-9 * scale, "{x} vs {y}");
            }
        }
    }

    #[test]
    fn variance_is_the_sum_of_line_powers() {
        // Independent: Var = Σ A_i²/2 over the harmonics (Nyquist line: A² cos² φ).
        let spec = ProfileSpec::new(4.0, 51.1, 0.1).unwrap();
        let ph = random_phases(&mut Stream::new(9, 0), spec.harmonics());
        let p = fft_profile(&spec, &ph);
        let var = p.heights_m.iter().map(|h| h * h).sum::<f64>() / p.heights_m.len() as f64;
        let expect: f64 = (1..=spec.harmonics())
            .map(|i| spec.amplitude_m(i).powi(2) / 2.0)
            .sum();
        assert!((var / expect - 1.0).abs() < 1e-9, "{var} vs {expect}");
    }

    #[test]
    fn phases_are_uniform() {
        let mut s = Stream::new(5, 0);
        let ph = random_phases(&mut s, 40_000);
        let mut bins = [0usize; 8];
        for (c, si) in &ph {
            assert!(((c * c + si * si) - 1.0).abs() < 1e-12);
            let a = si.atan2(*c).rem_euclid(std::f64::consts::TAU);
            bins[(a / std::f64::consts::TAU * 8.0) as usize % 8] += 1;
        }
        // 5000 expected per bin, sd ≈ 66: allow 5 sd.
        assert!(
            bins.iter().all(|&b| (b as i64 - 5000).abs() < 330),
            "{bins:?}"
        );
    }

    #[test]
    fn bad_specs_are_errors() {
        assert!(ProfileSpec::new(5.0, 0.0, 0.1).is_err());
        assert!(ProfileSpec::new(5.0, 1.0, f64::NAN).is_err());
        assert!(ProfileSpec::new(f64::INFINITY, 1.0, 0.1).is_err());
        assert!(ProfileSpec::new(5.0, 0.1, 0.1).is_err());
    }
}
