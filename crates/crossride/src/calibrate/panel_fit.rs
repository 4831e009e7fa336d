//! A crossing panel's level steps from its passes: where the panel's edges
//! are and how far it sits above or below the road on each side
//! ([`fit_panel`], [`PanelFit`]).
//!
//! **The model.** A pass's seat and floor accelerations are the calibrated
//! vehicle's response to the crossing's relief (grooves, known) plus the
//! panel's level (linear in the two edge heights, for a given edge
//! position) plus the response to the random surface, which is not known
//! but whose spectrum is: ISO 8608 with the crossing's k, through the
//! vehicle's transfer function to each channel, plus white sensor noise.
//! The heights are therefore a generalised least-squares fit in the
//! frequency domain: each DFT bin of each channel is weighted by the
//! inverse of its variance `q·|H|² + σ²` (the channels apart: see
//! `Prepared::inner`), the records twice differenced before the taper so
//! that its leakage does not carry the body's large low-frequency response
//! up, and the bins below `F_LOW_HZ` (2 Hz) left out. A step and the roughness
//! have the same `1/f²` height spectrum, so the weighting spreads the fit
//! evenly over the bins instead of leaving it to the few lowest, where the
//! body's response to the surface swamps the step's (ordinary least
//! squares does that, and is several times less precise).
//!
//! **The edge.** The catalogue does not say where a panel ends; each edge
//! position from [`EDGE_MIN_M`] outside the outer rails out to the window's
//! edge is tried on a grid, and the one that explains most (largest drop in
//! the weighted sum of squares) is kept.
//!
//! **The wheel's position.** Each pass's time-to-position map is re-fitted
//! to its flangeways (`PositionMap`), with the panel found so far in the
//! model, in `PANEL_ROUNDS` (2) rounds; passes slower than
//! [`PANEL_MIN_SPEED_MPS`] are left out.
//!
//! **The interval.** Passes in one direction run over one lane's surface,
//! so their roughness responses are not independent and the GLS covariance
//! is too narrow. The interval is a parametric bootstrap instead: fresh
//! surfaces of the fitted k, one per direction and shared by its passes,
//! with the fitted steps, at the passes' own speeds, through the same
//! vehicle and the same fit.

use super::roughness::{CrossingPass, Segment};
use super::surface_k::{SpectrumBin, SurfaceSpectrum};
use crate::places::Direction;
use crate::rng::Stream;
use crate::road::geometry::{Crossing, Panel};
use crate::road::profile::{random_profile, ProfileSpec};
use crate::vehicle::{Discrete, QuarterCarParams};
use rustfft::num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Seconds analysed before the window start (the car meets no step before).
const PRE_S: f64 = 0.3;
/// Seconds analysed after the window end (the exit step's response).
const POST_S: f64 = 0.5;
/// Spacing of the edge positions tried, m.
const EDGE_STEP_M: f64 = 0.05;
/// Nearest a panel's edge may lie to its outer rail, m: the panel reaches
/// past the rail's foot, and a step at the rail itself could not be told
/// from the flangeway beside it (whose depth the catalogue gives).
pub const EDGE_MIN_M: f64 = 0.15;
/// Lowest frequency fitted, Hz: below it the record holds what the car
/// brings from the approach and the slow error of a constant-speed map,
/// and a step has no more to say there than in any other band.
const F_LOW_HZ: f64 = 2.0;
/// Highest frequency the surface's k is fitted to, Hz. Above it the seat's
/// record is the flangeways' impulses through the wheel and the tyre,
/// where a centimetre of the position map or a point-contact tyre leaves
/// more misfit than the surface has power; the Wk band's weight lies
/// below it. Measured on 16 synthesized days (`k-accuracy --first-seed
/// 3001 --seeds 16`): every bin to Nyquist put 125 of 128 crossings within
/// 0.15 of the truth, the largest error 0.38 (a crossing whose 30 km/h
/// passes came out 0.4–0.7 high); to 20 Hz 127 of 128, the largest 0.155.
const SURFACE_F_HIGH_HZ: f64 = 20.0;
/// Slowest pass the panel is fitted from, m/s (25 km/h). A slow pass has
/// the finest view of a step and so the largest weight, but its window is
/// also placed worst: on the synthesized days the flangeways put the 10 and
/// 20 km/h windows up to 0.26 m off, and with them in the fit a 2–3 cm step
/// came out at a third of its height.
pub const PANEL_MIN_SPEED_MPS: f64 = 25.0 / 3.6;
/// Bootstrap resamples of the interval.
pub const PANEL_BOOTSTRAP: usize = 24;

/// The panel levels fitted to one crossing's passes, along its road bearing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PanelFit {
    /// Distance of the panel's edges outside the outer rails, m.
    pub edge_m: f64,
    /// Level against the road at the edge a car going along the road
    /// bearing meets first, m (positive: raised).
    pub start_m: f64,
    /// 95 % interval of `start_m`, m.
    pub start_ci95_m: [f64; 2],
    /// Level at the other edge, m.
    pub end_m: f64,
    /// 95 % interval of `end_m`, m.
    pub end_ci95_m: [f64; 2],
    /// Passes fitted, along and against the bearing.
    pub passes: [usize; 2],
}

impl PanelFit {
    /// Levels `h` (along the bearing: first met, other) at edge `edge_m`
    /// from passes of the `directions` given, each interval the point
    /// itself until a bootstrap gives it one.
    fn point(
        edge_m: f64,
        h: [f64; 2],
        directions: impl IntoIterator<Item = Direction>,
    ) -> PanelFit {
        let mut passes = [0, 0];
        for d in directions {
            passes[usize::from(d == Direction::Backward)] += 1;
        }
        PanelFit {
            edge_m,
            start_m: h[0],
            start_ci95_m: [h[0]; 2],
            end_m: h[1],
            end_ci95_m: [h[1]; 2],
            passes,
        }
    }

