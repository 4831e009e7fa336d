//! FFT plans kept per thread.
//!
//! Planning a length that is not a product of small primes (a crossing
//! window's samples, a pass's record) builds Rader's or Bluestein's tables,
//! which costs more than the transform itself; the calibration asks for the
//! same few lengths for every simulated run. Each thread keeps the plans it
//! used last, [`KEPT`] of them: every pass's record has a length of its own,
//! and a planner that kept them all would hold a table per pass of a
//! four-hour day. A plan is made by a fresh planner, as before, so the
//! transforms are the same.
use rustfft::{Fft, FftDirection, FftPlanner};
use std::cell::RefCell;
use std::sync::Arc;

/// Plans kept per thread.
pub const KEPT: usize = 32;

type Kept = Vec<(usize, FftDirection, Arc<dyn Fft<f64>>)>;

thread_local! {
    static PLANS: RefCell<Kept> = const { RefCell::new(Vec::new()) };
}

fn plan(n: usize, direction: FftDirection) -> Arc<dyn Fft<f64>> {
    PLANS.with(|kept| {
        let mut kept = kept.borrow_mut();
        // most recently used first
        if let Some(i) = kept.iter().position(|(m, d, _)| *m == n && *d == direction) {
            let hit = kept.remove(i);
            let fft = hit.2.clone();
            kept.insert(0, hit);
            return fft;
        }
        let fft = FftPlanner::new().plan_fft(n, direction);
        kept.truncate(KEPT - 1);
        kept.insert(0, (n, direction, fft.clone()));
        fft
    })
}

/// The forward transform of length `n`.
pub fn forward(n: usize) -> Arc<dyn Fft<f64>> {
    plan(n, FftDirection::Forward)
}

/// The inverse (unnormalised) transform of length `n`.
pub fn inverse(n: usize) -> Arc<dyn Fft<f64>> {
    plan(n, FftDirection::Inverse)
}

#[cfg(test)]
mod tests {
    use rustfft::num_complex::Complex64;

    #[test]
    fn a_kept_plan_transforms_as_a_fresh_one() {
        for n in [64, 1000, 1301, 2311, 4099] {
            let x: Vec<Complex64> = (0..n)
                .map(|i| Complex64::new((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos()))
                .collect();
            let mut fresh = x.clone();
            rustfft::FftPlanner::<f64>::new()
                .plan_fft_forward(n)
                .process(&mut fresh);
            for _ in 0..2 {
                let mut kept = x.clone();
                super::forward(n).process(&mut kept);
                assert_eq!(kept, fresh, "length {n}");
            }
            // evicted and planned again: the same transform
            for m in 1..=super::KEPT {
                super::forward(10_000 + m);
            }
            assert!(super::PLANS.with(|k| k.borrow().len()) == super::KEPT);
            let mut again = x.clone();
            super::forward(n).process(&mut again);
            assert_eq!(again, fresh, "length {n} planned again");
            let mut back = fresh.clone();
            super::inverse(n).process(&mut back);
            for (a, b) in back.iter().zip(&x) {
                assert!((a / n as f64 - b).norm() < 1e-12, "length {n}");
            }
        }
    }
}
