//! The road surface under each lane: ISO 8608 random profiles (paper Eq. 6),
//! crossing and bump geometry, and the enveloping tire's filter.
//!
//! [`LaneRoad`] is the height of one driving lane on a 5 mm grid along the
//! street, linear between grid points. It is built from
//! - the plain road: one Eq. 6 profile per lane over the whole street (k = 0
//!   synthesised by a plain radix-2 inverse FFT, scaled by 2^k of each stretch:
//!   class B–C between places, class A (k = 3) around the bumps, flat at the
//!   turning areas),
//! - inside each crossing window, an independent Eq. 6 profile of the window's
//!   length (Δn = 1/window, the paper's construction) with the crossing's true k;
//!   the road on each side is graded over 10 m to meet it, so the approaches
//!   are flush,
//! - the places' geometry (grooves, bump arcs), exactly as the catalogue says,
//!   and a crossing panel's level step where the `level_step` effect put one.
//!
//! Each lane (direction of travel) has its own random surface; bumps and rails
//! span both lanes. Everything here is independent of the library's `road`
//! module on purpose: it is the truth the library is tested against.

use super::scenario::{PlaceKind, Scenario, BUMP_ROAD_K};
use crossride::rng::Stream;
use std::f64::consts::PI;

/// Grid spacing of the lane profiles, m.
pub const DX_M: f64 = 0.005;
/// The grid starts this far before the street start, m.
pub const GRID_MARGIN_M: f64 = 10.0;
/// ISO 8608 reference spatial frequency, cycles/m.
pub const N0: f64 = 0.1;
/// log2 of the plain-road FFT length: 2^19 points of 5 mm = 2621 m.
const PLAIN_FFT_LOG2: u32 = 19;
/// Length over which the road on each side of a crossing is graded to meet
/// the crossing's surface, m: the approaches are flush with the window
/// (a level step is the panel's, drawn on purpose).
const APPROACH_GRADE_M: f64 = 10.0;
/// Class-A road extends this far beyond a bump window, m.
const BUMP_ROAD_EXTRA_M: f64 = 10.0;
/// Fade between road classes, m.
const CLASS_FADE_M: f64 = 2.0;
/// Flat turning area at each street end, m (fades in over the next 20 m).
const FLAT_END_M: f64 = 40.0;

/// Stream of lane `lane`'s plain profile.
fn stream_plain(lane: usize) -> u64 {
    10 + lane as u64
}

/// Stream of crossing `place`'s surface in lane `lane`.
fn stream_crossing(place: usize, lane: usize) -> u64 {
    100 + 2 * place as u64 + lane as u64
}

/// Height of one lane along the street on a regular grid.
#[derive(Clone, Debug)]
pub struct LaneRoad {
    /// Street x of grid point 0, m.
    pub x0_m: f64,
    /// Spacing, m.
    pub dx_m: f64,
    /// Heights, m.
    pub h_m: Vec<f64>,
}

impl LaneRoad {
    /// Height at street position `x`, linear between grid points, held flat
    /// beyond the grid.
    #[inline]
    pub fn height(&self, x_m: f64) -> f64 {
        let u = ((x_m - self.x0_m) / self.dx_m).max(0.0);
        let i = u as usize;
        if i + 1 >= self.h_m.len() {
            return *self.h_m.last().unwrap_or(&0.0);
        }
        let f = u - i as f64;
        self.h_m[i] + f * (self.h_m[i + 1] - self.h_m[i])
    }

    /// The enveloping tire's input: the moving average of the profile (linear
    /// between grid points) over exactly the contact length, centred, at each
    /// grid point. An average over a whole number of grid points would make
    /// the footprint up to half a grid step (2.5 mm) other than the one
    /// written to the truth file.
    pub fn enveloped(&self, contact_m: f64) -> LaneRoad {
        let (h, dx) = (&self.h_m, self.dx_m);
        let n = h.len();
        let mut prefix = vec![0.0; n];
        for i in 1..n {
            prefix[i] = prefix[i - 1] + 0.5 * dx * (h[i - 1] + h[i]);
        }
        // The integral of the profile from grid point 0 to `u` grid steps.
        let integral = |u: f64| -> f64 {
            if u <= 0.0 {
                return h[0] * u * dx;
            }
            let last = (n - 1) as f64;
            if u >= last {
                return prefix[n - 1] + h[n - 1] * (u - last) * dx;
            }
            let i = (u as usize).min(n - 2);
            let f = u - i as f64;
            prefix[i] + dx * (h[i] * f + 0.5 * (h[i + 1] - h[i]) * f * f)
        };
        let half = 0.5 * contact_m / dx;
        let h_m = (0..n)
            .map(|i| (integral(i as f64 + half) - integral(i as f64 - half)) / contact_m)
            .collect();
        LaneRoad {
            x0_m: self.x0_m,
            dx_m: dx,
            h_m,
        }
    }
}

