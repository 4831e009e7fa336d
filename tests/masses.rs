//! Cars whose masses are not the paper's (issue #23): synthesized field days
//! with the seat-and-driver, quarter-body and wheel masses drawn within
//! ±25 % of Table 2 (`crossride-synth --masses`). The calibration never
//! sees the truth file; only this test compares.
//!
//! Every mass, spring and damper scaled by one factor gives the same
//! accelerations, so the masses are judged as ratios to the quarter body,
//! and the k that follows against the truth. The synthesizer's metadata
//! records the driver and the curb weight (a weighed car) unless told
//! `--masses-unrecorded`.
mod common;
use crossride::calibrate::calibration::{calibrate, Calibration};
use crossride::calibrate::record::CalibrateConfig;
use crossride::calibrate::vehicle_fit::{FitConfig, Param};
use serde_json::Value;

/// Seat and driver, quarter body, wheel, kg: the car, then two more
/// within ±25 % of Table 2 (110, 274, 41.1).
const CARS: [[f64; 3]; 3] = [
    [95.0, 330.0, 36.0],
    [130.0, 230.0, 49.0],
    [88.0, 300.0, 47.0],
];

struct Day {
    truth: Value,
    cal: Calibration,
}

/// The calibration's settings with fewer resamples and table cells (k and
/// the vehicle are fitted as by default; only intervals and tables are
/// cruder), and the given free set.
fn config(free: &[Param]) -> CalibrateConfig {
    CalibrateConfig {
        bootstrap: 20,
        table_runs: 2,
        table_speeds_kmh: vec![30.0],
        fit: FitConfig {
            free: free.to_vec(),
            ..FitConfig::default()
        },
        ..CalibrateConfig::default()
    }
}

fn days(seed: u64, car: [f64; 3], frees: &[&[Param]]) -> Vec<Day> {
    let masses = format!("{}:{}:{}", car[0], car[1], car[2]);
    let day = common::synth_day(seed, &["--masses", &masses]);
    let data = day.data();
    frees
        .iter()
        .map(|free| Day {
            truth: day.truth.clone(),
            cal: calibrate(&data, &day.cat, &config(free)).unwrap(),
        })
        .collect()
}

/// Largest |k − truth| over the crossings, the surface's k and the a_wz
/// match (the model's), and whether every estimated severity is the true
/// one.
fn k_errors(d: &Day) -> (f64, f64, bool) {
    let places = d.truth["places"].as_array().unwrap();
    let (mut worst, mut worst_awz, mut right) = (0.0f64, 0.0f64, true);
    for (id, f) in &d.cal.crossings {
        let t = places.iter().find(|p| p["id"] == id.as_str()).unwrap();
        let truth = t["k"].as_f64().unwrap();
        let err = f.k - truth;
        let err_awz = f.model_k().0 - truth;
        eprintln!(
            "  {id}: k {:.3} truth {truth} ({err:+.3}; a_wz match {err_awz:+.3}) {:?}",
            f.k, f.severity
        );
        worst = worst.max(err.abs());
        worst_awz = worst_awz.max(err_awz.abs());
        right &= t["severity_true"].as_str() == Some(f.severity.as_str());
    }
    (worst, worst_awz, right)
}

/// The fitted `name` over M1 against the truth's `key` over its M1.
fn ratio(d: &Day, name: &str, key: &str) -> (f64, f64) {
    let v = &d.cal.vehicle;
    let car = &d.truth["vehicle"];
    (
        v[name].value / v["M1"].value,
        car[key].as_f64().unwrap() / car["m1_kg"].as_f64().unwrap(),
    )
}

