//! Vehicle fit: the quarter car's free parameters from bump passes, by
//! least squares on the measured seat and floor accelerations in the time
//! domain.
//!
//! Main types: [`BumpPass`] (one measured pass over an arc bump, its record
//! segment and window start on the logger clock), [`Param`] (a parameter of
//! [`QuarterCarParams`] that may be set free), [`FitConfig`] and
//! [`VehicleFit`] (estimates, 95 % intervals, correlations, residual figures).
//!
//! The model sees the bump as the road under a point-contact tire, driven at
//! the pass speed from the window start shifted by a per-pass nuisance time
//! `δ` (the passes stage's alignment refined here). Measured and simulated
//! signals are both reduced by their mean over the segment (the identical
//! high-pass on both sides). The optimiser is the `levenberg-marquardt`
//! crate (MINPACK's LM on nalgebra 0.34, diagonal scaling) with a
//! forward-difference Jacobian, working in `ln(parameter)` for the vehicle and seconds for the shifts.
//! Covariance = s²(JᵀJ)⁻¹, inflated by the residuals' integrated
//! autocorrelation time (1000 Hz samples of a smooth signal are not
//! independent), read in log space, so intervals are `exp(θ ± 1.96σ)`.

use super::arrow_lm::{self, ArrowJacobian, Minimum, Settings};
use crate::comfort::{Sos, Weighting};
use crate::road::geometry::Bump;
use crate::vehicle::extended::{Extension, ModelSpec};
use crate::vehicle::{Discrete, QuarterCarParams};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, VecStorage, U1};
use serde::{Deserialize, Serialize};

/// A parameter of the quarter car that the fit may set free.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Param {
    /// Seat stiffness K_se.
    Kse,
    /// Seat damping c_se.
    Cse,
    /// Suspension stiffness K1.
    K1,
    /// Suspension damping c1.
    C1,
    /// Tire stiffness K2.
    K2,
    /// Seat + driver mass M_se.
    Mse,
    /// Sprung mass M1.
    M1,
    /// Unsprung mass M2.
    M2,
}

/// All parameters, in the order of the report.
pub const ALL_PARAMS: [Param; 8] = [
    Param::Kse,
    Param::Cse,
    Param::K1,
    Param::C1,
    Param::K2,
    Param::Mse,
    Param::M1,
    Param::M2,
];

/// The default free set: Kse, cse, K1, c1, K2 (issue #7) and the wheel
/// mass M2 (issue #23). The quarter body M1 is the scale: with road height
/// in and accelerations out, every mass, spring and damper scaled by one
/// factor gives the same outputs, so M1 stays fixed and M2 is fitted as
/// its ratio to it. M_se (seat and driver) is left at the capture's driver
/// mass: on synthesized days with other masses the bump passes could not
/// separate it from cse, K1 and c1 (docs/calibrate.md); `--free` can free it.
pub const DEFAULT_FREE: [Param; 6] = [
    Param::Kse,
    Param::Cse,
    Param::K1,
    Param::C1,
    Param::K2,
    Param::M2,
];

impl Param {
    /// The paper's name (`Kse`, `cse`, `K1`, `c1`, `K2`, `Mse`, `M1`, `M2`).
    pub fn name(self) -> &'static str {
        match self {
            Param::Kse => "Kse",
            Param::Cse => "cse",
            Param::K1 => "K1",
            Param::C1 => "c1",
            Param::K2 => "K2",
            Param::Mse => "Mse",
            Param::M1 => "M1",
            Param::M2 => "M2",
        }
    }

    /// Is it a mass?
    pub fn is_mass(self) -> bool {
        matches!(self, Param::Mse | Param::M1 | Param::M2)
    }

    /// Parse a paper name (case-insensitive).
    pub fn by_name(s: &str) -> Option<Param> {
        ALL_PARAMS
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s.trim()))
    }

    /// Its value in `p`.
    pub fn get(self, p: &QuarterCarParams) -> f64 {
        match self {
            Param::Kse => p.k_se_n_per_m,
            Param::Cse => p.c_se_ns_per_m,
            Param::K1 => p.k1_n_per_m,
            Param::C1 => p.c1_ns_per_m,
            Param::K2 => p.k2_n_per_m,
            Param::Mse => p.m_se_kg,
            Param::M1 => p.m1_kg,
            Param::M2 => p.m2_kg,
        }
    }

    /// Set its value in `p`.
    pub fn set(self, p: &mut QuarterCarParams, v: f64) {
        let slot = match self {
            Param::Kse => &mut p.k_se_n_per_m,
            Param::Cse => &mut p.c_se_ns_per_m,
            Param::K1 => &mut p.k1_n_per_m,
            Param::C1 => &mut p.c1_ns_per_m,
            Param::K2 => &mut p.k2_n_per_m,
            Param::Mse => &mut p.m_se_kg,
            Param::M1 => &mut p.m1_kg,
            Param::M2 => &mut p.m2_kg,
        };
        *slot = v;
    }
}

/// One measured pass over an arc bump.
#[derive(Clone, Debug, PartialEq)]
pub struct BumpPass {
    /// A label (place id and window start).
    pub label: String,
    /// The bump's geometry (from the catalogue).
    pub bump: Bump,
    /// Pass speed, m/s.
    pub speed_mps: f64,
    /// Window start (front wheel entering the window), logger clock, s.
    pub t_start_s: f64,
    /// Logger time of the first sample of the segment, s.
    pub t0_s: f64,
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// Seat acceleration, m/s², gravity removed.
    pub seat_mps2: Vec<f64>,
    /// Floor acceleration, m/s², gravity removed.
    pub floor_mps2: Vec<f64>,
    /// The lane it drove (the bump and the direction): passes of one lane
    /// drive over the same road around the bump, at whatever speed.
    pub lane: String,
}

/// Seconds of record kept before the window start (Wk settling lead).
pub const SEGMENT_PRE_S: f64 = 3.0;
/// Seconds of record kept after the window end (the response dies out).
pub const SEGMENT_POST_S: f64 = 0.8;
/// Seconds before the window start where the least-squares residuals begin.
const FIT_PRE_S: f64 = 0.3;

impl BumpPass {
    /// Window length along the road, m.
    pub fn window_m(&self) -> f64 {
        self.bump.window_m()
    }

    /// Window duration, s.
    pub fn window_s(&self) -> f64 {
        self.window_m() / self.speed_mps
    }

