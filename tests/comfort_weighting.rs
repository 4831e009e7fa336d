//! The weightings against ISO 2631-1 Table 3, the realised IIR against the analog
//! definition and ISO 8041-1 tolerances, and sine tests at every band centre
//! for the three methods.
use crossride::comfort::weighting::{band_centre_hz, WK_TABLE, WK_TABLE_FIRST_BAND};
use crossride::comfort::{a_w_window, Method, Sos, Weighting};
use std::f64::consts::PI;

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

/// The analog Wk written out from domain.md §2, independently of the library.
fn wk_by_hand(f: f64) -> f64 {
    let s = |x: f64| x * 2.0 * PI;
    let w = s(f);
    // |H| of (s² + a s + b) at s = jw is |b − w² + j a w|.
    let quad = |a: f64, b: f64| ((b - w * w).powi(2) + (a * w).powi(2)).sqrt();
    let q1 = 1.0 / 2f64.sqrt();
    let (w1, w2, w4, w5, w6) = (s(0.4), s(100.0), s(12.5), s(2.37), s(3.35));
    let hp = w * w / quad(w1 / q1, w1 * w1);
    let lp = w2 * w2 / quad(w2 / q1, w2 * w2);
    let tr = (1.0 + (w / w4).powi(2)).sqrt() * w4 * w4 / quad(w4 / 0.63, w4 * w4);
    let st = quad(w5 / 0.91, w5 * w5) / quad(w6 / 0.91, w6 * w6);
    hp * lp * tr * st
}

/// The printed table values carry three significant digits; we allow one unit
/// in the last printed digit (the formula at nominal frequencies differs from
/// the printed value by up to 0.55 of a unit, at 1.25 Hz: 484.55 printed 484).
fn last_digit_unit(v: f64) -> f64 {
    10f64.powf(v.log10().floor() - 2.0)
}

#[test]
fn wk_formula_reproduces_table_3_at_nominal_frequencies() {
    let wk = Weighting::wk();
    for &(f, milli) in WK_TABLE.iter() {
        let got = wk.magnitude(f) * 1000.0;
        assert!(
            (got - milli).abs() <= last_digit_unit(milli),
            "{f} Hz: formula {got:.3}, table {milli}"
        );
        assert!((wk.magnitude(f) - wk_by_hand(f)).abs() < 1e-12 * wk_by_hand(f).max(1e-3));
    }
}

