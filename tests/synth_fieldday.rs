//! The field-day synthesizer: its physics, its measurement set, its files.
//!
//! The generator is a library (`crates/crossride-synth`), so the truth
//! signals, tire forces and suspension velocities can be inspected directly.

mod common;

use crossride_synth as synth;

use crossride::capture::{Capture, G_MPS2};
use crossride::comfort::{metrics, Sos, Weighting};
use synth::config::Config;
use synth::generate::{generate, FieldDay};
use synth::plan::Pass;
use synth::scenario::PlaceKind;

fn day(seed: u64, effects: &[&str], minutes: f64, noise_g: f64) -> FieldDay {
    let mut cfg = Config::new(seed);
    for e in effects {
        cfg.effects.add(e).unwrap();
    }
    cfg.minutes = minutes;
    cfg.sensor_noise_g = noise_g;
    generate(&cfg, true)
}

/// Decoded accelerations (m/s², gravity removed) of a capture without
/// dropouts, by the library's documented conversion.
fn decoded(c: &Capture) -> (Vec<f64>, Vec<f64>) {
    let (s, f) = (c.seat.as_ref().unwrap(), c.floor.as_ref().unwrap());
    let mut seat = Vec::new();
    let mut floor = Vec::new();
    for b in &c.blocks {
        seat.extend(b.seat_v.iter().map(|&v| s.to_mps2(v) - G_MPS2));
        floor.extend(b.floor_v.iter().map(|&v| f.to_mps2(v) - G_MPS2));
    }
    (seat, floor)
}

fn window(p: &Pass) -> std::ops::Range<usize> {
    (p.t_entry_s * 1000.0).round() as usize..(p.t_exit_s * 1000.0).round() as usize
}

fn wk(x: &[f64]) -> Vec<f64> {
    Sos::design(&Weighting::wk(), 1000.0).sosfilt_settled(x)
}

fn energy(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn kind_of(fd: &FieldDay, p: &Pass) -> &'static str {
    match fd.scenario.places[p.place].kind {
        PlaceKind::Bump { .. } => "bump",
        PlaceKind::Crossing(_) => "crossing",
    }
}

mod truth_vehicle {
    use super::*;
    use synth::car::{Car, TABLE2};
    use synth::plan::Trajectory;
    use synth::profile::LaneRoad;

    /// A flat lane with one arc bump, driven at constant speed.
    fn bump_drive(
        v_mps: f64,
        chord_m: f64,
        height_m: f64,
        liftoff: bool,
    ) -> (Vec<f64>, synth::car::Response) {
        let dx = 0.005;
        let h_m: Vec<f64> = (0..40_000)
            .map(|i| synth::scenario::arc_height(i as f64 * dx - 60.0, chord_m, height_m))
            .collect();
        let lane = LaneRoad {
            x0_m: 0.0,
            dx_m: dx,
            h_m,
        };
        let n = (100.0 / v_mps * 1000.0) as usize;
        let x_m: Vec<f64> = (0..n).map(|i| 10.0 + v_mps * i as f64 / 1000.0).collect();
        let heights: Vec<f64> = x_m.iter().map(|&x| lane.height(x)).collect();
        let traj = Trajectory {
            x_m,
            facing: vec![1.0; n],
            legs: vec![],
            traverses: vec![],
            rate_hz: 1000.0,
        };
        let fx = synth::config::Effects {
            wheel_liftoff: liftoff,
            ..Default::default()
        };
        let car = Car::new(TABLE2, &fx);
        (heights, car.simulate(&traj, &[lane.clone(), lane], 4, true))
    }

