//! GPS output latency from the alignment shifts of a capture's passes
//! ([`fit_latency`], [`LatencyFit`], [`ShiftObs`]).
//!
//! A receiver that stamps its fixes `τ` late places every window `v·τ`
//! too late along the drive; the antenna's place on the car and the
//! catalogue's position error add a shift that does not depend on speed
//! (the catalogue's error changes sign with the direction of travel). So
//! `shift = τ·v + c_g`, with one constant per (place, direction) group when
//! the passes allow it (fixed effects: τ from the speed spread inside each
//! group), else one constant for the capture.

use serde::Serialize;

/// One aligned pass: its speed and the shift alignment found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShiftObs {
    /// Pass speed, m/s.
    pub speed_mps: f64,
    /// Distance the GPS window lies ahead of the aligned one, m.
    pub shift_m: f64,
    /// Group: place index × 2 + direction (0 forward, 1 backward).
    pub group: usize,
    /// Logger time of the pass, s.
    pub t_s: f64,
    /// Unit vector of travel (east, north).
    pub dir_en: (f64, f64),
}

/// The fitted model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LatencyFit {
    /// Latency τ, s.
    pub latency_s: f64,
    /// 95 % confidence interval of τ, s.
    pub ci95_s: [f64; 2],
    /// Mean constant shift, m.
    pub constant_m: f64,
    /// Constant per group (fixed effects), `(group, c)`; empty for pooled.
    pub group_constants_m: Vec<(usize, f64)>,
    /// Residual standard deviation, m.
    pub residual_sd_m: f64,
    /// Passes used (after outlier removal).
    pub used: usize,
    /// `fixed_effects` or `pooled`.
    pub model: &'static str,
}

impl LatencyFit {
    /// The shift the model predicts for a pass, m.
    pub fn predict_m(&self, speed_mps: f64, group: usize) -> f64 {
        let c = self
            .group_constants_m
            .iter()
            .find(|(g, _)| *g == group)
            .map_or(self.constant_m, |(_, c)| *c);
        self.latency_s * speed_mps + c
    }
}

/// Two-sided 97.5 % point of Student's t with `dof` degrees of freedom.
pub fn t975(dof: usize) -> f64 {
    const T: [f64; 10] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    ];
    if dof == 0 {
        return f64::INFINITY;
    }
    if dof <= 10 {
        return T[dof - 1];
    }
    // Cornish–Fisher expansion about the normal quantile.
    let (z, n) = (1.959_964_f64, dof as f64);
    z + (z.powi(3) + z) / (4.0 * n)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
}

struct Ols {
    /// Shift per speed: the latency, s.
    slope_s: f64,
    intercepts: Vec<(usize, f64)>,
    resid: Vec<f64>,
    /// Sum of squared speed deviations, (m/s)².
    sxx_m2ps2: f64,
    dof: usize,
}

/// Least squares of shift on speed, with an intercept per group
/// (`grouped`) or one for all.
fn ols(obs: &[ShiftObs], grouped: bool) -> Option<Ols> {
    let key = |o: &ShiftObs| if grouped { o.group } else { 0 };
    let mut groups: Vec<usize> = obs.iter().map(key).collect();
    groups.sort_unstable();
    groups.dedup();
    let mean_of = |g: usize, f: &dyn Fn(&ShiftObs) -> f64| {
        let m: Vec<f64> = obs.iter().filter(|o| key(o) == g).map(f).collect();
        m.iter().sum::<f64>() / m.len() as f64
    };
    let means: Vec<(usize, f64, f64)> = groups
        .iter()
        .map(|&g| (g, mean_of(g, &|o| o.speed_mps), mean_of(g, &|o| o.shift_m)))
        .collect();
    let m = |o: &ShiftObs| means.iter().find(|x| x.0 == key(o)).map(|x| (x.1, x.2));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for o in obs {
        let (mv, ms) = m(o)?;
        sxx += (o.speed_mps - mv).powi(2);
        sxy += (o.speed_mps - mv) * (o.shift_m - ms);
    }
    let dof = obs.len().checked_sub(groups.len() + 1)?;
    if dof == 0 || sxx.is_nan() || sxx <= 1e-9 {
        return None;
    }
    let slope = sxy / sxx;
    let intercepts: Vec<(usize, f64)> = means
        .iter()
        .map(|&(g, mv, ms)| (g, ms - slope * mv))
        .collect();
    let resid = obs
        .iter()
        .map(|o| {
            let (mv, ms) = m(o).unwrap_or((0.0, 0.0));
            o.shift_m - ms - slope * (o.speed_mps - mv)
        })
        .collect();
    Some(Ols {
        slope_s: slope,
        intercepts,
        resid,
        sxx_m2ps2: sxx,
        dof,
    })
}

