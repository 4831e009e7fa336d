//! k per crossing against the truth: for each seed `crossride-synth` makes
//! a 35-minute field day (optionally with a car of other masses), the
//! calibration runs on it without knowing, and each crossing's k (the
//! surface's), its a_wz match and its severity are compared with the
//! day's truth file (read only here, never by the library).
//!
//! ```text
//! k-accuracy [--first-seed S] [--seeds N] [--minutes M] [--masses MSE:M1:M2 [--masses-unrecorded]]
//! ```
//!
//! Prints one CSV row per crossing, then a summary per method: mean and
//! median error, how many within ±0.15, the largest, how many intervals
//! hold the truth and how many severities are right. On stderr, per day,
//! the fitted mass ratios against the truth's (the scale is the quarter
//! body, so a mass is judged as its ratio to it).
use crossride::calibrate::calibration::{calibrate, CaptureData};
use crossride::calibrate::record::CalibrateConfig;
use crossride::places::{analyze, Catalog, PassConfig};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

/// Per crossing: seed, id, true severity, truth, surface k and interval,
/// method, a_wz match, estimated severity.
type Row = (u64, String, String, f64, f64, [f64; 2], String, f64, String);

fn day(
    seed: u64,
    minutes: f64,
    masses: Option<&str>,
    unrecorded: bool,
    dir: &std::path::Path,
) -> Vec<Row> {
    let (seed_s, minutes_s) = (seed.to_string(), minutes.to_string());
    let mut synth = vec!["--seed", &seed_s, "--minutes", &minutes_s];
    synth.extend(["--format", "mcap", "--name", "d", "--out"]);
    synth.push(dir.to_str().expect("a UTF-8 temporary folder"));
    if let Some(m) = masses {
        synth.extend(["--masses", m]);
        if unrecorded {
            synth.push("--masses-unrecorded");
        }
    }
    crossride_synth::cli::run(synth).expect("crossride-synth");
    let cap = crossride::capture::read(&dir.join("d.mcap").display().to_string()).expect("read");
    let cat = Catalog::read(&dir.join("d.catalog.geojson").display().to_string()).expect("catalog");
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    let data = [CaptureData {
        capture: &cap,
        passes: &passes,
        latency: summary.latency_fit.as_ref(),
    }];
    let cal = calibrate(&data, &cat, &CalibrateConfig::default()).expect("calibrate");
    let text = std::fs::read_to_string(dir.join("d.truth.json")).expect("truth");
    let truth: serde_json::Value = serde_json::from_str(&text).expect("truth JSON");
    let car = &truth["vehicle"];
    let fitted = |n: &str| cal.vehicle[n].value / cal.vehicle["M1"].value;
    let true_of =
        |n: &str| car[n].as_f64().unwrap_or(f64::NAN) / car["m1_kg"].as_f64().unwrap_or(f64::NAN);
    for (name, key) in [("M2", "m2_kg"), ("Mse", "mse_kg")] {
        let (f, t) = (fitted(name), true_of(key));
        let said = if cal.fit.identifiable.iter().any(|n| n == name) {
            "identifiable"
        } else if cal.vehicle[name].free {
            "fitted, not identifiable"
        } else {
            "held"
        };
        let ci = cal.vehicle[name].ci95;
        eprintln!(
            "seed {seed}: {name}/M1 {f:.4} (truth {t:.4}, {:+.1} %; interval ±{:.1} %), {said}",
            100.0 * (f / t - 1.0),
            50.0 * (ci[1] / ci[0]).ln()
        );
    }
    let mut rows = Vec::new();
    for p in truth["places"].as_array().into_iter().flatten() {
        if p["kind"] != "crossing" {
            continue;
        }
        let id = p["id"].as_str().unwrap_or_default().to_string();
        let Some(f) = cal.crossings.get(&id) else {
            continue;
        };
        let (k_awz, _) = f.model_k();
        rows.push((
            seed,
            id,
            p["severity_true"].as_str().unwrap_or("?").to_string(),
            p["k"].as_f64().unwrap_or(f64::NAN),
            f.k,
            f.ci95,
            format!("{:?}", f.k_method).to_lowercase(),
            k_awz,
            f.severity.as_str().to_string(),
        ));
    }
    rows
}

fn summary(name: &str, errs: &[f64], held: Option<usize>, right: Option<usize>) {
    let n = errs.len();
    let mut s = errs.to_vec();
    s.sort_by(f64::total_cmp);
    let mean = s.iter().sum::<f64>() / n.max(1) as f64;
    let median = s.get(n / 2).copied().unwrap_or(f64::NAN);
    let within = s.iter().filter(|e| e.abs() <= 0.15).count();
    let worst = s.iter().map(|e| e.abs()).fold(0.0, f64::max);
    print!("{name}: {n} crossings, mean error {mean:+.3}, median {median:+.3}, within ±0.15 {within}/{n}, largest {worst:.3}");
    if let Some(h) = held {
        print!(", interval holds the truth {h}/{n}");
    }
    match right {
        Some(r) => println!(", severity right {r}/{n}"),
        None => println!(),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let first: u64 = arg(&args, "--first-seed").map_or(3001, |s| s.parse().expect("--first-seed"));
    let seeds: u64 = arg(&args, "--seeds").map_or(16, |s| s.parse().expect("--seeds"));
    let minutes: f64 = arg(&args, "--minutes").map_or(35.0, |s| s.parse().expect("--minutes"));
    let masses = arg(&args, "--masses");
    let unrecorded = args.iter().any(|a| a == "--masses-unrecorded");
    let tmp = std::env::temp_dir().join(format!("k-accuracy-{}", std::process::id()));
    println!("seed,id,severity,k_true,k,ci_lo,ci_hi,k_method,k_awz,severity_estimated");
    let mut all = Vec::new();
    for seed in first..first + seeds {
        let dir = tmp.join(seed.to_string());
        std::fs::create_dir_all(&dir).expect("temporary folder");
        let rows = day(seed, minutes, masses.as_deref(), unrecorded, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        for r in &rows {
            println!(
                "{},{},{},{},{:.4},{:.4},{:.4},{},{:.4},{}",
                r.0, r.1, r.2, r.3, r.4, r.5[0], r.5[1], r.6, r.7, r.8
            );
        }
        all.extend(rows);
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let right = all.iter().filter(|r| r.2 == r.8).count();
    let held = all
        .iter()
        .filter(|r| r.5[0] <= r.3 && r.3 <= r.5[1])
        .count();
    let e_k: Vec<f64> = all.iter().map(|r| r.4 - r.3).collect();
    let e_awz: Vec<f64> = all.iter().map(|r| r.7 - r.3).collect();
    summary("k (the surface's)", &e_k, Some(held), Some(right));
    summary("k_awz (the a_wz match)", &e_awz, None, None);
}
