//! ISO 2631-1 comfort metrics.
//!
//! - [`Weighting`]: the frequency weightings (Wk, Wd, Wf, Wc, We, Wj, Wb) as
//!   analog parameters, with their complex response H(j2πf).
//! - [`Sos`], [`SosState`]: the causal IIR realisation as second-order sections
//!   (`sosfilt`, settled start, streaming).
//! - [`fft`]: the exact frequency-domain weighting (the reference).
//! - [`bands`]: the paper's one-third-octave band method (its Formula 1).
//! - [`seat`]: a seat's transmissibility, floor to seat acceleration
//!   ([`SeatModel`]), for a seat estimate from a floor-only capture.
//! - [`metrics`]: a_w, VDV, MTVV, peak, crest factor of a weighted signal.
//! - [`classes`]: ISO 2631-1 reaction ranges, the paper's crisp classes and
//!   severity rule.
//! - [`evaluate`], [`a_w`], [`a_w_window`]: all of it on a record, by a chosen
//!   [`Method`], over the whole record or a window inside it.
//!
//! Windows are never filtered on their own: the whole record is weighted (the
//! IIR from the steady state of its first sample), then the metrics are taken
//! over the window's samples only (MTVV from the 1 s stretches lying entirely
//! inside the window, the exponential MTVV from an integrator started at the
//! window's start, so no vibration before the window enters them).
//!
//! ```
//! use crossride::comfort::{a_w, metrics, Method, Sos, Weighting};
//! let fs = 1000.0;
//! let x: Vec<f64> = (0..60_000).map(|i| (2.0 * std::f64::consts::PI * 5.0 * i as f64 / fs).sin()).collect();
//! let y = Sos::design(&Weighting::wk(), fs).sosfilt_settled(&x);
//! // Wk at 5 Hz is 1.039 (ISO 2631-1 Table 3): a_w = 1.039/√2 after settling.
//! assert!((metrics::rms(&y[5000..]) - 1.039 / 2f64.sqrt()).abs() < 0.002);
//! let whole = a_w(&x, fs, &Weighting::wk(), Method::Fft).unwrap();
//! assert!((whole - 1.039 / 2f64.sqrt()).abs() < 0.01);
//! ```
pub mod bands;
pub mod classes;
pub mod fft;
mod lanes;
pub mod metrics;
mod plan;
pub mod seat;
pub mod signal;
pub mod sos;
pub mod weighting;

pub use metrics::Metrics;
pub use seat::SeatModel;
pub use sos::{Design, Sos, SosState};
pub use weighting::Weighting;

use serde::Serialize;
use std::ops::Range;

/// How a_w is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Causal IIR second-order sections at the record's rate ([`Sos`]).
    Iir,
    /// Exact frequency-domain weighting ([`fft::weight_fft`]), the reference.
    Fft,
    /// One-third-octave bands, the paper's Formula 1 ([`bands`]). Only a_w
    /// comes from the bands; VDV, MTVV and peak come from the FFT weighting.
    Bands,
}

impl Method {
    /// Lower-case name: `iir`, `fft`, `bands`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Iir => "iir",
            Method::Fft => "fft",
            Method::Bands => "bands",
        }
    }

    /// Parse a lower-case name.
    pub fn by_name(name: &str) -> Option<Method> {
        match name.to_ascii_lowercase().as_str() {
            "iir" => Some(Method::Iir),
            "fft" => Some(Method::Fft),
            "bands" | "band" => Some(Method::Bands),
            _ => None,
        }
    }
}

