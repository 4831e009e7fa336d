use super::*;
use chrono::{Duration, TimeZone};

/// Metres per degree of longitude and latitude on WGS84 at `lat_deg` (textbook
/// formulas, independent of the ECEF frame code).
fn m_per_deg(lat_deg: f64) -> (f64, f64) {
    let (a, e2) = (6_378_137.0_f64, 6.694_379_990_14e-3_f64);
    let s2 = lat_deg.to_radians().sin().powi(2);
    let n = a / (1.0 - e2 * s2).sqrt();
    let m = a * (1.0 - e2) / (1.0 - e2 * s2).powf(1.5);
    (
        n * lat_deg.to_radians().cos() * std::f64::consts::PI / 180.0,
        m * std::f64::consts::PI / 180.0,
    )
}

fn t0() -> DateTime<Utc> {
    Utc.with_ymd_and_hms(2021, 6, 14, 9, 30, 0).unwrap()
}

/// Fixes of a drive given east position `e_m` and speed `v_mps` as functions
/// of time, stamped `offset_s` after their UTC second.
fn drive(
    n: usize,
    offset_s: f64,
    e_m: impl Fn(f64) -> f64,
    v_mps: impl Fn(f64) -> f64,
) -> Vec<GpsFix> {
    let (mx, _) = m_per_deg(37.0);
    (0..n)
        .map(|i| {
            let t = i as f64;
            let vi = v_mps(t);
            GpsFix::new(
                t0() + Duration::seconds(i as i64),
                Some(t + offset_s),
                37.0,
                30.0 + e_m(t) / mx,
                Some(vi.abs()),
                Some(if vi >= 0.0 { 90.0 } else { 270.0 }),
            )
        })
        .collect()
}

#[test]
fn straight_constant_speed_distance_and_speed_on_sample_clock() {
    let fixes = drive(30, 2.25, |t| 12.0 * t, |_| 12.0);
    let tr = Track::build(&fixes, &GateConfig::default(), None).unwrap();
    assert!(tr.rejected.is_empty() && tr.gaps.is_empty());
    assert!((tr.clock.offset_s - 2.25).abs() < 1e-9);
    let (s, v) = tr.distance_on_clock(2.25, 1000.0, 29_001);
    for i in (0..29_001).step_by(997) {
        let t = i as f64 / 1000.0;
        assert!((s[i] - 12.0 * t).abs() < 1e-6, "s at {t}: {}", s[i]);
        assert!((v[i] - 12.0).abs() < 1e-9);
        let p = tr.at(2.25 + t).unwrap();
        assert!((p.e_m - 12.0 * t).abs() < 0.01, "e at {t}: {}", p.e_m);
        assert!(p.n_m.abs() < 0.01);
    }
    assert!(tr.at(2.0).is_none() && tr.at(31.3).is_none());
}

#[test]
fn constant_acceleration_is_followed_between_fixes_not_chorded() {
    // v = 2 t: a straight line between fixes would be a/8 = 0.25 m off mid-way.
    let fixes = drive(10, 0.0, |t| t * t, |t| 2.0 * t);
    let tr = Track::build(&fixes, &GateConfig::default(), None).unwrap();
    for k in 0..9 {
        let t = k as f64 + 0.5;
        let p = tr.at(t).unwrap();
        assert!((p.s_m - t * t).abs() < 1e-9, "s at {t}: {}", p.s_m);
        assert!((p.speed_mps - 2.0 * t).abs() < 1e-9);
    }
    let t = tr.time_at_distance(20.25).unwrap();
    assert!((t - 4.5).abs() < 1e-9);
}

