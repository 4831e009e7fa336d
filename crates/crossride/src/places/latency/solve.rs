//! Weighted least squares on rows already scaled to unit variance: the
//! normal equations by Cholesky (a dozen or two parameters, hundreds of
//! rows), and Student's t for the intervals.

use nalgebra::{DMatrix, DVector};

/// Rows `x·β ≈ y`, each already divided by its standard deviation.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    /// Parameters per row.
    pub p: usize,
    /// Design, row-major.
    pub x: Vec<f64>,
    /// Right-hand sides.
    pub y: Vec<f64>,
}

impl Rows {
    /// No rows of `p` parameters.
    pub fn new(p: usize) -> Rows {
        Rows {
            p,
            x: Vec::new(),
            y: Vec::new(),
        }
    }

    /// Append one row.
    pub fn push(&mut self, x: &[f64], y: f64) {
        debug_assert_eq!(x.len(), self.p);
        self.x.extend_from_slice(x);
        self.y.push(y);
    }

    /// Append every row of `other`.
    pub fn extend(&mut self, other: &Rows) {
        debug_assert_eq!(other.p, self.p);
        self.x.extend_from_slice(&other.x);
        self.y.extend_from_slice(&other.y);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }
}

/// A solved system.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Estimates.
    pub beta: Vec<f64>,
    /// `(XᵀX)⁻¹`: the covariance of `beta` when the rows have unit variance.
    pub cov: DMatrix<f64>,
    /// Residuals, one per row.
    pub resid: Vec<f64>,
    /// `ln det(XᵀX)`, for the restricted likelihood.
    pub logdet_xtx: f64,
}

impl Solution {
    /// Residual sum of squares.
    pub fn rss(&self) -> f64 {
        self.resid.iter().map(|r| r * r).sum()
    }
}

/// Least squares of `rows`; None when the normal matrix is singular.
pub fn solve(rows: &Rows) -> Option<Solution> {
    let (n, p) = (rows.len(), rows.p);
    if n < p || p == 0 {
        return None;
    }
    let x = DMatrix::from_row_slice(n, p, &rows.x);
    let y = DVector::from_column_slice(&rows.y);
    let xtx = x.transpose() * &x;
    let chol = xtx.clone().cholesky()?;
    let beta = chol.solve(&(x.transpose() * &y));
    let l = chol.l();
    let diag: Vec<f64> = (0..p).map(|i| l[(i, i)]).collect();
    let big = diag.iter().copied().fold(0.0, f64::max);
    // A pivot this small is round-off on a singular matrix.
    if diag.iter().any(|d| d.is_nan() || *d <= 1e-7 * big) {
        return None;
    }
    let logdet_xtx = 2.0 * (0..p).map(|i| l[(i, i)].ln()).sum::<f64>();
    if !logdet_xtx.is_finite() {
        return None;
    }
    let resid = (&y - &x * &beta).iter().copied().collect();
    Some(Solution {
        beta: beta.iter().copied().collect(),
        cov: chol.inverse(),
        resid,
        logdet_xtx,
    })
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
    fn a_line_through_points_is_found_with_its_textbook_covariance() {
        // y = 2 + 3x at x = 0, 1, 2, 3 plus residuals +1, -1, -1, +1:
        // the residuals are orthogonal to [1, x], so β is exact and
        // (XᵀX)⁻¹ = [[14, -6], [-6, 4]] / 20 by hand.
        let mut r = Rows::new(2);
        for (x, e) in [(0.0, 1.0), (1.0, -1.0), (2.0, -1.0), (3.0, 1.0)] {
            r.push(&[1.0, x], 2.0 + 3.0 * x + e);
        }
        let s = solve(&r).unwrap();
        assert!((s.beta[0] - 2.0).abs() < 1e-12 && (s.beta[1] - 3.0).abs() < 1e-12);
        assert!((s.cov[(0, 0)] - 0.7).abs() < 1e-12 && (s.cov[(0, 1)] + 0.3).abs() < 1e-12);
        assert!((s.rss() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_rank_deficient_design_is_refused() {
        let mut r = Rows::new(2);
        for x in [1.0, 2.0, 3.0] {
            r.push(&[x, 2.0 * x], x);
        }
        assert!(solve(&r).is_none());
    }
}
