//! Exact frequency-domain weighting, the reference method: [`weight_fft`]
//! multiplies the spectrum of the zero-padded record by the analog H(j2πf) of
//! the [`Weighting`] at every bin and transforms back ([`weight_fft_pair`] does
//! two channels in one complex transform).
//!
//! The record is padded with enough zeros (30 slowest time constants of the
//! weighting, at least 1 s) that the circular convolution never wraps: the
//! response to the record, including its decaying tail, ends inside the padding.
//! Before the transform the first sample `x[0]` is subtracted, so the record is
//! read as "at its first value since forever", the same convention as the IIR's
//! settled start ([`super::Sos::sosfilt_settled`]). A constant (gravity) then has
//! no edge at the start; its only edge is at the end of the record, and causality
//! keeps that edge's response in the padding, after the last output sample. The
//! mean is not subtracted: that would put a step of `x[0] − mean` at the start.
use super::weighting::{AnalogBiquad, Weighting};
use rustfft::num_complex::Complex64;

/// Zero padding used for `w` at `fs_hz`, samples.
pub fn padding_samples(w: &Weighting, fs_hz: f64) -> usize {
    ((30.0 * w.slowest_time_constant_s()).max(1.0) * fs_hz).ceil() as usize
}

/// The smallest length `>= n` of the form 2^a·3^b·5^c (fast for rustfft).
pub fn good_size(n: usize) -> usize {
    let mut best = n.next_power_of_two();
    let mut p5 = 1usize;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            let mut m = p35;
            while m < n {
                m *= 2;
            }
            best = best.min(m);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

/// The weighted signal of `x` sampled at `fs_hz` (same length as `x`).
pub fn weight_fft(w: &Weighting, x: &[f64], fs_hz: f64) -> Vec<f64> {
    let x0 = x.first().copied().unwrap_or(0.0);
    let buf = x.iter().map(|&v| Complex64::new(v - x0, 0.0)).collect();
    let y = filter_spectrum(buf, x.len(), fs_hz, w, response_fn(w));
    y.iter().map(|c| c.re).collect()
}

/// Two channels of equal rate weighted in one complex transform: `a` rides in
/// the real part, `b` in the imaginary part (the weighting is a real filter, so
/// they do not mix).
pub fn weight_fft_pair(w: &Weighting, a: &[f64], b: &[f64], fs_hz: f64) -> (Vec<f64>, Vec<f64>) {
    let n = a.len().max(b.len());
    let (a0, b0) = (first(a), first(b));
    let buf = (0..n)
        .map(|i| {
            let re = a.get(i).map_or(0.0, |v| v - a0);
            let im = b.get(i).map_or(0.0, |v| v - b0);
            Complex64::new(re, im)
        })
        .collect();
    let y = filter_spectrum(buf, n, fs_hz, w, response_fn(w));
    (
        y[..a.len()].iter().map(|c| c.re).collect(),
        y[..b.len()].iter().map(|c| c.im).collect(),
    )
}

fn first(x: &[f64]) -> f64 {
    x.first().copied().unwrap_or(0.0)
}

/// The analog response of `w` as a closure, its sections computed once.
pub(crate) fn response_fn(w: &Weighting) -> impl Fn(f64) -> Complex64 {
    let secs: Vec<AnalogBiquad> = w.analog_sections();
    let gain = w.gain;
    move |f| {
        secs.iter()
            .fold(Complex64::new(gain, 0.0), |h, s| h * s.response(f))
    }
}

/// Zero-pad `buf` (holding `n` samples), multiply its spectrum by `h(f)` and
/// transform back; returns the first `n` samples. `h` must be Hermitian
/// (h(−f) = conj h(f)); the Nyquist bin takes the real part.
pub(crate) fn filter_spectrum(
    mut buf: Vec<Complex64>,
    n: usize,
    fs_hz: f64,
    w: &Weighting,
    h: impl Fn(f64) -> Complex64,
) -> Vec<Complex64> {
    let len = good_size(n + padding_samples(w, fs_hz));
    buf.resize(len, Complex64::new(0.0, 0.0));
    crate::plans::forward(len).process(&mut buf);
    apply_response(&mut buf, fs_hz, h);
    crate::plans::inverse(len).process(&mut buf);
    buf.truncate(n);
    buf
}

/// Multiply a full complex spectrum by `h` at its bin frequencies and by 1/len.
pub(crate) fn apply_response(spec: &mut [Complex64], fs_hz: f64, h: impl Fn(f64) -> Complex64) {
    let len = spec.len();
    let scale = 1.0 / len as f64;
    let df = fs_hz / len as f64;
    spec[0] *= h(0.0).re * scale;
    for k in 1..len.div_ceil(2) {
        let hk = h(k as f64 * df) * scale;
        spec[k] *= hk;
        spec[len - k] *= hk.conj();
    }
    if len.is_multiple_of(2) {
        spec[len / 2] *= h(fs_hz / 2.0).re * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_sizes() {
        assert_eq!(good_size(1000), 1000);
        assert_eq!(good_size(1001), 1024);
        assert_eq!(good_size(3_617_000), 3_645_000); // 2^3·3^6·5^4
        for n in [1, 7, 97, 12_345] {
            let g = good_size(n);
            assert!(g >= n);
            let mut m = g;
            for p in [2, 3, 5] {
                while m.is_multiple_of(p) {
                    m /= p;
                }
            }
            assert_eq!(m, 1);
        }
    }

    #[test]
    fn pair_equals_two_singles() {
        let w = Weighting::wk();
        let a: Vec<f64> = (0..5000).map(|i| ((i * 37) % 101) as f64 * 0.01).collect();
        let b: Vec<f64> = (0..5000)
            .map(|i| ((i * 53) % 89) as f64 * -0.02 + 9.8)
            .collect();
        let (ya, yb) = weight_fft_pair(&w, &a, &b, 1000.0);
        let (sa, sb) = (weight_fft(&w, &a, 1000.0), weight_fft(&w, &b, 1000.0));
        for i in 0..5000 {
            assert!((ya[i] - sa[i]).abs() < 1e-12 && (yb[i] - sb[i]).abs() < 1e-12);
        }
    }
}