    /// The panel as a car going `dir` meets it.
    pub fn facing(&self, dir: Direction) -> Panel {
        let along = Panel {
            edge_m: self.edge_m,
            entry_m: self.start_m,
            exit_m: self.end_m,
        };
        match dir {
            Direction::Forward => along,
            Direction::Backward => along.reversed(),
        }
    }
}

/// One pass prepared for the fit: its record around the window and
/// everything about it that does not depend on the edge or the heights.
struct Prepared {
    direction: Direction,
    fs_hz: f64,
    /// Where the front wheel is at each sample.
    map: PositionMap,
    /// Analysed span of the record.
    span: std::ops::Range<usize>,
    /// Measured less the response to the grooves, seat and floor, whole record.
    resid: [Vec<f64>; 2],
    /// Taper over the span.
    taper: Vec<f64>,
    /// Per bin 1..n/2: the inverse variance of each channel's plain bin,
    /// and the inverse of the difference filter's power gain.
    bins: Vec<([f64; 2], f64)>,
    inv_s2: f64,
    /// First bin fitted (at [`F_LOW_HZ`]).
    first_bin: usize,
    /// 1 / Σ taper²: the bins' covariance scales with it.
    inv_u: f64,
    /// DFT of the tapered residual, both channels.
    y: [Vec<Complex64>; 2],
}

/// Height of the ISO 8608 spectrum at `n_cpm` for roughness `k`, m³
/// (Gd(n0) = 2^(2k−1)·10⁻⁶).
fn gd_m3(k: f64, n_cpm: f64) -> f64 {
    2f64.powf(2.0 * k - 1.0) * 1e-6 * (n_cpm / 0.1).powi(-2)
}

fn tukey(n: usize) -> Vec<f64> {
    let m = (n as f64 * 0.1).max(1.0);
    (0..n)
        .map(|i| {
            let d = (i as f64).min((n - 1 - i) as f64);
            if d >= m {
                1.0
            } else {
                0.5 - 0.5 * (std::f64::consts::PI * d / m).cos()
            }
        })
        .collect()
}

/// Order of the difference filter applied before the DFT: it flattens the
/// records' steep spectra, so the taper's leakage from the body's large
/// low-frequency response does not bury the high bins where a step and
/// the roughness differ. The weights divide it out again.
const DIFF_ORDER: i32 = 2;

/// |1 − e^{−jθ}|^(2·order): the difference filter's power gain.
fn diff_gain(theta: f64) -> f64 {
    (2.0 * (theta / 2.0).sin()).powi(2 * DIFF_ORDER)
}

/// `x` differenced [`DIFF_ORDER`] times (the first samples set to 0).
fn differenced(x: &[f64]) -> Vec<f64> {
    let mut d = x.to_vec();
    for _ in 0..DIFF_ORDER {
        for i in (1..d.len()).rev() {
            d[i] -= d[i - 1];
        }
        d[0] = 0.0;
    }
    d
}

/// DFT of `x` differenced and tapered.
fn dft(x: &[f64], taper: &[f64]) -> Vec<Complex64> {
    let mut b: Vec<Complex64> = differenced(x)
        .iter()
        .zip(taper)
        .map(|(v, w)| Complex64::new(v * w, 0.0))
        .collect();
    crate::plans::forward(b.len()).process(&mut b);
    b
}

/// [`dft`] of both channels (seat, floor) over `span`, by one transform:
/// the seat as the real part, the floor as the imaginary, each one's bins
/// taken apart again by the symmetry of a real signal's transform (the
/// same to rounding as two, tested against [`dft`]; the panel fit's
/// transforms were a tenth of a survey).
fn spectra(
    channels: [&[f64]; 2],
    span: &std::ops::Range<usize>,
    taper: &[f64],
) -> [Vec<Complex64>; 2] {
    let [a, b] = channels.map(|x| differenced(&x[span.clone()]));
    let mut z: Vec<Complex64> = a
        .iter()
        .zip(&b)
        .zip(taper)
        .map(|((u, v), w)| Complex64::new(u * w, v * w))
        .collect();
    let m = z.len();
    crate::plans::forward(m).process(&mut z);
    let mut out = [
        vec![Complex64::new(0.0, 0.0); m],
        vec![Complex64::new(0.0, 0.0); m],
    ];
    for k in 0..m {
        let (p, q) = (z[k], z[(m - k) % m].conj());
        out[0][k] = 0.5 * (p + q);
        // (p − q) / 2j
        let d = p - q;
        out[1][k] = Complex64::new(0.5 * d.im, -0.5 * d.re);
    }
    out
}

/// `h` at fractional index `u`, linear between samples (0 outside).
fn lerp(h: &[f64], u: f64) -> f64 {
    if u.is_nan() || u < 0.0 || h.is_empty() {
        return 0.0;
    }
    let i = u.floor() as usize;
    if i + 1 >= h.len() {
        return h.last().copied().unwrap_or(0.0);
    }
    let f = u - i as f64;
    h[i] * (1.0 - f) + h[i + 1] * f
}

/// Where the front wheel is at each sample of a pass: the window start at
/// fractional sample `t0`, the pass speed, and an offset `delta_m` fitted
/// to the flangeways. The window the passes stage placed can be a
/// decimetre off, which the fit would read as no step at all. (A slope and
/// a curvature of the correction were tried as well: the flangeways of one
/// track span 1.5 m of the window and could not hold them.)
#[derive(Clone, Copy, Debug, PartialEq)]
struct PositionMap {
    t0: f64,
    dx_m: f64,
    delta_m: f64,
}

impl PositionMap {
    fn x_m(&self, i: usize) -> f64 {
        (i as f64 - self.t0) * self.dx_m + self.delta_m
    }
}

