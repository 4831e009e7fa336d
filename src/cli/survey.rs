//! `survey`: one command over a field day's captures: read, find passes,
//! calibrate (or load a calibration), model every crossing, diagnose, and
//! write `report.json`, `passes.csv`, `crossings.csv`, `crossings.geojson`
//! and `report.html` into `--out`.
//!
//! Exit 0 when complete, 3 when partial (a capture unreadable or damaged, a
//! place never driven, a severity without passes, no calibration, a real
//! diagnosis failure: the report says what and why), 2 for unusable
//! arguments.
use super::{CliError, CliResult};
use clap::Args;
use crossride::calibrate::calibration::{calibrate, CalibrateConfig, Calibration, CaptureData};
use crossride::capture::Capture;
use crossride::diagnose::{diagnose, DiagnoseConfig};
use crossride::places::{analyze, unreached, CaptureSummary, Catalog, PassConfig, PassRecord};
use crossride::report::files::{write_all, FILES};
use crossride::report::survey::{
    bump_traces, crossing_reports, never_driven, rank, refit_roughness, rejected, CalibrationEntry,
    CaptureEntry, DiagnosisEntry, Missing, ModelConfig, RefitConfig, Rules, SurveyReport, FORMAT,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `crossride survey`.
#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(required = true)]
    pub captures: Vec<String>,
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

/// What the arguments ask for, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyConfig {
    /// Model curves.
    pub model: ModelConfig,
    /// Calibration (when fitted).
    pub calibrate: CalibrateConfig,
    /// Diagnosis.
    pub diagnose: DiagnoseConfig,
    /// Draw progress bars?
    pub progress: bool,
}

impl SurveyArgs {
    /// The library configuration.
    ///
    /// # Errors
    /// [`CliError`] (exit 2) for fewer than 4 runs.
    pub fn config(&self) -> Result<SurveyConfig, CliError> {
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
        Ok(SurveyConfig {
            model: ModelConfig {
                runs: self.runs,
                seed: self.seed,
            },
            calibrate,
            diagnose: DiagnoseConfig {
                seed: self.seed,
                ..DiagnoseConfig::default()
            },
            progress: !self.quiet && std::io::stderr().is_terminal(),
        })
    }
}

/// Progress bars on stderr, or nothing.
struct Bars {
    on: bool,
}

