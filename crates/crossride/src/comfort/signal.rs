//! Plain acceleration signals as text ([`parse_signal`] into a [`Signal`]): one
//! column of m/s², or two columns `t_s,a`, with or without a header line.
//! Separators: comma, semicolon, tab or spaces; lines starting with `#` are
//! comments. The parser does no I/O.
//!
//! ```
//! use crossride::comfort::signal::parse_signal;
//! let s = parse_signal("t_s,a\n0.000,0.1\n0.001,0.2\n0.002,0.3\n", "x.csv").unwrap();
//! assert_eq!(s.a_mps2, vec![0.1, 0.2, 0.3]);
//! assert!((s.rate_hz.unwrap() - 1000.0).abs() < 1e-6);
//! ```
use super::ComfortError;

/// A parsed signal.
#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    /// Acceleration samples, m/s².
    pub a_mps2: Vec<f64>,
    /// The rate implied by a `t_s` column (median step), if there was one.
    pub rate_hz: Option<f64>,
    /// Time of the first sample (0 without a `t_s` column), s.
    pub t0_s: f64,
    /// The `t_s` column (empty without one), s.
    pub t_s: Vec<f64>,
    /// The 1-based line of each sample in the file.
    pub lines: Vec<usize>,
}

impl Signal {
    /// Check that the `t_s` column steps by one period of `fs_hz`: a step
    /// above 1.5 periods is a gap, an error naming its line (a step back
    /// is already refused by [`parse_signal`]). Without a `t_s` column, Ok.
    pub fn check_continuous(&self, fs_hz: f64, source: &str) -> Result<(), ComfortError> {
        let limit_s = 1.5 / fs_hz;
        for (i, w) in self.t_s.windows(2).enumerate() {
            let dt = w[1] - w[0];
            if !(dt > 0.0 && dt <= limit_s) {
                return Err(ComfortError::Parse {
                    file: source.to_string(),
                    line: self.lines[i + 1],
                    msg: format!(
                        "t_s {} follows {} by {dt:.6} s: a gap (more than 1.5 sample periods of {:.6} s at {fs_hz:.3} Hz)",
                        w[1],
                        w[0],
                        1.0 / fs_hz
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The stretches of consecutive samples (no step above 1.5 periods of
/// `fs_hz`), as index ranges: the pieces a weighting may run over without
/// crossing a dropout.
pub fn continuous_stretches(t_s: &[f64], fs_hz: f64) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..t_s.len() {
        if t_s[i] - t_s[i - 1] > 1.5 / fs_hz {
            out.push(start..i);
            start = i;
        }
    }
    if !t_s.is_empty() {
        out.push(start..t_s.len());
    }
    out
}

fn fields(line: &str) -> Vec<&str> {
    line.split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .filter(|f| !f.is_empty())
        .collect()
}

/// Parse a one- or two-column signal; `source` names the file in errors.
pub fn parse_signal(text: &str, source: &str) -> Result<Signal, ComfortError> {
    let bad = |line: usize, msg: String| ComfortError::Parse {
        file: source.to_string(),
        line,
        msg,
    };
    let mut t = Vec::new();
    let mut a = Vec::new();
    let mut lines = Vec::new();
    let mut columns = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f = fields(line);
        let nums: Result<Vec<f64>, _> = f.iter().map(|s| s.parse::<f64>()).collect();
        let nums = match nums {
            Ok(v) => v,
            Err(_) if columns.is_none() && a.is_empty() => {
                // A header line: remember how many columns it names.
                columns = Some(f.len());
                continue;
            }
            Err(_) => return Err(bad(i + 1, format!("not a number in {line:?}"))),
        };
        let want = *columns.get_or_insert(nums.len());
        if nums.len() != want || !(1..=2).contains(&nums.len()) {
            return Err(bad(
                i + 1,
                format!(
                    "{} fields, expected {} (one column a, or t_s,a)",
                    nums.len(),
                    want.clamp(1, 2)
                ),
            ));
        }
        if let Some(v) = nums.iter().find(|v| !v.is_finite()) {
            return Err(bad(i + 1, format!("value {v} is not finite")));
        }
        if nums.len() == 2 {
            if let Some(&prev) = t.last() {
                if nums[0] <= prev {
                    return Err(bad(
                        i + 1,
                        format!("t_s {} does not increase (previous {prev})", nums[0]),
                    ));
                }
            }
            t.push(nums[0]);
        }
        a.push(*nums.last().expect("one or two fields"));
        lines.push(i + 1);
    }
    if a.is_empty() {
        return Err(bad(0, "no samples".into()));
    }
    Ok(Signal {
        rate_hz: median_rate(&t),
        t0_s: t.first().copied().unwrap_or(0.0),
        a_mps2: a,
        t_s: t,
        lines,
    })
}

fn median_rate(t_s: &[f64]) -> Option<f64> {
    let mut dt_s: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
    if dt_s.is_empty() {
        return None;
    }
    dt_s.sort_by(f64::total_cmp);
    Some(1.0 / dt_s[dt_s.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_column_no_header() {
        let s = parse_signal("# comment\n1.5\n-2\n\n3e-1\n", "s").unwrap();
        assert_eq!(s.a_mps2, vec![1.5, -2.0, 0.3]);
        assert_eq!(s.rate_hz, None);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_signal("a\n1\nx\n", "f.csv").unwrap_err().to_string();
        assert!(e.contains("f.csv") && e.contains("line 3"), "{e}");
        let e = parse_signal("0,1\n0.001,2,3\n", "g")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        let e = parse_signal("0,1\n0,2\n", "g").unwrap_err().to_string();
        assert!(e.contains("does not increase"), "{e}");
        assert!(parse_signal("", "e").is_err());
        assert!(parse_signal("1\nNaN\n", "e").is_err());
    }

    #[test]
    fn a_gap_in_t_s_is_an_error_naming_the_line() {
        // 1 ms steps, then 0.5 s on line 5 (the header is line 1).
        let s = parse_signal("t_s,a\n0,1\n0.001,2\n0.002,3\n0.502,4\n0.503,5\n", "g.csv").unwrap();
        let e = s.check_continuous(1000.0, "g.csv").unwrap_err().to_string();
        assert!(e.contains("g.csv") && e.contains("line 5"), "{e}");
        assert!(s.check_continuous(1.0, "g.csv").is_ok());
        let steady = parse_signal("0,1\n0.001,2\n0.0021,3\n", "h").unwrap();
        assert!(steady.check_continuous(1000.0, "h").is_ok());
    }
}
