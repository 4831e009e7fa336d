//! `survey`: one command over a field day's captures: read, find passes,
//! calibrate (or load a calibration), model every crossing, diagnose, and
//! write `report.json`, `passes.csv`, `crossings.csv`, `passes.parquet`,
//! `crossings.parquet`, `crossings.geojson` and `report.html` into `--out`.
//!
//! Exit 0 when complete, 3 when partial (a capture unreadable or damaged, a
//! place never driven, a severity without passes, no calibration, a real
//! diagnosis failure: the report says what and why), 2 for unusable
//! arguments or input (catalogue, calibration file), 1 when the report
//! files cannot be written.
use super::{CliError, CliResult};
use clap::Args;
use crossride::calibrate::calibration::CalibrateConfig;
use crossride::diagnose::DiagnoseConfig;
use crossride::report::files::{write_all, FILES};
use crossride::survey::{CalibrationSource, ModelConfig, Progress, Stage, Survey, SurveyConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `crossride survey`.
#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(
        required_unless_present = "from_extracts",
        conflicts_with = "from_extracts"
    )]
    pub captures: Vec<String>,
    /// The reduce step alone: survey the pass extracts (`crossride extract`)
    /// in this folder, every `*.extract.mcap` in file-name order, instead of
    /// reading captures. The same report as `survey` over the captures in
    /// that order.
    #[arg(long, value_name = "DIR")]
    pub from_extracts: Option<String>,
    /// The GeoJSON catalogue of crossings and bumps.
    #[arg(long)]
    pub catalog: String,
    /// Use this calibration (`crossride calibrate --out`) instead of fitting
    /// one to the day's passes.
    #[arg(long)]
    pub calibration: Option<String>,
    /// Folder for the report files (created if missing). It must not hold
    /// an input (capture, catalogue, calibration, model file), nor an
    /// earlier report unless `--force` is given.
    #[arg(long)]
    pub out: String,
    /// Replace an earlier report's files in `--out` (each atomically). Never
    /// allows writing over an input.
    #[arg(long)]
    pub force: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Machine-readable summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Monte Carlo runs per crossing and model speed.
    #[arg(long, default_value_t = 200)]
    pub runs: usize,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 2021)]
    pub seed: u64,
    /// Extension of the base model for the roughness fit, the tables and the
    /// crossings' model curves (see `calibrate --model`); with
    /// `--calibration` it replaces the file's model.
    #[arg(long)]
    pub model: Option<String>,
}

/// What the arguments ask for, validated: the library's survey and whether
/// to draw progress bars.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The survey to run.
    pub survey: SurveyConfig,
    /// Draw progress bars?
    pub progress: bool,
}

impl SurveyArgs {
    /// The library configuration.
    ///
    /// # Errors
    /// [`CliError`] (exit 2) for fewer than 4 runs or an unknown model.
    pub fn config(&self) -> Result<Planned, CliError> {
        if self.runs < 4 {
            return Err(CliError::input(format!(
                "--runs {} must be at least 4",
                self.runs
            )));
        }
        let mut calibrate = CalibrateConfig {
            seed: self.seed,
            ..CalibrateConfig::default()
        };
        if let Some(spec) = &self.model {
            calibrate.model = super::model::parse_model(spec, &calibrate.fit.start)?;
        }
        let calibration = match &self.calibration {
            Some(path) => CalibrationSource::File {
                path: path.clone(),
                model: self.model.as_ref().map(|_| calibrate.model.clone()),
            },
            None => CalibrationSource::Fit,
        };
        Ok(Planned {
            survey: SurveyConfig {
                captures: self.captures.clone(),
                catalog: self.catalog.clone(),
                calibration,
                model: ModelConfig {
                    runs: self.runs,
                    seed: self.seed,
                },
                calibrate,
                diagnose: DiagnoseConfig {
                    seed: self.seed,
                    ..DiagnoseConfig::default()
                },
                read: super::read_options(),
            },
            progress: !self.quiet && std::io::stderr().is_terminal(),
        })
    }
}

/// Progress bars on stderr (a bar for a counted stage, a spinner for one
/// step), or nothing.
struct Bars {
    on: bool,
    bar: Option<ProgressBar>,
}

