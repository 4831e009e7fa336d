//! Accelerometer alignment of a pass window ([`align`], [`Alignment`],
//! [`AlignConfig`], [`Series`]).
//!
//! Why it works: above the wheel-hop mode the sprung mass's acceleration is
//! `a₁ ≈ (c₁K₂/(M₁M₂)) ∫ z_r dt` (the damper carries the wheel's velocity,
//! the stiff tyre makes the wheel follow the road), so the second
//! difference of the floor signal is proportional to the road's vertical
//! velocity `ż_r`: white for a random profile, an impulse at each edge of a
//! flangeway groove, a step at each end of a bump. Correlating it with
//! `ż_r` of the catalogued geometry (a matched filter on a whitened
//! signal) places the window without a model of the car and without the
//! delay a response envelope would add. Both are high-passed by removing a
//! 15 ms centred moving average, so only edges count. The speed comes from
//! the spacing of the edges (a grid, then parabolic refinement).
//!
//! A bump's ends are kinks, not steps: their high-frequency content is too
//! small against the road's roughness, and the bump is found instead in the
//! 0.5–100 Hz band by a template from the paper's quarter car with seat
//! (Table 2) driven over the catalogued arc ([`bump_template`]).

use super::catalog::{Place, PlaceKind};
use serde::Serialize;

/// A contiguous run of samples on the logger clock.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// Logger time of `x[0]`, s.
    pub t0_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Samples.
    pub x: &'a [f64],
}

impl Series<'_> {
    /// Logger time of the last sample, s.
    pub fn end_s(&self) -> f64 {
        self.t0_s + (self.x.len().max(1) - 1) as f64 / self.rate_hz
    }
}

/// Tunables of the alignment search.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignConfig {
    /// Half-width of the speed grid, relative to the GPS speed.
    pub speed_span: f64,
    /// Step of the coarse speed grid, relative.
    pub speed_step: f64,
    /// The earliest peak scoring at least this fraction of the best is taken
    /// (a rear axle repeats the signature one wheelbase later).
    pub earliest_ratio: f64,
    /// Below this normalised correlation the alignment is weak.
    pub min_rho: f64,
    /// Below this peak height over the background (robust z) it is weak.
    pub min_z: f64,
    /// Above this ratio of the best one-groove-spacing-shifted score to the
    /// chosen score the alignment is weak: the rails cannot tell which
    /// groove is which.
    pub max_ambiguity: f64,
    /// Beyond this relative difference between the groove fit's speed
    /// scale and the comb's the alignment is weak.
    pub max_scale_play: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            speed_span: 0.045,
            speed_step: 0.015,
            earliest_ratio: 0.75,
            min_rho: 0.5,
            min_z: 6.0,
            max_ambiguity: 0.95,
            max_scale_play: 0.06,
        }
    }
}

/// A refined window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Alignment {
    /// Logger time of the front wheel at the window start, s.
    pub t_start_s: f64,
    /// Logger time of the front wheel at the window end, s.
    pub t_end_s: f64,
    /// Speed from the edge spacing, m/s.
    pub speed_mps: f64,
    /// Normalised correlation of signal and template (1 = identical shape).
    pub rho: f64,
    /// Peak height over the background of the search, in robust sigmas.
    pub z: f64,
    /// Whether `rho` or `z` is below its threshold.
    pub weak: bool,
    /// Standard error of the window start and end from the scatter of the
    /// groove times about the fitted line, m (0 when it cannot be told:
    /// bumps, two grooves).
    pub fit_sd_m: [f64; 2],
}

/// Half-width of the high-pass moving average, samples.
const HP_HALF: usize = 7;

/// `x − moving average of 2·half+1 samples` (edges clamped).
fn highpass(x: &[f64], half: usize) -> Vec<f64> {
    let m = smooth(x, half);
    x.iter().zip(m).map(|(a, b)| a - b).collect()
}

