//! The gain of the selected extension on the held-out passes, in the
//! metrics a reader knows (a_wz relative error, seat NRMSE, residual energy,
//! the relief residual; the window placement error for gps_latency), and its
//! figure.

use super::causes::{Cause, CauseName, CauseTable, Context};
use super::events::{self, Sim};
use super::selection::Judgement;
use super::Gain;
use crate::figure::Figure;
use crate::vehicle::extended::ModelSpec;

fn mk(metric: &str, base: f64, ext: f64) -> Gain {
    Gain {
        metric: metric.into(),
        base,
        extended: ext,
        relative: (base - ext) / base,
    }
}

/// The window placement error of a latency's judgement, base and extended.
fn latency_gain(j: &Judgement) -> Gain {
    let n = j.pairs.len().max(1) as f64;
    let b = (j.pairs.iter().map(|p| p.0).sum::<f64>() / n).sqrt();
    let e = (j.pairs.iter().map(|p| p.1).sum::<f64>() / n).sqrt();
    mk("window_start_rms_m", b, e)
}

/// Held-out gains of the selected cause against the model of `ctx`: seat
/// NRMSE and a_wz relative error (model causes), window placement error
/// (gps_latency). The cause's column fitted on each fold's training cell is
/// added to `on` (the model before it, on its refitted vehicle).
pub fn gains(
    ctx: &Context,
    cause: &dyn Cause,
    t: &CauseTable,
    j: &Judgement,
    on: &ModelSpec,
) -> Vec<Gain> {
    if t.cause == CauseName::GpsLatency {
        return vec![latency_gain(j)];
    }
    let cols: Vec<(usize, usize)> = j
        .heldout
        .iter()
        .copied()
        .zip(j.columns.iter().copied())
        .collect();
    let sim = |i: usize, c: usize| cause.simulate_column(ctx, i, &t.columns[c], on);
    model_gains(ctx, &cols, &sim)
}

/// Gains of the model `sim(i, column)` simulates against the model of
/// `ctx`, over the held-out `(event, column)` pairs.
pub fn model_gains(
    ctx: &Context,
    heldout: &[(usize, usize)],
    sim: &(dyn Fn(usize, usize) -> Option<Sim> + Sync),
) -> Vec<Gain> {
    use rayon::prelude::*;
    let rows: Vec<GainRow> = heldout
        .par_iter()
        .filter_map(|&(i, c)| {
            let e = &ctx.events[i];
            let bs = ctx.base.scores[i]?;
            let s = sim(i, c)?;
            let sh = e.best_shift(&s, ctx.base.shifts[i], events::SHIFT_LOCAL);
            let es = e.score(&s, sh, true);
            let m = e.awz_measured_mps2;
            let relief = [
                e.relief_score(ctx.base.sims[i].as_ref()?, ctx.base.shifts[i]),
                e.relief_score(&s, sh),
            ];
            Some(GainRow {
                relief,
                bump: e.is_bump,
                ssr: [bs.seat_ssr, es.seat_ssr],
                ssy: bs.seat_ssy,
                awz: [
                    (bs.awz_sim_mps2? - m).abs() / m,
                    (es.awz_sim_mps2? - m).abs() / m,
                ],
                primary: [bs.primary, es.primary],
            })
        })
        .collect();
    let bumps: Vec<&GainRow> = rows.iter().filter(|r| r.bump).collect();
    let crossings: Vec<&GainRow> = rows.iter().filter(|r| !r.bump).collect();
    let mut out = Vec::new();
    // The plain names are over the bump passes (fully known relief) when
    // there are any, else over the crossing passes.
    let tags = if bumps.is_empty() {
        ["", ""]
    } else {
        ["", "_crossings"]
    };
    for (set, tag) in [(&bumps, tags[0]), (&crossings, tags[1])] {
        if set.is_empty() {
            continue;
        }
        let n = set.len() as f64;
        let awz = |k: usize| set.iter().map(|r| r.awz[k]).sum::<f64>() / n;
        let ssy: f64 = set.iter().map(|r| r.ssy).sum();
        let nrmse = |k: usize| (set.iter().map(|r| r.ssr[k]).sum::<f64>() / ssy).sqrt();
        out.push(mk(&format!("awz_relative_error{tag}"), awz(0), awz(1)));
        out.push(mk(&format!("seat_nrmse{tag}"), nrmse(0), nrmse(1)));
    }
    let prim = |k: usize| rows.iter().map(|r| r.primary[k]).sum::<f64>();
    out.push(mk("residual_energy", prim(0), prim(1)));
    let near: Vec<&GainRow> = rows
        .iter()
        .filter(|r| r.relief.iter().all(|v| v.is_finite()))
        .collect();
    if !near.is_empty() {
        let sum = |k: usize| near.iter().map(|r| r.relief[k]).sum::<f64>();
        out.push(mk("relief_residual", sum(0), sum(1)));
    }
    out
}

/// One held-out event's figures, base `[0]` and extended `[1]`.
struct GainRow {
    /// [`events::Event::relief_score`], base and extended.
    relief: [f64; 2],
    bump: bool,
    ssr: [f64; 2],
    ssy: f64,
    awz: [f64; 2],
    primary: [f64; 2],
}

/// Held-out error per pass, base against extended.
pub fn gain_figure(t: &CauseTable, j: &Judgement) -> Figure {
    use crate::figure::{Series, Style};
    let lim = j.pairs.iter().fold(0.0f64, |m, p| m.max(p.0).max(p.1));
    Figure {
        id: "diagnose_heldout_gain".into(),
        title: format!("Held-out error per pass: base vs {}", t.cause),
        x_label: "base model error".into(),
        y_label: "extended model error".into(),
        series: vec![
            Series::new(
                "held-out passes",
                Style::Points,
                j.pairs.iter().map(|p| p.0).collect(),
                j.pairs.iter().map(|p| p.1).collect(),
                "#1f77b4",
            ),
            Series::new(
                "no gain",
                Style::Line,
                vec![0.0, lim],
                vec![0.0, lim],
                "#7f7f7f",
            ),
        ],
        zones: Vec::new(),
    }
}
