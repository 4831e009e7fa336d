//! Digital second-order sections realising a [`Weighting`] at a sample rate:
//! [`Sos`] (the design, its response, and the plain sample-by-sample
//! recursion) and [`SosState`] (the state of a streaming filter). The
//! `sosfilt`-style entry points, which choose between that recursion and the
//! four-lane fast path, are in `comfort::plan`.
//!
//! The default design ([`Design::Tuned`]) is the bilinear transform with each
//! section prewarped at its own corner frequency, except the band-limiting
//! low-pass and the a-v transition, whose prewarp frequencies are searched
//! (corner to 5× corner) to minimise the largest dB error of the whole cascade
//! from 1.25·f1 to min(f2, 0.4·fs) (0.5–100 Hz for Wk). The
//! high-pass keeps the exact double zero at z = 1, so a constant offset gives
//! exactly zero output. At 1000 Hz the realised Wk is within 0.03 dB of the
//! analog definition from 0.5 to 100 Hz; plain bilinear ([`Design::Bilinear`],
//! scipy's `bilinear`, the Python peer) loses 0.3 dB at 80 Hz and 0.6 dB at
//! 100 Hz, per-section prewarping alone ([`Design::Prewarped`]) 0.12 dB at
//! 80 Hz. The error curves are in `docs/comfort.md`.
//!
//! ```
//! use crossride::comfort::{Sos, Weighting};
//! let sos = Sos::design(&Weighting::wk(), 1000.0);
//! let y = sos.sosfilt_settled(&vec![9.81; 2000]);
//! assert!(y.iter().all(|v| v.abs() < 1e-9)); // gravity alone weighs nothing
//! ```
use super::weighting::{AnalogBiquad, SectionKind, Weighting};
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

/// One digital section `[b0, b1, b2, a1, a2]` (a0 = 1), as a row of scipy's `sos`
/// without its `a0` column.
pub type Section = [f64; 5];

/// How analog sections become digital ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Design {
    /// Bilinear transform, no prewarping (scipy `bilinear`; the Python peer).
    Bilinear,
    /// Bilinear transform, each section prewarped at its own corner frequency.
    Prewarped,
    /// Prewarped at each corner, the low-pass and transition prewarps tuned
    /// for the least worst-case error of the cascade (the default).
    Tuned,
}

/// Second-order sections of a weighting at one sample rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Sos {
    /// The sections, applied in order.
    pub sections: Vec<Section>,
    /// The sample rate they were designed for, Hz.
    pub fs_hz: f64,
}

/// The state of a running [`Sos`] filter (transposed direct form II, two
/// values per section), for streaming a record block by block.
#[derive(Clone, Debug, PartialEq)]
pub struct SosState {
    /// `[s1, s2]` per section.
    pub z: Vec<[f64; 2]>,
}

/// A sample rate no design can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sample rate {fs_hz} Hz is unusable: it must be finite and above 2·f1 = {min_hz} Hz")]
pub struct BadRate {
    /// The rate given.
    pub fs_hz: f64,
    /// The smallest usable rate for the weighting.
    pub min_hz: f64,
}