/// What can go wrong in this module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComfortError {
    /// The sample rate cannot realise the weighting.
    #[error(transparent)]
    BadRate(#[from] sos::BadRate),
    /// The window holds no samples of the record.
    #[error("window [{from_s} s, {to_s} s) holds no samples of a record of {duration_s} s starting at 0 s")]
    EmptyWindow {
        /// Window start, s.
        from_s: f64,
        /// Window end, s.
        to_s: f64,
        /// Record length, s.
        duration_s: f64,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} (t = {t_s} s) is not finite: {value}")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// Its time from the record start, s.
        t_s: f64,
        /// The value.
        value: f64,
    },
    /// The record has no samples.
    #[error("the record has no samples")]
    Empty,
    /// The sample rate does not cover the weighting's band (Nyquist below
    /// f2; for [`evaluate_band_limited`], below a quarter of f2).
    #[error("sample rate {fs_hz} Hz does not cover {weighting}: it must be at least {min_hz} Hz")]
    RateBelowBand {
        /// The rate given.
        fs_hz: f64,
        /// The lowest rate accepted: 2·f2 of the weighting, or f2 / 4
        /// weighted up to Nyquist ([`evaluate_band_limited`]), Hz.
        min_hz: f64,
        /// The weighting's name.
        weighting: &'static str,
    },
    /// The record is shorter than one period of the weighting's upper band
    /// limit f2: it says nothing about the band.
    #[error("the record lasts {duration_s} s ({samples} samples at {fs_hz} Hz), shorter than one period of {weighting}'s f2 ({min_s} s)")]
    TooShort {
        /// Record length, s.
        duration_s: f64,
        /// Its samples.
        samples: usize,
        /// The rate, Hz.
        fs_hz: f64,
        /// 1/f2, s.
        min_s: f64,
        /// The weighting's name.
        weighting: &'static str,
    },
    /// A text signal could not be read.
    #[error("{file}: line {line}: {msg}")]
    Parse {
        /// File name.
        file: String,
        /// 1-based line number (0: the file as a whole).
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

/// The result of [`evaluate`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// The metrics over the window.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// How a_w was computed.
    pub method: Method,
    /// The weighting's name (`Wk` ...).
    pub weighting: &'static str,
    /// The paper's crisp comfort class of a_w.
    pub comfort: &'static str,
    /// The ISO 2631-1 reaction ranges a_w falls in (one or two).
    pub comfort_iso: Vec<&'static str>,
    /// Window start from the record start, s.
    pub from_s: f64,
    /// Window end from the record start, s.
    pub to_s: f64,
    /// Record before the window, s: the filters' lead-in.
    pub lead_in_s: f64,
    /// Whether the lead-in covers 10 slowest time constants of the weighting
    /// (and, for the band method, of its band filters), so that start-up
    /// transients have decayed below 0.005 % (e⁻¹⁰). A window from the record's
    /// start counts as settled: the record is then taken as it is.
    pub settled: bool,
    /// The band r.m.s. values (method `bands` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bands: Option<Vec<bands::BandLevel>>,
    /// The Nyquist frequency, Hz, when it is below the weighting's band
    /// limit f2 ([`evaluate_band_limited`]): the weighting was applied only
    /// up to it, and a_w misses whatever lies above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bandwidth_limited_hz: Option<f64>,
}

/// [`evaluate`] of a record sampled below twice the weighting's band
/// limit f2 (a phone at 100 Hz against Wk's 100 Hz): the weighting's own
/// response, applied in the frequency domain (method `fft`), up to the
/// Nyquist frequency, and nothing above it; `bandwidth_limited_hz` says
/// so. No IIR design is made there: its bilinear map would fold the band
/// above Nyquist back onto the band below. At a rate that covers the band
/// it is [`evaluate`] itself. Below a quarter of f2 it refuses the rate.
///
/// # Errors
/// As [`evaluate`], the rate's bound a quarter of f2.
pub fn evaluate_band_limited(
    x: &[f64],
    fs_hz: f64,
    w: &Weighting,
    method: Method,
    window_s: Option<(f64, f64)>,
) -> Result<Evaluation, ComfortError> {
    let floor_hz = w.least_rate_hz();
    let Some(nyquist_hz) = w.band_limited_hz(fs_hz).filter(|_| fs_hz >= floor_hz) else {
        return evaluate(x, fs_hz, w, method, window_s).map_err(|e| match e {
            ComfortError::RateBelowBand {
                fs_hz, weighting, ..
            } => ComfortError::RateBelowBand {
                fs_hz,
                min_hz: floor_hz,
                weighting,
            },
            e => e,
        });
    };
    if x.is_empty() {
        return Err(ComfortError::Empty);
    }
    evaluation(x, fs_hz, w, Method::Fft, window_s, Some(nyquist_hz))
}

