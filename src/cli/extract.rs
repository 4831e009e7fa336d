//! `extract`: the survey's map step. Each capture is read, its passes
//! found, and its pass extract (`NAME.extract.mcap`: the passes, the
//! capture's entry and the stretches of record the calibration and the
//! diagnosis read) written into `--out`; `survey --from-extracts` is the
//! reduce over any number of them, wherever they were made.
//!
//! Exit 0 when every extract was written from a whole capture, 3 when a
//! capture was unreadable or damaged (its extract is still written: the
//! reduce reports it as `survey` would), 2 for unusable arguments or
//! outputs, 1 when a file cannot be written.
use super::{CliError, CliResult};
use clap::Args;
use crossride::survey::extract::{self, EXTRACT_SUFFIX};
use std::path::{Path, PathBuf};

/// Arguments of `crossride extract`.
#[derive(Debug, Args)]
pub struct ExtractArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(required = true)]
    pub captures: Vec<String>,
    /// The GeoJSON catalogue of crossings and bumps (the reduce must be
    /// given the same file).
    #[arg(long)]
    pub catalog: String,
    /// Folder for the extracts (created if missing).
    #[arg(long)]
    pub out: String,
    /// Replace extracts already in `--out` (each atomically).
    #[arg(long)]
    pub force: bool,
    /// One JSON line per extract on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The extract's file name: the capture's name less its format's suffix.
pub fn extract_name(capture: &str) -> String {
    let name = Path::new(capture)
        .file_name()
        .map_or_else(|| capture.to_string(), |n| n.to_string_lossy().into_owned());
    let stem = [".accel.csv", ".mcap", ".csv", ".zip"]
        .iter()
        .find_map(|s| name.strip_suffix(s))
        .unwrap_or(&name);
    format!("{stem}{EXTRACT_SUFFIX}")
}

/// Where each capture's extract goes, refused before anything is read when
/// two captures would share one, a target is an input, or one exists
/// without `--force`.
fn targets(a: &ExtractArgs) -> Result<Vec<PathBuf>, CliError> {
    let dir = Path::new(&a.out);
    if a.out.is_empty() || (dir.exists() && !dir.is_dir()) {
        return Err(CliError::input(format!(
            "--out {:?}: give a folder for the extracts",
            a.out
        )));
    }
    let inputs = super::input_files(&a.captures, &[&a.catalog]);
    let mut out: Vec<PathBuf> = Vec::new();
    for c in &a.captures {
        let t = dir.join(extract_name(c));
        if let Some(i) = out.iter().position(|o| o == &t) {
            return Err(CliError::input(format!(
                "{c} and {} would both write {}: give them folders of their own",
                a.captures[i],
                t.display()
            )));
        }
        if let Some(i) = inputs.iter().find(|i| crossride::safe_io::same_file(i, &t)) {
            return Err(CliError::input(format!(
                "{}: is the input {}: refusing to overwrite an input",
                t.display(),
                i.display()
            )));
        }
        if !a.force && std::fs::symlink_metadata(&t).is_ok() {
            return Err(CliError::input(format!(
                "{}: exists: use --force to replace it",
                t.display()
            )));
        }
        out.push(t);
    }
    Ok(out)
}

/// `crossride extract`.
pub fn run_extract(a: ExtractArgs) -> CliResult {
    let targets = targets(&a)?;
    let (catalog, crc) = extract::read_catalog(&a.catalog).map_err(CliError::bad_input)?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| CliError::failure(format!("--out {}: {e}", a.out)))?;
    let mut partial = Vec::new();
    for (c, t) in a.captures.iter().zip(&targets) {
        let x = extract::map(c, &super::read_options(), &catalog, crc);
        extract::write(&x, t).map_err(CliError::failed)?;
        let damaged = x
            .entry
            .summary
            .as_ref()
            .is_some_and(|s| s.damage.iter().any(|e| e.costs()));
        if let Some(e) = &x.entry.error {
            partial.push(format!("{c}: {e}"));
        } else if damaged {
            partial.push(format!("{c}: input damaged (its ledger is in the extract)"));
        }
        let kept_s = x
            .record
            .as_ref()
            .map_or(0.0, |r| r.samples() as f64 / r.rate_hz());
        if a.json {
            let line = serde_json::json!({
                "capture": c, "extract": t.display().to_string(), "read": x.entry.read,
                "error": x.entry.error, "passes": x.passes.len(),
                "duration_s": x.entry.duration_s, "kept_s": kept_s,
            });
            println!("{line}");
        } else {
            println!(
                "{c}: {} passes, {kept_s:.0} s of {} s kept -> {}",
                x.passes.len(),
                x.entry.duration_s.map_or("?".into(), |d| format!("{d:.0}")),
                t.display()
            );
        }
    }
    if partial.is_empty() {
        Ok(())
    } else {
        Err(CliError::partial(partial.join("; ")))
    }
}
