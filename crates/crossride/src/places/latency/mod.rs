//! The GPS output latency of a capture: one estimate, from everything the
//! capture holds about it ([`estimate`], [`LatencyModel`]).
//!
//! A receiver that stamps its fixes `τ` late puts every GPS-located window
//! `v·τ` too far along the road. Two kinds of evidence say how far, with
//! errors of different kinds:
//!
//! - **Positions** ([`wander`]): where the GPS says a window starts against
//!   where the rails or the bump put it, `shift = τ·v + a + s·δ_place`
//!   (`a` the antenna's place on the car, `δ` the catalogue's error along
//!   the road, `s` = ±1 with the direction). Its error is the receiver's
//!   position wander, correlated over tens of seconds: generalised least
//!   squares with the wander's size and time constant estimated from the
//!   passes themselves (reported as the capture's `gps_wander`).
//! - **Odometer** ([`odometer`]): the integral of the GPS speeds from one
//!   aligned pass to the next along the street against the catalogue's
//!   distance between the two windows, `− τ·(v₂ − v₁)`. Nearly free of the
//!   wander; strong wherever the speed changes between places, blind where
//!   a crew drives every place at one speed.
//!
//! Both share `τ` and the catalogue offsets and are fitted together, each
//! row weighted by its own error model. Passes whose alignment contradicts
//! the rest (a wrong peak, mostly) are set aside, at most a quarter of them.
//! The 95 % interval comes from the joint fit, widened by its own misfit,
//! the larger of the model's and the cluster-robust variance over the
//! drives. Where the two kinds of evidence (each also reported alone)
//! disagree beyond three standard errors, the odometer is refitted with a
//! lag of its own (a receiver whose speeds lag apart from its positions). [`LatencyModel::predict_start`] uses the fitted model to
//! say where any pass's window starts, aligned or not.

pub mod odometer;
mod outliers;
mod predict;
pub mod solve;
pub mod wander;

use self::odometer::{catalogue_distance_m, pairs, OdometerNoise, Pair};
use self::outliers::{contradictions, resolve_both_ways, robust_sd};
use self::solve::{solve, t975, Rows};
pub use self::wander::Wander;
use self::wander::{whiten, Row};
use serde::Serialize;

/// One aligned pass, as the estimate sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassObs {
    /// The caller's index of the pass.
    pub id: usize,
    /// Logger time of the window start, as the accelerometer put it, s.
    pub t_s: f64,
    /// Logger time of the window start by GPS alone (latency included), s.
    pub t_gps_s: f64,
    /// Speed through the window, m/s.
    pub speed_mps: f64,
    /// Index of the place in the catalogue.
    pub place: usize,
    /// Travelling along the place's road bearing?
    pub forward: bool,
    /// Direction of travel, unit (east, north).
    pub u_en: (f64, f64),
    /// GPS odometer at `t_s`, m.
    pub odometer_m: f64,
    /// Stretch of the track between GPS gaps.
    pub segment: usize,
}

impl PassObs {
    /// Distance the GPS window lies ahead of the aligned one, m.
    pub fn shift_m(&self) -> f64 {
        self.speed_mps * (self.t_gps_s - self.t_s)
    }

    fn sign(&self) -> f64 {
        if self.forward {
            1.0
        } else {
            -1.0
        }
    }
}

/// A place's geometry in the track's local frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceGeom {
    /// Window centre, east and north, m.
    pub centre_en: (f64, f64),
    /// Road axis, degrees clockwise from north.
    pub bearing_deg: f64,
    /// Window length, m.
    pub window_m: f64,
}

/// The latency from one kind of evidence alone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SourceEstimate {
    /// Latency, s.
    pub latency_s: f64,
    /// 95 % interval, s.
    pub ci95_s: [f64; 2],
    /// Passes (positions) or pairs of passes (odometer) used.
    pub observations: usize,
    /// Standard error, s.
    #[serde(skip)]
    se_s: f64,
}

