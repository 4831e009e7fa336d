//! The survey split in two, timed: `crossride-synth` makes N captures of
//! one day's route (seed 2024, each starting `--step-s` later into the
//! drive, so one catalogue serves all), the map step runs on each in turn
//! (what one worker does; `RAYON_NUM_THREADS=1` holds it to one core), its
//! extract written; then the
//! reduce runs on all the extracts, and once more the one-process survey
//! when `--whole` is given, to compare.
//!
//! ```text
//! map-reduce [--captures N] [--minutes M] [--step-s S] [--runs R] [--whole | --map-only] [--dir DIR]
//! ```
//!
//! Prints one JSON object: per-capture map seconds, samples and passes;
//! the map's throughput per worker (samples/s, capture-seconds per second);
//! the extracts' bytes against the captures'; the reduce's seconds by stage.
use crossride::survey::extract;
use crossride::survey::SurveyConfig;
use crossride::survey::{run, run_from_extracts, CalibrationSource, ModelConfig, NoProgress};
use std::time::Instant;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = arg(&args, "--captures").map_or(40, |s| s.parse().expect("--captures N"));
    let minutes: f64 = arg(&args, "--minutes").map_or(4.0, |s| s.parse().expect("--minutes M"));
    let step_s: f64 = arg(&args, "--step-s").map_or(50.0, |s| s.parse().expect("--step-s S"));
    let runs: usize = arg(&args, "--runs").map_or(200, |s| s.parse().expect("--runs R"));
    let tmp = std::env::temp_dir().join(format!("crossride-map-reduce-{}", std::process::id()));
    let dir = arg(&args, "--dir").map_or(tmp, std::path::PathBuf::from);
    let caps_dir = dir.join("captures");
    let x_dir = dir.join("extracts");
    std::fs::create_dir_all(&x_dir).expect("extracts folder");
    let mut captures = Vec::new();
    for i in 0..n {
        let name = format!("d{i:03}");
        let path = caps_dir.join(format!("{name}.mcap"));
        if !path.exists() {
            let (m, late) = (minutes.to_string(), (i as f64 * step_s).to_string());
            let out = caps_dir.display().to_string();
            let synth = [
                "--seed",
                "2024",
                "--minutes",
                &m,
                "--late-start",
                &late,
                "--format",
                "mcap",
                "--name",
                &name,
                "--out",
                &out,
            ];
            crossride_synth::cli::run(synth).expect("crossride-synth");
        }
        captures.push(path.display().to_string());
    }
    let catalog = caps_dir.join("d000.catalog.geojson").display().to_string();
    let (cat, crc) = extract::read_catalog(&catalog).expect("catalogue");
    let read = crossride::capture::ReadOptions::default();
    let (mut map_s, mut samples, mut passes, mut cap_bytes, mut x_bytes, mut dur_s) =
        (0.0, 0usize, 0usize, 0u64, 0u64, 0.0);
    let mut per = Vec::new();
    let mut paths = Vec::new();
    for c in &captures {
        let t0 = Instant::now();
        let x = extract::map(c, &read, &cat, crc);
        let target = x_dir.join(format!(
            "{}{}",
            std::path::Path::new(c)
                .file_stem()
                .unwrap()
                .to_string_lossy(),
            extract::EXTRACT_SUFFIX
        ));
        extract::write(&x, &target).expect("write extract");
        let s = t0.elapsed().as_secs_f64();
        let d = x.entry.duration_s.unwrap_or(0.0);
        let k = (d * 1000.0) as usize; // 1000 Hz, two channels
        map_s += s;
        samples += 2 * k;
        dur_s += d;
        passes += x.passes.len();
        cap_bytes += std::fs::metadata(c).map_or(0, |m| m.len());
        x_bytes += std::fs::metadata(&target).map_or(0, |m| m.len());
        per.push(serde_json::json!({"capture": c, "map_s": s, "passes": x.passes.len()}));
        paths.push(target);
    }
    let cfg = SurveyConfig {
        captures: captures.clone(),
        catalog: catalog.clone(),
        calibration: CalibrationSource::Fit,
        model: ModelConfig { runs, seed: 2021 },
        calibrate: Default::default(),
        diagnose: Default::default(),
        read: Default::default(),
    };
    let reduced = (!args.iter().any(|a| a == "--map-only")).then(|| {
        let t0 = Instant::now();
        let r = run_from_extracts(&cfg, &paths, &mut NoProgress).expect("reduce");
        (r, t0.elapsed().as_secs_f64())
    });
    let whole = args.iter().any(|a| a == "--whole").then(|| {
        let t0 = Instant::now();
        let w = run(&cfg, &mut NoProgress).expect("survey");
        let same = reduced.as_ref().map(|(r, _)| {
            serde_json::to_value(&w.passes).ok() == serde_json::to_value(&r.passes).ok()
                && serde_json::to_value(&w.crossings).ok() == serde_json::to_value(&r.crossings).ok()
        });
        serde_json::json!({"survey_s": t0.elapsed().as_secs_f64(), "timings_s": w.timings_s, "same_passes_and_crossings": same})
    });
    let out = serde_json::json!({
        "captures": n,
        "capture_minutes": minutes,
        "passes": passes,
        "map": {
            "seconds": map_s,
            "samples_per_s_per_worker": samples as f64 / map_s,
            "capture_s_per_s_per_worker": dur_s / map_s,
            "capture_bytes": cap_bytes,
            "extract_bytes": x_bytes,
            "per_capture": per,
        },
        "reduce": reduced.map(|(r, s)| serde_json::json!({"seconds": s, "timings_s": r.timings_s, "complete": r.complete})),
        "whole": whole,
    });
    println!("{}", serde_json::to_string_pretty(&out).expect("JSON"));
}
