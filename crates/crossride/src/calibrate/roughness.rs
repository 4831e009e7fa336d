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
//! grooves and the cross term see to that). The window's surface is one
//! period of the Eq. 6 profile (Δn = 1/window), met from a level approach
//! ([`pass_moments`]: FFT responses per run; the test checks them against
//! a time-domain run from rest).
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
use crate::road::profile::random_profile_pair;
use crate::vehicle::ext_response::input_response;
use crate::vehicle::extended::Extension;
use crate::vehicle::Discrete;
use crate::vehicle::QuarterCarParams;
use rustfft::num_complex::Complex64;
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

/// Seconds of level approach ahead of the window in the moment runs: the
/// circular response's wrap decays over it (the high-pass's and the body's
/// slowest poles, 2 Hz and about 1 Hz damped, fall by e⁻⁵ and more).
pub const APPROACH_S: f64 = 3.0;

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
/// matching statistic: the car comes off a level approach that meets the
/// crossing flush, at rest relative to it, and drives the window's surface
/// (one period of Eq. 6 over the window, Δn = 1/window, shifted to start at
/// the approach's level) and relief. Each run's and the relief's responses
/// are exact responses of the discrete recursion, Wk and the high-pass,
/// computed by FFT over the window behind [`APPROACH_S`] of level road (the
/// circular wrap's tail decays over it); the moments are their window means.
///
/// Why not the window's settled periodic response (Parseval over its lines,
/// as before 2026-12-22): that puts the crossing's own surface on the
/// approach, and a rough crossing's surface before the window carries more
/// into it than the real approach does, so the model's a_wz per k was too
/// high and k came out low: by 0.078 on average over the 120 crossings of
/// 15 synthesized days, 20 of them by more than 0.15 (off a level
/// approach: 0.011 over 128 crossings of 16 days, 11 by more than 0.15, all
/// but one of them L crossings, where the grooves dominate a_wz). The
/// approach's own roughness, measured from the record before the window
/// and put on the lead, moved a_wz at 50 km/h by 2 % and k by 0.01: not
/// kept.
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
    let run = Drive {
        crossing: &pass.crossing,
        speed_mps: pass.speed_mps,
        params,
        ext,
        fs_hz,
    };
    window_moments(&run, Statistic::Matching, runs, seed)
}

/// What a crossing is driven with in [`window_moments`].
#[derive(Clone, Copy, Debug)]
pub struct Drive<'a> {
    /// The crossing with its relief and panel as this direction meets it.
    pub crossing: &'a Crossing,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// The vehicle.
    pub params: &'a QuarterCarParams,
    /// A linear extension of the vehicle ([`Extension::None`]: the base).
    pub ext: &'a Extension,
    /// Sample rate, Hz.
    pub fs_hz: f64,
}

/// The statistic [`window_moments`] are of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statistic {
    /// The roughness fit's: Wk and the extra high-pass twice ([`measured_stat`]).
    Matching,
    /// a_wz as the passes stage measures it: Wk alone, RMS over the window.
    Awz,
}

