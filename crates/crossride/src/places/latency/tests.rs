//! The estimate on drives built here from first principles: a straight
//! street of places, a car at known speeds, a receiver `τ` late whose
//! position wanders (Gauss–Markov) and whose speeds carry white noise. The
//! observations are written from that truth directly (not through the
//! model's equations), so a wrong sign or term in the model shows.

use super::*;
use crate::rng::Stream;

/// Places every 160 m along a street heading east, 13 m windows, as a
/// catalogue whose points lie `cat_m` east of the truth.
fn street(cat_m: &[f64]) -> Vec<PlaceGeom> {
    (0..cat_m.len())
        .map(|i| PlaceGeom {
            centre_en: (160.0 * i as f64 + cat_m[i], 0.0),
            bearing_deg: 90.0,
            window_m: 13.0,
        })
        .collect()
}

struct Drive {
    obs: Vec<PassObs>,
    geom: Vec<PlaceGeom>,
}

/// `traverses` drives along the street, alternating direction, each place
/// at a speed from `speed_of(traverse, place)`. The antenna sits 1.3 m
/// behind the front axle; catalogue offsets `cat_m` per place (along the
/// bearing).
fn drive(
    seed: u64,
    tau_s: f64,
    wander: (f64, f64),
    traverses: usize,
    speed_of: &dyn Fn(usize, usize) -> f64,
    cat_m: &[f64],
) -> Drive {
    let places = cat_m.len();
    let mut rng = Stream::new(seed, 7);
    let (sd, tc) = wander;
    let mut w = (rng.normal_with(0.0, sd), rng.normal_with(0.0, sd));
    let mut t = 10.0;
    let mut t_w = t;
    let mut odo = 0.0;
    let mut obs = Vec::new();
    for k in 0..traverses {
        let fwd = k % 2 == 0;
        let order: Vec<usize> = if fwd {
            (0..places).collect()
        } else {
            (0..places).rev().collect()
        };
        let mut prev: Option<(usize, f64)> = None;
        for p in order {
            let v = speed_of(k, p);
            // True window start along the street (forward: west end).
            let x_start = 160.0 * p as f64 + if fwd { -6.5 } else { 6.5 };
            if let Some((q, vq)) = prev {
                let x_prev = 160.0 * q as f64 + if fwd { -6.5 } else { 6.5 };
                let d = (x_start - x_prev).abs();
                // Constant speed vq, then v from 30 m before the window.
                let dt = (d - 30.0) / vq + 30.0 / v;
                t += dt;
                // The odometer integrates speeds with white noise per second.
                odo += d + (0.05 * 0.05 * dt).sqrt() * rng.normal();
            }
            // Wander at the pass.
            let phi = (-(t - t_w) / tc).exp();
            let kq = sd * (1.0 - phi * phi).sqrt();
            w = (phi * w.0 + kq * rng.normal(), phi * w.1 + kq * rng.normal());
            t_w = t;
            let u = if fwd { (1.0, 0.0) } else { (-1.0, 0.0) };
            // The GPS window starts where the reported antenna (1.3 m behind
            // the axle, τ late, wandering) passes the catalogue's start.
            let along_err = u.0 * w.0 + u.1 * w.1;
            let sign = if fwd { 1.0 } else { -1.0 };
            let lead_m = v * tau_s + 1.3 + sign * cat_m[p] - along_err;
            let t_align = t + 0.02 * rng.normal() / v;
            obs.push(PassObs {
                id: obs.len(),
                t_s: t_align,
                t_gps_s: t + lead_m / v,
                speed_mps: v,
                place: p,
                forward: fwd,
                u_en: u,
                // The receiver is τ late: at logger time t it reports the
                // odometer of t − τ.
                odometer_m: odo - v * tau_s,
                segment: 0,
            });
            prev = Some((p, v));
        }
        t += 40.0; // turn round, standing
    }
    Drive {
        obs,
        geom: street(cat_m),
    }
}

fn mixed(k: usize, p: usize) -> f64 {
    [2.8, 5.6, 8.3, 11.1, 13.9][(k / 2 + p) % 5]
}

fn one_speed(k: usize, _: usize) -> f64 {
    [2.8, 5.6, 8.3, 11.1, 13.9][k % 5]
}