#[test]
fn u_turn_keeps_distance_growing_while_position_returns() {
    // East at 10 m/s for 10 s, braking through zero at t = 10, back west.
    let e_m = |t_s: f64| 100.0 - (t_s - 10.0).powi(2);
    let fixes = drive(21, 0.5, e_m, |t| -2.0 * (t - 10.0));
    let tr = Track::build(&fixes, &GateConfig::default(), None).unwrap();
    assert_eq!(tr.fixes.len(), 21);
    assert!(tr.fixes.windows(2).all(|w| w[1].s_m >= w[0].s_m));
    assert!((tr.fixes[20].s_m - 200.0).abs() < 1e-6);
    let end = tr.at(20.5).unwrap();
    assert!(end.e_m.abs() < 0.1, "back at the start: {}", end.e_m);
    let turn = tr.at(10.5).unwrap();
    assert!((turn.e_m - 100.0).abs() < 0.1 && turn.speed_mps < 1e-9);
}

#[test]
fn gating_names_each_bad_fix() {
    let mut f = drive(12, 1.0, |t| 10.0 * t, |_| 10.0);
    f[2].valid = false;
    f[3].quality = 0;
    f[4].hdop = Some(9.5);
    f[6].lat_deg += 0.01; // 1.1 km north: a jump
    f[8].utc = f[7].utc; // repeated time
    f[9].lat_deg = f64::NAN;
    let tr = Track::build(&f, &GateConfig::default(), None).unwrap();
    let got: Vec<(usize, GateReason)> = tr
        .rejected
        .iter()
        .map(|r| (r.index, r.reason.clone()))
        .collect();
    assert_eq!(got.len(), 6, "{got:?}");
    assert_eq!(got[0], (2, GateReason::NotValid));
    assert_eq!(got[1], (3, GateReason::NoFix));
    assert_eq!(got[2], (4, GateReason::HighHdop { hdop: 9.5 }));
    assert!(matches!(got[3], (6, GateReason::Jump { distance_m, .. }) if distance_m > 1000.0));
    assert_eq!(got[4], (8, GateReason::TimeBackwards { by_s: 0.0 }));
    assert_eq!(got[5], (9, GateReason::BadPosition));
    // Accepted 1 -> 5 (4 s) and 7 -> 10 (3 s) are gaps, 5 -> 7 (2 s) is not.
    let gaps = vec![
        Gap {
            from_s: 2.0,
            to_s: 6.0,
        },
        Gap {
            from_s: 8.0,
            to_s: 11.0,
        },
    ];
    assert_eq!(tr.gaps, gaps);
}

#[test]
fn clock_offset_is_the_median_and_ignores_a_late_stamp() {
    let mut f = drive(9, 0.8, |t| 10.0 * t, |_| 10.0);
    f[4].t_s = Some(4.0 + 30.0);
    f[5].t_s = Some(5.0 + 0.81);
    let tr = Track::build(&f, &GateConfig::default(), None).unwrap();
    assert!((tr.clock.offset_s - 0.8).abs() < 1e-9);
    assert!((tr.fixes[4].t_s - 4.8).abs() < 1e-9);
}

#[test]
fn plain_log_uses_logger_start_and_needs_it() {
    let mut f = drive(5, 0.0, |t| 10.0 * t, |_| 10.0);
    f.iter_mut().for_each(|x| x.t_s = None);
    assert_eq!(
        Track::build(&f, &GateConfig::default(), None).unwrap_err(),
        TrackError::NoClock
    );
    let start = t0() - Duration::seconds(7);
    let tr = Track::build(&f, &GateConfig::default(), Some(start)).unwrap();
    assert!(!tr.clock.from_stamps);
    assert!((tr.fixes[0].t_s - 7.0).abs() < 1e-9);
}

#[test]
fn too_few_fixes_is_an_error_not_a_panic() {
    let mut f = drive(3, 0.0, |t| t, |_| 1.0);
    f[1].quality = 0;
    f[2].valid = false;
    assert_eq!(
        Track::build(&f, &GateConfig::default(), None).unwrap_err(),
        TrackError::TooFewFixes {
            accepted: 1,
            total: 3
        }
    );
    assert!(Track::build(&[], &GateConfig::default(), None).is_err());
}