impl Bars {
    fn target(&self) -> ProgressDrawTarget {
        if self.on {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }

    fn spinner(&mut self, prefix: &str, what: &str) {
        self.finish();
        let b = ProgressBar::with_draw_target(None, self.target());
        b.set_style(
            ProgressStyle::with_template("{prefix:>12} {spinner} {elapsed} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b.set_prefix(prefix.to_string());
        b.set_message(what.to_string());
        if self.on {
            b.enable_steady_tick(Duration::from_millis(120));
        }
        self.bar = Some(b);
    }
}

impl Progress for Bars {
    fn begin(&mut self, stage: Stage, items: Option<usize>, what: &str) {
        let Some(len) = items else {
            return self.spinner(stage.as_str(), what);
        };
        self.finish();
        let b = ProgressBar::with_draw_target(Some(len as u64), self.target());
        b.set_style(
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix(what.to_string());
        self.bar = Some(b);
    }

    fn item(&mut self, what: &str, done: bool) {
        if let Some(b) = &self.bar {
            b.set_message(what.to_string());
            if done {
                b.inc(1);
            }
        }
    }

    fn end(&mut self, _stage: Stage, _elapsed_s: f64) {
        self.finish();
    }
}

/// The files the survey reads, as given and as the captures resolve.
fn input_files(a: &SurveyArgs) -> Vec<PathBuf> {
    let extra: Vec<&String> = std::iter::once(&a.catalog)
        .chain(&a.calibration)
        .chain(&a.model)
        .collect();
    let mut files = super::input_files(&a.captures, &extra);
    if let Some(dir) = &a.from_extracts {
        files.extend(extract_files(dir).unwrap_or_default());
    }
    files
}

/// The extracts of `--from-extracts DIR`, in file-name order.
///
/// # Errors
/// [`CliError`] (exit 2) when the folder cannot be listed or holds none.
pub fn extract_files(dir: &str) -> Result<Vec<PathBuf>, CliError> {
    let suffix = crossride::survey::extract::EXTRACT_SUFFIX;
    let list = std::fs::read_dir(dir)
        .map_err(|e| CliError::input(format!("--from-extracts {dir}: {e}")))?;
    let mut files: Vec<PathBuf> = list
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.to_string_lossy().ends_with(suffix))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(CliError::input(format!(
            "--from-extracts {dir}: no *{suffix} file in it (write them with `crossride extract`)"
        )));
    }
    Ok(files)
}

/// Refuse an `--out` the report would damage something in: empty (the
/// working directory, by accident), not a folder, holding an input (the
/// report's `crossings.geojson` would replace a catalogue of that name), or
/// an earlier report without `--force`. Runs before any capture is read, so
/// a refusal costs nothing.
///
/// # Errors
/// [`CliError`] (exit 2) naming the folder and the file.
pub fn check_out(a: &SurveyArgs) -> CliResult {
    if a.out.is_empty() {
        return Err(CliError::input(
            "--out is empty: give the folder for the report files (. for this one)",
        ));
    }
    let dir = Path::new(&a.out);
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!(
            "--out {}: exists and is not a folder",
            a.out
        )));
    }
    let inputs = input_files(a);
    for name in FILES {
        let f = dir.join(name);
        // by inode: a hard link of an input under a report's name
        if let Some(i) = inputs.iter().find(|i| crossride::safe_io::same_file(i, &f)) {
            return Err(CliError::input(format!(
                "--out {}: {} is the input {}: refusing to overwrite an input",
                a.out,
                f.display(),
                i.display()
            )));
        }
    }
    if let Ok(d) = dir.canonicalize() {
        let parent_is_d = |f: &Path| {
            let p = match f.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            p.canonicalize().is_ok_and(|c| c == d)
        };
        // as given and as resolved: a link in the folder, or to a file in it
        let inside =
            |i: &PathBuf| parent_is_d(i) || i.canonicalize().is_ok_and(|c| parent_is_d(&c));
        if let Some(i) = inputs.iter().find(|i| inside(i)) {
            return Err(CliError::input(format!(
                "--out {}: the folder holds the input {}: give the report a folder of its own",
                a.out,
                i.display()
            )));
        }
    }
    if !a.force {
        let earlier: Vec<&str> = FILES
            .into_iter()
            .filter(|n| std::fs::symlink_metadata(dir.join(n)).is_ok())
            .collect();
        if !earlier.is_empty() {
            return Err(CliError::input(format!(
                "--out {}: holds an earlier report ({}): use --force to replace it",
                a.out,
                earlier.join(", ")
            )));
        }
    }
    Ok(())
}

