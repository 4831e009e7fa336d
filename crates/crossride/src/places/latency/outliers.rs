//! Alignments that contradict the rest of a capture: which passes the
//! latency fit sets aside, and which direction is wrong when a place's two
//! directions disagree.

use super::{Fit, Pair, PassObs, OUTLIER_Z};

/// 1.4826 × median |x| (the normal's σ for clean data), at least 1e-9.
pub(super) fn robust_sd(x: &[f64]) -> f64 {
    let mut a: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    crate::stats::median_high(&mut a).map_or(1.0, |m| (1.4826 * m).max(1e-9))
}

/// Passes (by index) at places where the odometer sees a different
/// catalogue offset driving one way than the other: a catalogue offset
/// lengthens or shortens the drive to a place alike both ways, a wrong
/// alignment peak in one direction does not.
fn direction_splits(obs: &[PassObs], f: &Fit) -> Vec<usize> {
    let mut out = Vec::new();
    for (place, col) in f.design.col.iter().enumerate() {
        let Some(c) = *col else { continue };
        // Weighted mean residual offset per direction: Σ c·r·w, Σ c²·w.
        let mut acc = [(0.0, 0.0); 2];
        for (q, z) in f.pairs.iter().zip(&f.z_pair) {
            let (a, b) = (&obs[q.first], &obs[q.second]);
            let x = f.design.odometer_row(a, b, q.turn_rad)[c];
            if x == 0.0 {
                continue;
            }
            let sd = f.noise.var_m2(q.dt_s).sqrt();
            let fwd = if a.place == place {
                a.forward
            } else {
                b.forward
            };
            let k = usize::from(!fwd);
            acc[k].0 += x * z / sd;
            acc[k].1 += x * x / (sd * sd);
        }
        if acc.iter().any(|a| a.1 <= 0.0) {
            continue;
        }
        let (d_f, d_b) = (acc[0].0 / acc[0].1, acc[1].0 / acc[1].1);
        let z = (d_f - d_b) / (1.0 / acc[0].1 + 1.0 / acc[1].1).sqrt();
        if z.abs() > OUTLIER_Z {
            out.extend(
                (0..obs.len())
                    .filter(|&i| obs[i].place == place && f.z_pos.iter().any(|x| x.0 == i)),
            );
        }
    }
    out
}

/// The passes (by index) and pairs that contradict the rest.
pub(super) fn contradictions(obs: &[PassObs], f: &Fit) -> (Vec<usize>, Vec<(usize, usize)>) {
    let sa = robust_sd(&f.z_pos.iter().map(|x| x.1).collect::<Vec<_>>());
    let sb = robust_sd(&f.z_pair);
    let z_of = |i: usize| f.z_pos.iter().find(|x| x.0 == i).map_or(0.0, |x| x.1 / sa);
    let mut out: Vec<usize> = f
        .z_pos
        .iter()
        .filter(|(_, z)| z.abs() > OUTLIER_Z * sa)
        .map(|x| x.0)
        .collect();
    let bad: Vec<&Pair> = f
        .pairs
        .iter()
        .zip(&f.z_pair)
        .filter(|(_, z)| z.abs() > OUTLIER_Z * sb)
        .map(|(q, _)| q)
        .collect();
    let mut bad_pairs = Vec::new();
    for q in &bad {
        for (me, other) in [(q.first, q.second), (q.second, q.first)] {
            let mine: Vec<&Pair> = f
                .pairs
                .iter()
                .filter(|p| p.first == me || p.second == me)
                .collect();
            let all_bad = mine.iter().all(|p| bad.contains(p));
            // Both its links contradict it, or its one link does and its
            // position is the odder of the two.
            if all_bad && (mine.len() >= 2 || z_of(me).abs() > z_of(other).abs().max(2.5)) {
                out.push(me);
            }
        }
        bad_pairs.push((obs[q.first].id, obs[q.second].id));
    }
    out.extend(direction_splits(obs, f));
    out.sort_unstable();
    out.dedup();
    (out, bad_pairs)
}

/// The catalogue offset a fit gives a place, m (0 when not fitted).
fn offset_in(f: &Fit, place: usize) -> f64 {
    f.design.col[place].map_or(0.0, |c| f.beta[c].abs())
}

/// Where every pass of a place in both directions contradicts the rest,
/// the odometer cannot tell which direction's alignments are wrong (a
/// catalogue offset moves both alike): keep the direction whose passes,
/// alone, need the smaller catalogue offset, and set aside the other's.
pub(super) fn resolve_both_ways(
    obs: &[PassObs],
    keep: &[bool],
    out: &mut Vec<usize>,
    fit: &dyn Fn(&[bool]) -> Option<Fit>,
) {
    let mut places: Vec<usize> = out.iter().map(|&i| obs[i].place).collect();
    places.sort_unstable();
    places.dedup();
    for place in places {
        let of_dir = |fwd: bool| -> Vec<usize> {
            out.iter()
                .copied()
                .filter(|&i| obs[i].place == place && obs[i].forward == fwd)
                .collect()
        };
        let (f_ids, b_ids) = (of_dir(true), of_dir(false));
        if f_ids.is_empty() || b_ids.is_empty() {
            continue;
        }
        let offset_without = |ids: &[usize]| {
            let mut k = keep.to_vec();
            ids.iter().for_each(|&i| k[i] = false);
            fit(&k).map_or(f64::INFINITY, |f| offset_in(&f, place))
        };
        // The direction whose removal leaves the smaller offset is the
        // wrong one; the other is kept.
        let right = if offset_without(&f_ids) < offset_without(&b_ids) {
            b_ids
        } else {
            f_ids
        };
        out.retain(|i| !right.contains(i));
    }
}
