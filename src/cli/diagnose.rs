//! `diagnose`: what the calibrated simulation gets wrong, the cause, the
//! extended model and its held-out gain.
use super::{CliError, CliResult};
use clap::Args;
use crossride::calibrate::calibration::{Calibration, CaptureData};
use crossride::diagnose::{diagnose_timed, DiagnoseConfig, Diagnosis};
use crossride::places::Catalog;

/// Arguments of `crossride diagnose`.
#[derive(Debug, Args)]
pub struct DiagnoseArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(required = true)]
    pub captures: Vec<String>,
    /// The GeoJSON catalogue of crossings and bumps.
    #[arg(long)]
    pub catalog: String,
    /// A `calibration.json` (default: calibrate on the same captures).
    #[arg(long)]
    pub calibration: Option<String>,
    /// Write the residual plots as SVG files into this folder.
    #[arg(long)]
    pub svg: Option<String>,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 2021)]
    pub seed: u64,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print each step's wall-clock seconds on stderr as it ends.
    #[arg(long)]
    pub timings: bool,
}

/// Read, find passes, diagnose.
///
/// # Errors
/// [`CliError`] (exit 2) for unreadable input or too few usable passes.
pub fn diagnosis(a: &DiagnoseArgs) -> Result<Diagnosis, CliError> {
    let catalog = Catalog::read(&a.catalog).map_err(CliError::bad_input)?;
    let cal = match &a.calibration {
        Some(f) => Some(Calibration::load(f).map_err(CliError::bad_input)?),
        None => None,
    };
    let caps = a
        .captures
        .iter()
        .map(|path| super::read_with_passes(path, &catalog))
        .collect::<Result<Vec<_>, _>>()?;
    let data = CaptureData::analysed(&caps);
    let cfg = DiagnoseConfig {
        seed: a.seed,
        ..DiagnoseConfig::default()
    };
    let mut timings = |step: &str, s: f64| {
        if a.timings {
            eprintln!("diagnose: {step} {s:.2} s");
        }
    };
    diagnose_timed(&data, &catalog, cal.as_ref(), &cfg, &mut timings)
        .map_err(|e| CliError::input(format!("{}: {e}", a.captures.join(", "))))
}

fn print_human(d: &Diagnosis) {
    match &d.parameter {
        Some(p) => println!(
            "cause: {}  {} = {:.4} [{:.4}, {:.4}] (95 %)",
            d.cause_name(),
            p.name,
            p.value,
            p.ci95[0],
            p.ci95[1]
        ),
        None => println!("cause: {}", d.cause_name()),
    }
    if d.causes.len() > 1 || !d.dropped.is_empty() {
        println!("causes, in the order added (each against the model before it):");
        for (n, c) in d.causes.iter().enumerate() {
            let par = c.parameter.as_ref().map_or(String::new(), |p| {
                format!(
                    "  {} = {:.4} [{:.4}, {:.4}]",
                    p.name, p.value, p.ci95[0], p.ci95[1]
                )
            });
            println!(
                "  {}. {:<17} gain {:+.1} % p {:.2e} (×{} in play, {} passes){par}",
                n + 1,
                c.cause.as_str(),
                100.0 * c.heldout_gain,
                c.significance,
                c.in_play,
                c.heldout_passes
            );
        }
        for c in &d.dropped {
            println!("  dropped {}: {}", c.cause.as_str(), c.reason);
        }
    }
    if d.ranking.len() > 1 {
        println!(
            "present, strongest first: {}",
            d.ranking
                .iter()
                .map(|c| c.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for g in &d.gain {
        println!(
            "held-out {}: base {:.4}, extended {:.4} ({:+.1} %)",
            g.metric,
            g.base,
            g.extended,
            -100.0 * g.relative
        );
    }
    println!("held-out passes: {}", d.heldout_passes);
    println!("candidates:");
    for c in &d.candidates {
        let par = c.parameter.as_ref().map_or("-".to_string(), |p| {
            format!(
                "{} {:.4} [{:.4}, {:.4}]",
                p.name, p.value, p.ci95[0], p.ci95[1]
            )
        });
        println!(
            "  {:<17} gain {:>7} p {:>9} {}{}",
            c.cause,
            c.heldout_gain
                .map_or("-".into(), |g| format!("{:+.1}%", 100.0 * g)),
            c.significance.map_or("-".into(), |p| format!("{p:.2e}")),
            par,
            if c.selected { "  <- selected" } else { "" }
        );
    }
    if let Some(c) = d.candidates.iter().find(|c| !c.per_place.is_empty()) {
        println!("{} per place (m, 95 %; * material):", c.cause);
        for s in &c.per_place {
            let lane = |j: usize| match (s.lanes_m[j], s.lane_edges_m[j]) {
                (Some(h), Some(e)) => format!("{h:+.4} edge {e:.2}"),
                _ => "no passes".to_string(),
            };
            println!(
                "  {:<8} {:+.4} [{:+.4}, {:+.4}] edge {:.2}  lanes alone {}, {}{}",
                s.id,
                s.height_m,
                s.ci95[0],
                s.ci95[1],
                s.panel.edge_m,
                lane(0),
                lane(1),
                if s.material { " *" } else { "" }
            );
        }
    }
    println!("evidence:");
    for e in &d.evidence {
        println!("  - {e}");
    }
    for n in &d.notes {
        println!("note: {n}");
    }
}

/// `crossride diagnose`.
pub fn run_diagnose(a: DiagnoseArgs) -> CliResult {
    let d = diagnosis(&a)?;
    if let Some(dir) = &a.svg {
        std::fs::create_dir_all(dir).map_err(|e| CliError::failure(format!("{dir}: {e}")))?;
        for f in &d.figures {
            let path = std::path::Path::new(dir).join(format!("{}.svg", f.id));
            crossride::safe_io::atomic_write(&path, f.to_svg(720.0, 420.0).as_bytes())
                .map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
        }
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&d).map_err(CliError::failed)?
        );
    } else {
        print_human(&d);
    }
    Ok(())
}
