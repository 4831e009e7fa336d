//! The confusion matrix of `diagnose` over hidden effects: for each cause
//! (and the null case) and each seed, `crossride-synth` makes a field day
//! with the effect hidden at a parameter drawn across the issue's range,
//! `diagnose` runs on it without knowing, and the answer is compared with
//! the truth (only here, never in the library).
//!
//! ```text
//! diagnose-matrix [--seeds N] [--minutes M] [--first-seed S] [--classes none,wheelbase,...]
//! ```
use crossride::calibrate::calibration::CaptureData;
use crossride::diagnose::{diagnose, DiagnoseConfig, CAUSES};
use crossride::places::{analyze, Catalog, PassConfig};
use crossride::rng::Stream;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

/// The effect argument and its true parameter for class `c` (0 = none).
fn effect(c: usize, rng: &mut Stream) -> (Option<String>, Option<f64>) {
    match c {
        1 => {
            let l = rng.uniform_in(2.3, 3.0);
            (Some(format!("wheelbase:{l:.3}")), Some(l))
        }
        2 => {
            let l = rng.uniform_in(0.10, 0.35);
            (Some(format!("tire_envelope:{l:.3}")), Some(l))
        }
        3 => {
            let s = rng.uniform_in(0.2, 2.0);
            (Some(format!("gps_latency:{s:.3}")), Some(s))
        }
        4 => {
            let r = rng.uniform_in(1.5, 4.0);
            (Some(format!("damper_asymmetry:{r:.3}")), Some(r))
        }
        5 => (Some("wheel_liftoff".into()), None),
        6 => {
            // the truth is read from the day's truth file once the answer
            // says which crossing it names
            let h = rng.uniform_in(0.02, 0.06);
            (Some(format!("level_step:{h:.3}")), None)
        }
        _ => (None, None),
    }
}

/// The truth file of the day in `dir`.
fn truth_of(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("d.truth.json")).expect("read the truth file");
    serde_json::from_str(&text).expect("a JSON truth file")
}

/// The true level of crossing `id`'s panel at its low-x edge (met first
/// along the road bearing) when `start`, else at its high-x edge, m.
fn step_at(dir: &std::path::Path, id: &str, start: bool) -> f64 {
    let truth = truth_of(dir);
    let k = if start {
        "height_lo_x_m"
    } else {
        "height_hi_x_m"
    };
    truth["places"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|p| p["id"] == id)
        .and_then(|p| p["panel"][k].as_f64())
        .unwrap_or(0.0)
}

/// The largest panel step of the day in `dir` (signed, m), from its truth
/// file.
fn largest_step(dir: &std::path::Path) -> f64 {
    let truth = truth_of(dir);
    let mut best = 0.0f64;
    for p in truth["places"].as_array().into_iter().flatten() {
        for k in ["height_lo_x_m", "height_hi_x_m"] {
            if let Some(h) = p["panel"][k].as_f64() {
                if h.abs() > best.abs() {
                    best = h;
                }
            }
        }
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = arg(&args, "--seeds")
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let minutes: f64 = arg(&args, "--minutes")
        .and_then(|s| s.parse().ok())
        .unwrap_or(15.0);
    let first: u64 = arg(&args, "--first-seed")
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let dir = std::env::temp_dir().join(format!("diagnose-matrix-{}", std::process::id()));
    let classes: Vec<&str> = std::iter::once("none").chain(CAUSES).collect();
    let mut matrix = vec![vec![0usize; classes.len() + 1]; classes.len()];
    let mut covered = vec![(0usize, 0usize); classes.len()];
    println!("class,seed,truth_param,answer,value,ci_lo,ci_hi,seconds");
    let only: Option<Vec<String>> =
        arg(&args, "--classes").map(|s| s.split(',').map(str::to_string).collect());
    for (c, class) in classes.iter().enumerate() {
        if only.as_ref().is_some_and(|o| !o.iter().any(|x| x == class)) {
            continue;
        }
        for k in 0..seeds {
            let seed = first + 1000 * c as u64 + k;
            let mut rng = Stream::new(seed, 77);
            let (eff, truth) = effect(c, &mut rng);
            let out = dir.join(format!("{class}-{seed}"));
            let (seed_s, minutes_s) = (seed.to_string(), minutes.to_string());
            let mut synth_args = vec!["--seed", &seed_s, "--minutes", &minutes_s];
            synth_args.extend(["--format", "mcap", "--name", "d", "--out"]);
            synth_args.push(out.to_str().expect("a UTF-8 temporary folder"));
            if let Some(e) = &eff {
                synth_args.extend(["--effect", e]);
            }
            if let Err(e) = crossride_synth::cli::run(synth_args) {
                panic!("crossride-synth: {e}");
            }
            let t0 = std::time::Instant::now();
            let cap = crossride::capture::read(&out.join("d.mcap").display().to_string())
                .expect("read capture");
            let cat = Catalog::read(&out.join("d.catalog.geojson").display().to_string())
                .expect("read catalogue");
            let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
            let data = [CaptureData {
                capture: &cap,
                passes: &passes,
                latency: summary.latency_fit.as_ref(),
            }];
            let answer = match diagnose(&data, &cat, None, &DiagnoseConfig::default()) {
                Ok(d) => d,
                Err(e) => {
                    println!("{class},{seed},,error {e},,,,");
                    matrix[c][classes.len()] += 1;
                    continue;
                }
            };
            let secs = t0.elapsed().as_secs_f64();
            // a level step's truth is the step of the crossing and edge the
            // answer names (the largest of the day when it names none)
            let truth = truth.or_else(|| {
                (*class == "level_step").then(|| {
                    let named = answer
                        .parameter
                        .as_ref()
                        .and_then(|p| answer.per_place.iter().find(|s| s.height_m == p.value));
                    match named {
                        Some(s) => step_at(&out, &s.id, s.height_m == s.panel.start_m),
                        None => largest_step(&out),
                    }
                })
            });
            let col = classes
                .iter()
                .position(|x| *x == answer.cause_name())
                .unwrap_or(classes.len());
            matrix[c][col] += 1;
            let p = answer.parameter.clone();
            if let (Some(t), Some(p)) = (truth, &p) {
                if col == c {
                    covered[c].1 += 1;
                    if p.ci95[0] <= t && t <= p.ci95[1] {
                        covered[c].0 += 1;
                    }
                }
            }
            println!(
                "{class},{seed},{},{},{},{},{},{secs:.1}",
                truth.map_or(String::new(), |t| format!("{t:.3}")),
                answer.cause_name(),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.value)),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.ci95[0])),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.ci95[1])),
            );
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!();
    println!("confusion matrix (rows: hidden effect, columns: answer), {seeds} seeds, {minutes} min days");
    print!("| hidden \\ answer |");
    for c in &classes {
        print!(" {c} |");
    }
    println!(" error | interval holds truth |");
    print!("|---|");
    for _ in 0..=classes.len() + 1 {
        print!("---|");
    }
    println!();
    for (r, row) in matrix.iter().enumerate() {
        print!("| {} |", classes[r]);
        for v in row {
            print!(" {v} |");
        }
        let (a, b) = covered[r];
        println!(
            " {} |",
            if b > 0 {
                format!("{a}/{b}")
            } else {
                "-".into()
            }
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