/// Whitened signal: second difference, high-passed.
fn whiten(x: &[f64]) -> Vec<f64> {
    highpass(&second_difference(x), HP_HALF)
}

fn second_difference(x: &[f64]) -> Vec<f64> {
    let mut d = vec![0.0; x.len()];
    for i in 1..x.len().saturating_sub(1) {
        d[i] = x[i + 1] - 2.0 * x[i] + x[i - 1];
    }
    d
}

/// Centred moving average over `2·half+1` samples (edges clamped).
fn smooth(x: &[f64], half: usize) -> Vec<f64> {
    let n = x.len();
    let mut c = vec![0.0; n + 1];
    for i in 0..n {
        c[i + 1] = c[i] + x[i];
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            (c[b] - c[a]) / (b - a) as f64
        })
        .collect()
}

/// Linear interpolation of `x` at fractional index `t` (None outside).
fn interp(x: &[f64], t: f64) -> Option<f64> {
    if x.is_empty() || t.is_nan() || t < 0.0 || t > (x.len() - 1) as f64 {
        return None;
    }
    let i = (t.floor() as usize).min(x.len().saturating_sub(2));
    let f = t - i as f64;
    Some(x[i] + f * (x.get(i + 1).copied().unwrap_or(x[i]) - x[i]))
}

/// Fractional index where the non-decreasing distance `d` (m) first reaches
/// `target_m`.
fn inverse(d: &[f64], target_m: f64) -> Option<f64> {
    let k = d.partition_point(|&x| x < target_m);
    if k == 0 || k >= d.len() {
        return None;
    }
    let (a, b) = (d[k - 1], d[k]);
    Some(k as f64 - 1.0 + if b > a { (target_m - a) / (b - a) } else { 0.0 })
}

/// Flangeway grooves of a crossing: `(entry, exit)` metres from the
/// window start (entering steps down, leaving steps up).
fn grooves(place: &Place) -> Vec<(f64, f64)> {
    let PlaceKind::Crossing(c) = &place.kind else {
        return Vec::new();
    };
    let w = c.groove_width_m;
    place
        .rails_m()
        .chunks(2)
        .flat_map(|t| [(t[0], t[0] + w), (t[1] - w, t[1])])
        .collect()
}

/// Contact lengths tried when a point contact's alignment is weak, m: an
/// enveloping tire (the road averaged over its footprint) turns each
/// groove's two steps into two ramps, which a point contact's detector
/// misses (diagnose's `tire_envelope` needs these passes aligned).
pub const CONTACT_LENGTHS_M: [f64; 7] = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4];

/// The groove detector and the drive distance on one stretch of samples.
struct Stretch {
    /// Doublet score: `g(i + m) − g(i)` for a groove entered at sample `i`
    /// and left `m` samples later (the whitened signal `g` is a hat at each
    /// height step, negative down, positive up).
    dbl: Vec<f64>,
    /// `dbl` max-pooled over ± `tol` samples: tolerant of the speed
    /// wandering inside the window.
    pooled: Vec<f64>,
    /// Drive distance per sample, m.
    d: Vec<f64>,
    /// Groove entries, m from the window start.
    x: Vec<f64>,
    /// Half-width of the pooling, samples.
    tol: usize,
    /// A groove stands out of the background above this many robust
    /// sigmas of `dbl`: 5 for a point contact's one-sample hats; 3 once
    /// `g` is smoothed over a ramp, whose correlated noise leaves fewer
    /// independent chances for a chance peak in the groove's tolerance.
    strong_sigma: f64,
}

fn sliding_max(x: &[f64], half: usize) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            x[i.saturating_sub(half)..(i + half + 1).min(n)]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect()
}