/// The road a basis function makes under the front wheel at each of `n`
/// samples.
fn road_of(n: usize, map: &PositionMap, f: impl Fn(f64) -> f64) -> Vec<f64> {
    (0..n).map(|i| f(map.x_m(i))).collect()
}

/// Largest correction of the position map, m.
const MAX_SHIFT_M: f64 = 0.3;
/// Prior standard deviation of the offset about the grid's answer, m.
const MAP_PRIOR_SD_M: f64 = 0.02;
/// Spacing of the offsets tried before the position map is refined, m.
const OFFSET_STEP_M: f64 = 0.01;
/// Rounds of position maps and panel fit, each map fitted with the panel
/// the round before found.
const PANEL_ROUNDS: usize = 2;
// the first round is [`PanelPasses::first_round`], the last the one whose
// passes the bootstrap and the spectra take
const _: () = assert!(PANEL_ROUNDS >= 2);
/// Gauss–Newton rounds of the position map.
const MAP_ROUNDS: usize = 4;

impl Prepared {
    /// `known` is the panel as far as it is known (as this pass meets it):
    /// the position map is fitted to the grooves with it, so that a step
    /// next to a groove does not pull the map.
    fn new(
        pass: &CrossingPass,
        seg: &Segment,
        veh: &Discrete,
        k: f64,
        known: Panel,
    ) -> Option<Prepared> {
        let fs = seg.fs_hz;
        let n = seg.seat_mps2.len().min(seg.floor_mps2.len());
        let v = pass.speed_mps;
        let t0 = (seg.window_s.0 - seg.ts_s) * fs;
        let t1 = (seg.window_s.1 - seg.ts_s) * fs;
        let a = (t0 - PRE_S * fs).floor().max(0.0) as usize;
        let b = ((t1 + POST_S * fs).ceil() as usize).min(n);
        if !(v >= PANEL_MIN_SPEED_MPS && b > a + 64 && t0 >= 0.0) {
            return None;
        }
        let c = pass.crossing.with_panel(Panel::FLUSH);
        let w = c.window_m();
        let map = PositionMap {
            t0,
            dx_m: v / fs,
            delta_m: 0.0,
        };
        let m = b - a;
        let taper = tukey(m);
        let u: f64 = taper.iter().map(|w| w * w).sum();
        let with_known = c.with_panel(known);
        let relief_at = |map: &PositionMap, c: &Crossing| {
            let road = road_of(n, map, |x| {
                if (0.0..w).contains(&x) {
                    c.height_m(x)
                } else {
                    0.0
                }
            });
            veh.run_from_rest_accelerations(&road)
        };
        let grooves_at = |map: &PositionMap| relief_at(map, &with_known);
        let resid_of = |g: &[Vec<f64>; 2]| {
            [
                (0..n)
                    .map(|i| seg.seat_mps2[i] - g[0][i])
                    .collect::<Vec<_>>(),
                (0..n).map(|i| seg.floor_mps2[i] - g[1][i]).collect(),
            ]
        };
        let span = a..b;
        let spectra_of = |r: &[Vec<f64>; 2]| spectra([&r[0], &r[1]], &span, &taper);
        let g0 = grooves_at(&map);
        let r0 = resid_of(&g0);
        let y0 = spectra_of(&r0);
        // sensor noise from the bins above 0.3 fs, where the car's response
        // to any road is far below it (a median: robust to a few lines),
        // the differences' gain divided out bin by bin
        let j0 = (0.3 * m as f64) as usize;
        let mut hi: Vec<f64> = (j0..m / 2)
            .flat_map(|j| {
                let g = diff_gain(std::f64::consts::TAU * j as f64 / m as f64);
                [y0[0][j].norm_sqr() / g, y0[1][j].norm_sqr() / g]
            })
            .collect();
        let s2 = (crate::stats::median_high(&mut hi).unwrap_or(0.0) / std::f64::consts::LN_2 / u)
            .max(1e-10);
        let bins = (1..m / 2)
            .map(|j| {
                let f_hz = j as f64 * fs / m as f64;
                let theta = std::f64::consts::TAU * j as f64 / m as f64;
                let h = veh.responses(theta);
                // one-sided road height PSD in time, as a per-sample variance
                let q = gd_m3(k, f_hz / v) / v * fs / 2.0;
                // the covariance of the differenced bins is the gain times
                // the plain one: its inverse divides by it
                let d = diff_gain(theta);
                (
                    [
                        1.0 / (q * h[0].norm_sqr() + s2),
                        1.0 / (q * h[1].norm_sqr() + s2),
                    ],
                    1.0 / d,
                )
            })
            .collect();
        let mut p = Prepared {
            direction: pass.direction,
            fs_hz: fs,
            map,
            span: span.clone(),
            resid: r0,
            taper: taper.clone(),
            bins,
            inv_s2: 1.0 / s2,
            first_bin: ((F_LOW_HZ * m as f64 / fs).ceil() as usize).max(1),
            inv_u: 1.0 / u,
            y: y0,
        };
        // the position map from the flangeways, whose places the catalogue
        // gives: first the offset on a grid (the window the passes stage
        // placed can be a decimetre off, beyond any linearisation at
        // 10 km/h, where a groove passes in 30 ms), then Gauss–Newton on
        // it, the grooves' response moved by dx/dt·δ
        let mut g = g0;
        let mut best = (p.inner(&p.y, &p.y), 0.0);
        let steps = (MAX_SHIFT_M / OFFSET_STEP_M).round() as i64;
        for j in (-steps..=steps).filter(|&j| j != 0) {
            let d0 = j as f64 * OFFSET_STEP_M;
            let m1 = PositionMap { delta_m: d0, ..map };
            let e = {
                let y = spectra_of(&resid_of(&grooves_at(&m1)));
                p.inner(&y, &y)
            };
            if e < best.0 {
                best = (e, d0);
            }
        }
        // move the pass to offset `d`: its grooves' response, returned
        let set_offset = |p: &mut Prepared, d: f64| {
            p.map.delta_m = d;
            let g = grooves_at(&p.map);
            p.resid = resid_of(&g);
            p.y = spectra_of(&p.resid);
            g
        };
        if best.1 != 0.0 {
            g = set_offset(&mut p, best.1);
        }
        for _ in 0..MAP_ROUNDS {
            // a wheel δ further along meets each feature δ/dx samples
            // earlier: the response's rate of change per metre
            let col = |out: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|i| {
                        let lo = i.saturating_sub(1);
                        let hi = (i + 1).min(n - 1);
                        (out[hi] - out[lo]) / ((hi - lo).max(1) as f64) / p.map.dx_m
                    })
                    .collect()
            };
            let cols = spectra_of(&[col(&g[0]), col(&g[1])]);
            // the prior holds the offset near the grid's answer
            let prior = MAP_PRIOR_SD_M.powi(-2);
            let info = p.inner(&cols, &cols) + prior;
            let at = p.map.delta_m;
            let mut step = (p.inner(&cols, &p.y) - prior * (at - best.1)) / info;
            if !step.is_finite() {
                break;
            }
            // halve a step that leaves the plausible range
            let mut d = at + step;
            for _ in 0..6 {
                d = at + step;
                if d.abs() <= MAX_SHIFT_M {
                    break;
                }
                step *= 0.5;
            }
            if d.abs() > MAX_SHIFT_M {
                break;
            }
            g = set_offset(&mut p, d);
            if step.abs() < 1e-4 {
                break;
            }
        }
        // what the panel is fitted to: the record less the grooves alone
        if !known.is_flush() {
            p.resid = resid_of(&relief_at(&p.map, &c));
            p.y = spectra_of(&p.resid);
        }
        Some(p)
    }
}