/// The catalogue's error along the road at one place, as the passes see it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PlaceOffset {
    /// Index of the place in the catalogue.
    pub place: usize,
    /// The catalogue's window lies this far along the road bearing from
    /// where the rails put it, m.
    pub offset_m: f64,
    /// Its standard error, m.
    pub sd_m: f64,
}

/// The odometer's error model, as the capture shows it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct OdometerFit {
    /// Error growth, m²/s.
    pub growth_m2ps: f64,
    /// Error floor, m.
    pub floor_sd_m: f64,
}

/// The fitted latency model of one capture.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct LatencyModel {
    /// Latency τ, s.
    pub latency_s: f64,
    /// 95 % interval of τ, s.
    pub ci95_s: [f64; 2],
    /// Shift common to every pass (antenna behind the front axle, …), m.
    pub constant_m: f64,
    /// How far right of the catalogue's line the car drives, m, as the
    /// odometer shows it on the bends (the inner lane is shorter).
    pub lane_offset_m: f64,
    /// The catalogue's offsets along the road.
    pub place_offsets: Vec<PlaceOffset>,
    /// The position wander.
    pub wander: Wander,
    /// The odometer's error.
    pub odometer: OdometerFit,
    /// τ from the positions alone.
    pub from_positions: Option<SourceEstimate>,
    /// τ from the odometer alone (its own lag when `odometer_lag_s` is set).
    pub from_odometer: Option<SourceEstimate>,
    /// The odometer's own lag, s, when the two kinds of evidence disagreed
    /// beyond three standard errors and the odometer was fitted apart
    /// (null: one lag for both).
    pub odometer_lag_s: Option<f64>,
    /// Disagreement of the two in standard errors (beyond 3 the odometer
    /// is fitted with its own lag).
    pub disagreement: Option<f64>,
    /// Square root of the joint fit's χ² per degree of freedom (the
    /// interval is widened by it when above 1).
    pub misfit: f64,
    /// Aligned passes used.
    pub used: usize,
    /// Pairs of passes the odometer used.
    pub pairs_used: usize,
    /// Aligned passes set aside as contradicting the rest.
    pub set_aside: usize,
    #[serde(skip)]
    inner: Inner,
}

/// What the predictions need.
#[derive(Clone, Debug, Default, PartialEq)]
struct Inner {
    /// The passes used, in time order, with their residual from the
    /// position model, m.
    used: Vec<(PassObs, f64)>,
    /// Parameter covariance (τ, a, lane, δ…, bends, own lag), row-major.
    cov: Vec<f64>,
    /// Column of each place's δ (index = place), if fitted.
    col: Vec<Option<usize>>,
    noise: Option<OdometerNoise>,
    /// Fitted bend lengths (sorted place pair, m).
    bends: Vec<((usize, usize), f64)>,
    /// Ids set aside.
    set_aside: Vec<usize>,
}

/// Where a pass's window starts, predicted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Logger time of the window start, s.
    pub t_s: f64,
    /// Standard error along the road, m.
    pub sd_m: f64,
}

/// A pass to place: what is known of it without its own alignment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Query {
    /// The caller's index (its own observation, if any, is left out).
    pub id: usize,
    /// Place index.
    pub place: usize,
    /// Along the road bearing?
    pub forward: bool,
    /// Direction of travel, unit (east, north).
    pub u_en: (f64, f64),
    /// GPS-only window start, s.
    pub t_gps_s: f64,
    /// GPS speed, m/s.
    pub speed_mps: f64,
    /// Track segment.
    pub segment: usize,
}

/// Prior standard deviation of the antenna constant and of each catalogue
/// offset, m: weak, it only keeps the fit defined when a place is driven
/// one way.
const PRIOR_SD_M: f64 = 10.0;
/// Disagreement between the two kinds of evidence, in standard errors,
/// beyond which the odometer gets a lag of its own (and, should that fit
/// fail, the interval is widened by it).
const DISAGREEMENT_Z: f64 = 3.0;
/// A standardised residual beyond this many robust sigmas is a
/// contradiction.
const OUTLIER_Z: f64 = 4.5;

