//! `calibrate`: vehicle parameters from the bump passes, k per severity and
//! per crossing from the crossing passes, the discomfort tables; writes
//! `calibration.json`.
use super::{CliError, CliResult};
use clap::Args;
use crossride::calibrate::calibration::{
    calibrate, passes_from_json, CalibrateConfig, Calibration, CaptureData,
};
use crossride::calibrate::record::CalibrateOptions;
use crossride::places::Catalog;

/// Arguments of `crossride calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(required = true)]
    pub captures: Vec<String>,
    /// The GeoJSON catalogue of crossings and bumps.
    #[arg(long)]
    pub catalog: String,
    /// Where to write the calibration.
    #[arg(long, default_value = "calibration.json")]
    pub out: String,
    /// Free vehicle parameters, comma separated (Kse,cse,K1,c1,K2,Mse,M1,M2);
    /// M1 is the scale and stays fixed unless asked for.
    #[arg(long, default_value = "Kse,cse,K1,c1,K2,M2")]
    pub free: String,
    /// The car's quarter body M1, kg (from its curb weight): the scale the
    /// masses, springs and dampers are reported in [default: Table 2's 274].
    #[arg(long, value_name = "KG", conflicts_with = "curb_weight_kg")]
    pub quarter_body_kg: Option<f64>,
    /// The car's curb weight, kg, over the captures' `curb_weight_kg`: the
    /// scale is then a quarter of it (body and wheel), and the seat and
    /// driver keep their share of it.
    #[arg(long, value_name = "KG")]
    pub curb_weight_kg: Option<f64>,
    /// Monte Carlo runs per crossing pass.
    #[arg(long, default_value_t = 40)]
    pub runs: usize,
    /// Bootstrap resamples for the k intervals.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 2021)]
    pub seed: u64,
    /// Use these passes (a `crossride passes --json` file) instead of
    /// finding them; a pass belongs to the capture whose path it names
    /// (with one capture, all passes do).
    #[arg(long)]
    pub passes: Option<String>,
    /// Extension of the base model for the roughness fit and the tables:
    /// `wheelbase:L:SHARE`, `tire_envelope:LEN`, `damper_asymmetry:R`,
    /// `wheel_liftoff`, inline JSON, or a `diagnose --json` file (see
    /// docs/diagnose.md).
    #[arg(long, value_name = "SPEC")]
    pub model: Option<String>,
    /// Machine-readable JSON (the calibration) on stdout.
    #[arg(long)]
    pub json: bool,
}

impl CalibrateArgs {
    /// The library configuration these arguments ask for.
    ///
    /// # Errors
    /// [`CliError`] (exit 2) for an unknown parameter name or zero runs.
    pub fn config(&self) -> Result<CalibrateConfig, CliError> {
        let opts = CalibrateOptions {
            free: self.free.clone(),
            quarter_body_kg: self.quarter_body_kg,
            curb_weight_kg: self.curb_weight_kg,
            runs: self.runs,
            bootstrap: self.bootstrap,
            seed: self.seed,
        };
        let mut cfg = opts
            .config(|name| format!("--{}", name.replace('_', "-")))
            .map_err(CliError::input)?;
        if let Some(spec) = &self.model {
            cfg.model = super::model::parse_model(spec, &cfg.fit.start)?;
        }
        Ok(cfg)
    }
}

/// Read, find passes, calibrate.
///
/// # Errors
/// [`CliError`] for unreadable input or nothing to calibrate.
pub fn calibration(a: &CalibrateArgs) -> Result<Calibration, CliError> {
    let cfg = a.config()?;
    let catalog = Catalog::read(&a.catalog).map_err(CliError::bad_input)?;
    let mut caps = Vec::new();
    let given = match &a.passes {
        Some(f) => {
            let text = crossride::safe_io::read_text(f)
                .map_err(|e| CliError::input(format!("{f}: {e}")))?;
            Some(passes_from_json(&text, f).map_err(CliError::bad_input)?)
        }
        None => None,
    };
    for path in &a.captures {
        caps.push(match &given {
            // Passes read from a file come without their capture's
            // latency model: the calibration lists none for it.
            Some(all) => (
                super::read_capture(path)?,
                all.iter()
                    .filter(|p| a.captures.len() == 1 || p.capture == *path)
                    .cloned()
                    .collect(),
                crossride::places::CaptureSummary::empty(path),
            ),
            None => super::read_with_passes(path, &catalog)?,
        });
    }
    let data = CaptureData::analysed(&caps);
    calibrate(&data, &catalog, &cfg).map_err(calibrate_error)
}

/// Exit 2 when the passes cannot carry a calibration (none usable, too few
/// for the vehicle fit, a pass the simulation cannot plan for: its speed,
/// the catalogue's geometry); exit 1 when the fitted vehicle itself cannot
/// be simulated, which is the fit's failure, not the input's.
fn calibrate_error(e: crossride::calibrate::calibration::CalibrateError) -> CliError {
    use crossride::calibrate::calibration::CalibrateError;
    use crossride::calibrate::montecarlo::McError;
    match e {
        CalibrateError::Mc(McError::Vehicle(_)) => CliError::failed(e),
        _ => CliError::bad_input(e),
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.4}"))
}

