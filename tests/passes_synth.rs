//! Accuracy of `passes` on synthesized field days against their truth
//! (`crossride-synth`, fixtures in `fixtures/`). Tests read the truth; the
//! library never does.

mod common;
use crossride::capture::{self, Capture};
use crossride::comfort::{metrics, Sos, Weighting};
use crossride::places::{analyze, CaptureSummary, Catalog, PassConfig, PassFlag, PassRecord};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    common::root().join("fixtures")
}

struct Day {
    cap: Capture,
    truth: Value,
    passes: Vec<PassRecord>,
    summary: CaptureSummary,
}

fn run(capture: &Path, stem: &Path) -> Day {
    let cat = Catalog::read(&format!("{}.catalog.geojson", stem.display())).unwrap();
    let cap = capture::read(capture.to_str().unwrap()).unwrap();
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}.truth.json", stem.display())).unwrap(),
    )
    .unwrap();
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    Day {
        cap,
        truth,
        passes,
        summary,
    }
}

fn synth(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let mut all = vec![
        "--format",
        "mcap",
        "--out",
        dir.to_str().unwrap(),
        "--name",
        name,
    ];
    all.extend_from_slice(args);
    common::synth(all);
    dir.join(name)
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}

/// Pair each true pass with the reported pass of the same place whose
/// window (or GPS window) starts nearest, within 10 s (a pass in a GPS
/// outage can be seconds off, and is then rejected).
type Pairs<'a> = (Vec<(&'a Value, &'a PassRecord)>, Vec<&'a Value>, usize);

fn pair(day: &Day) -> Pairs<'_> {
    let truth = day.truth["passes"].as_array().unwrap();
    let mut used = vec![false; day.passes.len()];
    let (mut pairs, mut missed) = (Vec::new(), Vec::new());
    for t in truth {
        let te = f(t, "t_entry_s");
        let best = day
            .passes
            .iter()
            .enumerate()
            .filter(|(i, p)| !used[*i] && p.place_id == t["place_id"].as_str().unwrap())
            .map(|(i, p)| {
                (
                    i,
                    (p.t_start_s.or(p.t_start_gps_s).unwrap_or(f64::INFINITY) - te).abs(),
                )
            })
            .filter(|x| x.1 < 10.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, _)) => {
                used[i] = true;
                pairs.push((t, &day.passes[i]));
            }
            None => missed.push(t),
        }
    }
    for (i, u) in used.iter().enumerate() {
        if !u {
            let p = &day.passes[i];
            eprintln!(
                "unpaired: {} {:?} {:?} {:?} {:?} {:?}",
                p.place_id, p.direction, p.t_start_s, p.t_start_gps_s, p.status, p.reason
            );
        }
    }
    for t in &missed {
        eprintln!(
            "missed: {} {} {}",
            t["place_id"], t["direction"], t["t_entry_s"]
        );
    }
    let false_passes = used.iter().filter(|u| !**u).count();
    (pairs, missed, false_passes)
}

fn quantile(mut x: Vec<f64>, q: f64) -> f64 {
    x.sort_by(f64::total_cmp);
    x[((x.len() - 1) as f64 * q).round() as usize]
}

/// a_wz of the seat over a logger-time window: Wk over the whole block,
/// r.m.s. over the window (the comfort module's own recipe).
fn awz_over(cap: &Capture, t0: f64, t1: f64) -> f64 {
    let rate = cap.meta.sample_rate_hz;
    let seat = cap.seat.as_ref().unwrap();
    let b = cap
        .blocks
        .iter()
        .find(|b| b.t0_s <= t0 && b.t0_s + b.seat_v.len() as f64 / rate >= t1)
        .unwrap();
    let a: Vec<f64> = b.seat_v.iter().map(|&v| seat.to_mps2(v)).collect();
    let w = Sos::design(&Weighting::wk(), rate).sosfilt_settled(&a);
    let (i0, i1) = (
        ((t0 - b.t0_s) * rate).round() as usize,
        ((t1 - b.t0_s) * rate).round() as usize,
    );
    metrics::rms(&w[i0..i1])
}

