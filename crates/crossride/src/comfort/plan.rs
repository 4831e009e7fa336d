//! The planner of the IIR filter: every `sosfilt`-style entry point of
//! [`Sos`] chooses, by one rule ([`lane_split`]), between the plain
//! recursion ([`Sos::process_sequential`]) and the four-lane fast path
//! ([`super::lanes`]), which only computes what it is given. The lanes are
//! tested against the recursion (`lanes_equal_the_sequential_recursion`).

use super::lanes::{filter_lanes, sum_squares_lanes, LaneSplit};
use super::sos::{Sos, SosState};

/// How records of lengths `lens` run in the four lanes, or `None` for the
/// sequential recursion: one record is cut into four segments, two into two
/// each, four run whole (any other count: sequential); the cascade must
/// have 1–4 sections; a record cut into segments needs segments of at least
/// 4 · [`Sos::settle_samples`] (the free response each segment's start
/// inherits must decay within it), a record run whole at least `min_whole`
/// samples.
pub(crate) fn lane_split(sos: &Sos, lens: &[usize], min_whole: usize) -> Option<LaneSplit> {
    let per = match lens.len() {
        1 => 4,
        2 => 2,
        4 => 1,
        _ => return None,
    };
    let n = sos.sections.len();
    let seg = lens.iter().min()? / per;
    let min_seg = if per > 1 {
        4 * sos.settle_samples().max(1)
    } else {
        min_whole.max(1)
    };
    (n > 0 && n <= 4 && seg >= min_seg).then_some(LaneSplit { per, seg })
}

impl Sos {
    /// Filter from zero initial state (scipy `sosfilt`).
    pub fn sosfilt(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        self.filter_in_place(&mut y);
        y
    }

    /// Filter from the steady state of a constant input `x[0]` (scipy
    /// `sosfilt(sos, x, zi=sosfilt_zi(sos) * x[0])`): a constant offset such as
    /// gravity produces no start-up transient.
    pub fn sosfilt_settled(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        let mut st = SosState::settled(self, x.first().copied().unwrap_or(0.0));
        self.process(&mut st, &mut y);
        y
    }

    /// Filter in place from zero initial state, without allocating (beyond the
    /// few bytes of state on the stack for up to four sections).
    pub fn filter_in_place(&self, x: &mut [f64]) {
        let mut st = SosState::zero(self);
        self.process(&mut st, x);
    }

    /// Filter `x` in place, continuing from `state` and leaving the state
    /// after the last sample in it (block-by-block streaming gives the same
    /// output as one call over the concatenation).
    ///
    /// Long blocks take the four-lane path (`comfort::lanes`, chosen by
    /// `lane_split`): equal to the
    /// sequential recursion to rounding (below 10⁻¹⁰ of the signal: f64 rounding
    /// amplified by the 0.4 Hz high-pass poles near z = 1), not bit for bit.
    ///
    /// # Panics
    /// If `state` was made for an `Sos` with a different number of sections.
    pub fn process(&self, state: &mut SosState, x: &mut [f64]) {
        assert_eq!(
            state.z.len(),
            self.sections.len(),
            "SosState belongs to a different Sos"
        );
        match lane_split(self, &[x.len()], 1) {
            Some(split) => filter_lanes(self, &mut [(x, state)], split),
            None => self.process_sequential(state, x),
        }
    }

    /// Filter two channels at once in place (from the steady state of each
    /// channel's first sample): the two independent recursions interleave, which
    /// roughly doubles throughput on one core.
    pub fn filter_pair_settled(&self, a: &mut [f64], b: &mut [f64]) {
        let mut sa = SosState::settled(self, a.first().copied().unwrap_or(0.0));
        let mut sb = SosState::settled(self, b.first().copied().unwrap_or(0.0));
        if let Some(split) = lane_split(self, &[a.len(), b.len()], 1) {
            filter_lanes(self, &mut [(a, &mut sa), (b, &mut sb)], split);
            return;
        }
        let m = a.len().min(b.len());
        if self.sections.len() == 4 {
            super::sos::run_pair4(
                &self.sections,
                &mut sa.z,
                &mut sb.z,
                &mut a[..m],
                &mut b[..m],
            );
        } else {
            self.process(&mut sa, &mut a[..m]);
            self.process(&mut sb, &mut b[..m]);
        }
        self.process(&mut sa, &mut a[m..]);
        self.process(&mut sb, &mut b[m..]);
    }

    /// Mean square of the settled-start output (a_w² for a weighting), without
    /// storing the filtered signal.
    pub fn mean_square_settled(&self, x: &[f64]) -> f64 {
        self.mean_squares_settled(&[x])[0]
    }

    /// [`Sos::mean_square_settled`] of several records at once (two channels of
    /// a capture ride in the vector lanes together).
    pub fn mean_squares_settled(&self, xs: &[&[f64]]) -> Vec<f64> {
        let recs: Vec<(&[f64], SosState)> = xs
            .iter()
            .map(|x| {
                (
                    *x,
                    SosState::settled(self, x.first().copied().unwrap_or(0.0)),
                )
            })
            .collect();
        let lens: Vec<usize> = xs.iter().map(|x| x.len()).collect();
        // The read-only sum needs every lane's first settle_samples in
        // scratch, so whole records must be as long as cut segments.
        let min_whole = 4 * self.settle_samples().max(1);
        let sums = match lane_split(self, &lens, min_whole) {
            Some(split) => sum_squares_lanes(self, &recs, split),
            None => xs
                .iter()
                .map(|x| self.sosfilt_settled(x).iter().map(|v| v * v).sum())
                .collect(),
        };
        sums.iter()
            .zip(xs)
            .map(|(s, x)| {
                if x.is_empty() {
                    0.0
                } else {
                    s / x.len() as f64
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::Weighting;

    #[test]
    fn the_rule_cuts_long_records_and_leaves_short_ones_sequential() {
        let sos = Sos::design(&Weighting::wk(), 1000.0);
        let m4 = 4 * sos.settle_samples();
        assert_eq!(
            lane_split(&sos, &[4 * m4], 1),
            Some(LaneSplit { per: 4, seg: m4 })
        );
        assert_eq!(lane_split(&sos, &[4 * m4 - 1], 1), None);
        assert_eq!(
            lane_split(&sos, &[2 * m4, 3 * m4], 1),
            Some(LaneSplit { per: 2, seg: m4 })
        );
        assert_eq!(
            lane_split(&sos, &[10; 4], 1),
            Some(LaneSplit { per: 1, seg: 10 })
        );
        assert_eq!(lane_split(&sos, &[10; 4], m4), None);
        assert_eq!(lane_split(&sos, &[m4; 3], 1), None);
        assert_eq!(lane_split(&sos, &[], 1), None);
    }
}