/// Run the whole survey and write the files; the report and the files written.
///
/// # Errors
/// [`CliError`]: exit 2 for an unusable catalogue, calibration file,
/// `--runs`, or an output folder that must not be written ([`check_out`]);
/// exit 1 when the files cannot be written.
pub fn survey(a: &SurveyArgs) -> Result<(Survey, Vec<PathBuf>), CliError> {
    let planned = a.config()?;
    check_out(a)?;
    let mut bars = Bars {
        on: planned.progress,
        bar: None,
    };
    let r = match &a.from_extracts {
        Some(dir) => {
            let files = extract_files(dir)?;
            crossride::survey::run_from_extracts(&planned.survey, &files, &mut bars)
        }
        None => crossride::survey::run(&planned.survey, &mut bars),
    }
    .map_err(CliError::bad_input)?;
    bars.spinner("writing", "report files");
    let files = write_all(std::path::Path::new(&a.out), &r).map_err(CliError::failed)?;
    bars.finish();
    Ok((r, files))
}

fn opt(x: Option<f64>, d: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.d$}"))
}

fn human(r: &Survey, out: &str) -> String {
    let mut s = String::new();
    let ok = r.passes.iter().filter(|p| p.status.is_ok()).count();
    let read = r.captures.iter().filter(|c| c.read).count();
    s += &format!(
        "survey: {} captures ({read} read), {} passes: {ok} ok, {} rejected\n",
        r.captures.len(),
        r.passes.len(),
        r.rejected.len()
    );
    for (why, n) in &r.rejected_by_reason {
        s += &format!("  rejected {why}: {n}\n");
    }
    match (&r.calibration.result, &r.calibration.error) {
        (Some(c), _) => {
            s += &format!(
                "calibration: {} ({} bump passes fitted, {} held out; R² a_wz {})\n",
                r.calibration
                    .file
                    .as_deref()
                    .unwrap_or("fitted to the day's passes"),
                c.fit.passes_fit,
                c.fit.passes_heldout,
                opt(c.fit.r2_awz, 4)
            );
            for n in &c.not_fitted {
                s += &format!("  note: {n}\n");
            }
        }
        (None, e) => s += &format!("calibration: none ({})\n", e.as_deref().unwrap_or("?")),
    }
    s += &format!(
        "{:<6} {:<5} {:<4} {:>7} {:>17} {:>4} {:>4} {:>8} {:>8} {:>8} {:>11} {:>4}\n",
        "id",
        "rated",
        "est",
        "k",
        "k 95 %",
        "used",
        "rej",
        "awz@30",
        "fairly<",
        "little<",
        "step mm",
        "rank"
    );
    for c in &r.crossings {
        let ci = c
            .k_ci95
            .map_or("-".into(), |[a, b]| format!("[{a:.2}, {b:.2}]"));
        let a30 = c
            .model
            .iter()
            .find(|m| m.speed_kmh == 30.0)
            .map(|m| m.awz_advisory_mps2);
        let step = c.panel.as_ref().map_or("-".into(), |p| {
            format!("{:+.0}/{:+.0}", p.start_m * 1e3, p.end_m * 1e3)
        });
        s += &format!(
            "{:<6} {:<5} {:<4} {:>7} {:>17} {:>4} {:>4} {:>8} {:>8} {:>8} {:>11} {:>4}\n",
            c.id,
            c.rated_severity.map_or("-", |s| s.as_str()),
            c.estimated_severity.map_or("-", |s| s.as_str()),
            opt(c.k, 3),
            ci,
            c.passes_used,
            c.passes_rejected,
            opt(a30, 3),
            opt(c.advisory_kmh.fairly_uncomfortable_kmh, 1),
            opt(c.advisory_kmh.a_little_uncomfortable_kmh, 1),
            step,
            c.priority_rank
        );
    }
    s += "(awz@30 and advisory: the calibrated model's mean (k and the panel's steps); advisory = highest km/h at which it stays below 0.9 (fairly) / 0.565 (a little) m/s², 50 = at least 50, - = not even at 10; step mm: the panel's level against the road at the edge met first along the road bearing / at the other, fitted)\n";
    match &r.diagnosis.result {
        Some(d) => s += &format!("diagnosis: cause {}\n", d.cause_name()),
        None => s += &format!("{}\n", r.diagnosis.reason.as_deref().unwrap_or("")),
    }
    if !r.never_driven.is_empty() {
        s += &format!("never driven: {}\n", r.never_driven.join(", "));
    }
    for m in &r.missing {
        s += &format!("missing {} {}: {}\n", m.what, m.which, m.why);
    }
    let t: Vec<String> = r
        .timings_s
        .iter()
        .map(|(k, v)| format!("{k} {v:.2}"))
        .collect();
    s += &format!("time, s: {}\n", t.join(", "));
    s += &format!("wrote {out}/ ({})\n", FILES.join(", "));
    s
}