struct Design {
    p: usize,
    /// Column of the odometer's own lag, when it is fitted apart from the
    /// positions' (a receiver whose speeds lag differently).
    lag: Option<usize>,
    col: Vec<Option<usize>>,
    /// Road length beyond the catalogue's arc between two places (sorted
    /// indices): column, prior mean and standard deviation, m.
    bends: Vec<((usize, usize), usize, f64, f64)>,
}

/// The road between two catalogued places is longer than the circular arc
/// through them when its bend is short: by up to `L·θ²/12` for a kink.
/// The prior takes the middle of that range, with the half-range (and
/// 5 cm) as its standard deviation.
fn bend_prior_m(a: &PlaceGeom, b: &PlaceGeom) -> (f64, f64) {
    let u = (b.centre_en.0 - a.centre_en.0, b.centre_en.1 - a.centre_en.1);
    let l = u.0.hypot(u.1);
    let turn =
        catalogue_distance_m(a, b, (u.0 / l.max(1e-9), u.1 / l.max(1e-9))).map_or(0.0, |x| x.1);
    let half_range = l * turn * turn / 24.0;
    (half_range, half_range + 0.05)
}

fn bend_key(a: usize, b: usize) -> (usize, usize) {
    (a.min(b), a.max(b))
}

impl Design {
    /// The design for the passes kept; `pooled`: no catalogue offsets or
    /// bends (a capture too short to fit one per place).
    fn new(
        obs: &[PassObs],
        keep: &[bool],
        geom: &[PlaceGeom],
        pairs: &[Pair],
        pooled: bool,
    ) -> Design {
        let mut col = vec![None; geom.len()];
        let mut p = 3;
        if pooled {
            return Design {
                p,
                lag: None,
                col,
                bends: Vec::new(),
            };
        }
        for (o, _) in obs.iter().zip(keep).filter(|(_, k)| **k) {
            if col[o.place].is_none() {
                col[o.place] = Some(p);
                p += 1;
            }
        }
        let mut bends: Vec<((usize, usize), usize, f64, f64)> = Vec::new();
        for q in pairs {
            let key = bend_key(obs[q.first].place, obs[q.second].place);
            if bends.iter().all(|b| b.0 != key) {
                let (m, sd) = bend_prior_m(&geom[key.0], &geom[key.1]);
                bends.push((key, p, m, sd));
                p += 1;
            }
        }
        Design {
            p,
            lag: None,
            col,
            bends,
        }
    }

    fn position_row(&self, o: &PassObs) -> Vec<f64> {
        let mut x = vec![0.0; self.p];
        x[0] = o.speed_mps;
        x[1] = 1.0;
        if let Some(c) = self.col[o.place] {
            x[c] = o.sign();
        }
        x
    }