#[test]
fn fixture_field_day_every_pass_found_and_placed() {
    // DAY=STEM runs the same checks on another synthesized day (an MCAP and
    // its truth and catalogue beside it).
    let stem = std::env::var("DAY").map_or(fixtures().join("fieldday"), PathBuf::from);
    let day = run(&stem.with_extension("mcap"), &stem);
    let (pairs, missed, false_passes) = pair(&day);
    assert!(missed.is_empty(), "missed {missed:?}");
    assert_eq!(false_passes, 0, "false passes");
    let truth_n = day.truth["passes"].as_array().unwrap().len();
    assert_eq!(pairs.len(), truth_n);
    let (mut err, mut gps, mut gps_model, mut spd, mut awz) =
        (vec![], vec![], vec![], vec![], vec![]);
    let lat = day.summary.gps_latency_s.value.unwrap();
    let (mut speed_sure, mut awz_sure) = (0, 0);
    for (t, p) in &pairs {
        assert_eq!(p.status, "ok", "{p:?}");
        let (te, tx) = (f(t, "t_entry_s"), f(t, "t_exit_s"));
        let v = f(t, "speed_kmh") / 3.6;
        let tg = p.t_start_gps_s.unwrap();
        gps.push(((tg - te) * v).abs());
        gps_model.push(((tg - lat - te) * v).abs());
        if p.flags.contains(&PassFlag::WeakAlignment) {
            continue;
        }
        err.push(((p.t_start_s.unwrap() - te) * v).abs());
        let se = (p.speed_kmh.unwrap() / f(t, "speed_kmh") - 1.0).abs();
        let ae = (p.awz_seat_mps2.unwrap() / awz_over(&day.cap, te, tx) - 1.0).abs();
        spd.push(se);
        awz.push(ae);
        // The reported uncertainties describe the errors (|error| within
        // 5σ), and a pass not flagged meets the 1 %.
        let (ss, sa) = (
            p.speed_sd_pct.unwrap() / 100.0,
            p.awz_sd_pct.unwrap() / 100.0,
        );
        let line = format!(
            "{} {} {:.1} km/h: speed {:+.2} % (sd {:.2} %), a_wz {:+.2} % (sd {:.2} %), start {:+.3} m {:?}",
            p.place_id, t["direction"], f(t, "speed_kmh"), 100.0 * se, 100.0 * ss, 100.0 * ae,
            100.0 * sa, (p.t_start_s.unwrap() - te) * v, p.flags
        );
        if se > 0.01 || ae > 0.01 {
            eprintln!("beyond 1 %: {line}");
        }
        assert!(se <= 5.0 * ss && ae <= 5.0 * sa, "{line}");
        if !p.flags.contains(&PassFlag::SpeedUncertain) {
            assert!(se <= 0.01, "{line}");
            speed_sure += 1;
        }
        if !p.flags.contains(&PassFlag::AwzUncertain) {
            assert!(ae <= 0.01, "{line}");
            awz_sure += 1;
        }
    }
    eprintln!(
        "speed within 1 % asserted on {speed_sure} passes not flagged speed_uncertain, a_wz on {awz_sure} not flagged awz_uncertain; noise {:?}",
        day.summary.speed_noise
    );
    let within =
        |x: &[f64], lim: f64| x.iter().filter(|e| **e <= lim).count() as f64 / x.len() as f64;
    eprintln!(
        "{} passes, {} aligned. window start error: aligned median {:.3} m, p90 {:.3} m, {:.0} % within 0.2 m; \
         GPS alone median {:.2} m (latency removed: {:.2} m). speed error median {:.2} %, {:.0} % within 1 %. \
         a_wz vs true window median {:.2} %, {:.0} % within 1 %. latency {:.3} s {:?}",
        pairs.len(), err.len(), quantile(err.clone(), 0.5), quantile(err.clone(), 0.9), 100.0 * within(&err, 0.2),
        quantile(gps.clone(), 0.5), quantile(gps_model.clone(), 0.5),
        100.0 * quantile(spd.clone(), 0.5), 100.0 * within(&spd, 0.01),
        100.0 * quantile(awz.clone(), 0.5), 100.0 * within(&awz, 0.01), lat, day.summary.gps_latency_s.ci95
    );
    assert!(
        err.len() as f64 >= 0.9 * pairs.len() as f64,
        "most passes align"
    );
    assert!(quantile(err.clone(), 0.5) < 0.05);
    assert!(within(&err, 0.2) >= 0.9, "window starts within 0.2 m");
    assert!(
        quantile(gps, 0.5) > 0.5,
        "GPS alone is metres off: the test can tell"
    );
    assert!(quantile(spd.clone(), 0.5) < 0.005 && within(&spd, 0.01) >= 0.75);
    assert!(quantile(awz.clone(), 0.5) < 0.01 && within(&awz, 0.01) >= 0.6);
}

