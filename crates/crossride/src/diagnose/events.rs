//! The measured passes as [`Event`]s the models can be run against, and a
//! model's [`Score`] on one event.
//!
//! An event is one usable pass (bump or crossing) with its record segment,
//! the catalogue's deterministic relief under the front wheel (the arc, or
//! the flangeways: the random crossing surface is unknown and stays in the
//! residual), and its analysis range. Bump segments are compared after
//! removing their mean over the range (as the vehicle fit does); crossing
//! segments after the calibration's extra high-pass (2 Hz, twice) on both
//! sides, which removes the body response to the unknown level step at the
//! approach and keeps the rail hits.

use crate::calibrate::calibration::CaptureData;
use crate::calibrate::roughness::stat_filters;
use crate::comfort::{Sos, Weighting};
use crate::places::{Catalog, Direction, PassFlag, Place, PlaceKind, Severity};
use crate::vehicle::discrete::level_lead;
use crate::vehicle::extended::ModelSpec;
use crate::vehicle::Outputs;

/// Seconds of record before the window start.
pub const PRE_S: f64 = 4.0;
/// Seconds of record after the window end.
pub const POST_S: f64 = 1.2;
/// Longest rear-axle distance whose echo the analysis range must hold, m.
pub const ECHO_MAX_M: f64 = 4.0;
/// Largest per-event time refinement of the base model, samples.
pub const SHIFT_SEARCH: i64 = 40;
/// Search of the base model's shift for a pass the passes stage could not
/// align, s.
pub const WIDE_SEARCH_S: f64 = 1.5;
/// Time refinement around the base model's shift for an extension, samples.
pub const SHIFT_LOCAL: i64 = 8;

/// One pass.
#[derive(Clone, Debug)]
pub struct Event {
    /// Place id and window start.
    pub label: String,
    /// Catalogue id.
    pub place_id: String,
    /// The place.
    pub place: Place,
    /// A bump (else a crossing).
    pub is_bump: bool,
    /// Crossing rating, if rated.
    pub severity: Option<Severity>,
    /// Direction of travel.
    pub direction: Direction,
    /// Pass speed, m/s.
    pub speed_mps: f64,
    /// Mean speed over the record before the window (the approach road),
    /// m/s, from the GPS track; the pass speed when the track has no fix
    /// there. The driver may still be braking or accelerating there.
    pub approach_speed_mps: f64,
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// Logger time of the first sample, s.
    pub t0_s: f64,
    /// Window start (front wheel), aligned, s.
    pub t_window_s: f64,
    /// Window start from GPS alone, s.
    pub t_gps_s: Option<f64>,
    /// Did the passes stage align the window on the accelerometer (not
    /// `weak_alignment`)? If not, its window is the latency model's guess.
    pub aligned: bool,
    /// Measured seat, preprocessed, m/s² (`_mps2`).
    pub seat_mps2: Vec<f64>,
    /// Measured floor, preprocessed, m/s² (`_mps2`).
    pub floor_mps2: Vec<f64>,
    /// Analysis range, samples.
    pub range: std::ops::Range<usize>,
    /// Measured seat a_wz over the range (Wk of the preprocessed signal),
    /// m/s² (`_mps2`).
    pub awz_measured_mps2: f64,
    /// The catalogue relief under the front wheel at every sample, m.
    pub relief_m: Vec<f64>,
    /// First sample where the relief departs from zero (the model is at
    /// rest before it).
    pub lead: usize,
    /// 1 / measured energy over the range: seat, floor.
    pub weights: (f64, f64),
    hp: Option<Sos>,
    /// The measured floor above [`RELIEF_HP_HZ`] and its energy over the
    /// range (see [`Event::relief_score`]).
    relief_hp: Option<(Sos, Vec<f64>, f64)>,
}

/// The relief score's window about each feature, s: from this far ahead
/// (the shift's uncertainty)...
pub const RELIEF_BEFORE_S: f64 = 0.010;
/// ... to this far behind (the wheel's and body's transient).
pub const RELIEF_AFTER_S: f64 = 0.080;
/// Corner of the relief score's high-pass, Hz: above the body modes and
/// the wheel hop, where the random surface's response has little energy and
/// a groove's transient much.
pub const RELIEF_HP_HZ: f64 = 20.0;