fn fit_once(obs: &[ShiftObs]) -> Option<(Ols, bool)> {
    // Fixed effects need speed spread within groups and spare dof.
    if let Some(f) = ols(obs, true).filter(|f| f.dof >= 3) {
        return Some((f, true));
    }
    ols(obs, false).map(|f| (f, false))
}

/// One generalised least-squares fit.
struct Gls {
    /// The latency, s.
    slope_s: f64,
    /// Its standard error, s.
    se_s: f64,
    ints: Vec<(usize, f64)>,
    dof: usize,
    /// Log likelihood (dimensionless).
    ll: f64,
    /// Residual standard deviation of the shifts, m.
    sd_m: f64,
}

/// Generalised least squares of shift on `[speed, group constants]` with
/// the exponential covariance: time constant `tau_s`, correlation `rho`
/// (dimensionless) at zero lag.
fn gls(obs: &[ShiftObs], groups: &[usize], tau_s: f64, rho: f64) -> Option<Gls> {
    use nalgebra::{DMatrix, DVector};
    let n = obs.len();
    let p = 1 + groups.len();
    if n <= p {
        return None;
    }
    let v = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            return 1.0;
        }
        let (a, b) = (&obs[i], &obs[j]);
        let cos = a.dir_en.0 * b.dir_en.0 + a.dir_en.1 * b.dir_en.1;
        rho * (-(a.t_s - b.t_s).abs() / tau_s).exp() * cos
    });
    let chol = v.cholesky()?;
    let x = DMatrix::from_fn(n, p, |i, k| match k {
        0 => obs[i].speed_mps,
        _ => f64::from(u8::from(obs[i].group == groups[k - 1] || groups.len() == 1)),
    });
    let y = DVector::from_iterator(n, obs.iter().map(|o| o.shift_m));
    let l = chol.l();
    let xw = l.solve_lower_triangular(&x)?;
    let yw = l.solve_lower_triangular(&y)?;
    let xtx = xw.transpose() * &xw;
    let xtx_inv = xtx.try_inverse()?;
    let beta = &xtx_inv * (xw.transpose() * &yw);
    let r = &yw - &xw * &beta;
    let rss = r.dot(&r);
    let dof = n - p;
    let logdet: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
    let ll = -0.5 * n as f64 * (rss / n as f64).ln() - logdet;
    let s2 = rss / dof as f64;
    let se = (s2 * xtx_inv[(0, 0)]).sqrt();
    let ints = groups
        .iter()
        .enumerate()
        .map(|(k, &g)| (g, beta[k + 1]))
        .collect();
    Some(Gls {
        slope_s: beta[0],
        se_s: se,
        ints,
        dof,
        ll,
        sd_m: s2.sqrt(),
    })
}

/// The observations whose residual is within 4 robust sigmas (1.4826 ×
/// median |residual|, at least `floor_m`).
fn drop_outliers(kept: &[ShiftObs], resid: &[f64], floor_m: f64) -> Vec<ShiftObs> {
    let mut a: Vec<f64> = resid.iter().map(|r| r.abs()).collect();
    a.sort_by(f64::total_cmp);
    let sigma = (1.4826 * a[a.len() / 2]).max(floor_m);
    kept.iter()
        .zip(resid)
        .filter(|(_, r)| r.abs() <= 4.0 * sigma)
        .map(|(o, _)| *o)
        .collect()
}