#[test]
fn latency_is_recovered_over_0_to_2_s() {
    // Six 20-minute days, each its own seed (its own GPS error, driver and
    // roads): the two ends of the range and four latencies drawn uniformly
    // in 0–2 s.
    let mut draw = crossride::rng::Stream::new(2026, 1);
    let mut lats = vec![0.0, 2.0];
    lats.extend((0..4).map(|_| (draw.uniform_in(0.0, 2.0) * 1000.0).round() / 1000.0));
    let dir = tempfile::tempdir().unwrap();
    let mut worst: f64 = 0.0;
    for (i, lat) in lats.iter().enumerate() {
        let eff = format!("gps_latency:{lat}");
        let seed = (7 + i).to_string();
        let stem = synth(
            dir.path(),
            &format!("lat{i}"),
            &["--seed", &seed, "--minutes", "20", "--effect", &eff],
        );
        let day = run(&stem.with_extension("mcap"), &stem);
        let truth = day.truth["gps"]["latency_s"].as_f64().unwrap();
        let est = day.summary.gps_latency_s.value.unwrap();
        let [lo, hi] = day.summary.gps_latency_s.ci95.unwrap();
        eprintln!(
            "seed {seed}: latency true {truth} s: estimated {est:.4} s, 95 % CI [{lo:.3}, {hi:.3}]"
        );
        worst = worst.max((est - truth).abs());
        assert!((est - truth).abs() < 0.05, "latency {est} vs {truth}");
        assert!(lo < est && est < hi && hi - lo < 0.1);
        std::fs::remove_file(stem.with_extension("mcap")).ok();
    }
    eprintln!("largest latency error {worst:.4} s");
}

#[test]
fn outage_dropout_and_early_window_end_rejected_or_correct() {
    let dir = tempfile::tempdir().unwrap();
    // Outage over the second traverse's crossings, dropouts inside windows.
    let stem = synth(
        dir.path(),
        "defects",
        &[
            "--seed",
            "11",
            "--minutes",
            "12",
            "--gps-outage",
            "250:40",
            "--dropout",
            "120:0.5",
            "--dropout",
            "300:2",
        ],
    );
    let day = run(&stem.with_extension("mcap"), &stem);
    let (pairs, _missed, false_passes) = pair(&day);
    assert_eq!(false_passes, 0);
    let mut rejected = 0;
    for (t, p) in &pairs {
        if p.status == "rejected" {
            assert!(p.reason.is_some(), "{p:?}");
            rejected += 1;
            continue;
        }
        let v = f(t, "speed_kmh") / 3.6;
        let e = (p.t_start_s.unwrap() - f(t, "t_entry_s")) * v;
        if !p.flags.contains(&PassFlag::WeakAlignment) {
            assert!(e.abs() < 1.6, "{e} m: {p:?}");
        }
    }
    // Every reported pass has a status; rejected ones a reason.
    for p in &day.passes {
        assert!(p.status == "ok" || p.reason.is_some());
    }
    eprintln!("{} passes, {} rejected", day.passes.len(), rejected);
}

