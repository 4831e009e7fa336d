//! `level_step`: a crossing's panel sits above or below the road, so the
//! wheel meets a step at each of its edges that the paper's model (flush
//! panels: the catalogue's grooves only) does not have.
//!
//! The step is a place's own, not the car's, so it cannot be fitted at
//! other places as the vehicle causes are. Each event is scored with the
//! panel of its crossing fitted ([`crate::calibrate::panel_fit`]) on that
//! crossing's passes of the *other* speed parity (the selection's cells:
//! [`super::selection::cells`]), never on its own pass or on any pass at its
//! speeds; the column is a scale `λ` on those heights (0 = the base model,
//! 1 = the steps as fitted), and `λ` is what the folds fit at other places
//! and speeds and judge on the held-out cell. Steps that are real predict
//! the held-out speeds and `λ` comes out near 1; steps fitted to the noise
//! of a flush day do not, and `λ` near 0 leaves the base model.
//!
//! The reported parameter is the largest material step over the crossings
//! (panel fitted on all the crossing's passes, with its bootstrap
//! interval), and [`LevelStepCause::per_place`] lists every crossing's.

use super::causes::{Cause, CauseTable, Column, Context};
use super::events::{Event, Score, Sim};
use super::{Parameter, PlaceStep};
use crate::calibrate::calibration::CaptureData;
use crate::calibrate::inputs::collect_inputs;
use crate::calibrate::panel_fit::{PanelFit, PanelPasses, PANEL_BOOTSTRAP};
use crate::calibrate::roughness_stage::nominal_k;
use crate::places::{Catalog, Direction, PlaceKind};
use crate::road::geometry::{Crossing, Panel};
use crate::vehicle::extended::{Extension, ModelSpec};
use crate::vehicle::QuarterCarParams;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Scales of the held-out heights tried (0: the base model).
const SCALES: [f64; 13] = [
    0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0, 1.125, 1.25, 1.375, 1.5,
];

/// Smallest step that is material, m: the accuracy the panel fit is held
/// to (5 mm), below which re-levelling is not work a road authority orders.
pub const MATERIAL_STEP_M: f64 = 0.005;

/// How far apart the edges one lane's passes and all of them find may lie
/// for the lanes to agree on a panel, m (three steps of the fit's edge
/// grid).
pub const EDGE_AGREE_M: f64 = 0.15 + 1e-9;

/// The level step cause, fitted to one day's crossings.
#[derive(Clone, Debug, Default)]
pub struct LevelStepCause {
    /// Per event: its crossing's panel fitted on the passes of the other
    /// speed parity, as the event's direction meets it (None: a bump, or
    /// no pass to fit it on).
    heldout: Vec<Option<Panel>>,
    /// Per crossing, in id order: its step from the panel fitted on all
    /// its passes, with each lane's passes alone beside it.
    steps: Vec<PlaceStep>,
}

/// The passes of one crossing a panel is fitted on.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Subset {
    /// All of them.
    All,
    /// Those of one speed parity (the held-out scores of the other).
    Parity(usize),
    /// Those of one lane (to confirm a step both lanes meet).
    Lane(Direction),
}

impl Subset {
    const ALL: [Subset; 5] = [
        Subset::All,
        Subset::Parity(0),
        Subset::Parity(1),
        Subset::Lane(Direction::Forward),
        Subset::Lane(Direction::Backward),
    ];

    /// Does pass `c` (of speed parity `parity`, None: not an event) belong?
    fn holds(self, c: &crate::calibrate::roughness::CrossingPass, parity: Option<usize>) -> bool {
        match self {
            Subset::All => true,
            Subset::Parity(p) => parity == Some(p),
            Subset::Lane(d) => c.direction == d,
        }
    }
}