#[test]
fn a_weighed_car_gives_its_seat_share_and_what_the_passes_tell_of_its_wheel() {
    use crossride::calibrate::vehicle_fit::DEFAULT_FREE;
    let table2 = &DEFAULT_FREE[..5];
    for (i, car) in CARS.into_iter().enumerate() {
        // the car also with the masses held at Table 2's, as before
        let frees: Vec<&[Param]> = if i == 0 {
            vec![&DEFAULT_FREE[..], table2]
        } else {
            vec![&DEFAULT_FREE[..]]
        };
        let got = days(4100 + i as u64, car, &frees);
        let d = &got[0];
        let v = &d.cal.vehicle;
        // the capture records the driver and the curb weight: the seat's
        // share of the car is known, whatever the fit does with the wheel
        let (mse, mse_truth) = ratio(d, "Mse", "mse_kg");
        let (m2, m2_truth) = ratio(d, "M2", "m2_kg");
        eprintln!(
            "car {car:?}: Mse/M1 {mse:.4} (truth {mse_truth:.4}), M2/M1 {m2:.4} (truth {m2_truth:.4}, {:+.1} %), free {}, identifiable {:?}",
            100.0 * (m2 / m2_truth - 1.0),
            v["M2"].free,
            d.cal.fit.identifiable
        );
        assert!(!v["M1"].free && !v["Mse"].free, "{car:?}");
        // M_se / M1 = share × (1 + M2/M1): off only by the wheel's error
        // times its share of the quarter car
        let wheel_share = m2_truth / (1.0 + m2_truth);
        let tol = 1e-3 + wheel_share * (m2 / m2_truth - 1.0).abs();
        assert!(
            (mse / mse_truth - 1.0).abs() < tol,
            "{car:?}: Mse/M1 {mse} vs {mse_truth}"
        );
        let quarter = v["M1"].value + v["M2"].value;
        let curb = d.truth["vehicle"]["curb_weight_kg_in_metadata"]
            .as_f64()
            .unwrap();
        assert!(
            (4.0 * quarter / curb - 1.0).abs() < 1e-9,
            "{car:?}: {quarter} kg"
        );
        if v["M2"].free {
            // fitted: its interval (the road's share in it) holds the truth
            let ci = v["M2"].ci95.map(|m| m / v["M1"].value);
            assert!(
                ci[0] < m2_truth && m2_truth < ci[1],
                "{car:?}: {ci:?} vs {m2_truth}"
            );
        } else {
            // held at Table 2's ratio, and said so
            assert!(
                d.cal
                    .not_fitted
                    .iter()
                    .any(|n| n.contains("M2 not told from its start")),
                "{car:?}: {:?}",
                d.cal.not_fitted
            );
        }
        if d.cal.fit.identifiable.iter().any(|n| n == "M2") {
            assert!(
                (m2 / m2_truth - 1.0).abs() < 0.05,
                "{car:?}: M2/M1 {m2} vs {m2_truth}"
            );
        }
        let (worst, worst_awz, right) = k_errors(d);
        assert!(right, "{car:?}: a severity wrong");
        // Issue #23 asks ±0.15 at every crossing: the surface's k from
        // the spectra holds it on these cars (docs/calibrate.md: 0.051–
        // 0.121 on these three days)
        assert!(worst <= 0.15, "{car:?}: worst k error {worst}");
        if let Some(old) = got.get(1) {
            eprintln!("  with Table 2's masses:");
            let (_, worst_awz_old, _) = k_errors(old);
            // the model's k follows the car: with Table 2's masses the
            // a_wz match is off by much more
            assert!(
                worst_awz < worst_awz_old - 0.1,
                "{car:?}: worst a_wz-match error {worst_awz} with the car's masses, {worst_awz_old} with Table 2's"
            );
        }
    }
}

#[test]
fn without_the_cars_weight_the_scale_is_an_assumption_and_the_wheel_is_not_claimed() {
    // the car of docs/calibrate.md whose wheel came out 7.9 % off and was
    // reported identifiable, when the metadata named Table 2's car
    let car = [100.0, 310.0, 45.0];
    let masses = format!("{}:{}:{}", car[0], car[1], car[2]);
    let day = common::synth_day(4104, &["--masses", &masses, "--masses-unrecorded"]);
    let data = day.data();
    let cal = calibrate(
        &data,
        &day.cat,
        &config(&crossride::calibrate::vehicle_fit::DEFAULT_FREE),
    )
    .unwrap();
    let d = Day {
        truth: day.truth.clone(),
        cal,
    };
    assert!(
        d.cal
            .not_fitted
            .iter()
            .any(|n| n.contains("no curb weight")),
        "{:?}",
        d.cal.not_fitted
    );
    let (m2, m2_truth) = ratio(&d, "M2", "m2_kg");
    eprintln!(
        "M2/M1 {m2:.4} (truth {m2_truth:.4}, {:+.1} %), identifiable {:?}",
        100.0 * (m2 / m2_truth - 1.0),
        d.cal.fit.identifiable
    );
    if d.cal.fit.identifiable.iter().any(|n| n == "M2") {
        assert!(
            (m2 / m2_truth - 1.0).abs() < 0.05,
            "M2/M1 {m2} vs {m2_truth}"
        );
    }
    let (_, _, right) = k_errors(&d);
    assert!(right, "a severity wrong");
}