#[test]
fn window_starting_before_logging_is_rejected_with_reason() {
    let mut day = run(
        &fixtures().join("fieldday-4min"),
        &fixtures().join("fieldday-4min"),
    );
    let first = day.truth["passes"][0].clone();
    let te = f(&first, "t_entry_s");
    // Logging starts 1 s into the first window: drop the samples before.
    let rate = day.cap.meta.sample_rate_hz;
    let b = &mut day.cap.blocks[0];
    let cut = ((te + 1.0 - b.t0_s) * rate) as usize;
    b.seat_v.drain(..cut);
    b.floor_v.drain(..cut);
    b.t0_s += cut as f64 / rate;
    b.t0_text = format!("{:.3}", b.t0_s);
    let cat = Catalog::read(
        fixtures()
            .join("fieldday-4min.catalog.geojson")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let (passes, _) = analyze(&day.cap, &cat, &PassConfig::default());
    day.passes = passes;
    let (pairs, missed, false_passes) = pair(&day);
    assert!(missed.is_empty() && false_passes == 0);
    let (_, p) = pairs[0];
    assert_eq!(p.status, "rejected", "{p:?}");
    assert_eq!(p.reason.map(|r| r.as_str()), Some("window_outside_record"));
    // The rest are measured.
    assert!(pairs[1..].iter().all(|(_, p)| p.status == "ok"));
}

#[test]
fn enveloping_tire_crossings_are_still_aligned() {
    // A tire that averages the road over 0.10–0.35 m turns each groove's
    // steps into ramps; the point contact's groove detector then fails on
    // most crossings. With the enveloped detectors most are aligned again,
    // and the ones that are must be where the truth puts them.
    let dir = tempfile::tempdir().unwrap();
    // (seed, contact length, least share of crossing passes aligned, the
    // 90 % quantile of their start error in m): a long footprint leaves
    // ramps too shallow for some grooves, and a few of its alignments are
    // off by a groove's ramp (docs/passes.md).
    for (seed, len, share, q90_m) in [(61, 0.16, 0.5, 0.3), (62, 0.31, 0.25, 0.6)] {
        let eff = format!("tire_envelope:{len}");
        let stem = synth(
            dir.path(),
            &format!("env{seed}"),
            &[
                "--seed",
                &seed.to_string(),
                "--minutes",
                "15",
                "--effect",
                &eff,
            ],
        );
        let day = run(&stem.with_extension("mcap"), &stem);
        let (pairs, missed, _) = pair(&day);
        assert!(
            missed.is_empty(),
            "seed {seed}: {} passes missed",
            missed.len()
        );
        let crossings: Vec<_> = pairs
            .iter()
            .filter(|(t, p)| t["kind"] == "crossing" && p.status == "ok")
            .collect();
        let aligned: Vec<f64> = crossings
            .iter()
            .filter(|(_, p)| {
                !p.flags.contains(&PassFlag::WeakAlignment) && !p.flags.contains(&PassFlag::Clipped)
            })
            .map(|(t, p)| {
                let v = f(t, "speed_kmh") / 3.6;
                (p.t_start_s.unwrap() - f(t, "t_entry_s")).abs() * v
            })
            .collect();
        eprintln!(
            "seed {seed}, contact {len} m: {} of {} crossing passes aligned, start error median {:.3} m, 90 % {:.3} m",
            aligned.len(),
            crossings.len(),
            quantile(aligned.clone(), 0.5),
            quantile(aligned.clone(), 0.9)
        );
        assert!(
            aligned.len() as f64 >= share * crossings.len() as f64,
            "seed {seed}"
        );
        assert!(
            quantile(aligned.clone(), 0.5) < 0.15,
            "seed {seed}: {aligned:?}"
        );
        assert!(
            quantile(aligned.clone(), 0.9) < q90_m,
            "seed {seed}: {aligned:?}"
        );
        std::fs::remove_file(stem.with_extension("mcap")).ok();
    }
}
