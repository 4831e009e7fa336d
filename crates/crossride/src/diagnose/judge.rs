//! The judge step: every candidate cause's table built, judged on held-out
//! passes (other places and speeds than its fit), its parameter fitted, and
//! the one-sided test corrected for the candidates in play (Bonferroni).
//! A cause is *present* when its gain is material and significant, its best
//! column is not the base model's, and its parameter is material.

use super::causes::{Cause, CauseName, CauseTable, Context};
use super::selection::{self, Judgement};
use super::{CandidateResult, DiagnoseConfig, Parameter};

/// One cause as the judge left it.
pub struct Judged {
    /// Its table.
    pub table: CauseTable,
    /// Its held-out judgement (None: no held-out pass it applies to).
    pub judgement: Option<Judgement>,
    /// Its parameter fitted on every event, if it could be.
    pub parameter: Option<Parameter>,
    /// Is the parameter material (Err: why not)?
    pub material: Option<Result<(), String>>,
    /// What the cause's table shows beyond the test.
    pub evidence: Vec<String>,
    /// The parameter place by place, for a place's own parameter.
    pub per_place: Vec<super::PlaceStep>,
}

/// Build, judge and fit every cause; `lap` hears each table's seconds.
pub fn judge_all(
    ctx: &Context,
    causes: &[&dyn Cause],
    folds: &[(Vec<usize>, Vec<usize>)],
    cfg: &DiagnoseConfig,
    lap: &mut dyn FnMut(&str, f64),
) -> Vec<Judged> {
    causes
        .iter()
        .map(|cause| {
            let t0 = std::time::Instant::now();
            let table = cause.table(ctx);
            lap(
                &format!("table {}", cause.name()),
                t0.elapsed().as_secs_f64(),
            );
            let judgement = selection::judge(&table, folds);
            let parameter = cause.parameter(
                ctx,
                &table,
                cfg.bootstrap,
                cfg.seed + seed_offset(cause.name()),
            );
            let material = parameter.as_ref().map(|p| cause.material(ctx, p));
            let evidence = cause.evidence(&table);
            Judged {
                table,
                judgement,
                parameter,
                material,
                evidence,
                per_place: cause.per_place(),
            }
        })
        .collect()
}

/// A cause's own seed offset: its place in [`CauseName::ALL`], whichever
/// causes are still in play.
pub fn seed_offset(c: CauseName) -> u64 {
    CauseName::ALL.iter().position(|x| *x == c).unwrap_or(0) as u64
}

/// The candidates as the output lists them, and the present ones as (gain,
/// index) in cause order.
pub fn candidates(
    judged: &[Judged],
    cfg: &DiagnoseConfig,
    events: usize,
) -> (Vec<CandidateResult>, Vec<(f64, usize)>) {
    let k = in_play(judged);
    let all: Vec<usize> = (0..events).collect();
    let mut out = Vec::new();
    let mut present = Vec::new();
    for (ci, jd) in judged.iter().enumerate() {
        let t = &jd.table;
        let full = selection::best_column(t, &all);
        let (gain, p, note) = match &jd.judgement {
            Some(j) => (
                Some(j.gain),
                Some((j.p_value * k as f64).min(1.0)),
                Some(format!(
                    "{} held-out passes; raw p {:.3e}, Bonferroni ×{k}",
                    j.pairs.len(),
                    j.p_value
                )),
            ),
            None => (None, None, Some("no held-out pass it applies to".into())),
        };
        let mut note = note;
        if let Some(Err(why)) = &jd.material {
            note = Some(format!("{}; {why}", note.unwrap_or_default()));
        }
        let sel = matches!((gain, p), (Some(g), Some(p)) if g >= cfg.min_gain && p < cfg.alpha)
            && full.is_some_and(|c| c != t.neutral)
            && matches!(jd.material, Some(Ok(())));
        if sel {
            present.push((gain.unwrap_or(0.0), ci));
        }
        out.push(CandidateResult {
            cause: t.cause,
            heldout_gain: gain,
            significance: p,
            selected: false,
            parameter: jd.parameter.clone(),
            note,
            per_place: jd.per_place.clone(),
        });
    }
    (out, present)
}

/// How many candidates the Bonferroni correction counted.
pub fn in_play(judged: &[Judged]) -> usize {
    judged
        .iter()
        .filter(|x| x.judgement.is_some())
        .count()
        .max(1)
}
