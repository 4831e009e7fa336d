//! `passes`: every pass of the captures through the catalogue's places.
use super::{CliError, CliResult};
use clap::Args;
use crossride::places::table::fixed_or_empty;
use crossride::places::{analyze, unreached, CaptureSummary, Catalog, PassConfig, PassReport};

/// Arguments of `crossride passes`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit codes: 0 every capture was read whole and searched; 2 unusable \
input (catalogue, --max-hdop, a --parquet path that is an input or whose folder is \
missing, or no capture could be read); 1 the --parquet file could not be written; 3 partial result: a capture \
could not be read, or a capture's input was damaged (its damage ledger has an entry that \
cost samples or sentences or left some suspect: listed per capture, and the passes whose \
window overlaps one are flagged damaged_input). Places no pass reached are listed with \
the closest the drive came to them."
)]
pub struct PassesArgs {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    #[arg(required = true)]
    pub captures: Vec<String>,
    /// The GeoJSON catalogue of crossings and bumps.
    #[arg(long)]
    pub catalog: String,
    /// Machine-readable JSON on stdout.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// One CSV row per pass on stdout.
    #[arg(long)]
    pub csv: bool,
    /// Also write the pass table as Parquet to FILE: the CSV's columns,
    /// typed, and `t_start_utc` (docs/passes.md). Written atomically;
    /// never over an input.
    #[arg(long, value_name = "FILE")]
    pub parquet: Option<String>,
    /// Largest HDOP of a usable fix.
    #[arg(long, default_value_t = 5.0)]
    pub max_hdop: f64,
}

impl PassesArgs {
    fn config(&self) -> Result<PassConfig, CliError> {
        if self.max_hdop.is_nan() || self.max_hdop <= 0.0 {
            return Err(CliError::input(format!(
                "--max-hdop {} must be > 0",
                self.max_hdop
            )));
        }
        let mut cfg = crossride::survey::pass_config();
        cfg.gate.max_hdop = self.max_hdop;
        Ok(cfg)
    }
}

fn failed(capture: &str, error: String) -> CaptureSummary {
    CaptureSummary {
        error: Some(error),
        ..CaptureSummary::empty(capture)
    }
}