    /// Road height under the tire at every sample, the window starting at
    /// `t_start_s + shift_s`.
    fn road(&self, shift_s: f64) -> Vec<f64> {
        let t_w = self.t_start_s + shift_s;
        (0..self.seat_mps2.len())
            .map(|i| {
                let t = self.t0_s + i as f64 / self.fs_hz;
                self.bump.height_at_m(self.speed_mps * (t - t_w))
            })
            .collect()
    }

    /// Sample range of the least-squares residuals.
    fn fit_range(&self) -> std::ops::Range<usize> {
        let n = self.seat_mps2.len();
        let a = ((self.t_start_s - FIT_PRE_S - self.t0_s) * self.fs_hz).max(0.0) as usize;
        let b = ((self.t_start_s + self.window_s() + SEGMENT_POST_S - self.t0_s) * self.fs_hz)
            .max(0.0) as usize;
        a.min(n)..b.min(n)
    }

    /// Sample range of the a_wz window with `shift_s`.
    fn window_range(&self, shift_s: f64) -> std::ops::Range<usize> {
        let n = self.seat_mps2.len();
        let t_w = self.t_start_s + shift_s - self.t0_s;
        let a = (t_w * self.fs_hz).round().max(0.0) as usize;
        let b = ((t_w + self.window_s()) * self.fs_hz).round().max(0.0) as usize;
        a.min(n)..b.min(n)
    }
}

/// How to fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitConfig {
    /// The parameters set free; the others stay at `start`.
    pub free: Vec<Param>,
    /// The starting point (fixed parameters keep these values).
    pub start: QuarterCarParams,
    /// Largest |shift| searched per pass, s.
    pub max_shift_s: f64,
    /// Largest number of LM iterations.
    pub max_iter: usize,
    /// The extension of the base model simulated (its parameters fixed).
    pub extension: Extension,
    /// When set and M_se is not free: M_se held at this share of the
    /// quarter car's mass M1 + M2, not at the start's kg. A capture that
    /// gives the driver's mass and the car's curb weight gives M_se and
    /// M1 + M2 in kg, so their ratio, which the accelerations do depend
    /// on, is known whatever the fitted wheel mass (issue #23).
    pub seat_share: Option<f64>,
    /// Road realisations per lane for the road's share of the covariance
    /// ([`road_covariance`]); 0 leaves it out.
    pub road_draws: usize,
    /// Seed of those realisations.
    pub road_seed: u64,
    /// Per pass, the shift to start from (a refit's, from the fit before
    /// it); empty: each pass's grid search.
    pub start_shifts_s: Vec<f64>,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            free: DEFAULT_FREE.to_vec(),
            start: QuarterCarParams::default(),
            max_shift_s: 0.15,
            max_iter: 60,
            extension: Extension::None,
            seat_share: None,
            road_draws: ROAD_DRAWS,
            road_seed: 2021,
            start_shifts_s: Vec::new(),
        }
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamEstimate {
    /// Estimate (SI units).
    pub value: f64,
    /// 95 % interval (fixed parameters: `[value, value]`).
    pub ci95: [f64; 2],
    /// Was it free in the fit?
    pub free: bool,
}

/// What the vehicle fit found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleFit {
    /// The fitted vehicle.
    pub params: QuarterCarParams,
    /// Per parameter name: estimate and interval.
    pub estimates: Vec<(String, ParamEstimate)>,
    /// Names of the free parameters, in the order of `correlation`.
    pub free_names: Vec<String>,
    /// Correlation matrix of the free log-parameters (shifts marginalised).
    pub correlation: Vec<Vec<f64>>,
    /// Pairs the data cannot separate (|corr| > 0.95).
    pub unseparable: Vec<[String; 2]>,
    /// Per fitted pass: its refined shift, s.
    pub shifts_s: Vec<f64>,
    /// Residual evaluations LM used.
    pub iterations: usize,
    /// Did LM meet its tolerance?
    pub converged: bool,
    /// Residual SD, m/s².
    pub residual_sd_mps2: f64,
    /// Integrated autocorrelation time of the residuals (samples), the
    /// covariance's inflation factor.
    pub autocorr_samples: f64,
    /// Sum of squared residuals at the optimum, (m/s²)².
    #[serde(default)]
    pub ssr: f64,
    /// Per free parameter (in `free_names`' order): the residual noise's
    /// share of its variance, the rest being the road's around the bumps
    /// (1 without it). A profile's Δχ² sees only the noise.
    #[serde(default)]
    pub noise_share: Vec<f64>,
}

/// a_wz measured and predicted and residual energies of a set of passes.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Validation {
    /// Per pass: measured a_wz, m/s² (`_mps2`).
    #[serde(rename = "awz_measured")]
    pub awz_measured_mps2: Vec<f64>,
    /// Per pass: predicted a_wz, m/s² (`_mps2`).
    #[serde(rename = "awz_predicted")]
    pub awz_predicted_mps2: Vec<f64>,
    /// R² of a_wz, predicted vs measured.
    pub r2_awz: f64,
    /// NRMSE of the seat signal: √(Σr²/Σy²) over the fit segments.
    pub nrmse_seat: f64,
    /// NRMSE of the floor signal.
    pub nrmse_floor: f64,
}

/// What can go wrong fitting the vehicle.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    /// No usable pass.
    #[error("no usable bump pass to fit the vehicle on")]
    NoPasses,
    /// Not enough data for the parameters.
    #[error("{residuals} residuals cannot fit {params} parameters")]
    TooFew {
        /// Residuals available.
        residuals: usize,
        /// Parameters to fit.
        params: usize,
    },
    /// Bad starting parameters.
    #[error("starting vehicle parameters are not finite and positive")]
    BadStart,
}

fn demean(x: &mut [f64]) {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter_mut().for_each(|v| *v -= m);
}

/// The vehicle a fit simulates: the base model's exact recursion, or the
/// base model with an extension (its own route, [`ModelSpec::simulate`]).
struct Runner {
    d: Discrete,
    model: Option<ModelSpec>,
}

impl Runner {
    fn new(params: &QuarterCarParams, ext: &Extension, fs_hz: f64) -> Option<Runner> {
        let d = Discrete::new(params, 1.0 / fs_hz).ok()?;
        let model = (*ext != Extension::None).then(|| ModelSpec {
            vehicle: params.clone(),
            extension: ext.clone(),
        });
        Some(Runner { d, model })
    }
}

