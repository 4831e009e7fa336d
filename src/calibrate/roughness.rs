//! Roughness fit: the ISO 8608 coefficient k whose Monte Carlo a_wz
//! distribution best explains the measured a_wz of crossing passes.
//!
//! Main types: [`CrossingPass`] (a measured pass: geometry, speed, a_wz),
//! [`PassMoments`] (per Monte Carlo run, the three window moments that give
//! a_wz at *any* k), [`KFit`] (k, interval, nearest integer, ISO class).
//!
//! **Why moments.** The chain road → seat → Wk is linear, so over the window
//! the weighted seat signal of run r is `s·R_r(t) + D(t)`, with `R_r` the
//! response to the random part at a reference k0, `s = 2^(k−k0)` and `D` the
//! (deterministic) response to the rails and flangeways. Hence
//! `a_wz² = s²·⟨R²⟩ + 2s·⟨RD⟩ + ⟨D²⟩` per run: not a pure `4^k` law (the
//! grooves and the cross term see to that). The three moments come from
//! three Monte Carlo evaluations with the same streams: the crossing without
//! relief at k0 (⟨R²⟩), and with relief at k0 and k0 + 1; the tests check the
//! identity against direct runs at other k.
//!
//! **Likelihood.** Each pass's a_wz is taken as normal with the Monte Carlo
//! mean and SD at its own measured speed; k maximises the summed log
//! likelihood (grid, then golden section). The 95 % interval is a seeded
//! bootstrap over passes. Passes over one crossing share one road, so the
//! bootstrap over passes understates the between-crossings spread when a class
//! has few crossings; the per-crossing fit shows that spread.

use super::montecarlo::{plan_values, McError, PassConfig, PassPlan};
use crate::rng::Stream;
use crate::road::geometry::{Crossing, Section};
use crate::road::iso8608::IsoClass;
use crate::vehicle::QuarterCarParams;
use serde::{Deserialize, Serialize};

/// The reference k of the moment runs.
const K0: f64 = 5.0;

/// One measured crossing pass.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossingPass {
    /// Catalogue id of the crossing.
    pub place_id: String,
    /// Its geometry (from the catalogue).
    pub crossing: Crossing,
    /// Pass speed, m/s.
    pub speed_mps: f64,
    /// Measured a_wz over the window, m/s².
    pub awz_mps2: f64,
}

/// Per run: ⟨R²⟩ at k0, ⟨RD⟩ at k0, ⟨D²⟩ (window means, (m/s²)²).
#[derive(Clone, Debug, PartialEq)]
pub struct PassMoments {
    /// One `[rr, rd, dd]` per run.
    pub runs: Vec<[f64; 3]>,
}

impl PassMoments {
    /// a_wz of every run at roughness `k`.
    pub fn awz_at(&self, k: f64) -> impl Iterator<Item = f64> + '_ {
        let s = 2f64.powf(k - K0);
        self.runs
            .iter()
            .map(move |m| (s * s * m[0] + 2.0 * s * m[1] + m[2]).max(0.0).sqrt())
    }

    /// Mean and SD of a_wz at `k`.
    pub fn mean_sd(&self, k: f64) -> (f64, f64) {
        let v: Vec<f64> = self.awz_at(k).collect();
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        (m, var.sqrt())
    }
}

/// The Monte Carlo section of a crossing pass at `k`: the window alone,
/// periodic (Δn = 1/window, as the paper's Eq. 6 over the window).
pub fn section(c: &Crossing, k: f64) -> Section {
    Section::crossing(c.clone(), k, 0.0)
}

/// Window moments of `runs` runs of `pass` with vehicle `params`.
///
/// # Errors
/// [`McError`] for unusable geometry or speed.
pub fn pass_moments(
    pass: &CrossingPass,
    params: &QuarterCarParams,
    runs: usize,
    seed: u64,
    fs_hz: f64,
) -> Result<PassMoments, McError> {
    let cfg = |c: Crossing, k: f64| PassConfig {
        section: section(&c, k),
        speed_mps: pass.speed_mps,
        fs_hz,
        params: params.clone(),
    };
    let mut flat = pass.crossing.clone();
    flat.groove_depth_m = 0.0;
    let sq = |c: &PassConfig| -> Result<Vec<f64>, McError> {
        let plan = PassPlan::new(c)?;
        Ok(plan_values(&plan, runs, seed)
            .into_iter()
            .map(|a| a * a)
            .collect())
    };
    let rr = sq(&cfg(flat, K0))?;
    let a0 = sq(&cfg(pass.crossing.clone(), K0))?;
    let a1 = sq(&cfg(pass.crossing.clone(), K0 + 1.0))?;
    let runs = rr
        .iter()
        .zip(&a0)
        .zip(&a1)
        .map(|((r, a), b)| {
            let rd = (b - a - 3.0 * r) / 2.0;
            [*r, rd, a - r - 2.0 * rd]
        })
        .collect();
    Ok(PassMoments { runs })
}