    #[test]
    fn quarter_car_agrees_with_the_library_exact_discretisation() {
        // The library's vehicle (exact first-order-hold discretisation) is an
        // independent implementation of the same equations.
        for v in [20.0 / 3.6, 50.0 / 3.6] {
            let (heights, r) = bump_drive(v, 3.7, 0.08, false);
            let lib = crossride::vehicle::simulate(
                &crossride::vehicle::QuarterCarParams::default(),
                &heights,
                0.001,
            )
            .unwrap();
            let peak = r.seat_mps2.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            let err = r
                .seat_mps2
                .iter()
                .zip(&lib.seat_acc_mps2)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                peak > 1.0 && err < 0.01 * peak,
                "{v} m/s: seat error {err} of peak {peak}"
            );
            let peak = r.floor_mps2.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            let err = r
                .floor_mps2
                .iter()
                .zip(&lib.floor_acc_mps2)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                err < 0.01 * peak,
                "{v} m/s: floor error {err} of peak {peak}"
            );
        }
    }

    #[test]
    fn a_short_high_bump_at_50_kmh_lifts_the_wheel() {
        let (_, lin) = bump_drive(50.0 / 3.6, 1.2, 0.08, false);
        let (_, uni) = bump_drive(50.0 / 3.6, 1.2, 0.08, true);
        assert!(
            lin.tire_front_n.iter().any(|&f| f < 0.0),
            "the linear tire pulls"
        );
        assert!(uni.tire_front_n.iter().all(|&f| f >= 0.0));
        let peak =
            |r: &synth::car::Response| r.seat_mps2.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(peak(&uni) != peak(&lin));
    }
}

mod measurement_set {
    use super::*;

    #[test]
    fn awz_of_the_truth_matches_the_decoded_capture_within_quantisation() {
        let fd = day(21, &[], 4.0, 0.0);
        let (seat, floor) = decoded(&fd.capture);
        assert_eq!(seat.len(), fd.response.seat_mps2.len());
        // One LSB is 8 g / 65535: the decoded sample is within half of it
        // (plus the 1 µV text rounding), everywhere.
        let lsb = 8.0 / 65535.0 * G_MPS2;
        for (a, b) in seat.iter().zip(&fd.response.seat_mps2) {
            assert!((a - b).abs() <= 0.5 * lsb + 2e-5, "{a} {b}");
        }
        let (ws, wt) = (wk(&seat), wk(&fd.response.seat_mps2));
        let (wfs, wft) = (wk(&floor), wk(&fd.response.floor_mps2));
        assert!(fd.passes.len() >= 8);
        for p in &fd.passes {
            let r = window(p);
            let (a, b) = (metrics::rms(&ws[r.clone()]), metrics::rms(&wt[r.clone()]));
            // Quantisation error is uniform, RMS lsb/√12, and Wk has gain <= 1.06.
            assert!(
                (a - b).abs() < 1.06 * lsb / 12f64.sqrt() + 1e-4,
                "seat a_wz {a} vs truth {b}"
            );
            assert!(b > 0.1, "a pass with a_wz {b} is implausibly smooth");
            let (a, b) = (metrics::rms(&wfs[r.clone()]), metrics::rms(&wft[r]));
            assert!(
                (a - b).abs() < 1.06 * lsb / 12f64.sqrt() + 1e-4,
                "floor a_w {a} vs truth {b}"
            );
        }
    }

    #[test]
    fn sensors_read_one_g_at_rest_with_the_drawn_noise() {
        let fd = day(22, &[], 0.1, 0.003);
        let (seat, _) = decoded(&fd.capture);
        // The car stands for the first 8 s: the seat reads gravity plus noise.
        let rest = &seat[100..5000];
        let mean = rest.iter().sum::<f64>() / rest.len() as f64;
        let sd = (rest.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / rest.len() as f64).sqrt();
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((sd / (0.003 * G_MPS2) - 1.0).abs() < 0.1, "sd {sd}");
        let s = &fd.sensors.seat;
        assert!((485.0..=515.0).contains(&s.sensitivity_mv_per_g));
        assert!((s.zero_g_v - 2.5).abs() <= 0.01);
    }
}

mod driving {
    use super::*;