fn print_human(c: &Calibration, out: &str) {
    println!("vehicle (95 % interval):");
    for (name, e) in &c.vehicle {
        let tag = if e.free {
            ""
        } else if c.fit.held.contains(name) {
            " (held: the passes do not tell it from its start)"
        } else {
            " (fixed)"
        };
        println!(
            "  {name:<4} {:>12.1}  [{:.1}, {:.1}]{tag}",
            e.value, e.ci95[0], e.ci95[1]
        );
    }
    let f = &c.fit;
    println!(
        "fit: {} passes at {:?} km/h, held out {} at {:?} km/h",
        f.passes_fit, f.speeds_fit_kmh, f.passes_heldout, f.speeds_heldout_kmh
    );
    println!(
        "  R² a_wz {} (held out {}), NRMSE seat {} floor {}",
        opt(f.r2_awz),
        opt(f.r2_awz_heldout),
        opt(f.nrmse_seat),
        opt(f.nrmse_floor)
    );
    for p in &f.unseparable {
        println!("  not separable: {} and {}", p[0], p[1]);
    }
    println!("roughness:");
    for (s, k) in &c.roughness {
        println!(
            "  {s}: k {:.3} [{:.3}, {:.3}] (nearest {}, ISO class {}), {} passes",
            k.k, k.ci95[0], k.ci95[1], k.k_int, k.iso_class, k.passes
        );
    }
    println!("crossings:");
    for (id, k) in &c.crossings {
        println!(
            "  {id}: k {:.3} [{:.3}, {:.3}] -> {} (catalogue {})",
            k.k,
            k.ci95[0],
            k.ci95[1],
            k.severity,
            k.severity_catalog.map_or("unrated", |s| s.as_str())
        );
    }
    println!("table (mean a_wz ± SD, m/s²):");
    for t in &c.table {
        println!(
            "  {:>2} km/h {} track {}: {:.4} ± {:.4}",
            t.speed_kmh, t.tracks, t.severity, t.mean_awz_mps2, t.sd_awz_mps2
        );
    }
    for n in &c.not_fitted {
        println!("note: {n}");
    }
    println!("wrote {out}");
}

/// `crossride calibrate`.
pub fn run_calibrate(a: CalibrateArgs) -> CliResult {
    let extra: Vec<&String> = std::iter::once(&a.catalog)
        .chain(&a.passes)
        .chain(&a.model)
        .collect();
    let inputs = super::input_files(&a.captures, &extra);
    // by inode, before any work: `--out` onto an input would destroy it
    if let Some(i) = inputs
        .iter()
        .find(|i| crossride::safe_io::same_file(i, &a.out))
    {
        return Err(CliError::input(format!(
            "--out {} is the input {}: refusing to overwrite an input",
            a.out,
            i.display()
        )));
    }
    let c = calibration(&a)?;
    c.save(&a.out).map_err(CliError::failed)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&c).map_err(CliError::failed)?
        );
    } else {
        print_human(&c, &a.out);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use crossride::calibrate::vehicle_fit::Param;

    #[derive(Debug, Parser)]
    struct Wrap {
        #[command(flatten)]
        args: CalibrateArgs,
    }

    fn parse(argv: &[&str]) -> CalibrateArgs {
        Wrap::try_parse_from(std::iter::once("calibrate").chain(argv.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn free_set_and_runs_become_the_library_config() {
        let a = parse(&[
            "day.mcap",
            "--catalog",
            "c.geojson",
            "--free",
            "K1,c1, k2",
            "--runs",
            "8",
        ]);
        let cfg = a.config().unwrap();
        assert_eq!(cfg.fit.free, vec![Param::K1, Param::C1, Param::K2]);
        assert_eq!(cfg.mc_runs, 8);
        assert_eq!(a.out, "calibration.json");
    }

    #[test]
    fn unknown_parameter_and_too_few_runs_are_input_errors() {
        let a = parse(&["d.mcap", "--catalog", "c", "--free", "K1,spring"]);
        let e = a.config().unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.message.contains("spring"), "{}", e.message);
        let a = parse(&["d.mcap", "--catalog", "c", "--runs", "2"]);
        assert_eq!(a.config().unwrap_err().code, 2);
        let a = parse(&["d.mcap", "--catalog", "c", "--curb-weight-kg", "90"]);
        let e = a.config().unwrap_err();
        assert!(e.message.contains("--curb-weight-kg 90"), "{}", e.message);
        let a = parse(&["d.mcap", "--catalog", "c", "--curb-weight-kg", "1420"]);
        assert_eq!(a.config().unwrap().curb_weight_kg, Some(1420.0));
        assert!(Wrap::try_parse_from(["calibrate", "--catalog", "c"]).is_err());
    }
}
