//! Levenberg–Marquardt for least squares whose parameters are a few
//! shared ones and one of its own per block of residuals: the vehicle fit's
//! car parameters and one time shift per bump pass.
//!
//! The Jacobian of such a problem is an arrow: dense in the shared
//! columns, one column per block that is zero outside the block's rows.
//! A dense QR of it (MINPACK's way, the `levenberg-marquardt` crate, which
//! the tests keep as the reference) costs rows × (shared + blocks)² per
//! step, so a day with six times the bump passes took some forty times as
//! long. Here each step solves the damped normal equations by the Schur
//! complement of the blocks' own parameters: rows × shared², linear in
//! the drive.
//!
//! The damping is Marquardt's, scaled by the running largest diagonal of
//! JᵀJ (as MINPACK scales by the running largest column norms), with
//! Nielsen's update of the damping factor.

use nalgebra::{DMatrix, DVector};

/// Jacobian of residual blocks where block `i` depends on the shared
/// parameters and on its own parameter (number `shared + i`) only.
#[derive(Clone, Debug, Default)]
pub struct ArrowJacobian {
    /// Per block, per shared parameter: that column over the block's rows.
    pub shared: Vec<Vec<Vec<f64>>>,
    /// Per block: its own parameter's column over the block's rows.
    pub own: Vec<Vec<f64>>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl ArrowJacobian {
    /// The number of shared parameters.
    pub fn n_shared(&self) -> usize {
        self.shared.first().map_or(0, Vec::len)
    }

    /// The number of parameters, shared and own.
    pub fn n_params(&self) -> usize {
        self.n_shared() + self.own.len()
    }

    /// The number of residuals.
    pub fn rows(&self) -> usize {
        self.own.iter().map(Vec::len).sum()
    }

    /// JᵀJ by blocks: the shared columns' square (summed over the blocks),
    /// each block's shared columns against its own, each own column's
    /// square. The dense product's zeros are never multiplied.
    fn products(&self) -> (DMatrix<f64>, Vec<DVector<f64>>, Vec<f64>) {
        let nf = self.n_shared();
        let mut ff = DMatrix::zeros(nf, nf);
        for cols in &self.shared {
            for p in 0..nf {
                for q in 0..=p {
                    ff[(p, q)] += dot(&cols[p], &cols[q]);
                }
            }
        }
        for p in 0..nf {
            for q in 0..p {
                ff[(q, p)] = ff[(p, q)];
            }
        }
        let fo = self
            .shared
            .iter()
            .zip(&self.own)
            .map(|(cols, own)| DVector::from_iterator(nf, cols.iter().map(|c| dot(c, own))))
            .collect();
        let oo = self.own.iter().map(|o| dot(o, o)).collect();
        (ff, fo, oo)
    }

    /// JᵀJ, dense, assembled from [`ArrowJacobian::products`].
    pub fn jtj(&self) -> DMatrix<f64> {
        let nf = self.n_shared();
        let (ff, fo, oo) = self.products();
        let mut a = DMatrix::zeros(self.n_params(), self.n_params());
        a.view_mut((0, 0), (nf, nf)).copy_from(&ff);
        for (i, (h, o)) in fo.iter().zip(&oo).enumerate() {
            for p in 0..nf {
                a[(p, nf + i)] = h[p];
                a[(nf + i, p)] = h[p];
            }
            a[(nf + i, nf + i)] = *o;
        }
        a
    }

    /// Jᵀv for `v` in the blocks' rows.
    pub fn jt_mul(&self, v: &[Vec<f64>]) -> DVector<f64> {
        let nf = self.n_shared();
        let mut out = DVector::zeros(self.n_params());
        for (i, ((cols, own), vi)) in self.shared.iter().zip(&self.own).zip(v).enumerate() {
            for p in 0..nf {
                out[p] += dot(&cols[p], vi);
            }
            out[nf + i] = dot(own, vi);
        }
        out
    }

    /// The dense Jacobian, blocks stacked in order.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let nf = self.n_shared();
        let mut j = DMatrix::zeros(self.rows(), self.n_params());
        let mut start = 0;
        for (i, (cols, own)) in self.shared.iter().zip(&self.own).enumerate() {
            for (k, v) in own.iter().enumerate() {
                for p in 0..nf {
                    j[(start + k, p)] = cols[p][k];
                }
                j[(start + k, nf + i)] = *v;
            }
            start += own.len();
        }
        j
    }
}