/// Amplitude of term i of Eq. 6 for k = 0 with frequency step `dn_cpm`
/// (cycles/m).
fn eq6_amplitude(i: usize, dn_cpm: f64) -> f64 {
    dn_cpm.sqrt() * 1e-3 * N0 / (i as f64 * dn_cpm)
}

/// An Eq. 6 profile (k = 0) of `n` points at spacing `DX_M`, period n·DX_M, by a
/// radix-2 inverse FFT (`n` a power of two). Terms i = 1 .. n/2-1.
pub fn eq6_fft(n: usize, rng: &mut Stream) -> Vec<f64> {
    assert!(n.is_power_of_two());
    let dn = 1.0 / (n as f64 * DX_M);
    let mut re = vec![0.0; n];
    let mut im = vec![0.0; n];
    for i in 1..n / 2 {
        let phi = 2.0 * PI * rng.uniform();
        let a = eq6_amplitude(i, dn);
        re[i] = a * phi.cos();
        im[i] = a * phi.sin();
    }
    ifft_radix2(&mut re, &mut im);
    re
}

/// An Eq. 6 profile (k = 0) of `n` points at spacing `DX_M` (any `n`), period
/// n·DX_M, by the cosine sum with a table of angles. Terms i = 1 .. ceil(n/2)-1.
pub fn eq6_sum(n: usize, rng: &mut Stream) -> Vec<f64> {
    let dn = 1.0 / (n as f64 * DX_M);
    let cos_t: Vec<f64> = (0..n)
        .map(|m| (2.0 * PI * m as f64 / n as f64).cos())
        .collect();
    let sin_t: Vec<f64> = (0..n)
        .map(|m| (2.0 * PI * m as f64 / n as f64).sin())
        .collect();
    let mut h = vec![0.0; n];
    for i in 1..n.div_ceil(2) {
        let phi = 2.0 * PI * rng.uniform();
        let a = eq6_amplitude(i, dn);
        let (ac, as_) = (a * phi.cos(), a * phi.sin());
        let mut m = 0usize;
        for hj in h.iter_mut() {
            // cos(θ + φ) = cos θ cos φ − sin θ sin φ, θ = 2π i j / n.
            *hj += ac * cos_t[m] - as_ * sin_t[m];
            m += i;
            if m >= n {
                m -= n;
            }
        }
    }
    h
}

/// In-place inverse DFT without normalisation: x_j = Σ X_i e^{+2πi ij/n}.
pub fn ifft_radix2(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let bits = n.trailing_zeros();
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let cos_t: Vec<f64> = (0..n / 2)
        .map(|m| (2.0 * PI * m as f64 / n as f64).cos())
        .collect();
    let sin_t: Vec<f64> = (0..n / 2)
        .map(|m| (2.0 * PI * m as f64 / n as f64).sin())
        .collect();
    let mut len = 2;
    while len <= n {
        let half = len / 2;
        let step = n / len;
        for start in (0..n).step_by(len) {
            for k in 0..half {
                let (wr, wi) = (cos_t[k * step], sin_t[k * step]);
                let (a, b) = (start + k, start + k + half);
                let vr = re[b] * wr - im[b] * wi;
                let vi = re[b] * wi + im[b] * wr;
                re[b] = re[a] - vr;
                im[b] = im[a] - vi;
                re[a] += vr;
                im[a] += vi;
            }
        }
        len <<= 1;
    }
}

/// Build both lanes' surfaces (lane 0 driven towards increasing x).
pub fn build_lanes(sc: &Scenario, seed: u64) -> [LaneRoad; 2] {
    [build_lane(sc, seed, 0), build_lane(sc, seed, 1)]
}

