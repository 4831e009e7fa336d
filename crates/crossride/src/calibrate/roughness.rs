//! Roughness fit: the ISO 8608 coefficient k whose Monte Carlo a_wz
//! distribution best explains the measured a_wz of crossing passes.
//!
//! Main types: [`CrossingPass`] (a measured pass: geometry, speed, a_wz),
//! [`Segment`] (its record),
//! [`PassMoments`] (per Monte Carlo run, the three window moments that give
//! a_wz at *any* k), [`KFit`] (k, interval, nearest integer, ISO class).
//!
//! **Why moments.** The chain road → seat → Wk is linear, so over the window
//! the weighted seat signal of run r is `s·R_r(t) + D(t)`, with `R_r` the
//! response to the random part at a reference k0, `s = 2^(k−k0)` and `D` the
//! (deterministic) response to the rails and flangeways. Hence
//! `a_wz² = s²·⟨R²⟩ + 2s·⟨RD⟩ + ⟨D²⟩` per run: not a pure `4^k` law (the
//! grooves and the cross term see to that). The window is one period of the
//! Eq. 6 profile (Δn = 1/window), so in the settled response ⟨R²⟩ and ⟨D²⟩
//! follow from Parseval exactly and only ⟨RD⟩ varies from run to run
//! ([`pass_moments`]; the test checks it against a time-domain run).
//!
//! **The matching statistic.** The car enters the window with whatever the
//! approach road gave it; both the measurement and the model are
//! Wk-weighted and high-passed at [`HP_HZ`] (twice), which takes out the
//! slow body and seat free response brought into the window. A crossing
//! panel that sits above or below the road is not roughness: its steps are
//! fitted per crossing ([`super::panel_fit`]) and are part of the model's
//! deterministic relief `D`, so k is the surface's alone.
//!
//! **Likelihood.** Each pass's a_wz is taken as normal with the Monte Carlo
//! mean and SD at its own measured speed; k maximises the summed log
//! likelihood (grid, then golden section). The 95 % interval is a seeded
//! bootstrap over passes. Passes over one crossing share one road, so the
//! bootstrap over passes understates the between-crossings spread when a class
//! has few crossings; the per-crossing fit shows that spread.

use super::montecarlo::{McError, PassConfig};
use crate::comfort::{Sos, Weighting};
use crate::places::{Direction, Severity};
use crate::rng::Stream;
use crate::road::geometry::{Crossing, Section};
use crate::road::iso8608::IsoClass;
use crate::vehicle::ext_response::input_response;
use crate::vehicle::extended::Extension;
use crate::vehicle::Discrete;
use crate::vehicle::QuarterCarParams;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;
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
    /// Direction of travel against the crossing's road bearing.
    pub direction: Direction,
    /// Measured a_wz over the window, m/s² (the passes stage's).
    pub awz_mps2: f64,
    /// Measured matching statistic ([`measured_stat`]), m/s².
    pub stat_mps2: f64,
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

/// Corner of the matching statistic's extra high-pass, Hz (applied twice).
pub const HP_HZ: f64 = 2.0;

/// The filters of the matching statistic: Wk, and the extra high-pass
/// (a second-order Butterworth at [`HP_HZ`], applied twice).
pub fn stat_filters(fs_hz: f64) -> Result<(Sos, Sos), McError> {
    let bad = |_| McError::BadSpeed {
        speed_mps: f64::NAN,
        fs_hz,
    };
    let hp = Weighting {
        name: "HP",
        purpose: "removes the body and seat free response the car brings into the window",
        f1_hz: HP_HZ,
        f2_hz: 0.45 * fs_hz,
        transition: None,
        step: None,
        gain: 1.0,
    };
    Ok((
        Sos::try_design(&Weighting::wk(), fs_hz).map_err(bad)?,
        Sos::try_design(&hp, fs_hz).map_err(bad)?,
    ))
}

