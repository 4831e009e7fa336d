//! Honest model selection on a cause's table.
//!
//! Main items: [`folds`] (fit on one place-parity × speed-parity cell,
//! judge on the opposite cell: other places and other speeds),
//! [`judge`] (per fold, the column fitted on the training cell scored on the
//! held-out cell, paired with the base model), [`wilcoxon_greater`] (the
//! one-sided signed-rank test), `fit_all` (the parameter on all events,
//! with a bootstrap 95 % interval) and [`Judgement`].
//!
//! The rule (see `docs/diagnose.md`): a cause is *present* when, over the
//! held-out passes, the one-sided Wilcoxon signed-rank test of "base error >
//! extended error" gives p below α / K (Bonferroni over the K candidates
//! judged), the pooled held-out error falls by at least the minimum
//! material gain, and the extension fitted on all passes is not the base
//! model. The simpler model (the base) is kept otherwise.

use super::events::Event;
use super::table::CauseTable;
use crate::places::Direction;
use crate::rng::Stream;
use crate::stats::erfc;

/// Speed groups: indices sorted by speed, a new group where the gap
/// exceeds 4 km/h.
pub fn speed_groups(speeds_kmh: &[f64]) -> Vec<Vec<usize>> {
    crate::stats::groups_by_gap(speeds_kmh, 4.0)
}

/// Cell of every event: 2·(place parity) + (speed parity). Places are
/// numbered per kind in id order; speed parity alternates over the speed
/// groups (over five equal-count speed bins when fewer than three groups
/// exist, e.g. speeds spread continuously).
pub fn cells(events: &[Event]) -> Vec<usize> {
    let mut ids: Vec<(bool, &str)> = events
        .iter()
        .map(|e| (e.is_bump, e.place_id.as_str()))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let place_parity = |e: &Event| {
        let same_kind: Vec<&str> = ids
            .iter()
            .filter(|(b, _)| *b == e.is_bump)
            .map(|(_, id)| *id)
            .collect();
        same_kind
            .iter()
            .position(|id| *id == e.place_id)
            .unwrap_or(0)
            % 2
    };
    let speeds: Vec<f64> = events.iter().map(Event::kmh).collect();
    let mut speed_parity = vec![0; events.len()];
    let groups = speed_groups(&speeds);
    if groups.len() >= 3 {
        for (g, members) in groups.iter().enumerate() {
            for &i in members {
                speed_parity[i] = g % 2;
            }
        }
    } else {
        let mut idx: Vec<usize> = (0..events.len()).collect();
        idx.sort_by(|a, b| speeds[*a].total_cmp(&speeds[*b]));
        for (rank, &i) in idx.iter().enumerate() {
            speed_parity[i] = (rank * 5 / events.len().max(1)) % 2;
        }
    }
    events
        .iter()
        .enumerate()
        .map(|(i, e)| 2 * place_parity(e) + speed_parity[i])
        .collect()
}

/// The four folds: (training events, held-out events); fold f trains on
/// cell f and holds out cell 3 − f.
pub fn folds(cells: &[usize]) -> Vec<(Vec<usize>, Vec<usize>)> {
    (0..4)
        .map(|f| {
            let of = |c: usize| (0..cells.len()).filter(|&i| cells[i] == c).collect();
            (of(f), of(3 - f))
        })
        .collect()
}

/// The column minimising the summed primary error over `events`.
pub fn best_column(t: &CauseTable, events: &[usize]) -> Option<usize> {
    let mut sums = vec![0.0; t.columns.len()];
    let mut any = false;
    for &i in events {
        if let Some(s) = &t.scores[i] {
            any = true;
            for (a, sc) in sums.iter_mut().zip(s) {
                *a += sc.primary;
            }
        }
    }
    if !any {
        return None;
    }
    sums.iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, _)| k)
}

