//! `awz`: ISO 2631-1 frequency-weighted acceleration of a capture channel or a
//! plain signal file. [`AwzArgs`] is validated into an [`AwzConfig`], then
//! [`crossride::comfort::evaluate`] does the work.
use super::{CliError, CliResult};
use clap::{Args, ValueEnum};
use crossride::capture::ChannelName;
use crossride::comfort::{self, signal, Evaluation, Method, Weighting};

/// Which accelerometer of a capture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ChannelArg {
    /// The seat pad (ISO 2631-1 seat surface).
    Seat,
    /// The floor at the seat mounting.
    Floor,
}

/// Arguments of `crossride awz`.
#[derive(Debug, Args)]
pub struct AwzArgs {
    /// A capture (.mcap or NAME.accel.csv); omit with --signal.
    pub capture: Option<String>,
    /// Channel of the capture (not with --signal).
    #[arg(long, value_enum, default_value = "seat", conflicts_with = "signal")]
    pub channel: ChannelArg,
    /// A plain signal instead of a capture: one column of m/s², or `t_s,a`.
    #[arg(long, conflicts_with = "capture")]
    pub signal: Option<String>,
    /// Sample rate of --signal, Hz (taken from its t_s column if omitted;
    /// only with --signal: a capture carries its rate).
    #[arg(long, conflicts_with = "capture")]
    pub rate_hz: Option<f64>,
    /// Window start, s (record time; default: the record's start).
    #[arg(long)]
    pub from_s: Option<f64>,
    /// Window end (exclusive), s (default: the record's end).
    #[arg(long)]
    pub to_s: Option<f64>,
    /// Frequency weighting: wk, wd, wf, wc, we, wj, wb.
    #[arg(long, default_value = "wk")]
    pub weighting: String,
    /// How a_w is computed: iir, fft or bands.
    #[arg(long, default_value = "iir")]
    pub method: String,
    /// Machine-readable output on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Validated configuration of one `awz` run.
#[derive(Clone, Debug, PartialEq)]
pub struct AwzConfig {
    /// The weighting.
    pub weighting: Weighting,
    /// The method.
    pub method: Method,
    /// Window in record time, s (`None`: the whole record).
    pub from_s: Option<f64>,
    /// Window end, s.
    pub to_s: Option<f64>,
}

impl AwzArgs {
    /// Validate the options that do not depend on the input file.
    pub fn config(&self) -> Result<AwzConfig, CliError> {
        let weighting = Weighting::by_name(&self.weighting).ok_or_else(|| {
            CliError::input(format!(
                "unknown weighting {:?}: use wk, wd, wf, wc, we, wj or wb",
                self.weighting
            ))
        })?;
        let method = Method::by_name(&self.method).ok_or_else(|| {
            CliError::input(format!(
                "unknown method {:?}: use iir, fft or bands",
                self.method
            ))
        })?;
        if let (Some(a), Some(b)) = (self.from_s, self.to_s) {
            if b.partial_cmp(&a) != Some(std::cmp::Ordering::Greater) {
                return Err(CliError::input(format!(
                    "--to-s {b} must be after --from-s {a}"
                )));
            }
        }
        if let Some(r) = self.rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(CliError::input(format!(
                    "--rate-hz {r} must be a positive number"
                )));
            }
        }
        Ok(AwzConfig {
            weighting,
            method,
            from_s: self.from_s,
            to_s: self.to_s,
        })
    }
}

/// A record ready for evaluation: samples in m/s², rate, time of sample 0.
struct Record {
    source: String,
    channel: Option<&'static str>,
    a_mps2: Vec<f64>,
    /// Sample times: a capture's, or a signal's `t_s` column (empty for a
    /// one-column signal, whose samples are `t0_s + i / fs_hz`).
    t_s: Vec<f64>,
    fs_hz: f64,
    t0_s: f64,
}