impl Stretch {
    /// The detector for a tire of footprint `contact_m` (0: a point). A
    /// groove of width `w` averaged over `L` has its down and up ramps
    /// `max(L, w)` apart, each `min(L, w)` long, about the groove's centre:
    /// `g` is smoothed over a ramp and the doublet spans `max(L, w)`. The
    /// stretch is driven at about `v_mps`, sampled at `rate_hz`.
    fn new(
        x: &[f64],
        d: Vec<f64>,
        place: &Place,
        v_mps: f64,
        rate_hz: f64,
        contact_m: f64,
    ) -> Stretch {
        let gr = grooves(place);
        let w = gr.first().map_or(0.1, |(a, b)| b - a);
        let span_m = w.max(contact_m);
        let ramp = (0.5 * w.min(contact_m) / v_mps * rate_hz).round() as usize;
        let g = if ramp == 0 {
            whiten(x)
        } else {
            highpass(&smooth(&second_difference(x), ramp), HP_HALF.max(2 * ramp))
        };
        let m = ((span_m / v_mps * rate_hz).round() as usize).max(1);
        let n = g.len();
        let dbl: Vec<f64> = (0..n)
            .map(|i| if i + m < n { g[i + m] - g[i] } else { 0.0 })
            .collect();
        // ±0.1 m of play, at least 2 samples.
        let tol = ((0.1 / v_mps * rate_hz).round() as usize).max(2);
        Stretch {
            pooled: sliding_max(&dbl, tol),
            dbl,
            d,
            x: gr.iter().map(|g| g.0 + 0.5 * (w - span_m)).collect(),
            tol,
            strong_sigma: if ramp == 0 { 5.0 } else { 3.0 },
        }
    }

    /// Fractional sample of each groove entry for a window starting at
    /// sample `t0`, distance scaled by `1/(1+eps)`.
    fn taus(&self, t0: f64, eps: f64) -> Option<Vec<f64>> {
        let s0 = interp(&self.d, t0)?;
        self.x
            .iter()
            .map(|x| inverse(&self.d, s0 + x / (1.0 + eps)))
            .collect()
    }

    /// Tolerant comb score: the pooled doublet at every groove.
    fn comb(&self, t0: f64, eps: f64) -> Option<f64> {
        let t = self.taus(t0, eps)?;
        t.iter().map(|&t| interp(&self.pooled, t)).sum()
    }
}

/// Vertex offset of a parabola through three equally spaced values.
fn parabolic(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den < 0.0 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    if x.is_empty() {
        0.0
    } else {
        x[x.len() / 2]
    }
}

/// Drive distance at a logger time, m (the GPS track, latency-corrected as
/// far as known).
pub type DistanceFn<'a> = &'a dyn Fn(f64) -> Option<f64>;

/// Refine a window: search starts in `[lo_s, hi_s]` (logger time) about
/// GPS speed `v_gps_mps`, with the shape of the speed inside the window from
/// `distance` when it covers the search (else constant speed). None when
/// the floor record does not cover the search.
///
/// Crossings: a comb over the grooves, tolerant of ±0.1 m, finds the
/// window; each groove is then located on its own, and the window start,
/// end and speed come from a least-squares fit of the groove times to the
/// drive distance (offset and scale).
pub fn align(
    floor: &Series,
    place: &Place,
    v_gps_mps: f64,
    distance: Option<DistanceFn>,
    lo_s: f64,
    hi_s: f64,
    cfg: &AlignConfig,
) -> Option<Alignment> {
    if v_gps_mps.is_nan() || v_gps_mps <= 0.5 || hi_s.is_nan() || hi_s <= lo_s {
        return None;
    }
    if matches!(place.kind, PlaceKind::Bump(_)) {
        return align_bump(floor, place, v_gps_mps, lo_s, hi_s, cfg);
    }
    let search = CrossingSearch {
        floor,
        place,
        v_gps_mps,
        distance,
        lo_s,
        hi_s,
        cfg,
    };
    let point = align_crossing(&search, 0.0)?;
    if !point.weak {
        return Some(point);
    }
    // The clearest enveloped detector that is not weak, if any.
    CONTACT_LENGTHS_M
        .iter()
        .filter_map(|&l| align_crossing(&search, l))
        .filter(|a| !a.weak)
        .max_by(|a, b| a.z.total_cmp(&b.z))
        .or(Some(point))
}

