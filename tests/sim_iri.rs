//! IRI (ASTM E1926) against an independent computation.
use crossride::rng::Stream;
use crossride::road::iri::{golden_car, IRI_SPEED_MPS};
use crossride::road::{iri_m_per_km, random_profile, IsoClass, ProfileSpec, RoadProfile};

/// Independent IRI: smooth the heights with the 250 mm moving average, drive the
/// Golden Car over the *displacement* (not slope) with RK4 and the road linear
/// between samples, integrate |ż_s − ż_u| over the length.
fn iri_rk4(p: &RoadProfile) -> f64 {
    let base = ((0.25 / p.dx_m).round() as usize).max(1);
    let y: Vec<f64> = p
        .heights_m
        .windows(base + 1)
        .map(|w| w[1..].iter().sum::<f64>() / base as f64)
        .collect();
    let (k1, k2, c, mu) = (653.0, 63.3, 6.0, 0.15);
    let f = |x: [f64; 4], u: f64| -> [f64; 4] {
        let s = k2 * (x[2] - x[0]) + c * (x[3] - x[1]);
        [x[1], s, x[3], (-s + k1 * (u - x[2])) / mu]
    };
    let dt = p.dx_m / 80.0 * 3.6;
    let sub = 4;
    let h = dt / sub as f64;
    let mut x = [y[0], 0.0, y[0], 0.0];
    let mut sum = 0.0;
    for w in y.windows(2) {
        for s in 0..sub {
            let u = |t: f64| w[0] + (w[1] - w[0]) * t / dt;
            let t = s as f64 * h;
            let add = |x: [f64; 4], d: [f64; 4], a: f64| [0, 1, 2, 3].map(|i| x[i] + a * d[i]);
            let a1 = f(x, u(t));
            let a2 = f(add(x, a1, h / 2.0), u(t + h / 2.0));
            let a3 = f(add(x, a2, h / 2.0), u(t + h / 2.0));
            let a4 = f(add(x, a3, h), u(t + h));
            x = [0, 1, 2, 3].map(|i| x[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]));
        }
        sum += (x[1] - x[3]).abs() * dt;
    }
    sum / ((y.len() - 1) as f64 * p.dx_m) * 1000.0
}

#[test]
fn iri_matches_an_independent_rk4_computation() {
    for (i, (k, dx)) in [(4.0, 0.05), (6.0, 0.1), (3.0, 0.25)]
        .into_iter()
        .enumerate()
    {
        let spec = ProfileSpec::new(k, 1500.0, dx).unwrap();
        let p = random_profile(&spec, &mut Stream::new(5, i as u64));
        let (a, b) = (iri_m_per_km(&p).unwrap(), iri_rk4(&p));
        assert!((a / b - 1.0).abs() < 0.002, "k {k} dx {dx}: {a} vs {b}");
    }
}

#[test]
fn golden_car_matrix_is_the_published_model() {
    // ASTM E1926: k1 = 653, k2 = 63.3, c = 6, μ = 0.15; the sprung-mass row
    // reads −k2, −c, k2, c.
    let (a, b) = golden_car();
    assert_eq!(
        (a[(1, 0)], a[(1, 1)], a[(1, 2)], a[(1, 3)]),
        (-63.3, -6.0, 63.3, 6.0)
    );
    assert!((b[3] - 653.0 / 0.15).abs() < 1e-9);
    assert!((IRI_SPEED_MPS - 22.2222).abs() < 1e-3);
}

#[test]
fn class_means_have_roughly_the_iri_domain_md_quotes() {
    // domain.md §7: "roughly A 2.1, B 4.2, C 8.5, D 17, E 34 m/km" (a factor 2
    // per class, since IRI scales with 2^k). One 2 km realisation each: allow ±15 %.
    for (c, want) in [
        (IsoClass::A, 2.1),
        (IsoClass::B, 4.2),
        (IsoClass::C, 8.5),
        (IsoClass::D, 17.0),
    ] {
        let spec = ProfileSpec::new(c.mean_k(), 2000.0, 0.1).unwrap();
        let p = random_profile(&spec, &mut Stream::new(9, c as u64));
        let iri = iri_m_per_km(&p).unwrap();
        assert!((iri / want - 1.0).abs() < 0.15, "{c:?}: {iri} vs {want}");
    }
}
