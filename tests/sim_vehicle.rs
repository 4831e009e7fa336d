//! The quarter car: exact discretisation against RK4, against the analytic
//! sine response and against Parseval on a bump; modes; flat road.
use crossride::rng::Stream;
use crossride::road::{random_profile, ProfileSpec};
use crossride::vehicle::{simulate, simulate_rk4, Discrete, QuarterCarParams};
use rustfft::num_complex::Complex64;

/// Seat acceleration per metre of road at ω, solved from Eqs. 2–4 directly:
/// (−ω²M + jωC + K) Z = F·z_r, a 3×3 complex system by Cramer's rule.
fn seat_h(p: &QuarterCarParams, w: f64) -> Complex64 {
    let j = Complex64::new(0.0, 1.0);
    let (ks, k1, k2) = (p.k_se_n_per_m, p.k1_n_per_m, p.k2_n_per_m);
    let (cs, c1) = (p.c_se_ns_per_m, p.c1_ns_per_m);
    let s = j * w;
    let seat = ks + cs * s;
    let susp = k1 + c1 * s;
    let m = [
        [p.m_se_kg * s * s + seat, -seat, Complex64::new(0.0, 0.0)],
        [-seat, p.m1_kg * s * s + seat + susp, -susp],
        [Complex64::new(0.0, 0.0), -susp, p.m2_kg * s * s + susp + k2],
    ];
    let f = [
        Complex64::new(0.0, 0.0),
        Complex64::new(0.0, 0.0),
        Complex64::new(k2, 0.0),
    ];
    let det3 = |a: [[Complex64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let mut m0 = m;
    for r in 0..3 {
        m0[r][0] = f[r];
    }
    s * s * det3(m0) / det3(m)
}

/// sinc²(ωT/2), the gain of linear interpolation at ωT.
fn sinc2(wt: f64) -> f64 {
    let x = wt / 2.0;
    (x.sin() / x).powi(2)
}

#[test]
fn exact_discretisation_matches_independent_rk4() {
    let p = QuarterCarParams::default();
    let spec = ProfileSpec::new(6.0, 40.0, 30.0 / 3.6 / 1000.0).unwrap();
    let road = random_profile(&spec, &mut Stream::new(1, 0)).heights_m;
    let exact = simulate(&p, &road, 1e-3).unwrap();
    let rk = simulate_rk4(&p, &road, 1e-3, 8).unwrap();
    let scale = exact
        .seat_acc_mps2
        .iter()
        .map(|a| a.abs())
        .fold(0.0, f64::max);
    for (name, a, b) in [
        ("seat", &exact.seat_acc_mps2, &rk.seat_acc_mps2),
        ("floor", &exact.floor_acc_mps2, &rk.floor_acc_mps2),
    ] {
        let err = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            err < 1e-6 * scale.max(1.0),
            "{name}: {err} vs scale {scale}"
        );
    }
    let err = exact
        .suspension_defl_m
        .iter()
        .zip(&rk.suspension_defl_m)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-9, "suspension {err}");
}

#[test]
fn steady_state_sine_response_matches_the_analytic_transfer_function() {
    let p = QuarterCarParams::default();
    let fs = 1000.0;
    for f_hz in [0.7, 1.0, 3.0, 10.7, 25.0] {
        let w = std::f64::consts::TAU * f_hz;
        let n = 30_000;
        let road: Vec<f64> = (0..n).map(|i| 0.005 * (w * i as f64 / fs).sin()).collect();
        let out = simulate(&p, &road, 1.0 / fs).unwrap();
        // Project the last 10 s onto sin and cos (whole cycles: 10·f).
        let (mut a, mut b) = (0.0, 0.0);
        let tail = 10_000;
        for i in n - tail..n {
            let t = i as f64 / fs;
            a += out.seat_acc_mps2[i] * (w * t).sin();
            b += out.seat_acc_mps2[i] * (w * t).cos();
        }
        let got = Complex64::new(a, b) * (2.0 / tail as f64) / 0.005;
        // The road is held linear between samples: a sampled sine seen through
        // that hold has gain sinc²(ωT/2) (images above fs/2 are negligible here).
        let want = seat_h(&p, w) * sinc2(w / fs);
        assert!(
            (got - want).norm() < 2e-4 * want.norm(),
            "{f_hz} Hz: {got} vs {want}"
        );
    }
}

