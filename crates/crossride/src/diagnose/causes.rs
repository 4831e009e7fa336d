//! The candidate causes: one trait, [`Cause`], one type per cause.
//!
//! A cause offers a grid of model extensions ([`Column`]: a parameter value
//! and the [`Extension`] it means, one column equal to the base model) and
//! scores each column on each event ([`CauseTable`]). Everything else (fit
//! on some passes, judge on others, intervals, the test) is done by
//! [`super::selection`] on that table, the same way for every cause. Adding
//! a cause is one new type implementing [`Cause`] and one line in
//! [`all_causes`].
//!
//! | type | parameter | events it can change |
//! | --- | --- | --- |
//! | [`WheelbaseCause`] | `wheelbase_m` (and the rear share, profiled out) | all |
//! | [`TireEnvelopeCause`] | `contact_length_m` | all (short features most) |
//! | [`GpsLatencyCause`] | `latency_s` | all with a GPS-only window |
//! | [`DamperAsymmetryCause`] | `rebound_to_compression` | all |
//! | [`WheelLiftoffCause`] | `static_deflection_m` | where the linear tire pulls |
//! | [`LevelStepCause`] | `level_step_m` (per crossing: its panel) | crossings |

use super::events::{Event, Score, Sim, SHIFT_LOCAL};
pub use super::level_step::LevelStepCause;
use super::residuals::Base;
use super::selection::{bootstrap_ci, lanes, profile_value};
use super::spectrum::{floor_gain2, ApproachSpectrum};
pub use super::table::{CauseName, CauseTable, Column};
use super::{Parameter, PlaceStep};
use crate::vehicle::ext_response::input_response;
use crate::vehicle::extended::{shifted, Extension, ModelSpec};
use rayon::prelude::*;

/// A receiver's nominal output latency, s: NMEA receivers emit the fix's
/// sentences within about 0.1 s of its epoch. The base model assumes it;
/// `gps_latency` is a cause only beyond it.
pub const NOMINAL_LATENCY_S: f64 = 0.1;

/// What a cause is fitted and judged on.
pub struct Context<'a> {
    /// The events.
    pub events: &'a [Event],
    /// The base model on them.
    pub base: &'a Base,
    /// The captures' GPS latency as the passes stage estimated it (pooled
    /// over the captures): `(τ s, 95 % interval)`.
    pub latency: Option<(f64, [f64; 2])>,
}

/// A candidate cause.
pub trait Cause: Sync {
    /// Its name (one of [`super::CAUSES`]).
    fn name(&self) -> CauseName;
    /// Name of its parameter, with unit.
    fn param_name(&self) -> &'static str;
    /// The grid, and the index of the neutral column.
    fn columns(&self, ctx: &Context) -> (Vec<Column>, usize);
    /// Score every column on event `i` (None: the cause cannot change this
    /// event's prediction). The default simulates each column's model.
    fn score_event(&self, ctx: &Context, i: usize, cols: &[Column]) -> Option<Vec<Score>> {
        simulate_columns(ctx, i, cols)
    }
    /// The parameter fitted on all events with its 95 % interval. Default:
    /// the profile's minimum, and a bootstrap over events.
    fn parameter(
        &self,
        ctx: &Context,
        t: &CauseTable,
        reps: usize,
        seed: u64,
    ) -> Option<Parameter> {
        let all: Vec<usize> = (0..t.scores.len()).collect();
        self.fit_on(ctx, t, &all, reps, seed)
    }
    /// The parameter fitted on `events` of table `t`: the profile's minimum,
    /// and a bootstrap over those events (whole lanes when they span enough).
    fn fit_on(
        &self,
        ctx: &Context,
        t: &CauseTable,
        events: &[usize],
        reps: usize,
        seed: u64,
    ) -> Option<Parameter> {
        Some(Parameter {
            name: self.param_name().into(),
            value: profile_value(t, events, None)?,
            ci95: bootstrap_ci(t, events, &lanes(ctx.events), reps, seed)?,
        })
    }
    /// Sentences with figures from the cause's own table (default: none).
    fn evidence(&self, _t: &CauseTable) -> Vec<String> {
        Vec::new()
    }
    /// Event `i` simulated with column `col` added to the model `on`,
    /// preprocessed. Default: the column's extension over the catalogue's
    /// relief.
    fn simulate_column(
        &self,
        ctx: &Context,
        i: usize,
        col: &Column,
        on: &ModelSpec,
    ) -> Option<Sim> {
        ctx.events[i].simulate(&col.spec_on(on))
    }
    /// The parameter place by place, for a cause whose parameter is a
    /// place's own (default: none).
    fn per_place(&self) -> Vec<PlaceStep> {
        Vec::new()
    }
    /// Is the fitted parameter far enough from the base model to matter?
    /// Default: yes (the held-out gain decides).
    fn material(&self, _ctx: &Context, _p: &Parameter) -> Result<(), String> {
        Ok(())
    }
    /// The table (events scored in parallel).
    fn table(&self, ctx: &Context) -> CauseTable {
        let (columns, neutral) = self.columns(ctx);
        let scores = (0..ctx.events.len())
            .into_par_iter()
            .map(|i| {
                ctx.base.scores[i]?;
                self.score_event(ctx, i, &columns)
            })
            .collect();
        self.table_of(columns, neutral, scores)
    }
    /// This cause's table of `columns` and their `scores`.
    fn table_of(
        &self,
        columns: Vec<Column>,
        neutral: usize,
        scores: Vec<Option<Vec<Score>>>,
    ) -> CauseTable {
        CauseTable {
            cause: self.name(),
            param_name: self.param_name(),
            columns,
            neutral,
            scores,
        }
    }
}