/// The normal equations JᵀJ δ = −Jᵀr by blocks.
struct Normal {
    /// The shared parameters' block of JᵀJ.
    ff: DMatrix<f64>,
    /// Per block: the shared columns against its own.
    fo: Vec<DVector<f64>>,
    /// Per block: its own column's square.
    oo: Vec<f64>,
    /// The gradient Jᵀr, shared then own.
    g: Vec<f64>,
}

impl Normal {
    fn of(j: &ArrowJacobian, r: &[Vec<f64>]) -> Normal {
        let (ff, fo, oo) = j.products();
        let g = j.jt_mul(r).as_slice().to_vec();
        Normal { ff, fo, oo, g }
    }

    fn diagonal(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.ff.nrows())
            .map(|p| self.ff[(p, p)])
            .chain(self.oo.iter().copied())
    }

    /// The step δ of (JᵀJ + μ·diag(d)) δ = −Jᵀr: the shared parameters'
    /// Schur complement first, then each block's own parameter from them.
    /// `None` when the complement is not positive definite.
    fn damped_step(&self, d: &[f64], mu: f64) -> Option<Vec<f64>> {
        let nf = self.ff.nrows();
        let mut s = self.ff.clone();
        let mut rhs = DVector::from_iterator(nf, self.g[..nf].iter().map(|g| -g));
        let c: Vec<f64> = self
            .oo
            .iter()
            .enumerate()
            .map(|(i, o)| o + mu * d[nf + i])
            .collect();
        for p in 0..nf {
            s[(p, p)] += mu * d[p];
        }
        for (i, (h, ci)) in self.fo.iter().zip(&c).enumerate() {
            if *ci > 0.0 {
                s -= h * h.transpose() / *ci;
                rhs += h * (self.g[nf + i] / ci);
            }
        }
        // unit diagonal first: the car's log-parameters and the shifts
        // differ by orders of magnitude in their columns
        let scale: Vec<f64> = (0..nf).map(|p| s[(p, p)].max(0.0).sqrt()).collect();
        if scale.iter().any(|v| *v <= 0.0 || !v.is_finite()) {
            return None;
        }
        let scaled = DMatrix::from_fn(nf, nf, |p, q| s[(p, q)] / (scale[p] * scale[q]));
        let b = DVector::from_iterator(nf, (0..nf).map(|p| rhs[p] / scale[p]));
        let y = scaled.cholesky()?.solve(&b);
        let mut step: Vec<f64> = (0..nf).map(|p| y[p] / scale[p]).collect();
        let df = DVector::from_column_slice(&step);
        for (i, (h, ci)) in self.fo.iter().zip(&c).enumerate() {
            step.push(if *ci > 0.0 {
                (-self.g[nf + i] - h.dot(&df)) / ci
            } else {
                0.0
            });
        }
        Some(step)
    }
}

/// When [`minimize`] stops.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Most residual evaluations.
    pub max_evaluations: usize,
    /// Converged when an accepted step's actual and predicted relative
    /// reductions of the SSR are both at most this.
    pub ftol: f64,
    /// Converged when the scaled step is at most this relative to the
    /// scaled parameters.
    pub xtol: f64,
    /// Largest change of any one parameter in a step. A longer step is
    /// refused and the damping raised, as MINPACK's trust region bounds
    /// its steps: where the data hardly tell a direction, the undamped
    /// step along it is huge, and the model may not even be defined there
    /// (a car with a spring of 1e300 N/m).
    pub max_step: f64,
}

/// What [`minimize`] found.
#[derive(Clone, Debug)]
pub struct Minimum {
    /// The parameters, shared then own.
    pub x: Vec<f64>,
    /// The residual blocks at `x`.
    pub residuals: Vec<Vec<f64>>,
    /// The Jacobian at `x`.
    pub jacobian: ArrowJacobian,
    /// Residual evaluations made.
    pub evaluations: usize,
    /// Whether a tolerance was met (not the evaluation limit).
    pub converged: bool,
}