/// The parameter value minimising the profile (min over columns sharing a
/// value, the neutral column left out), refined by a parabola through the
/// three grid values about the minimum.
pub fn profile_value(t: &CauseTable, events: &[usize], weights: Option<&[f64]>) -> Option<f64> {
    let mut sums = vec![0.0; t.columns.len()];
    for (k, &i) in events.iter().enumerate() {
        let w = weights.map_or(1.0, |w| w[k]);
        if let Some(s) = &t.scores[i] {
            for (a, sc) in sums.iter_mut().zip(s) {
                *a += w * sc.primary;
            }
        }
    }
    let mut prof: Vec<(f64, f64)> = Vec::new();
    for (k, c) in t.columns.iter().enumerate() {
        if k == t.neutral || !c.value.is_finite() || !sums[k].is_finite() {
            continue;
        }
        match prof.iter_mut().find(|p| p.0 == c.value) {
            Some(p) => p.1 = p.1.min(sums[k]),
            None => prof.push((c.value, sums[k])),
        }
    }
    prof.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (k, _) = prof
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    if k == 0 || k + 1 >= prof.len() {
        return Some(prof[k].0);
    }
    let ((x0, y0), (x1, y1), (x2, y2)) = (prof[k - 1], prof[k], prof[k + 1]);
    let den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den;
    if a > 0.0 {
        Some((-b / (2.0 * a)).clamp(x0, x2))
    } else {
        Some(x1)
    }
}

/// Per event, the index of its lane: place and direction of travel.
/// Passes down the same lane share its road, so they are not independent
/// draws (see [`bootstrap_ci`]).
pub fn lanes(events: &[Event]) -> Vec<usize> {
    let mut keys: Vec<(&str, bool)> = Vec::new();
    events
        .iter()
        .map(|e| {
            let k = (e.place_id.as_str(), e.direction == Direction::Backward);
            match keys.iter().position(|x| *x == k) {
                Some(i) => i,
                None => {
                    keys.push(k);
                    keys.len() - 1
                }
            }
        })
        .collect()
}

/// Bootstrap 95 % interval of [`profile_value`] over `events` (seeded,
/// `reps` resamples). Whole lanes (`lane[i]` per event, from [`lanes`])
/// are resampled with replacement when the events span at least
/// [`MIN_LANES`] of them, single events otherwise: the passes down one
/// lane share its random road and its one geometry, and resampling them
/// one by one gave intervals that held the truth on 3 of 6 tire-envelope
/// and 2 of 6 damper days.
pub fn bootstrap_ci(
    t: &CauseTable,
    events: &[usize],
    lane: &[usize],
    reps: usize,
    seed: u64,
) -> Option<[f64; 2]> {
    let used: Vec<usize> = events
        .iter()
        .copied()
        .filter(|&i| t.scores[i].is_some())
        .collect();
    if used.len() < 3 {
        return None;
    }
    let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
    for (k, &i) in used.iter().enumerate() {
        match groups.iter_mut().find(|g| g.0 == lane[i]) {
            Some(g) => g.1.push(k),
            None => groups.push((lane[i], vec![k])),
        }
    }
    if groups.len() < MIN_LANES {
        groups = (0..used.len()).map(|k| (k, vec![k])).collect();
    }
    let mut rng = Stream::new(seed, 8);
    let mut vals = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut w = vec![0.0; used.len()];
        for _ in 0..groups.len() {
            for &k in &groups[(rng.next_u64() % groups.len() as u64) as usize].1 {
                w[k] += 1.0;
            }
        }
        if let Some(v) = profile_value(t, &used, Some(&w)) {
            vals.push(v);
        }
    }
    if vals.len() < 10 {
        return None;
    }
    vals.sort_by(f64::total_cmp);
    let q = |p: f64| vals[((p * (vals.len() - 1) as f64).round() as usize).min(vals.len() - 1)];
    Some([q(0.025), q(0.975)])
}

/// Fewest lanes resampled whole by [`bootstrap_ci`].
pub const MIN_LANES: usize = 4;

/// Held-out verdict on one cause.
#[derive(Clone, Debug, PartialEq)]
pub struct Judgement {
    /// Held-out events judged (applicable ones).
    pub heldout: Vec<usize>,
    /// Per held-out event: (base error, extended error).
    pub pairs: Vec<(f64, f64)>,
    /// Per held-out event: the column fitted on its fold's training cell.
    pub columns: Vec<usize>,
    /// (Σ base − Σ extended) / Σ base.
    pub gain: f64,
    /// One-sided Wilcoxon p (base error > extended error).
    pub p_value: f64,
}