fn read_signal(path: &str, rate_hz: Option<f64>) -> Result<Record, CliError> {
    let text = crossride::safe_io::read_regular(path, u64::MAX)
        .and_then(|b| {
            String::from_utf8(b)
                .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
        })
        .map_err(|e| CliError::input(format!("{path}: {e}")))?;
    let s = signal::parse_signal(&text, path).map_err(CliError::bad_input)?;
    let fs_hz = match (rate_hz, s.rate_hz) {
        (Some(r), Some(t)) if ((r - t) / r).abs() > 0.01 => {
            return Err(CliError::input(format!(
                "{path}: --rate-hz {r} disagrees with the t_s column ({t:.3} Hz)"
            )))
        }
        (Some(r), _) | (None, Some(r)) => r,
        (None, None) => {
            return Err(CliError::input(format!(
                "{path}: one column and no --rate-hz: the sample rate is unknown"
            )))
        }
    };
    s.check_continuous(fs_hz, path)
        .map_err(CliError::bad_input)?;
    Ok(Record {
        source: path.to_string(),
        channel: None,
        a_mps2: s.a_mps2,
        t_s: s.t_s,
        fs_hz,
        t0_s: s.t0_s,
    })
}

fn read_capture(path: &str, channel: ChannelArg) -> Result<Record, CliError> {
    let cap = super::read_capture(path)?;
    let ch = match channel {
        ChannelArg::Seat => ChannelName::Seat,
        ChannelArg::Floor => ChannelName::Floor,
    };
    if cap.sensor(ch).is_none() {
        return Err(CliError::input(format!(
            "{path}: no sensor constants for channel {}",
            ch.as_str()
        )));
    }
    let fs_hz = cap.meta.sample_rate_hz;
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(CliError::input(format!(
            "{path}: sample_rate_hz {fs_hz} is unusable"
        )));
    }
    Ok(Record {
        source: path.to_string(),
        channel: Some(ch.as_str()),
        a_mps2: cap.channel_mps2(ch),
        t_s: cap.times_s(),
        fs_hz,
        t0_s: 0.0,
    })
}

/// The span samples `t_s[r]` cover at `fs_hz`: from the first sample to one
/// period past the last.
fn stretch_span(t_s: &[f64], r: &std::ops::Range<usize>, fs_hz: f64) -> (f64, f64) {
    (t_s[r.start], t_s[r.end - 1] + 1.0 / fs_hz)
}

/// The span a record covers: its first sample to one period past its last.
fn record_span(rec: &Record) -> (f64, f64) {
    if rec.t_s.is_empty() {
        (rec.t0_s, rec.t0_s + rec.a_mps2.len() as f64 / rec.fs_hz)
    } else {
        stretch_span(&rec.t_s, &(0..rec.t_s.len()), rec.fs_hz)
    }
}

/// Whether the window `[a_s, b_s)` lies inside the span `[lo_s, hi_s)` sampled at
/// `fs_hz`, give or take half a sample period: a window end that close to
/// the data's end picks the same samples as the data's end itself (the
/// sample boundary nearest to it is the data's), so a time rounded to that
/// precision is taken. Anything further out would shrink the window. The
/// 10⁻⁶ of a period covers float noise at exactly half a period (an end
/// rounded to whole milliseconds at 1000 Hz from half-millisecond data).
fn covers(lo_s: f64, hi_s: f64, fs_hz: f64, a_s: f64, b_s: f64) -> bool {
    let slack_s = (0.5 + 1e-6) / fs_hz;
    !(a_s < lo_s - slack_s || b_s > hi_s + slack_s)
}

/// A time for a message: three decimals, or as many more (up to nine) as
/// it takes to show it to a thousandth of a sample period, so that a span
/// end of half-millisecond data, or at rates above 1 kHz, is printed as it
/// is and not rounded to a value the coverage check would refuse.
fn fmt_time(t_s: f64, fs_hz: f64) -> String {
    let tol_s = 1e-3 / fs_hz;
    for d in 3..9 {
        let text = format!("{t_s:.d$}");
        if text.parse::<f64>().is_ok_and(|v| (v - t_s).abs() <= tol_s) {
            return text;
        }
    }
    format!("{t_s:.9}")
}