impl LevelStepCause {
    /// Fit the panels of the crossings of `events` (with `cells`, their
    /// selection cells) from the passes of `data` against `catalog`, with
    /// the base `vehicle`; a crossing's fit on all its passes is taken from
    /// `known` (the calibration's, with the same vehicle) when it is there.
    pub fn fit(
        data: &[CaptureData],
        catalog: &Catalog,
        events: &[Event],
        cells: &[usize],
        vehicle: &QuarterCarParams,
        known: &BTreeMap<String, PanelFit>,
        seed: u64,
    ) -> LevelStepCause {
        let inp = collect_inputs(data, catalog, Some(&vehicle.seat_model()));
        // each input pass's speed parity is its event's (the same window)
        let parity: Vec<Option<usize>> = inp
            .crossings
            .iter()
            .zip(&inp.segments)
            .map(|((c, _), s)| {
                events
                    .iter()
                    .position(|e| {
                        e.place_id == c.place_id && (e.t_window_s - s.window_s.0).abs() < 1e-9
                    })
                    .map(|i| cells[i] % 2)
            })
            .collect();
        let ids = inp.crossing_ids();
        let jobs: Vec<(usize, Subset)> = (0..ids.len())
            .flat_map(|k| Subset::ALL.map(|s| (k, s)))
            .filter(|(k, s)| *s != Subset::All || !known.contains_key(ids[*k]))
            .collect();
        // per crossing, the first round of its passes once, for all its
        // subsets (`PanelPasses`)
        let per_crossing: Vec<Vec<Option<PanelFit>>> = (0..ids.len())
            .into_par_iter()
            .map(|k| {
                let mine: Vec<_> = inp
                    .crossings
                    .iter()
                    .zip(&inp.segments)
                    .zip(&parity)
                    .filter(|(((c, _), _), _)| c.place_id == ids[k])
                    .collect();
                let wanted: Vec<Subset> = jobs.iter().filter(|j| j.0 == k).map(|j| j.1).collect();
                let Some(rating) = mine.first().map(|(((_, r), _), _)| *r) else {
                    return vec![None; wanted.len()];
                };
                let passes: Vec<_> = mine.iter().map(|(((c, _), s), _)| (c, *s)).collect();
                let (k_nominal, s) = (nominal_k(rating), seed + k as u64);
                let Some(pool) = PanelPasses::new(&passes, vehicle, k_nominal) else {
                    return vec![None; wanted.len()];
                };
                wanted
                    .iter()
                    .map(|subset| {
                        let used: Vec<bool> = mine
                            .iter()
                            .map(|(((c, _), _), p)| subset.holds(c, **p))
                            .collect();
                        let reps = match subset {
                            Subset::All => PANEL_BOOTSTRAP,
                            _ => 0,
                        };
                        pool.fit(&used, s, reps)
                    })
                    .collect()
            })
            .collect();
        // the jobs run crossing by crossing, in order: one fit per job
        let fits: Vec<Option<PanelFit>> = per_crossing.into_iter().flatten().collect();
        let fit_of = |id: &str, subset: Subset| {
            if subset == Subset::All {
                if let Some(f) = known.get(id) {
                    return Some(f.clone());
                }
            }
            let k = ids.iter().position(|x| *x == id)?;
            let j = jobs.iter().position(|x| *x == (k, subset))?;
            fits[j].clone()
        };
        let heldout = events
            .iter()
            .zip(cells)
            .map(|(e, c)| {
                if e.is_bump {
                    return None;
                }
                let other = Subset::Parity(1 - c % 2);
                Some(fit_of(&e.place_id, other)?.facing(e.direction))
            })
            .collect();
        let steps = ids
            .iter()
            .filter_map(|id| {
                let lanes = [
                    fit_of(id, Subset::Lane(Direction::Forward)),
                    fit_of(id, Subset::Lane(Direction::Backward)),
                ];
                Some(Self::step_of(id, &fit_of(id, Subset::All)?, &lanes))
            })
            .collect();
        LevelStepCause { heldout, steps }
    }

    /// Event `i`'s held-out panel scaled by `scale`, as a height per sample
    /// of its record, m (None: no panel, or not a crossing).
    fn panel_relief(&self, e: &Event, i: usize, scale: f64) -> Option<Vec<f64>> {
        let p = (*self.heldout.get(i)?)?;
        let PlaceKind::Crossing(c) = &e.place.kind else {
            return None;
        };
        let road = Crossing::from(c).with_panel(Panel {
            edge_m: p.edge_m,
            entry_m: scale * p.entry_m,
            exit_m: scale * p.exit_m,
        });
        let w = e.place.window_m();
        Some(
            (0..e.seat_mps2.len())
                .map(|k| {
                    let x = e.x_m(k);
                    if (0.0..=w).contains(&x) {
                        road.panel_height_m(x)
                    } else {
                        0.0
                    }
                })
                .collect(),
        )
    }