#[test]
fn discrete_transfer_function_matches_the_analytic_one() {
    let p = QuarterCarParams::default();
    let d = Discrete::new(&p, 1e-3).unwrap();
    for f_hz in [0.5, 1.0, 5.0, 10.7, 40.0] {
        let w = std::f64::consts::TAU * f_hz;
        let got = d.seat_response(w * 1e-3);
        let want = seat_h(&p, w) * sinc2(w * 1e-3);
        assert!(
            (got - want).norm() < 2e-4 * want.norm(),
            "{f_hz} Hz: {got} vs {want}"
        );
    }
}

#[test]
fn full_model_has_the_body_and_wheel_hop_modes() {
    let modes = QuarterCarParams::default().modes();
    let under: Vec<_> = modes.iter().filter(|m| m.zeta < 1.0).collect();
    assert!(
        under
            .iter()
            .any(|m| (m.f_hz - 1.0).abs() < 0.1 && (m.zeta - 0.31).abs() < 0.05),
        "{modes:?}"
    );
    assert!(
        under
            .iter()
            .any(|m| (m.f_hz - 10.7).abs() < 0.4 && (m.zeta - 0.30).abs() < 0.05),
        "{modes:?}"
    );
}

#[test]
fn flat_road_gives_zero_response_in_both_integrators() {
    let p = QuarterCarParams::default();
    let road = vec![-0.42; 2000];
    let rk = simulate_rk4(&p, &road, 1e-3, 2).unwrap();
    assert!(rk.seat_acc_mps2.iter().all(|a| a.abs() < 1e-12));
    let ex = simulate(&p, &road, 1e-3).unwrap();
    assert!(ex.tire_defl_m.iter().all(|d| d.abs() < 1e-12));
}

/// Fourier transform of the haversine bump (H/2)(1 − cos Ωt), 0 ≤ t ≤ T, Ω = 2π/T:
/// X(s) = (H/2)(1 − e^{−sT}) Ω² / (s (s² + Ω²)).
fn bump_ft(h: f64, t_s: f64, w: f64) -> Complex64 {
    let s = Complex64::new(0.0, w);
    let om = std::f64::consts::TAU / t_s;
    (1.0 - (-s * t_s).exp()) * (h / 2.0) * om * om / (s * (s * s + om * om))
}

#[test]
fn symmetric_bump_energy_matches_the_analytic_prediction() {
    // Parseval: ∫a² dt = (1/π)∫₀^∞ |H(jω) X(jω)|² dω, at several speeds.
    let p = QuarterCarParams::default();
    let fs = 1000.0;
    for kmh in [10.0, 27.0, 50.0] {
        let t_bump: f64 = 3.0 / (kmh / 3.6);
        let nb = (t_bump * fs).round() as usize;
        let t_bump = nb as f64 / fs;
        let mut road = vec![0.0; 20_000];
        for i in 0..=nb {
            let t = i as f64 / fs;
            road[1000 + i] = 0.04 * (1.0 - (std::f64::consts::TAU * t / t_bump).cos());
        }
        let out = simulate(&p, &road, 1.0 / fs).unwrap();
        let e_sim: f64 = out.seat_acc_mps2.iter().map(|a| a * a).sum::<f64>() / fs;
        let (dw, wmax) = (0.002, 2.0 * std::f64::consts::PI * 300.0);
        let mut e_th = 0.0;
        let mut w = dw / 2.0;
        while w < wmax {
            e_th += (seat_h(&p, w) * bump_ft(0.08, t_bump, w)).norm_sqr() * dw;
            w += dw;
        }
        e_th /= std::f64::consts::PI;
        assert!(
            (e_sim / e_th - 1.0).abs() < 0.005,
            "{kmh} km/h: sim {e_sim} vs {e_th}"
        );
    }
}