/// Keep the continuous stretch of a capture that holds the window: a window
/// is never weighted across a dropout, and a dropout is never filled in.
fn select_stretch(rec: &mut Record, from_s: Option<f64>, to_s: Option<f64>) -> CliResult {
    if rec.t_s.is_empty() {
        return Ok(());
    }
    let stretches = crossride::comfort::signal::continuous_stretches(&rec.t_s, rec.fs_hz);
    let span = |r: &std::ops::Range<usize>| stretch_span(&rec.t_s, r, rec.fs_hz);
    let pick = if stretches.len() == 1 {
        Some(stretches[0].clone())
    } else {
        let (a, b) = (
            from_s.unwrap_or(f64::NEG_INFINITY),
            to_s.unwrap_or(f64::INFINITY),
        );
        stretches
            .iter()
            .find(|r| {
                let (lo, hi) = span(r);
                covers(lo, hi, rec.fs_hz, a, b)
            })
            .cloned()
    };
    let Some(r) = pick else {
        let list: Vec<String> = stretches
            .iter()
            .map(|r| {
                let (lo, hi) = span(r);
                format!("{}–{} s", fmt_time(lo, rec.fs_hz), fmt_time(hi, rec.fs_hz))
            })
            .collect();
        return Err(CliError::input(format!(
            "{}: the capture has {} dropouts; choose --from-s/--to-s inside one continuous stretch: {}",
            rec.source,
            stretches.len() - 1,
            list.join(", ")
        )));
    };
    rec.t0_s = rec.t_s[r.start];
    rec.a_mps2 = rec.a_mps2[r.clone()].to_vec();
    rec.t_s = rec.t_s[r].to_vec();
    Ok(())
}

/// A window must lie inside the data, from the first sample to one period
/// past the last (half a sample period of slack for rounding, see
/// [`covers`]): one that runs past either end is refused, not shrunk.
fn check_covered(rec: &Record, from_s: Option<f64>, to_s: Option<f64>) -> CliResult {
    let (lo, hi) = record_span(rec);
    let (a, b) = (from_s.unwrap_or(lo), to_s.unwrap_or(hi));
    if !covers(lo, hi, rec.fs_hz, a, b) {
        let t = |v: f64| fmt_time(v, rec.fs_hz);
        return Err(CliError::input(format!(
            "{}: the window {}–{} s is not covered by the data, which span {}–{} s",
            rec.source,
            t(a),
            t(b),
            t(lo),
            t(hi)
        )));
    }
    Ok(())
}

/// `crossride awz`.
pub fn run_awz(a: AwzArgs) -> CliResult {
    let cfg = a.config()?;
    let rec = match (&a.signal, &a.capture) {
        (Some(p), _) => read_signal(p, a.rate_hz)?,
        (None, Some(p)) => {
            let mut r = read_capture(p, a.channel)?;
            select_stretch(&mut r, cfg.from_s, cfg.to_s)?;
            r
        }
        (None, None) => return Err(CliError::input("awz: give a CAPTURE or --signal FILE")),
    };
    let duration_s = rec.a_mps2.len() as f64 / rec.fs_hz;
    check_covered(&rec, cfg.from_s, cfg.to_s)?;
    let window = match (cfg.from_s, cfg.to_s) {
        (None, None) => None,
        (f, t) => Some((
            f.map_or(0.0, |v| v - rec.t0_s),
            t.map_or(duration_s, |v| v - rec.t0_s),
        )),
    };
    // a rate below twice the band limit (a phone, an IMU) is weighted up
    // to its Nyquist frequency and flagged, not refused
    let ev =
        comfort::evaluate_band_limited(&rec.a_mps2, rec.fs_hz, &cfg.weighting, cfg.method, window)
            .map_err(|e| CliError::input(format!("{}: {e}", rec.source)))?;
    if a.json {
        print_json(&rec, &ev)?;
    } else {
        print_human(&rec, &ev)?;
    }
    Ok(())
}

fn print_json(rec: &Record, ev: &Evaluation) -> CliResult {
    let mut v = serde_json::to_value(ev).map_err(CliError::failed)?;
    if let Some(o) = v.as_object_mut() {
        o.insert("source".into(), rec.source.clone().into());
        o.insert("channel".into(), rec.channel.into());
        o.insert("rate_hz".into(), rec.fs_hz.into());
        o.insert("from_s".into(), (ev.from_s + rec.t0_s).into());
        o.insert("to_s".into(), (ev.to_s + rec.t0_s).into());
    }
    emit(&(serde_json::to_string_pretty(&v).map_err(CliError::failed)? + "\n"))
}