/// What [`align`] searches for a crossing, whatever the detector.
#[derive(Clone, Copy)]
struct CrossingSearch<'a> {
    floor: &'a Series<'a>,
    place: &'a Place,
    v_gps_mps: f64,
    distance: Option<DistanceFn<'a>>,
    lo_s: f64,
    hi_s: f64,
    cfg: &'a AlignConfig,
}

/// [`align`] of a crossing with the detector of a tire of footprint
/// `contact_m`.
fn align_crossing(search: &CrossingSearch, contact_m: f64) -> Option<Alignment> {
    let CrossingSearch {
        floor,
        place,
        v_gps_mps,
        distance,
        lo_s,
        hi_s,
        cfg,
    } = *search;
    let rate = floor.rate_hz;
    let a_s = (lo_s - 0.05).max(floor.t0_s);
    let b_s = (hi_s + place.window_m() / (0.7 * v_gps_mps) + 0.3).min(floor.end_s());
    if b_s - a_s < place.window_m() / v_gps_mps {
        return None;
    }
    let i0 = ((a_s - floor.t0_s) * rate).floor() as usize;
    let i1 = (((b_s - floor.t0_s) * rate).ceil() as usize + 1).min(floor.x.len());
    let seg_t0 = floor.t0_s + i0 as f64 / rate;
    let d = distances(distance, seg_t0, rate, i1 - i0, v_gps_mps);
    let st = Stretch::new(&floor.x[i0..i1], d, place, v_gps_mps, rate, contact_m);
    let l_lo = ((lo_s - seg_t0) * rate).floor().max(0.0) as usize;
    let l_hi = ((hi_s - seg_t0) * rate).ceil().max(0.0) as usize;
    let (eps0, lag, curve) = coarse(&st, l_lo, l_hi, cfg)?;
    let smax = curve[lag - l_lo];
    let play = cfg.max_scale_play;
    let best = refine(
        &st,
        lag as f64,
        eps0,
        play,
        place.window_m(),
        rate / v_gps_mps,
    )?;
    let early = front_axle(
        &curve,
        l_lo,
        lag,
        rate / v_gps_mps,
        cfg.earliest_ratio * smax,
    );
    // An earlier peak is the front axle only if its grooves stand out as
    // well as the best peak's: a rear axle repeats every groove, a chance
    // peak of the roughness does not.
    let (lag, (t0, t1, found, fit_sd_m)) = match refine(
        &st,
        early as f64,
        eps0,
        play,
        place.window_m(),
        rate / v_gps_mps,
    ) {
        Some(e) if early != lag && e.2 >= best.2 => (early, e),
        _ => (lag, best),
    };
    let valid: Vec<f64> = curve.iter().copied().filter(|x| x.is_finite()).collect();
    let med = median(valid.clone());
    let mad = median(valid.iter().map(|s| (s - med).abs()).collect()).max(1e-300);
    let z = (curve[lag - l_lo] - med) / (1.4826 * mad);
    let rho = found as f64 / st.x.len() as f64;
    let amb = ambiguity(&st, t0, eps0, rate / v_gps_mps);
    Some(Alignment {
        t_start_s: seg_t0 + t0 / rate,
        t_end_s: seg_t0 + t1 / rate,
        speed_mps: place.window_m() / ((t1 - t0) / rate),
        rho,
        z,
        weak: rho < cfg.min_rho || z < cfg.min_z || amb > cfg.max_ambiguity,
        fit_sd_m,
    })
}