/// The relief score's high-pass at `fs_hz`.
fn relief_highpass(fs_hz: f64) -> Option<Sos> {
    let w = crate::comfort::Weighting {
        name: "HP-relief",
        purpose:
            "keeps the groove transients, drops the random surface's body and wheel-hop response",
        f1_hz: RELIEF_HP_HZ,
        f2_hz: 0.45 * fs_hz,
        transition: None,
        step: None,
        gain: 1.0,
    };
    Sos::try_design(&w, fs_hz).ok()
}

/// Signal preprocessing of an event kind (applied alike to measured and
/// simulated signals; `range` for the bump's demeaning).
pub fn preprocess(x: &mut [f64], is_bump: bool, hp: Option<&Sos>, range: &std::ops::Range<usize>) {
    if is_bump {
        let r = range.start.min(x.len())..range.end.min(x.len());
        let m = x[r.clone()].iter().sum::<f64>() / r.len().max(1) as f64;
        x.iter_mut().for_each(|v| *v -= m);
    } else if let Some(hp) = hp {
        // The record starts on the road before the crossing: from rest
        // for the model, from the settled state of the first sample for
        // the measurement (both are far before the range).
        for _ in 0..2 {
            let x0 = x.first().copied().unwrap_or(0.0);
            let mut st = crate::comfort::sos::SosState::settled(hp, x0);
            hp.process(&mut st, x);
        }
    }
}

fn wk_awz(x: &[f64], fs_hz: f64, range: std::ops::Range<usize>) -> f64 {
    let Ok(sos) = Sos::try_design(&Weighting::wk(), fs_hz) else {
        return f64::NAN;
    };
    let y = sos.sosfilt_settled(x);
    let w = &y[range.start.min(y.len())..range.end.min(y.len())];
    (w.iter().map(|v| v * v).sum::<f64>() / w.len().max(1) as f64).sqrt()
}

/// Collect the usable passes of `data` as events. Returns the events and
/// the passes skipped, with the reason.
pub fn collect(data: &[CaptureData], catalog: &Catalog) -> (Vec<Event>, Vec<String>) {
    let mut out = Vec::new();
    let mut skipped = Vec::new();
    for d in data {
        let fs = d.capture.rate_hz();
        let track = crate::places::track_of(d.capture, &crate::track::GateConfig::default()).ok();
        for p in d.passes {
            let label = format!("{} t={:?}", p.place_id, p.t_start_s);
            let (Some(t0), Some(v)) = (p.t_start_s, p.speed_kmh.map(|k| k / 3.6)) else {
                skipped.push(format!("{label}: no window"));
                continue;
            };
            if !p.status.is_ok() || v < 0.5 || p.flags.contains(&PassFlag::Clipped) {
                skipped.push(format!("{label}: status {} {:?}", p.status, p.flags));
                continue;
            }
            let Some(place) = catalog.places.iter().find(|x| x.id == p.place_id) else {
                skipped.push(format!("{label}: not in the catalogue"));
                continue;
            };
            let window_m = place.window_m();
            let t_end = t0 + window_m / v;
            let Some((ts, mut seat, mut floor)) =
                d.capture.segment_mps2(t0 - PRE_S, t_end + POST_S)
            else {
                skipped.push(format!("{label}: record does not cover it"));
                continue;
            };
            let raw = Raw {
                place,
                direction: p.direction,
                speed_mps: v,
                fs_hz: fs,
                t0_s: ts,
                t_window_s: t0,
                t_gps_s: p.t_start_gps_s,
                aligned: !p.flags.contains(&PassFlag::WeakAlignment),
            };
            match Event::new(&raw, std::mem::take(&mut seat), std::mem::take(&mut floor)) {
                Some(mut e) => {
                    let s = |t_s: f64| track.as_ref()?.at(t_s).map(|p| p.s_m);
                    if let (Some(a), Some(b)) = (s(e.t0_s), s(e.t_window_s)) {
                        let v = (b - a).abs() / (e.t_window_s - e.t0_s);
                        if v.is_finite() && v > 0.5 {
                            e.approach_speed_mps = v;
                        }
                    }
                    out.push(e)
                }
                None => skipped.push(format!("{label}: range too short")),
            }
        }
    }
    (out, skipped)
}

/// What an event is built from besides its signals.
#[derive(Clone, Debug)]
pub struct Raw<'a> {
    /// The place.
    pub place: &'a Place,
    /// Direction of travel.
    pub direction: Direction,
    /// Pass speed, m/s.
    pub speed_mps: f64,
    /// Sample rate, Hz.
    pub fs_hz: f64,
    /// Logger time of the first sample, s.
    pub t0_s: f64,
    /// Window start (front wheel), s.
    pub t_window_s: f64,
    /// GPS-only window start, s.
    pub t_gps_s: Option<f64>,
    /// Aligned on the accelerometer?
    pub aligned: bool,
}