/// Per run, the window moments of `stat` of `drive` off a level approach
/// (see [`pass_moments`], whose moments are these with
/// [`Statistic::Matching`]).
///
/// # Errors
/// As [`pass_moments`].
pub fn window_moments(
    drive: &Drive,
    stat: Statistic,
    runs: usize,
    seed: u64,
) -> Result<PassMoments, McError> {
    let (params, ext, fs_hz) = (drive.params, drive.ext, drive.fs_hz);
    let cfg = PassConfig {
        section: section(drive.crossing, K0),
        speed_mps: drive.speed_mps,
        fs_hz,
        params: params.clone(),
    };
    let dx = cfg.dx_m();
    if !(0.1..=100.0).contains(&drive.speed_mps) {
        return Err(McError::BadSpeed {
            speed_mps: drive.speed_mps,
            fs_hz,
        });
    }
    let spec = cfg.section.spec(dx)?;
    let n_w = spec.samples;
    let lead = (APPROACH_S * fs_hz).round() as usize;
    let n = lead + n_w;
    let veh = Discrete::new(params, 1.0 / fs_hz)?;
    let (wk, hp) = stat_filters(fs_hz)?;
    // The chain's transfer function at every bin of the padded record.
    let mut g = vec![Complex64::new(0.0, 0.0); n / 2 + 1];
    for (m, gm) in g.iter_mut().enumerate().skip(1) {
        let f = m as f64 * fs_hz / n as f64;
        let theta = std::f64::consts::TAU * m as f64 / n as f64;
        let e = input_response(ext, theta, dx).ok_or(McError::Nonlinear {
            extension: ext.name(),
        })?;
        let h = match stat {
            Statistic::Matching => hp.response(f),
            Statistic::Awz => Complex64::new(1.0, 0.0),
        };
        *gm = e * veh.seat_response(theta) * wk.response(f) * h * h;
    }
    let fwd = crate::plans::forward(n);
    let inv = crate::plans::inverse(n);
    // Two real records per complex FFT (the chain is real: its transfer
    // function is Hermitian), window samples of the responses back.
    let respond = |a: &[f64], b: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut buf = vec![Complex64::new(0.0, 0.0); n];
        for (j, (x, y)) in a.iter().zip(b).enumerate() {
            buf[lead + j] = Complex64::new(*x, *y);
        }
        fwd.process(&mut buf);
        buf[0] = Complex64::new(0.0, 0.0);
        for m in 1..=n / 2 {
            buf[m] *= g[m];
            if n - m != m {
                buf[n - m] *= g[m].conj();
            }
        }
        inv.process(&mut buf);
        let s = 1.0 / n as f64;
        (
            buf[lead..].iter().map(|z| z.re * s).collect(),
            buf[lead..].iter().map(|z| z.im * s).collect(),
        )
    };
    let relief: Vec<f64> = (0..n_w)
        .map(|j| drive.crossing.height_m(j as f64 * dx))
        .collect();
    let (d, _) = respond(&relief, &vec![0.0; n_w]);
    let mean = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / n_w as f64;
    // each run's surface from the level of its first sample
    let from_start = |h: Vec<f64>| -> Vec<f64> {
        let h0 = h[0];
        h.into_iter().map(|v| v - h0).collect()
    };
    let dd = mean(&d, &d);
    let mut out = Vec::with_capacity(runs);
    for pair in 0..runs.div_ceil(2) as u64 {
        let (a, b) = random_profile_pair(
            &spec,
            &mut Stream::new(seed, 2 * pair),
            &mut Stream::new(seed, 2 * pair + 1),
        );
        let (a, b) = (from_start(a.heights_m), from_start(b.heights_m));
        let (ra, rb) = respond(&a, &b);
        for r in [ra, rb].iter().take(runs - 2 * pair as usize) {
            out.push([mean(r, r), mean(r, &d), dd]);
        }
    }
    Ok(PassMoments { runs: out })
}

/// Summed normal log likelihood of the measured a_wz at `k`.
pub fn log_likelihood(obs: &[(f64, &PassMoments)], k: f64) -> f64 {
    obs.iter().map(|(a, m)| ll_term(*a, m, k)).sum()
}

/// One pass's term of [`log_likelihood`].
fn ll_term(a: f64, m: &PassMoments, k: f64) -> f64 {
    let (mu, sd) = m.mean_sd(k);
    let sd = sd.max(1e-3 * mu).max(1e-9);
    -sd.ln() - 0.5 * ((a - mu) / sd).powi(2)
}

/// Lowest and highest k searched.
pub const K_RANGE: (f64, f64) = (0.0, 12.0);

/// Points of [`best_k`]'s grid (0.1 apart over [`K_RANGE`]).
fn grid_points() -> impl Iterator<Item = f64> {
    let (lo, hi) = K_RANGE;
    let steps = ((hi - lo) / 0.1).round() as usize;
    (0..=steps).map(move |i| lo + i as f64 * 0.1)
}

/// Maximum-likelihood k of `obs`: a 0.1 grid, then golden section.
pub fn best_k(obs: &[(f64, &PassMoments)]) -> f64 {
    let grid: Vec<f64> = grid_points().map(|k| log_likelihood(obs, k)).collect();
    refine_k(obs, &grid)
}