impl Prepared {
    /// DFTs of the responses to the entry and exit level bases of a panel
    /// with edges `edge_m` outside the outer rails.
    fn basis(&self, c: &Crossing, edge_m: f64, veh: &Discrete) -> [[Vec<Complex64>; 2]; 2] {
        let n = self.resid[0].len();
        let mut out: [[Vec<Complex64>; 2]; 2] = Default::default();
        for (j, panel) in [(1.0, 0.0), (0.0, 1.0)].iter().enumerate() {
            let p = c.with_panel(Panel {
                edge_m,
                entry_m: panel.0,
                exit_m: panel.1,
            });
            let road = road_of(n, &self.map, |x| p.panel_height_m(x));
            let r = veh.run_from_rest_accelerations(&road);
            out[j] = spectra([&r[0], &r[1]], &self.span, &self.taper);
        }
        out
    }

    /// `xᴴ C⁻¹ y` over the bins, each channel with its own variance, times
    /// 2 (real parameters). The channels are weighted apart on purpose:
    /// a step and the roughness drive seat and floor through the same two
    /// transfer functions, so the joint covariance's nearly empty direction
    /// across the channels holds no step either, only the taper's leakage,
    /// which a joint weighting would fit.
    fn inner(&self, x: &[Vec<Complex64>; 2], y: &[Vec<Complex64>; 2]) -> f64 {
        let mut s = 0.0;
        for (j, (w, inv_d)) in self.bins.iter().enumerate().skip(self.first_bin - 1) {
            let k = j + 1;
            for c in 0..2 {
                s += (x[c][k].conj() * y[c][k]).re * w[c] * inv_d;
            }
        }
        2.0 * s * self.inv_u
    }
}

/// One pass's terms of the normal equations at one edge, in the pass's
/// own order (the edge it meets first, then the other): the bases against
/// the record, `b[u]`, and against each other, `a[u][w]`.
#[derive(Clone, Copy, Debug)]
struct Terms {
    b: [f64; 2],
    a: [[f64; 2]; 2],
}

impl Terms {
    /// Pass `p`'s terms, its bases `s` against its record's spectra `y`.
    fn of(p: &Prepared, s: &[[Vec<Complex64>; 2]; 2], y: &[Vec<Complex64>; 2]) -> Terms {
        Terms {
            b: [0, 1].map(|u| p.inner(&s[u], y)),
            a: [0, 1].map(|u| [0, 1].map(|w| p.inner(&s[u], &s[w]))),
        }
    }
}

/// Normal equations of the two along-bearing levels at one edge: the
/// passes' terms, each with its pass's direction, summed in order.
fn normal_equations<'t>(
    terms: impl IntoIterator<Item = (Direction, &'t Terms)>,
) -> ([[f64; 2]; 2], [f64; 2]) {
    let mut a = [[0.0; 2]; 2];
    let mut b = [0.0; 2];
    for (direction, t) in terms {
        // column of the along-bearing start and end level for this pass
        let col = columns(direction);
        for u in 0..2 {
            b[col[u]] += t.b[u];
            for w in 0..2 {
                a[col[u]][col[w]] += t.a[u][w];
            }
        }
    }
    (a, b)
}

/// The levels the normal equations give and the drop in weighted sum of
/// squares they make.
fn solve_levels((a, b): ([[f64; 2]; 2], [f64; 2])) -> Option<([f64; 2], f64)> {
    // a direction without passes leaves its level to the other's: the
    // matrix is still regular (each pass sees both edges)
    let h = solve2(a, b)?;
    Some((h, h[0] * b[0] + h[1] * b[1]))
}