    #[test]
    fn passes_cover_both_directions_and_the_speeds_of_the_field_procedure() {
        let fd = day(23, &[], 40.0, 0.0);
        let mut seen = std::collections::BTreeSet::new();
        for p in &fd.passes {
            let kmh = (p.target_mps * 3.6).round() as i64;
            seen.insert((fd.scenario.places[p.place].id.clone(), p.dir, kmh));
            let lo = if kind_of(&fd, p) == "bump" { 20 } else { 10 };
            assert!((lo..=50).contains(&kmh));
        }
        // Every crossing at every speed of 10..50 km/h in both directions.
        for id in ["C1", "C5", "C8"] {
            for kmh in [10, 20, 30, 40, 50] {
                for dir in [1i8, -1] {
                    assert!(
                        seen.contains(&(id.to_string(), dir, kmh)),
                        "{id} {dir} {kmh}"
                    );
                }
            }
        }
    }
}

mod effects {
    use super::*;

    /// Lag (samples) of the maximum of the cross-correlation of b against a.
    fn xcorr_lag(a: &[f64], b: &[f64], max_lag: usize) -> usize {
        let ma = a.iter().sum::<f64>() / a.len() as f64;
        let mb = b.iter().sum::<f64>() / b.len() as f64;
        (0..max_lag)
            .max_by(|&x, &y| {
                let c = |l: usize| -> f64 {
                    (0..a.len() - l)
                        .map(|i| (a[i] - ma) * (b[i + l] - mb))
                        .sum()
                };
                c(x).total_cmp(&c(y))
            })
            .unwrap()
    }

    #[test]
    fn wheelbase_rear_axle_meets_the_bump_l_over_v_later() {
        let l = 2.65;
        let fd = day(24, &["wheelbase:2.65"], 4.0, 0.0);
        let base = day(24, &[], 4.0, 0.0);
        let r = &fd.response;
        let mut checked = 0;
        for p in fd.passes.iter().filter(|p| kind_of(&fd, p) == "bump") {
            // The rear wheel reaches the bump centre when the front is L further on.
            let xc = fd.scenario.places[p.place].x_m;
            let t_front = fd.traj.time_at_x(p.t_entry_s, xc).unwrap();
            let lag_s = fd
                .traj
                .time_at_x(p.t_entry_s, xc + p.dir as f64 * l)
                .unwrap()
                - t_front;
            assert!(
                (lag_s * p.speed_mps / l - 1.0).abs() < 0.05,
                "lag {lag_s} is about L/v"
            );
            let w = window(p);
            let end = w.end + (lag_s * 1000.0) as usize + 200;
            let front: Vec<f64> = r.tire_front_n[w.start..end].to_vec();
            let rear: Vec<f64> = r.tire_rear_n[w.start..end].to_vec();
            let lag = xcorr_lag(&front, &rear, 1500) as f64 / 1000.0;
            // The two axles carry different shares of the seat: their responses
            // differ a little in shape, so the correlation peak is within 1.5 %.
            assert!(
                (lag / lag_s - 1.0).abs() < 0.015,
                "lag {lag} vs L/v {lag_s}"
            );
            // The floor (seat mounting) shows the second response: the difference
            // from the quarter car peaks while the rear wheel is on the bump.
            let t_rear = ((p.t_entry_s + lag_s) * 1000.0) as usize;
            let diff: Vec<f64> = (w.start - 1000..end)
                .map(|i| r.floor_mps2[i] - base.response.floor_mps2[i])
                .collect();
            let before = energy(&diff[..1000]);
            let at_rear =
                energy(&diff[t_rear - (w.start - 1000)..t_rear - (w.start - 1000) + w.len()]);
            assert!(
                at_rear > 20.0 * before,
                "rear response {at_rear} vs before {before}"
            );
            checked += 1;
        }
        assert!(checked >= 2);
        // Nothing else: GPS and the passes are the same.
        assert_eq!(fd.capture.nmea, base.capture.nmea);
        assert_eq!(fd.passes, base.passes);
    }

    #[test]
    fn without_wheelbase_there_is_no_rear_axle() {
        let fd = day(24, &[], 0.5, 0.0);
        assert!(fd
            .response
            .tire_rear_n
            .iter()
            .all(|&f| f == fd.car.static_rear_n));
    }

