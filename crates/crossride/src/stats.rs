//! The statistics every stage shares: medians, RMS, grouping by gaps, and
//! the summary of Monte Carlo samples (mean, SD, percentiles and the
//! one-sample Kolmogorov–Smirnov normality test the paper reports).
//!
//! The KS test here is the *plain* one with the mean and SD estimated from the
//! sample (what SPSS's "One-Sample Kolmogorov-Smirnov Test" prints without the
//! Lilliefors correction, the likeliest reading of the paper): the statistic
//! `D = sup |F_n − Φ((x − x̄)/s)|` is referred to the Kolmogorov distribution
//! with Stephens' small-sample factor `√n + 0.12 + 0.11/√n`. Estimating the
//! parameters makes this p-value conservative (too large); [`Summary`] also
//! carries D so a Lilliefors table can be applied.

use serde::Serialize;

/// The median (the mean of the two middle values for an even count), as
/// numpy's `median`; `None` for an empty sample. Reorders `x`.
pub fn median(x: &mut [f64]) -> Option<f64> {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(x[n / 2]),
        _ => Some(0.5 * (x[n / 2 - 1] + x[n / 2])),
    }
}

/// The high median: the larger of the two middle values for an even count
/// (Python's `statistics.median_high`), always a member of the sample;
/// `None` for an empty sample. Reorders `x`.
pub fn median_high(x: &mut [f64]) -> Option<f64> {
    x.sort_by(f64::total_cmp);
    x.get(x.len() / 2).copied()
}

/// Root mean square; 0 for an empty slice.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// `x` when finite.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Groups of indices of `values` sorted ascending, a new group wherever the
/// step to the next value exceeds `gap` (the speed groups of a drive that
/// repeats each place at a few nominal speeds: `gap` 4 km/h).
pub fn groups_by_gap(values: &[f64], gap: f64) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|a, b| values[*a].total_cmp(&values[*b]));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in idx {
        match groups.last_mut() {
            Some(g) if values[i] - values[g[g.len() - 1]] <= gap => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    groups
}

/// Summary of a sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Sample size.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n − 1).
    pub sd: f64,
    /// 5th percentile (linear interpolation, numpy's default).
    pub p05: f64,
    /// 95th percentile.
    pub p95: f64,
    /// KS statistic D against a normal with the sample's mean and SD.
    pub ks_d: f64,
    /// Plain KS p-value of D (see the module note; NaN for n < 3 or SD ≈ 0).
    pub ks_p_value: f64,
}

/// Summarise `x` (empty input gives NaNs).
pub fn summarize(x: &[f64]) -> Summary {
    let n = x.len();
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let sd = if n > 1 {
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    // A (numerically) constant sample has no distribution to test.
    let (ks_d, ks_p_value) = if n >= 3 && sd > 1e-12 * mean.abs() {
        let d = ks_statistic_normal(&s, mean, sd);
        (d, kolmogorov_q((nf.sqrt() + 0.12 + 0.11 / nf.sqrt()) * d))
    } else {
        (f64::NAN, f64::NAN)
    };
    Summary {
        n,
        mean,
        sd,
        p05: percentile_sorted(&s, 5.0),
        p95: percentile_sorted(&s, 95.0),
        ks_d,
        ks_p_value,
    }
}

/// `x` at the fractional index `pos` ≥ 0, linear between neighbours; the
/// last value at or beyond the end. `x` must not be empty.
pub fn interpolate_at(x: &[f64], pos: f64) -> f64 {
    let k = pos.floor() as usize;
    let f = pos - k as f64;
    if k + 1 >= x.len() {
        x[x.len() - 1]
    } else {
        x[k] + f * (x[k + 1] - x[k])
    }
}

/// Seeded bootstrap 95 % interval of an estimate over `n` items: `boot`
/// resamples of `n` indices drawn with replacement from `rng`, `estimate`
/// of each, the 2.5 and 97.5 percentiles; `[at, at]` with fewer than two
/// resamples.
pub fn bootstrap_ci95(
    n: usize,
    boot: usize,
    rng: &mut crate::rng::Stream,
    at: f64,
    mut estimate: impl FnMut(&[usize]) -> f64,
) -> [f64; 2] {
    let mut ks: Vec<f64> = (0..boot)
        .map(|_| {
            let idx: Vec<usize> = (0..n)
                .map(|_| (rng.uniform() * n as f64) as usize % n)
                .collect();
            estimate(&idx)
        })
        .collect();
    ks.sort_by(f64::total_cmp);
    if ks.len() >= 2 {
        [percentile_sorted(&ks, 2.5), percentile_sorted(&ks, 97.5)]
    } else {
        [at, at]
    }
}

/// Percentile `q` (0–100) of sorted data, linear interpolation between order
/// statistics (numpy `percentile` default).
pub fn percentile_sorted(s: &[f64], q: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    interpolate_at(s, q / 100.0 * (s.len() - 1) as f64)
}

fn ks_statistic_normal(sorted: &[f64], mean: f64, sd: f64) -> f64 {
    let n = sorted.len() as f64;
    sorted
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let f = normal_cdf((v - mean) / sd);
            (f - i as f64 / n).max((i + 1) as f64 / n - f)
        })
        .fold(0.0, f64::max)
}