/// Every cause the library knows, in the order of [`super::CAUSES`]; the
/// level step comes fitted to the day's crossings
/// ([`LevelStepCause::fit`]).
pub fn all_causes(level_step: LevelStepCause) -> Vec<Box<dyn Cause>> {
    vec![
        Box::new(WheelbaseCause),
        Box::new(TireEnvelopeCause),
        Box::new(GpsLatencyCause),
        Box::new(DamperAsymmetryCause),
        Box::new(WheelLiftoffCause),
        Box::new(level_step),
    ]
}

fn spec_with(ctx: &Context, col: &Column) -> ModelSpec {
    col.spec_on(&ctx.base.spec)
}

impl Column {
    /// The column's extension added to the model `on` (the base model, or
    /// the extended model a forward selection has built so far).
    pub fn spec_on(&self, on: &ModelSpec) -> ModelSpec {
        ModelSpec {
            vehicle: on.vehicle.clone(),
            extension: on.extension.with(&self.extension),
        }
    }
}

/// Simulate each column's model on event `i`, shift refined about the base
/// model's (a pass the passes stage could not align is searched again over
/// the whole wide range with each column's own response), and score it.
pub fn simulate_columns(ctx: &Context, i: usize, cols: &[Column]) -> Option<Vec<Score>> {
    let e = &ctx.events[i];
    let sh = ctx.base.shifts[i];
    cols.iter()
        .map(|c| {
            let s = e.simulate(&spec_with(ctx, c))?;
            Some(e.score(&s, e.column_shift(&s, sh), false))
        })
        .collect()
}

/// A grid from `lo` to `hi` in steps of `step`, all three in the unit of
/// the parameter gridded (m, s or dimensionless).
fn grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step).round() as usize;
    (0..=n).map(|k| lo + k as f64 * step).collect()
}

/// `wheelbase`: a rear axle meets everything `L/v` later. The response of
/// the linear car is `(1 − w)·front + w·front(t − L/v)`: one base run per
/// event, every (L, w) by delay and sum.
pub struct WheelbaseCause;

/// Rear shares tried (profiled out of the reported wheelbase).
const REAR_SHARES: [f64; 6] = [0.2, 0.3, 0.4, 0.5, 0.6, 0.7];

