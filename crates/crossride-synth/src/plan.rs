//! The drive: a plan like the paper's field procedure, and the driver who
//! follows it.
//!
//! The car drives the street end to end ([`Traverse`]), turns round at each end
//! (a stop and a U-turn) and drives back. On every traverse each place has a
//! target speed (crossings 10–50 km/h, bumps 20–50 km/h, cycling so that every
//! place gets every speed in both directions, the places of one traverse
//! mixed or all at one speed: [`DriveOrder`]); the driver reaches the target
//! 30 m before the window and holds it until 5 m after, accelerating
//! (1.0 m/s²) and braking (1.3 m/s²) in between, never above 50 km/h. Speed
//! keeping is imperfect: an Ornstein–Uhlenbeck error (σ 0.15 m/s, τ 3 s, i.e.
//! within ±1–2 km/h). The result is the front axle's street position on the
//! 1 kHz sample clock ([`Trajectory`]) and the passes with their true times
//! ([`Pass`]).

use super::config::DriveOrder;
use super::scenario::{PlaceKind, Scenario};
use crossride::rng::Stream;

/// Stream of the driver's speed error and dwell times.
const STREAM_DRIVER: u64 = 20;
/// Crossing target speeds, km/h.
pub const CROSSING_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];
/// Bump target speeds, km/h.
pub const BUMP_KMH: [f64; 4] = [20.0, 30.0, 40.0, 50.0];
/// Highest speed on the street, km/h.
const FREE_KMH: f64 = 50.0;
/// Target held from this far before a window, m.
const HOLD_BEFORE_M: f64 = 30.0;
/// Target held until this far after a window, m.
const HOLD_AFTER_M: f64 = 5.0;
const ACCEL_MPS2: f64 = 1.0;
const BRAKE_MPS2: f64 = 1.3;
const CREEP_MPS: f64 = 0.4;
const ERR_SD_MPS: f64 = 0.15;
const ERR_TAU_S: f64 = 3.0;
/// Standing time at the start of logging, s.
pub const START_DWELL_S: f64 = 8.0;
/// Planned speed grid step, m.
const DS_M: f64 = 0.25;
/// How long the driver stands when told to stop on a place, s.
pub const STOP_S: f64 = 5.0;

/// One end-to-end drive along the street.
#[derive(Clone, Debug)]
pub struct Traverse {
    /// +1 towards increasing x, -1 back.
    pub dir: i8,
    /// Start position, m.
    pub from_m: f64,
    /// Length, m.
    pub length_m: f64,
    /// Target speed of each place on this traverse, m/s (index = place).
    pub target_mps: Vec<f64>,
    /// Planned speed on a DS_M grid of distance travelled.
    v_plan: Vec<f64>,
    /// Where on the traverse the driver stops for [`STOP_S`], m.
    pub stop_s: Option<f64>,
}

impl Traverse {
    /// Traverse number `j` from `from_m` to `to_m`, optionally stopping with
    /// the front axle at `stop_x_m` on the way.
    fn new(
        sc: &Scenario,
        j: usize,
        order: DriveOrder,
        (from_m, to_m): (f64, f64),
        stop_x_m: Option<f64>,
    ) -> Traverse {
        let dir: i8 = if to_m >= from_m { 1 } else { -1 };
        let length_m = (to_m - from_m).abs();
        let target_mps: Vec<f64> = sc
            .places
            .iter()
            .enumerate()
            .map(|(p, place)| {
                let list: &[f64] = match place.kind {
                    PlaceKind::Bump { .. } => &BUMP_KMH,
                    PlaceKind::Crossing(_) => &CROSSING_KMH,
                };
                match order {
                    DriveOrder::Mixed => list[(j / 2 + p) % list.len()] / 3.6,
                    // The traverse's crossing speed; bumps are not driven
                    // below their lowest.
                    DriveOrder::OneSpeed => {
                        let v = CROSSING_KMH[j % CROSSING_KMH.len()];
                        v.max(list[0]) / 3.6
                    }
                }
            })
            .collect();
        let n = (length_m / DS_M).ceil() as usize + 1;
        let mut v: Vec<f64> = vec![FREE_KMH / 3.6; n];
        let s_of = |x: f64| dir as f64 * (x - from_m);
        for (p, place) in sc.places.iter().enumerate() {
            let (lo, hi) = place.window_m();
            let (s_in, s_out) = if dir > 0 {
                (s_of(lo), s_of(hi))
            } else {
                (s_of(hi), s_of(lo))
            };
            let i0 = ((s_in - HOLD_BEFORE_M) / DS_M).floor().max(0.0) as usize;
            let i1 = (((s_out + HOLD_AFTER_M) / DS_M).ceil().max(0.0) as usize).min(n - 1);
            for vi in v.iter_mut().take(i1 + 1).skip(i0) {
                *vi = vi.min(target_mps[p]);
            }
        }
        v[0] = 0.0;
        v[n - 1] = 0.0;
        let stop_s = stop_x_m.map(s_of);
        if let Some(st) = stop_s {
            let k = ((st / DS_M).round() as usize).min(n - 1);
            v[k] = 0.0;
        }
        for i in 1..n {
            v[i] = v[i].min((v[i - 1] * v[i - 1] + 2.0 * ACCEL_MPS2 * DS_M).sqrt());
        }
        for i in (0..n - 1).rev() {
            v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * BRAKE_MPS2 * DS_M).sqrt());
        }
        Traverse {
            dir,
            from_m,
            length_m,
            target_mps,
            v_plan: v,
            stop_s,
        }
    }

    /// Planned speed after `s_m` of the traverse, m/s.
    pub fn planned_mps(&self, s_m: f64) -> f64 {
        let u = (s_m / DS_M).clamp(0.0, (self.v_plan.len() - 1) as f64);
        let i = (u as usize).min(self.v_plan.len() - 2);
        let f = u - i as f64;
        self.v_plan[i] + f * (self.v_plan[i + 1] - self.v_plan[i])
    }
}

