//! A crossing surface's roughness k from the spectrum of its passes
//! ([`fit_surface_k`]): the seat record over the window, less the
//! responses to the grooves and the fitted panel, bin by bin against the
//! vehicle's response to an ISO 8608 surface (the bins are built in
//! [`super::panel_fit`], which holds the records and the relief).
//!
//! Why not a_wz alone: a crossing is one surface per lane, and the a_wz of
//! one surface of roughness k lies about 11 % (one SD, `simulate --k 4.8
//! --tracks 1 --groove-depth-m 0.035 --speed-kmh 30`) from the mean of
//! all surfaces of that k, which is 0.3 in k; and where the grooves make
//! most of the a_wz, the surface's cross term with them, which hangs on
//! its phases, moves k further. The spectrum's level does not hang on the
//! phases: a periodogram bin of the residual is exponential with mean
//! `q(k)·|H|² + σ²` whatever they are, so its Whittle likelihood gives k
//! from every bin of every pass (2–20 Hz of the seat's record). The a_wz match stays the model's k
//! ([`super::roughness`]): it is the k at which the model rides this
//! crossing as measured.

use crate::rng::Stream;
use serde::{Deserialize, Serialize};

/// One periodogram bin of a pass's residual.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumBin {
    /// The surface's part of the bin's mean at [`SurfaceSpectrum::k_ref`],
    /// per sample (`q(k_ref)·|H|²`).
    pub road_var: f64,
    /// The sensor noise's part, per sample.
    pub noise_var: f64,
    /// The bin's power, per sample.
    pub power: f64,
}

/// The residual spectra of one crossing's passes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceSpectrum {
    /// The k the bins' `road_var` is computed at.
    pub k_ref: f64,
    /// Per pass, its bins.
    pub passes: Vec<Vec<SpectrumBin>>,
}

/// How a crossing's k was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KMethod {
    /// From the residual spectra of its passes ([`fit_surface_k`]).
    Spectrum,
    /// Matched on the passes' a_wz ([`super::roughness::fit_k`]): no pass
    /// the spectrum can use (all slower than 25 km/h), or an extended model.
    Awz,
}

/// A surface's k with its interval.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceK {
    /// Maximum-likelihood k.
    pub k: f64,
    /// 95 % interval: a seeded bootstrap over passes.
    pub ci95: [f64; 2],
    /// Passes used.
    pub passes: usize,
}

/// Negative log-likelihood of k over `passes` (Whittle: each bin's power
/// exponential about its mean), up to a constant.
pub fn nll(passes: &[&[SpectrumBin]], k_ref: f64, k: f64) -> f64 {
    let g = 4f64.powf(k - k_ref);
    passes
        .iter()
        .flat_map(|p| p.iter())
        .map(|b| {
            let l = g * b.road_var + b.noise_var;
            l.ln() + b.power / l
        })
        .sum()
}

/// Lowest and highest k searched.
const K_RANGE: (f64, f64) = (0.0, 12.0);

/// The k of least [`nll`]: a 0.1 grid, then golden section about its best
/// point to 10⁻⁴.
pub fn best_k(passes: &[&[SpectrumBin]], k_ref: f64) -> f64 {
    let f = |k: f64| nll(passes, k_ref, k);
    let steps = ((K_RANGE.1 - K_RANGE.0) / 0.1).round() as usize;
    let (mut i_best, mut e_best) = (0, f64::INFINITY);
    for i in 0..=steps {
        let e = f(K_RANGE.0 + 0.1 * i as f64);
        if e < e_best {
            (i_best, e_best) = (i, e);
        }
    }
    let centre = K_RANGE.0 + 0.1 * i_best as f64;
    let (mut a, mut b) = ((centre - 0.1).max(K_RANGE.0), (centre + 0.1).min(K_RANGE.1));
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-4 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// k of the surface, its interval from `boot` resamples of the passes.
/// None without a pass with bins.
pub fn fit_surface_k(s: &SurfaceSpectrum, boot: usize, seed: u64) -> Option<SurfaceK> {
    let passes: Vec<&[SpectrumBin]> = s
        .passes
        .iter()
        .filter(|p| !p.is_empty())
        .map(Vec::as_slice)
        .collect();
    if passes.is_empty() {
        return None;
    }
    let k = best_k(&passes, s.k_ref);
    let mut rng = Stream::new(seed ^ 0x7370_6563, 0);
    let ci95 = crate::stats::bootstrap_ci95(passes.len(), boot, &mut rng, k, |idx| {
        let sample: Vec<&[SpectrumBin]> = idx.iter().map(|&i| passes[i]).collect();
        best_k(&sample, s.k_ref)
    });
    Some(SurfaceK {
        k,
        ci95,
        passes: passes.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bins whose power is drawn about the mean at `k_true` (exponential),
    /// with a surface part falling as 1/f² and a flat noise floor.
    fn drawn(k_true: f64, k_ref: f64, passes: usize, bins: usize, seed: u64) -> SurfaceSpectrum {
        let mut rng = Stream::new(seed, 1);
        let g = 4f64.powf(k_true - k_ref);
        SurfaceSpectrum {
            k_ref,
            passes: (0..passes)
                .map(|_| {
                    (1..=bins)
                        .map(|j| {
                            let road_var = 1e-3 / (j * j) as f64;
                            let noise_var = 1e-7;
                            let mean = g * road_var + noise_var;
                            let u = rng.uniform().max(1e-300);
                            SpectrumBin {
                                road_var,
                                noise_var,
                                power: -mean * u.ln(),
                            }
                        })
                        .collect()
                })
                .collect(),
        }
    }

    #[test]
    fn the_k_of_drawn_bins_is_found_whatever_the_reference() {
        for (k_true, k_ref) in [(4.8, 5.0), (6.2, 5.0), (7.1, 8.0)] {
            let s = drawn(k_true, k_ref, 8, 200, 7);
            let f = fit_surface_k(&s, 50, 3).unwrap();
            assert!((f.k - k_true).abs() < 0.05, "{k_true}: {}", f.k);
            assert!(f.ci95[0] <= f.k && f.k <= f.ci95[1], "{f:?}");
            assert!(f.ci95[1] - f.ci95[0] < 0.2, "{f:?}");
            assert_eq!(f.passes, 8);
        }
    }

    #[test]
    fn the_search_finds_the_fine_grids_minimum() {
        // the slow reference: every 0.001 over the range
        let s = drawn(5.3, 6.0, 3, 60, 11);
        let passes: Vec<&[SpectrumBin]> = s.passes.iter().map(Vec::as_slice).collect();
        let slow = (0..=12_000)
            .map(|i| i as f64 * 0.001)
            .min_by(|a, b| nll(&passes, 6.0, *a).total_cmp(&nll(&passes, 6.0, *b)))
            .unwrap();
        assert!((best_k(&passes, 6.0) - slow).abs() < 1.5e-3, "{slow}");
    }

    #[test]
    fn no_bins_no_k() {
        let s = SurfaceSpectrum {
            k_ref: 5.0,
            passes: vec![Vec::new()],
        };
        assert!(fit_surface_k(&s, 10, 1).is_none());
    }
}