impl Sos {
    /// The default design of `w` at `fs_hz` ([`Design::Tuned`]).
    ///
    /// # Panics
    /// If `fs_hz` is not finite or not above 2·f1 (use [`Sos::try_design`] for
    /// rates that come from input).
    pub fn design(w: &Weighting, fs_hz: f64) -> Sos {
        match Self::try_design(w, fs_hz) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        }
    }

    /// The default design, or an error for an unusable rate.
    pub fn try_design(w: &Weighting, fs_hz: f64) -> Result<Sos, BadRate> {
        Self::try_design_with(w, fs_hz, Design::Tuned)
    }

    /// Design with a chosen method.
    ///
    /// A tuned design is searched for (a few thousand evaluations of the
    /// response), and the calibration and the diagnosis ask for the same
    /// one for every simulated pass: it is designed once per weighting and
    /// rate in the process and kept.
    pub fn try_design_with(w: &Weighting, fs_hz: f64, how: Design) -> Result<Sos, BadRate> {
        let min_hz = 2.0 * w.f1_hz;
        if !fs_hz.is_finite() || fs_hz <= min_hz {
            return Err(BadRate { fs_hz, min_hz });
        }
        if how != Design::Tuned {
            return Ok(Self::design_uncached(w, fs_hz, how));
        }
        type Kept = Vec<(Weighting, u64, Sos)>;
        static TUNED: std::sync::OnceLock<std::sync::Mutex<Kept>> = std::sync::OnceLock::new();
        let kept = TUNED.get_or_init(Default::default);
        let found = |k: &Kept| {
            k.iter()
                .find(|(kw, kf, _)| kw == w && *kf == fs_hz.to_bits())
                .map(|(_, _, s)| s.clone())
        };
        // a poisoned lock only means another thread panicked mid-push;
        // the list it holds is whole
        if let Some(s) = found(&kept.lock().unwrap_or_else(|e| e.into_inner())) {
            return Ok(s);
        }
        let s = Self::design_uncached(w, fs_hz, how);
        let mut k = kept.lock().unwrap_or_else(|e| e.into_inner());
        if found(&k).is_none() {
            k.push((w.clone(), fs_hz.to_bits(), s.clone()));
        }
        Ok(s)
    }

    /// The design itself, for a usable rate.
    fn design_uncached(w: &Weighting, fs_hz: f64, how: Design) -> Sos {
        // Below twice the band limit the sampling itself limits the band:
        // a low-pass at or above Nyquist cannot be realised (its prewarp
        // is past π, and plain bilinear would squeeze its corner to 0.4·fs
        // and cut the band below), so it passes everything there and the
        // design matches Wk up to Nyquist (the analog low-pass is within
        // 1.3 % of one up to 40 Hz for Wk).
        let band_limited = w.band_limited_hz(fs_hz).is_some();
        let mut sections: Vec<Section> = w
            .analog_sections()
            .iter()
            .map(|a| match (how, a.kind) {
                (_, SectionKind::LowPass) if band_limited => [1.0, 0.0, 0.0, 0.0, 0.0],
                (Design::Bilinear, _) => bilinear(a, fs_hz, None),
                (Design::Prewarped, _) | (Design::Tuned, _) => {
                    bilinear(a, fs_hz, Some(corner_hz(a)))
                }
            })
            .collect();
        for c in &mut sections[0][..3] {
            *c *= w.gain;
        }
        if how == Design::Tuned {
            tune_prewarps(w, fs_hz, &mut sections);
        }
        Sos { sections, fs_hz }
    }

    /// Analog sections (a filter that is not a weighting: a seat's
    /// transmissibility) at `fs_hz` by the bilinear transform, each
    /// prewarped at its own corner, gain as given.
    ///
    /// # Errors
    /// A rate not finite or not above twice every section's corner.
    pub fn from_analog(sections: &[AnalogBiquad], fs_hz: f64) -> Result<Sos, BadRate> {
        let min_hz = 2.0 * sections.iter().map(corner_hz).fold(0.0, f64::max);
        if !fs_hz.is_finite() || fs_hz <= min_hz {
            return Err(BadRate { fs_hz, min_hz });
        }
        Ok(Sos {
            sections: sections
                .iter()
                .map(|a| bilinear(a, fs_hz, Some(corner_hz(a))))
                .collect(),
            fs_hz,
        })
    }

    /// The realised frequency response at `f_hz` (z = e^{j2πf/fs}).
    pub fn response(&self, f_hz: f64) -> Complex64 {
        let zi = Complex64::from_polar(1.0, -2.0 * PI * f_hz / self.fs_hz);
        self.sections.iter().fold(Complex64::new(1.0, 0.0), |h, s| {
            let num = s[0] + zi * (s[1] + zi * s[2]);
            let den = 1.0 + zi * (s[3] + zi * s[4]);
            h * num / den
        })
    }

    /// The plain sample-by-sample recursion (what [`Sos::process`] does for
    /// short blocks), bit-reproducible whatever the block size.
    pub fn process_sequential(&self, state: &mut SosState, x: &mut [f64]) {
        let n = self.sections.len();
        assert_eq!(state.z.len(), n, "SosState belongs to a different Sos");
        match n {
            1 => run_fixed::<1>(&self.sections, &mut state.z, x),
            2 => run_fixed::<2>(&self.sections, &mut state.z, x),
            3 => run_fixed::<3>(&self.sections, &mut state.z, x),
            4 => run_fixed::<4>(&self.sections, &mut state.z, x),
            _ => run_any(&self.sections, &mut state.z, x),
        }
    }

    /// Samples after which the free response of the filter has decayed below
    /// 10⁻¹⁷ of its initial state: 1.5 · ln(10⁻¹⁷)/ln(r) + 64 for the largest
    /// pole radius r (33 000 for Wk at 1000 Hz); `usize::MAX` if a pole is on
    /// or outside the unit circle.
    pub fn settle_samples(&self) -> usize {
        let r = self
            .sections
            .iter()
            .flat_map(|s| super::weighting::quadratic_roots([s[4], s[3], 1.0]))
            .map(|p| p.norm())
            .fold(0.0, f64::max);
        if r >= 1.0 || r.is_nan() {
            return usize::MAX / 16;
        }
        if r == 0.0 {
            return 64;
        }
        (1.5 * (1e-17f64).ln() / r.ln()).ceil() as usize + 64
    }
}

