//! The recorder's clock tied to the logger's ([`LoggerClock`]).
//!
//! The logger stamps its samples; the GPS receiver's sentences reach the
//! recorder on their own, unstamped. Each accelerometer block leaves the
//! logger once its last sample is taken, so its arrival on the recorder's
//! monotonic clock, `r`, comes after its end on the logger's, `e`:
//! `e ≤ a + b·r` for the line `t = a + b·r` that maps one clock on the
//! other (`b` is 1 live, N for a replay at N×). The slope is the least-
//! squares fit of the recent blocks; the offset is the tightest of their
//! bounds, `a = max(e − b·r)`: the least-delayed block, since network and
//! scheduling delays only ever add. A sentence arriving at `r` is stamped
//! `a + b·r`: late by its own transmission delay, which for a receiver
//! on the same machine is well under a millisecond at 9600 baud after the
//! line's last byte.
use std::collections::VecDeque;

/// Blocks the fit looks back over (60 s of 100-sample blocks at 1000 Hz):
/// long against scheduling jitter, short against the two clocks' drift.
pub const WINDOW_BLOCKS: usize = 600;

/// The line from the recorder's clock to the logger's, fitted from block
/// arrivals.
#[derive(Clone, Debug, Default)]
pub struct LoggerClock {
    /// (arrival on the recorder's clock, end on the logger's), s.
    points: VecDeque<(f64, f64)>,
}

impl LoggerClock {
    /// A block ending at logger time `end_s` arrived at `arrival_s`.
    pub fn observe(&mut self, arrival_s: f64, end_s: f64) {
        if !(arrival_s.is_finite() && end_s.is_finite()) {
            return;
        }
        // a logger restart (time going back) starts the fit again
        if self.points.back().is_some_and(|&(_, e)| end_s < e) {
            self.points.clear();
        }
        self.points.push_back((arrival_s, end_s));
        if self.points.len() > WINDOW_BLOCKS {
            self.points.pop_front();
        }
    }

    /// The slope: logger seconds per recorder second (1 with one block).
    pub fn rate(&self) -> f64 {
        let n = self.points.len() as f64;
        if n < 2.0 {
            return 1.0;
        }
        let (mr, me) = self
            .points
            .iter()
            .fold((0.0, 0.0), |(a, b), &(r, e)| (a + r / n, b + e / n));
        let (mut sre, mut srr) = (0.0, 0.0);
        for &(r, e) in &self.points {
            sre += (r - mr) * (e - me);
            srr += (r - mr) * (r - mr);
        }
        if srr > 0.0 && sre > 0.0 {
            sre / srr
        } else {
            1.0
        }
    }

    /// The logger time of recorder time `arrival_s` (None before any
    /// block).
    pub fn logger_time(&self, arrival_s: f64) -> Option<f64> {
        let b = self.rate();
        let a = self
            .points
            .iter()
            .map(|&(r, e)| e - b * r)
            .fold(f64::NEG_INFINITY, f64::max);
        a.is_finite().then_some(a + b * arrival_s)
    }

    /// Blocks in the fit.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no block has arrived.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::{RngCore, SeedableRng};

    #[test]
    fn the_least_delayed_blocks_give_the_logger_time() {
        // a replay at 20×: 100 ms blocks every 5 ms, each delayed by 0 to
        // 2 ms of scheduling; the logger started 3 s before the recorder
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut c = LoggerClock::default();
        let to_logger = |r: f64| 3.0 + 20.0 * r;
        for k in 1..=400 {
            let end = 0.1 * k as f64;
            let sent = (end - 3.0) / 20.0;
            let delay = 0.002 * (rng.next_u32() as f64 / u32::MAX as f64);
            c.observe(sent + delay, end);
        }
        assert!((c.rate() - 20.0).abs() < 0.05, "{}", c.rate());
        // a sentence arriving at recorder time 1.0 was sent at logger 23.0
        let t = c.logger_time(1.0).unwrap();
        assert!((t - to_logger(1.0)).abs() < 0.03, "{t}");
        // stamps never precede the truth by more than the jitter's span
        // of the fit's slope error
        assert!(t <= to_logger(1.0) + 0.01, "{t}");
    }

    #[test]
    fn no_block_no_time_and_a_restart_starts_over() {
        let mut c = LoggerClock::default();
        assert_eq!(c.logger_time(5.0), None);
        c.observe(10.0, 100.0);
        assert_eq!(c.logger_time(11.0), Some(101.0));
        c.observe(11.0, 101.0);
        c.observe(12.0, 0.5);
        assert_eq!(c.len(), 1);
        assert_eq!(c.logger_time(12.5), Some(1.0));
    }
}