/// A stretch of the drive on the sample clock.
#[derive(Clone, Debug, PartialEq)]
pub enum Leg {
    /// Standing (start of logging, or a U-turn from `dir` to `-dir`).
    Dwell {
        /// First sample.
        start: usize,
        /// One past the last sample.
        end: usize,
        /// Direction before the dwell.
        dir: i8,
        /// Whether the car turns round during it.
        u_turn: bool,
    },
    /// Driving traverse `traverse`.
    Drive {
        /// First sample.
        start: usize,
        /// One past the last sample.
        end: usize,
        /// Traverse number.
        traverse: usize,
    },
}

/// The front axle's motion on the sample clock.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Street position of the front axle at each sample, m.
    pub x_m: Vec<f64>,
    /// Facing at each sample: +1 towards increasing x, -1 back, in between
    /// while turning round (linear over the U-turn).
    pub facing: Vec<f32>,
    /// The legs, in time order.
    pub legs: Vec<Leg>,
    /// The traverses (planned).
    pub traverses: Vec<Traverse>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
}

impl Trajectory {
    /// Drive `n` samples of the plan, taking the speeds in `order`.
    /// `stop_on` makes the driver stop with the front axle at that place's
    /// centre on the first traverse; `uturn_in` makes the first traverse end
    /// (and the car turn round) there.
    pub fn drive(
        sc: &Scenario,
        seed: u64,
        n: usize,
        order: DriveOrder,
        stop_on: Option<usize>,
        uturn_in: Option<usize>,
    ) -> Trajectory {
        let rate_hz = 1000.0;
        let dt = 1.0 / rate_hz;
        let mut rng = Stream::new(seed, STREAM_DRIVER);
        let (a, b) = sc.turn_points_m();
        let mut x_m = Vec::with_capacity(n);
        let mut facing = Vec::with_capacity(n);
        let mut legs = Vec::new();
        let mut traverses: Vec<Traverse> = Vec::new();
        let mut x = a;
        let mut dir: i8 = 1;
        let mut err = 0.0;
        let (kf, kn) = (
            (-dt / ERR_TAU_S).exp(),
            ERR_SD_MPS * (1.0 - (-2.0 * dt / ERR_TAU_S).exp()).sqrt(),
        );
        let mut i = 0;
        let mut dwell = (START_DWELL_S * rate_hz) as usize;
        let mut u_turn = false;
        let dwell_leg = |x_m: &mut Vec<f64>,
                         facing: &mut Vec<f32>,
                         i: usize,
                         len: usize,
                         x: f64,
                         dir: i8,
                         u_turn: bool| {
            let end = (i + len).min(n);
            for k in i..end {
                let f = if u_turn {
                    ((k - i) as f64 + 0.5) / len as f64
                } else {
                    0.0
                };
                x_m.push(x);
                facing.push((dir as f64 * (1.0 - 2.0 * f)) as f32);
            }
            (
                Leg::Dwell {
                    start: i,
                    end,
                    dir,
                    u_turn,
                },
                end,
            )
        };
        while i < n {
            let (leg, end) = dwell_leg(&mut x_m, &mut facing, i, dwell, x, dir, u_turn);
            legs.push(leg);
            i = end;
            if u_turn {
                dir = -dir;
            }
            if i >= n {
                break;
            }
            let j = traverses.len();
            let to = if dir > 0 { b } else { a };
            let to = match (j, uturn_in) {
                (0, Some(p)) => sc.places[p].x_m,
                _ => to,
            };
            let stop = if j == 0 {
                stop_on.map(|p| sc.places[p].x_m)
            } else {
                None
            };
            let tr = Traverse::new(sc, j, order, (x, to), stop);
            debug_assert_eq!(tr.dir, dir);
            let mut start = i;
            let mut s = 0.0;
            let mut stopped = false;
            while i < n && s < tr.length_m {
                x_m.push(tr.from_m + tr.dir as f64 * s);
                facing.push(dir as f32);
                let vp = tr.planned_mps(s);
                err = kf * err + kn * rng.normal();
                let v = (vp + err * (vp / 3.0).min(1.0)).max(CREEP_MPS);
                let mut s_next = (s + v * dt).min(tr.length_m);
                i += 1;
                if let Some(st) = tr.stop_s.filter(|&st| !stopped && s_next >= st) {
                    s_next = st;
                    stopped = true;
                    legs.push(Leg::Drive {
                        start,
                        end: i,
                        traverse: j,
                    });
                    let xs = tr.from_m + tr.dir as f64 * st;
                    let (leg, end) = dwell_leg(
                        &mut x_m,
                        &mut facing,
                        i,
                        (STOP_S * rate_hz) as usize,
                        xs,
                        dir,
                        false,
                    );
                    legs.push(leg);
                    i = end;
                    start = i;
                }
                s = s_next;
            }
            x = tr.from_m + tr.dir as f64 * s;
            legs.push(Leg::Drive {
                start,
                end: i,
                traverse: j,
            });
            traverses.push(tr);
            dwell = (rng.uniform_in(4.0, 7.0) * rate_hz) as usize;
            u_turn = true;
        }
        Trajectory {
            x_m,
            facing,
            legs,
            traverses,
            rate_hz,
        }
    }