    /// Energy of a signal above and below a frequency (FFT of a segment).
    fn band_energy(x: &[f64], f_split_hz: f64) -> (f64, f64) {
        use rustfft::{num_complex::Complex64, FftPlanner};
        // Hann taper: without it the strong body motion leaks into the high band.
        let m = x.len() as f64;
        let mut buf: Vec<Complex64> = x
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                Complex64::new(v * (std::f64::consts::PI * i as f64 / m).sin().powi(2), 0.0)
            })
            .collect();
        FftPlanner::new()
            .plan_fft_forward(buf.len())
            .process(&mut buf);
        let n = buf.len();
        let (mut lo, mut hi) = (0.0, 0.0);
        for (i, c) in buf.iter().enumerate().take(n / 2).skip(1) {
            let f = i as f64 * 1000.0 / n as f64;
            if f < f_split_hz {
                lo += c.norm_sqr();
            } else {
                hi += c.norm_sqr();
            }
        }
        (lo, hi)
    }

    #[test]
    fn tire_envelope_removes_high_frequencies_at_the_grooves_only() {
        let fd = day(25, &["tire_envelope:0.2"], 4.0, 0.0);
        let base = day(25, &[], 4.0, 0.0);
        let mut checked = 0;
        for p in fd
            .passes
            .iter()
            .filter(|p| kind_of(&fd, p) == "crossing" && p.target_mps * 3.6 > 15.0)
        {
            let w = window(p);
            // A moving average over len has its first zero at v/len and passes
            // wavelengths much longer than len (below 0.2 v/len: >= 0.87 of the energy).
            let f0 = p.speed_mps / 0.2;
            let (_, hi_e) = band_energy(&fd.response.floor_mps2[w.clone()], f0);
            let (_, hi_b) = band_energy(&base.response.floor_mps2[w.clone()], f0);
            let (lo_e, _) = band_energy(&fd.response.floor_mps2[w.clone()], 0.2 * f0);
            let (lo_b, _) = band_energy(&base.response.floor_mps2[w], 0.2 * f0);
            assert!(hi_e < 0.1 * hi_b, "HF {hi_e} vs point contact {hi_b}");
            assert!((0.75..1.1).contains(&(lo_e / lo_b)), "LF {lo_e} vs {lo_b}");
            checked += 1;
        }
        assert!(checked >= 3);
        assert_eq!(fd.capture.nmea, base.capture.nmea);
    }

    #[test]
    fn wheel_liftoff_caps_tire_force_at_zero_and_changes_nothing_before_it() {
        let fd = day(26, &["wheel_liftoff"], 4.0, 0.0);
        let base = day(26, &[], 4.0, 0.0);
        let f = &fd.response.tire_front_n;
        assert!(
            f.iter().all(|&v| v >= -1e-9),
            "min tire force {}",
            f.iter().cloned().fold(f64::INFINITY, f64::min)
        );
        let fb = &base.response.tire_front_n;
        // The linear tire first pulls (at any RK4 stage) in the step ending at
        // sample `first`: until then the two cars are the same car.
        let fm = &base.response.tire_front_min_n;
        let first = fm
            .iter()
            .position(|&v| v < 0.0)
            .expect("the linear tire pulls somewhere in 4 minutes");
        assert_eq!(
            &fd.response.seat_mps2[..first],
            &base.response.seat_mps2[..first]
        );
        assert_ne!(
            &fd.response.seat_mps2[first..],
            &base.response.seat_mps2[first..]
        );
        let airborne = f.iter().filter(|&&v| v <= 1e-9).count();
        let pulling = fb.iter().filter(|&&v| v < 0.0).count();
        assert!(airborne > 0 && pulling > 0);
        assert_eq!(fd.capture.nmea, base.capture.nmea);
    }

    /// Peak rebound (positive) suspension speed over peak compression speed.
    fn peak_rebound_over_compression(v: &[f64]) -> f64 {
        let up = v.iter().cloned().fold(0.0f64, f64::max);
        let down = -v.iter().cloned().fold(0.0f64, f64::min);
        up / down
    }

    #[test]
    fn damper_asymmetry_makes_rebound_slower_than_compression() {
        let fd = day(27, &["damper_asymmetry:3"], 4.0, 0.0);
        let base = day(27, &[], 4.0, 0.0);
        let mut checked = 0;
        for p in fd.passes.iter().filter(|p| kind_of(&fd, p) == "bump") {
            // Over a bump the wheel is pushed up (compression) then falls back
            // (rebound); 1.5 c against 0.5 c slows the rebound.
            let a = peak_rebound_over_compression(&fd.response.susp_vel_mps[window(p)]);
            let b = peak_rebound_over_compression(&base.response.susp_vel_mps[window(p)]);
            assert!(a < 0.85 * b, "pass {p:?}: {a} vs symmetric {b}");
            checked += 1;
        }
        assert!(checked >= 2);
        // The mean damping is the same: the body's overall motion stays alike.
        let r = 0..fd.response.floor_mps2.len();
        let (e, eb) = (
            energy(&wk(&fd.response.seat_mps2)[r.clone()]),
            energy(&wk(&base.response.seat_mps2)[r]),
        );
        assert!((e / eb - 1.0).abs() < 0.25, "seat energy {e} vs {eb}");
        assert_eq!(fd.capture.nmea, base.capture.nmea);
    }

    #[test]
    fn gps_latency_shifts_the_stamps_and_nothing_else() {
        let fd = day(28, &["gps_latency:1.2"], 2.0, 0.003);
        let base = day(28, &[], 2.0, 0.003);
        assert_eq!(fd.capture.blocks, base.capture.blocks);
        let shift = 1.2 - synth::config::DEFAULT_GPS_LATENCY_S;
        let a: Vec<_> = fd
            .capture
            .nmea
            .iter()
            .filter(|l| l.sentence.starts_with("$GPRMC"))
            .collect();
        let b: Vec<_> = base
            .capture
            .nmea
            .iter()
            .filter(|l| l.sentence.starts_with("$GPRMC"))
            .collect();
        for (x, y) in a.iter().zip(&b) {
            if x.sentence == y.sentence {
                assert!(
                    (x.t_s.unwrap() - y.t_s.unwrap() - shift).abs() < 0.0011,
                    "{x:?} {y:?}"
                );
            }
        }
        assert!(a.len() >= b.len() - 2 && a.len() > 100);
    }
}