/// Seat and floor simulated over a pass's segment.
fn simulate_pass(d: &Runner, pass: &BumpPass, shift_s: f64) -> (Vec<f64>, Vec<f64>) {
    run_road(d, pass, &pass.road(shift_s))
}

/// Seat and floor driven by `road` (a height per sample of the pass).
fn run_road(d: &Runner, pass: &BumpPass, road: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let out = match &d.model {
        None => d.d.run_accelerations(road),
        Some(m) => match m.simulate(road, 1.0 / pass.fs_hz, pass.speed_mps) {
            Ok(o) => [o.seat_acc_mps2, o.floor_acc_mps2],
            Err(_) => d.d.run_accelerations(road),
        },
    };
    let [seat, floor] = out;
    (seat, floor)
}

/// Road realisations per lane in [`FitConfig::default`].
pub const ROAD_DRAWS: usize = 48;

/// The covariance the road around the bumps adds to the fitted
/// parameters (log-parameters and shifts), by `draws` class-A roads per
/// lane. Passes over one lane drive over one road, the same at every
/// speed, so its response does not average out over the passes as the
/// residual noise of the fit's own covariance does: on a day whose bumps
/// lie in rough road the wheel mass came out 6.5 % off with a ±4.8 %
/// interval, and 0.2 % off on the same day with the road made smooth.
/// Linearised: a response `d` to a road moves the optimum by `A⁻¹Jᵀd`
/// (`A = JᵀJ`); the covariance is its mean square over the draws.
fn road_covariance(
    prob: &Problem,
    x: &[f64],
    j: &FitJacobian,
    a_inv: &DMatrix<f64>,
    draws: usize,
    seed: u64,
) -> Option<DMatrix<f64>> {
    use crate::rng::Stream;
    use crate::road::geometry::BUMP_ROAD_K;
    use crate::road::profile::{random_profile, ProfileSpec};
    let nf = prob.free.len();
    let d = prob.discrete(&x[..nf])?;
    let passes = prob.passes;
    let mut lanes: Vec<&str> = passes.iter().map(|p| p.lane.as_str()).collect();
    lanes.sort_unstable();
    lanes.dedup();
    // the stretch of road any pass sees, from its window start, m
    let reach = |p: &BumpPass, i: usize, s: usize| {
        p.speed_mps * (p.t0_s + s as f64 / p.fs_hz - p.t_start_s - x[nf + i])
    };
    let (lo, hi) = passes
        .iter()
        .enumerate()
        .fold((0.0f64, 0.0f64), |(lo, hi), (i, p)| {
            let n = p.seat_mps2.len().saturating_sub(1);
            (lo.min(reach(p, i, 0)), hi.max(reach(p, i, n)))
        });
    let dx_m = 0.02;
    let spec = ProfileSpec::new(BUMP_ROAD_K, hi - lo + 2.0 * dx_m, dx_m).ok()?;
    // each draw apart, in parallel, summed in draw order below
    let draw_moved = |draw: usize| -> Option<DMatrix<f64>> {
        let roads: Vec<Vec<f64>> = (0..lanes.len())
            .map(|l| {
                let stream = &mut Stream::new(seed, (draw * lanes.len() + l) as u64);
                random_profile(&spec, stream).heights_m
            })
            .collect();
        let mut response = Vec::with_capacity(passes.len());
        for (i, p) in passes.iter().enumerate() {
            let h = &roads[lanes.binary_search(&p.lane.as_str()).ok()?];
            let mut road: Vec<f64> = (0..p.seat_mps2.len())
                .map(|s| {
                    let u = (reach(p, i, s) - lo) / dx_m;
                    let k = (u.floor().max(0.0) as usize).min(h.len() - 2);
                    let w = (u - k as f64).clamp(0.0, 1.0);
                    (1.0 - w) * h[k] + w * h[k + 1]
                })
                .collect();
            // the car at rest on the road where the segment starts
            let z0 = road[0];
            road.iter_mut().for_each(|z| *z -= z0);
            let (seat, floor) = run_road(&d, p, &road);
            let r = p.fit_range();
            let mut block = Vec::with_capacity(2 * r.len());
            for sig in [&seat, &floor] {
                push_demeaned(&mut block, r.clone().map(|k| sig[k]));
            }
            response.push(block);
        }
        let moved = a_inv * j.jt_mul(&response)?;
        Some(&moved * moved.transpose())
    };
    use rayon::prelude::*;
    let each: Vec<DMatrix<f64>> = (0..draws)
        .into_par_iter()
        .map(draw_moved)
        .collect::<Option<_>>()?;
    let mut sum = DMatrix::zeros(x.len(), x.len());
    for m in &each {
        sum += m;
    }
    Some(sum / draws.max(1) as f64)
}

/// Residuals (measured − simulated, both demeaned over the fit range), seat
/// then floor, appended to `out`.
fn pass_residuals(d: &Runner, pass: &BumpPass, shift_s: f64, out: &mut Vec<f64>) {
    let r = pass.fit_range();
    let (s, f) = simulate_pass(d, pass, shift_s);
    for (meas, sim) in [(&pass.seat_mps2, &s), (&pass.floor_mps2, &f)] {
        push_demeaned(out, r.clone().map(|i| meas[i] - sim[i]));
    }
}

/// `values` appended to `out` less their mean: the residuals' high-pass.
fn push_demeaned(out: &mut Vec<f64>, values: impl Iterator<Item = f64>) {
    let mut x: Vec<f64> = values.collect();
    demean(&mut x);
    out.extend(x);
}

struct Problem<'a> {
    passes: &'a [BumpPass],
    free: &'a [Param],
    base: QuarterCarParams,
    fs_hz: f64,
    ext: &'a Extension,
    seat_share: Option<f64>,
}