/// Refuse what cannot be weighted meaningfully: a rate whose Nyquist
/// frequency is below the band limit f2 (the weighted signal would miss the
/// band), an empty record, or one shorter than 1/f2.
fn check(x: &[f64], fs_hz: f64, w: &Weighting) -> Result<(), ComfortError> {
    Sos::try_design(w, fs_hz)?;
    let min_hz = 2.0 * w.f2_hz;
    if fs_hz < min_hz {
        return Err(ComfortError::RateBelowBand {
            fs_hz,
            min_hz,
            weighting: w.name,
        });
    }
    if x.is_empty() {
        return Err(ComfortError::Empty);
    }
    let (duration_s, min_s) = (x.len() as f64 / fs_hz, 1.0 / w.f2_hz);
    if duration_s < min_s {
        return Err(ComfortError::TooShort {
            duration_s,
            samples: x.len(),
            fs_hz,
            min_s,
            weighting: w.name,
        });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ComfortError::NonFinite {
            index,
            t_s: index as f64 / fs_hz,
            value: x[index],
        }),
        None => Ok(()),
    }
}

/// The sample range `[ceil(from·fs), ceil(to·fs))` of a window, clipped to the record.
pub fn window_range(
    n: usize,
    fs_hz: f64,
    from_s: f64,
    to_s: f64,
) -> Result<Range<usize>, ComfortError> {
    // Tolerate float noise in `t·fs` (e.g. 0.9 · 1000 = 899.9999...).
    let idx = |t_s: f64| ((t_s * fs_hz - 1e-6).ceil().max(0.0) as usize).min(n);
    let r = idx(from_s)..idx(to_s);
    if r.is_empty() || from_s.is_nan() || to_s.is_nan() {
        return Err(ComfortError::EmptyWindow {
            from_s,
            to_s,
            duration_s: n as f64 / fs_hz,
        });
    }
    Ok(r)
}

/// The weighted signal of the whole record. For [`Method::Bands`] this is
/// the FFT weighting (the band method yields only a_w).
pub fn weigh(
    x: &[f64],
    fs_hz: f64,
    w: &Weighting,
    method: Method,
) -> Result<Vec<f64>, ComfortError> {
    check(x, fs_hz, w)?;
    Ok(match method {
        Method::Iir => Sos::try_design(w, fs_hz)?.sosfilt_settled(x),
        Method::Fft | Method::Bands => fft::weight_fft(w, x, fs_hz),
    })
}

/// a_w (weighted r.m.s.) of the whole record.
pub fn a_w(x: &[f64], fs_hz: f64, w: &Weighting, method: Method) -> Result<f64, ComfortError> {
    if method == Method::Iir {
        check(x, fs_hz, w)?;
        // Read-only fused filter and sum of squares: no weighted copy stored.
        return Ok(Sos::try_design(w, fs_hz)?.mean_square_settled(x).sqrt());
    }
    let n = x.len() as f64 / fs_hz;
    a_w_window(x, fs_hz, w, method, 0.0, n + 1.0)
}

/// a_w over the window `[t_from_s, t_to_s)` of a continuous record (times from
/// its first sample): the whole record is weighted, the r.m.s. taken over the
/// window only.
pub fn a_w_window(
    x: &[f64],
    fs_hz: f64,
    w: &Weighting,
    method: Method,
    t_from_s: f64,
    t_to_s: f64,
) -> Result<f64, ComfortError> {
    let r = window_range(x.len(), fs_hz, t_from_s, t_to_s)?;
    if method == Method::Bands {
        check(x, fs_hz, w)?;
        let b = bands::bands_for(w, fs_hz);
        return Ok(bands::a_w_from_levels(&bands::band_levels(x, fs_hz, &b, r)));
    }
    Ok(metrics::rms(&weigh(x, fs_hz, w, method)?[r]))
}