#[test]
fn table_is_at_nominal_not_exact_centres() {
    // At exact centres 10^(n/10) the formula misses the table by up to 2.5 %
    // (160 Hz: 29.2 vs 28.5), far more than one printed digit: the table is at
    // nominal frequencies, which is what the test above uses.
    let wk = Weighting::wk();
    let worst = WK_TABLE
        .iter()
        .enumerate()
        .map(|(i, &(_, milli))| {
            let fe = band_centre_hz(WK_TABLE_FIRST_BAND + i as i32);
            (wk.magnitude(fe) * 1000.0 / milli - 1.0).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst > 0.02, "{worst}");
}

/// ISO 8041-1 tolerance on the realised weighting at `f` (relative to the
/// nominal weighting), `None` where none applies.
fn iso8041_tolerance(f: f64) -> Option<(f64, f64)> {
    if (0.631..=63.1).contains(&f) {
        Some((0.89, 1.12))
    } else if (0.251..0.631).contains(&f) || (63.1..=158.5).contains(&f) {
        Some((0.79, 1.26))
    } else {
        None
    }
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

#[test]
fn iir_at_1000_hz_within_0_1_db_from_0_5_to_80_hz() {
    for w in Weighting::all() {
        let sos = Sos::design(&w, 1000.0);
        let (lo, hi) = if w.name == "Wf" {
            (0.08, 0.63)
        } else {
            (0.5, 80.0)
        };
        for f in log_grid(lo, hi, 400) {
            let e = db(sos.response(f).norm()) - db(w.magnitude(f));
            assert!(e.abs() < 0.1, "{} at {f:.3} Hz: {e:+.4} dB", w.name);
        }
    }
}

#[test]
fn iir_at_1000_hz_within_iso_8041_tolerances() {
    for w in Weighting::all().into_iter().filter(|w| w.name != "Wf") {
        let sos = Sos::design(&w, 1000.0);
        for f in log_grid(0.251, 158.5, 300) {
            let (lo, hi) = iso8041_tolerance(f).expect("inside the tolerance ranges");
            let r = sos.response(f).norm() / w.magnitude(f);
            assert!(
                (lo..=hi).contains(&r),
                "{} at {f:.2} Hz: ratio {r:.4}",
                w.name
            );
        }
    }
}

#[test]
fn plain_bilinear_is_measurably_worse() {
    // The reason for the tuned design: plain bilinear (the Python peer) loses
    // about 0.6 dB at 100 Hz.
    let w = Weighting::wk();
    let plain = Sos::try_design_with(&w, 1000.0, crossride::comfort::Design::Bilinear).unwrap();
    let e = db(plain.response(100.0).norm()) - db(w.magnitude(100.0));
    assert!((-0.7..-0.5).contains(&e), "{e}");
    let tuned = Sos::design(&w, 1000.0);
    assert!((db(tuned.response(100.0).norm()) - db(w.magnitude(100.0))).abs() < 0.05);
}

/// a_w of a unit sine at `f` over whole cycles after a lead-in, by `method`.
fn sine_a_w(f: f64, fs: f64, method: Method) -> f64 {
    // The band filters ring longest (τ = 2/(π·bandwidth), 5.5 s at 0.5 Hz).
    let lead_s = if method == Method::Bands {
        12.0 + 20.0 / (PI * 0.2308 * f)
    } else {
        12.0
    };
    let window_s = (20.0f64).max(4.0 / f);
    let cycles = (window_s * f).round();
    let n_win = (cycles * fs / f).round() as usize;
    let n_lead = (lead_s * fs) as usize;
    let x: Vec<f64> = (0..n_lead + n_win)
        .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
        .collect();
    let from = n_lead as f64 / fs;
    let to = (n_lead + n_win) as f64 / fs;
    a_w_window(&x, fs, &Weighting::wk(), method, from, to).unwrap()
}

#[test]
fn fft_sines_within_0_01_db_at_every_table_band() {
    for &(f, milli) in WK_TABLE.iter() {
        let got = sine_a_w(f, 1000.0, Method::Fft) * 2f64.sqrt();
        let e = db(got) - db(wk_by_hand(f));
        assert!(e.abs() < 0.01, "{f} Hz: {e:+.5} dB");
        assert!(
            (got * 1000.0 - milli).abs() <= last_digit_unit(milli),
            "{f} Hz vs table"
        );
    }
}

#[test]
fn iir_sines_at_every_band_centre() {
    for n in -10..=26 {
        let f = band_centre_hz(n);
        let r = sine_a_w(f, 1000.0, Method::Iir) * 2f64.sqrt() / wk_by_hand(f);
        if (0.5..=80.0).contains(&f) {
            assert!(db(r).abs() < 0.1, "{f:.3} Hz: {:+.4} dB", db(r));
        } else if let Some((lo, hi)) = iso8041_tolerance(f) {
            assert!((lo..=hi).contains(&r), "{f:.3} Hz: ratio {r}");
        }
    }
}

#[test]
fn band_method_sines_carry_the_documented_tonal_bias() {
    // A tone at a band centre reads sqrt(3/π · Σ_j |B_j(f)|² w_j²): the bands
    // are scaled to their nominal noise bandwidth (× 3/π in power), and the
    // neighbours leak |B|² = 1/(1 + Ω⁶), Ω = (f² − fc²)/(f·bw), computed here
    // from the closed form.
    let edge = 10f64.powf(0.05);
    for n in -3..=19 {
        let i = (n - WK_TABLE_FIRST_BAND) as usize;
        let f = band_centre_hz(n);
        let mut want2 = 0.0;
        for (j, &(_, milli)) in WK_TABLE.iter().enumerate() {
            let fc = band_centre_hz(WK_TABLE_FIRST_BAND + j as i32);
            let om = (f * f - fc * fc) / (f * fc * (edge - 1.0 / edge));
            want2 += (milli / 1000.0).powi(2) / (1.0 + om.powi(6));
        }
        let want = (want2 * 3.0 / PI).sqrt();
        // 250 Hz keeps the bands up to 100 Hz and costs a quarter of 1000 Hz.
        let got = sine_a_w(f, 250.0, Method::Bands) * 2f64.sqrt();
        assert!(
            (got / want - 1.0).abs() < 1e-3,
            "{f:.3} Hz: {got} vs {want}"
        );
        // ... which is 0.3–1.2 % below the table factor (docs: about −0.8 %).
        let bias = got / (WK_TABLE[i].1 / 1000.0) - 1.0;
        eprintln!("band tone bias {f:.3} Hz: {:+.2} %", 100.0 * bias);
        assert!(
            (-0.012..-0.003).contains(&bias),
            "{f:.3} Hz: bias {bias:+.4}"
        );
    }
}