/// Fit latency and constant shift, dropping passes whose residual exceeds
/// 4 robust sigmas (a wrong alignment peak), twice.
pub fn fit_latency(obs: &[ShiftObs]) -> Option<LatencyFit> {
    let mut kept: Vec<ShiftObs> = obs.to_vec();
    for _ in 0..2 {
        let (f, _) = fit_once(&kept)?;
        let next = drop_outliers(&kept, &f.resid, 0.05);
        if next.len() == kept.len() {
            break;
        }
        kept = next;
    }
    let (f, grouped) = fit_once(&kept)?;
    let mut groups: Vec<usize> = kept.iter().map(|o| o.group).collect();
    groups.sort_unstable();
    groups.dedup();
    if !grouped {
        groups.truncate(1);
    }
    // Correlated GPS errors: best (T, ρ) by profile likelihood; ρ = 0 is OLS.
    let mut best: Option<Gls> = None;
    for (tau, rho) in [
        (30.0, 0.0),
        (15.0, 0.6),
        (30.0, 0.6),
        (30.0, 0.9),
        (60.0, 0.9),
        (120.0, 0.9),
    ] {
        if let Some(g) = gls(&kept, &groups, tau, rho) {
            if best.as_ref().is_none_or(|b| g.ll > b.ll) {
                best = Some(g);
            }
        }
    }
    let (slope, se, ints, dof, sd) = match best {
        Some(g) => (g.slope_s, g.se_s, g.ints, g.dof, g.sd_m),
        None => {
            let rss: f64 = f.resid.iter().map(|r| r * r).sum();
            let sd = (rss / f.dof as f64).sqrt();
            (f.slope_s, sd / f.sxx_m2ps2.sqrt(), f.intercepts, f.dof, sd)
        }
    };
    let h = t975(dof) * se;
    let constant_m = ints.iter().map(|x| x.1).sum::<f64>() / ints.len().max(1) as f64;
    Some(LatencyFit {
        latency_s: slope,
        ci95_s: [slope - h, slope + h],
        constant_m,
        group_constants_m: if grouped { ints } else { Vec::new() },
        residual_sd_m: sd,
        used: kept.len(),
        model: if grouped { "fixed_effects" } else { "pooled" },
    })
}

/// Two aligned passes in a row: how far the GPS distance (the integral of
/// its Doppler speeds) says the car went between their true window starts,
/// and the pass speeds. A receiver `τ` late integrates the speed of `τ`
/// earlier, so the GPS distance between the two instants is the true one
/// less `τ·(v_j − v_i)`: the true distance (catalogue, antenna and its
/// errors all cancel or are constant) is one constant per pair of places
/// and directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairObs {
    /// GPS distance from the first window start to the second, m.
    pub gps_distance_m: f64,
    /// Speed at the first, m/s.
    pub v_first_mps: f64,
    /// Speed at the second, m/s.
    pub v_second_mps: f64,
    /// Group: the two places and directions.
    pub group: usize,
}

/// Latency from consecutive pass pairs ([`PairObs`]): least squares of the
/// GPS distance on `−(v_j − v_i)` with a constant per group, pairs more
/// than 4 robust σ off dropped (twice). `(τ, 95 % CI, residual sd m, used)`.
pub fn latency_from_pairs(obs: &[PairObs]) -> Option<(f64, [f64; 2], f64, usize)> {
    let as_shift: Vec<ShiftObs> = obs
        .iter()
        .map(|o| ShiftObs {
            speed_mps: o.v_first_mps - o.v_second_mps,
            shift_m: o.gps_distance_m,
            group: o.group,
            t_s: 0.0,
            dir_en: (1.0, 0.0),
        })
        .collect();
    let mut kept = as_shift;
    let mut f = ols(&kept, true)?;
    for _ in 0..2 {
        let next = drop_outliers(&kept, &f.resid, 0.02);
        if next.len() == kept.len() {
            break;
        }
        kept = next;
        f = ols(&kept, true)?;
    }
    if f.dof < 3 {
        return None;
    }
    let rss: f64 = f.resid.iter().map(|r| r * r).sum();
    let sd = (rss / f.dof as f64).sqrt();
    let h = t975(f.dof) * sd / f.sxx_m2ps2.sqrt();
    Some((f.slope_s, [f.slope_s - h, f.slope_s + h], sd, kept.len()))
}