    /// Samples [start, end) of traverse `j` (its drive legs and any stop).
    pub fn traverse_range(&self, j: usize) -> Option<(usize, usize)> {
        let mut r: Option<(usize, usize)> = None;
        for leg in &self.legs {
            if let Leg::Drive {
                start,
                end,
                traverse,
            } = *leg
            {
                if traverse == j {
                    r = Some(r.map_or((start, end), |(a, b)| (a.min(start), b.max(end))));
                }
            }
        }
        r
    }

    /// Front axle position at time `t_s` (linear between samples), m.
    pub fn x_at(&self, t_s: f64) -> f64 {
        let u = (t_s * self.rate_hz).clamp(0.0, (self.x_m.len() - 1) as f64);
        let i = (u as usize).min(self.x_m.len().saturating_sub(2));
        let f = u - i as f64;
        self.x_m[i] + f * (self.x_m[i + 1] - self.x_m[i])
    }

    /// First time in samples [start, end) at which x reaches `target_m` going
    /// in direction `dir`, linearly interpolated, s.
    fn reach_time(&self, start: usize, end: usize, dir: i8, target_m: f64) -> Option<f64> {
        let d = dir as f64;
        let seg = &self.x_m[start..end];
        // x is monotonic along a drive leg: binary search on d*(x - target_m).
        let k = seg.partition_point(|&x| d * (x - target_m) < 0.0);
        if k == 0 || k >= seg.len() {
            return None;
        }
        let (x0, x1) = (seg[k - 1], seg[k]);
        let f = (target_m - x0) / (x1 - x0);
        Some((start + k - 1) as f64 / self.rate_hz + f / self.rate_hz)
    }

    /// The time at which the front axle reaches `x_m` on the traverse under way
    /// at `t_after_s` (or later on it), s.
    pub fn time_at_x(&self, t_after_s: f64, x_m: f64) -> Option<f64> {
        let i = (t_after_s * self.rate_hz) as usize;
        (0..self.traverses.len()).find_map(|j| {
            let (start, end) = self.traverse_range(j)?;
            (i >= start && i < end)
                .then(|| self.reach_time(start, end, self.traverses[j].dir, x_m))?
        })
    }