#[test]
fn mixed_speeds_fix_the_latency_to_hundredths() {
    let d = drive(1, 0.9, (1.5, 30.0), 12, &mixed, &[0.0; 8]);
    let m = estimate(&d.obs, &d.geom, 0.0025).unwrap();
    assert!((m.latency_s - 0.9).abs() < 0.03, "{m:?}");
    assert!(m.ci95_s[0] <= 0.9 && 0.9 <= m.ci95_s[1], "{:?}", m.ci95_s);
    assert!(m.ci95_s[1] - m.ci95_s[0] < 0.08, "{:?}", m.ci95_s);
    assert!((m.constant_m - 1.3).abs() < 0.5, "antenna {}", m.constant_m);
    assert!(m.from_odometer.is_some() && m.from_positions.is_some());
}

#[test]
fn intervals_hold_the_truth_at_their_rate_in_both_orders() {
    // 40 drives; a 95 % interval misses about 2 (more than 5 would be
    // p < 0.02 for an honest one).
    let mut missed = Vec::new();
    for seed in 0..40u64 {
        let tau = 0.05 * seed as f64;
        let wander = (0.3 + 0.03 * seed as f64, 10.0 + 1.25 * seed as f64);
        let speeds: &dyn Fn(usize, usize) -> f64 = if seed % 2 == 0 { &mixed } else { &one_speed };
        let d = drive(100 + seed, tau, wander, 10, speeds, &[0.0; 8]);
        let m = estimate(&d.obs, &d.geom, 0.0025).unwrap();
        if !(m.ci95_s[0] <= tau && tau <= m.ci95_s[1]) {
            missed.push((seed, tau, m.latency_s, m.ci95_s));
        }
    }
    assert!(missed.len() <= 5, "{missed:?}");
}

#[test]
fn a_catalogue_offset_is_told_from_the_latency() {
    // C3's point lies 2.5 m along the bearing from where the rails are.
    let mut cat = [0.0; 8];
    cat[3] = 2.5;
    let d = drive(5, 0.4, (1.0, 30.0), 12, &mixed, &cat);
    let m = estimate(&d.obs, &d.geom, 0.0025).unwrap();
    let off = m.place_offsets.iter().find(|o| o.place == 3).unwrap();
    assert!(
        (off.offset_m - 2.5).abs() < 4.0 * off.sd_m.max(0.05),
        "{off:?}"
    );
    assert!((m.latency_s - 0.4).abs() < 0.05, "{m:?}");
    assert_eq!(m.set_aside, 0, "an offset is not an error");
}

#[test]
fn a_wrong_peak_one_way_is_set_aside() {
    // Every backward pass at place 5 aligned 2.3 m early (a chance peak of
    // that lane's roughness).
    let mut d = drive(9, 0.7, (0.8, 40.0), 12, &mixed, &[0.0; 8]);
    for o in d.obs.iter_mut().filter(|o| o.place == 5 && !o.forward) {
        o.t_s -= 2.3 / o.speed_mps;
        o.odometer_m -= 2.3;
    }
    let m = estimate(&d.obs, &d.geom, 0.0025).unwrap();
    let bad: Vec<usize> = d
        .obs
        .iter()
        .filter(|o| o.place == 5 && !o.forward)
        .map(|o| o.id)
        .collect();
    assert!(
        bad.iter().all(|&i| m.set_aside_id(i)),
        "set aside {}",
        m.set_aside
    );
    assert!(d
        .obs
        .iter()
        .filter(|o| o.place == 5 && o.forward)
        .all(|o| !m.set_aside_id(o.id)));
    assert!((m.latency_s - 0.7).abs() < 0.05, "{m:?}");
}

#[test]
fn pooled_captures_weigh_by_their_intervals() {
    // One capture: itself. Two that agree: the weighted mean, narrower.
    assert_eq!(pool(&[(0.5, [0.4, 0.6])]), Some((0.5, [0.4, 0.6])));
    let (m, ci) = pool(&[(0.5, [0.4, 0.6]), (0.6, [0.4, 0.8])]).unwrap();
    // Weights 1/0.1² and 1/0.2² (half-widths over the same 1.96): 0.52.
    assert!((m - 0.52).abs() < 1e-9, "{m}");
    assert!(ci[1] - ci[0] < 0.2);
    // Two that disagree far beyond their intervals: widened by the scatter.
    let (_, wide) = pool(&[(0.0, [-0.1, 0.1]), (1.0, [0.9, 1.1])]).unwrap();
    assert!(wide[1] - wide[0] > 0.9, "{wide:?}");
    assert_eq!(pool(&[]), None);
}