fn solve2(a: [[f64; 2]; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if !(det.is_finite() && det.abs() > 1e-300) {
        return None;
    }
    Some([
        (b[0] * a[1][1] - b[1] * a[0][1]) / det,
        (a[0][0] * b[1] - a[1][0] * b[0]) / det,
    ])
}

/// The fit at one edge: levels and the drop in weighted sum of squares.
fn fit_at(
    prepared: &[Prepared],
    bases: &[[[Vec<Complex64>; 2]; 2]],
    ys: &[&[Vec<Complex64>; 2]],
) -> Option<([f64; 2], f64)> {
    let terms: Vec<Terms> = prepared
        .iter()
        .zip(bases)
        .zip(ys)
        .map(|((p, s), y)| Terms::of(p, s, y))
        .collect();
    solve_levels(normal_equations(
        prepared.iter().map(|p| p.direction).zip(&terms),
    ))
}

/// Fit the panel of one crossing from its passes (`passes` with their
/// records), with the calibrated vehicle `params` and the crossing's
/// roughness `k` (for the weights and the bootstrap's surfaces), its
/// interval from [`PANEL_BOOTSTRAP`] resamples. None when no pass can be
/// used.
pub fn fit_panel(
    passes: &[(&CrossingPass, &Segment)],
    params: &QuarterCarParams,
    k: f64,
    seed: u64,
) -> Option<PanelFit> {
    fit_panel_reps(passes, params, k, seed, PANEL_BOOTSTRAP)
}

/// [`fit_panel`] with `reps` bootstrap resamples; with none the levels
/// come without an interval (NaN bounds), for a caller that needs the
/// estimate alone (the diagnosis's held-out fits).
pub fn fit_panel_reps(
    passes: &[(&CrossingPass, &Segment)],
    params: &QuarterCarParams,
    k: f64,
    seed: u64,
    reps: usize,
) -> Option<PanelFit> {
    PanelPasses::new(passes, params, k)?.fit(&vec![true; passes.len()], seed, reps)
}

/// [`fit_panel_reps`], and the residual spectra of the passes it used
/// with that panel, for the surface's k ([`super::surface_k`]).
pub fn fit_panel_spectrum(
    passes: &[(&CrossingPass, &Segment)],
    params: &QuarterCarParams,
    k: f64,
    seed: u64,
    reps: usize,
) -> Option<(PanelFit, SurfaceSpectrum)> {
    PanelPasses::new(passes, params, k)?.fit_with(&vec![true; passes.len()], seed, reps, true)
}

/// A crossing's passes with the first round of the panel fit done: each
/// pass prepared with a flush panel and its terms at every edge tried.
/// They depend on the pass alone, not on the others fitted with it, so
/// fits on subsets of the passes ([`PanelPasses::fit`]: the diagnosis's
/// held-out speeds and single lanes) share them, and each subset fits the
/// edge and levels of its first round from sums of them, as the whole fit
/// does from all.
pub struct PanelPasses<'a> {
    passes: Vec<(&'a CrossingPass, &'a Segment)>,
    params: QuarterCarParams,
    k: f64,
    veh: Discrete,
    /// The crossing, flush.
    c: Crossing,
    edges: Vec<f64>,
    /// Per pass: its terms at each edge (None: a pass the fit cannot use).
    terms: Vec<Option<Vec<Terms>>>,
}

impl<'a> PanelPasses<'a> {
    /// Prepare `passes` (one crossing's) with the vehicle `params` and the
    /// roughness `k`. None without passes or with a vehicle the sample
    /// rate cannot discretise.
    pub fn new(
        passes: &[(&'a CrossingPass, &'a Segment)],
        params: &QuarterCarParams,
        k: f64,
    ) -> Option<PanelPasses<'a>> {
        let (first, seg) = passes.first()?;
        let c = first.crossing.with_panel(Panel::FLUSH);
        let veh = Discrete::new(params, 1.0 / seg.fs_hz).ok()?;
        let nearest = (EDGE_MIN_M / EDGE_STEP_M).round() as usize;
        let edges: Vec<f64> = (nearest..=((c.approach_m / EDGE_STEP_M).floor() as usize))
            .map(|i| i as f64 * EDGE_STEP_M)
            .collect();
        let terms = passes
            .iter()
            .map(|(p, s)| {
                let prepared = Prepared::new(p, s, &veh, k, Panel::FLUSH)?;
                Some(
                    edges
                        .iter()
                        .map(|&e| Terms::of(&prepared, &prepared.basis(&c, e, &veh), &prepared.y))
                        .collect(),
                )
            })
            .collect();
        Some(PanelPasses {
            passes: passes.to_vec(),
            params: params.clone(),
            k,
            veh,
            c,
            edges,
            terms,
        })
    }

    /// The panel fitted on the passes `used` marks (in the order given to
    /// [`PanelPasses::new`]), with `reps` bootstrap resamples (none: NaN
    /// bounds). None when none of them can be used.
    pub fn fit(&self, used: &[bool], seed: u64, reps: usize) -> Option<PanelFit> {
        self.fit_with(used, seed, reps, false).map(|(f, _)| f)
    }

    /// The first round on the passes `used`: the edge whose summed normal
    /// equations explain most, and its levels, from the kept terms (the
    /// sums in pass order, as [`fit_at`]'s).
    fn first_round(&self, used: &[bool]) -> Option<PanelFit> {
        let chosen: Vec<(&CrossingPass, &Vec<Terms>)> = self
            .passes
            .iter()
            .zip(&self.terms)
            .zip(used)
            .filter_map(|(((p, _), t), u)| Some((*p, t.as_ref().filter(|_| *u)?)))
            .collect();
        if chosen.is_empty() {
            return None;
        }
        let mut best: Option<(f64, [f64; 2], f64)> = None;
        for (j, &e) in self.edges.iter().enumerate() {
            let eqs = normal_equations(chosen.iter().map(|(p, t)| (p.direction, &t[j])));
            if let Some((h, gain)) = solve_levels(eqs) {
                if best.as_ref().is_none_or(|b| gain > b.2) {
                    best = Some((e, h, gain));
                }
            }
        }
        let (edge_m, h, _) = best?;
        Some(PanelFit::point(
            edge_m,
            h,
            chosen.iter().map(|(p, _)| p.direction),
        ))
    }

    /// The fit on the passes `used`; the spectra only when `spectra` (the
    /// diagnosis's fits need none), else empty. The rounds after the first
    /// fit each pass's position map with the panel the round before found
    /// and search the edges near its edge.
    fn fit_with(
        &self,
        used: &[bool],
        seed: u64,
        reps: usize,
        spectra: bool,
    ) -> Option<(PanelFit, SurfaceSpectrum)> {
        type Bases = Vec<[[Vec<Complex64>; 2]; 2]>;
        let (c, veh, k) = (&self.c, &self.veh, self.k);
        let mut known = self.first_round(used)?;
        let mut out = None;
        for _round in 1..PANEL_ROUNDS {
            let prepared: Vec<Prepared> = self
                .passes
                .iter()
                .zip(used)
                .filter(|(_, u)| **u)
                .filter_map(|((p, s), _)| Prepared::new(p, s, veh, k, known.facing(p.direction)))
                .collect();
            if prepared.is_empty() {
                return None;
            }
            let edges: Vec<f64> = self
                .edges
                .iter()
                .copied()
                .filter(|e| (e - known.edge_m).abs() <= 0.3 + 1e-9)
                .collect();
            let y_meas: Vec<&[Vec<Complex64>; 2]> = prepared.iter().map(|p| &p.y).collect();
            let mut best: Option<(f64, [f64; 2], f64, Bases)> = None;
            for &e in &edges {
                let bases: Vec<_> = prepared.iter().map(|p| p.basis(c, e, veh)).collect();
                if let Some((h, gain)) = fit_at(&prepared, &bases, &y_meas) {
                    if best.as_ref().is_none_or(|b| gain > b.2) {
                        best = Some((e, h, gain, bases));
                    }
                }
            }
            let (edge_m, h, _, bases) = best?;
            let fit = PanelFit::point(edge_m, h, prepared.iter().map(|p| p.direction));
            out = Some((fit.clone(), prepared, bases));
            known = fit;
        }
        let (mut fit, prepared, bases) = out?;
        let spectrum = if spectra {
            surface_spectrum(&prepared, c, &fit, veh, k)
        } else {
            SurfaceSpectrum::default()
        };
        if reps == 0 {
            fit.start_ci95_m = [f64::NAN; 2];
            fit.end_ci95_m = [f64::NAN; 2];
            return Some((fit, spectrum));
        }
        let h = [fit.start_m, fit.end_m];
        let ci = bootstrap(
            &prepared,
            &bases,
            c,
            fit.edge_m,
            h,
            &self.params,
            k,
            seed,
            reps,
        )?;
        fit.start_ci95_m = ci[0];
        fit.end_ci95_m = ci[1];
        Some((fit, spectrum))
    }
}

