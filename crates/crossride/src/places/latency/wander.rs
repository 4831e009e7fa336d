//! The GPS position error as what it is: a wander correlated in time.
//!
//! Each horizontal axis of the error is a first-order Gauss–Markov process
//! (standard deviation `σ`, time constant `T`); a pass sees its projection on
//! the direction of travel, plus an independent part (the alignment, the
//! catalogue's digitising) of variance `r·σ²`. Generalised least squares
//! under that covariance runs as a Kalman filter over the passes in time
//! order: its innovations, divided by their standard deviations, are the
//! whitened rows, and the same gains whiten every column of the design, so
//! one pass costs O(p) whatever the day's length. `T` and `r` are chosen by
//! restricted maximum likelihood over a grid; `σ²` is profiled out.

use super::solve::{solve, Rows, Solution};
use serde::Serialize;

/// The wander's size and memory, as the capture shows them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Wander {
    /// Standard deviation of the position error per horizontal axis, m.
    pub sd_m: f64,
    /// Its time constant, s.
    pub tau_s: f64,
    /// Standard deviation of the part independent from pass to pass, m.
    pub independent_sd_m: f64,
}

/// One row before whitening: logger time, unit vector of travel (east,
/// north), design and value.
#[derive(Clone, Debug)]
pub struct Row {
    /// Logger time, s (rows in increasing order).
    pub t_s: f64,
    /// Direction of travel, unit (east, north).
    pub u_en: (f64, f64),
    /// Design row.
    pub x: Vec<f64>,
    /// Observed value, m.
    pub y: f64,
}

/// The rows whitened under wander `tau_s` with independent share `r`
/// (σ² = 1), and `Σ ln F` (the innovations' log variances).
pub fn whiten(rows: &[Row], p: usize, tau_s: f64, r: f64) -> (Rows, f64) {
    let mut out = Rows::new(p);
    // State means per column (value first, then the design), east and north.
    let mut me = vec![0.0; p + 1];
    let mut mn = vec![0.0; p + 1];
    // State covariance [ee, en, nn], σ² = 1.
    let (mut pee, mut pen, mut pnn) = (1.0, 0.0, 1.0);
    let mut sum_ln_f = 0.0;
    let mut t_prev: Option<f64> = None;
    let mut xw = vec![0.0; p];
    for row in rows {
        let phi = t_prev.map_or(0.0, |t| (-(row.t_s - t).max(0.0) / tau_s).exp());
        let q = 1.0 - phi * phi;
        me.iter_mut().chain(mn.iter_mut()).for_each(|m| *m *= phi);
        pee = phi * phi * pee + q;
        pen *= phi * phi;
        pnn = phi * phi * pnn + q;
        let (ue, un) = row.u_en;
        let (pu_e, pu_n) = (pee * ue + pen * un, pen * ue + pnn * un);
        let f = ue * pu_e + un * pu_n + r;
        let sf = f.sqrt();
        let (ke, kn) = (pu_e / f, pu_n / f);
        let value = |k: usize, v: f64, me: &[f64], mn: &[f64]| v - (ue * me[k] + un * mn[k]);
        let ey = value(0, row.y, &me, &mn);
        me[0] += ke * ey;
        mn[0] += kn * ey;
        for j in 0..p {
            let e = value(j + 1, row.x[j], &me, &mn);
            xw[j] = e / sf;
            me[j + 1] += ke * e;
            mn[j + 1] += kn * e;
        }
        out.push(&xw, ey / sf);
        // P ← P − K uᵀP (Joseph form not needed: f ≥ r > 0).
        pee -= ke * pu_e;
        pen -= ke * pu_n;
        pnn -= kn * pu_n;
        sum_ln_f += f.ln();
        t_prev = Some(row.t_s);
    }
    (out, sum_ln_f)
}

/// A fit under the wander.
#[derive(Clone, Debug)]
pub struct WanderFit {
    /// The wander.
    pub wander: Wander,
    /// The solution with the rows whitened at σ² = 1 (so `cov` must be
    /// scaled by `sd_m²`).
    pub solution: Solution,
    /// Restricted log likelihood.
    pub reml: f64,
    /// Rows used.
    pub n: usize,
}

/// Time constants tried, s: a receiver's wander from a few seconds (fast
/// multipath) to minutes (slow ionospheric and orbit errors).
const TAU_GRID_S: [f64; 12] = [
    3.0, 5.0, 8.0, 12.0, 18.0, 27.0, 40.0, 60.0, 90.0, 135.0, 200.0, 300.0,
];
/// Independent shares tried (σ₀²/σ²).
const R_GRID: [f64; 6] = [0.003, 0.01, 0.03, 0.1, 0.3, 1.0];