/// Refit the per-group constants of `fit` with the latency fixed at `tau_s`
/// (from [`latency_from_pairs`]), keeping the pairs' interval `ci95` (s).
pub fn with_latency(fit: &LatencyFit, obs: &[ShiftObs], tau_s: f64, ci95: [f64; 2]) -> LatencyFit {
    let mut groups: Vec<usize> = obs.iter().map(|o| o.group).collect();
    groups.sort_unstable();
    groups.dedup();
    let resid_of = |o: &ShiftObs| o.shift_m - tau_s * o.speed_mps;
    let mean = |g: Option<usize>| {
        let v: Vec<f64> = obs
            .iter()
            .filter(|o| g.is_none_or(|g| o.group == g))
            .map(resid_of)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let grouped = !fit.group_constants_m.is_empty();
    let ints: Vec<(usize, f64)> = if grouped {
        groups.iter().map(|&g| (g, mean(Some(g)))).collect()
    } else {
        Vec::new()
    };
    let c_all = mean(None);
    let pred = |o: &ShiftObs| ints.iter().find(|x| x.0 == o.group).map_or(c_all, |x| x.1);
    let rss: f64 = obs.iter().map(|o| (resid_of(o) - pred(o)).powi(2)).sum();
    let dof = obs.len().saturating_sub(ints.len().max(1)).max(1);
    LatencyFit {
        latency_s: tau_s,
        ci95_s: ci95,
        constant_m: if grouped {
            ints.iter().map(|x| x.1).sum::<f64>() / ints.len().max(1) as f64
        } else {
            c_all
        },
        group_constants_m: ints,
        residual_sd_m: (rss / dof as f64).sqrt(),
        used: obs.len(),
        model: "distance_pairs",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_printed_table() {
        // Student t 0.975 quantiles (any statistics table): 20 -> 2.086,
        // 30 -> 2.042, 60 -> 2.000.
        assert!((t975(20) - 2.086).abs() < 0.002);
        assert!((t975(30) - 2.042).abs() < 0.002);
        assert!((t975(60) - 2.000).abs() < 0.002);
        assert_eq!(t975(3), 3.182);
    }

    #[test]
    fn exact_line_gives_exact_latency_with_group_constants() {
        // τ = 0.7 s; group 0 offset +1.2 m, group 1 −0.4 m.
        let obs: Vec<ShiftObs> = [(5.0, 0), (8.0, 0), (11.0, 0), (6.0, 1), (9.0, 1), (13.0, 1)]
            .iter()
            .map(|&(v, g)| ShiftObs {
                speed_mps: v,
                shift_m: 0.7 * v + if g == 0 { 1.2 } else { -0.4 },
                group: g,
                t_s: v * 100.0,
                dir_en: (1.0, 0.0),
            })
            .collect();
        let f = fit_latency(&obs).unwrap();
        assert_eq!(f.model, "fixed_effects");
        assert!((f.latency_s - 0.7).abs() < 1e-9);
        assert!((f.predict_m(10.0, 1) - 6.6).abs() < 1e-9);
    }

    #[test]
    fn an_outlier_is_dropped() {
        let mut obs: Vec<ShiftObs> = (0..10)
            .map(|i| {
                let v = 5.0 + i as f64;
                ShiftObs {
                    speed_mps: v,
                    shift_m: 0.3 * v + 0.5 + 0.01 * ((i * 7 % 5) as f64 - 2.0),
                    group: 0,
                    t_s: 100.0 * i as f64,
                    dir_en: (1.0, 0.0),
                }
            })
            .collect();
        obs[4].shift_m += 6.0; // a peak one rail pair off
        let f = fit_latency(&obs).unwrap();
        assert_eq!(f.used, 9);
        assert!((f.latency_s - 0.3).abs() < 0.01);
        assert!(f.ci95_s[0] < f.latency_s && f.latency_s < f.ci95_s[1]);
    }

    #[test]
    fn too_few_passes_give_none() {
        let o = ShiftObs {
            speed_mps: 5.0,
            shift_m: 1.0,
            group: 0,
            t_s: 0.0,
            dir_en: (1.0, 0.0),
        };
        assert!(fit_latency(&[o, o]).is_none());
        assert!(fit_latency(&[]).is_none());
    }
}