    fn odometer_row(&self, a: &PassObs, b: &PassObs, turn_rad: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.p];
        x[self.lag.unwrap_or(0)] = -(b.speed_mps - a.speed_mps);
        x[2] = -turn_rad;
        if let Some(c) = self.col[a.place] {
            x[c] += a.sign();
        }
        if let Some(c) = self.col[b.place] {
            x[c] -= b.sign();
        }
        let key = bend_key(a.place, b.place);
        if let Some(b) = self.bends.iter().find(|b| b.0 == key) {
            x[b.1] = 1.0;
        }
        x
    }

    /// Prior `(column, mean, sd)` of every parameter: weak (10 s, 10 m)
    /// but for the bends; it keeps a fit of one kind of rows alone defined.
    fn prior(&self) -> Vec<(usize, f64, f64)> {
        let mut v: Vec<(usize, f64, f64)> = (0..self.p).map(|j| (j, 0.0, PRIOR_SD_M)).collect();
        for b in &self.bends {
            v[b.1] = (b.1, b.2, b.3);
        }
        v
    }

    /// The pairs' rows, each over its standard deviation under `noise`.
    fn push_pairs(&self, rows: &mut Rows, obs: &[PassObs], pairs: &[Pair], noise: OdometerNoise) {
        for q in pairs {
            let sd = noise.var_m2(q.dt_s).sqrt();
            let x: Vec<f64> = self
                .odometer_row(&obs[q.first], &obs[q.second], q.turn_rad)
                .iter()
                .map(|v| v / sd)
                .collect();
            rows.push(&x, q.excess_m / sd);
        }
    }

    fn push_prior(&self, rows: &mut Rows) {
        for (j, mean, sd) in self.prior() {
            let mut x = vec![0.0; self.p];
            x[j] = 1.0 / sd;
            rows.push(&x, mean / sd);
        }
    }
}

/// One fit of both kinds of evidence on the passes kept.
struct Fit {
    design: Design,
    beta: Vec<f64>,
    cov: Vec<f64>,
    wander: Wander,
    noise: OdometerNoise,
    pairs: Vec<Pair>,
    /// Standardised residuals: positions (by pass index) and pairs.
    z_pos: Vec<(usize, f64)>,
    z_pair: Vec<f64>,
    /// Raw position residuals (by pass index), m.
    resid_pos: Vec<(usize, f64)>,
    from_positions: Option<SourceEstimate>,
    from_odometer: Option<SourceEstimate>,
    disagreement: Option<f64>,
    misfit: f64,
    ci95_s: [f64; 2],
    /// The odometer's own lag, s, when fitted apart.
    odometer_lag_s: Option<f64>,
}

fn source(value: f64, se: f64, dof: usize, n: usize) -> Option<SourceEstimate> {
    let h = t975(dof) * se;
    (se.is_finite() && h.is_finite()).then_some(SourceEstimate {
        latency_s: value,
        ci95_s: [value - h, value + h],
        observations: n,
        se_s: se,
    })
}