impl Event {
    /// An event from raw seat and floor (m/s², gravity removed); None when
    /// the analysis range is too short.
    pub fn new(raw: &Raw, mut seat: Vec<f64>, mut floor: Vec<f64>) -> Option<Event> {
        let (place, v, fs, ts, t0) = (
            raw.place,
            raw.speed_mps,
            raw.fs_hz,
            raw.t0_s,
            raw.t_window_s,
        );
        let window_m = place.window_m();
        let (is_bump, severity) = match &place.kind {
            PlaceKind::Bump(_) => (true, None),
            PlaceKind::Crossing(c) => (false, c.severity),
        };
        let idx = |t_s: f64| (((t_s - ts) * fs).round().max(0.0) as usize).min(seat.len());
        let range = match &place.kind {
            PlaceKind::Bump(b) => {
                idx(t0 + b.lead_m / v - 0.3)..idx(t0 + (b.lead_m + b.chord_m) / v + 1.0)
            }
            PlaceKind::Crossing(_) => {
                let rails = place.rails_m();
                let first = rails.first().copied().unwrap_or(0.0);
                let last = rails.last().copied().unwrap_or(window_m);
                idx(t0 + first / v - 0.2)..idx(t0 + last / v + (ECHO_MAX_M / v).min(POST_S) + 0.3)
            }
        };
        if range.len() < 50 || floor.len() != seat.len() {
            return None;
        }
        let hp = stat_filters(fs).ok().map(|f| f.1);
        preprocess(&mut seat, is_bump, hp.as_ref(), &range);
        preprocess(&mut floor, is_bump, hp.as_ref(), &range);
        let awz = wk_awz(&seat, fs, range.clone());
        let energy = |x: &[f64]| 1.0 / range.clone().map(|i| x[i] * x[i]).sum::<f64>().max(1e-12);
        let weights = (energy(&seat), energy(&floor));
        let relief: Vec<f64> = (0..seat.len())
            .map(|i| {
                let x = v * (ts + i as f64 / fs - t0);
                if (0.0..=window_m).contains(&x) {
                    place.surface_m(x)
                } else {
                    0.0
                }
            })
            .collect();
        let lead = level_lead(&relief);
        let relief_hp = relief_highpass(fs).map(|f| {
            let m = f.sosfilt(&floor);
            let e: f64 = range.clone().map(|k| m[k] * m[k]).sum();
            (f, m, e)
        });
        Some(Event {
            relief_hp,
            relief_m: relief,
            lead,
            weights,
            hp,
            label: format!("{} t={t0:.3}", place.id),
            place_id: place.id.clone(),
            place: place.clone(),
            is_bump,
            severity,
            direction: raw.direction,
            speed_mps: v,
            approach_speed_mps: v,
            fs_hz: fs,
            t0_s: ts,
            t_window_s: t0,
            t_gps_s: raw.t_gps_s,
            aligned: raw.aligned,
            seat_mps2: seat,
            floor_mps2: floor,
            range,
            awz_measured_mps2: awz,
        })
    }

    /// Simulate `spec` over the event and preprocess like the measurement.
    /// The model is at rest on level road until the relief begins, so only
    /// the samples from there on are simulated.
    pub fn simulate(&self, spec: &ModelSpec) -> Option<Sim> {
        self.simulate_relief(spec, &self.relief_m)
    }

    /// Simulate `spec` over `relief_m` (one height per sample of the
    /// record, m) instead of the catalogue's relief, preprocessed like the
    /// measurement; at rest on level road until the relief begins.
    pub fn simulate_relief(&self, spec: &ModelSpec, relief_m: &[f64]) -> Option<Sim> {
        let lead = level_lead(relief_m);
        let out = spec
            .simulate(&relief_m[lead..], 1.0 / self.fs_hz, self.speed_mps)
            .ok()?;
        let rest = Outputs::at_rest(spec.vehicle.static_tire_load_n());
        Some(self.sim_of(out.after_rest(lead, &rest)))
    }

    /// Distance of the front wheel from the window start at sample `i`, m
    /// (as the window was placed).
    pub fn x_m(&self, i: usize) -> f64 {
        self.speed_mps * (self.t0_s + i as f64 / self.fs_hz - self.t_window_s)
    }