/// The along-bearing level each of a pass's two bases (the edge it meets
/// first, then the other) is the column of.
fn columns(direction: Direction) -> [usize; 2] {
    match direction {
        Direction::Forward => [0, 1],
        Direction::Backward => [1, 0],
    }
}

/// Parametric bootstrap of the two levels at the fitted edge: each
/// replicate draws one fresh surface of roughness `k` per direction (its
/// passes share it, as they share a lane), drives the vehicle over it with
/// the fitted panel at each pass's speed, adds white noise of each pass's
/// sensor level, and fits again. Returns the fit ± 1.96 standard
/// deviations of the refitted levels.
#[allow(clippy::too_many_arguments)]
fn bootstrap(
    prepared: &[Prepared],
    bases: &[[[Vec<Complex64>; 2]; 2]],
    c: &Crossing,
    edge_m: f64,
    h: [f64; 2],
    params: &QuarterCarParams,
    k: f64,
    seed: u64,
    reps: usize,
) -> Option<[[f64; 2]; 2]> {
    let veh = Discrete::new(params, 1.0 / prepared[0].fs_hz).ok()?;
    let fit = PanelFit::point(edge_m, h, []);
    // each direction's surface is laid from the earliest record start
    // before the window, so that its passes meet it at the same places
    let dx_m = 0.005;
    let pre_m = prepared.iter().map(|p| -p.map.x_m(0)).fold(0.0, f64::max);
    let len = prepared
        .iter()
        .map(|p| p.map.x_m(p.resid[0].len()))
        .fold(0.0, f64::max)
        + pre_m
        + 1.0;
    let mut draws: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for r in 0..reps as u64 {
        let mut rng = Stream::new(seed ^ 0x70616e656c, r);
        let mut surfaces = Vec::with_capacity(2);
        for _ in 0..2 {
            let spec = ProfileSpec::new(k, len, dx_m).ok()?;
            surfaces.push(random_profile(&spec, &mut rng).heights_m);
        }
        let ys: Vec<[Vec<Complex64>; 2]> = prepared
            .iter()
            .map(|p| {
                let n = p.resid[0].len();
                let lane = &surfaces[usize::from(p.direction == Direction::Backward)];
                let panel = c.with_panel(fit.facing(p.direction));
                let w = c.window_m();
                let road: Vec<f64> = (0..n)
                    .map(|i| {
                        let x = p.map.x_m(i);
                        let base = lerp(lane, (x + pre_m) / dx_m);
                        let relief = if (0.0..w).contains(&x) {
                            panel.panel_height_m(x)
                        } else {
                            0.0
                        };
                        base + relief
                    })
                    .collect();
                let [seat, floor] = veh.run_accelerations(&road);
                let sd = p.inv_s2.recip().sqrt();
                let mut noise = Stream::new(seed ^ 0x6e6f697365, r * 1000 + n as u64);
                let seat: Vec<f64> = seat.iter().map(|v| v + sd * noise.normal()).collect();
                let floor: Vec<f64> = floor.iter().map(|v| v + sd * noise.normal()).collect();
                spectra([&seat, &floor], &p.span, &p.taper)
            })
            .collect();
        let ys: Vec<&[Vec<Complex64>; 2]> = ys.iter().collect();
        let (hr, _) = fit_at(prepared, bases, &ys)?;
        draws[0].push(hr[0]);
        draws[1].push(hr[1]);
    }
    // the replicates' spread as a normal interval: with a few dozen
    // replicates their 2.5 and 97.5 % points are themselves too uncertain
    let mut out = [[0.0; 2]; 2];
    for (j, d) in draws.iter().enumerate() {
        let sd = crate::stats::summarize(d).sd;
        out[j] = [h[j] - 1.96 * sd, h[j] + 1.96 * sd];
    }
    Some(out)
}