impl SosState {
    /// All-zero state.
    pub fn zero(sos: &Sos) -> Self {
        SosState {
            z: vec![[0.0; 2]; sos.sections.len()],
        }
    }

    /// The steady state of the filter after a constant input `x0` forever.
    pub fn settled(sos: &Sos, x0: f64) -> Self {
        let mut u = x0;
        let z = sos
            .sections
            .iter()
            .map(|&[b0, b1, b2, a1, a2]| {
                let y = u * (b0 + b1 + b2) / (1.0 + a1 + a2);
                let s2 = b2 * u - a2 * y;
                let s1 = b1 * u - a1 * y + s2;
                u = y;
                [s1, s2]
            })
            .collect();
        SosState { z }
    }
}

#[inline(always)]
fn step(c: &Section, z: &mut [f64; 2], u: f64) -> f64 {
    let y = c[0] * u + z[0];
    // (b1·u + s2) does not wait for y: only one multiply-subtract is on the
    // sample-to-sample recursion.
    z[0] = (c[1] * u + z[1]) - c[3] * y;
    z[1] = c[2] * u - c[4] * y;
    y
}

fn run_fixed<const N: usize>(secs: &[Section], state: &mut [[f64; 2]], x: &mut [f64]) {
    let c: [Section; N] = std::array::from_fn(|k| secs[k]);
    let mut z: [[f64; 2]; N] = std::array::from_fn(|k| state[k]);
    for v in x.iter_mut() {
        let mut u = *v;
        for k in 0..N {
            u = step(&c[k], &mut z[k], u);
        }
        *v = u;
    }
    state.copy_from_slice(&z);
}

fn run_any(secs: &[Section], state: &mut [[f64; 2]], x: &mut [f64]) {
    for v in x.iter_mut() {
        let mut u = *v;
        for (c, z) in secs.iter().zip(state.iter_mut()) {
            u = step(c, z, u);
        }
        *v = u;
    }
}

#[cfg(not(target_arch = "x86_64"))]
pub(super) fn run_pair4(
    secs: &[Section],
    sa: &mut [[f64; 2]],
    sb: &mut [[f64; 2]],
    a: &mut [f64],
    b: &mut [f64],
) {
    let c: [Section; 4] = std::array::from_fn(|k| secs[k]);
    let mut za: [[f64; 2]; 4] = std::array::from_fn(|k| sa[k]);
    let mut zb: [[f64; 2]; 4] = std::array::from_fn(|k| sb[k]);
    for (va, vb) in a.iter_mut().zip(b.iter_mut()) {
        let (mut ua, mut ub) = (*va, *vb);
        for k in 0..4 {
            ua = step(&c[k], &mut za[k], ua);
            ub = step(&c[k], &mut zb[k], ub);
        }
        *va = ua;
        *vb = ub;
    }
    sa.copy_from_slice(&za);
    sb.copy_from_slice(&zb);
}