mod gps {
    use super::*;

    fn hms_s(field: &str) -> f64 {
        let h: f64 = field[0..2].parse().unwrap();
        let m: f64 = field[2..4].parse().unwrap();
        let s: f64 = field[4..].parse().unwrap();
        h * 3600.0 + m * 60.0 + s
    }

    #[test]
    fn sentences_parse_with_valid_checksums_and_are_stamped_late() {
        let fd = day(29, &["gps_latency:0.7"], 3.0, 0.003);
        let mut rmc = 0;
        for l in &fd.capture.nmea {
            if l.sentence.starts_with("$GPTXT") {
                continue;
            }
            nmea::parse_str(&l.sentence).unwrap_or_else(|e| panic!("{}: {e:?}", l.sentence));
            if let Some(rest) = l.sentence.strip_prefix("$GPRMC,") {
                let utc = hms_s(rest.split(',').next().unwrap());
                let latency = l.t_s.unwrap() - (utc - fd.clock.utc0_s);
                assert!((latency - 0.7).abs() < 0.0026, "latency {latency}");
                rmc += 1;
            }
        }
        assert!(rmc >= 170, "{rmc}");
    }

    #[test]
    fn position_error_is_metres_and_correlated_in_time() {
        let fd = day(30, &[], 20.0, 0.003);
        let rx = synth::gps::Receiver {
            street: &fd.scenario.street,
            traj: &fd.traj,
            utc0_s: fd.clock.utc0_s,
            t_offset_s: 0.0,
            date_ddmmyy: "140624".into(),
            latency_s: 0.1,
            first_fix_s: fd.clock.first_fix_s,
        };
        let fixes = rx.fixes(&fd.cfg);
        let (m, n) = synth::geo::radii(fd.scenario.street.lat0_deg);
        let errs: Vec<f64> = fixes
            .iter()
            .filter(|f| f.valid)
            .map(|f| {
                let (x, y) = synth::gps::antenna_pose(&fd.traj, f.t_logger_s);
                let (e, nn) = fd.scenario.street.en_offset(x, y);
                let (lat, lon) = fd.scenario.street.latlon(e, nn);
                (
                    (f.lat_deg - lat).to_radians() * m,
                    (f.lon_deg - lon).to_radians() * n * lat.to_radians().cos(),
                )
            })
            .map(|(_, de)| de)
            .collect();
        let sd = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        assert!((0.7..3.0).contains(&sd), "east error sd {sd}");
        let r1 = errs.windows(2).map(|w| w[0] * w[1]).sum::<f64>()
            / errs.iter().map(|e| e * e).sum::<f64>();
        assert!(r1 > 0.9, "lag-1 autocorrelation {r1}");
    }
}