/// Sum of the doublet's best value within ±0.2 m of each groove for a
/// window starting at fractional sample `t0`.
fn groove_score(st: &Stretch, t0: f64, eps: f64, per_m: f64) -> Option<f64> {
    let tol = (0.2 * per_m).max(3.0) as isize;
    let taus = st.taus(t0, eps)?;
    let n = st.dbl.len() as isize;
    taus.iter()
        .map(|&t| {
            let c = t.round() as isize;
            (c - tol..=c + tol)
                .filter(|&i| i >= 0 && i < n)
                .map(|i| st.dbl[i as usize])
                .reduce(f64::max)
        })
        .sum()
}

/// How well the best window shifted by one groove spacing (either way)
/// scores against the chosen one: near 1, the rails cannot tell which
/// groove is which (a groove lost in the roughness).
fn ambiguity(st: &Stretch, t0: f64, eps: f64, per_m: f64) -> f64 {
    let Some(best) = groove_score(st, t0, eps, per_m).filter(|s| *s > 0.0) else {
        return 1.0;
    };
    let Some(s0) = interp(&st.d, t0) else {
        return 1.0;
    };
    let mut worst: f64 = 0.0;
    for a in &st.x {
        for b in &st.x {
            let dx = a - b;
            if dx.abs() < 0.3 {
                continue;
            }
            let alt = inverse(&st.d, s0 + dx / (1.0 + eps))
                .and_then(|t| groove_score(st, t, eps, per_m))
                .unwrap_or(0.0);
            worst = worst.max(alt / best);
        }
    }
    worst
}

/// Locate each groove near the comb's guess (within ±0.1 m), then fit
/// `d(τ_j) = d(t0) + x_j/(1+ε)` for `t0` and `ε` by Gauss–Newton on the
/// distance; returns start, end (fractional samples) and how many grooves
/// stood out of the background.
/// Start, end (fractional samples), grooves standing out, and the start's
/// and end's standard error from the groove fit (m).
type Refined = (f64, f64, usize, [f64; 2]);

fn refine(st: &Stretch, lag: f64, eps0: f64, play: f64, len_m: f64, per_m: f64) -> Option<Refined> {
    let guess = st.taus(lag, eps0)?;
    // Twice the comb's play: the comb's best may sit at the edge of it.
    let tol = (0.2 * per_m).max(3.0) as isize;
    let abs: Vec<f64> = st.dbl.iter().map(|x| x.abs()).collect();
    let noise = 1.4826 * median(abs);
    let mut hits: Vec<(f64, f64, bool)> = Vec::new(); // (x_m, tau, strong)
    let mut found = 0;
    for (&x, &t) in st.x.iter().zip(&guess) {
        let c = t.round() as isize;
        let best = (c - tol..=c + tol)
            .filter(|&i| i > 0 && (i as usize) + 1 < st.dbl.len())
            .max_by(|&a, &b| st.dbl[a as usize].total_cmp(&st.dbl[b as usize]))?;
        let b = best as usize;
        let strong = st.dbl[b] > st.strong_sigma * noise;
        found += usize::from(strong);
        let f = parabolic(st.dbl[b - 1], st.dbl[b], st.dbl[b + 1]);
        hits.push((x, b as f64 + f, strong));
    }
    // A groove lost in the roughness gives a chance peak somewhere within
    // the tolerance: fit on the grooves that stand out when two or more do.
    let hits: Vec<(f64, f64)> = if found >= 2 {
        hits.iter().filter(|h| h.2).map(|h| (h.0, h.1)).collect()
    } else {
        hits.iter().map(|h| (h.0, h.1)).collect()
    };
    // d(τ_j) − x_j/(1+ε) = s0 for all j: s0 is the mean, ε from the slope
    // of d(τ_j) against x_j.
    let dj: Vec<f64> = hits
        .iter()
        .map(|&(_, t)| interp(&st.d, t))
        .collect::<Option<_>>()?;
    let n = hits.len() as f64;
    let (mx, md) = (
        hits.iter().map(|h| h.0).sum::<f64>() / n,
        dj.iter().sum::<f64>() / n,
    );
    let sxx: f64 = hits.iter().map(|h| (h.0 - mx).powi(2)).sum();
    let sxd: f64 = hits
        .iter()
        .zip(&dj)
        .map(|(h, d)| (h.0 - mx) * (d - md))
        .sum();
    let slope = if sxx > 0.0 {
        sxd / sxx
    } else {
        1.0 / (1.0 + eps0)
    };
    let slope = if slope > 0.5 && slope < 2.0 {
        slope
    } else {
        1.0 / (1.0 + eps0)
    };
    // The drive distance carries the speed to a few per cent (its shape
    // latency-corrected once the latency is known): a groove fit that
    // leaves the comb's scale by more than `play` leans on a chance peak
    // of the roughness, and says so by counting no groove found.
    let found = if (slope * (1.0 + eps0) - 1.0).abs() <= play {
        found
    } else {
        0
    };
    let s0 = md - slope * mx;
    let t0 = inverse(&st.d, s0)?;
    let t1 = inverse(&st.d, s0 + slope * len_m)?;
    // Scatter of the groove positions about the line, carried to the ends
    // with the line's leverage there.
    let rss: f64 = hits
        .iter()
        .zip(&dj)
        .map(|(h, d)| (d - s0 - slope * h.0).powi(2))
        .sum();
    let fit_sd = if hits.len() > 2 && sxx > 0.0 {
        let s2 = rss / (hits.len() - 2) as f64;
        let at = |x_m: f64| (s2 * (1.0 / n + (x_m - mx).powi(2) / sxx)).sqrt();
        [at(0.0), at(len_m)]
    } else {
        [0.0, 0.0]
    };
    Some((t0, t1, found, fit_sd))
}

