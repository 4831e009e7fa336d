//! Pass detection: every time the track goes through a place's window
//! ([`detect`], [`Candidate`], [`Direction`]).

use super::catalog::Place;
use super::record::RejectReason;
use crate::track::{Track, TrackFix};
use serde::{Deserialize, Serialize};

/// Direction of travel relative to the place's road bearing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Along `road_bearing_deg`.
    Forward,
    /// Against it.
    Backward,
}

impl Direction {
    fn sign(self) -> f64 {
        match self {
            Direction::Forward => 1.0,
            Direction::Backward => -1.0,
        }
    }
}

/// Tunables of detection.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// Largest distance across the road axis to count as on the road, m.
    pub lateral_max_m: f64,
    /// Fixes within this distance of the window, along the axis, locate the
    /// pass, m.
    pub fit_range_m: f64,
    /// Below this speed the car counts as stopped, m/s.
    pub stopped_mps: f64,
    /// Relative speed change over the window that flags unsteady speed.
    pub unsteady_rel: f64,
}

impl Default for DetectConfig {
    fn default() -> Self {
        DetectConfig {
            lateral_max_m: 15.0,
            fit_range_m: 40.0,
            stopped_mps: 1.0,
            unsteady_rel: 0.10,
        }
    }
}

/// A pass located by GPS alone (times include the receiver latency).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Index of the place in the catalogue.
    pub place: usize,
    /// Direction of travel.
    pub direction: Direction,
    /// Drive distance at the window centre, m.
    pub s_center_m: f64,
    /// Logger time of the window start by GPS, s (None when not on the track).
    pub t_start_s: Option<f64>,
    /// Logger time of the window end by GPS, s.
    pub t_end_s: Option<f64>,
    /// Mean GPS speed over the window, m/s.
    pub speed_mps: Option<f64>,
    /// Lowest and highest GPS speed in the window, m/s.
    pub speed_range_mps: Option<(f64, f64)>,
    /// Fixes that located the pass.
    pub fixes_used: usize,
    /// A GPS gap overlaps the window.
    pub gps_gap: bool,
    /// Why the pass cannot be measured, if so.
    pub problem: Option<RejectReason>,
}

/// Along-axis and across-axis coordinates of each fix about the place.
fn axis_coords(track: &Track, place: &Place) -> Vec<(f64, f64)> {
    let (ce, cn) = track.frame.to_en(place.lat_deg, place.lon_deg);
    let b = place.road_bearing_deg.to_radians();
    let (ae, an) = (b.sin(), b.cos());
    track
        .fixes
        .iter()
        .map(|f| {
            let (de, dn) = (f.e_m - ce, f.n_m - cn);
            (de * ae + dn * an, de * an - dn * ae)
        })
        .collect()
}

/// A change of side of the place between fixes `k` and `k + 1`.
#[derive(Clone, Copy, Debug)]
struct Event {
    k: usize,
    dir: Direction,
}

fn events(uw: &[(f64, f64)], lateral_max_m: f64) -> Vec<Event> {
    let mut out = Vec::new();
    for k in 0..uw.len().saturating_sub(1) {
        let ((u0, w0), (u1, w1)) = (uw[k], uw[k + 1]);
        if (u0 < 0.0) == (u1 < 0.0) {
            continue;
        }
        let x = u0 / (u0 - u1);
        if (w0 + x * (w1 - w0)).abs() <= lateral_max_m {
            let dir = if u1 > u0 {
                Direction::Forward
            } else {
                Direction::Backward
            };
            out.push(Event { k, dir });
        }
    }
    out
}

/// Group events that never leave the window's neighbourhood in between:
/// jitter while stopped, or a turn inside the window.
fn groups(ev: &[Event], uw: &[(f64, f64)], near_m: f64) -> Vec<Vec<Event>> {
    let mut out: Vec<Vec<Event>> = Vec::new();
    for e in ev {
        let join = out.last().is_some_and(|g| {
            let last = g[g.len() - 1].k;
            (last + 1..=e.k).all(|j| uw[j].0.abs() <= near_m)
        });
        if join {
            if let Some(g) = out.last_mut() {
                g.push(*e);
            }
        } else {
            out.push(vec![*e]);
        }
    }
    out
}