fn fit_once(
    obs: &[PassObs],
    keep: &[bool],
    geom: &[PlaceGeom],
    bad: &[(usize, usize)],
    shape: OdometerNoise,
    own_lag: bool,
) -> Option<Fit> {
    let pairs: Vec<Pair> = pairs(obs, geom, keep)
        .into_iter()
        .filter(|q| !bad.contains(&(obs[q.first].id, obs[q.second].id)))
        .collect();
    let full = Design::new(obs, keep, geom, &pairs, false);
    let n_kept = keep.iter().filter(|k| **k).count();
    let mut design = if n_kept >= full.p + 3 {
        full
    } else {
        Design::new(obs, keep, geom, &pairs, true)
    };
    if own_lag {
        design.lag = Some(design.p);
        design.p += 1;
    }
    let p = design.p;
    let kept: Vec<usize> = (0..obs.len()).filter(|&i| keep[i]).collect();
    let rows: Vec<Row> = kept
        .iter()
        .map(|&i| Row {
            t_s: obs[i].t_s,
            u_en: obs[i].u_en,
            x: design.position_row(&obs[i]),
            y: obs[i].shift_m(),
        })
        .collect();
    let prior: Vec<(usize, f64)> = design.prior().iter().map(|x| (x.0, x.2)).collect();
    let wf = wander::fit(&rows, p, &prior)?;
    let w = wf.wander;
    let r = (w.independent_sd_m / w.sd_m).powi(2);
    let n_a = rows.len();
    let from_positions = source(
        wf.solution.beta[0],
        wf.solution.cov[(0, 0)].sqrt() * w.sd_m,
        n_a - p,
        n_a,
    );
    // The odometer alone: the noise's shape from the receiver's speed
    // noise, its scale from the pairs' residuals (robustly: a wrong
    // alignment must not hide by inflating it).
    let mut noise = shape;
    let mut odo = None;
    for _ in 0..3 {
        let mut rows_b = Rows::new(p);
        design.push_pairs(&mut rows_b, obs, &pairs, noise);
        design.push_prior(&mut rows_b);
        let Some(s) = solve(&rows_b) else { break };
        let k2 =
            (robust_sd(&s.resid[..pairs.len()]).powi(2) * (noise.q_m2ps / shape.q_m2ps)).max(0.25);
        noise = OdometerNoise {
            q_m2ps: shape.q_m2ps * k2,
            c_m2: shape.c_m2 * k2,
        };
        odo = Some(s);
    }
    let n_b = pairs.len();
    let from_odometer = odo.as_ref().and_then(|s| {
        // Too few pairs, or no speed change between them: no estimate.
        if n_b < 4 {
            return None;
        }
        let dof = n_b.saturating_sub(p.min(n_b)).max(1);
        let chi = (s.resid[..n_b].iter().map(|e| e * e).sum::<f64>() / dof as f64).max(1.0);
        let c = design.lag.unwrap_or(0);
        source(s.beta[c], (s.cov[(c, c)] * chi).sqrt(), dof, n_b)
    });
    // Both together.
    let (wa, _) = whiten(&rows, p, w.tau_s, r);
    let mut joint = Rows::new(p);
    for (x, y) in wa.x.chunks(p).zip(&wa.y) {
        let xs: Vec<f64> = x.iter().map(|v| v / w.sd_m).collect();
        joint.push(&xs, y / w.sd_m);
    }
    design.push_pairs(&mut joint, obs, &pairs, noise);
    design.push_prior(&mut joint);
    let s = solve(&joint)?;
    let n = n_a + n_b;
    let dof = n.saturating_sub(p).max(1);
    let misfit = (s.resid[..n].iter().map(|e| e * e).sum::<f64>() / dof as f64).sqrt();
    let disagreement = match (&from_positions, &from_odometer) {
        (Some(a), Some(b)) => Some((a.latency_s - b.latency_s).abs() / a.se_s.hypot(b.se_s)),
        _ => None,
    };
    // Two kinds of evidence more than three standard errors apart (chance
    // gives that one capture in 370) say a model is wrong for this
    // capture: the interval takes the disagreement in.
    let widen = misfit.max(1.0)
        * disagreement
            .filter(|d| *d > DISAGREEMENT_Z && !own_lag)
            .unwrap_or(1.0);
    // The drives along the street as clusters: whatever the models leave
    // correlated within one drive (odometer errors at the speed changes,
    // a wander slower than it looked) shows in the cluster-robust
    // (sandwich) variance, the interval takes the larger of the two, and
    // its t quantile has the drives' count less one as degrees of freedom
    // (inference from a few clusters: a day is 5 to 40 drives).
    let drive: Vec<usize> = drives(obs, &kept);
    let row_drive: Vec<usize> = drive
        .iter()
        .copied()
        .chain(
            pairs
                .iter()
                .map(|q| drive[kept.iter().position(|&i| i == q.first).unwrap_or(0)]),
        )
        .collect();
    let g = row_drive.iter().copied().max().map_or(0, |m| m + 1);
    let robust = sandwich_var(&joint, &s, &row_drive, g, n);
    let se = (s.cov[(0, 0)].sqrt() * widen).max(robust.sqrt());
    let tau = s.beta[0];
    let h = t975(g.saturating_sub(1).clamp(1, dof)) * se;
    let z_pos: Vec<(usize, f64)> = kept
        .iter()
        .zip(&s.resid[..n_a])
        .map(|(&i, e)| (i, *e))
        .collect();
    let z_pair = s.resid[n_a..n].to_vec();
    let resid_pos: Vec<(usize, f64)> = kept
        .iter()
        .map(|&i| {
            let x = design.position_row(&obs[i]);
            let fit: f64 = x.iter().zip(&s.beta).map(|(a, b)| a * b).sum();
            (i, obs[i].shift_m() - fit)
        })
        .collect();
    let scale = (se / s.cov[(0, 0)].sqrt()).powi(2);
    let odometer_lag_s = design.lag.map(|c| s.beta[c]);
    Some(Fit {
        cov: s.cov.iter().map(|c| c * scale).collect(),
        beta: s.beta,
        design,
        wander: w,
        noise,
        pairs,
        z_pos,
        z_pair,
        resid_pos,
        from_positions,
        from_odometer,
        disagreement,
        misfit,
        ci95_s: [tau - h, tau + h],
        odometer_lag_s,
    })
}