/// Fit on each fold's training cell, score on its held-out cell.
pub fn judge(t: &CauseTable, folds: &[(Vec<usize>, Vec<usize>)]) -> Option<Judgement> {
    let mut j = Judgement {
        heldout: Vec::new(),
        pairs: Vec::new(),
        columns: Vec::new(),
        gain: 0.0,
        p_value: 1.0,
    };
    for (train, test) in folds {
        let Some(c) = best_column(t, train) else {
            continue;
        };
        for &i in test {
            if let Some(s) = &t.scores[i] {
                j.heldout.push(i);
                j.pairs.push((s[t.neutral].primary, s[c].primary));
                j.columns.push(c);
            }
        }
    }
    if j.pairs.is_empty() {
        return None;
    }
    let sb: f64 = j.pairs.iter().map(|p| p.0).sum();
    let se: f64 = j.pairs.iter().map(|p| p.1).sum();
    j.gain = (sb - se) / sb;
    let d: Vec<f64> = j.pairs.iter().map(|p| p.0 - p.1).collect();
    j.p_value = wilcoxon_greater(&d);
    Some(j)
}

/// One-sided Wilcoxon signed-rank test that the differences `d` are
/// positive (normal approximation with tie and continuity corrections;
/// zero differences dropped). Returns the p-value (1 when nothing differs).
pub fn wilcoxon_greater(d: &[f64]) -> f64 {
    let scale = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut v: Vec<f64> = d
        .iter()
        .copied()
        .filter(|x| x.abs() > 1e-12 * scale.max(1e-300))
        .collect();
    let n = v.len();
    if n == 0 {
        return 1.0;
    }
    v.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let mut w_plus = 0.0;
    let mut ties = 0.0;
    let mut k = 0;
    while k < n {
        let mut m = k;
        while m + 1 < n && v[m + 1].abs() == v[k].abs() {
            m += 1;
        }
        let rank = 0.5 * ((k + 1) + (m + 1)) as f64;
        let t = (m - k + 1) as f64;
        ties += t * t * t - t;
        for x in &v[k..=m] {
            if *x > 0.0 {
                w_plus += rank;
            }
        }
        k = m + 1;
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    if var <= 0.0 {
        return 1.0;
    }
    let z = (w_plus - mean - 0.5) / var.sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erfc_matches_known_values() {
        // erfc(0) = 1, erfc(1) = 0.157299207, erfc(-1) = 1.842700793.
        assert!((erfc(0.0) - 1.0).abs() < 1e-7);
        assert!((erfc(1.0) - 0.157_299_207).abs() < 1e-7);
        assert!((erfc(-1.0) - 1.842_700_793).abs() < 1e-7);
    }

    #[test]
    fn wilcoxon_exact_small_case_agrees_with_normal_approximation() {
        // All 10 differences positive: exact one-sided p = 2^-10 ≈ 0.00098;
        // the normal approximation with continuity gives about 0.0028.
        let d: Vec<f64> = (1..=10).map(f64::from).collect();
        let p = wilcoxon_greater(&d);
        assert!(p < 0.005 && p > 0.0005, "{p}");
        // Symmetric differences: p near 0.5.
        let d: Vec<f64> = (1..=10)
            .map(|k| if k % 2 == 0 { k as f64 } else { -(k as f64) })
            .collect();
        let p = wilcoxon_greater(&d);
        assert!(p > 0.3 && p < 0.7, "{p}");
        assert_eq!(wilcoxon_greater(&[0.0, 0.0]), 1.0);
    }

    #[test]
    fn folds_hold_out_other_places_and_speeds() {
        let c = vec![0, 1, 2, 3, 0, 3];
        let f = folds(&c);
        assert_eq!(f[0], (vec![0, 4], vec![3, 5]));
        assert_eq!(f[3], (vec![3, 5], vec![0, 4]));
        for (tr, te) in &f {
            for a in tr {
                for b in te {
                    // Opposite in both bits.
                    assert_eq!(c[*a] ^ c[*b], 3);
                }
            }
        }
    }
}