mod files {
    use super::*;
    use crossride::capture::{self, ChannelName, DefectKind};
    use serde_json::Value;
    use std::path::Path;

    fn synth(args: &[&str], out: &Path) {
        let mut all = args.to_vec();
        all.extend(["--out", out.to_str().unwrap()]);
        super::common::synth(all);
    }

    fn truth(path: &Path) -> Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    #[test]
    fn capture_reads_back_in_both_formats_with_the_sensor_constants() {
        let dir = tempfile::tempdir().unwrap();
        synth(
            &[
                "--seed",
                "31",
                "--minutes",
                "3",
                "--sensor-noise-g",
                "0",
                "--name",
                "d",
            ],
            dir.path(),
        );
        let t = truth(&dir.path().join("d.truth.json"));
        let m = capture::read(dir.path().join("d.mcap").to_str().unwrap()).unwrap();
        let c = capture::read(dir.path().join("d").to_str().unwrap()).unwrap();
        for cap in [&m, &c] {
            for (name, s) in [
                ("seat", cap.seat.as_ref().unwrap()),
                ("floor", cap.floor.as_ref().unwrap()),
            ] {
                let ts = &t["sensors"][name];
                assert_eq!(
                    s.sensitivity_mv_per_g,
                    ts["sensitivity_mv_per_g"].as_f64().unwrap()
                );
                assert_eq!(s.zero_g_v, ts["zero_g_v"].as_f64().unwrap());
                assert_eq!(s.range_g, 4.0);
            }
            assert!(cap.defects.is_empty(), "{:?}", cap.defects);
            assert_eq!(cap.samples(), 180_000);
            assert_eq!(
                cap.meta.logger_start_utc,
                t["clock"]["logger_start_utc_header"].as_str().unwrap()
            );
        }
        let (sm, sc) = (
            m.channel_mps2(ChannelName::Seat),
            c.channel_mps2(ChannelName::Seat),
        );
        assert_eq!(sm, sc);
        let sent = |x: &capture::Capture| {
            x.nmea
                .iter()
                .map(|l| (l.t_s, l.sentence.clone()))
                .collect::<Vec<_>>()
        };
        assert_eq!(sent(&m), sent(&c));
        // The same field day in memory: its truth signals against the decoded file.
        let mut cfg = Config::new(31);
        cfg.minutes = 3.0;
        cfg.sensor_noise_g = 0.0;
        let fd = generate(&cfg, false);
        let w_dec = wk(&sm.iter().map(|a| a - G_MPS2).collect::<Vec<_>>());
        let w_true = wk(&fd.response.seat_mps2);
        let lsb = 8.0 / 65535.0 * G_MPS2;
        let passes = t["passes"].as_array().unwrap();
        assert_eq!(passes.len(), fd.passes.len());
        for p in passes {
            let a = (p["t_entry_s"].as_f64().unwrap() * 1000.0).round() as usize;
            let b = (p["t_exit_s"].as_f64().unwrap() * 1000.0).round() as usize;
            let (x, y) = (metrics::rms(&w_dec[a..b]), metrics::rms(&w_true[a..b]));
            assert!(
                (x - y).abs() < 1.06 * lsb / 12f64.sqrt() + 1e-4,
                "a_wz {x} vs truth {y}"
            );
        }
    }