    /// `events` with each crossing pass's held-out panel added to its
    /// relief: the model a forward selection builds on once the level step
    /// is in (a pass without a panel is kept as it is).
    pub fn with_panels(&self, events: &[Event]) -> Vec<Event> {
        events
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let mut e = e.clone();
                if let Some(p) = self.panel_relief(&e, i, 1.0) {
                    for (r, h) in e.relief_m.iter_mut().zip(p) {
                        *r += h;
                    }
                    e.lead = crate::vehicle::discrete::level_lead(&e.relief_m);
                }
                e
            })
            .collect()
    }

    /// Crossing `id`'s step: the larger of its panel's two (fitted on all
    /// its passes), with its interval and the same edge's level and the
    /// edge fitted on each lane's passes alone (None for a lane without
    /// passes: a step one lane cannot confirm is not material).
    fn step_of(id: &str, all: &PanelFit, lanes: &[Option<PanelFit>; 2]) -> PlaceStep {
        let start = all.start_m.abs() >= all.end_m.abs();
        let (h, ci) = if start {
            (all.start_m, all.start_ci95_m)
        } else {
            (all.end_m, all.end_ci95_m)
        };
        let at = |f: &PanelFit| if start { f.start_m } else { f.end_m };
        let lanes_m = [0, 1].map(|j| lanes[j].as_ref().map(at));
        let lane_edges_m = [0, 1].map(|j| lanes[j].as_ref().map(|f| f.edge_m));
        let lanes_agree = lanes.iter().flatten().count() == 2
            && lanes.iter().flatten().all(|f| {
                let l = at(f);
                l * h > 0.0
                    && l.abs() >= MATERIAL_STEP_M
                    && (f.edge_m - all.edge_m).abs() <= EDGE_AGREE_M
            });
        PlaceStep {
            id: id.to_string(),
            height_m: h,
            ci95: ci,
            lanes_m,
            lane_edges_m,
            material: Self::is_material(h, ci, lanes_agree),
            panel: all.clone(),
        }
    }

    /// Is a step material: at least [`MATERIAL_STEP_M`], its interval clear
    /// of a flush panel, and met by both lanes (`lanes_agree`: each lane's
    /// passes alone find the panel's edge within [`EDGE_AGREE_M`] of where
    /// all the passes put it, and give that edge a level of the same sign
    /// and at least the material size)? The last is what tells a panel
    /// from its surface: the panel is one for both lanes, while each lane
    /// has its own surface, whose long waves a lane's passes at all speeds
    /// see alike, and the edge search finds a "step" in them somewhere.
    fn is_material(h: f64, ci: [f64; 2], lanes_agree: bool) -> bool {
        h.abs() >= MATERIAL_STEP_M && (ci[0] > 0.0 || ci[1] < 0.0) && lanes_agree
    }
}

/// A sum of two simulations, the second scaled by `scale`.
fn superposed(a: &Sim, b: &Sim, scale: f64) -> Sim {
    let add = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p + scale * q).collect();
    Sim {
        seat_mps2: add(&a.seat_mps2, &b.seat_mps2),
        floor_mps2: add(&a.floor_mps2, &b.floor_mps2),
        tire_force_n: Vec::new(),
        susp_defl_m: Vec::new(),
    }
}