impl Cause for WheelbaseCause {
    fn name(&self) -> CauseName {
        CauseName::Wheelbase
    }
    fn param_name(&self) -> &'static str {
        "wheelbase_m"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let mut c = vec![Column {
            value: 0.0,
            extension: Extension::None,
        }];
        for l in grid(1.5, 4.0, 0.05) {
            for w in REAR_SHARES {
                c.push(Column {
                    value: l,
                    extension: Extension::Wheelbase {
                        wheelbase_m: l,
                        rear_share: w,
                    },
                });
            }
        }
        (c, 0)
    }
    fn score_event(&self, ctx: &Context, i: usize, cols: &[Column]) -> Option<Vec<Score>> {
        let e = &ctx.events[i];
        let base = ctx.base.sims[i].as_ref()?;
        let sh = ctx.base.shifts[i];
        let mut out = Vec::with_capacity(cols.len());
        // per wheelbase: the rear axle's seat and floor, and on a crossing
        // its high-passed floor; the column's high-passed floor is then the
        // same sum of the front's and the rear's (the filter is linear and
        // starts from rest), one filter per wheelbase, not per column
        let mut cache: Option<RearAxle> = None;
        let front_hp = (!e.is_bump)
            .then(|| e.relief_highpassed(&base.floor_mps2))
            .flatten();
        let mut s = Sim {
            seat_mps2: base.seat_mps2.clone(),
            floor_mps2: base.floor_mps2.clone(),
            tire_force_n: Vec::new(),
            susp_defl_m: Vec::new(),
        };
        let mut column_hp = front_hp.clone().unwrap_or_default();
        for c in cols {
            let Extension::Wheelbase {
                wheelbase_m,
                rear_share,
            } = c.extension
            else {
                out.push(wheelbase_score(e, base, sh));
                continue;
            };
            if cache.as_ref().is_none_or(|k| k.0 != wheelbase_m) {
                let lag = wheelbase_m / e.speed_mps * e.fs_hz;
                let rear_floor = shifted(&base.floor_mps2, lag);
                let rear_hp = front_hp
                    .as_ref()
                    .and_then(|_| e.relief_highpassed(&rear_floor));
                cache = Some((
                    wheelbase_m,
                    shifted(&base.seat_mps2, lag),
                    rear_floor,
                    rear_hp,
                ));
            }
            let (_, rs, rf, rear_hp) = cache.as_ref()?;
            let mix = |out: &mut [f64], front: &[f64], rear: &[f64]| {
                for ((o, a), b) in out.iter_mut().zip(front).zip(rear) {
                    *o = (1.0 - rear_share) * a + rear_share * b;
                }
            };
            mix(&mut s.seat_mps2, &base.seat_mps2, rs);
            mix(&mut s.floor_mps2, &base.floor_mps2, rf);
            if e.is_bump {
                // Demeaning does not commute with the delay: redo it.
                e.preprocess(&mut s.seat_mps2);
                e.preprocess(&mut s.floor_mps2);
            }
            let b = e.best_shift(&s, sh, 2);
            match (&front_hp, rear_hp) {
                (Some(f), Some(r)) => {
                    mix(&mut column_hp, f, r);
                    out.push(Score::nan(e.hp_score_of(&column_hp, b)));
                }
                _ => out.push(wheelbase_score(e, &s, b)),
            }
        }
        Some(out)
    }
}

/// One wheelbase's rear axle on an event: the wheelbase, its seat and
/// floor, and its high-passed floor (None on a bump).
type RearAxle = (f64, Vec<f64>, Vec<f64>, Option<Vec<f64>>);

/// A wheelbase column's score: on a bump the seat and floor residual, on a
/// crossing the floor residual above 20 Hz ([`Event::hp_score`]), where the
/// rear axle's groove transients stand out of the unsimulated random
/// surface's response.
fn wheelbase_score(e: &Event, s: &Sim, shift: i64) -> Score {
    if e.is_bump {
        e.score(s, shift, false)
    } else {
        Score::nan(e.hp_score(s, shift))
    }
}

/// `tire_envelope`: the tire's input is the road averaged over a fixed
/// contact length. Scored on each pass's approach-road floor spectrum
/// ([`super::spectrum`]): the misfit (ln PSD, road level and slope fitted
/// per pass) of the base car behind a footprint of each length.
pub struct TireEnvelopeCause;

/// Seconds kept clear between the approach stretch and the place's relief
/// (an unaligned window is about a metre off).
const APPROACH_MARGIN_S: f64 = 0.3;