/// Distance on the stretch's samples: the track's when it is finite and
/// moving throughout, else constant speed `v_mps`; `n` samples at `rate_hz`
/// from logger time `t0_s`.
fn distances(
    distance: Option<DistanceFn>,
    t0_s: f64,
    rate_hz: f64,
    n: usize,
    v_mps: f64,
) -> Vec<f64> {
    let times = (0..n).map(|i| t0_s + i as f64 / rate_hz);
    if let Some(f) = distance {
        let d: Vec<f64> = times
            .clone()
            .map(|t_s| f(t_s).unwrap_or(f64::NAN))
            .collect();
        let ok = d.iter().all(|x| x.is_finite())
            && d.windows(2).all(|w| w[1] >= w[0])
            && d[n - 1] - d[0] > 0.3 * v_mps * (n as f64 / rate_hz);
        if ok {
            return d;
        }
    }
    times.map(|t_s| v_mps * (t_s - t0_s)).collect()
}

/// Best speed scale and lag over the grid, with that scale's score curve.
fn coarse(
    st: &Stretch,
    l_lo: usize,
    l_hi: usize,
    cfg: &AlignConfig,
) -> Option<(f64, usize, Vec<f64>)> {
    let steps = (cfg.speed_span / cfg.speed_step).round() as i32;
    let mut best: Option<(f64, usize, f64, Vec<f64>)> = None;
    for k in -steps..=steps {
        let eps = f64::from(k) * cfg.speed_step;
        // The comb has ±tol of play: evaluate every tol/2 samples and hold.
        let stride = (st.tol / 2).max(1);
        let mut curve = vec![f64::NAN; l_hi + 1 - l_lo];
        for l in (l_lo..=l_hi).step_by(stride) {
            // Nearby scales tie within the play: prefer the GPS's.
            let s = st.comb(l as f64, eps).unwrap_or(f64::NAN) * (1.0 - 0.5 * eps.abs());
            let end = (l + stride).min(l_hi + 1);
            curve[l - l_lo..end - l_lo].fill(s);
        }
        let (li, sc) =
            curve.iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |m, (i, &s)| if s > m.1 { (i, s) } else { m },
            );
        if sc.is_finite() && best.as_ref().is_none_or(|b| sc > b.2) {
            best = Some((eps, l_lo + li, sc, curve));
        }
    }
    best.map(|(e, l, _, c)| (e, l, c))
}