/// Drive index (one drive along the street: passes in time order,
/// travelling the same way, no more than five minutes apart, on one GPS
/// segment) of each kept pass.
fn drives(obs: &[PassObs], kept: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(kept.len());
    let mut d = 0;
    for (k, &i) in kept.iter().enumerate() {
        if k > 0 {
            let (a, b) = (&obs[kept[k - 1]], &obs[i]);
            let dot = a.u_en.0 * b.u_en.0 + a.u_en.1 * b.u_en.1;
            if dot < 0.7 || b.t_s - a.t_s > 300.0 || a.segment != b.segment {
                d += 1;
            }
        }
        out.push(d);
    }
    out
}

/// Cluster-robust variance of τ: `B·(Σ_g s_g s_gᵀ)·B·G/(G−1)` with `B` the
/// normal matrix's inverse and `s_g` the sum of `x·e` over cluster `g`'s
/// rows (the first `n`; the prior's rows are no cluster's). s².
fn sandwich_var(rows: &Rows, s: &solve::Solution, cluster: &[usize], g: usize, n: usize) -> f64 {
    let p = rows.p;
    if g < 2 {
        return 0.0;
    }
    let mut sums = vec![vec![0.0; p]; g];
    for (i, (&c, e)) in cluster.iter().zip(&s.resid).enumerate().take(n) {
        for (acc, x) in sums[c].iter_mut().zip(&rows.x[i * p..(i + 1) * p]) {
            *acc += x * e;
        }
    }
    // Only τ's row of B is needed: b = B[0, ·].
    let b: Vec<f64> = (0..p).map(|j| s.cov[(0, j)]).collect();
    let v: f64 = sums
        .iter()
        .map(|sg| sg.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>().powi(2))
        .sum();
    v * g as f64 / (g - 1) as f64
}