/// The residual spectra the surface's k is fitted to
/// ([`super::surface_k`]): per pass the seat record over the window alone
/// (the road either side is another surface), less the grooves' and the
/// fitted panel's responses, so that neither the relief nor its cross term
/// with the surface enters k; its periodogram bins from [`F_LOW_HZ`] with
/// the surface's part of each bin's mean at `k_ref`.
///
/// The seat alone, to [`SURFACE_F_HIGH_HZ`]: on the bundled day (seed
/// 2024) the seat's bins gave every crossing's k within 0.075 of the
/// truth, the floor's up to 0.31 high, most from its bins above 15 Hz.
fn surface_spectrum(
    prepared: &[Prepared],
    c: &Crossing,
    fit: &PanelFit,
    veh: &Discrete,
    k_ref: f64,
) -> SurfaceSpectrum {
    let w = c.window_m();
    let passes = prepared
        .iter()
        .map(|p| {
            let n = p.resid[0].len();
            let panel = c.with_panel(fit.facing(p.direction));
            let road = road_of(n, &p.map, |x| {
                if (0.0..w).contains(&x) {
                    panel.panel_height_m(x)
                } else {
                    0.0
                }
            });
            let [out_seat, _] = veh.run_from_rest_accelerations(&road);
            let fs = p.fs_hz;
            let v = p.map.dx_m * fs;
            // the samples at which the wheel is inside the window
            let i0 = p.map.t0 - p.map.delta_m / p.map.dx_m;
            let a = i0.ceil().max(0.0) as usize;
            let b = ((i0 + w / p.map.dx_m).floor().max(0.0) as usize).min(n);
            if b < a + 64 {
                return Vec::new();
            }
            let m = b - a;
            let taper = tukey(m);
            let u: f64 = taper.iter().map(|t| t * t).sum();
            let seat: Vec<f64> = (0..n).map(|i| p.resid[0][i] - out_seat[i]).collect();
            let y = dft(&seat[a..b], &taper);
            let noise_var = p.inv_s2.recip();
            let first = ((F_LOW_HZ * m as f64 / fs).ceil() as usize).max(1);
            let last = ((SURFACE_F_HIGH_HZ * m as f64 / fs) as usize).min(m / 2);
            (first..last)
                .map(|j| {
                    let f_hz = j as f64 * fs / m as f64;
                    let theta = std::f64::consts::TAU * j as f64 / m as f64;
                    let q = gd_m3(k_ref, f_hz / v) / v * fs / 2.0;
                    SpectrumBin {
                        road_var: q * veh.responses(theta)[0].norm_sqr(),
                        noise_var,
                        // the differences' gain divided out, per sample
                        power: y[j].norm_sqr() / u / diff_gain(theta),
                    }
                })
                .collect()
        })
        .collect();
    SurfaceSpectrum { k_ref, passes }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_channels_in_one_transform_are_each_ones_own() {
        for m in [65usize, 1000, 2311] {
            let x: Vec<f64> = (0..m + 40)
                .map(|i| (i as f64 * 0.013).sin() * 3.0)
                .collect();
            let y: Vec<f64> = (0..m + 40)
                .map(|i| (i as f64 * 0.31).cos() + 1e-3 * i as f64)
                .collect();
            let span = 20..20 + m;
            let taper = tukey(m);
            let both = spectra([&x, &y], &span, &taper);
            for (c, one) in [&x, &y].iter().enumerate() {
                let alone = dft(&one[span.clone()], &taper);
                let scale = alone.iter().map(|v| v.norm()).fold(0.0, f64::max);
                for (k, (u, v)) in both[c].iter().zip(&alone).enumerate() {
                    assert!(
                        (u - v).norm() < 1e-12 * scale,
                        "m {m} channel {c} bin {k}: {u} vs {v}"
                    );
                }
            }
        }
    }

    /// Passes simulated with the library's own vehicle over one surface per
    /// direction of roughness `k`, a crossing with grooves and `truth` (along
    /// the bearing), at 10–50 km/h each way, with white sensor noise.
    pub(super) fn simulated(
        k: f64,
        truth: Panel,
        noise_mps2: f64,
        seed: u64,
    ) -> Vec<(CrossingPass, Segment)> {
        simulated_on(1, k, None, truth, noise_mps2, seed)
    }

    /// As [`simulated`]; with `plain_k`, the road outside the window has
    /// that roughness and the window its own periodic surface of `k`, the
    /// road graded to meet it (as a field day's crossings are made).
    pub(super) fn simulated_on(
        tracks: u8,
        k: f64,
        plain_k: Option<f64>,
        truth: Panel,
        noise_mps2: f64,
        seed: u64,
    ) -> Vec<(CrossingPass, Segment)> {
        let mut c = Crossing::paper(tracks);
        c.groove_depth_m = 0.03;
        c.groove_width_m = 0.08;
        let params = QuarterCarParams::default();
        let fs = 1000.0;
        let veh = Discrete::new(&params, 1.0 / fs).unwrap();
        let pre_m = 80.0;
        let len_m = pre_m + c.window_m() + 20.0;
        let dx = 0.005;
        let lanes: Vec<Vec<f64>> = (0..2)
            .map(|l| {
                let spec = ProfileSpec::new(plain_k.unwrap_or(k), len_m, dx).unwrap();
                let mut h = random_profile(&spec, &mut Stream::new(seed, l)).heights_m;
                if plain_k.is_some() {
                    let spec = ProfileSpec::new(k, c.window_m(), dx).unwrap();
                    let w = random_profile(&spec, &mut Stream::new(seed, 10 + l)).heights_m;
                    let i_lo = (pre_m / dx).round() as usize;
                    let i_hi = i_lo + w.len();
                    let g = (10.0 / dx) as usize;
                    let (e_lo, e_hi) = (w[0] - h[i_lo], w[0] - h[i_hi]);
                    let ramp = |f: f64| 0.5 - 0.5 * (std::f64::consts::PI * f).cos();
                    for (j, v) in h[i_lo - g..i_lo].iter_mut().enumerate() {
                        *v += e_lo * ramp(j as f64 / g as f64);
                    }
                    let end = (i_hi + g).min(h.len());
                    for (j, v) in h[i_hi + 1..end].iter_mut().enumerate() {
                        *v += e_hi * ramp(1.0 - (j + 1) as f64 / g as f64);
                    }
                    for (j, v) in h[i_lo..=i_hi].iter_mut().enumerate() {
                        *v = w[j % w.len()];
                    }
                }
                h
            })
            .collect();
        let mut out = Vec::new();
        for dir in [Direction::Forward, Direction::Backward] {
            let lane = &lanes[usize::from(dir == Direction::Backward)];
            let panel = match dir {
                Direction::Forward => truth,
                Direction::Backward => truth.reversed(),
            };
            let cp = c.with_panel(panel);
            for kmh in [10.0, 20.0, 30.0, 40.0, 50.0] {
                let v = kmh / 3.6;
                // the window starts between two samples, so that no step
                // sits exactly on a sample (where a shift of a micrometre
                // would move it by one)
                let pre_s = 5.000_3;
                let n = ((pre_s + c.window_m() / v + 0.6) * fs) as usize;
                let road: Vec<f64> = (0..n)
                    .map(|i| {
                        let x = (i as f64 / fs - pre_s) * v;
                        let s = lerp(lane, (x + pre_m) / dx);
                        let r = if (0.0..c.window_m()).contains(&x) {
                            cp.height_m(x)
                        } else {
                            0.0
                        };
                        s + r
                    })
                    .collect();
                let o = veh.run(&road);
                let mut ns = Stream::new(seed + 99, (kmh as u64) * 2 + dir as u64);
                let mut add = |x: &[f64]| -> Vec<f64> {
                    x.iter().map(|v| v + noise_mps2 * ns.normal()).collect()
                };
                let seg = Segment {
                    ts_s: 0.0,
                    window_s: (pre_s, pre_s + c.window_m() / v),
                    seat_mps2: add(&o.seat_acc_mps2),
                    floor_mps2: add(&o.floor_acc_mps2),
                    fs_hz: fs,
                };
                out.push((
                    CrossingPass {
                        place_id: "X".into(),
                        crossing: c.clone(),
                        speed_mps: v,
                        direction: dir,
                        awz_mps2: f64::NAN,
                        stat_mps2: f64::NAN,
                    },
                    seg,
                ));
            }
        }
        out
    }

    fn fit(passes: &[(CrossingPass, Segment)], k: f64) -> PanelFit {
        let refs: Vec<(&CrossingPass, &Segment)> = passes.iter().map(|(a, b)| (a, b)).collect();
        fit_panel(&refs, &QuarterCarParams::default(), k, 3).unwrap()
    }

    #[test]
    fn a_smooth_road_gives_the_steps_back_exactly() {
        let truth = Panel {
            edge_m: 0.5,
            entry_m: 0.03,
            exit_m: -0.02,
        };
        let f = fit(&simulated(-10.0, truth, 1e-4, 1), 5.0);
        assert!((f.edge_m - 0.5).abs() < 1e-9, "{f:?}");
        assert!((f.start_m - 0.03).abs() < 2e-4, "{f:?}");
        assert!((f.end_m + 0.02).abs() < 2e-4, "{f:?}");
    }

    /// Rough surfaces of k 5–7 on a double track, its own periodic surface
    /// in the window and class-B road around it (graded to meet it), three
    /// seeds each, from the passes at 25 km/h and faster: the edge found,
    /// both levels within 5.5 mm (measured: 5.1 mm at worst, at k 7), and
    /// the intervals holding the truth.
    #[test]
    fn rough_roads_give_the_steps_within_half_a_centimetre() {
        let truth = Panel {
            edge_m: 0.5,
            entry_m: 0.03,
            exit_m: 0.02,
        };
        let mut held = 0;
        for k in [5.0, 6.0, 7.0] {
            for seed in 1..4 {
                let f = fit(&simulated_on(2, k, Some(4.0), truth, 0.03, seed), k);
                assert!((f.edge_m - 0.5).abs() < 1e-9, "k {k} seed {seed}: {f:?}");
                assert!(
                    (f.start_m - 0.03).abs() < 0.0055,
                    "k {k} seed {seed}: {f:?}"
                );
                assert!((f.end_m - 0.02).abs() < 0.0055, "k {k} seed {seed}: {f:?}");
                let holds = |ci: [f64; 2], v: f64| ci[0] <= v && v <= ci[1];
                held += usize::from(holds(f.start_ci95_m, 0.03))
                    + usize::from(holds(f.end_ci95_m, 0.02));
            }
        }
        // 18 intervals of 95 %: 14 or more hold the truth but for a
        // chance of about 1 in 1000
        assert!(held >= 14, "{held} of 18 intervals hold the truth");
    }
}