/// The matching statistic of a measured seat record (m/s², gravity
/// removed): Wk from the settled state of the first sample, the extra
/// high-pass twice, RMS over `window`.
pub fn measured_stat(seat_mps2: &[f64], fs_hz: f64, window: std::ops::Range<usize>) -> Option<f64> {
    let (wk, hp) = stat_filters(fs_hz).ok()?;
    let mut y = wk.sosfilt_settled(seat_mps2);
    hp.filter_in_place(&mut y);
    hp.filter_in_place(&mut y);
    let w = y.get(window)?;
    (!w.is_empty()).then(|| (w.iter().map(|v| v * v).sum::<f64>() / w.len() as f64).sqrt())
}

/// A measured record around a crossing window.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Logger time of the first sample, s.
    pub ts_s: f64,
    /// Window start and end (front wheel), logger clock, s.
    pub window_s: (f64, f64),
    /// Seat acceleration, m/s², gravity removed.
    pub seat_mps2: Vec<f64>,
    /// Floor acceleration, m/s², gravity removed.
    pub floor_mps2: Vec<f64>,
    /// Sample rate, Hz.
    pub fs_hz: f64,
}

/// Window moments of `runs` runs of `pass` with vehicle `params`, for the
/// matching statistic, exactly: the settled (periodic) response of the
/// discrete recursion line by line, Parseval for ⟨R²⟩ and ⟨D²⟩, and per run
/// ⟨RD⟩ = (1/N) Σ_m A_m |G_m|² |F_m| cos(arg F_m − φ_m) with F the DFT of the
/// relief and φ_m the run's phases (`Stream::new(seed, run)`).
///
/// # Errors
/// [`McError`] for unusable geometry, speed or vehicle.
pub fn pass_moments(
    pass: &CrossingPass,
    params: &QuarterCarParams,
    runs: usize,
    seed: u64,
    fs_hz: f64,
) -> Result<PassMoments, McError> {
    pass_moments_ext(pass, params, &Extension::None, runs, seed, fs_hz)
}