    #[test]
    fn same_seed_gives_the_same_bytes_and_another_seed_does_not() {
        let (a, b, c) = (
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
        );
        let args = [
            "--seed",
            "32",
            "--minutes",
            "1",
            "--effect",
            "wheelbase:2.6",
            "--damaged",
            "0.05",
        ];
        synth(&args, a.path());
        synth(&args, b.path());
        synth(
            &[
                "--seed",
                "33",
                "--minutes",
                "1",
                "--effect",
                "wheelbase:2.6",
                "--damaged",
                "0.05",
            ],
            c.path(),
        );
        for f in [
            "fieldday.mcap",
            "fieldday.accel.csv",
            "fieldday.gps.nmea",
            "fieldday.catalog.geojson",
            "fieldday.truth.json",
        ] {
            let x = std::fs::read(a.path().join(f)).unwrap();
            assert_eq!(x, std::fs::read(b.path().join(f)).unwrap(), "{f}");
            assert_ne!(x, std::fs::read(c.path().join(f)).unwrap(), "{f}");
        }
    }

    #[test]
    fn dropouts_outages_damage_and_power_cut_show_up_as_defects() {
        let dir = tempfile::tempdir().unwrap();
        let args = [
            "--seed",
            "34",
            "--minutes",
            "2",
            "--dropout",
            "30.5:0.25",
            "--gps-outage",
            "60:10",
            "--damaged",
            "0.1",
            "--power-cut",
            "70",
        ];
        synth(&args, dir.path());
        let t = truth(&dir.path().join("fieldday.truth.json"));
        let c = capture::read(dir.path().join("fieldday").to_str().unwrap()).unwrap();
        let drop: Vec<_> = c
            .defects
            .iter()
            .filter_map(|d| match d.kind {
                DefectKind::Dropout {
                    missing, from_s, ..
                } => Some((missing, from_s)),
                _ => None,
            })
            .collect();
        assert_eq!(drop, vec![(250, 30.499)]);
        let bad = c
            .nmea
            .iter()
            .filter(|l| !capture::info::checksum_ok(&l.sentence))
            .count();
        let share = bad as f64 / c.nmea.len() as f64;
        assert!(
            (0.05..0.2).contains(&share),
            "{bad} damaged of {}",
            c.nmea.len()
        );
        let void = c
            .nmea
            .iter()
            .filter(|l| l.sentence.starts_with("$GPRMC") && l.sentence.contains(",V,"))
            .count();
        assert!(void >= 12, "{void}: the outage and the start-up");
        let m = capture::read(dir.path().join("fieldday.mcap").to_str().unwrap()).unwrap();
        assert!(m.truncated);
        let pc = &t["logger"]["power_cut"];
        let f = |k: &str| pc[k].as_f64().unwrap();
        let cut_s = f("requested_s");
        // The writer's truth is a real power cut: nothing logged at or after T
        // survives, and only the chunk in memory at T is lost: the first lost
        // /accel block follows the last complete chunk's end within one block.
        assert!(f("last_complete_chunk_end_s") < cut_s);
        assert!(f("last_sample_readable_s") < cut_s, "{pc}");
        assert!(f("first_lost_accel_s") <= cut_s, "{pc}");
        let gap_s = f("first_lost_accel_s") - f("last_complete_chunk_end_s");
        assert!((0.0..0.1 + 1e-6).contains(&gap_s), "{pc}");
        assert!(pc["complete_chunks"].as_u64().unwrap() >= 1, "{pc}");
        let len = std::fs::metadata(dir.path().join("fieldday.mcap"))
            .unwrap()
            .len();
        assert_eq!(len, pc["mcap_bytes_kept"].as_u64().unwrap());
        // The reader recovers exactly the samples of the chunks kept whole.
        let samples: usize = m.blocks.iter().map(|b| b.seat_v.len()).sum();
        assert_eq!(samples as u64, pc["samples_kept"].as_u64().unwrap());
        let b = m.blocks.last().unwrap();
        let last = b.t0_s + (b.seat_v.len() - 1) as f64 / m.meta.sample_rate_hz;
        assert!(
            (last - f("last_sample_readable_s")).abs() < 1e-6,
            "{last} {pc}"
        );
    }