/// Summed normal log likelihood of the measured a_wz at `k`.
pub fn log_likelihood(obs: &[(f64, &PassMoments)], k: f64) -> f64 {
    obs.iter()
        .map(|(a, m)| {
            let (mu, sd) = m.mean_sd(k);
            let sd = sd.max(1e-3 * mu).max(1e-9);
            -sd.ln() - 0.5 * ((a - mu) / sd).powi(2)
        })
        .sum()
}

/// Lowest and highest k searched.
pub const K_RANGE: (f64, f64) = (0.0, 12.0);

/// Maximum-likelihood k of `obs`: a 0.1 grid, then golden section.
pub fn best_k(obs: &[(f64, &PassMoments)]) -> f64 {
    let (lo, hi) = K_RANGE;
    let steps = ((hi - lo) / 0.1).round() as usize;
    let grid = |i: usize| lo + i as f64 * 0.1;
    let best = (0..=steps)
        .map(|i| (grid(i), log_likelihood(obs, grid(i))))
        .fold(
            (lo, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let (mut a, mut b) = ((best.0 - 0.1).max(lo), (best.0 + 0.1).min(hi));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..30 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if log_likelihood(obs, c) > log_likelihood(obs, d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// A fitted k.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KFit {
    /// Maximum-likelihood k.
    pub k: f64,
    /// 95 % bootstrap interval over passes.
    pub ci95: [f64; 2],
    /// Nearest integer k (the paper's kind of answer).
    pub k_int: i64,
    /// ISO 8608 class of Gd(n0) = 2^(2k−1)·10⁻⁶ m³.
    pub iso_class: String,
    /// Gd(n0), m³.
    pub gd_n0_m3: f64,
    /// Passes used.
    pub passes: usize,
}

/// Fit k to `obs` with a seeded bootstrap of `boot` resamples.
pub fn fit_k(obs: &[(f64, &PassMoments)], boot: usize, seed: u64) -> Option<KFit> {
    if obs.is_empty() {
        return None;
    }
    let k = best_k(obs);
    let mut ks = Vec::with_capacity(boot);
    let mut s = Stream::new(seed, 0);
    for _ in 0..boot {
        let sample: Vec<(f64, &PassMoments)> = (0..obs.len())
            .map(|_| obs[(s.uniform() * obs.len() as f64) as usize % obs.len()])
            .collect();
        ks.push(best_k(&sample));
    }
    ks.sort_by(f64::total_cmp);
    let ci95 = if ks.len() >= 2 {
        [
            super::stats::percentile_sorted(&ks, 2.5),
            super::stats::percentile_sorted(&ks, 97.5),
        ]
    } else {
        [k, k]
    };
    let gd = crate::road::iso8608::gd_n0_from_k(k);
    Some(KFit {
        k,
        ci95,
        k_int: k.round() as i64,
        iso_class: IsoClass::of_gd_n0(gd).letter().to_string(),
        gd_n0_m3: gd,
        passes: obs.len(),
    })
}

/// Severity of a crossing from its k: the class whose fitted k is nearest;
/// without fitted classes, the paper's k = 5/6/7 for L/M/H (boundaries 5.5
/// and 6.5).
pub fn severity_of_k(k: f64, classes: &[(String, f64)]) -> String {
    let paper = [("L", 5.0), ("M", 6.0), ("H", 7.0)];
    let pick = |list: &mut dyn Iterator<Item = (String, f64)>| {
        list.min_by(|a, b| (a.1 - k).abs().total_cmp(&(b.1 - k).abs()))
            .map(|c| c.0)
    };
    if classes.is_empty() {
        pick(&mut paper.iter().map(|(s, v)| (s.to_string(), *v))).unwrap_or_default()
    } else {
        pick(&mut classes.iter().cloned()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_reproduce_direct_runs_at_other_k() {
        let mut c = Crossing::paper(2);
        c.groove_depth_m = 0.03;
        let pass = CrossingPass {
            place_id: "X".into(),
            crossing: c.clone(),
            speed_mps: 30.0 / 3.6,
            awz_mps2: 1.0,
        };
        let p = QuarterCarParams::default();
        let m = pass_moments(&pass, &p, 6, 9, 1000.0).unwrap();
        for k in [3.3, 6.7] {
            let direct = crate::calibrate::monte_carlo_values(
                &PassConfig {
                    section: section(&c, k),
                    speed_mps: pass.speed_mps,
                    fs_hz: 1000.0,
                    params: p.clone(),
                },
                6,
                9,
            )
            .unwrap();
            for (a, b) in m.awz_at(k).zip(direct) {
                assert!((a / b - 1.0).abs() < 1e-9, "k {k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn severity_is_the_nearest_fitted_class() {
        let classes = vec![("L".to_string(), 4.9), ("M".to_string(), 6.1)];
        assert_eq!(severity_of_k(5.4, &classes), "L");
        assert_eq!(severity_of_k(5.6, &classes), "M");
        assert_eq!(severity_of_k(6.6, &[]), "H");
    }
}
