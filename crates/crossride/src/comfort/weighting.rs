//! ISO 2631-1 frequency weightings as data: [`Weighting`] holds the
//! parameters of the four-section analog definition (ISO 2631-1 Annex A,
//! ISO 8041-1), [`Weighting::response`] evaluates the analog H(j2πf), and
//! [`Weighting::analog_sections`] lists the sections as [`AnalogBiquad`]s for the
//! digital designs in [`super::sos`].
//!
//! ```
//! use crossride::comfort::Weighting;
//! let wk = Weighting::wk();
//! assert!((wk.magnitude(1.0) - 0.482).abs() < 0.0005);
//! ```
use rustfft::num_complex::Complex64;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// The acceleration-velocity transition `(1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// f3 in Hz; `None` means infinite (no numerator term), as in Wf.
    pub f3_hz: Option<f64>,
    /// f4 in Hz.
    pub f4_hz: f64,
    /// Q4 (quality factor, dimensionless).
    pub q4: f64,
}

/// The upward step `(s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpwardStep {
    /// f5 in Hz.
    pub f5_hz: f64,
    /// Q5 (quality factor, dimensionless).
    pub q5: f64,
    /// f6 in Hz.
    pub f6_hz: f64,
    /// Q6 (quality factor, dimensionless).
    pub q6: f64,
}

/// One ISO 2631-1 / ISO 8041-1 frequency weighting, defined by its analog
/// parameters. Band limiting is a second-order Butterworth high-pass at f1 and
/// low-pass at f2 (Q1 = Q2 = 1/√2).
#[derive(Clone, Debug, PartialEq)]
pub struct Weighting {
    /// Short name as ISO writes it: `Wk`, `Wd`, ...
    pub name: &'static str,
    /// What the weighting is for.
    pub purpose: &'static str,
    /// Band-limiting high-pass corner f1 in Hz.
    pub f1_hz: f64,
    /// Band-limiting low-pass corner f2 in Hz.
    pub f2_hz: f64,
    /// The a-v transition, if any.
    pub transition: Option<Transition>,
    /// The upward step, if any.
    pub step: Option<UpwardStep>,
    /// Overall gain K (1 for all ISO 2631-1 weightings; 1.024 for Wb).
    pub gain: f64,
}

/// An analog biquad `(b2 s² + b1 s + b0) / (a2 s² + a1 s + a0)`, s in rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalogBiquad {
    /// Numerator `[b0, b1, b2]` (ascending powers of s).
    pub b: [f64; 3],
    /// Denominator `[a0, a1, a2]` (ascending powers of s).
    pub a: [f64; 3],
    /// What the section is, for design choices: a high-pass has its double zero at DC.
    pub kind: SectionKind,
}

/// The role of an analog section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectionKind {
    /// Band-limiting high-pass (double zero at s = 0).
    HighPass,
    /// Band-limiting low-pass.
    LowPass,
    /// Acceleration-velocity transition.
    Transition,
    /// Upward step.
    Step,
}

impl AnalogBiquad {
    /// H(s) at s = j2πf.
    pub fn response(&self, f_hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, 2.0 * PI * f_hz);
        let num = self.b[0] + s * (self.b[1] + s * self.b[2]);
        let den = self.a[0] + s * (self.a[1] + s * self.a[2]);
        num / den
    }

    /// The poles (roots of the denominator), complex; one or two.
    pub fn poles(&self) -> Vec<Complex64> {
        quadratic_roots(self.a)
    }
}

/// Roots of `c0 + c1 s + c2 s²` (degree 1 if c2 == 0).
pub(crate) fn quadratic_roots(c: [f64; 3]) -> Vec<Complex64> {
    let [c0, c1, c2] = c;
    if c2 == 0.0 {
        return if c1 == 0.0 {
            vec![]
        } else {
            vec![Complex64::new(-c0 / c1, 0.0)]
        };
    }
    let disc = Complex64::new(c1 * c1 - 4.0 * c2 * c0, 0.0).sqrt();
    vec![(-c1 + disc) / (2.0 * c2), (-c1 - disc) / (2.0 * c2)]
}

