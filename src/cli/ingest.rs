//! `info` and `convert`: their arguments turned into library calls on
//! [`crossride::capture`] (`gps` lives in `gps.rs`, with the NMEA layer).
use super::{CliError, CliResult};
use clap::Args;
use crossride::capture::{self, CapturePath, DefectKind, Info, McapCompression, McapWriteOptions};
use crossride::safe_io;
use std::path::{Path, PathBuf};

/// Arguments of `crossride info`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 the summary was printed (also for a truncated or \
corrupt capture: reporting its damage, under warnings, is the job of info); \
2 unusable input (no such file, not a capture)."
)]
pub struct InfoArgs {
    /// An `.mcap` file, a `NAME.accel.csv` path, or the `NAME` stem.
    pub capture: String,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `crossride convert`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 converted; 2 unusable input or output (no such \
input, output directory missing, output is the input or a link to it, output exists without \
--force); 1 the output could not be written (an I/O error); 3 partial: the input was damaged (truncated, corrupt chunks skipped), the output holds \
only what was readable and the damage is listed on stderr (and under \"warnings\" with --json). \
Outputs are written to a temporary beside them and renamed into place: a failed write leaves \
no partial file."
)]
pub struct ConvertArgs {
    /// Input capture.
    pub input: String,
    /// Output capture (`.mcap`, or a CSV `NAME` / `NAME.accel.csv`).
    pub output: String,
    /// MCAP chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    pub compression: String,
    /// Overwrite an existing output (never the input itself).
    #[arg(long)]
    pub force: bool,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `crossride info`.
pub fn run_info(a: InfoArgs) -> CliResult {
    let cap = super::read_capture(&a.capture)?;
    let info = capture::info(&cap);
    if a.json {
        let text = serde_json::to_string_pretty(&info).map_err(CliError::failed)?;
        emit(&format!("{text}\n"));
    } else {
        emit(&human_info(&info));
    }
    Ok(())
}

/// Print to stdout; a closed pipe (`| head`) is not an error worth a panic.
fn emit(s: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(s.as_bytes());
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// The human form of `info`.
pub fn human_info(i: &Info) -> String {
    let mut s = String::new();
    s.push_str(&format!("{} ({})\n", i.source, i.format));
    s.push_str(&format!(
        "  {} samples/channel at {} Hz, {:.3} s, logger start {}\n",
        i.samples, i.sample_rate_hz, i.duration_s, i.logger_start_utc
    ));
    s.push_str(&format!(
        "  dropouts: {} ({} samples lost); clipped: {}; truncated: {}\n",
        i.dropouts,
        i.dropped_samples,
        i.clipped,
        if i.truncated { "yes" } else { "no" }
    ));
    for c in &i.channels {
        s.push_str(&format!(
            "  {:<5} static level {} m/s², clipped {}, {} mV/g, zero-g {} V\n",
            c.name,
            opt(c.static_level_mps2, 3),
            c.clipped,
            opt(c.sensitivity_mv_per_g, 1),
            opt(c.zero_g_v, 4)
        ));
    }
    let g = &i.gps;
    let kinds: Vec<String> = g.by_kind.iter().map(|(k, n)| format!("{k} {n}")).collect();
    s.push_str(&format!(
        "  gps: {} sentences ({}), {} bad checksum, {} truncated; {} fixes, {} valid, {} .. {}, {:.0} m driven\n",
        g.sentences,
        kinds.join(", "),
        g.bad_checksum,
        g.truncated,
        g.fixes,
        g.valid_fixes,
        g.first_utc.as_deref().unwrap_or("-"),
        g.last_utc.as_deref().unwrap_or("-"),
        g.distance_m
    ));
    for (reason, n) in &g.dropped {
        s.push_str(&format!("    dropped {n}: {reason}\n"));
    }
    for [a, b] in &g.gaps {
        s.push_str(&format!("    gps gap {a} .. {b}\n"));
    }
    if let Some(o) = &i.origin {
        s.push_str(&format!("  read as {}", o.format));
        if let Some(g) = &o.gps_file {
            s.push_str(&format!(", GPS from {g}"));
        }
        s.push('\n');
        if let Some(v) = &o.vertical {
            s.push_str(&format!(
                "  vertical: gravity nearest {} ({:.1}° off it); {} stretch(es) of the device still in its holder, moved up to {:.1}°; the {} s specific force tilted up to {:.1}° (turns, braking: not followed)\n",
                v.nearest_axis, v.tilt_deg, v.stretches, v.moved_deg,
                crossride::capture::foreign::to_capture::GRAVITY_WINDOW_S,
                v.largest_block_tilt_deg
            ));
            s.push_str(&format!("    how: {}\n", v.method));
        }
        if let Some(t) = &o.timing {
            s.push_str(&format!(
                "  clock: {} samples, median step {:.2} ms, jitter {:.3} ms (std), largest {:.2} ms, {} gaps; {} Hz: {}\n",
                t.samples,
                1e3 * t.median_step_s,
                1e3 * t.jitter_std_s,
                1e3 * t.max_step_s,
                t.gaps,
                t.rate_hz,
                t.method
            ));
        }
        for n in &o.notes {
            s.push_str(&format!("  note: {n}\n"));
        }
    }
    for w in &i.warnings {
        s.push_str(&format!("  warning: {w}\n"));
    }
    s
}

/// Validated `convert` configuration.
#[derive(Debug, PartialEq)]
pub struct ConvertPlan {
    /// Input capture argument.
    pub input: String,
    /// Output in its resolved form.
    pub output: CapturePath,
    /// MCAP options (when writing MCAP).
    pub mcap: McapWriteOptions,
}

/// Turn `convert` arguments into a plan.
pub fn convert_plan(a: &ConvertArgs) -> Result<ConvertPlan, CliError> {
    let compression = match a.compression.as_str() {
        "zstd" => McapCompression::Zstd,
        "lz4" => McapCompression::Lz4,
        "none" => McapCompression::None,
        other => {
            return Err(CliError::input(format!(
                "--compression {other:?}: expected zstd, lz4 or none"
            )))
        }
    };
    let output = if a.output.ends_with(".mcap") {
        CapturePath::Mcap(a.output.clone())
    } else {
        let stem = a.output.strip_suffix(".accel.csv").unwrap_or(&a.output);
        CapturePath::CsvStem(stem.to_string())
    };
    Ok(ConvertPlan {
        input: a.input.clone(),
        output,
        mcap: McapWriteOptions {
            compression,
            ..Default::default()
        },
    })
}

/// The files a capture path names: the `.mcap`, or the CSV pair.
fn files_of(p: &CapturePath) -> Vec<PathBuf> {
    match p {
        CapturePath::Mcap(f) => vec![PathBuf::from(f)],
        CapturePath::CsvStem(s) => vec![
            PathBuf::from(format!("{s}.accel.csv")),
            PathBuf::from(format!("{s}.gps.nmea")),
        ],
    }
}

/// Where a file is, with `..` and links resolved, whether or not it exists
/// (its parent must).
fn resolved(f: &Path) -> Option<PathBuf> {
    if let Ok(c) = f.canonicalize() {
        return Some(c);
    }
    let parent = match f.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(parent.canonicalize().ok()?.join(f.file_name()?))
}

/// Refuse an output whose directory is missing, that is (a file of) the
/// input (by path, symlinks resolved, or by device and inode, hard links
/// included: `--force` never allows it), or that exists when `--force` was
/// not given.
pub fn check_output(input: &[PathBuf], output: &CapturePath, force: bool) -> CliResult {
    let inputs: Vec<(PathBuf, PathBuf)> = input
        .iter()
        .cloned()
        .filter_map(|f| Some((f.canonicalize().ok()?, f)))
        .collect();
    for out in files_of(output) {
        let Some(out_at) = resolved(&out) else {
            let dir = out.parent().map_or(".".into(), |p| p.display().to_string());
            return Err(CliError::input(format!(
                "{}: output directory {dir} does not exist",
                out.display()
            )));
        };
        if let Some((_, inp)) = inputs.iter().find(|(c, _)| *c == out_at) {
            return Err(CliError::input(format!(
                "output {} is the input {} (both are {}): refusing to overwrite the input",
                out.display(),
                inp.display(),
                out_at.display()
            )));
        }
        // a hard link has its own path: only the inode gives it away
        if let Some((_, inp)) = inputs.iter().find(|(_, f)| safe_io::same_file(f, &out)) {
            return Err(CliError::input(format!(
                "output {} is the input {} (the same file, by a hard link): refusing to overwrite the input",
                out.display(),
                inp.display()
            )));
        }
        if out.exists() && !force {
            return Err(CliError::input(format!(
                "{}: output exists (use --force to overwrite it)",
                out.display()
            )));
        }
    }
    Ok(())
}

/// Every report of data lost in the input (truncation, skipped chunks and
/// messages), then the logger's dropouts (converted as recorded).
fn damage_and_dropouts(cap: &capture::Capture) -> (Vec<String>, Vec<String>) {
    let dropouts = cap
        .defects
        .iter()
        .filter_map(|d| match &d.kind {
            DefectKind::Dropout {
                from_s,
                to_s,
                missing,
            } => Some(format!(
                "{}: {}: dropout, {missing} samples missing between t_s={from_s:.3} and t_s={to_s:.3}",
                d.file, d.position
            )),
            _ => None,
        })
        .collect();
    (capture::damage_warnings(cap), dropouts)
}

/// `crossride convert`.
///
/// # Errors
/// Exit 2 for unusable input or an output refused before reading (see
/// [`check_output`]), 1 when writing the output fails, exit 3 (after
/// writing) when the input was damaged and data was lost.
pub fn run_convert(a: ConvertArgs) -> CliResult {
    let plan = convert_plan(&a)?;
    // a source in another format (a folder, a zip, a bag) is its own path
    let input = match capture::resolve(&plan.input) {
        Ok(p) => files_of(&p),
        Err(_) if capture::foreign::files::is_foreign(&plan.input) => {
            vec![PathBuf::from(&plan.input)]
        }
        Err(e) => return Err(CliError::bad_input(e)),
    };
    check_output(&input, &plan.output, a.force)?;
    let cap = super::read_capture(&plan.input)?;
    if let (Some(o), true) = (&cap.origin, cap.seat.is_none() || cap.floor.is_none()) {
        let has = match (&cap.seat, &cap.floor) {
            (Some(_), _) => "one accelerometer (taken as the seat)",
            (_, Some(_)) => "one accelerometer (taken as the floor)",
            _ => "no accelerometer",
        };
        return Err(CliError::input(format!(
            "{}: a {} source with {has}: the documented capture format holds both channels, and a capture without them cannot be written yet",
            plan.input, o.format
        )));
    }
    let written = match &plan.output {
        CapturePath::Mcap(p) => {
            capture::write_mcap(&cap, p.as_ref(), &plan.mcap).map_err(CliError::failed)?;
            vec![p.clone()]
        }
        CapturePath::CsvStem(s) => {
            let (x, y) = capture::write_csv(&cap, s.as_ref()).map_err(CliError::failed)?;
            vec![x, y]
        }
    };
    let (mut damage, dropouts) = damage_and_dropouts(&cap);
    if matches!(plan.output, CapturePath::CsvStem(_)) {
        // a CSV pair has no place for other topics: say what stays behind
        for f in &cap.foreign {
            damage.push(format!(
                "{}: topic {} ({} messages) not written: a CSV pair cannot hold it",
                plan.input,
                f.topic,
                f.messages.len()
            ));
        }
    }
    let warnings: Vec<&String> = damage.iter().chain(&dropouts).collect();
    if a.json {
        let v = serde_json::json!({
            "input": plan.input,
            "format": cap.format,
            "written": written,
            "samples": cap.samples(),
            "sentences": cap.nmea.len(),
            "truncated": cap.truncated,
            "damaged": !damage.is_empty(),
            "damage": cap.damage,
            "damage_totals": capture::damage::totals(&cap.damage),
            "foreign_topics_kept": if matches!(plan.output, CapturePath::Mcap(_)) { cap.foreign.len() } else { 0 },
            "warnings": warnings,
        });
        emit(&format!("{v}\n"));
    } else {
        emit(&format!(
            "{} ({}, {} samples, {} sentences) -> {}\n",
            plan.input,
            cap.format,
            cap.samples(),
            cap.nmea.len(),
            written.join(" + ")
        ));
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if damage.is_empty() {
        Ok(())
    } else {
        Err(CliError::partial(format!(
            "{}: input damaged or not all of it written ({} report(s) above): {} hold(s) only what was readable",
            plan.input,
            damage.len(),
            written.join(" + ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct T {
        #[command(flatten)]
        c: ConvertArgs,
    }

    #[test]
    fn convert_arguments_become_a_plan() {
        let t = T::try_parse_from(["x", "a.mcap", "out/b.accel.csv"]).unwrap();
        let p = convert_plan(&t.c).unwrap();
        assert_eq!(p.output, CapturePath::CsvStem("out/b".into()));
        let t = T::try_parse_from(["x", "a", "b.mcap", "--compression", "lz4"]).unwrap();
        let p = convert_plan(&t.c).unwrap();
        assert_eq!(p.mcap.compression, McapCompression::Lz4);
        let t = T::try_parse_from(["x", "a", "b.mcap", "--compression", "xz"]).unwrap();
        assert!(convert_plan(&t.c).is_err());
    }
}