impl Problem<'_> {
    fn params_of(&self, theta: &[f64]) -> QuarterCarParams {
        let mut p = self.base.clone();
        for (k, v) in self.free.iter().zip(theta) {
            k.set(&mut p, v.exp());
        }
        if let Some(share) = self.seat_share.filter(|_| !self.free.contains(&Param::Mse)) {
            p.m_se_kg = share * (p.m1_kg + p.m2_kg);
        }
        p
    }

    fn discrete(&self, theta: &[f64]) -> Option<Runner> {
        Runner::new(&self.params_of(theta), self.ext, self.fs_hz)
    }

    /// Each pass's residuals with the car `d` at the shift `shift_s(i)`,
    /// in parallel (the extended models' RK4 route is slow), in pass
    /// order, so the result does not depend on the thread count.
    fn pass_blocks(&self, d: &Runner, shift_s: impl Fn(usize) -> f64 + Sync) -> Vec<Vec<f64>> {
        use rayon::prelude::*;
        self.passes
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let mut r = Vec::new();
                pass_residuals(d, p, shift_s(i), &mut r);
                r
            })
            .collect()
    }

    /// Residuals of every pass, one block per pass.
    fn residuals(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
        let nf = self.free.len();
        let d = self.discrete(&x[..nf])?;
        Some(self.pass_blocks(&d, |i| x[nf + i]))
    }

    /// Forward-difference Jacobian at `x` where the residuals are `r0`; a
    /// shift only moves its own pass.
    fn jacobian(&self, x: &[f64], r0: &[Vec<f64>]) -> Option<ArrowJacobian> {
        let nf = self.free.len();
        let h = 1e-5;
        let difference = |moved: &[f64], base: &[f64]| -> Vec<f64> {
            moved.iter().zip(base).map(|(a, b)| (a - b) / h).collect()
        };
        let mut shared: Vec<Vec<Vec<f64>>> = r0.iter().map(|_| Vec::with_capacity(nf)).collect();
        for c in 0..nf {
            let mut xp = x.to_vec();
            xp[c] += h;
            let rp = self.residuals(&xp)?;
            for ((cols, moved), base) in shared.iter_mut().zip(&rp).zip(r0) {
                cols.push(difference(moved, base));
            }
        }
        let d = self.discrete(&x[..nf])?;
        let shifted = self.pass_blocks(&d, |i| x[nf + i] + h);
        let own = shifted
            .iter()
            .zip(r0)
            .map(|(moved, base)| difference(moved, base))
            .collect();
        Some(ArrowJacobian { shared, own })
    }
}

fn ssr(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Grid step of the shift search, s.
const SHIFT_STEP_S: f64 = 0.002;
/// The coarse search's step, in grid steps: 10 ms, against the 90 ms
/// period of the wheel hop (the shortest in a bump's response), so the
/// coarse best lies in the valley of the fine one.
const SHIFT_COARSE: i64 = 5;

/// Best shift of one pass on the 2 ms grid within ±`max_s` with vehicle
/// `d`: the 10 ms points first, then the 2 ms points about the best of
/// them. 41 simulations of the pass where [`grid_shift_full`], the
/// reference it is tested against, takes 151.
fn grid_shift(d: &Runner, pass: &BumpPass, max_s: f64) -> f64 {
    let steps = (max_s / SHIFT_STEP_S).ceil() as i64;
    let coarse = (-steps..=steps)
        .filter(|k| k % SHIFT_COARSE == 0 || k.abs() == steps)
        .collect::<Vec<i64>>();
    let k0 = best_shift(d, pass, coarse);
    let fine = (k0 - SHIFT_COARSE + 1).max(-steps)..=(k0 + SHIFT_COARSE - 1).min(steps);
    best_shift(d, pass, fine) as f64 * SHIFT_STEP_S
}

/// [`grid_shift`] over every point of the grid.
#[cfg(test)]
fn grid_shift_full(d: &Runner, pass: &BumpPass, max_s: f64) -> f64 {
    let steps = (max_s / SHIFT_STEP_S).ceil() as i64;
    best_shift(d, pass, -steps..=steps) as f64 * SHIFT_STEP_S
}

/// The grid index of the least SSR among `ks` (the first of equals).
fn best_shift(d: &Runner, pass: &BumpPass, ks: impl IntoIterator<Item = i64>) -> i64 {
    let mut best = (f64::INFINITY, 0);
    for k in ks {
        let mut r = Vec::new();
        pass_residuals(d, pass, k as f64 * SHIFT_STEP_S, &mut r);
        let e = ssr(&r);
        if e < best.0 {
            best = (e, k);
        }
    }
    best.1
}

/// The most fitted passes the dense solver takes; more go to the
/// blockwise one. A dense QR of the Jacobian costs rows × (6 + passes)²,
/// so it grows with the cube of the drive: a 4-hour day's 72 passes made
/// it two thirds of the survey's time, where at the 12 of the bundled
/// 35-minute day it is a small share. Up to the bound the fits are the
/// ones every test and the diagnosis matrix were measured on, bit for bit.
/// The two agree on a fit the passes determine (tested); on one they do
/// not (a day whose bumps the model cannot follow, a spring run off
/// towards zero), two optimisers stop at different places.
pub const DENSE_MAX_PASSES: usize = 24;

/// The Jacobian at the optimum, as the solver that found it holds it.
enum FitJacobian {
    Dense(DMatrix<f64>),
    Blocks(ArrowJacobian),
}

impl FitJacobian {
    fn jtj(&self) -> DMatrix<f64> {
        match self {
            FitJacobian::Dense(j) => j.transpose() * j,
            FitJacobian::Blocks(b) => b.jtj(),
        }
    }

    /// Jᵀd for `d` in per-pass blocks; `None` when its rows are not the
    /// Jacobian's.
    fn jt_mul(&self, d: &[Vec<f64>]) -> Option<DVector<f64>> {
        match self {
            FitJacobian::Dense(j) => {
                let flat = d.concat();
                (flat.len() == j.nrows()).then(|| j.transpose() * DVector::from_vec(flat))
            }
            FitJacobian::Blocks(b) => {
                let fits =
                    d.len() == b.own.len() && d.iter().zip(&b.own).all(|(a, o)| a.len() == o.len());
                fits.then(|| b.jt_mul(d))
            }
        }
    }
}

/// What the least squares found: parameters, residuals (flat, pass by
/// pass), Jacobian, residual evaluations, whether it converged.
struct Solved {
    x: Vec<f64>,
    r: Vec<f64>,
    j: FitJacobian,
    evaluations: usize,
    converged: bool,
}

/// The least squares of `prob` from `x0`: dense up to
/// [`DENSE_MAX_PASSES`] passes, blockwise above.
fn solve(prob: &Problem, x0: Vec<f64>, max_iter: usize) -> Option<Solved> {
    if prob.passes.len() <= DENSE_MAX_PASSES {
        let (x, j, r, evaluations, converged) = levenberg_marquardt_dense(prob, x0, max_iter)?;
        return Some(Solved {
            x,
            r,
            j: FitJacobian::Dense(j),
            evaluations,
            converged,
        });
    }
    let Minimum {
        x,
        residuals,
        jacobian,
        evaluations,
        converged,
    } = levenberg_marquardt(prob, x0, max_iter)?;
    Some(Solved {
        x,
        r: residuals.concat(),
        j: FitJacobian::Blocks(jacobian),
        evaluations,
        converged,
    })
}

/// Levenberg–Marquardt on `prob` from `x0` ([`arrow_lm`]: the shifts'
/// columns solved pass by pass), at most `max_iter` × (parameters + 1)
/// residual evaluations, as MINPACK counts its patience.
fn levenberg_marquardt(prob: &Problem, x0: Vec<f64>, max_iter: usize) -> Option<Minimum> {
    let settings = Settings {
        max_evaluations: max_iter.max(1) * (x0.len() + 1),
        ftol: 1e-12,
        xtol: 1e-10,
        // a factor e on a parameter, 1 s on a shift (±0.15 s searched)
        max_step: 1.0,
    };
    arrow_lm::minimize(
        x0,
        &settings,
        |x| prob.residuals(x),
        |x, r| prob.jacobian(x, r),
    )
}

/// (x, J, r, evaluations, converged) of the dense LM run.
type LmResult = (Vec<f64>, DMatrix<f64>, Vec<f64>, usize, bool);

/// The problem as the `levenberg-marquardt` crate sees it.
struct Target<'a> {
    prob: &'a Problem<'a>,
    x: DVector<f64>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Target<'_> {
    type ResidualStorage = VecStorage<f64, Dyn, U1>;
    type JacobianStorage = VecStorage<f64, Dyn, Dyn>;
    type ParameterStorage = VecStorage<f64, Dyn, U1>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.prob.residuals(self.x.as_slice())?;
        Some(DVector::from_vec(r.concat()))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r = self.prob.residuals(self.x.as_slice())?;
        Some(self.prob.jacobian(self.x.as_slice(), &r)?.to_dense())
    }
}

