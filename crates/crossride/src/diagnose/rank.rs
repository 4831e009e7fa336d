//! The rank step: when several causes are present, each was judged on its
//! own metric, so they are ranked on one: the held-out floor residual above
//! 20 Hz over the whole range, where all the vehicle causes act and a rear
//! axle's groove transients are in (gps_latency, which leaves the vehicle
//! alone, keeps its own gain). Ranked by their own gains, lift-off
//! outranked the true cause on wheelbase and tire-envelope days; ranked
//! near the front wheel's grooves only, on a wheelbase day.

use super::causes::{Cause, CauseName, Context};
use super::events;
use super::judge::Judged;
use super::selection;
use super::CandidateResult;

/// The present causes (gain, index), strongest first; the candidates'
/// notes say what each was ranked on.
pub fn rank(
    ctx: &Context,
    causes: &[&dyn Cause],
    judged: &[Judged],
    candidates: &mut [CandidateResult],
    mut present: Vec<(f64, usize)>,
    folds: &[(Vec<usize>, Vec<usize>)],
) -> Vec<(f64, usize)> {
    if present.len() > 1 {
        for (g, ci) in present.iter_mut() {
            let t = &judged[*ci].table;
            if t.cause != CauseName::GpsLatency {
                *g = hp_gain(ctx, causes[*ci], &judged[*ci], folds);
                candidates[*ci].note = Some(format!(
                    "{}; ranked on the held-out floor residual above 20 Hz: {:.1} % lower",
                    candidates[*ci].note.clone().unwrap_or_default(),
                    100.0 * *g
                ));
            }
        }
    }
    present.sort_by(|a, b| b.0.total_cmp(&a.0));
    present
}

/// Held-out gain in [`events::Event::hp_score`] of `cause` (judged as
/// `jd`): each fold's column fitted on its training cell, on every event of
/// its test cell.
fn hp_gain(
    ctx: &Context,
    cause: &dyn Cause,
    jd: &Judged,
    folds: &[(Vec<usize>, Vec<usize>)],
) -> f64 {
    let t = &jd.table;
    use rayon::prelude::*;
    let jobs: Vec<(usize, usize)> = folds
        .iter()
        .filter_map(|(train, test)| Some((selection::best_column(t, train)?, test)))
        .flat_map(|(c, test)| test.iter().map(move |&i| (i, c)))
        .collect();
    let (b, e) = jobs
        .par_iter()
        .filter_map(|&(i, c)| {
            let ev = &ctx.events[i];
            let base = ctx.base.sims[i].as_ref()?;
            let b = ev.hp_score(base, ctx.base.shifts[i]);
            let s = cause.simulate_column(ctx, i, &t.columns[c], &ctx.base.spec)?;
            let sh = ev.best_shift(&s, ctx.base.shifts[i], events::SHIFT_LOCAL);
            let e = ev.hp_score(&s, sh);
            (b.is_finite() && e.is_finite()).then_some((b, e))
        })
        .reduce(|| (0.0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1));
    if b > 0.0 {
        (b - e) / b
    } else {
        0.0
    }
}