fn json_summary(r: &Survey, files: &[PathBuf]) -> serde_json::Value {
    let ok = r.passes.iter().filter(|p| p.status.is_ok()).count();
    serde_json::json!({
        "complete": r.complete,
        "exit_code": if r.complete { 0 } else { 3 },
        "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "captures": r.captures.iter().map(|c| serde_json::json!({
            "path": c.path, "read": c.read, "error": c.error,
            "damage_entries": c.summary.as_ref().map_or(0, |s| s.damage.len()),
            "passes_damaged_input": c.summary.as_ref().map_or(0, |s| s.passes_damaged_input),
        })).collect::<Vec<_>>(),
        "passes_ok": ok,
        "passes_rejected": r.rejected.len(),
        "rejected_by_reason": r.rejected_by_reason,
        "calibration": {"source": r.calibration.source, "error": r.calibration.error},
        "crossings": r.crossings.iter().map(|c| serde_json::json!({
            "id": c.id, "rated_severity": c.rated_severity, "estimated_severity": c.estimated_severity,
            "k": c.k, "k_ci95": c.k_ci95, "advisory_kmh": c.advisory_kmh, "priority_rank": c.priority_rank,
        })).collect::<Vec<_>>(),
        "diagnosis": {"available": r.diagnosis.available, "reason": r.diagnosis.reason},
        "never_driven": r.never_driven,
        "unreached": r.unreached,
        "missing": r.missing,
    })
}

/// `crossride survey`.
pub fn run_survey(a: SurveyArgs) -> CliResult {
    let (r, files) = survey(&a)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json_summary(&r, &files)).map_err(CliError::failed)?
        );
    } else {
        print!("{}", human(&r, &a.out));
    }
    if r.complete {
        Ok(())
    } else {
        let what: Vec<String> = r
            .missing
            .iter()
            .map(|m| format!("{} {}", m.what, m.which))
            .collect();
        Err(CliError::partial(format!(
            "partial survey: missing {}",
            what.join(", ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use crossride::vehicle::extended::Extension;

    #[derive(Debug, Parser)]
    struct Wrap {
        #[command(flatten)]
        args: SurveyArgs,
    }

    #[test]
    fn arguments_become_the_config() {
        let w = Wrap::try_parse_from([
            "survey",
            "a.mcap",
            "b",
            "--catalog",
            "c.geojson",
            "--out",
            "r",
            "--quiet",
            "--runs",
            "50",
        ])
        .unwrap();
        let cfg = w.args.config().unwrap();
        assert_eq!(w.args.captures, ["a.mcap", "b"]);
        assert_eq!(cfg.survey.model.runs, 50);
        assert!(!cfg.progress, "--quiet hides the bars");
        let w =
            Wrap::try_parse_from(["survey", "a", "--catalog", "c", "--out", "r", "--runs", "2"])
                .unwrap();
        assert_eq!(w.args.config().unwrap_err().code, 2);
        assert!(Wrap::try_parse_from(["survey", "a", "--catalog", "c"]).is_err());
        let w = Wrap::try_parse_from([
            "survey",
            "a",
            "--catalog",
            "c",
            "--out",
            "r",
            "--model",
            "bogus:1",
        ])
        .unwrap();
        assert_eq!(w.args.config().unwrap_err().code, 2, "unknown model");
        let w = Wrap::try_parse_from([
            "survey",
            "a",
            "--catalog",
            "c",
            "--out",
            "r",
            "--model",
            "damper_asymmetry:3",
        ])
        .unwrap();
        assert_ne!(
            w.args.config().unwrap().survey.calibrate.model,
            Extension::None
        );
    }
}