impl Cause for TireEnvelopeCause {
    fn name(&self) -> CauseName {
        CauseName::TireEnvelope
    }
    fn param_name(&self) -> &'static str {
        "contact_length_m"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let c = grid(0.0, 0.5, 0.02)
            .into_iter()
            .map(|l| Column {
                value: l,
                extension: Extension::TireEnvelope {
                    contact_length_m: l,
                },
            })
            .collect();
        (c, 0)
    }
    fn evidence(&self, t: &CauseTable) -> Vec<String> {
        let all: Vec<usize> = (0..t.scores.len()).collect();
        let used = t.scores.iter().flatten().count();
        let Some(best) = super::selection::best_column(t, &all) else {
            return Vec::new();
        };
        let sum = |c: usize| t.scores.iter().flatten().map(|s| s[c].primary).sum::<f64>();
        let (b, e) = (sum(t.neutral), sum(best));
        let l = t.columns[best].value;
        let mut s = format!(
            "approach-road floor spectra of {used} passes (4–120 Hz, road level and slope fitted per pass): log misfit {:.3} per pass with a point contact, {:.3} with a {l:.2} m footprint",
            b / used.max(1) as f64,
            e / used.max(1) as f64
        );
        if l > 0.0 {
            s.push_str(&format!(
                " (its first null at {:.1} cycles/m: {:.0} Hz at 30 km/h, {:.0} Hz at 50 km/h: a fall-off fixed in spatial, not temporal, frequency)",
                1.0 / l,
                30.0 / 3.6 / l,
                50.0 / 3.6 / l
            ));
        }
        vec![s]
    }
    fn table(&self, ctx: &Context) -> CauseTable {
        let (columns, neutral) = self.columns(ctx);
        let vehicle = &ctx.base.spec.vehicle;
        let scores = ctx
            .events
            .par_iter()
            .enumerate()
            .map(|(i, e)| {
                ctx.base.scores[i]?;
                let end = e
                    .lead
                    .saturating_sub((APPROACH_MARGIN_S * e.fs_hz) as usize);
                let sp =
                    ApproachSpectrum::new(&e.floor_mps2[..end], e.fs_hz, e.approach_speed_mps)?;
                // the model built so far filters the road too (a rear
                // axle's comb): its linear parts at the approach speed
                let on = ctx.base.spec.extension.linear_part();
                let dx_m = e.approach_speed_mps / e.fs_hz;
                let log_h2: Vec<f64> = floor_gain2(vehicle, &sp.f_hz)
                    .iter()
                    .zip(&sp.f_hz)
                    .map(|(h, f)| {
                        let theta = std::f64::consts::TAU * f / e.fs_hz;
                        let g = input_response(&on, theta, dx_m).map_or(1.0, |g| g.norm_sqr());
                        (h * g).max(1e-300).ln()
                    })
                    .collect();
                Some(
                    columns
                        .iter()
                        .map(|c| {
                            let Extension::TireEnvelope { contact_length_m } = c.extension else {
                                return Score::nan(f64::NAN);
                            };
                            Score::nan(sp.misfit(&log_h2, contact_length_m))
                        })
                        .collect(),
                )
            })
            .collect();
        self.table_of(columns, neutral, scores)
    }
}

/// `damper_asymmetry`: rebound damping `r` times compression, mean c1.
pub struct DamperAsymmetryCause;

/// Fewest bump passes the damper ratio is fitted on alone.
const MIN_BUMPS_FOR_RATIO: usize = 5;

impl Cause for DamperAsymmetryCause {
    fn name(&self) -> CauseName {
        CauseName::DamperAsymmetry
    }
    fn param_name(&self) -> &'static str {
        "rebound_to_compression"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let mut v = vec![0.5, 0.75];
        v.extend(grid(1.0, 6.0, 0.5));
        let neutral = v.iter().position(|r| *r == 1.0).unwrap_or(0);
        let c = v
            .into_iter()
            .map(|r| Column {
                value: r,
                extension: Extension::DamperAsymmetry {
                    rebound_to_compression: r,
                },
            })
            .collect();
        (c, neutral)
    }
    /// Fitted on the bump passes alone when there are enough: on a
    /// crossing the random surface, which the model does not know, moves
    /// the suspension as much as the rails do, so the model's damper
    /// switches between rebound and compression at the wrong instants and
    /// the crossings pull the ratio toward 1 (on a 3.29 day, with the true
    /// vehicle: 2.43 from 35 crossing passes, 2.97 from 10 bump passes).
    fn parameter(
        &self,
        ctx: &Context,
        t: &CauseTable,
        reps: usize,
        seed: u64,
    ) -> Option<Parameter> {
        let bumps: Vec<usize> = (0..t.scores.len())
            .filter(|&i| ctx.events[i].is_bump && t.scores[i].is_some())
            .collect();
        let used = if bumps.len() >= MIN_BUMPS_FOR_RATIO {
            bumps
        } else {
            (0..t.scores.len()).collect()
        };
        self.fit_on(ctx, t, &used, reps, seed)
    }
    /// An asymmetry only when its interval excludes a symmetric damper.
    fn material(&self, _ctx: &Context, p: &Parameter) -> Result<(), String> {
        if p.ci95[0] > 1.0 || p.ci95[1] < 1.0 {
            Ok(())
        } else {
            Err(format!(
                "ratio {:.2} [{:.2}, {:.2}] does not exclude a symmetric damper",
                p.value, p.ci95[0], p.ci95[1]
            ))
        }
    }
}

/// `wheel_liftoff`: the tire cannot pull. Only events where the linear
/// tire's dynamic deflection goes beyond the smallest static deflection
/// tried are changed.
pub struct WheelLiftoffCause;

const LIFTOFF_MIN_M: f64 = 0.008;

