//! The confusion matrix of `diagnose` over hidden effects: for each cause
//! (and the null case) and each seed, `crossride-synth` makes a field day
//! with the effect hidden at a parameter drawn across the issue's range,
//! `diagnose` runs on it without knowing, and the answer is compared with
//! the truth (only here, never in the library).
//!
//! ```text
//! diagnose-matrix [--seeds N] [--minutes M] [--first-seed S] [--classes none,wheelbase,...]
//! diagnose-matrix --combos wheelbase+tire_envelope,wheelbase+tire_envelope+gps_latency [--seeds N] ...
//! ```
//!
//! With `--combos`, each combination's effects are hidden together and
//! every cause the diagnosis keeps is compared with the hidden set: found,
//! missed, named but not hidden, and whether each found cause's interval
//! holds its truth. Without it, a single-effect day whose diagnosis keeps
//! a second cause counts that one in the `extra` column.
use crossride::calibrate::calibration::CaptureData;
use crossride::diagnose::{diagnose, DiagnoseConfig, Diagnosis, CAUSES};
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
        0 => (None, None),
        c => effect_named(CAUSES[c - 1], rng),
    }
}

/// The effect argument and its true parameter for the cause `name`.
fn effect_named(name: &str, rng: &mut Stream) -> (Option<String>, Option<f64>) {
    match name {
        "wheelbase" => {
            let l = rng.uniform_in(2.3, 3.0);
            (Some(format!("wheelbase:{l:.3}")), Some(l))
        }
        "tire_envelope" => {
            let l = rng.uniform_in(0.10, 0.35);
            (Some(format!("tire_envelope:{l:.3}")), Some(l))
        }
        "gps_latency" => {
            let s = rng.uniform_in(0.2, 2.0);
            (Some(format!("gps_latency:{s:.3}")), Some(s))
        }
        "damper_asymmetry" => {
            let r = rng.uniform_in(1.5, 4.0);
            (Some(format!("damper_asymmetry:{r:.3}")), Some(r))
        }
        "wheel_liftoff" => (Some("wheel_liftoff".into()), None),
        "level_step" => {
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

/// Synthesize a day with `effects` hidden into `out` and diagnose it:
/// the diagnosis and its seconds (reading and diagnosing), or the error.
fn run_day(
    seed: u64,
    minutes: f64,
    effects: &[String],
    out: &std::path::Path,
) -> Result<(Diagnosis, f64), String> {
    let (seed_s, minutes_s) = (seed.to_string(), minutes.to_string());
    let mut synth_args = vec!["--seed", &seed_s, "--minutes", &minutes_s];
    synth_args.extend(["--format", "mcap", "--name", "d", "--out"]);
    synth_args.push(out.to_str().expect("a UTF-8 temporary folder"));
    for e in effects {
        synth_args.extend(["--effect", e]);
    }
    if let Err(e) = crossride_synth::cli::run(synth_args) {
        panic!("crossride-synth: {e}");
    }
    let t0 = std::time::Instant::now();
    let cap =
        crossride::capture::read(&out.join("d.mcap").display().to_string()).expect("read capture");
    let cat = Catalog::read(&out.join("d.catalog.geojson").display().to_string())
        .expect("read catalogue");
    let (passes, summary) = analyze(&cap, &cat, &PassConfig::default());
    let data = [CaptureData {
        capture: &cap,
        passes: &passes,
        latency: summary.latency_fit.as_ref(),
    }];
    let d = diagnose(&data, &cat, None, &DiagnoseConfig::default()).map_err(|e| e.to_string())?;
    Ok((d, t0.elapsed().as_secs_f64()))
}

/// Combinations hidden together: per combination, how often each hidden
/// cause is kept, how often a cause not hidden is, and each found cause's
/// interval against its truth.
fn combos(list: &str, seeds: u64, minutes: f64, first: u64, dir: &std::path::Path) {
    println!("combo,seed,hidden,kept,dropped,missed,extra,intervals_hold,seconds");
    let mut rows = Vec::new();
    for (ci, combo) in list.split(',').enumerate() {
        let names: Vec<&str> = combo.split('+').collect();
        let (mut found, mut hidden, mut extra, mut held, mut checked, mut days) =
            (0, 0, 0, 0, 0, 0);
        let mut all_found = 0;
        for k in 0..seeds {
            let seed = first + 1000 * ci as u64 + k;
            let mut effects = Vec::new();
            let mut truths = Vec::new();
            for (j, n) in names.iter().enumerate() {
                let mut rng = Stream::new(seed, 77 + j as u64);
                let (e, t) = effect_named(n, &mut rng);
                effects.extend(e);
                truths.push((*n, t));
            }
            let out = dir.join(format!("{combo}-{seed}"));
            let (d, secs) = match run_day(seed, minutes, &effects, &out) {
                Ok(x) => x,
                Err(e) => {
                    println!("{combo},{seed},{},error {e},,,,,", effects.join(" "));
                    continue;
                }
            };
            days += 1;
            let kept: Vec<&str> = d.causes.iter().map(|c| c.cause.as_str()).collect();
            let missed: Vec<&str> = names
                .iter()
                .copied()
                .filter(|n| !kept.contains(n))
                .collect();
            let extras: Vec<&str> = kept
                .iter()
                .copied()
                .filter(|k| !names.contains(k))
                .collect();
            let mut holds = Vec::new();
            for (n, t) in &truths {
                let (Some(t), Some(c)) = (t, d.causes.iter().find(|c| c.cause.as_str() == *n))
                else {
                    continue;
                };
                if let Some(p) = &c.parameter {
                    checked += 1;
                    let ok = p.ci95[0] <= *t && *t <= p.ci95[1];
                    held += usize::from(ok);
                    holds.push(format!(
                        "{n} {t:.3} in [{:.3}, {:.3}]: {ok}",
                        p.ci95[0], p.ci95[1]
                    ));
                }
            }
            found += names.len() - missed.len();
            hidden += names.len();
            extra += usize::from(!extras.is_empty());
            all_found += usize::from(missed.is_empty());
            println!(
                "{combo},{seed},{},{},{},{},{},{},{secs:.1}",
                effects.join(" "),
                kept.join(" "),
                d.dropped
                    .iter()
                    .map(|c| c.cause.as_str())
                    .collect::<Vec<_>>()
                    .join(" "),
                missed.join(" "),
                extras.join(" "),
                holds.join("; ")
            );
            let _ = std::fs::remove_dir_all(&out);
        }
        rows.push((
            combo.to_string(),
            days,
            all_found,
            found,
            hidden,
            extra,
            held,
            checked,
        ));
    }
    println!();
    println!("combinations hidden together, {seeds} seeds, {minutes} min days");
    println!("| hidden | days | every hidden cause kept | hidden causes kept | days with a cause not hidden | intervals holding the truth |");
    println!("|---|---|---|---|---|---|");
    for (c, days, all, f, h, x, held, checked) in rows {
        println!(
            "| {} | {days} | {all} | {f}/{h} | {x} | {held}/{checked} |",
            c.replace('+', " + ")
        );
    }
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
    if let Some(list) = arg(&args, "--combos") {
        combos(&list, seeds, minutes, first, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    let classes: Vec<&str> = std::iter::once("none").chain(CAUSES).collect();
    let mut extra = vec![0usize; classes.len()];
    let classes: Vec<&str> = std::iter::once("none").chain(CAUSES).collect();
    let mut matrix = vec![vec![0usize; classes.len() + 1]; classes.len()];
    let mut covered = vec![(0usize, 0usize); classes.len()];
    println!("class,seed,truth_param,answer,value,ci_lo,ci_hi,seconds,kept");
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
            let (answer, secs) =
                match run_day(seed, minutes, &eff.into_iter().collect::<Vec<_>>(), &out) {
                    Ok(x) => x,
                    Err(e) => {
                        println!("{class},{seed},,error {e},,,,");
                        matrix[c][classes.len()] += 1;
                        continue;
                    }
                };
            // a second cause kept where one (or none) was hidden
            extra[c] += usize::from(answer.causes.iter().any(|s| s.cause.as_str() != *class));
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
                "{class},{seed},{},{},{},{},{},{secs:.1},{}",
                truth.map_or(String::new(), |t| format!("{t:.3}")),
                answer.cause_name(),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.value)),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.ci95[0])),
                p.as_ref()
                    .map_or(String::new(), |p| format!("{:.4}", p.ci95[1])),
                answer
                    .causes
                    .iter()
                    .map(|c| c.cause.as_str())
                    .collect::<Vec<_>>()
                    .join(" "),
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
    println!(" error | interval holds truth | a cause kept that was not hidden |");
    print!("|---|");
    for _ in 0..=classes.len() + 2 {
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
            " {} | {} |",
            if b > 0 {
                format!("{a}/{b}")
            } else {
                "-".into()
            },
            extra[r]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