/// A rear axle repeats the signature one wheelbase (2.0–3.2 m) later: a
/// peak reaching `floor` (a comb score, dimensionless) that far before the
/// best one is the front axle.
fn front_axle(curve: &[f64], l_lo: usize, lag: usize, per_m: f64, floor: f64) -> usize {
    let r0 = (lag as f64 - 3.2 * per_m).max(l_lo as f64) as usize;
    let r1 = (lag as f64 - 2.0 * per_m).max(0.0) as usize;
    (r0..=r1.min(lag.saturating_sub(1)))
        .filter(|&l| l >= l_lo)
        .map(|l| (l, curve[l - l_lo]))
        .filter(|x| x.1 >= floor)
        .fold(None, |m: Option<(usize, f64)>, x| match m {
            Some(b) if b.1 >= x.1 => Some(b),
            _ => Some(x),
        })
        .map_or(lag, |x| x.0)
}

/// Floor acceleration of the paper's quarter car with seat (Table 2) at
/// speed `v_mps` over the place's surface alone, sampled at `rate_hz`; sample
/// `pre` is the window start, `n` samples in all. RK4, 4 steps a sample.
pub fn bump_template(place: &Place, v_mps: f64, rate_hz: f64, pre: usize, n: usize) -> Vec<f64> {
    let (mse, m1, m2) = (110.0, 274.0, 41.1);
    let (kse, k1, k2, cse, c1) = (8000.0, 17_344.2, 178_922.0, 3000.0, 1644.0);
    let f = |s: &[f64; 6], zr_m: f64| -> [f64; 6] {
        let fse = kse * (s[0] - s[1]) + cse * (s[3] - s[4]);
        let f1 = k1 * (s[1] - s[2]) + c1 * (s[4] - s[5]);
        [
            s[3],
            s[4],
            s[5],
            -fse / mse,
            (fse - f1) / m1,
            (f1 - k2 * (s[2] - zr_m)) / m2,
        ]
    };
    let sub = 4;
    let h = 1.0 / (rate_hz * f64::from(sub));
    let road = |t_s: f64| place.surface_m(v_mps * t_s);
    let step = |s: &[f64; 6], a: &[f64; 6], dt_s: f64| {
        let mut r = *s;
        r.iter_mut().zip(a).for_each(|(x, y)| *x += dt_s * y);
        r
    };
    let mut s = [0.0; 6];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = (i as f64 - pre as f64) / rate_hz;
        out.push(f(&s, road(t))[4]);
        for j in 0..sub {
            let tt = t + f64::from(j) * h;
            let (z0, zm, z1) = (road(tt), road(tt + h / 2.0), road(tt + h));
            let a = f(&s, z0);
            let b = f(&step(&s, &a, h / 2.0), zm);
            let c = f(&step(&s, &b, h / 2.0), zm);
            let d = f(&step(&s, &c, h), z1);
            for q in 0..6 {
                s[q] += h / 6.0 * (a[q] + 2.0 * b[q] + 2.0 * c[q] + d[q]);
            }
        }
    }
    out
}

/// Normalised cross-correlation of dense template `w` (unit norm) at lag `l`.
fn dense_score(y: &[f64], w: &[f64], l: usize) -> (f64, f64) {
    let seg = &y[l.min(y.len())..(l + w.len()).min(y.len())];
    let s: f64 = seg.iter().zip(w).map(|(a, b)| a * b).sum();
    let e: f64 = seg.iter().map(|a| a * a).sum();
    (s, if e > 0.0 { s / e.sqrt() } else { 0.0 })
}