/// Kolmogorov's survival function Q(λ) = 2 Σ (−1)^{j−1} e^{−2j²λ²}.
pub fn kolmogorov_q(lambda: f64) -> f64 {
    if lambda < 0.2 {
        return 1.0;
    }
    let mut sum = 0.0;
    for j in 1..=100 {
        let term = (-2.0 * (j * j) as f64 * lambda * lambda).exp();
        sum += if j % 2 == 1 { term } else { -term };
        if term < 1e-12 {
            break;
        }
    }
    (2.0 * sum).clamp(0.0, 1.0)
}

/// Standard normal CDF (via the complementary error function, |error| < 1.2e-7).
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Complementary error function (Numerical Recipes' Chebyshev fit, fractional
/// error below 1.2e-7 everywhere).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398
                                + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn medians_of_odd_even_and_empty_samples() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median_high(&mut [4.0, 1.0, 3.0, 2.0]), Some(3.0));
        assert_eq!(median_high(&mut [5.0]), Some(5.0));
        assert_eq!(median(&mut []), None);
        assert_eq!(median_high(&mut []), None);
    }

    #[test]
    fn rms_and_groups() {
        assert_eq!(rms(&[]), 0.0);
        assert!((rms(&[3.0, -4.0]) - (12.5f64).sqrt()).abs() < 1e-15);
        let g = groups_by_gap(&[30.0, 10.5, 31.0, 9.0, 50.0, 12.0], 4.0);
        assert_eq!(g, vec![vec![3, 1, 5], vec![0, 2], vec![4]]);
        assert_eq!(groups_by_gap(&[], 4.0), Vec::<Vec<usize>>::new());
    }

    use super::*;
    use crate::rng::Stream;

    #[test]
    fn normal_cdf_matches_printed_tables() {
        // Abramowitz & Stegun Table 26.1.
        assert!((normal_cdf(1.96) - 0.9750021).abs() < 2e-7);
        assert!((normal_cdf(-1.0) - 0.1586553).abs() < 2e-7);
        assert!((normal_cdf(0.0) - 0.5).abs() < 2e-7);
    }

    #[test]
    fn kolmogorov_critical_values() {
        // Published asymptotic critical values: λ = 1.358 at 5 %, 1.628 at 1 %.
        assert!((kolmogorov_q(1.358) - 0.05).abs() < 0.001);
        assert!((kolmogorov_q(1.628) - 0.01).abs() < 0.0005);
    }

    #[test]
    fn percentiles_follow_numpy() {
        let s = [1.0, 2.0, 3.0, 4.0, 5.0];
        // numpy.percentile([1,2,3,4,5], [5, 95]) = [1.2, 4.8]
        assert!((percentile_sorted(&s, 5.0) - 1.2).abs() < 1e-12);
        assert!((percentile_sorted(&s, 95.0) - 4.8).abs() < 1e-12);
        let m = summarize(&s);
        assert!((m.sd - 2.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn ks_accepts_normal_and_rejects_uniform_squared() {
        let mut st = Stream::new(4, 0);
        let normal: Vec<f64> = (0..500).map(|_| st.normal()).collect();
        assert!(summarize(&normal).ks_p_value > 0.05);
        let skewed: Vec<f64> = (0..500).map(|_| st.uniform().powi(4)).collect();
        assert!(summarize(&skewed).ks_p_value < 0.001);
    }
}