impl Bars {
    fn bar(&self, len: usize, what: &str) -> ProgressBar {
        let b = ProgressBar::with_draw_target(Some(len as u64), self.target());
        b.set_style(
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix(what.to_string());
        b
    }

    fn spinner(&self, what: &str) -> ProgressBar {
        let b = ProgressBar::with_draw_target(None, self.target());
        b.set_style(
            ProgressStyle::with_template("{prefix:>12} {spinner} {elapsed} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b.set_prefix(what.to_string());
        if self.on {
            b.enable_steady_tick(Duration::from_millis(120));
        }
        b
    }

    fn target(&self) -> ProgressDrawTarget {
        if self.on {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        }
    }
}

/// Wall-clock seconds per stage, for the report.
struct Clock {
    last: std::time::Instant,
    laps: std::collections::BTreeMap<String, f64>,
}

impl Default for Clock {
    fn default() -> Self {
        Clock {
            last: std::time::Instant::now(),
            laps: Default::default(),
        }
    }
}

impl Clock {
    fn lap(&mut self, name: &str) {
        let now = std::time::Instant::now();
        self.laps
            .insert(name.into(), (now - self.last).as_secs_f64());
        self.last = now;
    }
}

fn duration_s(c: &Capture) -> Option<f64> {
    (c.meta.sample_rate_hz > 0.0).then(|| c.samples() as f64 / c.meta.sample_rate_hz)
}

/// Read every capture and find its passes; an unreadable one is an entry
/// with its error.
fn read_all(
    paths: &[String],
    catalog: &Catalog,
    bars: &Bars,
) -> (Vec<(Capture, Vec<PassRecord>)>, Vec<CaptureEntry>) {
    let pb = bars.bar(paths.len(), "captures");
    let mut caps = Vec::new();
    let mut entries = Vec::new();
    for path in paths {
        pb.set_message(format!("reading {path}"));
        match crossride::capture::read(path) {
            Ok(cap) => {
                pb.set_message(format!("passes in {path}"));
                let (passes, summary) = analyze(&cap, catalog, &PassConfig::default());
                entries.push(CaptureEntry {
                    path: path.clone(),
                    read: true,
                    error: summary.error.clone(),
                    duration_s: duration_s(&cap),
                    summary: Some(summary),
                });
                caps.push((cap, passes));
            }
            Err(e) => entries.push(CaptureEntry {
                path: path.clone(),
                read: false,
                error: Some(e.to_string()),
                duration_s: None,
                summary: None,
            }),
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    (caps, entries)
}

fn calibration_entry(
    a: &SurveyArgs,
    given: Option<Calibration>,
    data: &[CaptureData],
    catalog: &Catalog,
    cfg: &SurveyConfig,
    bars: &Bars,
) -> CalibrationEntry {
    if let Some(mut c) = given {
        if a.model.is_some() {
            c.model = Some(cfg.calibrate.model.clone());
        }
        let sp = bars.spinner("roughness");
        sp.set_message("k per crossing with the given vehicle");
        let refit = RefitConfig {
            mc_runs: cfg.calibrate.mc_runs,
            bootstrap: cfg.calibrate.bootstrap,
            seed: cfg.calibrate.seed,
        };
        let r = refit_roughness(data, catalog, &c, &refit);
        sp.finish_and_clear();
        return match r {
            Ok(c) => CalibrationEntry {
                source: "file".into(),
                file: a.calibration.clone(),
                error: None,
                result: Some(c),
            },
            Err(e) => CalibrationEntry {
                source: "file".into(),
                file: a.calibration.clone(),
                error: Some(format!("k not refitted to the surveyed passes: {e}")),
                result: Some(c),
            },
        };
    }
    let sp = bars.spinner("calibration");
    sp.set_message("vehicle fit on the bump passes, k per crossing");
    let r = calibrate(data, catalog, &cfg.calibrate);
    sp.finish_and_clear();
    match r {
        Ok(c) => CalibrationEntry {
            source: "fitted".into(),
            file: None,
            error: None,
            result: Some(c),
        },
        Err(e) => CalibrationEntry {
            source: "none".into(),
            file: None,
            error: Some(e.to_string()),
            result: None,
        },
    }
}

fn diagnosis_entry(
    data: &[CaptureData],
    catalog: &Catalog,
    cal: Option<&Calibration>,
    cfg: &SurveyConfig,
    bars: &Bars,
) -> DiagnosisEntry {
    let sp = bars.spinner("diagnosis");
    let r = diagnose(data, catalog, cal, &cfg.diagnose);
    sp.finish_and_clear();
    match r {
        Ok(d) => DiagnosisEntry {
            available: true,
            reason: None,
            failure: false,
            result: Some(d),
        },
        Err(e) => DiagnosisEntry {
            available: false,
            reason: Some(format!("diagnosis not available: {e}")),
            failure: true,
            result: None,
        },
    }
}

fn missing_of(r: &SurveyReport) -> Vec<Missing> {
    let m = |what: &str, which: &str, why: String| Missing {
        what: what.into(),
        which: which.into(),
        why,
    };
    let mut out = Vec::new();
    for c in &r.captures {
        if let Some(e) = &c.error {
            let why = if c.read {
                format!("no pass could be searched: {e}")
            } else {
                format!("could not be read: {e}")
            };
            out.push(m("capture", &c.path, why));
        }
        // Damage that cost nothing (a summary replaced by a scan) is in the
        // ledger but leaves the survey complete.
        if let Some(s) = c
            .summary
            .as_ref()
            .filter(|s| s.damage.iter().any(|e| e.costs()))
        {
            out.push(m("damage", &c.path, damage_why(s)));
        }
    }
    for id in &r.never_driven {
        let closest = r
            .unreached
            .iter()
            .find(|u| &u.place_id == id)
            .and_then(|u| Some((u.closest_m?, u.capture.as_deref()?)));
        let why = match closest {
            Some((d, c)) => format!(
                "no pass in any capture: the place was never driven (or its GPS track missed it); the closest the drive came is {d:.0} m ({c})"
            ),
            None => "no pass in any capture: the place was never driven (or its GPS track missed it)".into(),
        };
        out.push(m("place", id, why));
    }
    if let (Some(_), Some(e)) = (&r.calibration.result, &r.calibration.error) {
        out.push(m("calibration", "k refit", e.clone()));
    }
    match &r.calibration.result {
        Some(cal) => {
            for s in crossride::places::Severity::ALL {
                if !cal.roughness.contains_key(&s) {
                    out.push(m(
                        "severity",
                        s.as_str(),
                        format!("no usable pass over a crossing rated {s}: its k is not fitted"),
                    ));
                }
            }
        }
        None => out.push(m(
            "calibration",
            "vehicle and k",
            r.calibration
                .error
                .clone()
                .unwrap_or_else(|| "not fitted".into()),
        )),
    }
    for c in r.crossings.iter().filter(|c| c.model.is_empty()) {
        out.push(m("model", &c.id, c.notes.join("; ")));
    }
    if r.diagnosis.failure {
        let why = r.diagnosis.reason.clone().unwrap_or_default();
        out.push(m("diagnosis", "diagnosis", why));
    }
    out
}

/// Why a damaged capture makes the survey partial: its ledger's totals,
/// the passes it touches, and its first entries.
fn damage_why(s: &CaptureSummary) -> String {
    let mut why = format!(
        "input damaged: {}; {} passes flagged damaged_input",
        s.damage_phrase(),
        s.passes_damaged_input
    );
    const SHOWN: usize = 3;
    for e in s.damage.iter().filter(|e| e.costs()).take(SHOWN) {
        why += &format!("; {}", e.human());
    }
    let n = s.damage.iter().filter(|e| e.costs()).count();
    if n > SHOWN {
        why += &format!(
            "; and {} more (report.json captures[].summary.damage)",
            n - SHOWN
        );
    }
    why
}

/// The files the survey reads, as given and as the captures resolve.
fn input_files(a: &SurveyArgs) -> Vec<PathBuf> {
    let extra: Vec<&String> = std::iter::once(&a.catalog)
        .chain(&a.calibration)
        .chain(&a.model)
        .collect();
    super::input_files(&a.captures, &extra)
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
/// [`CliError`] (exit 2) for an unusable catalogue, calibration file,
/// `--runs`, or an output folder that cannot or must not be written
/// ([`check_out`]).
pub fn survey(a: &SurveyArgs) -> Result<(SurveyReport, Vec<PathBuf>), CliError> {
    let cfg = a.config()?;
    check_out(a)?;
    let bars = Bars { on: cfg.progress };
    let catalog = Catalog::read(&a.catalog).map_err(CliError::bad_input)?;
    let given = match &a.calibration {
        Some(f) => Some(Calibration::load(f).map_err(CliError::bad_input)?),
        None => None,
    };
    let mut clock = Clock::default();
    let (caps, captures) = read_all(&a.captures, &catalog, &bars);
    clock.lap("read_and_passes");
    let data = CaptureData::pairs(&caps);
    let passes: Vec<PassRecord> = caps.iter().flat_map(|(_, p)| p.iter().cloned()).collect();
    let calibration = calibration_entry(a, given, &data, &catalog, &cfg, &bars);
    clock.lap("calibration");
    let cal = calibration.result.as_ref();
    let n = catalog
        .places
        .iter()
        .filter(|p| p.place_type() == crossride::places::PlaceType::Crossing)
        .count();
    let pb = bars.bar(n, "crossings");
    let mut crossings = crossing_reports(&catalog, &passes, cal, &cfg.model, &|id| {
        pb.set_message(format!("model of {id}"));
        pb.inc(1);
    });
    pb.finish_and_clear();
    clock.lap("crossing_models");
    let priority = rank(&mut crossings);
    let traces = cal.map_or(Vec::new(), |c| bump_traces(&data, &catalog, c, 4, 4));
    clock.lap("bump_traces");
    let diagnosis = diagnosis_entry(&data, &catalog, cal, &cfg, &bars);
    clock.lap("diagnosis");
    let (rej, by_reason) = rejected(&passes);
    let summaries: Vec<CaptureSummary> =
        captures.iter().filter_map(|c| c.summary.clone()).collect();
    let unreached = unreached(&catalog, &passes, &summaries);
    let mut r = SurveyReport {
        format: FORMAT.into(),
        catalog: a.catalog.clone(),
        complete: false,
        captures,
        never_driven: never_driven(&catalog, &passes),
        unreached,
        passes,
        rejected: rej,
        rejected_by_reason: by_reason,
        calibration,
        crossings,
        priority,
        bump_traces: traces,
        diagnosis,
        missing: Vec::new(),
        rules: Rules::default(),
        timings_s: clock.laps.clone(),
    };
    r.missing = missing_of(&r);
    r.complete = r.missing.is_empty();
    clock.lap("assembly");
    r.timings_s = clock.laps.clone();
    let sp = bars.spinner("writing");
    let files = write_all(std::path::Path::new(&a.out), &r).map_err(CliError::failed)?;
    sp.finish_and_clear();
    Ok((r, files))
}

fn opt(x: Option<f64>, d: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.d$}"))
}

fn human(r: &SurveyReport, out: &str) -> String {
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
        "model f/l",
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
            .map(|m| m.awz_advisory);
        let model_adv = format!(
            "{}/{}",
            opt(c.advisory_model_kmh.fairly_uncomfortable, 0),
            opt(c.advisory_model_kmh.a_little_uncomfortable, 0)
        );
        s += &format!(
            "{:<6} {:<5} {:<4} {:>7} {:>17} {:>4} {:>4} {:>8} {:>8} {:>8} {:>11} {:>4}\n",
            c.id,
            c.rated_severity.as_deref().unwrap_or("-"),
            c.estimated_severity.as_deref().unwrap_or("-"),
            opt(c.k, 3),
            ci,
            c.passes_used,
            c.passes_rejected,
            opt(a30, 3),
            opt(c.advisory_kmh.fairly_uncomfortable, 1),
            opt(c.advisory_kmh.a_little_uncomfortable, 1),
            model_adv,
            c.priority_rank
        );
    }
    s += "(awz@30 and advisory: the higher of the model's mean and the measured mean at each speed; advisory = highest km/h at which it stays below 0.9 (fairly) / 0.565 (a little) m/s², 50 = at least 50, - = not even at 10; model f/l: the model's mean alone)\n";
    match &r.diagnosis.result {
        Some(d) => s += &format!("diagnosis: cause {}\n", d.cause),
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

fn json_summary(r: &SurveyReport, files: &[PathBuf]) -> serde_json::Value {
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
        assert_eq!(cfg.model.runs, 50);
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
        assert_ne!(w.args.config().unwrap().calibrate.model, Extension::None);
    }
}