/// Write to stdout; a closed pipe (`| head`) is not an error.
fn emit(text: &str) -> CliResult {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(CliError::failed(e)),
        _ => Ok(()),
    }
}

/// The band limit f2 of the weighting `ev` was computed with.
fn cfg_f2(ev: &Evaluation) -> f64 {
    crossride::comfort::Weighting::by_name(&ev.weighting.to_lowercase())
        .map_or(f64::NAN, |w| w.f2_hz)
}

fn print_human(rec: &Record, ev: &Evaluation) -> CliResult {
    use std::fmt::Write;
    let m = &ev.metrics;
    let mut o = String::new();
    let ch = rec.channel.map_or(String::new(), |c| format!(" {c}"));
    let _ = writeln!(
        o,
        "{}{ch}: {} a_w by {} over {:.3}–{:.3} s ({:.3} s, lead-in {:.3} s{})",
        rec.source,
        ev.weighting,
        ev.method.as_str(),
        ev.from_s + rec.t0_s,
        ev.to_s + rec.t0_s,
        m.duration_s,
        ev.lead_in_s,
        if ev.settled {
            ""
        } else {
            ", SHORT: start-up may still ring"
        }
    );
    if let Some(hz) = ev.bandwidth_limited_hz {
        let _ = writeln!(
            o,
            "  bandwidth_limited_hz {hz}: {} applied up to the Nyquist frequency only (its band reaches {} Hz); a_w misses what lies above",
            ev.weighting,
            cfg_f2(ev)
        );
    }
    let _ = writeln!(o, "  a_w           {:.4} m/s²", m.a_w_mps2);
    let _ = writeln!(o, "  VDV           {:.4} m/s^1.75", m.vdv_m_s175);
    let _ = writeln!(
        o,
        "  MTVV          {:.4} m/s² (1 s linear; exponential {:.4})",
        m.mtvv_mps2, m.mtvv_exp_mps2
    );
    let _ = writeln!(o, "  peak          {:.4} m/s²", m.peak_mps2);
    let _ = writeln!(
        o,
        "  crest factor  {:.2}{}",
        m.crest_factor,
        if m.crest_factor > 9.0 {
            " (above 9: the r.m.s. understates; see VDV)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        o,
        "  comfort       {} (ISO 2631-1: {})",
        ev.comfort,
        ev.comfort_iso.join(", ")
    );
    emit(&o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    fn parse(args: &[&str]) -> AwzArgs {
        match Cli::try_parse_from(args).unwrap().command {
            Command::Awz(a) => a,
            _ => unreachable!(),
        }
    }

    #[test]
    fn defaults_and_validation() {
        let a = parse(&["crossride", "awz", "--signal", "x.csv", "--rate-hz", "1000"]);
        let c = a.config().unwrap();
        assert_eq!(c.method, Method::Iir);
        assert_eq!(c.weighting.name, "Wk");
        let a = parse(&["crossride", "awz", "--signal", "x", "--method", "fast"]);
        assert_eq!(a.config().unwrap_err().code, 2);
        let a = parse(&["crossride", "awz", "c.mcap", "--from-s", "5", "--to-s", "4"]);
        assert!(a.config().is_err());
        assert!(Cli::try_parse_from(["crossride", "awz", "c.mcap", "--signal", "x"]).is_err());
    }

    #[test]
    fn channel_with_signal_and_rate_without_signal_are_refused() {
        let p = |v: &[&str]| Cli::try_parse_from(v).is_err();
        assert!(p(&[
            "crossride",
            "awz",
            "--signal",
            "x",
            "--channel",
            "floor"
        ]));
        assert!(p(&["crossride", "awz", "c.mcap", "--rate-hz", "1000"]));
        assert!(!p(&["crossride", "awz", "c.mcap", "--channel", "floor"]));
        assert!(!p(&[
            "crossride",
            "awz",
            "--signal",
            "x",
            "--rate-hz",
            "1000"
        ]));
    }
}