fn build_lane(sc: &Scenario, seed: u64, lane: usize) -> LaneRoad {
    let len = sc.street.length_m + 2.0 * GRID_MARGIN_M;
    let n = (len / DX_M).round() as usize + 1;
    let x0_m = -GRID_MARGIN_M;
    let unit = eq6_fft(
        1 << PLAIN_FFT_LOG2,
        &mut Stream::new(seed, stream_plain(lane)),
    );
    let mut h_m: Vec<f64> = (0..n)
        .map(|i| plain_scale(sc, x0_m + i as f64 * DX_M) * unit[i])
        .collect();
    for (p, place) in sc.places.iter().enumerate() {
        let (lo, hi) = place.window_m();
        let i_lo = ((lo - x0_m) / DX_M).round() as usize;
        let i_hi = ((hi - x0_m) / DX_M).round() as usize;
        if let PlaceKind::Crossing(c) = &place.kind {
            let m = i_hi - i_lo;
            let surf = eq6_sum(m, &mut Stream::new(seed, stream_crossing(p, lane)));
            let amp = 2f64.powf(c.k);
            // the window's surface is periodic, so it starts and ends at
            // the same level; the road on each side is graded to meet it
            let edge = amp * surf[0];
            let grade = (APPROACH_GRADE_M / DX_M).round() as usize;
            let e_lo = edge - h_m[i_lo];
            let e_hi = edge - h_m[i_hi.min(n - 1)];
            let lo_from = i_lo.saturating_sub(grade);
            for (i, h) in h_m.iter_mut().enumerate().take(i_lo).skip(lo_from) {
                *h += e_lo * smooth_ramp(1.0 - (i_lo - i) as f64 / grade as f64);
            }
            let hi_to = (i_hi + grade).min(n);
            for (i, h) in h_m.iter_mut().enumerate().take(hi_to).skip(i_hi + 1) {
                *h += e_hi * smooth_ramp(1.0 - (i - i_hi) as f64 / grade as f64);
            }
            for (i, h) in h_m.iter_mut().enumerate().take(i_hi + 1).skip(i_lo) {
                *h = amp * surf[(i - i_lo) % m];
            }
        }
        for (i, h) in h_m.iter_mut().enumerate().take(i_hi + 1).skip(i_lo) {
            *h += place.feature_height_m((i - i_lo) as f64 * DX_M);
        }
    }
    LaneRoad {
        x0_m,
        dx_m: DX_M,
        h_m,
    }
}

/// 0 at 0 to 1 at 1 with zero slope at both ends (half a cosine): a grade
/// that adds no kink.
fn smooth_ramp(f: f64) -> f64 {
    0.5 - 0.5 * (PI * f.clamp(0.0, 1.0)).cos()
}

/// Ramp from 0 at `a_m` to 1 at `a_m + len_m`.
fn ramp(x_m: f64, a_m: f64, len_m: f64) -> f64 {
    ((x_m - a_m) / len_m).clamp(0.0, 1.0)
}