impl Cause for LevelStepCause {
    fn name(&self) -> super::CauseName {
        super::CauseName::LevelStep
    }
    fn param_name(&self) -> &'static str {
        "level_step_m"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let c = SCALES
            .iter()
            .map(|&l| Column {
                value: l,
                extension: Extension::None,
            })
            .collect();
        (c, 0)
    }
    /// The base car is linear, so its response to the grooves and a
    /// scaled panel is the base run plus the scaled response to the panel
    /// alone: one extra run per event for every scale (tested against the
    /// whole run in `superposition_is_the_whole_run`).
    fn score_event(&self, ctx: &Context, i: usize, cols: &[Column]) -> Option<Vec<Score>> {
        let e = &ctx.events[i];
        let base = ctx.base.sims[i].as_ref()?;
        // the panel's response on the model built so far, its linear
        // parts (superposition needs them; a nonlinear part is left out)
        let linear = ModelSpec {
            vehicle: ctx.base.spec.vehicle.clone(),
            extension: ctx.base.spec.extension.linear_part(),
        };
        let panel = e.simulate_relief(&linear, &self.panel_relief(e, i, 1.0)?)?;
        let sh = ctx.base.shifts[i];
        Some(
            cols.iter()
                .map(|c| {
                    let s = superposed(base, &panel, c.value);
                    e.score(&s, e.column_shift(&s, sh), false)
                })
                .collect(),
        )
    }
    fn simulate_column(
        &self,
        ctx: &Context,
        i: usize,
        col: &Column,
        on: &ModelSpec,
    ) -> Option<Sim> {
        let e = &ctx.events[i];
        let mut relief = self.panel_relief(e, i, col.value)?;
        for (r, g) in relief.iter_mut().zip(&e.relief_m) {
            *r += g;
        }
        e.simulate_relief(&col.spec_on(on), &relief)
    }
    /// The largest material step over the crossings (the largest of all
    /// when none is material), each fitted on all its passes.
    fn parameter(&self, _: &Context, _: &CauseTable, _: usize, _: u64) -> Option<Parameter> {
        let steps = &self.steps;
        let pool: Vec<&PlaceStep> = if steps.iter().any(|s| s.material) {
            steps.iter().filter(|s| s.material).collect()
        } else {
            steps.iter().collect()
        };
        let s = pool
            .into_iter()
            .max_by(|a, b| a.height_m.abs().total_cmp(&b.height_m.abs()))?;
        Some(Parameter {
            name: self.param_name().into(),
            value: s.height_m,
            ci95: s.ci95,
        })
    }
    fn material(&self, _ctx: &Context, p: &Parameter) -> Result<(), String> {
        if self
            .steps
            .iter()
            .any(|s| s.material && s.height_m == p.value)
        {
            Ok(())
        } else {
            Err(format!(
                "no crossing's step is material: the largest, {:.1} mm [{:.1}, {:.1}], is under {:.0} mm, or its interval holds a flush panel, or the two lanes' passes alone do not both find it at its edge",
                1e3 * p.value,
                1e3 * p.ci95[0],
                1e3 * p.ci95[1],
                1e3 * MATERIAL_STEP_M
            ))
        }
    }
    fn per_place(&self) -> Vec<PlaceStep> {
        self.steps.clone()
    }
    fn evidence(&self, t: &CauseTable) -> Vec<String> {
        let all: Vec<usize> = (0..t.scores.len()).collect();
        let Some(best) = super::selection::best_column(t, &all) else {
            return Vec::new();
        };
        let listed: Vec<String> = self
            .steps
            .iter()
            .filter(|p| p.material)
            .map(|p| {
                format!(
                    "{} {:+.1} mm [{:+.1}, {:+.1}]",
                    p.id,
                    1e3 * p.height_m,
                    1e3 * p.ci95[0],
                    1e3 * p.ci95[1]
                )
            })
            .collect();
        vec![format!(
            "level_step: each crossing pass scored with its panel fitted on the crossing's passes at the other speeds; over all {} crossing passes the fitted heights explain most at {:.3} times their size (1: as fitted, 0: flush); material steps: {}",
            t.scores.iter().flatten().count(),
            t.columns[best].value,
            if listed.is_empty() {
                "none".to_string()
            } else {
                listed.join(", ")
            }
        )]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::events::Raw;
    use crate::diagnose::residuals::Base;
    use crate::places::Direction;

    /// The fast path (base run plus a scaled panel-only run) against the
    /// whole run over grooves and the scaled panel together.
    #[test]
    fn superposition_is_the_whole_run() {
        let place = crate::diagnose::causes::tests::crossing();
        let fs = 1000.0;
        let v = 30.0 / 3.6;
        let n = ((4.0 + place.window_m() / v + 1.2) * fs) as usize;
        let raw = Raw {
            place: &place,
            direction: Direction::Forward,
            speed_mps: v,
            fs_hz: fs,
            t0_s: 0.0,
            t_window_s: 4.0,
            t_gps_s: None,
            aligned: true,
        };
        // any measured record: the scores are not under test here
        let noise: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin()).collect();
        let e = Event::new(&raw, noise.clone(), noise).unwrap();
        let events = vec![e];
        let vehicle = QuarterCarParams::default();
        let base = Base::run(&events, &ModelSpec::base(vehicle.clone()));
        let cause = LevelStepCause {
            heldout: vec![Some(Panel {
                edge_m: 0.5,
                entry_m: -0.03,
                exit_m: 0.02,
            })],
            steps: Vec::new(),
        };
        let ctx = Context {
            events: &events,
            base: &base,
            latency: None,
        };
        let e = &events[0];
        let panel = e
            .simulate_relief(
                &ModelSpec::base(vehicle.clone()),
                &cause.panel_relief(e, 0, 1.0).unwrap(),
            )
            .unwrap();
        let col = Column {
            value: 0.75,
            extension: Extension::None,
        };
        let fast = superposed(base.sims[0].as_ref().unwrap(), &panel, col.value);
        let slow = cause
            .simulate_column(&ctx, 0, &col, &ModelSpec::base(vehicle.clone()))
            .unwrap();
        let peak = slow.seat_mps2.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(peak > 0.1, "the step moves the seat: {peak}");
        for (a, b) in fast
            .seat_mps2
            .iter()
            .zip(&slow.seat_mps2)
            .chain(fast.floor_mps2.iter().zip(&slow.floor_mps2))
        {
            assert!((a - b).abs() < 1e-9 * peak.max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn a_step_is_material_when_large_clear_of_flush_and_met_by_both_lanes() {
        assert!(LevelStepCause::is_material(-0.02, [-0.03, -0.01], true));
        assert!(!LevelStepCause::is_material(0.02, [-0.001, 0.04], true));
        assert!(!LevelStepCause::is_material(0.004, [0.003, 0.005], true));
        assert!(!LevelStepCause::is_material(0.014, [0.007, 0.021], false));
    }

    fn fit(edge_m: f64, start_m: f64, end_m: f64) -> PanelFit {
        PanelFit {
            edge_m,
            start_m,
            start_ci95_m: [start_m - 0.004, start_m + 0.004],
            end_m,
            end_ci95_m: [end_m - 0.004, end_m + 0.004],
            passes: [3, 3],
        }
    }

    #[test]
    fn both_lanes_must_find_the_step_at_its_edge() {
        let all = fit(0.5, -0.02, -0.012);
        let s = |a: PanelFit, b: PanelFit| {
            LevelStepCause::step_of("C1", &all, &[Some(a), Some(b)]).material
        };
        assert!(s(fit(0.5, -0.018, -0.01), fit(0.6, -0.023, -0.015)));
        // one lane's surface, not the panel: the other lane finds no step,
        // the opposite one, or one elsewhere
        assert!(!s(fit(0.5, -0.018, -0.01), fit(0.5, -0.002, -0.01)));
        assert!(!s(fit(0.5, -0.018, -0.01), fit(0.5, 0.01, -0.01)));
        assert!(!s(fit(0.5, -0.018, -0.01), fit(1.95, -0.02, -0.01)));
        let both = [
            Some(fit(0.5, -0.018, -0.01)),
            Some(fit(0.6, -0.023, -0.015)),
        ];
        let step = LevelStepCause::step_of("C1", &all, &both);
        assert_eq!(
            (step.height_m, step.lanes_m),
            (-0.02, [Some(-0.018), Some(-0.023)])
        );
        // a crossing driven one way only is listed, but not material
        let one_way = LevelStepCause::step_of("C1", &all, &[Some(fit(0.5, -0.02, -0.01)), None]);
        assert!(!one_way.material && one_way.lanes_m[1].is_none());
        assert_eq!(one_way.height_m, -0.02);
    }
}