    /// Every pass of the front wheel through a place window: complete ones,
    /// and the partial ones (a capture that ends inside a window, a U-turn in it).
    pub fn passes(&self, sc: &Scenario) -> (Vec<Pass>, Vec<Partial>) {
        let mut out = Vec::new();
        let mut partial = Vec::new();
        for (j, tr) in self.traverses.iter().enumerate() {
            let Some((start, end)) = self.traverse_range(j) else {
                continue;
            };
            let mut order: Vec<usize> = (0..sc.places.len()).collect();
            if tr.dir < 0 {
                order.reverse();
            }
            for p in order {
                let (lo, hi) = sc.places[p].window_m();
                let (x_in, x_out) = if tr.dir > 0 { (lo, hi) } else { (hi, lo) };
                let inside = |x: f64| x > lo && x < hi;
                let t_in = self.reach_time(start, end, tr.dir, x_in);
                let t_out = self.reach_time(start, end, tr.dir, x_out);
                let (t_in, t_out) = match (t_in, t_out) {
                    (Some(a), Some(b)) => (a, b),
                    (None, None) if !inside(self.x_m[start]) => continue,
                    (a, b) => {
                        let reason = if b.is_none() && end == self.x_m.len() {
                            "capture_ended_inside"
                        } else {
                            "u_turn_inside"
                        };
                        partial.push(Partial {
                            place: p,
                            traverse: j,
                            dir: tr.dir,
                            t_entry_s: a,
                            t_exit_s: b,
                            reason,
                        });
                        continue;
                    }
                };
                let (v_min, v_max) = self.speed_range(t_in, t_out);
                out.push(Pass {
                    place: p,
                    traverse: j,
                    dir: tr.dir,
                    t_entry_s: t_in,
                    t_exit_s: t_out,
                    speed_mps: (hi - lo) / (t_out - t_in),
                    speed_min_mps: v_min,
                    speed_max_mps: v_max,
                    target_mps: tr.target_mps[p],
                });
            }
        }
        (out, partial)
    }

    fn speed_range(&self, t0_s: f64, t1_s: f64) -> (f64, f64) {
        let i0 = (t0_s * self.rate_hz).floor() as usize;
        let i1 = ((t1_s * self.rate_hz).ceil() as usize).min(self.x_m.len() - 1);
        let mut lo = f64::INFINITY;
        let mut hi = 0.0f64;
        for w in self.x_m[i0..=i1].windows(2) {
            let v = (w[1] - w[0]).abs() * self.rate_hz;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }
}

/// A pass the front wheel did not make whole.
#[derive(Clone, Debug, PartialEq)]
pub struct Partial {
    /// Place index.
    pub place: usize,
    /// Traverse number.
    pub traverse: usize,
    /// Direction along the street.
    pub dir: i8,
    /// Entry time, if the wheel entered on this traverse, s.
    pub t_entry_s: Option<f64>,
    /// Exit time, if it left on this traverse, s.
    pub t_exit_s: Option<f64>,
    /// Why it is partial.
    pub reason: &'static str,
}

/// One true pass of the front wheel through a window.
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    /// Place index.
    pub place: usize,
    /// Traverse number.
    pub traverse: usize,
    /// Direction along the street.
    pub dir: i8,
    /// Front wheel enters the window, logger clock, s.
    pub t_entry_s: f64,
    /// Front wheel leaves the window, s.
    pub t_exit_s: f64,
    /// Mean speed in the window, m/s.
    pub speed_mps: f64,
    /// Lowest speed in the window, m/s.
    pub speed_min_mps: f64,
    /// Highest speed in the window, m/s.
    pub speed_max_mps: f64,
    /// The driver's target, m/s.
    pub target_mps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driver_holds_the_target_in_every_window() {
        let sc = Scenario::new(11, 0.0);
        let tr = Trajectory::drive(&sc, 11, 15 * 60_000, DriveOrder::Mixed, None, None);
        let (passes, _) = tr.passes(&sc);
        assert!(passes.len() >= 30, "{}", passes.len());
        for p in &passes {
            let d_kmh = (p.speed_mps - p.target_mps) * 3.6;
            assert!(d_kmh.abs() < 2.0, "pass {p:?}");
            assert!(
                (p.speed_max_mps - p.speed_min_mps) * 3.6 < 3.0,
                "pass {p:?}"
            );
        }
        assert!(passes.iter().any(|p| p.dir < 0));
    }
}
