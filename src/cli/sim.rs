//! `simulate`, `profile`, `iri`, `replicate-paper`.
//!
//! Each `Args` struct is validated here into the library's own configuration
//! ([`PassConfig`], [`GridOptions`], [`ProfileSpec`]) before anything runs.
use super::{CliError, CliResult};
use crossride::calibrate::calibration::Calibration;
use crossride::calibrate::extended::model_values;
use crossride::calibrate::paper::{best_k, grid, grid_ext, Cell, GridOptions, KFit, SEVERITIES};
use crossride::calibrate::{PassConfig, Summary};
use crossride::stats::summarize;
use crossride::vehicle::extended::Extension;

use clap::{Args, ValueEnum};
use crossride::rng::Stream;
use crossride::road::{
    eq6_profile, fft_profile, fit_profile, iri_m_per_km, profile_from_csv, profile_to_csv,
    random_phases, ProfileSpec,
};
use serde_json::json;

/// Arguments of `crossride simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Number of tracks of the crossing (1 or 2).
    #[arg(long, default_value_t = 2)]
    pub tracks: u8,
    /// Roughness coefficient k of the road around and between the rails (L 5, M 6, H 7).
    #[arg(long, default_value_t = 5.0)]
    pub k: f64,
    /// Speed, km/h.
    #[arg(long, default_value_t = 30.0)]
    pub speed_kmh: f64,
    /// Monte Carlo runs (per cell with --table).
    #[arg(long, default_value_t = 1000)]
    pub runs: usize,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Flangeway groove depth, m (the paper gives none; 0 leaves them out).
    #[arg(long, default_value_t = 0.0)]
    pub groove_depth_m: f64,
    /// Road of the same class driven before the window, m.
    #[arg(long, default_value_t = 20.0)]
    pub lead_m: f64,
    /// The paper's whole grid (10–50 km/h, double/single, L/M/H at k = 5/6/7,
    /// or the calibration's fitted k with --calibration); the single-cell flags
    /// --tracks, --k, --speed-kmh and --severity are rejected with it.
    #[arg(long, conflicts_with_all = ["tracks", "k", "speed_kmh", "severity"])]
    pub table: bool,
    /// A `calibration.json` (from `crossride calibrate`): simulate its fitted
    /// vehicle instead of Table 2.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<String>,
    /// Take k from the calibration's fitted roughness of this severity class.
    #[arg(
        long,
        value_enum,
        ignore_case = true,
        requires = "calibration",
        conflicts_with = "k"
    )]
    pub severity: Option<SeverityArg>,
    /// Extension of the base model (`wheelbase:L:SHARE`,
    /// `tire_envelope:LEN`, `damper_asymmetry:R`, `wheel_liftoff`, inline
    /// JSON or a `diagnose --json` file); default: the calibration's, if any.
    #[arg(long, value_name = "SPEC")]
    pub model: Option<String>,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A severity class of `--severity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SeverityArg {
    /// Low (the paper's k = 5).
    #[value(name = "L")]
    L,
    /// Medium (k = 6).
    #[value(name = "M")]
    M,
    /// High (k = 7).
    #[value(name = "H")]
    H,
}

impl SeverityArg {
    /// "L", "M" or "H", the keys of [`Calibration::roughness`].
    pub fn name(self) -> &'static str {
        match self {
            SeverityArg::L => "L",
            SeverityArg::M => "M",
            SeverityArg::H => "H",
        }
    }
}

/// Profile synthesis method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// The paper's Eq. 6 cosine sum, term by term.
    Eq6,
    /// Inverse FFT of the same line spectrum (identical samples, O(N log N)).
    Fft,
}

/// Arguments of `crossride profile`.
#[derive(Debug, Args)]
pub struct ProfileArgs {
    /// Roughness coefficient k (Gd(n0) = 2^(2k−1)·10⁻⁶ m³).
    #[arg(long)]
    pub k: f64,
    /// Profile length, m (Δn = 1/L).
    #[arg(long)]
    pub length_m: f64,
    /// Sample spacing, m.
    #[arg(long)]
    pub dx_m: f64,
    /// Synthesis method.
    #[arg(long, value_enum, default_value_t = Method::Fft)]
    pub method: Method,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// JSON (spacing, heights and the ISO 8608 fit) instead of CSV.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `crossride iri`.
#[derive(Debug, Args)]
pub struct IriArgs {
    /// Profile CSV (`x_m,h_m`, uniform spacing).
    pub profile: String,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `crossride replicate-paper`.
#[derive(Debug, Args)]
pub struct ReplicateArgs {
    /// Monte Carlo runs per cell.
    #[arg(long, default_value_t = 1000)]
    pub runs: usize,
    /// Seed of the random streams.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Flangeway groove depth, m (the paper gives none; 0 leaves them out).
    #[arg(long, default_value_t = 0.0)]
    pub groove_depth_m: f64,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

fn grid_options(
    runs: usize,
    seed: u64,
    depth_m: f64,
    lead_m: f64,
) -> Result<GridOptions, CliError> {
    if !(2..=10_000_000).contains(&runs) {
        return Err(CliError::input(format!(
            "--runs {runs}: need 2 to 10000000"
        )));
    }
    if !(depth_m.is_finite() && (0.0..=0.5).contains(&depth_m)) {
        return Err(CliError::input(format!(
            "--groove-depth-m {depth_m}: need 0 to 0.5 m"
        )));
    }
    if !(lead_m.is_finite() && (0.0..=10_000.0).contains(&lead_m)) {
        return Err(CliError::input(format!(
            "--lead-m {lead_m}: need 0 to 10000 m"
        )));
    }
    Ok(GridOptions {
        runs,
        seed,
        groove_depth_m: depth_m,
        lead_m,
        ..GridOptions::default()
    })
}

/// Fewest runs for which the KS normality test is reported: below this the
/// statistic of a sample with estimated mean and SD says nothing (and at 2
/// runs it is not even defined).
pub const KS_MIN_RUNS: usize = 8;

/// The KS (D, p) of a summary, or None when there are too few runs.
fn ks_of(s: &Summary) -> Option<(f64, f64)> {
    (s.n >= KS_MIN_RUNS && s.ks_d.is_finite() && s.ks_p_value.is_finite())
        .then_some((s.ks_d, s.ks_p_value))
}

fn summary_json(s: &Summary, window_m: f64) -> serde_json::Value {
    let ks = ks_of(s);
    json!({
        "awz_mean": s.mean, "awz_sd": s.sd, "awz_p05": s.p05, "awz_p95": s.p95,
        "runs": s.n, "ks_p_value": ks.map(|k| k.1), "ks_d": ks.map(|k| k.0),
        "ks_method": match ks {
            Some(_) => "plain one-sample KS, mean and SD estimated (conservative vs Lilliefors)".to_string(),
            None => format!("not run: needs at least {KS_MIN_RUNS} runs"),
        },
        "window_m": window_m,
    })
}

/// The k of each severity for `--table`: the calibration's fitted k where it
/// has one, else the paper's (with `false` for "not fitted").
fn table_ks(cal: Option<&Calibration>) -> [(f64, bool); 3] {
    SEVERITIES.map(|(sev, k_paper)| match cal.and_then(|c| c.k_of(sev)) {
        Some(k) => (k, true),
        None => (k_paper, false),
    })
}

/// The `calibration` key of the JSON output.
fn calibration_json(path: &str, ks: serde_json::Value) -> serde_json::Value {
    json!({ "path": path, "vehicle": "vehicle_params of the file", "k": ks })
}

fn load_calibration(path: Option<&str>) -> Result<Option<Calibration>, CliError> {
    path.map(|p| Calibration::load(p).map_err(|e| CliError::input(e.to_string())))
        .transpose()
}

/// The k of a single cell: `--k`, or the calibration's fit of `--severity`.
fn cell_k(a: &SimulateArgs, cal: Option<&Calibration>) -> Result<f64, CliError> {
    let (Some(sev), Some(cal)) = (a.severity, cal) else {
        return Ok(a.k);
    };
    cal.k_of(sev.name()).ok_or_else(|| {
        let have: Vec<&str> = cal.roughness.keys().map(|s| s.as_str()).collect();
        CliError::input(format!(
            "{}: severity {} was not fitted (roughness has: {})",
            a.calibration.as_deref().unwrap_or(""),
            sev.name(),
            if have.is_empty() {
                "none".to_string()
            } else {
                have.join(", ")
            }
        ))
    })
}

/// `crossride simulate`.
pub fn run_simulate(a: SimulateArgs) -> CliResult {
    let mut opts = grid_options(a.runs, a.seed, a.groove_depth_m, a.lead_m)?;
    let cal = load_calibration(a.calibration.as_deref())?;
    if let Some(c) = &cal {
        opts.params = c.vehicle_params.clone();
    }
    let ext = match &a.model {
        Some(spec) => super::model::parse_model(spec, &opts.params)?,
        None => cal
            .as_ref()
            .and_then(|c| c.model.clone())
            .unwrap_or(Extension::None),
    };
    if a.table {
        return run_table(&a, &opts, cal.as_ref(), &ext);
    }
    if a.tracks != 1 && a.tracks != 2 {
        return Err(CliError::input(format!(
            "--tracks {}: need 1 or 2",
            a.tracks
        )));
    }
    let k = cell_k(&a, cal.as_ref())?;
    if !(k.is_finite() && (0.0..=12.0).contains(&k)) {
        return Err(CliError::input(format!("--k {k}: need 0 to 12")));
    }
    if !(a.speed_kmh.is_finite() && (1.0..=200.0).contains(&a.speed_kmh)) {
        return Err(CliError::input(format!(
            "--speed-kmh {}: need 1 to 200",
            a.speed_kmh
        )));
    }
    let cfg: PassConfig = opts.config(a.tracks, k, a.speed_kmh);
    // The plan comes from the arguments and the calibration file alone.
    let s =
        summarize(&model_values(&cfg, &ext, opts.runs, opts.seed).map_err(CliError::bad_input)?);
    let window_m = cfg.section.window_m;
    if a.json {
        let mut v = summary_json(&s, window_m);
        v["model"] = serde_json::to_value(&ext).map_err(CliError::failed)?;
        if let Some(path) = &a.calibration {
            let ks = json!({ "severity": a.severity.map(|s| s.name()), "k": k });
            v["calibration"] = calibration_json(path, ks);
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(CliError::failed)?
        );
    } else {
        if let Some(path) = &a.calibration {
            let from = a
                .severity
                .map_or("--k".to_string(), |s| format!("fitted k of {}", s.name()));
            println!("calibrated vehicle from {path}; k = {k} ({from})");
        }
        if ext != Extension::None {
            println!("model: base + {}", model_text(&ext));
        }
        println!(
            "{}-track crossing, k = {}, {} km/h, window {} m, {} runs (seed {})",
            a.tracks, k, a.speed_kmh, window_m, s.n, a.seed
        );
        println!(
            "a_wz mean {:.4} m/s², SD {:.4}, p05 {:.4}, p95 {:.4}",
            s.mean, s.sd, s.p05, s.p95
        );
        match ks_of(&s) {
            Some((d, p)) => {
                println!("KS normality (plain, estimated mean/SD): D = {d:.4}, p = {p:.3}")
            }
            None => println!(
                "KS normality: not run ({} runs; needs at least {KS_MIN_RUNS})",
                s.n
            ),
        }
    }
    Ok(())
}

/// `simulate --table`, with the calibration's vehicle and k if given.
fn run_table(
    a: &SimulateArgs,
    opts: &GridOptions,
    cal: Option<&Calibration>,
    ext: &Extension,
) -> CliResult {
    let ks = table_ks(cal);
    // The plan comes from the arguments and the calibration file alone.
    let cells = grid_ext(opts, ks.map(|k| k.0), ext).map_err(CliError::bad_input)?;
    if a.json {
        let mut v = json!({ "cells": cells_json(&cells), "model": ext });
        if let Some(path) = &a.calibration {
            let per: serde_json::Map<String, serde_json::Value> = SEVERITIES
                .iter()
                .zip(ks)
                .map(|((sev, _), (k, fitted))| {
                    (sev.to_string(), json!({ "k": k, "fitted": fitted }))
                })
                .collect();
            v["calibration"] = calibration_json(path, per.into());
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(CliError::failed)?
        );
        return Ok(());
    }
    if let Some(path) = &a.calibration {
        let per: Vec<String> = SEVERITIES
            .iter()
            .zip(ks)
            .map(|((sev, kp), (k, fitted))| match fitted {
                true => format!("{sev} k = {k:.3}"),
                false => format!("{sev} not fitted, paper k = {kp}"),
            })
            .collect();
        println!("calibrated vehicle and k from {path}: {}", per.join(", "));
    }
    if *ext != Extension::None {
        println!("model: base + {}", model_text(ext));
    }
    print_cells(&cells, opts.runs);
    Ok(())
}

/// One line naming an extension and its parameters.
fn model_text(ext: &Extension) -> String {
    let v = serde_json::to_value(ext).unwrap_or_default();
    let params: Vec<String> = v
        .as_object()
        .into_iter()
        .flatten()
        .filter(|(k, _)| k.as_str() != "extension")
        .map(|(k, x)| format!("{k} = {x}"))
        .collect();
    format!("{} ({})", ext.name(), params.join(", "))
}

fn cells_json(cells: &[Cell]) -> Vec<serde_json::Value> {
    cells
        .iter()
        .map(|c| {
            json!({
                "tracks": c.tracks, "severity": c.severity, "k": c.k, "speed_kmh": c.speed_kmh,
                "paper": c.paper, "paper_sd": c.paper_sd, "ours": c.ours, "ours_sd": c.ours_sd,
                "ratio": c.ratio, "ours_p05": c.summary.p05, "ours_p95": c.summary.p95,
                "ks_p_value": ks_of(&c.summary).map(|k| k.1),
            })
        })
        .collect()
}

fn print_cells(cells: &[Cell], runs: usize) {
    println!("a_wz (m/s²): paper Table 4 (SD Table 3, 10 runs) | ours mean ± SD ({runs} runs) | ours/paper");
    for tracks in [2u8, 1] {
        let name = if tracks == 2 { "double" } else { "single" };
        for (sev, _) in SEVERITIES {
            let k = cells
                .iter()
                .find(|c| c.severity == sev)
                .map_or(f64::NAN, |c| c.k);
            // The paper's whole k as it prints them; a fitted k to 3 decimals.
            let k = match k.fract() == 0.0 {
                true => format!("{k}"),
                false => format!("{k:.3}"),
            };
            println!("{name} track, {sev} (k = {k}):");
            for c in cells
                .iter()
                .filter(|c| c.tracks == tracks && c.severity == sev)
            {
                println!(
                    "  {:>2} km/h  paper {:.4} ± {:.2}  ours {:.4} ± {:.4}  ratio {:.3}",
                    c.speed_kmh, c.paper, c.paper_sd, c.ours, c.ours_sd, c.ratio
                );
            }
        }
    }
}

/// `crossride profile`.
pub fn run_profile(a: ProfileArgs) -> CliResult {
    let spec = ProfileSpec::new(a.k, a.length_m, a.dx_m).map_err(CliError::bad_input)?;
    if a.method == Method::Eq6 && spec.samples as f64 * spec.harmonics() as f64 > 1e9 {
        return Err(CliError::input(format!(
            "--method eq6 with {} samples would sum {} harmonics each: use --method fft",
            spec.samples,
            spec.harmonics()
        )));
    }
    let phases = random_phases(&mut Stream::new(a.seed, 0), spec.harmonics());
    let p = match a.method {
        Method::Eq6 => eq6_profile(&spec, &phases),
        Method::Fft => fft_profile(&spec, &phases),
    };
    if a.json {
        let fit = fit_profile(&p).ok();
        let out = json!({ "k": a.k, "dx_m": p.dx_m, "length_m": p.length_m(),
            "harmonics": spec.harmonics(), "n_max_cpm": spec.harmonics() as f64 * spec.dn_cpm(),
            "fit": fit, "h_m": p.heights_m });
        println!("{}", serde_json::to_string(&out).map_err(CliError::failed)?);
    } else {
        print!("{}", profile_to_csv(&p));
    }
    Ok(())
}

/// `crossride iri`.
pub fn run_iri(a: IriArgs) -> CliResult {
    let text = crossride::safe_io::read_text(&a.profile)
        .map_err(|e| CliError::input(format!("{}: {e}", a.profile)))?;
    let p = profile_from_csv(&text, &a.profile).map_err(CliError::bad_input)?;
    let iri = iri_m_per_km(&p).map_err(|e| CliError::input(format!("{}: {e}", a.profile)))?;
    let fit = fit_profile(&p).ok();
    if a.json {
        let out = json!({ "file": a.profile, "iri_m_per_km": iri, "length_m": p.length_m(),
            "dx_m": p.dx_m, "fit": fit });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(CliError::failed)?
        );
    } else {
        println!(
            "{}: IRI {:.3} m/km over {:.1} m (spacing {} m)",
            a.profile,
            iri,
            p.length_m(),
            p.dx_m
        );
        if let Some(f) = fit {
            println!(
                "ISO 8608 fit: Gd(n0) = {:.3e} m³ (w = 2), k = {:.2}, class {}; free w = {:.2}",
                f.gd_n0_w2_m3,
                f.k,
                f.class.letter(),
                f.w
            );
        }
    }
    Ok(())
}

/// `crossride replicate-paper`.
pub fn run_replicate(a: ReplicateArgs) -> CliResult {
    let opts = grid_options(a.runs, a.seed, a.groove_depth_m, 20.0)?;
    // The paper's fixed plan with checked --runs/--groove-depth-m: a
    // failure to simulate it is ours, not the input's.
    let cells = grid(&opts, SEVERITIES.map(|s| s.1)).map_err(CliError::failed)?;
    let fits = best_k(&opts).map_err(CliError::failed)?;
    if a.json {
        let out = json!({ "runs": opts.runs, "seed": opts.seed, "groove_depth_m": opts.groove_depth_m,
            "cells": cells_json(&cells), "best_k": fits });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(CliError::failed)?
        );
        return Ok(());
    }
    print_cells(&cells, opts.runs);
    print_fits(&fits);
    Ok(())
}

fn print_fits(fits: &[KFit]) {
    println!("\nBest continuous k per severity (least squares on ln(ours/paper), 10 cells each):");
    for f in fits {
        let r: Vec<String> = f.ratios.iter().map(|r| format!("{r:.2}")).collect();
        println!(
            "  {}: paper k = {}, best k = {:.3}, residual RMS {:.1} %; ratios double 10..50 [{}] single [{}]",
            f.severity,
            f.k_paper,
            f.k_best,
            f.residual_rms_pct,
            r[..5].join(" "),
            r[5..].join(" ")
        );
    }
}

#[cfg(test)]
mod tests {
    use crate::cli::Cli;
    use clap::Parser;

    #[test]
    fn simulate_arguments_parse() {
        let c = Cli::try_parse_from([
            "crossride",
            "simulate",
            "--tracks",
            "1",
            "--k",
            "6",
            "--speed-kmh",
            "40",
            "--runs",
            "50",
            "--groove-depth-m",
            "0.02",
            "--json",
        ])
        .unwrap();
        match c.command {
            crate::cli::Command::Simulate(a) => {
                assert_eq!((a.tracks, a.k, a.speed_kmh, a.runs), (1, 6.0, 40.0, 50));
                assert!(a.json && (a.groove_depth_m - 0.02).abs() < 1e-12);
            }
            _ => panic!("wrong command"),
        }
        assert!(Cli::try_parse_from(["crossride", "profile", "--k", "5"]).is_err());
    }

    #[test]
    fn table_rejects_each_single_cell_flag() {
        let parse = |extra: &[&str]| {
            let mut v = vec!["crossride", "simulate", "--table"];
            v.extend_from_slice(extra);
            Cli::try_parse_from(v)
        };
        assert!(parse(&["--runs", "10"]).is_ok());
        for flag in [["--tracks", "1"], ["--k", "5"], ["--speed-kmh", "30"]] {
            let e = parse(&flag).unwrap_err();
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ArgumentConflict,
                "{flag:?}"
            );
        }
    }
}