    /// Preprocess a simulation's outputs.
    pub fn sim_of(&self, out: Outputs) -> Sim {
        let mut seat = out.seat_acc_mps2;
        let mut floor = out.floor_acc_mps2;
        self.preprocess(&mut seat);
        self.preprocess(&mut floor);
        Sim {
            seat_mps2: seat,
            floor_mps2: floor,
            tire_force_n: out.tire_force_n,
            susp_defl_m: out.suspension_defl_m,
        }
    }

    /// Preprocess a signal of this event like its measurement.
    pub fn preprocess(&self, x: &mut [f64]) {
        preprocess(x, self.is_bump, self.hp.as_ref(), &self.range);
    }

    /// Residual sums of `sim` delayed by `shift` samples over the range:
    /// (seat SSR, floor SSR).
    fn ssr_at(&self, sim: &Sim, shift: i64) -> (f64, f64) {
        let mut a = 0.0;
        let mut b = 0.0;
        let n = sim.seat_mps2.len() as i64;
        for i in self.range.clone() {
            let j = (i as i64 - shift).clamp(0, n - 1) as usize;
            a += (self.seat_mps2[i] - sim.seat_mps2[j]).powi(2);
            b += (self.floor_mps2[i] - sim.floor_mps2[j]).powi(2);
        }
        (a, b)
    }

    /// The shift (samples) within `centre ± half` that minimises seat +
    /// floor SSR.
    pub fn best_shift(&self, sim: &Sim, centre: i64, half: i64) -> i64 {
        let mut best = (f64::INFINITY, centre);
        let w = self.weights;
        for s in centre - half..=centre + half {
            let (a, b) = self.ssr_at(sim, s);
            let e = a * w.0 + b * w.1;
            if e < best.0 {
                best = (e, s);
            }
        }
        best.1
    }

    /// The shift (samples) within ±`half` that minimises the error, on a
    /// grid of `step` samples, then refined ±`step` by single samples.
    pub fn best_shift_coarse(&self, sim: &Sim, half: i64, step: i64) -> i64 {
        let w = self.weights;
        let mut best = (f64::INFINITY, 0);
        let mut s = -half;
        while s <= half {
            let (a, b) = self.ssr_at(sim, s);
            let e = a * w.0 + b * w.1;
            if e < best.0 {
                best = (e, s);
            }
            s += step;
        }
        self.best_shift(sim, best.1, step)
    }

    /// An extension's shift (samples): refined within ±[`SHIFT_LOCAL`]
    /// about the base model's `base_shift` when the passes stage aligned
    /// the pass, else searched again over ±[`WIDE_SEARCH_S`] with `sim`'s
    /// own response.
    pub fn column_shift(&self, sim: &Sim, base_shift: i64) -> i64 {
        if self.aligned {
            self.best_shift(sim, base_shift, SHIFT_LOCAL)
        } else {
            self.best_shift_coarse(sim, (WIDE_SEARCH_S * self.fs_hz) as i64, 8)
        }
    }

    /// 1 / (measured energy) of seat and floor over the range.
    pub fn weights(&self) -> (f64, f64) {
        self.weights
    }

    /// The score of `sim` at `shift` samples.
    pub fn score(&self, sim: &Sim, shift: i64, with_awz: bool) -> Score {
        let (a, b) = self.ssr_at(sim, shift);
        let w = self.weights();
        let awz = with_awz.then(|| {
            let s = crate::vehicle::extended::shifted(&sim.seat_mps2, shift as f64);
            wk_awz(&s, self.fs_hz, self.range.clone())
        });
        Score {
            primary: a * w.0 + b * w.1,
            seat_ssr: a,
            seat_ssy: 1.0 / w.0,
            awz_sim_mps2: awz,
        }
    }

    /// Floor residual of `sim` delayed by `shift` samples above
    /// [`RELIEF_HP_HZ`], relative to the measured floor's energy above it
    /// over the range; summed over the whole range, or with `near_relief`
    /// only over the samples from [`RELIEF_BEFORE_S`] ahead of the relief's
    /// features (grooves, the bump) to [`RELIEF_AFTER_S`] behind them. NaN
    /// without the filter.
    fn hp_residual(&self, sim: &Sim, shift: i64, near_relief: bool) -> f64 {
        match self.relief_highpassed(&sim.floor_mps2) {
            Some(f) => self.hp_residual_of(&f, shift, near_relief),
            None => f64::NAN,
        }
    }