/// The closest the drive came to the place's point, m: the smallest
/// distance to the track's polyline in its tangent plane (straight between
/// consecutive accepted fixes; across a GPS gap only the fixes count, as
/// where the car went then is not known). None without fixes.
pub fn closest_m(track: &Track, place: &Place) -> Option<f64> {
    let (ce, cn) = track.frame.to_en(place.lat_deg, place.lon_deg);
    let fx = &track.fixes;
    let mut best = f64::INFINITY;
    for (k, f) in fx.iter().enumerate() {
        best = best.min((f.e_m - ce).hypot(f.n_m - cn));
        let Some(g) = fx.get(k + 1) else { continue };
        if track.gap_over(f.t_s, g.t_s) {
            continue;
        }
        let (de, dn) = (g.e_m - f.e_m, g.n_m - f.n_m);
        let l2 = de * de + dn * dn;
        if l2 > 0.0 {
            let u = (((ce - f.e_m) * de + (cn - f.n_m) * dn) / l2).clamp(0.0, 1.0);
            best = best.min((f.e_m + u * de - ce).hypot(f.n_m + u * dn - cn));
        }
    }
    best.is_finite().then_some(best)
}

/// Every pass of the track through the place.
pub fn detect(
    track: &Track,
    place_index: usize,
    place: &Place,
    cfg: &DetectConfig,
) -> Vec<Candidate> {
    let uw = axis_coords(track, place);
    let half = 0.5 * place.window_m();
    let ev = events(&uw, cfg.lateral_max_m);
    let mut out = Vec::new();
    for g in groups(&ev, &uw, half + 1.0) {
        let (first, last) = (g[0], g[g.len() - 1]);
        if g.len() % 2 == 0 {
            // In and out on the same side: turned inside the window.
            let mut c = locate(track, &uw, &g, first.dir, half, cfg);
            c.place = place_index;
            c.problem = Some(RejectReason::UTurnInWindow);
            out.push(c);
            continue;
        }
        let mut c = locate(track, &uw, &g, first.dir, half, cfg);
        c.place = place_index;
        debug_assert_eq!(first.dir, last.dir);
        out.push(c);
    }
    out
}

/// Locate the window centre on the drive distance from every nearby fix
/// (`s − σu` for a straight road), so that position noise averages out;
/// the window reaches `half_m` either side of it.
fn locate(
    track: &Track,
    uw: &[(f64, f64)],
    g: &[Event],
    dir: Direction,
    half_m: f64,
    cfg: &DetectConfig,
) -> Candidate {
    let fx: &[TrackFix] = &track.fixes;
    let (k0, k1) = (g[0].k, g[g.len() - 1].k + 1);
    let sigma = dir.sign();
    let reach = half_m + cfg.fit_range_m;
    let mut idx: Vec<usize> = vec![k0, k1];
    let mut j = k0;
    while j > 0 && uw[j - 1].0.abs() <= reach {
        j -= 1;
        idx.push(j);
    }
    let mut j = k1;
    while j + 1 < fx.len() && uw[j + 1].0.abs() <= reach {
        j += 1;
        idx.push(j);
    }
    let pts: Vec<f64> = idx
        .iter()
        .filter(|&&i| uw[i].1.abs() <= cfg.lateral_max_m)
        .map(|&i| fx[i].s_m - sigma * uw[i].0)
        .collect();
    let s_center_m = pts.iter().sum::<f64>() / pts.len().max(1) as f64;
    let t_start_s = track.time_at_distance(s_center_m - half_m);
    let t_end_s = track.time_at_distance(s_center_m + half_m);
    let mut c = Candidate {
        place: 0,
        direction: dir,
        s_center_m,
        t_start_s,
        t_end_s,
        speed_mps: None,
        speed_range_mps: None,
        fixes_used: pts.len(),
        gps_gap: false,
        problem: None,
    };
    let (Some(a), Some(b)) = (t_start_s, t_end_s) else {
        c.problem = Some(RejectReason::WindowOutsideGpsTrack);
        return c;
    };
    c.gps_gap = track.gap_over(a - 1.0, b + 1.0);
    c.speed_mps = Some(2.0 * half_m / (b - a).max(1e-9));
    let speeds: Vec<f64> = (0..=20)
        .filter_map(|i| track.at(a + (b - a) * f64::from(i) / 20.0))
        .map(|p| p.speed_mps)
        .collect();
    let lo = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = speeds.iter().copied().fold(0.0, f64::max);
    c.speed_range_mps = Some((lo, hi));
    if lo < cfg.stopped_mps {
        c.problem = Some(RejectReason::StoppedInWindow);
    }
    c
}