    #[test]
    fn late_start_stop_and_u_turn_give_partial_and_stopped_passes() {
        let dir = tempfile::tempdir().unwrap();
        let run = |extra: &[&str]| -> Value {
            let mut args = vec!["--seed", "35", "--minutes", "3", "--format", "csv"];
            args.extend_from_slice(extra);
            synth(&args, dir.path());
            truth(&dir.path().join("fieldday.truth.json"))
        };
        let base = run(&[]);
        let c1 = base["passes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["place_id"] == "C1")
            .unwrap()
            .clone();
        let (t_in, t_out) = (
            c1["t_entry_s"].as_f64().unwrap(),
            c1["t_exit_s"].as_f64().unwrap(),
        );
        // Logging starts while the front wheel is inside C1's window.
        let late = (t_in + t_out) / 2.0;
        let t = run(&["--late-start", &format!("{late:.3}")]);
        let part = &t["partial_passes"][0];
        assert_eq!(part["place_id"], "C1");
        assert_eq!(part["reason"], "logging_started_inside");
        assert!(
            (part["t_exit_s"].as_f64().unwrap() - (t_out - (late * 1000.0).round() / 1000.0)).abs()
                < 1e-6
        );
        assert!(t["passes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["t_entry_s"].as_f64().unwrap() >= 0.0));
        // A stop on C2: the pass is there, slow and marked.
        let t = run(&["--stop-on", "C2"]);
        let c2 = t["passes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["place_id"] == "C2")
            .unwrap();
        assert_eq!(c2["stopped_inside"], true);
        let dur = c2["t_exit_s"].as_f64().unwrap() - c2["t_entry_s"].as_f64().unwrap();
        assert!(
            dur > 5.0 && c2["speed_min_kmh"].as_f64().unwrap() == 0.0,
            "{c2}"
        );
        // A U-turn in C3: two partial passes, in and back out the same end.
        let t = run(&["--uturn-in", "C3"]);
        let parts: Vec<_> = t["partial_passes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["place_id"] == "C3")
            .collect();
        assert_eq!(parts.len(), 2, "{parts:?}");
        assert!(parts.iter().all(|p| p["reason"] == "u_turn_inside"));
        assert!(parts[0]["t_exit_s"].is_null() && parts[1]["t_entry_s"].is_null());
    }

    #[test]
    fn fixtures_regenerate_byte_for_byte() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
        let recipe = std::fs::read_to_string(root.join("recipe.txt")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mut files = 0;
        for line in recipe
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
        {
            let args: Vec<&str> = line.split_whitespace().collect();
            synth(&args, dir.path());
        }
        let names = |d: &Path| -> std::collections::BTreeSet<String> {
            std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| !["README.md", "recipe.txt", "regenerate.sh"].contains(&n.as_str()))
                .collect()
        };
        assert_eq!(
            names(&root),
            names(dir.path()),
            "committed fixtures and the recipe's output differ as sets"
        );
        for entry in std::fs::read_dir(dir.path()).unwrap() {
            let p = entry.unwrap().path();
            let name = p.file_name().unwrap();
            let committed = std::fs::read(root.join(name))
                .unwrap_or_else(|_| panic!("{name:?} is not committed"));
            assert!(
                committed == std::fs::read(&p).unwrap(),
                "{name:?} differs from its recipe"
            );
            files += 1;
        }
        assert!(files >= 6);
    }
}