    /// A simulated floor through the filter [`Event::hp_score`] scores
    /// with, from rest (linear: a sum of simulations filters as the sum of
    /// their filtered floors); None without the filter.
    pub fn relief_highpassed(&self, floor_mps2: &[f64]) -> Option<Vec<f64>> {
        Some(self.relief_hp.as_ref()?.0.sosfilt(floor_mps2))
    }

    /// [`Event::hp_score`] of a simulated floor already through
    /// [`Event::relief_highpassed`].
    pub fn hp_score_of(&self, floor_hp_mps2: &[f64], shift: i64) -> f64 {
        self.hp_residual_of(floor_hp_mps2, shift, false)
    }

    /// [`Event::hp_residual`] of the high-passed simulated floor.
    fn hp_residual_of(&self, simulated: &[f64], shift: i64, near_relief: bool) -> f64 {
        let Some((_, measured, energy)) = &self.relief_hp else {
            return f64::NAN;
        };
        let (before, after) = (
            (RELIEF_BEFORE_S * self.fs_hz).round() as i64,
            (RELIEF_AFTER_S * self.fs_hz).round() as i64,
        );
        // Sample j of the simulation is near a feature when one lies in
        // [j − after, j + before]: a running count of relief samples.
        let prefix: Option<Vec<i64>> = near_relief.then(|| {
            let mut c = vec![0i64; self.relief_m.len() + 1];
            for (k, h) in self.relief_m.iter().enumerate() {
                c[k + 1] = c[k] + i64::from(*h != 0.0);
            }
            c
        });
        let len = self.relief_m.len() as i64;
        let near = |j: i64| {
            prefix.as_ref().is_none_or(|c| {
                let a = (j - after).clamp(0, len) as usize;
                let b = (j + before + 1).clamp(0, len) as usize;
                c[b] > c[a]
            })
        };
        let n = simulated.len() as i64;
        let mut ssr = 0.0;
        for i in self.range.clone() {
            let j = (i as i64 - shift).clamp(0, n - 1);
            if near(j) {
                ssr += (measured[i] - simulated[j as usize]).powi(2);
            }
        }
        ssr / energy.max(1e-12)
    }

    /// Floor residual of `sim` delayed by `shift` samples above
    /// [`RELIEF_HP_HZ`] near the relief's features (from [`RELIEF_BEFORE_S`]
    /// ahead to [`RELIEF_AFTER_S`] behind), relative to the measured
    /// floor's energy above it over the range. On a crossing this is what
    /// the grooves do to the car, with little of the random surface, which
    /// the model does not know; NaN without the filter.
    pub fn relief_score(&self, sim: &Sim, shift: i64) -> f64 {
        self.hp_residual(sim, shift, true)
    }

    /// Floor residual of `sim` delayed by `shift` samples above
    /// [`RELIEF_HP_HZ`] over the whole range, relative to the measured
    /// floor's energy above it; NaN without the filter.
    pub fn hp_score(&self, sim: &Sim, shift: i64) -> f64 {
        self.hp_residual(sim, shift, false)
    }

    /// Speed, km/h.
    pub fn kmh(&self) -> f64 {
        self.speed_mps * 3.6
    }
}

/// A simulation over an event, preprocessed.
#[derive(Clone, Debug)]
pub struct Sim {
    /// Seat, m/s² (`_mps2`).
    pub seat_mps2: Vec<f64>,
    /// Floor, m/s² (`_mps2`).
    pub floor_mps2: Vec<f64>,
    /// Tire force, static load included, N.
    pub tire_force_n: Vec<f64>,
    /// Suspension deflection, m.
    pub susp_defl_m: Vec<f64>,
}

/// How well a model did on one event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    /// The selection metric (lower is better): seat and floor residual
    /// energy, each relative to the measured energy, summed.
    pub primary: f64,
    /// Seat residual energy.
    pub seat_ssr: f64,
    /// Seat measured energy.
    pub seat_ssy: f64,
    /// Simulated seat a_wz over the range, if computed, m/s² (`_mps2`).
    pub awz_sim_mps2: Option<f64>,
}

impl Score {
    /// A score of `primary` (dimensionless) alone (a cause judged on
    /// something other than the seat and floor residual).
    pub fn nan(primary: f64) -> Score {
        Score {
            primary,
            seat_ssr: f64::NAN,
            seat_ssy: f64::NAN,
            awz_sim_mps2: None,
        }
    }
}