fn half_ssr(r: &[Vec<f64>]) -> f64 {
    0.5 * r.iter().flatten().map(|v| v * v).sum::<f64>()
}

/// Least squares from `x0` (`n_shared` shared parameters, then one per
/// block): `residuals(x)` gives the blocks, `jacobian(x, r)` their
/// Jacobian at `x` where the residuals are `r`. `None` when either fails
/// at `x0` or at an accepted point; a failing trial point is a rejected
/// step.
pub fn minimize<R, J>(
    x0: Vec<f64>,
    settings: &Settings,
    residuals: R,
    jacobian: J,
) -> Option<Minimum>
where
    R: Fn(&[f64]) -> Option<Vec<Vec<f64>>>,
    J: Fn(&[f64], &[Vec<f64>]) -> Option<ArrowJacobian>,
{
    let mut x = x0;
    let mut r = residuals(&x)?;
    let mut evaluations = 1;
    let mut f = half_ssr(&r);
    let mut j = jacobian(&x, &r)?;
    let mut n = Normal::of(&j, &r);
    // the damping's scale, never smaller than it was (MINPACK's rule)
    let mut d: Vec<f64> = n.diagonal().collect();
    let tiny = d.iter().fold(0.0f64, |m, v| m.max(*v)) * 1e-12;
    d.iter_mut().for_each(|v| *v = v.max(tiny));
    let mut mu = 1e-3;
    let mut nu = 2.0;
    let mut converged = false;
    while evaluations < settings.max_evaluations {
        if f == 0.0 || n.g.iter().all(|g| *g == 0.0) {
            converged = true;
            break;
        }
        let Some(step) = n.damped_step(&d, mu) else {
            mu *= nu;
            nu *= 2.0;
            if !mu.is_finite() {
                break;
            }
            continue;
        };
        let norm = |v: &[f64]| v.iter().zip(&d).map(|(a, s)| s * a * a).sum::<f64>().sqrt();
        let small = norm(&step) <= settings.xtol * norm(&x);
        if step
            .iter()
            .any(|v| v.abs() > settings.max_step || v.is_nan())
        {
            // counted as an evaluation, so that the loop ends
            evaluations += 1;
            mu *= nu;
            nu *= 2.0;
            if !mu.is_finite() {
                break;
            }
            continue;
        }
        // L(0) − L(δ) of the linear model, with (JᵀJ + μD)δ = −g
        let predicted: f64 = 0.5
            * step
                .iter()
                .zip(&d)
                .zip(&n.g)
                .map(|((s, dk), g)| s * (mu * dk * s - g))
                .sum::<f64>();
        let trial: Vec<f64> = x.iter().zip(&step).map(|(a, b)| a + b).collect();
        let rt = residuals(&trial);
        evaluations += 1;
        let ft = rt.as_ref().map_or(f64::INFINITY, |r| half_ssr(r));
        let rho = if predicted > 0.0 && ft.is_finite() {
            (f - ft) / predicted
        } else {
            -1.0
        };
        if rho > 0.0 {
            let actual = (f - ft) / f;
            let relative_predicted = predicted / f;
            x = trial;
            r = rt?;
            f = ft;
            j = jacobian(&x, &r)?;
            n = Normal::of(&j, &r);
            d.iter_mut()
                .zip(n.diagonal())
                .for_each(|(a, b)| *a = a.max(b));
            mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            nu = 2.0;
            if (actual <= settings.ftol && relative_predicted <= settings.ftol) || small {
                converged = true;
                break;
            }
        } else {
            // a step already below xtol that still does not lower the SSR:
            // the optimum to the tolerance
            if small {
                converged = true;
                break;
            }
            mu *= nu;
            nu *= 2.0;
            if !mu.is_finite() {
                break;
            }
        }
    }
    Some(Minimum {
        x,
        residuals: r,
        jacobian: j,
        evaluations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks `y_ik ≈ a·exp(−b·t_k) + c_i` with their own offsets `c_i`.
    struct Decays {
        t: Vec<f64>,
        y: Vec<Vec<f64>>,
    }

    impl Decays {
        fn new(truth: [f64; 2], offsets: &[f64]) -> Decays {
            let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.1).collect();
            let y = offsets
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    t.iter()
                        .enumerate()
                        .map(|(k, tk)| {
                            // a fixed wiggle for noise, different per block
                            let e = 0.01 * ((k * 7 + i * 3) as f64).sin();
                            truth[0] * (-truth[1] * tk).exp() + c + e
                        })
                        .collect()
                })
                .collect();
            Decays { t, y }
        }

        fn residuals(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
            Some(
                self.y
                    .iter()
                    .enumerate()
                    .map(|(i, yi)| {
                        yi.iter()
                            .zip(&self.t)
                            .map(|(y, t)| y - x[0] * (-x[1] * t).exp() - x[2 + i])
                            .collect()
                    })
                    .collect(),
            )
        }

        fn jacobian(&self, x: &[f64]) -> ArrowJacobian {
            let e: Vec<f64> = self.t.iter().map(|t| (-x[1] * t).exp()).collect();
            let da: Vec<f64> = e.iter().map(|v| -v).collect();
            let db: Vec<f64> = e.iter().zip(&self.t).map(|(v, t)| x[0] * t * v).collect();
            ArrowJacobian {
                shared: self
                    .y
                    .iter()
                    .map(|_| vec![da.clone(), db.clone()])
                    .collect(),
                own: self.y.iter().map(|_| vec![-1.0; self.t.len()]).collect(),
            }
        }
    }

    #[test]
    fn the_blockwise_products_are_the_dense_ones() {
        let p = Decays::new([2.0, 0.7], &[0.1, -0.3, 0.5]);
        let x = [1.5, 0.4, 0.0, 0.2, -0.1];
        let j = p.jacobian(&x);
        let r = p.residuals(&x).unwrap();
        let dense = j.to_dense();
        let flat = DVector::from_vec(r.concat());
        let want_jtj = dense.transpose() * &dense;
        let want_g = dense.transpose() * &flat;
        assert!((j.jtj() - &want_jtj).abs().max() < 1e-12 * want_jtj.abs().max());
        assert!((j.jt_mul(&r) - &want_g).abs().max() < 1e-12 * want_g.abs().max());
        // and the Schur step solves the damped dense system
        let n = Normal::of(&j, &r);
        let d: Vec<f64> = n.diagonal().collect();
        let mu = 0.3;
        let step = n.damped_step(&d, mu).unwrap();
        let mut a = want_jtj.clone();
        for (k, dk) in d.iter().enumerate() {
            a[(k, k)] += mu * dk;
        }
        let dense_step = a.lu().solve(&(-want_g)).unwrap();
        for (s, w) in step.iter().zip(dense_step.iter()) {
            assert!((s - w).abs() < 1e-9 * (1.0 + w.abs()), "{s} vs {w}");
        }
    }

    #[test]
    fn it_finds_the_least_squares_of_shared_and_own_parameters() {
        let offsets = [0.1, -0.3, 0.5, 0.05];
        let p = Decays::new([2.0, 0.7], &offsets);
        let settings = Settings {
            max_evaluations: 200,
            ftol: 1e-14,
            xtol: 1e-12,
            max_step: 10.0,
        };
        let m = minimize(
            vec![1.0, 0.2, 0.0, 0.0, 0.0, 0.0],
            &settings,
            |x| p.residuals(x),
            |x, _| Some(p.jacobian(x)),
        )
        .unwrap();
        assert!(m.converged);
        // at a least-squares point the gradient vanishes
        let g = m.jacobian.jt_mul(&m.residuals);
        assert!(g.abs().max() < 1e-8, "{g}");
        // and the truth is found to the noise's effect
        assert!(
            (m.x[0] - 2.0).abs() < 0.02 && (m.x[1] - 0.7).abs() < 0.02,
            "{:?}",
            m.x
        );
        for (i, c) in offsets.iter().enumerate() {
            assert!((m.x[2 + i] - c).abs() < 0.02, "{:?}", m.x);
        }
    }
}