/// The `levenberg-marquardt` crate (MINPACK's algorithm with diagonal
/// scaling, a dense QR of the whole Jacobian) on `prob` from `x0`; the
/// reference the blockwise solver is tested against.
fn levenberg_marquardt_dense(prob: &Problem, x0: Vec<f64>, max_iter: usize) -> Option<LmResult> {
    let target = Target {
        prob,
        x: DVector::from_vec(x0),
    };
    let lm = LevenbergMarquardt::new()
        .with_patience(max_iter.max(1))
        .with_ftol(1e-12)
        .with_xtol(1e-10);
    let (done, report) = lm.minimize(target);
    let x: Vec<f64> = done.x.iter().copied().collect();
    let r = prob.residuals(&x)?;
    let j = prob.jacobian(&x, &r)?.to_dense();
    let r = r.concat();
    let ok = report.termination.was_successful();
    Some((x, j, r, report.number_of_evaluations, ok))
}

/// Integrated autocorrelation time 1 + 2Σρ_k of `r` (summed while ρ_k > 0.05).
fn autocorr_time(r: &[f64]) -> f64 {
    let n = r.len();
    let c0 = ssr(r) / n.max(1) as f64;
    if c0 <= 0.0 {
        return 1.0;
    }
    let mut tau = 1.0;
    for lag in 1..n.min(2000) {
        let c: f64 = r[..n - lag]
            .iter()
            .zip(&r[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / n as f64;
        let rho = c / c0;
        if rho < 0.05 {
            break;
        }
        tau += 2.0 * rho;
    }
    tau
}

/// Fit the free parameters of `cfg` to `passes`.
///
/// # Errors
/// [`FitError`] when there is no pass, too little data or a bad start.
pub fn fit_vehicle(passes: &[BumpPass], cfg: &FitConfig) -> Result<VehicleFit, FitError> {
    if passes.is_empty() {
        return Err(FitError::NoPasses);
    }
    if !cfg.start.is_valid() {
        return Err(FitError::BadStart);
    }
    let fs = passes[0].fs_hz;
    let prob = Problem {
        passes,
        free: &cfg.free,
        base: cfg.start.clone(),
        fs_hz: fs,
        ext: &cfg.extension,
        seat_share: cfg.seat_share,
    };
    let nf = cfg.free.len();
    let theta0: Vec<f64> = cfg.free.iter().map(|p| p.get(&cfg.start).ln()).collect();
    let d0 = prob.discrete(&theta0).ok_or(FitError::BadStart)?;
    let mut x0 = theta0.clone();
    if cfg.start_shifts_s.len() == passes.len() {
        x0.extend(&cfg.start_shifts_s);
    } else {
        use rayon::prelude::*;
        let start: Vec<f64> = passes
            .par_iter()
            .map(|p| grid_shift(&d0, p, cfg.max_shift_s))
            .collect();
        x0.extend(start);
    }
    let Solved {
        x,
        r,
        j,
        evaluations: iterations,
        converged,
    } = solve(&prob, x0, cfg.max_iter).ok_or(FitError::BadStart)?;
    let n = r.len();
    let np = x.len();
    if n <= np + 1 {
        return Err(FitError::TooFew {
            residuals: n,
            params: np,
        });
    }
    let s2 = ssr(&r) / (n - np) as f64;
    let tau = autocorr_time(&r);
    let jtj = j.jtj();
    let cov = jtj
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(np, np, f64::NAN))
        * (s2 * tau);
    let road = (cfg.road_draws > 0)
        .then(|| {
            let a_inv = jtj.clone().try_inverse()?;
            road_covariance(&prob, &x, &j, &a_inv, cfg.road_draws, cfg.road_seed)
        })
        .flatten();
    if std::env::var_os("CR_DEBUG").is_some() {
        for (i, p) in cfg.free.iter().enumerate() {
            eprintln!(
                "CR {}: model ±{:.2} %, road ±{:.2} %",
                p.name(),
                196.0 * cov[(i, i)].sqrt(),
                road.as_ref()
                    .map_or(f64::NAN, |c| 196.0 * c[(i, i)].max(0.0).sqrt())
            );
        }
    }
    let noise_share: Vec<f64> = (0..nf)
        .map(|i| {
            let road_var = road.as_ref().map_or(0.0, |rc| rc[(i, i)].max(0.0));
            cov[(i, i)] / (cov[(i, i)] + road_var)
        })
        .collect();
    let cov = match road {
        Some(rc) => cov + rc,
        None => cov,
    };
    let mut fit = summarise(&prob, &x, &cov, nf, iterations, converged, s2.sqrt(), tau);
    fit.ssr = ssr(&r);
    fit.noise_share = noise_share;
    Ok(fit)
}

/// Profile likelihood of `param` about `fit`: for each factor, `param`
/// fixed at factor × its estimate and the other free parameters (and the
/// shifts) refitted; returns `(factor, Δχ²)` with `Δχ² = ΔSSR / (s²·τ)`
/// (s² and τ of `fit`, as its covariance uses them). Δχ² < 3.84 lies
/// inside a 95 % profile interval. Factors whose refit fails are left out.
/// It is the residual noise's alone: beside the road's share of the
/// covariance, scale it by [`VehicleFit::noise_share`].
pub fn profile(
    passes: &[BumpPass],
    cfg: &FitConfig,
    fit: &VehicleFit,
    param: Param,
    factors: &[f64],
) -> Vec<(f64, f64)> {
    let n: usize = passes.iter().map(|p| 2 * p.fit_range().len()).sum();
    let np = cfg.free.len() + passes.len();
    let s2 = fit.ssr / n.saturating_sub(np).max(1) as f64;
    let scale = s2 * fit.autocorr_samples;
    use rayon::prelude::*;
    factors
        .par_iter()
        .filter_map(|&f| {
            let mut c = cfg.clone();
            c.free.retain(|p| *p != param);
            c.start = fit.params.clone();
            // a refit from the fit's own shifts; its SSR is all it gives
            c.start_shifts_s = fit.shifts_s.clone();
            c.road_draws = 0;
            param.set(&mut c.start, f * param.get(&fit.params));
            let r = fit_vehicle(passes, &c).ok()?;
            (scale > 0.0).then(|| (f, (r.ssr - fit.ssr) / scale))
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    prob: &Problem,
    x: &[f64],
    cov: &DMatrix<f64>,
    nf: usize,
    iterations: usize,
    converged: bool,
    sd_mps2: f64,
    tau_samples: f64,
) -> VehicleFit {
    let params = prob.params_of(&x[..nf]);
    let estimates = ALL_PARAMS
        .iter()
        .map(|p| {
            let v = p.get(&params);
            let est = match prob.free.iter().position(|f| f == p) {
                Some(i) => {
                    let s = cov[(i, i)].max(0.0).sqrt();
                    ParamEstimate {
                        value: v,
                        ci95: [(x[i] - 1.96 * s).exp(), (x[i] + 1.96 * s).exp()],
                        free: true,
                    }
                }
                None => ParamEstimate {
                    value: v,
                    ci95: [v, v],
                    free: false,
                },
            };
            (p.name().to_string(), est)
        })
        .collect();
    let corr: Vec<Vec<f64>> = (0..nf)
        .map(|a| {
            (0..nf)
                .map(|b| cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt())
                .collect()
        })
        .collect();
    let names: Vec<String> = prob.free.iter().map(|p| p.name().to_string()).collect();
    let mut unseparable = Vec::new();
    for a in 0..nf {
        for b in a + 1..nf {
            if corr[a][b].abs() > 0.95 {
                unseparable.push([names[a].clone(), names[b].clone()]);
            }
        }
    }
    VehicleFit {
        params,
        estimates,
        free_names: names,
        correlation: corr,
        unseparable,
        shifts_s: x[nf..].to_vec(),
        iterations,
        converged,
        residual_sd_mps2: sd_mps2,
        autocorr_samples: tau_samples,
        ssr: 0.0,
        noise_share: Vec::new(),
    }
}

/// Best shift of a held-out pass with a fixed vehicle: grid, then a
/// parabola through the three best grid points.
pub fn align_pass(params: &QuarterCarParams, pass: &BumpPass, max_shift_s: f64) -> f64 {
    align_pass_ext(params, &Extension::None, pass, max_shift_s)
}

/// [`align_pass`] with the base model extended by `ext`.
pub fn align_pass_ext(
    params: &QuarterCarParams,
    ext: &Extension,
    pass: &BumpPass,
    max_shift_s: f64,
) -> f64 {
    let Some(d) = Runner::new(params, ext, pass.fs_hz) else {
        return 0.0;
    };
    let s0 = grid_shift(&d, pass, max_shift_s);
    let e = |s: f64| {
        let mut r = Vec::new();
        pass_residuals(&d, pass, s, &mut r);
        ssr(&r)
    };
    let h = 0.002;
    let (a, b, c) = (e(s0 - h), e(s0), e(s0 + h));
    let den = a - 2.0 * b + c;
    if den > 0.0 {
        s0 + 0.5 * h * (a - c) / den
    } else {
        s0
    }
}

fn rms(x: &[f64]) -> f64 {
    (ssr(x) / x.len().max(1) as f64).sqrt()
}

/// Measured and predicted a_wz of a pass (Wk over the whole segment, RMS
/// over the window), plus the mean square `rough_ms_m2ps4` ((m/s²)²) of the
/// road's random part added to the prediction.
pub fn pass_awz(
    params: &QuarterCarParams,
    pass: &BumpPass,
    shift_s: f64,
    rough_ms_m2ps4: f64,
) -> (f64, f64) {
    pass_awz_ext(params, &Extension::None, pass, shift_s, rough_ms_m2ps4)
}

/// [`pass_awz`] with the base model extended by `ext`.
pub fn pass_awz_ext(
    params: &QuarterCarParams,
    ext: &Extension,
    pass: &BumpPass,
    shift_s: f64,
    rough_ms_m2ps4: f64,
) -> (f64, f64) {
    let Some(d) = Runner::new(params, ext, pass.fs_hz) else {
        return (f64::NAN, f64::NAN);
    };
    let Ok(sos) = Sos::try_design(&Weighting::wk(), pass.fs_hz) else {
        return (f64::NAN, f64::NAN);
    };
    let (sim, _) = simulate_pass(&d, pass, shift_s);
    let w = pass.window_range(shift_s);
    let meas = sos.sosfilt_settled(&pass.seat_mps2);
    let pred = sos.sosfilt(&sim);
    let pm = rms(&pred[w.clone()]);
    (rms(&meas[w.clone()]), (pm * pm + rough_ms_m2ps4).sqrt())
}

/// R² of `pred` against `meas` (1 − SSE/SST).
pub fn r_squared(meas: &[f64], pred: &[f64]) -> f64 {
    let m = meas.iter().sum::<f64>() / meas.len().max(1) as f64;
    let sst: f64 = meas.iter().map(|v| (v - m).powi(2)).sum();
    let sse: f64 = meas.iter().zip(pred).map(|(a, b)| (a - b).powi(2)).sum();
    1.0 - sse / sst
}

/// Validate `params` on `passes` with their `shifts_s`; `rough_ms_m2ps4` per
/// pass is the mean square a_wz ((m/s²)²) of the road's random part at that
/// pass.
pub fn validate(
    params: &QuarterCarParams,
    passes: &[BumpPass],
    shifts_s: &[f64],
    rough_ms_m2ps4: &[f64],
) -> Validation {
    validate_ext(params, &Extension::None, passes, shifts_s, rough_ms_m2ps4)
}

/// [`validate`] with the base model extended by `ext`.
pub fn validate_ext(
    params: &QuarterCarParams,
    ext: &Extension,
    passes: &[BumpPass],
    shifts_s: &[f64],
    rough_ms_m2ps4: &[f64],
) -> Validation {
    let mut v = Validation::default();
    let (mut es, mut ys, mut ef, mut yf) = (0.0, 0.0, 0.0, 0.0);
    let fs = passes.first().map_or(1000.0, |p| p.fs_hz);
    let Some(d) = Runner::new(params, ext, fs) else {
        return v;
    };
    for (i, p) in passes.iter().enumerate() {
        let (m, pr) = pass_awz_ext(params, ext, p, shifts_s[i], rough_ms_m2ps4[i]);
        v.awz_measured_mps2.push(m);
        v.awz_predicted_mps2.push(pr);
        let r = p.fit_range();
        let (s, f) = simulate_pass(&d, p, shifts_s[i]);
        for (meas, sim, e, y) in [
            (&p.seat_mps2, &s, &mut es, &mut ys),
            (&p.floor_mps2, &f, &mut ef, &mut yf),
        ] {
            let mut yy: Vec<f64> = r.clone().map(|i| meas[i]).collect();
            let mut ss: Vec<f64> = r.clone().map(|i| sim[i]).collect();
            demean(&mut yy);
            demean(&mut ss);
            *e += yy
                .iter()
                .zip(&ss)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
            *y += ssr(&yy);
        }
    }
    v.r2_awz = r_squared(&v.awz_measured_mps2, &v.awz_predicted_mps2);
    v.nrmse_seat = (es / ys).sqrt();
    v.nrmse_floor = (ef / yf).sqrt();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic(params: &QuarterCarParams, speed_kmh: f64, shift_s: f64) -> BumpPass {
        synthetic_ext(params, &Extension::None, speed_kmh, shift_s)
    }

    fn synthetic_ext(
        params: &QuarterCarParams,
        ext: &Extension,
        speed_kmh: f64,
        shift_s: f64,
    ) -> BumpPass {
        let bump = Bump {
            chord_m: 3.6,
            height_m: 0.075,
            lead_m: 5.0,
        };
        let v = speed_kmh / 3.6;
        let mut p = BumpPass {
            label: format!("{speed_kmh}"),
            bump,
            speed_mps: v,
            t_start_s: 10.0,
            t0_s: 10.0 - SEGMENT_PRE_S,
            fs_hz: 1000.0,
            seat_mps2: Vec::new(),
            floor_mps2: Vec::new(),
            lane: "B1 forward".into(),
        };
        let n = ((SEGMENT_PRE_S + p.window_s() + SEGMENT_POST_S) * 1000.0) as usize;
        p.seat_mps2 = vec![0.0; n];
        let d = Runner::new(params, ext, 1000.0).unwrap();
        let (s, f) = simulate_pass(&d, &p, shift_s);
        p.seat_mps2 = s;
        p.floor_mps2 = f;
        p
    }

    #[test]
    fn noise_free_passes_give_back_the_truth_from_a_perturbed_start() {
        let mut truth = QuarterCarParams::default();
        truth.k1_n_per_m *= 1.2;
        truth.c_se_ns_per_m *= 0.8;
        let passes: Vec<BumpPass> = [20.0, 35.0, 50.0]
            .iter()
            .zip([0.01, -0.02, 0.0])
            .map(|(v, s)| synthetic(&truth, *v, s))
            .collect();
        let fit = fit_vehicle(&passes, &FitConfig::default()).unwrap();
        for p in DEFAULT_FREE {
            let (a, b) = (p.get(&fit.params), p.get(&truth));
            assert!((a / b - 1.0).abs() < 1e-3, "{}: {a} vs {b}", p.name());
        }
        assert!((fit.shifts_s[1] + 0.02).abs() < 1e-4, "{:?}", fit.shifts_s);
        // Noise-free data pin K1 down: 10 % off is far outside the profile.
        let cfg = FitConfig::default();
        let prof = profile(&passes, &cfg, &fit, Param::K1, &[1.1]);
        assert_eq!(prof.len(), 1);
        assert!(prof[0].1 > 100.0, "{prof:?}");
    }

    #[test]
    fn the_blockwise_optimiser_finds_the_dense_reference_optimum() {
        // noisy passes from a car off the start, fitted both ways from
        // the same start: the arrow LM and the crate's dense MINPACK LM
        let mut truth = QuarterCarParams::default();
        truth.k1_n_per_m *= 1.15;
        truth.c1_ns_per_m *= 0.85;
        truth.k_se_n_per_m *= 1.1;
        let passes: Vec<BumpPass> = [15.0, 25.0, 35.0, 45.0, 55.0]
            .iter()
            .zip([0.012, -0.03, 0.004, 0.02, -0.008])
            .enumerate()
            .map(|(i, (v, s))| {
                let mut p = synthetic(&truth, *v, s);
                let mut rng = crate::rng::Stream::new(11, i as u64);
                for x in p.seat_mps2.iter_mut().chain(p.floor_mps2.iter_mut()) {
                    *x += 0.05 * rng.normal();
                }
                p
            })
            .collect();
        let cfg = FitConfig::default();
        let prob = Problem {
            passes: &passes,
            free: &cfg.free,
            base: cfg.start.clone(),
            fs_hz: 1000.0,
            ext: &cfg.extension,
            seat_share: cfg.seat_share,
        };
        let mut x0: Vec<f64> = cfg.free.iter().map(|p| p.get(&cfg.start).ln()).collect();
        x0.extend([0.0; 5]);
        let fast = levenberg_marquardt(&prob, x0.clone(), cfg.max_iter).unwrap();
        let (x_ref, j_ref, r_ref, _, ok_ref) =
            levenberg_marquardt_dense(&prob, x0, cfg.max_iter).unwrap();
        assert!(fast.converged && ok_ref);
        let (ssr_fast, ssr_ref) = (ssr(&fast.residuals.concat()), ssr(&r_ref));
        assert!(
            (ssr_fast / ssr_ref - 1.0).abs() < 1e-9,
            "{ssr_fast} vs {ssr_ref}"
        );
        for (k, (a, b)) in fast.x.iter().zip(&x_ref).enumerate() {
            // log-parameters and shifts (s): well inside the fit's intervals
            assert!((a - b).abs() < 1e-5, "{k}: {a} vs {b}");
        }
        let (jtj_fast, jtj_ref) = (fast.jacobian.jtj(), j_ref.transpose() * &j_ref);
        assert!(
            (jtj_fast - &jtj_ref).abs().max() < 1e-6 * jtj_ref.abs().max(),
            "JᵀJ differs"
        );
    }

    #[test]
    fn the_coarse_to_fine_shift_search_finds_the_full_grids_shift() {
        let truth = QuarterCarParams::default();
        // the search's vehicle a little off the truth, as a fit's start is
        let mut start = truth.clone();
        start.k1_n_per_m *= 1.3;
        start.c_se_ns_per_m *= 0.7;
        let d = Runner::new(&start, &Extension::None, 1000.0).unwrap();
        let mut n = 0;
        for (i, v) in [10.0, 20.0, 30.0, 50.0].into_iter().enumerate() {
            for j in 0..12 {
                let shift = -0.14 + 0.0243 * j as f64 + 0.001 * i as f64;
                let mut p = synthetic(&truth, v, shift);
                // sensor noise, seeded
                let mut rng = crate::rng::Stream::new(7, (i * 12 + j) as u64);
                for x in p.seat_mps2.iter_mut().chain(p.floor_mps2.iter_mut()) {
                    *x += 0.03 * rng.normal();
                }
                let fast = grid_shift(&d, &p, 0.15);
                assert_eq!(fast, grid_shift_full(&d, &p, 0.15), "{v} km/h, {shift} s");
                n += 1;
            }
        }
        assert_eq!(n, 48);
    }

    #[test]
    fn a_seat_held_at_its_share_of_the_quarter_car_gives_the_car_back_at_any_scale() {
        // a car whose masses are not Table 2's: seat and driver 100 kg,
        // quarter body 310, wheel 45 (the springs and dampers Table 2's)
        let truth = QuarterCarParams {
            m_se_kg: 100.0,
            m1_kg: 310.0,
            m2_kg: 45.0,
            ..QuarterCarParams::default()
        };
        let passes: Vec<BumpPass> = [20.0, 35.0, 50.0]
            .iter()
            .map(|v| synthetic(&truth, *v, 0.0))
            .collect();
        // what the accelerations depend on: every parameter over M1
        let ratios = |p: &QuarterCarParams| {
            ALL_PARAMS
                .iter()
                .map(|q| q.get(p) / p.m1_kg)
                .collect::<Vec<f64>>()
        };
        let worst = |p: &QuarterCarParams| {
            ratios(p)
                .iter()
                .zip(ratios(&truth))
                .map(|(a, b)| (a / b - 1.0).abs())
                .fold(0.0, f64::max)
        };
        // the start on Table 2's scale (M1 274 kg); the capture knows the
        // seat (100 kg) and the quarter car (355 kg), so their ratio
        let start = QuarterCarParams {
            m_se_kg: 100.0,
            ..QuarterCarParams::default()
        };
        let tied = FitConfig {
            start: start.clone(),
            seat_share: Some(100.0 / 355.0),
            ..FitConfig::default()
        };
        let fit = fit_vehicle(&passes, &tied).unwrap();
        assert!(worst(&fit.params) < 1e-3, "{:?}", fit.params);
        let share = fit.params.m_se_kg / (fit.params.m1_kg + fit.params.m2_kg);
        assert!((share * 355.0 / 100.0 - 1.0).abs() < 1e-9, "{share}");
        // M_se held at 100 kg on Table 2's scale is a seat 29 % too heavy
        // for its body: the springs and dampers take it up and the car is
        // wrong
        let held = FitConfig {
            start,
            ..FitConfig::default()
        };
        let fit = fit_vehicle(&passes, &held).unwrap();
        assert!(worst(&fit.params) > 0.02, "{:?}", fit.params);
    }

    #[test]
    fn a_fit_with_the_right_extension_finds_the_truth_and_the_base_fit_does_not() {
        let mut truth = QuarterCarParams::default();
        truth.k1_n_per_m *= 1.2;
        let ext = Extension::Wheelbase {
            wheelbase_m: 2.6,
            rear_share: 0.46,
        };
        let passes: Vec<BumpPass> = [20.0, 35.0, 50.0]
            .iter()
            .map(|v| synthetic_ext(&truth, &ext, *v, 0.0))
            .collect();
        let cfg = FitConfig {
            extension: ext,
            ..FitConfig::default()
        };
        let fit = fit_vehicle(&passes, &cfg).unwrap();
        let base = fit_vehicle(&passes, &FitConfig::default()).unwrap();
        let worst = |f: &VehicleFit| {
            DEFAULT_FREE
                .iter()
                .map(|p| (p.get(&f.params) / p.get(&truth) - 1.0).abs())
                .fold(0.0, f64::max)
        };
        assert!(worst(&fit) < 1e-3, "extended fit: {:?}", fit.params);
        assert!(worst(&base) > 0.05, "base fit: {:?}", base.params);
        assert!(base.ssr > 100.0 * fit.ssr.max(1e-12));
    }
}
