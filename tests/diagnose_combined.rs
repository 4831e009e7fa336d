//! Several effects hidden in one synthesized field day at once, as a real
//! car has them: `diagnose` must name each of them, with its parameter,
//! and no other (issue #20).
//!
//! The parameters are drawn from each seed (not fixed values the code
//! could learn); the day is written by `crossride-synth` into a temporary
//! folder and the library's `diagnose` reads only the capture and the
//! catalogue. Only this test reads the truth.
mod common;
use crossride::diagnose::{diagnose, CauseName, DiagnoseConfig, Diagnosis};
use crossride::rng::Stream;

fn run(seed: u64, effects: &[String]) -> Diagnosis {
    let extra: Vec<&str> = effects
        .iter()
        .flat_map(|e| ["--effect", e.as_str()])
        .collect();
    let day = common::synth_day_of(seed, "15", &extra);
    diagnose(&day.data(), &day.cat, None, &DiagnoseConfig::default()).unwrap()
}

fn draw(seed: u64, stream: u64, lo: f64, hi: f64) -> f64 {
    let v = Stream::new(seed, stream).uniform_in(lo, hi);
    (v * 1000.0).round() / 1000.0
}

/// Every hidden cause kept, each with its truth inside its interval, no
/// other cause kept, each step's gain real: `Err` says what failed.
fn all_found(d: &Diagnosis, hidden: &[(CauseName, f64)]) -> Result<(), String> {
    let kept: Vec<CauseName> = d.causes.iter().map(|s| s.cause).collect();
    let mut want: Vec<CauseName> = hidden.iter().map(|h| h.0).collect();
    let mut got = kept.clone();
    want.sort_by_key(|c| c.as_str());
    got.sort_by_key(|c| c.as_str());
    if want != got {
        return Err(format!(
            "kept {kept:?}, hidden {want:?} (dropped {:?})",
            d.dropped
        ));
    }
    for (cause, truth) in hidden {
        let s = d.causes.iter().find(|s| s.cause == *cause).unwrap();
        if !(s.heldout_gain > 0.0 && s.significance < 0.05) {
            return Err(format!(
                "{cause:?}: gain {} p {}",
                s.heldout_gain, s.significance
            ));
        }
        let p = s
            .parameter
            .as_ref()
            .ok_or(format!("{cause:?}: no parameter"))?;
        if !(p.ci95[0] <= *truth && *truth <= p.ci95[1]) {
            return Err(format!(
                "{cause:?}: truth {truth} outside {:?} (value {})",
                p.ci95, p.value
            ));
        }
    }
    // the model a user simulates next holds every cause found
    let parts: Vec<&str> = d.model.extension.parts().iter().map(|p| p.name()).collect();
    for (cause, _) in hidden {
        if *cause != CauseName::GpsLatency && !parts.contains(&cause.as_str()) {
            return Err(format!("{cause:?} not in the model {parts:?}"));
        }
    }
    Ok(())
}

/// Run the seeds with the effects `make(seed)` draws; require every hidden
/// cause found (and no other) on at least `need` of them.
fn require(seeds: &[u64], need: usize, make: &dyn Fn(u64) -> Vec<(CauseName, String, f64)>) {
    common::require_seeds(seeds, need, "all hidden causes", |seed| {
        let hidden = make(seed);
        let effects: Vec<String> = hidden.iter().map(|h| h.1.clone()).collect();
        let truths: Vec<(CauseName, f64)> = hidden.iter().map(|h| (h.0, h.2)).collect();
        let r = all_found(&run(seed, &effects), &truths);
        (format!("{effects:?}"), r)
    });
}

#[test]
fn a_rear_axle_and_an_enveloping_tyre_are_both_named() {
    // On 5 fresh matrix days of this pair both were named on 3 (the
    // misses: the rear axle not named beside the tyre), no other cause on
    // any, the intervals holding the truth on 7 of 8 (docs/diagnose.md):
    // two of three are required here.
    let make = |seed| {
        let l = draw(seed, 1, 2.4, 3.0);
        let c = draw(seed, 2, 0.15, 0.32);
        vec![
            (CauseName::Wheelbase, format!("wheelbase:{l}"), l),
            (CauseName::TireEnvelope, format!("tire_envelope:{c}"), c),
        ]
    };
    require(&[361, 362, 363], 2, &make);
}