/// Fit the latency model to the aligned passes of one capture (`geom`
/// indexed by place). `speed_var_m2ps2` is the variance of the receiver's
/// speeds (it shapes the odometer's error). None when too few passes
/// aligned to fit it.
pub fn estimate(obs: &[PassObs], geom: &[PlaceGeom], speed_var_m2ps2: f64) -> Option<LatencyModel> {
    let mut obs: Vec<PassObs> = obs.to_vec();
    obs.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let shape = OdometerNoise::from_speed_noise(speed_var_m2ps2);
    let mut keep = vec![true; obs.len()];
    let mut bad: Vec<(usize, usize)> = Vec::new();
    let max_aside = obs.len() / 4;
    let mut f = fit_once(&obs, &keep, geom, &bad, shape, false)?;
    for _ in 0..4 {
        let (mut out, bp) = contradictions(&obs, &f);
        resolve_both_ways(&obs, &keep, &mut out, &|k| {
            fit_once(&obs, k, geom, &bad, shape, false)
        });
        let aside = keep.iter().filter(|k| !**k).count();
        if (out.is_empty() && bp.iter().all(|b| bad.contains(b))) || aside + out.len() > max_aside {
            break;
        }
        let mut next_keep = keep.clone();
        out.iter().for_each(|&i| next_keep[i] = false);
        let mut next_bad = bad.clone();
        next_bad.extend(bp);
        next_bad.sort_unstable();
        next_bad.dedup();
        // Commit the set-aside only with a fit that stands without it.
        match fit_once(&obs, &next_keep, geom, &next_bad, shape, false) {
            Some(next) => {
                f = next;
                keep = next_keep;
                bad = next_bad;
            }
            None => break,
        }
    }
    // Positions and odometer more than three standard errors apart: the
    // receiver's speeds lag differently from its positions (a speed from
    // the chord to the previous fix lags half a second more; a filtered
    // one, more still). The stamp delay is the positions'; the odometer
    // keeps its own lag, reported beside it.
    if f.disagreement.is_some_and(|d| d > DISAGREEMENT_Z) {
        if let Some(apart) = fit_once(&obs, &keep, geom, &bad, shape, true) {
            f = apart;
        }
    }
    let p = f.design.p;
    let place_offsets = f
        .design
        .col
        .iter()
        .enumerate()
        .filter_map(|(place, c)| {
            let c = (*c)?;
            Some(PlaceOffset {
                place,
                offset_m: f.beta[c],
                sd_m: f.cov[c * p + c].sqrt(),
            })
        })
        .collect();
    let used: Vec<(PassObs, f64)> = f.resid_pos.iter().map(|&(i, r)| (obs[i], r)).collect();
    Some(LatencyModel {
        latency_s: f.beta[0],
        ci95_s: f.ci95_s,
        constant_m: f.beta[1],
        lane_offset_m: f.beta[2],
        place_offsets,
        wander: f.wander,
        odometer: OdometerFit {
            growth_m2ps: f.noise.q_m2ps,
            floor_sd_m: f.noise.c_m2.sqrt(),
        },
        from_positions: f.from_positions,
        from_odometer: f.from_odometer,
        odometer_lag_s: f.odometer_lag_s,
        disagreement: f.disagreement,
        misfit: f.misfit,
        used: used.len(),
        pairs_used: f.pairs.len(),
        set_aside: keep.iter().filter(|k| !**k).count(),
        inner: Inner {
            used,
            cov: f.cov,
            col: f.design.col,
            noise: Some(f.noise),
            bends: f.design.bends.iter().map(|b| (b.0, f.beta[b.1])).collect(),
            set_aside: obs
                .iter()
                .zip(&keep)
                .filter(|(_, k)| !**k)
                .map(|(o, _)| o.id)
                .collect(),
        },
    })
}

/// One latency for several captures of the same receiver: the captures'
/// estimates weighted by their variances (each interval's half-width over
/// 1.96), the interval widened by their scatter when it exceeds what the
/// intervals allow. `(τ, 95 % interval)`; one capture's own when there is
/// one.
pub fn pool(estimates: &[(f64, [f64; 2])]) -> Option<(f64, [f64; 2])> {
    let ok: Vec<(f64, f64)> = estimates
        .iter()
        .map(|(v, ci)| (*v, (ci[1] - ci[0]) / (2.0 * 1.959_964)))
        .filter(|(v, se)| v.is_finite() && *se > 0.0 && se.is_finite())
        .collect();
    match ok.len() {
        0 => None,
        // One capture's own estimate, its interval exactly as reported.
        1 => estimates
            .iter()
            .find(|(v, ci)| v.is_finite() && ci[1] > ci[0] && (ci[1] - ci[0]).is_finite())
            .copied(),
        n => {
            let w: f64 = ok.iter().map(|(_, se)| 1.0 / (se * se)).sum();
            let m = ok.iter().map(|(v, se)| v / (se * se)).sum::<f64>() / w;
            let chi2: f64 = ok.iter().map(|(v, se)| ((v - m) / se).powi(2)).sum();
            let birge = (chi2 / (n - 1) as f64).sqrt().max(1.0);
            let h = 1.959_964 * birge / w.sqrt();
            Some((m, [m - h, m + h]))
        }
    }
}

#[cfg(test)]
mod tests;
