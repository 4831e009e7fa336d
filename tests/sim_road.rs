//! Road profiles: Eq. 6 and its FFT twin have the spectrum ISO 8608 defines,
//! and the class fit recovers k.
use crossride::rng::Stream;
use crossride::road::{
    eq6_profile, fft_profile, fit_profile, gd_n0_from_k, random_phases, welch, IsoClass,
    ProfileSpec,
};

/// Welch PSD averaged over `reps` independent profiles of `spec`.
fn mean_psd(spec: &ProfileSpec, reps: u64, seed: u64, eq6: bool) -> (Vec<f64>, Vec<f64>) {
    let mut acc: Vec<f64> = Vec::new();
    let mut n = Vec::new();
    for r in 0..reps {
        let ph = random_phases(&mut Stream::new(seed, r), spec.harmonics());
        let p = if eq6 {
            eq6_profile(spec, &ph)
        } else {
            fft_profile(spec, &ph)
        };
        let psd = welch(&p.heights_m, p.dx_m, 256).unwrap();
        if acc.is_empty() {
            acc = vec![0.0; psd.gd_m3.len()];
            n = psd.n_cpm.clone();
        }
        for (a, g) in acc.iter_mut().zip(&psd.gd_m3) {
            *a += g / reps as f64;
        }
    }
    (n, acc)
}

#[test]
fn eq6_and_fft_profiles_have_the_same_psd_within_sampling_error() {
    // Different seeds: independent realisations, compared band by band.
    let spec = ProfileSpec::new(6.0, 204.8, 0.1).unwrap();
    let (n, a) = mean_psd(&spec, 8, 1, true);
    let (_, b) = mean_psd(&spec, 8, 2, false);
    // Bands of 8 bins, 8 profiles × ~15 segments each: relative SE of a band
    // mean is well under 5 %; allow 15 %.
    let mut worst: f64 = 0.0;
    for band in (4..100).step_by(8) {
        let sa: f64 = a[band..band + 8].iter().sum();
        let sb: f64 = b[band..band + 8].iter().sum();
        worst = worst.max((sa / sb).ln().abs());
        // And both follow Gd(n) = Gd(n0)(n/n0)^-2 (Hann leakage is small here).
        let theory: f64 = n[band..band + 8]
            .iter()
            .map(|f| gd_n0_from_k(6.0) * (f / 0.1).powi(-2))
            .sum();
        assert!(
            (sa / theory).ln().abs() < 0.2,
            "band {band}: {sa} vs {theory}"
        );
    }
    assert!(worst < 0.15, "largest band log ratio {worst}");
}

#[test]
fn class_fit_recovers_k_within_a_tenth_on_long_profiles() {
    for (i, k) in [3.0, 5.0, 6.5, 8.0].into_iter().enumerate() {
        let spec = ProfileSpec::new(k, 3000.0, 0.1).unwrap();
        let ph = random_phases(&mut Stream::new(7, i as u64), spec.harmonics());
        let fit = fit_profile(&fft_profile(&spec, &ph)).unwrap();
        assert!((fit.k - k).abs() < 0.1, "k {k}: fitted {}", fit.k);
        assert!((fit.w - 2.0).abs() < 0.1, "k {k}: w {}", fit.w);
    }
    // The published cosine sum itself, on a shorter (O(N·M)) profile.
    let spec = ProfileSpec::new(5.0, 800.0, 0.1).unwrap();
    let ph = random_phases(&mut Stream::new(8, 0), spec.harmonics());
    let fit = fit_profile(&eq6_profile(&spec, &ph)).unwrap();
    assert!((fit.k - 5.0).abs() < 0.1, "eq6 fitted {}", fit.k);
    // k = 5 sits on the C/D boundary: the fit lands in C or D, nowhere else.
    assert!(matches!(fit.class, IsoClass::C | IsoClass::D));
}

#[test]
fn sampled_at_the_papers_spacing_the_profile_keeps_its_variance() {
    // v/1000 at 30 km/h against 5 cm: real FFT profiles at both spacings, their
    // measured variances against Σ Gd(n_i)·Δn over the lines n_i = i/L up to
    // Nyquist, with Gd(n) = 2^(2k−1)·10⁻⁶·(n/n0)⁻² (ISO 8608, n0 = 0.1 c/m)
    // written out here rather than taken from the library.
    let k = 5.0;
    let theory = |dx: f64| -> f64 {
        let n = (33.0_f64 / dx).round();
        let dn = 1.0 / (n * dx);
        let lines = (n / 2.0).floor() as usize;
        (1..=lines)
            .map(|i| 2f64.powf(2.0 * k - 1.0) * 1e-6 * (i as f64 * dn / 0.1).powi(-2) * dn)
            .sum()
    };
    let measured = |dx: f64, seed: u64| -> f64 {
        let spec = ProfileSpec::new(k, 33.0, dx).unwrap();
        let ph = random_phases(&mut Stream::new(seed, 0), spec.harmonics());
        let h = fft_profile(&spec, &ph).heights_m;
        let mean = h.iter().sum::<f64>() / h.len() as f64;
        h.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / h.len() as f64
    };
    let (coarse, fine) = (0.05, 30.0 / 3.6 / 1000.0);
    let (tc, tf) = (theory(coarse), theory(fine));
    for seed in 0..6 {
        let (vc, vf) = (measured(coarse, 40 + seed), measured(fine, 40 + seed));
        // Whole periods over L: the lines are orthogonal, so only the Nyquist
        // line's cos²φ (a 1e-5 share) varies between seeds.
        assert!((vc / tc - 1.0).abs() < 1e-3, "seed {seed}: {vc} vs {tc}");
        assert!((vf / tf - 1.0).abs() < 1e-3, "seed {seed}: {vf} vs {tf}");
        // The finer road adds little power above the coarse Nyquist.
        assert!(vf > vc && vf / vc < 1.01, "seed {seed}: {vc} {vf}");
    }
}