/// How far a fitted static deflection may lie from the vehicle's own
/// (either way) for the lift-off to be material.
const LIFTOFF_OWN_FACTOR: f64 = 1.25;

impl Cause for WheelLiftoffCause {
    fn name(&self) -> CauseName {
        CauseName::WheelLiftoff
    }
    fn param_name(&self) -> &'static str {
        "static_deflection_m"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let mut c = vec![Column {
            value: f64::INFINITY,
            extension: Extension::None,
        }];
        for s in grid(LIFTOFF_MIN_M, 0.048, 0.004) {
            c.push(Column {
                value: s,
                extension: Extension::WheelLiftoff {
                    static_deflection_m: s,
                },
            });
        }
        (c, 0)
    }
    /// Fitted on the whole record of each pass the cause applies to, not
    /// on the high-passed groove windows the cause is judged on: there the
    /// model, which lacks the random surface that also unloads the tire,
    /// needs more lift-off than there is (about 20 and 18 mm on two days of
    /// 23.3 mm, intervals excluding it; about 22 and 20 mm over the record,
    /// intervals holding it).
    fn parameter(
        &self,
        ctx: &Context,
        t: &CauseTable,
        reps: usize,
        seed: u64,
    ) -> Option<Parameter> {
        let scores: Vec<Option<Vec<Score>>> = (0..t.scores.len())
            .into_par_iter()
            .map(|i| {
                t.scores[i].as_ref()?;
                simulate_columns(ctx, i, &t.columns)
            })
            .collect();
        let full = self.table_of(t.columns.clone(), t.neutral, scores);
        let all: Vec<usize> = (0..full.scores.len()).collect();
        self.fit_on(ctx, &full, &all, reps, seed)
    }
    /// The wheel leaves the road where its dynamic deflection exceeds its
    /// static one, and the static deflection is the vehicle's own (its
    /// load over K2): a fitted value whose interval stays far from it
    /// contradicts the calibrated car, and the lift-off is standing in
    /// for something else. Beside a rear axle, on a day with no lift-off
    /// hidden (seed 5600), the fit gave 16 mm [13, 18] against the
    /// vehicle's 23 mm (11 mm once the vehicle was refitted with it), with
    /// a 64 % lower groove residual and an a_wz error twice as large; on
    /// two lift-off days (seeds 351, 352) it gave 38 mm [23, 38] and
    /// 22 mm [20, 26].
    fn material(&self, ctx: &Context, p: &Parameter) -> Result<(), String> {
        let own = ctx.base.spec.vehicle.static_tire_deflection_m();
        let (lo, hi) = (own / LIFTOFF_OWN_FACTOR, own * LIFTOFF_OWN_FACTOR);
        if p.ci95[1] >= lo && p.ci95[0] <= hi {
            Ok(())
        } else {
            Err(format!(
                "static deflection {:.1} mm [{:.1}, {:.1}] is not within a factor {LIFTOFF_OWN_FACTOR} of the vehicle's own {:.1} mm",
                1e3 * p.value,
                1e3 * p.ci95[0],
                1e3 * p.ci95[1],
                1e3 * own
            ))
        }
    }
    fn score_event(&self, ctx: &Context, i: usize, cols: &[Column]) -> Option<Vec<Score>> {
        let base = ctx.base.sims[i].as_ref()?;
        let p = &ctx.base.spec.vehicle;
        let min_dyn_m = base
            .tire_force_n
            .iter()
            .map(|f| (f - p.static_tire_load_n()) / p.k2_n_per_m)
            .fold(f64::INFINITY, f64::min);
        if min_dyn_m > -LIFTOFF_MIN_M {
            return None;
        }
        // Scored on the floor near the grooves (or the bump) alone, above
        // 20 Hz ([`Event::relief_score`]): a wheel that cannot be pulled
        // into a groove changes the floor there for tens of ms and over a
        // broad band, while on a crossing the random surface, which the
        // model does not know, fills the whole record below the wheel hop.
        // Over the whole record the gain was diluted to 1–2 % and not
        // significant on 5 of 6 lift-off days.
        let e = &ctx.events[i];
        let sh = ctx.base.shifts[i];
        cols.iter()
            .map(|c| {
                let s = e.simulate(&spec_with(ctx, c))?;
                let b = e.best_shift(&s, sh, SHIFT_LOCAL);
                Some(Score::nan(e.relief_score(&s, b)))
            })
            .collect()
    }
}