/// [`best_k`] given the log likelihood at each grid point.
fn refine_k(obs: &[(f64, &PassMoments)], grid_ll: &[f64]) -> f64 {
    let (lo, hi) = K_RANGE;
    let best = grid_points()
        .zip(grid_ll.iter().copied())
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

/// [`best_k`] of the resample `idx` of `obs`, with each pass's term at
/// every grid point given (`terms[pass][point]`): a resample's grid sums
/// them in its own order, as [`log_likelihood`] would, and only the golden
/// section evaluates anew.
fn best_k_resample(obs: &[(f64, &PassMoments)], terms: &[Vec<f64>], idx: &[usize]) -> f64 {
    let sample: Vec<(f64, &PassMoments)> = idx.iter().map(|&i| obs[i]).collect();
    let grid: Vec<f64> = (0..terms.first().map_or(0, Vec::len))
        .map(|g| idx.iter().map(|&i| terms[i][g]).sum())
        .collect();
    refine_k(&sample, &grid)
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
    // every resample's grid is the same 121 points: each pass's terms there
    // once, not once per resample
    let terms: Vec<Vec<f64>> = obs
        .iter()
        .map(|(a, m)| grid_points().map(|k| ll_term(*a, m, k)).collect())
        .collect();
    let ci95 = crate::stats::bootstrap_ci95(obs.len(), boot, &mut Stream::new(seed, 0), k, |idx| {
        best_k_resample(obs, &terms, idx)
    });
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

    #[test]
    fn a_resample_from_the_kept_grid_terms_is_its_own_best_k() {
        // passes of made-up moments around k 5–7; each resample's k from
        // the kept terms against best_k on the resample itself, to the bit
        let mut rng = Stream::new(11, 0);
        let moments: Vec<PassMoments> = (0..9)
            .map(|p| PassMoments {
                runs: (0..12)
                    .map(|_| {
                        let rr = 1e-4 * (1.0 + rng.uniform());
                        [rr, 1e-5 * (rng.uniform() - 0.5), 1e-6 * (1 + p) as f64]
                    })
                    .collect(),
            })
            .collect();
        let obs: Vec<(f64, &PassMoments)> = moments
            .iter()
            .enumerate()
            .map(|(i, m)| (0.4 + 0.1 * i as f64, m))
            .collect();
        let terms: Vec<Vec<f64>> = obs
            .iter()
            .map(|(a, m)| grid_points().map(|k| ll_term(*a, m, k)).collect())
            .collect();
        for _ in 0..20 {
            let idx: Vec<usize> = (0..obs.len())
                .map(|_| (rng.uniform() * obs.len() as f64) as usize % obs.len())
                .collect();
            let sample: Vec<(f64, &PassMoments)> = idx.iter().map(|&i| obs[i]).collect();
            assert_eq!(
                best_k_resample(&obs, &terms, &idx),
                best_k(&sample),
                "{idx:?}"
            );
        }
    }
    use crate::road::profile::ProfileSpec;

    #[test]
    fn moments_match_a_time_domain_run_off_a_level_approach() {
        for (v_kmh, tracks, groove_m) in [(30.0, 2, 0.03), (50.0, 1, 0.025)] {
            let mut c = Crossing::paper(tracks);
            c.groove_depth_m = groove_m;
            let v = v_kmh / 3.6;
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
            // Independent: the term-by-term cosine sum of the same phases
            // over the window plus the grooves, behind 6 s of level road
            // at the surface's starting level, driven in the time domain
            // from rest; the statistic over the window at k = 6.4.
            let k = 6.4;
            let dx = v / 1000.0;
            let spec = ProfileSpec::new(k, c.window_m(), dx).unwrap();
            let n = spec.samples;
            let lead = 6000;
            for (run, a_fast) in m.awz_at(k).enumerate() {
                let ph = crate::road::profile::random_phases(
                    &mut Stream::new(9, run as u64),
                    spec.harmonics(),
                );
                let h0 = crate::road::profile::eq6_at(&spec, &ph, 0.0);
                let mut road = vec![0.0; lead];
                road.extend((0..n).map(|j| {
                    let x = j as f64 * dx;
                    crate::road::profile::eq6_at(&spec, &ph, x) - h0 + c.height_m(x)
                }));
                let seat = crate::vehicle::simulate(&p, &road, 1e-3)
                    .unwrap()
                    .seat_acc_mps2;
                let slow = measured_stat(&seat, 1000.0, lead..lead + n).unwrap();
                assert!(
                    (a_fast / slow - 1.0).abs() < 2e-3,
                    "{v_kmh} km/h run {run}: {a_fast} vs {slow}"
                );
            }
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