/// [`pass_moments`] with the vehicle extended by the linear extension `ext`
/// (its input transfer function multiplies the chain's).
///
/// # Errors
/// As [`pass_moments`]; [`McError::Nonlinear`] for a nonlinear extension.
pub fn pass_moments_ext(
    pass: &CrossingPass,
    params: &QuarterCarParams,
    ext: &Extension,
    runs: usize,
    seed: u64,
    fs_hz: f64,
) -> Result<PassMoments, McError> {
    let cfg = PassConfig {
        section: section(&pass.crossing, K0),
        speed_mps: pass.speed_mps,
        fs_hz,
        params: params.clone(),
    };
    let dx = cfg.dx_m();
    if !(0.1..=100.0).contains(&pass.speed_mps) {
        return Err(McError::BadSpeed {
            speed_mps: pass.speed_mps,
            fs_hz,
        });
    }
    let spec = cfg.section.spec(dx)?;
    let n = spec.samples;
    let veh = Discrete::new(params, 1.0 / fs_hz)?;
    let (wk, hp) = stat_filters(fs_hz)?;
    let mut relief: Vec<Complex64> = (0..n)
        .map(|j| Complex64::new(pass.crossing.height_m(j as f64 * dx), 0.0))
        .collect();
    FftPlanner::<f64>::new()
        .plan_fft_forward(n)
        .process(&mut relief);
    let lines = spec.harmonics().min(n.saturating_sub(1) / 2);
    let (mut p_r, mut p_d) = (0.0, 0.0);
    let mut cross = Vec::with_capacity(lines);
    for (m, fm) in relief.iter().enumerate().take(lines + 1).skip(1) {
        let f = m as f64 * fs_hz / n as f64;
        let h = hp.response(f);
        let theta = std::f64::consts::TAU * m as f64 / n as f64;
        let e = input_response(ext, theta, dx).ok_or(McError::Nonlinear {
            extension: ext.name(),
        })?;
        let g = e * veh.seat_response(theta) * wk.response(f) * h * h;
        let a = spec.amplitude_m(m);
        let g2 = g.norm_sqr();
        p_r += 0.5 * g2 * a * a;
        p_d += 2.0 * g2 * fm.norm_sqr() / (n * n) as f64;
        cross.push((a * g2 * fm.norm() / n as f64, fm.arg()));
    }
    let runs = (0..runs as u64)
        .map(|r| {
            let mut s = Stream::new(seed, r);
            let x: f64 = cross
                .iter()
                .map(|(c, psi)| c * (psi - std::f64::consts::TAU * s.uniform()).cos())
                .sum();
            [p_r, x, p_d]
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
            crate::stats::percentile_sorted(&ks, 2.5),
            crate::stats::percentile_sorted(&ks, 97.5),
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
pub fn severity_of_k(k: f64, classes: &[(Severity, f64)]) -> Severity {
    let paper = [(Severity::L, 5.0), (Severity::M, 6.0), (Severity::H, 7.0)];
    let list = if classes.is_empty() {
        &paper[..]
    } else {
        classes
    };
    list.iter()
        .min_by(|a, b| (a.1 - k).abs().total_cmp(&(b.1 - k).abs()))
        .map_or(Severity::L, |c| c.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::profile::ProfileSpec;

    #[test]
    fn moments_match_a_time_domain_run_on_the_periodic_road() {
        let mut c = Crossing::paper(2);
        c.groove_depth_m = 0.03;
        let v = 30.0 / 3.6;
        let pass = CrossingPass {
            place_id: "X".into(),
            crossing: c.clone(),
            speed_mps: v,
            direction: Direction::Forward,
            awz_mps2: 1.0,
            stat_mps2: 1.0,
        };
        let p = QuarterCarParams::default();
        let m = pass_moments(&pass, &p, 3, 9, 1000.0).unwrap();
        // Independent: the cosine sum of the same phases plus the grooves,
        // driven for eight periods in the time domain; the last period's
        // statistic at k = 6.4.
        let k = 6.4;
        let dx = v / 1000.0;
        let spec = ProfileSpec::new(k, c.window_m(), dx).unwrap();
        let n = spec.samples;
        let lines = spec.harmonics().min((n - 1) / 2);
        for (run, a_fast) in m.awz_at(k).enumerate() {
            let mut s = Stream::new(9, run as u64);
            let ph: Vec<f64> = (0..lines)
                .map(|_| std::f64::consts::TAU * s.uniform())
                .collect();
            let period: Vec<f64> = (0..n)
                .map(|j| {
                    let x = j as f64 * dx;
                    let r: f64 = (1..=lines)
                        .map(|i| {
                            spec.amplitude_m(i)
                                * (std::f64::consts::TAU * (i * j) as f64 / n as f64 + ph[i - 1])
                                    .cos()
                        })
                        .sum();
                    r + c.height_m(x)
                })
                .collect();
            let road: Vec<f64> = (0..8 * n).map(|j| period[j % n]).collect();
            let seat = crate::vehicle::simulate(&p, &road, 1e-3)
                .unwrap()
                .seat_acc_mps2;
            let slow = measured_stat(&seat, 1000.0, 7 * n..8 * n).unwrap();
            assert!(
                (a_fast / slow - 1.0).abs() < 2e-3,
                "run {run}: {a_fast} vs {slow}"
            );
        }
    }

    #[test]
    fn severity_is_the_nearest_fitted_class() {
        let classes = vec![(Severity::L, 4.9), (Severity::M, 6.1)];
        assert_eq!(severity_of_k(5.4, &classes), "L");
        assert_eq!(severity_of_k(5.6, &classes), "M");
        assert_eq!(severity_of_k(6.6, &[]), "H");
    }
}