/// GLS under the wander whose restricted likelihood is highest. `prior`
/// rows (already in metres over their standard deviation, e.g. a weak
/// prior on the catalogue offsets) are added unwhitened, scaled by the
/// wander's size as it is being estimated.
pub fn fit(rows: &[Row], p: usize, prior: &[(usize, f64)]) -> Option<WanderFit> {
    let n = rows.len();
    if n < p + 3 {
        return None;
    }
    let mut best: Option<WanderFit> = None;
    for &tau_s in &TAU_GRID_S {
        for &r in &R_GRID {
            let (w, sum_ln_f) = whiten(rows, p, tau_s, r);
            // Two passes: the prior's scale depends on σ, which the first
            // pass estimates.
            let mut sigma2: f64 = 1.0;
            let mut sol = None;
            for _ in 0..2 {
                let mut all = w.clone();
                for &(j, sd_m) in prior {
                    let mut x = vec![0.0; p];
                    x[j] = sigma2.sqrt() / sd_m;
                    all.push(&x, 0.0);
                }
                let Some(s) = solve(&all) else { break };
                sigma2 =
                    (s.resid[..n].iter().map(|e| e * e).sum::<f64>() / (n - p) as f64).max(1e-12);
                sol = Some(s);
            }
            let Some(s) = sol else { continue };
            let dof = (n - p) as f64;
            let reml = -0.5 * (dof * sigma2.ln() + sum_ln_f + s.logdet_xtx);
            if best.as_ref().is_none_or(|b| reml > b.reml) {
                let sd = sigma2.sqrt();
                best = Some(WanderFit {
                    wander: Wander {
                        sd_m: sd,
                        tau_s,
                        independent_sd_m: sd * r.sqrt(),
                    },
                    solution: s,
                    reml,
                    n,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    /// Brute-force GLS: the covariance written out and inverted.
    fn dense_gls(rows: &[Row], p: usize, tau_s: f64, r: f64) -> Vec<f64> {
        use nalgebra::{DMatrix, DVector};
        let n = rows.len();
        let v = DMatrix::from_fn(n, n, |i, j| {
            let (a, b) = (&rows[i], &rows[j]);
            let cos = a.u_en.0 * b.u_en.0 + a.u_en.1 * b.u_en.1;
            (-(a.t_s - b.t_s).abs() / tau_s).exp() * cos + if i == j { r } else { 0.0 }
        });
        let vi = v.try_inverse().unwrap();
        let x = DMatrix::from_fn(n, p, |i, k| rows[i].x[k]);
        let y = DVector::from_iterator(n, rows.iter().map(|r| r.y));
        let a = x.transpose() * &vi * &x;
        let b = x.transpose() * &vi * &y;
        (a.try_inverse().unwrap() * b).iter().copied().collect()
    }

    fn day(seed: u64, sd_m: f64, tau_s: f64, n: usize) -> Vec<Row> {
        let mut rng = Stream::new(seed, 1);
        let (mut we, mut wn) = (rng.normal_with(0.0, sd_m), rng.normal_with(0.0, sd_m));
        let mut t = 0.0;
        let mut out = Vec::new();
        for i in 0..n {
            let dt = if i % 6 == 0 {
                60.0
            } else {
                8.0 + 4.0 * rng.uniform()
            };
            let phi = (-dt / tau_s).exp();
            let k = sd_m * (1.0 - phi * phi).sqrt();
            we = phi * we + k * rng.normal();
            wn = phi * wn + k * rng.normal();
            t += dt;
            let b = 0.3_f64 + 0.1 * (i % 3) as f64;
            let sg = if (i / 6) % 2 == 0 { 1.0 } else { -1.0 };
            let u = (sg * b.sin(), sg * b.cos());
            let v = 3.0 + 11.0 * rng.uniform();
            out.push(Row {
                t_s: t,
                u_en: u,
                x: vec![v, 1.0],
                y: 0.7 * v + 1.5 + u.0 * we + u.1 * wn + 0.05 * rng.normal(),
            });
        }
        out
    }

    #[test]
    fn the_filter_gives_the_dense_gls_estimate() {
        let rows = day(3, 1.2, 30.0, 60);
        for (tau, r) in [(30.0, 0.01), (8.0, 0.3), (200.0, 0.003)] {
            let (w, _) = whiten(&rows, 2, tau, r);
            let fast = solve(&w).unwrap().beta;
            let slow = dense_gls(&rows, 2, tau, r);
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{fast:?} {slow:?}");
            }
        }
    }

    #[test]
    fn the_wander_is_recovered_from_the_passes() {
        // 400 passes over ~4 h: size within 20 %, time constant within a
        // factor 2 (a grid step is 1.5×).
        for (seed, sd, tau) in [(1, 1.5, 30.0), (2, 0.4, 60.0), (4, 1.0, 12.0)] {
            let rows = day(seed, sd, tau, 400);
            let f = fit(&rows, 2, &[]).unwrap();
            assert!(
                (f.wander.sd_m / sd - 1.0).abs() < 0.2,
                "{:?} vs {sd}",
                f.wander
            );
            assert!(
                f.wander.tau_s / tau < 2.0 && tau / f.wander.tau_s < 2.0,
                "{:?} vs {tau}",
                f.wander
            );
            assert!(
                (f.solution.beta[0] - 0.7).abs() < 0.05,
                "{:?}",
                f.solution.beta
            );
        }
    }
}