fn unit(mut w: Vec<f64>) -> Vec<f64> {
    let n = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n > 0.0 {
        w.iter_mut().for_each(|x| *x /= n);
    }
    w
}

/// Bump alignment: coarse search at 200 Hz with the GPS speed, then lag
/// and speed refined at the full rate.
fn align_bump(
    floor: &Series,
    place: &Place,
    v_gps_mps: f64,
    lo_s: f64,
    hi_s: f64,
    cfg: &AlignConfig,
) -> Option<Alignment> {
    let rate = floor.rate_hz;
    let pre = (0.2 * rate) as usize;
    let n_t = pre + ((place.window_m() / (v_gps_mps * 0.9) + 1.0) * rate) as usize;
    let a_s = (lo_s - pre as f64 / rate - 1.0).max(floor.t0_s);
    let b_s = (hi_s + n_t as f64 / rate + 1.0).min(floor.end_s());
    let i0 = ((a_s - floor.t0_s) * rate).floor() as usize;
    let i1 = (((b_s - floor.t0_s) * rate).ceil() as usize + 1).min(floor.x.len());
    if i1 <= i0 + n_t {
        return None;
    }
    let half = (0.25 * rate) as usize;
    let y = highpass(&floor.x[i0..i1], half);
    let seg_t0 = floor.t0_s + i0 as f64 / rate;
    let lag_of = |t_s: f64| ((t_s - seg_t0) * rate - pre as f64).round();
    let (l_lo, l_hi) = (
        lag_of(lo_s).max(0.0) as usize,
        lag_of(hi_s).max(0.0) as usize,
    );
    let l_hi = l_hi.min(y.len().saturating_sub(n_t));
    if l_hi <= l_lo {
        return None;
    }
    let tmpl = |v_mps: f64| unit(highpass(&bump_template(place, v_mps, rate, pre, n_t), half));
    let dec = 5;
    let yd: Vec<f64> = y
        .chunks(dec)
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect();
    let w = tmpl(v_gps_mps);
    let wd = unit(w.chunks(dec).map(|c| c.iter().sum::<f64>()).collect());
    let curve: Vec<f64> = (l_lo / dec..=l_hi / dec)
        .map(|l| dense_score(&yd, &wd, l).0)
        .collect();
    let smax = curve.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let li = curve.iter().position(|&s| s == smax)?;
    let med = median(curve.clone());
    let mad = median(curve.iter().map(|s| (s - med).abs()).collect()).max(1e-300);
    let z = (smax - med) / (1.4826 * mad);
    let coarse = (l_lo / dec + li) * dec;
    // Fine: speeds ±2 % (the pass keeps the GPS speed; this only keeps a
    // slightly wrong speed from pulling the start), lags ±2 coarse steps.
    let mut best = (f64::NEG_INFINITY, coarse, v_gps_mps, 0.0);
    for k in -2..=2 {
        let v = v_gps_mps * (1.0 + 0.01 * f64::from(k));
        let w = tmpl(v);
        for l in coarse.saturating_sub(2 * dec)..=(coarse + 2 * dec).min(l_hi) {
            let (s, rho) = dense_score(&y, &w, l);
            if s > best.0 {
                best = (s, l, v, rho);
            }
        }
    }
    let (_, l, v, rho) = best;
    let w = tmpl(v);
    let sc = |d: isize| dense_score(&y, &w, (l as isize + d).max(0) as usize).0;
    let frac = parabolic(sc(-1), sc(0), sc(1));
    let t_start_s = seg_t0 + (l as f64 + frac + pre as f64) / rate;
    Some(Alignment {
        t_start_s,
        t_end_s: t_start_s + place.window_m() / v,
        speed_mps: v,
        rho,
        z,
        weak: rho < cfg.min_rho || z < cfg.min_z,
        fit_sd_m: [0.0, 0.0],
    })
}