/// Refuse a `--parquet` path the table must not be written to, before any
/// capture is read: an input (by inode: a hard link too), a folder, or a
/// file in a folder that does not exist.
fn check_parquet(a: &PassesArgs) -> CliResult {
    let Some(out) = &a.parquet else {
        return Ok(());
    };
    let path = std::path::Path::new(out);
    let gps = super::read_options().gps;
    let extra: Vec<&String> = std::iter::once(&a.catalog).chain(&gps).collect();
    let inputs = super::input_files(&a.captures, &extra);
    if let Some(i) = inputs
        .iter()
        .find(|i| crossride::safe_io::same_file(i, path))
    {
        return Err(CliError::input(format!(
            "--parquet {out} is the input {}: refusing to overwrite an input",
            i.display()
        )));
    }
    if path.is_dir() {
        return Err(CliError::input(format!(
            "--parquet {out}: is a folder; give the file to write"
        )));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    if !parent.is_dir() {
        return Err(CliError::input(format!(
            "--parquet {out}: the folder {} does not exist",
            parent.display()
        )));
    }
    Ok(())
}

/// Analyse every capture; a capture that cannot be read is reported and
/// the others go on.
pub fn report(args: &PassesArgs) -> Result<PassReport, CliError> {
    let cfg = args.config()?;
    let catalog = Catalog::read(&args.catalog).map_err(CliError::bad_input)?;
    let mut rep = PassReport::default();
    for path in &args.captures {
        match crossride::capture::read_with(path, &super::read_options()) {
            Ok(cap) => {
                let (passes, summary) = analyze(&cap, &catalog, &cfg);
                rep.passes.extend(passes);
                rep.captures.push(summary);
            }
            Err(e) => rep.captures.push(failed(path, e.to_string())),
        }
    }
    rep.unreached = unreached(&catalog, &rep.passes, &rep.captures);
    Ok(rep)
}

fn human(rep: &PassReport) -> String {
    let mut s = String::new();
    for c in &rep.captures {
        let lat = match (c.gps_latency_s.value, c.gps_latency_s.ci95) {
            (Some(v), Some([a, b])) => format!("{v:.3} s (95 % CI {a:.3} .. {b:.3})"),
            _ => "not estimable".into(),
        };
        s += &format!("{}: {} passes, GPS latency {lat}", c.capture, c.passes);
        if let Some(e) = &c.error {
            s += &format!(", ERROR: {e}");
        }
        s += "\n";
        if !c.damage.is_empty() {
            s += &format!(
                "  damage: {}; {} passes flagged damaged_input\n",
                c.damage_phrase(),
                c.passes_damaged_input
            );
            for e in &c.damage {
                s += &format!("    {}\n", e.human());
            }
        }
    }
    s += &format!(
        "{:<6} {:<8} {:<8} {:>10} {:>7} {:<5} {:>7} {:>7} {:>7} {:>8} {:<22} {}\n",
        "place",
        "kind",
        "dir",
        "t_start_s",
        "km/h",
        "src",
        "a_wz",
        "a_w fl",
        "VDV",
        "shift m",
        "comfort",
        "status"
    );
    for p in &rep.passes {
        let dir = format!("{:?}", p.direction).to_lowercase();
        let status = match &p.reason {
            Some(r) => format!("{} ({r})", p.status),
            None => p.status.to_string(),
        };
        let flags = if p.flags.is_empty() {
            String::new()
        } else {
            format!(" [{}]", crossride::places::join_flags(&p.flags, ","))
        };
        s += &format!(
            "{:<6} {:<8} {:<8} {:>10} {:>7} {:<5} {:>7} {:>7} {:>7} {:>8} {:<22} {status}{flags}\n",
            p.place_id,
            p.kind,
            dir,
            fixed_or_empty(p.t_start_s, 3),
            fixed_or_empty(p.speed_kmh, 1),
            p.speed_source,
            fixed_or_empty(p.awz_seat_mps2, 3),
            fixed_or_empty(p.aw_floor_mps2, 3),
            fixed_or_empty(p.vdv_seat_m_s175, 3),
            fixed_or_empty(p.alignment_shift_m, 2),
            p.comfort.map_or("-", |c| c.as_str()),
        );
    }
    for u in &rep.unreached {
        match (u.closest_m, &u.capture) {
            (Some(d), Some(c)) => {
                s += &format!(
                    "no pass: {} {}: the drive came within {d:.0} m ({c})\n",
                    u.kind, u.place_id
                )
            }
            _ => s += &format!("no pass: {} {}: no GPS track\n", u.kind, u.place_id),
        }
    }
    if let Some(h) = far_hint(rep) {
        s += &h;
        s += "\n";
    }
    s
}

/// A catalogue farther than this from every point of the drive, with no
/// pass at all, is likely the wrong catalogue for the captures.
const FAR_M: f64 = 1000.0;

/// The hint for a catalogue that no capture came near.
fn far_hint(rep: &PassReport) -> Option<String> {
    if !rep.passes.is_empty() {
        return None;
    }
    let d: Vec<(f64, &str)> = rep
        .unreached
        .iter()
        .map(|u| Some((u.closest_m?, u.place_id.as_str())))
        .collect::<Option<_>>()?;
    let (m, id) = d.into_iter().min_by(|a, b| a.0.total_cmp(&b.0))?;
    (m > FAR_M).then(|| {
        format!(
            "no pass: the closest the drive came to any catalogued place is {m:.0} m (place {id}): is this the right catalogue?"
        )
    })
}

/// `crossride passes`.
pub fn run_passes(a: PassesArgs) -> CliResult {
    check_parquet(&a)?;
    let rep = report(&a)?;
    if let Some(out) = &a.parquet {
        let bytes = crossride::places::table::passes_parquet(&rep.passes, &rep.captures)
            .map_err(|e| CliError::failure(format!("{out}: {e}")))?;
        crossride::safe_io::atomic_write(out, &bytes)
            .map_err(|e| CliError::failure(format!("{out}: {e}")))?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rep).map_err(CliError::failed)?
        );
    } else if a.csv {
        print!("{}", crossride::places::table::passes_csv(&rep.passes));
    } else {
        print!("{}", human(&rep));
    }
    let (bad, damaged) = rep.problems();
    if !bad.is_empty() && bad.len() == rep.captures.len() {
        Err(CliError::input(bad.join("; ")))
    } else if bad.is_empty() && damaged.is_empty() {
        Ok(())
    } else {
        let all: Vec<String> = bad.into_iter().chain(damaged).collect();
        Err(CliError::partial(format!(
            "partial result: {}",
            all.join("; ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    #[test]
    fn parses_captures_and_catalog() {
        let cli = crate::cli::Cli::try_parse_from([
            "crossride",
            "passes",
            "a.mcap",
            "b",
            "--catalog",
            "c.geojson",
            "--csv",
        ])
        .unwrap();
        let crate::cli::Command::Passes(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.captures, vec!["a.mcap", "b"]);
        assert!(a.csv && !a.json);
        assert!(
            crate::cli::Cli::try_parse_from(["crossride", "passes", "--catalog", "c"]).is_err()
        );
        assert!(crate::cli::Cli::try_parse_from([
            "crossride",
            "passes",
            "a",
            "--catalog",
            "c",
            "--csv",
            "--json"
        ])
        .is_err());
    }
}