/// Every metric of the window `window_s = (from_s, to_s)`, half open (the
/// whole record if `None`).
pub fn evaluate(
    x: &[f64],
    fs_hz: f64,
    w: &Weighting,
    method: Method,
    window_s: Option<(f64, f64)>,
) -> Result<Evaluation, ComfortError> {
    check(x, fs_hz, w)?;
    evaluation(x, fs_hz, w, method, window_s, None)
}

/// [`evaluate`]'s work once the rate is accepted; `limited` the Nyquist
/// frequency of a record weighted only up to it (by FFT).
fn evaluation(
    x: &[f64],
    fs_hz: f64,
    w: &Weighting,
    method: Method,
    window_s: Option<(f64, f64)>,
    limited: Option<f64>,
) -> Result<Evaluation, ComfortError> {
    let duration_s = x.len() as f64 / fs_hz;
    let (from_s, to_s) = window_s.unwrap_or((0.0, duration_s));
    let r = window_range(x.len(), fs_hz, from_s, to_s)?;
    let y = match limited {
        Some(_) => fft::weight_fft(w, x, fs_hz),
        None => weigh(x, fs_hz, w, method)?,
    };
    let mut m = Metrics::of_window(&y, fs_hz, r.clone());
    let lead_in_s = r.start as f64 / fs_hz;
    let mut band_levels = None;
    let mut tau_s = w.slowest_time_constant_s();
    if method == Method::Bands {
        let b = bands::bands_for(w, fs_hz);
        tau_s = tau_s.max(bands::slowest_time_constant_s(&b));
        let levels = bands::band_levels(x, fs_hz, &b, r.clone());
        m.a_w_mps2 = bands::a_w_from_levels(&levels);
        m.crest_factor = if m.a_w_mps2 > 0.0 {
            m.peak_mps2 / m.a_w_mps2
        } else {
            0.0
        };
        band_levels = Some(levels);
    }
    Ok(Evaluation {
        comfort: classes::paper_class(m.a_w_mps2),
        comfort_iso: classes::iso_reactions(m.a_w_mps2),
        metrics: m,
        method,
        weighting: w.name,
        from_s: r.start as f64 / fs_hz,
        to_s: r.end as f64 / fs_hz,
        lead_in_s,
        settled: r.start == 0 || lead_in_s >= 10.0 * tau_s,
        bands: band_levels,
        bandwidth_limited_hz: limited,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f_hz: f64, fs_hz: f64, secs: f64) -> Vec<f64> {
        (0..(secs * fs_hz) as usize)
            .map(|i| (2.0 * std::f64::consts::PI * f_hz * i as f64 / fs_hz).sin())
            .collect()
    }

    #[test]
    fn below_the_band_limit_the_weighting_is_applied_up_to_nyquist() {
        let wk = Weighting::wk();
        // 100 Hz refuses the IIR design, and is weighted by FFT, flagged
        assert!(evaluate(&sine(8.0, 100.0, 20.0), 100.0, &wk, Method::Iir, None).is_err());
        for f in [2.0, 8.0, 30.0] {
            let low = evaluate_band_limited(&sine(f, 100.0, 20.0), 100.0, &wk, Method::Iir, None)
                .unwrap();
            assert_eq!(low.bandwidth_limited_hz, Some(50.0));
            assert_eq!(low.method, Method::Fft);
            // the same tone at 1000 Hz, the band covered: the same a_w
            let full =
                evaluate_band_limited(&sine(f, 1000.0, 20.0), 1000.0, &wk, Method::Iir, None)
                    .unwrap();
            assert_eq!(full.bandwidth_limited_hz, None);
            let (a, b) = (low.metrics.a_w_mps2, full.metrics.a_w_mps2);
            assert!((a / b - 1.0).abs() < 0.01, "{f} Hz: {a} vs {b}");
        }
    }
}