fn w(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

const NAMES: [&str; 7] = ["wk", "wd", "wf", "wc", "we", "wj", "wb"];

impl Weighting {
    /// Wk: vertical (z) whole-body vibration, seated, standing, recumbent.
    pub fn wk() -> Self {
        Self::band(
            "Wk",
            "vertical whole-body vibration (z axis), comfort and health",
        )
        .with_transition(Some(12.5), 12.5, 0.63)
        .with_step(2.37, 0.91, 3.35, 0.91)
    }

    /// Wd: horizontal (x, y) whole-body vibration.
    pub fn wd() -> Self {
        Self::band("Wd", "horizontal whole-body vibration (x, y axes)").with_transition(
            Some(2.0),
            2.0,
            0.63,
        )
    }

    /// Wf: motion sickness (vertical, 0.1–0.5 Hz).
    pub fn wf() -> Self {
        Weighting {
            f1_hz: 0.08,
            f2_hz: 0.63,
            ..Self::band("Wf", "motion sickness (vertical)")
        }
        .with_transition(None, 0.25, 0.86)
        .with_step(0.0625, 0.80, 0.10, 0.80)
    }

    /// Wc: seat-back (x axis).
    pub fn wc() -> Self {
        Self::band("Wc", "seat-back vibration (x axis)").with_transition(Some(8.0), 8.0, 0.63)
    }

    /// We: rotational vibration (roll, pitch, yaw; rad/s²).
    pub fn we() -> Self {
        Self::band("We", "rotational vibration (rad/s²)").with_transition(Some(1.0), 1.0, 0.63)
    }

    /// Wj: vertical vibration under the head, recumbent.
    pub fn wj() -> Self {
        Self::band("Wj", "vertical vibration of the head, recumbent")
            .with_step(3.75, 0.91, 5.32, 0.91)
    }

    /// Wb: BS 6841 / ISO 2631-4 vertical weighting (railway), ISO 8041-1 parameters.
    pub fn wb() -> Self {
        Weighting {
            gain: 1.024,
            ..Self::band("Wb", "vertical vibration, railway (BS 6841, ISO 2631-4)")
        }
        .with_transition(Some(16.0), 16.0, 0.55)
        .with_step(2.5, 0.9, 4.0, 0.95)
    }

    /// Every weighting this module defines.
    pub fn all() -> Vec<Weighting> {
        NAMES.iter().filter_map(|n| Self::by_name(n)).collect()
    }

    /// Look a weighting up by name, case-insensitive (`wk`, `Wk`, `WK` ...).
    pub fn by_name(name: &str) -> Option<Weighting> {
        match name.to_ascii_lowercase().as_str() {
            "wk" => Some(Self::wk()),
            "wd" => Some(Self::wd()),
            "wf" => Some(Self::wf()),
            "wc" => Some(Self::wc()),
            "we" => Some(Self::we()),
            "wj" => Some(Self::wj()),
            "wb" => Some(Self::wb()),
            _ => None,
        }
    }

    fn band(name: &'static str, purpose: &'static str) -> Self {
        Weighting {
            name,
            purpose,
            f1_hz: 0.4,
            f2_hz: 100.0,
            transition: None,
            step: None,
            gain: 1.0,
        }
    }

    fn with_transition(mut self, f3_hz: Option<f64>, f4_hz: f64, q4: f64) -> Self {
        self.transition = Some(Transition { f3_hz, f4_hz, q4 });
        self
    }

    fn with_step(mut self, f5_hz: f64, q5: f64, f6_hz: f64, q6: f64) -> Self {
        self.step = Some(UpwardStep {
            f5_hz,
            q5,
            f6_hz,
            q6,
        });
        self
    }

    /// The analog sections, in the order high-pass, low-pass, transition, step.
    /// The gain K is not in them; see [`Weighting::gain`].
    pub fn analog_sections(&self) -> Vec<AnalogBiquad> {
        let (w1, w2) = (w(self.f1_hz), w(self.f2_hz));
        let q = FRAC_1_SQRT_2;
        let mut v = vec![
            AnalogBiquad {
                b: [0.0, 0.0, 1.0],
                a: [w1 * w1, w1 / q, 1.0],
                kind: SectionKind::HighPass,
            },
            AnalogBiquad {
                b: [w2 * w2, 0.0, 0.0],
                a: [w2 * w2, w2 / q, 1.0],
                kind: SectionKind::LowPass,
            },
        ];
        if let Some(t) = self.transition {
            let w4 = w(t.f4_hz);
            let b1 = t.f3_hz.map_or(0.0, |f3| 1.0 / w(f3));
            v.push(AnalogBiquad {
                b: [1.0, b1, 0.0],
                a: [1.0, 1.0 / (t.q4 * w4), 1.0 / (w4 * w4)],
                kind: SectionKind::Transition,
            });
        }
        if let Some(s) = self.step {
            let (w5, w6) = (w(s.f5_hz), w(s.f6_hz));
            v.push(AnalogBiquad {
                b: [w5 * w5, w5 / s.q5, 1.0],
                a: [w6 * w6, w6 / s.q6, 1.0],
                kind: SectionKind::Step,
            });
        }
        v
    }

    /// The analog transfer function H(j2πf), complex.
    pub fn response(&self, f_hz: f64) -> Complex64 {
        self.analog_sections()
            .iter()
            .fold(Complex64::new(self.gain, 0.0), |h, s| h * s.response(f_hz))
    }

    /// |H(j2πf)|.
    pub fn magnitude(&self, f_hz: f64) -> f64 {
        self.response(f_hz).norm()
    }

    /// The Nyquist frequency of a rate sampled below twice the band limit
    /// f2 (a phone at 100 Hz against Wk's 100 Hz), where the weighting can
    /// be applied up to Nyquist only; None at a rate that covers the band
    /// (or one that is not finite).
    pub fn band_limited_hz(&self, fs_hz: f64) -> Option<f64> {
        (fs_hz.is_finite() && fs_hz < 2.0 * self.f2_hz).then_some(fs_hz / 2.0)
    }

    /// The lowest rate a band-limited a_w is taken from: a quarter of f2
    /// (25 Hz for Wk, Nyquist at 12.5 Hz, the top of its flat band); below
    /// it too little of the band is left.
    pub fn least_rate_hz(&self) -> f64 {
        self.f2_hz / 4.0
    }

    /// The slowest decay time constant of the impulse response in s
    /// (1 / min |Re p| over all poles): how long start-up transients ring.
    pub fn slowest_time_constant_s(&self) -> f64 {
        let min_re = self
            .analog_sections()
            .iter()
            .flat_map(|s| s.poles())
            .map(|p| p.re.abs())
            .fold(f64::INFINITY, f64::min);
        1.0 / min_re
    }
}

/// The one-third-octave band of index `n` (ISO 266 / IEC 61260 base-10 bands):
/// exact centre `10^(n/10)` Hz. Band 0 is 1 Hz, band −10 is 0.1 Hz, band 20 is 100 Hz.
pub fn band_centre_hz(n: i32) -> f64 {
    10f64.powf(n as f64 / 10.0)
}

/// ISO 2631-1 Table 3: Wk weighting factors (×1000) at the nominal one-third-octave
/// band centres 0.1–400 Hz (band indices −10 ..= 26), as printed in the standard.
pub const WK_TABLE: [(f64, f64); 37] = [
    (0.1, 31.2),
    (0.125, 48.6),
    (0.16, 79.0),
    (0.2, 121.0),
    (0.25, 182.0),
    (0.315, 263.0),
    (0.4, 352.0),
    (0.5, 418.0),
    (0.63, 459.0),
    (0.8, 477.0),
    (1.0, 482.0),
    (1.25, 484.0),
    (1.6, 494.0),
    (2.0, 531.0),
    (2.5, 631.0),
    (3.15, 804.0),
    (4.0, 967.0),
    (5.0, 1039.0),
    (6.3, 1054.0),
    (8.0, 1036.0),
    (10.0, 988.0),
    (12.5, 902.0),
    (16.0, 768.0),
    (20.0, 636.0),
    (25.0, 513.0),
    (31.5, 405.0),
    (40.0, 314.0),
    (50.0, 246.0),
    (63.0, 186.0),
    (80.0, 132.0),
    (100.0, 88.7),
    (125.0, 54.0),
    (160.0, 28.5),
    (200.0, 15.2),
    (250.0, 7.90),
    (315.0, 3.98),
    (400.0, 1.95),
];

/// Band index of the first entry of [`WK_TABLE`] (0.1 Hz).
pub const WK_TABLE_FIRST_BAND: i32 = -10;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for w in Weighting::all() {
            assert_eq!(Weighting::by_name(w.name).unwrap(), w);
        }
        assert!(Weighting::by_name("wz").is_none());
        assert_eq!(Weighting::all().len(), 7);
    }

    #[test]
    fn band_limits_are_butterworth() {
        // |HP|² = 1/(1 + (f1/f)^4) for a Q = 1/√2 second-order high-pass.
        let s = Weighting::wk().analog_sections();
        let f = 0.3;
        let want = 1.0 / (1.0 + (0.4f64 / f).powi(4)).sqrt();
        assert!((s[0].response(f).norm() - want).abs() < 1e-12);
        let want_lp = 1.0 / (1.0 + (f / 100.0f64).powi(4)).sqrt();
        assert!((s[1].response(f).norm() - want_lp).abs() < 1e-12);
    }

    #[test]
    fn slow_time_constant_of_wk_is_the_high_pass() {
        // HP poles: Re p = -ω1/(2 Q1) = -2π·0.4/√2.
        let tau = Weighting::wk().slowest_time_constant_s();
        let want = 1.0 / (2.0 * PI * 0.4 / 2f64.sqrt());
        assert!((tau - want).abs() < 1e-9, "{tau} vs {want}");
    }
}