/// `gps_latency`: a window placed from GPS alone lies `v·τ + c` ahead of
/// where the accelerometer puts it. Scored per event as the squared error
/// of that prediction (m²), `c` the mean over all events at each τ.
pub struct GpsLatencyCause;

/// Materiality of a latency: at least this much beyond the nominal, s
/// (1.4 m more window shift at 50 km/h).
pub const LATENCY_MARGIN_S: f64 = 0.1;

/// The GPS window's lead on the accelerometer's, m (aligned passes only:
/// an unaligned window is itself the latency model's guess).
fn gps_obs(e: &Event) -> Option<f64> {
    if !e.aligned {
        return None;
    }
    Some(e.speed_mps * (e.t_gps_s? - e.t_window_s))
}

impl Cause for GpsLatencyCause {
    fn name(&self) -> CauseName {
        CauseName::GpsLatency
    }
    fn param_name(&self) -> &'static str {
        "latency_s"
    }
    fn columns(&self, _: &Context) -> (Vec<Column>, usize) {
        let mut v = vec![NOMINAL_LATENCY_S];
        v.extend(grid(-1.0, 3.0, 0.02));
        let c = v
            .into_iter()
            .map(|t| Column {
                value: t,
                extension: Extension::GpsLatency { latency_s: t },
            })
            .collect();
        (c, 0)
    }
    /// The passes stage's estimate ([`crate::places::latency`]), the same
    /// value and interval `passes` reports for the capture (pooled over
    /// several captures): one estimator, not a second opinion.
    fn parameter(&self, ctx: &Context, _: &CauseTable, _: usize, _: u64) -> Option<Parameter> {
        let (value, ci95) = ctx.latency?;
        Some(Parameter {
            name: self.param_name().into(),
            value,
            ci95,
        })
    }
    fn material(&self, _ctx: &Context, p: &Parameter) -> Result<(), String> {
        let estimable = p.ci95[1] > p.ci95[0];
        if estimable
            && p.ci95[0] > NOMINAL_LATENCY_S
            && p.value >= NOMINAL_LATENCY_S + LATENCY_MARGIN_S
        {
            Ok(())
        } else {
            Err(format!(
                "latency {:.3} s [{:.3}, {:.3}] is not beyond the nominal {NOMINAL_LATENCY_S} s by {LATENCY_MARGIN_S} s with an estimable interval above the nominal",
                p.value, p.ci95[0], p.ci95[1]
            ))
        }
    }
    fn table(&self, ctx: &Context) -> CauseTable {
        let (columns, neutral) = self.columns(ctx);
        let obs: Vec<Option<(f64, f64)>> = ctx
            .events
            .iter()
            .map(|e| gps_obs(e).map(|s| (e.speed_mps, s)))
            .collect();
        // The lead is τ·v plus an offset of the place and direction (the
        // antenna's place on the car, and the catalogue's error along the
        // road, which changes sign with the direction: the passes stage's
        // model, `crate::places::latency`), so each (place, direction)
        // group has its own constant and the slope is met within groups.
        let group: Vec<(String, bool)> = ctx
            .events
            .iter()
            .map(|e| {
                (
                    e.place_id.clone(),
                    e.direction == crate::places::Direction::Forward,
                )
            })
            .collect();
        let consts: Vec<std::collections::BTreeMap<&(String, bool), f64>> = columns
            .iter()
            .map(|c| {
                let mut sums: std::collections::BTreeMap<&(String, bool), (f64, f64)> =
                    std::collections::BTreeMap::new();
                for (g, o) in group.iter().zip(&obs) {
                    if let Some((v, s)) = o {
                        let e = sums.entry(g).or_default();
                        e.0 += s - c.value * v;
                        e.1 += 1.0;
                    }
                }
                sums.into_iter().map(|(g, (a, n))| (g, a / n)).collect()
            })
            .collect();
        // A group met at one speed fixes its constant and leaves nothing
        // for the slope (a single pass: a residual of exactly 0 at every
        // latency, and a relative gain of 0 / 0): its passes are not scored.
        let mut speeds: std::collections::BTreeMap<&(String, bool), Vec<f64>> =
            std::collections::BTreeMap::new();
        for (g, o) in group.iter().zip(&obs) {
            if let Some((v, _)) = o {
                speeds.entry(g).or_default().push(v * 3.6);
            }
        }
        let sloped = |g: &(String, bool)| {
            speeds
                .get(g)
                .is_some_and(|v| crate::stats::groups_by_gap(v, 4.0).len() >= 2)
        };
        let scores = obs
            .iter()
            .zip(&group)
            .map(|(o, g)| {
                let (v, s) = (*o).filter(|_| sloped(g))?;
                Some(
                    columns
                        .iter()
                        .zip(&consts)
                        .map(|(c, k)| {
                            let r = s - c.value * v - k[g];
                            Score::nan(r * r)
                        })
                        .collect(),
                )
            })
            .collect();
        self.table_of(columns, neutral, scores)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::diagnose::events::Raw;
    use crate::diagnose::selection::profile_value;
    use crate::places::{Bump, Direction, Place, PlaceKind};
    use crate::vehicle::QuarterCarParams;

    #[test]
    fn cause_names_are_the_serde_names_in_the_order_tried() {
        let names: Vec<&str> = all_causes(LevelStepCause::default())
            .iter()
            .map(|c| c.name().as_str())
            .collect();
        assert_eq!(names, super::super::CAUSES);
        for c in CauseName::ALL {
            assert_eq!(serde_json::to_string(&c).unwrap(), format!("\"{c}\""));
        }
    }

    fn bump() -> Place {
        Place {
            index: 0,
            id: "B1".into(),
            name: String::new(),
            lon_deg: 0.0,
            lat_deg: 0.0,
            road_bearing_deg: 0.0,
            kind: PlaceKind::Bump(Bump {
                shape: "arc".into(),
                chord_m: 3.0,
                height_m: 0.08,
                lead_m: 5.0,
            }),
        }
    }

    /// A pass over `place` at `speed_kmh` with 4 s of record before the
    /// window and 1.2 s after, and that record's length in samples.
    fn raw_at(place: &Place, speed_kmh: f64) -> (Raw<'_>, usize) {
        let v = speed_kmh / 3.6;
        let n = ((4.0 + place.window_m() / v + 1.2) * 1000.0) as usize;
        let raw = Raw {
            place,
            direction: Direction::Forward,
            speed_mps: v,
            fs_hz: 1000.0,
            t0_s: 0.0,
            t_window_s: 4.0,
            t_gps_s: None,
            aligned: true,
        };
        (raw, n)
    }

    /// `truth`'s noise-free response over the pass `raw`.
    fn measured(truth: &ModelSpec, raw: &Raw, n: usize) -> crate::vehicle::discrete::Outputs {
        let zero = Event::new(raw, vec![0.0; n], vec![0.0; n]).unwrap();
        truth.simulate(&zero.relief_m, 1e-3, raw.speed_mps).unwrap()
    }

    /// Noise-free passes simulated with `truth`: events whose measurement is
    /// that model's response.
    fn events(truth: &ModelSpec, place: &Place) -> Vec<Event> {
        [20.0, 30.0, 40.0, 50.0]
            .iter()
            .map(|&kmh| {
                let (raw, n) = raw_at(place, kmh);
                let out = measured(truth, &raw, n);
                Event::new(&raw, out.seat_acc_mps2, out.floor_acc_mps2).unwrap()
            })
            .collect()
    }

    /// A double-track crossing (the catalogue's defaults, 30 mm grooves).
    pub(in crate::diagnose) fn crossing() -> Place {
        Place {
            id: "C1".into(),
            kind: PlaceKind::Crossing(crate::places::Crossing {
                tracks: 2,
                severity: None,
                approach_m: 3.5,
                gauge_m: 1.5,
                between_tracks_m: 3.0,
                groove_width_m: 0.10,
                groove_depth_m: 0.03,
            }),
            ..bump()
        }
    }

    fn fitted(cause: &dyn Cause, truth: Extension) -> f64 {
        fitted_on(cause, truth, &bump())
    }

    fn fitted_on(cause: &dyn Cause, truth: Extension, place: &Place) -> f64 {
        let p = QuarterCarParams::default();
        let truth = ModelSpec {
            vehicle: p.clone(),
            extension: truth,
        };
        let ev = events(&truth, place);
        let base = Base::run(&ev, &ModelSpec::base(p));
        let ctx = Context {
            events: &ev,
            base: &base,
            latency: None,
        };
        let t = cause.table(&ctx);
        let all: Vec<usize> = (0..ev.len()).collect();
        profile_value(&t, &all, None).unwrap()
    }

    #[test]
    fn the_latency_scores_only_places_met_at_two_speeds() {
        // passes stamped 0.4 s late: at C1 at four speeds, at B1 at one
        let p = QuarterCarParams::default();
        let truth = ModelSpec::base(p.clone());
        let (c1, b1) = (crossing(), bump());
        let mut ev = events(&truth, &c1);
        ev.extend(events(&truth, &b1).into_iter().take(1));
        for e in &mut ev {
            e.t_gps_s = Some(e.t_window_s + 0.4);
        }
        let base = Base::run(&ev, &truth);
        let ctx = Context {
            events: &ev,
            base: &base,
            latency: None,
        };
        let t = GpsLatencyCause.table(&ctx);
        let scored: Vec<bool> = t.scores.iter().map(Option::is_some).collect();
        assert_eq!(scored, [true, true, true, true, false]);
        let all: Vec<usize> = (0..4).collect();
        let v = profile_value(&t, &all, None).unwrap();
        assert!((v - 0.4).abs() < 0.05, "latency {v}");
    }

    #[test]
    fn a_liftoff_far_from_the_vehicles_own_static_deflection_is_not_material() {
        let p = QuarterCarParams::default();
        let own = p.static_tire_deflection_m();
        let ev = events(&ModelSpec::base(p.clone()), &bump());
        let base = Base::run(&ev, &ModelSpec::base(p));
        let ctx = Context {
            events: &ev,
            base: &base,
            latency: None,
        };
        let par = |v: f64, lo: f64, hi: f64| Parameter {
            name: "static_deflection_m".into(),
            value: v,
            ci95: [lo, hi],
        };
        let c = WheelLiftoffCause;
        // the interval holds the vehicle's own, or reaches within the factor
        assert!(c.material(&ctx, &par(own, 0.9 * own, 1.1 * own)).is_ok());
        assert!(c
            .material(&ctx, &par(0.7 * own, 0.6 * own, 0.85 * own))
            .is_ok());
        assert!(c
            .material(&ctx, &par(1.4 * own, 1.2 * own, 1.6 * own))
            .is_ok());
        // half of it, as beside a rear axle on a day without a lift-off
        let e = c
            .material(&ctx, &par(0.5 * own, 0.35 * own, 0.6 * own))
            .unwrap_err();
        assert!(e.contains("vehicle's own"), "{e}");
        assert!(c
            .material(&ctx, &par(2.0 * own, 1.8 * own, 2.2 * own))
            .is_err());
    }

    #[test]
    fn noise_free_wheelbase_is_recovered() {
        let l = fitted(
            &WheelbaseCause,
            Extension::Wheelbase {
                wheelbase_m: 2.63,
                rear_share: 0.4,
            },
        );
        assert!((l - 2.63).abs() < 0.03, "{l}");
    }

    #[test]
    fn noise_free_damper_ratio_is_recovered() {
        let r = fitted(
            &DamperAsymmetryCause,
            Extension::DamperAsymmetry {
                rebound_to_compression: 3.0,
            },
        );
        assert!((r - 3.0).abs() < 0.25, "{r}");
    }

    #[test]
    fn noise_free_liftoff_is_recovered_near_the_grooves() {
        // The Table 2 car's static deflection, 23.3 mm, on a double-track
        // crossing with 30 mm flangeways; the grid is 4 mm.
        let truth = QuarterCarParams::default().static_tire_deflection_m();
        let s = fitted_on(
            &WheelLiftoffCause,
            Extension::WheelLiftoff {
                static_deflection_m: truth,
            },
            &crossing(),
        );
        assert!((s - truth).abs() < 0.002, "{s} for {truth}");
    }

    #[test]
    fn relief_score_sees_only_the_features() {
        // A measurement equal to the model scores 0; a disturbance on the
        // random road after the last groove's transient raises the whole-
        // range score and leaves the relief score at 0.
        let spec = ModelSpec::base(QuarterCarParams::default());
        let place = crossing();
        let (raw, n) = raw_at(&place, 30.0);
        let out = measured(&spec, &raw, n);
        let clean =
            Event::new(&raw, out.seat_acc_mps2.clone(), out.floor_acc_mps2.clone()).unwrap();
        let sim = clean.simulate(&spec).unwrap();
        assert!(clean.relief_score(&sim, 0) < 1e-20);
        let last = clean.relief_m.iter().rposition(|h| *h != 0.0).unwrap();
        let at = last + 200;
        assert!(at + 50 < clean.range.end, "{at} {:?}", clean.range);
        let mut floor = out.floor_acc_mps2;
        for (k, a) in floor.iter_mut().enumerate().skip(at).take(50) {
            *a += 5.0 * (k as f64 * 0.7).sin();
        }
        let hit = Event::new(&raw, out.seat_acc_mps2, floor).unwrap();
        assert!(hit.score(&sim, 0, false).primary > 1e-3);
        assert!(
            hit.relief_score(&sim, 0) < 1e-6,
            "{}",
            hit.relief_score(&sim, 0)
        );
    }
}