/// The two channels ride in the two lanes of one SSE2 register (SSE2 is part
/// of the x86-64 baseline), so both recursions cost the instructions of one.
#[cfg(target_arch = "x86_64")]
pub(super) fn run_pair4(
    secs: &[Section],
    sa: &mut [[f64; 2]],
    sb: &mut [[f64; 2]],
    a: &mut [f64],
    b: &mut [f64],
) {
    // SAFETY: SSE2 is part of the x86-64 baseline: every x86-64 CPU has it.
    unsafe { run_pair4_sse2(secs, sa, sb, a, b) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn run_pair4_sse2(
    secs: &[Section],
    sa: &mut [[f64; 2]],
    sb: &mut [[f64; 2]],
    a: &mut [f64],
    b: &mut [f64],
) {
    use std::arch::x86_64::*;
    let c: [[__m128d; 5]; 4] =
        std::array::from_fn(|k| std::array::from_fn(|j| _mm_set1_pd(secs[k][j])));
    let mut z0: [__m128d; 4] = std::array::from_fn(|k| _mm_set_pd(sb[k][0], sa[k][0]));
    let mut z1: [__m128d; 4] = std::array::from_fn(|k| _mm_set_pd(sb[k][1], sa[k][1]));
    for (va, vb) in a.iter_mut().zip(b.iter_mut()) {
        let mut u = _mm_set_pd(*vb, *va);
        for k in 0..4 {
            let [b0, b1, b2, a1, a2] = c[k];
            let y = _mm_add_pd(_mm_mul_pd(b0, u), z0[k]);
            z0[k] = _mm_sub_pd(_mm_add_pd(_mm_mul_pd(b1, u), z1[k]), _mm_mul_pd(a1, y));
            z1[k] = _mm_sub_pd(_mm_mul_pd(b2, u), _mm_mul_pd(a2, y));
            u = y;
        }
        let mut out = [0.0f64; 2];
        // SAFETY: `out` holds two f64, the 16 bytes an unaligned store writes.
        unsafe { _mm_storeu_pd(out.as_mut_ptr(), u) };
        *va = out[0];
        *vb = out[1];
    }
    for k in 0..4 {
        let (mut l0, mut l1) = ([0.0f64; 2], [0.0f64; 2]);
        // SAFETY: as above.
        unsafe {
            _mm_storeu_pd(l0.as_mut_ptr(), z0[k]);
            _mm_storeu_pd(l1.as_mut_ptr(), z1[k]);
        }
        sa[k] = [l0[0], l1[0]];
        sb[k] = [l0[1], l1[1]];
    }
}

/// The natural frequency of a section's denominator, Hz (its prewarp point).
fn corner_hz(a: &AnalogBiquad) -> f64 {
    (a.a[0] / a.a[2]).sqrt() / (2.0 * PI)
}

/// Bilinear transform of one analog biquad, optionally prewarped at `warp_hz`.
fn bilinear(a: &AnalogBiquad, fs_hz: f64, warp_hz: Option<f64>) -> Section {
    let k = match warp_hz {
        Some(f) => 2.0 * PI * f / (PI * f / fs_hz).tan(),
        None => 2.0 * fs_hz,
    };
    let map = |c: [f64; 3]| {
        let k2 = k * k;
        [
            c[0] + c[1] * k + c[2] * k2,
            2.0 * c[0] - 2.0 * c[2] * k2,
            c[0] - c[1] * k + c[2] * k2,
        ]
    };
    let (n, d) = (map(a.b), map(a.a));
    [
        n[0] / d[0],
        n[1] / d[0],
        n[2] / d[0],
        d[1] / d[0],
        d[2] / d[0],
    ]
}

/// Choose the prewarp frequencies of the low-pass (index 1) and of the a-v
/// transition (index 2, if present) that minimise the largest dB error of the
/// whole cascade from 1.25·f1 to min(f2, 0.4·fs) (0.5–100 Hz for Wk), by
/// coordinate descent over log grids from each corner to 5× it (below 0.49·fs).
/// Prewarping a section above its corner raises its response below the prewarp
/// point, which offsets the bilinear compression of the slopes near f2.
fn tune_prewarps(w: &Weighting, fs_hz: f64, sections: &mut [Section]) {
    let analog = w.analog_sections();
    let grid = log_grid(1.25 * w.f1_hz, (0.4 * fs_hz).min(w.f2_hz), 60);
    let target: Vec<f64> = grid.iter().map(|&f| w.magnitude(f).ln()).collect();
    let mut trial = Sos {
        sections: sections.to_vec(),
        fs_hz,
    };
    let worst = |s: &Sos| {
        grid.iter()
            .zip(&target)
            .map(|(&f, t)| (s.response(f).norm().ln() - t).abs())
            .fold(0.0, f64::max)
    };
    let tunable: Vec<usize> = analog
        .iter()
        .enumerate()
        .filter(|(_, a)| matches!(a.kind, SectionKind::LowPass | SectionKind::Transition))
        .map(|(k, _)| k)
        .collect();
    let mut best = worst(&trial);
    for _round in 0..3 {
        for &k in &tunable {
            let c_hz = corner_hz(&analog[k]);
            let hi_hz = (0.49 * fs_hz).min(5.0 * c_hz);
            if hi_hz <= c_hz {
                continue;
            }
            let mut keep = trial.sections[k];
            for warp_hz in log_grid(c_hz, hi_hz, 120) {
                trial.sections[k] = bilinear(&analog[k], fs_hz, Some(warp_hz));
                let e = worst(&trial);
                if e < best {
                    best = e;
                    keep = trial.sections[k];
                }
            }
            trial.sections[k] = keep;
        }
    }
    sections.copy_from_slice(&trial.sections);
}

fn log_grid(lo_hz: f64, hi_hz: f64, n: usize) -> Vec<f64> {
    let r = (hi_hz / lo_hz).ln();
    (0..n)
        .map(|i| lo_hz * (r * i as f64 / (n - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kept_design_is_the_design() {
        // the kept designs against designing anew, for every weighting at
        // the rates the captures use, asked twice from two threads
        for w in Weighting::all() {
            for fs in [100.0, 1000.0, 999.5] {
                let fresh = Sos::design_uncached(&w, fs, Design::Tuned);
                let got: Vec<Sos> = std::thread::scope(|s| {
                    let h: Vec<_> = (0..2)
                        .map(|_| s.spawn(|| Sos::try_design(&w, fs).unwrap()))
                        .collect();
                    h.into_iter().map(|h| h.join().unwrap()).collect()
                });
                assert!(got.iter().all(|g| *g == fresh), "{} at {fs} Hz", w.name);
                assert_eq!(Sos::try_design(&w, fs).unwrap(), fresh);
            }
        }
    }

    #[test]
    fn below_twice_the_band_limit_the_design_follows_wk_up_to_nyquist() {
        // a phone at 100 Hz: Wk's 100 Hz low-pass is past Nyquist. Where
        // the seat's energy is (below 8 Hz) the design is Wk; from 16 Hz to
        // 0.4·fs bilinear's squeeze of the transition costs up to 3 dB,
        // which is why `awz` and `passes` weight such records by FFT
        // (measured on 2026-12-22: 0.09 dB at 8 Hz, 2.1 dB at 16 Hz, 2.8
        // dB at 40 Hz for 100 Hz)
        let w = Weighting::wk();
        for fs in [100.0, 60.0] {
            let sos = Sos::try_design(&w, fs).unwrap();
            for f in [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 0.3 * fs, 0.4 * fs] {
                let (d, a) = (sos.response(f).norm(), w.magnitude(f));
                let db = 20.0 * (d / a).log10();
                let bound = if f <= 8.0 { 0.15 } else { 3.0 };
                assert!(db.abs() < bound, "{fs} Hz: {f} Hz off by {db:.2} dB");
            }
            assert!(sos.settle_samples() < usize::MAX / 16);
        }
    }

    fn db(x: f64) -> f64 {
        20.0 * x.log10()
    }

    #[test]
    fn error_curves() {
        let w = Weighting::by_name(&std::env::var("W").unwrap_or("wk".into())).unwrap();
        for how in [Design::Bilinear, Design::Prewarped, Design::Tuned] {
            let s = Sos::try_design_with(&w, 1000.0, how).unwrap();
            let mut worst: f64 = 0.0;
            let mut line = String::new();
            for f in [
                0.1, 0.5, 1.0, 5.0, 12.5, 31.5, 50.0, 63.0, 80.0, 100.0, 160.0, 250.0, 400.0,
            ] {
                let e = db(s.response(f).norm()) - db(w.magnitude(f));
                line += &format!(" {f}:{e:+.4}");
                if (0.5..=80.0).contains(&f) {
                    worst = worst.max(e.abs());
                }
            }
            eprintln!("{how:?} worst(0.5-80)={worst:.4} dB |{line}");
        }
    }

    #[test]
    fn streaming_equals_one_call() {
        let sos = Sos::design(&Weighting::wk(), 1000.0);
        let x: Vec<f64> = (0..3000)
            .map(|i| ((i * 7919) % 113) as f64 - 56.0)
            .collect();
        let whole = sos.sosfilt(&x);
        let mut st = SosState::zero(&sos);
        let mut y = x.clone();
        for chunk in y.chunks_mut(337) {
            sos.process(&mut st, chunk);
        }
        assert_eq!(whole, y);
    }

    #[test]
    fn bad_rates_are_errors() {
        let w = Weighting::wk();
        assert!(Sos::try_design(&w, 0.0).is_err());
        assert!(Sos::try_design(&w, f64::NAN).is_err());
        assert!(Sos::try_design(&w, 0.5).is_err());
    }
}