/// The plain road's amplitude factor 2^k at `x_m` (0 at the flat turning areas).
fn plain_scale(sc: &Scenario, x_m: f64) -> f64 {
    let gap = sc.places.iter().take_while(|p| p.x_m < x_m).count();
    let mut s = 2f64.powf(sc.plain_k[gap]);
    for p in &sc.places {
        if let PlaceKind::Bump { .. } = p.kind {
            let (lo, hi) = p.window_m();
            let (a, b) = (lo - BUMP_ROAD_EXTRA_M, hi + BUMP_ROAD_EXTRA_M);
            let w = ramp(x_m, a - CLASS_FADE_M, CLASS_FADE_M).min(1.0 - ramp(x_m, b, CLASS_FADE_M));
            s = (1.0 - w) * s + w * 2f64.powf(BUMP_ROAD_K);
        }
    }
    let l = sc.street.length_m;
    let flat = ramp(x_m, FLAT_END_M, 20.0).min(1.0 - ramp(x_m, l - FLAT_END_M - 20.0, 20.0));
    s * flat
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The road meets each crossing's surface level (flush approaches),
    /// and a panel's level step shows as a jump at its edges in both lanes.
    #[test]
    fn approaches_are_flush_and_panels_step_at_their_edges() {
        let mut sc = Scenario::new(7, 0.0);
        sc.set_level_steps(7, 0.04);
        let lanes = build_lanes(&sc, 7);
        let mut stepped = 0;
        for p in &sc.places {
            let PlaceKind::Crossing(c) = &p.kind else {
                continue;
            };
            let (lo, hi) = p.window_m();
            let (a, b) = c.panel_edges_m();
            for lane in &lanes {
                let h = |x: f64| lane.h_m[((x - lane.x0_m) / lane.dx_m).round() as usize];
                // one grid step across each window edge: no level step
                for x in [lo, hi] {
                    assert!((h(x + DX_M) - h(x - DX_M)).abs() < 0.012, "{} at {x}", p.id);
                }
                // across the panel's edges: its level, plus what the
                // roughness moves in 1 cm
                let up = h(lo + a + DX_M) - h(lo + a - DX_M);
                let down = h(lo + b - DX_M) - h(lo + b + DX_M);
                assert!(
                    (up - c.panel_m[0]).abs() < 0.012,
                    "{}: {up} {:?}",
                    p.id,
                    c.panel_m
                );
                assert!(
                    (down - c.panel_m[1]).abs() < 0.012,
                    "{}: {down} {:?}",
                    p.id,
                    c.panel_m
                );
            }
            stepped += usize::from(c.panel_m[0] != 0.0);
        }
        assert!(stepped >= 1);
    }

    #[test]
    fn fft_matches_the_cosine_sum() {
        let n = 256;
        let a = eq6_fft(n, &mut Stream::new(5, 0));
        let b = eq6_sum(n, &mut Stream::new(5, 0));
        // eq6_sum runs to ceil(n/2)-1 = n/2-1 terms for even n: the same terms.
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12, "{x} {y}");
        }
    }

    #[test]
    fn eq6_has_the_iso_8608_spectrum_level() {
        // Gd(n) = 2^(2k-1) 1e-6 (n0/n)^2 for Eq. 6, i.e. 0.5e-6 (n0/n)^2 at k = 0:
        // check the periodogram of the synthesised profile, by a direct DFT,
        // at the bins around n0.
        let n = 1 << 14;
        let h = eq6_fft(n, &mut Stream::new(9, 0));
        let dn = 1.0 / (n as f64 * DX_M);
        for bin in [6usize, 8, 10] {
            let (mut c, mut s) = (0.0, 0.0);
            for (j, x) in h.iter().enumerate() {
                let th = 2.0 * PI * ((bin * j) % n) as f64 / n as f64;
                c += x * th.cos();
                s += x * th.sin();
            }
            let g = 2.0 * (c * c + s * s) / (n as f64 * n as f64 * dn);
            let nb = bin as f64 * dn;
            let gd_n0 = g * (nb / N0).powi(2);
            assert!((gd_n0 / 0.5e-6 - 1.0).abs() < 1e-9, "bin {bin}: {gd_n0}");
        }
    }

    #[test]
    fn envelope_is_a_moving_average_of_the_exact_length() {
        // A sine of wavelength λ comes out scaled by sinc(π L / λ): zero
        // when the footprint is a whole wavelength, whatever the grid.
        for (contact_m, lambda_m) in [(0.05, 0.05), (0.123, 0.123), (0.123, 0.4), (0.2, 1.0)] {
            let r = LaneRoad {
                x0_m: 0.0,
                dx_m: DX_M,
                h_m: (0..4000)
                    .map(|i| (2.0 * PI * i as f64 * DX_M / lambda_m).sin())
                    .collect(),
            };
            let e = r.enveloped(contact_m);
            let x = PI * contact_m / lambda_m;
            let gain = x.sin() / x;
            for i in (1000..3000).step_by(37) {
                let want = gain * (2.0 * PI * i as f64 * DX_M / lambda_m).sin();
                assert!(
                    (e.h_m[i] - want).abs() < 2e-3,
                    "L {contact_m} λ {lambda_m} at {i}: {} vs {want}",
                    e.h_m[i]
                );
            }
        }
        // A ramp is kept.
        let r = LaneRoad {
            x0_m: 0.0,
            dx_m: DX_M,
            h_m: (0..200).map(|i| 0.01 * i as f64).collect(),
        };
        let e = r.enveloped(0.137);
        assert!((e.h_m[100] - 1.0).abs() < 1e-12);
    }
}
