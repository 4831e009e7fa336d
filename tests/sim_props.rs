//! No input panics: arbitrary geometry, spacing and CSV text give values or
//! typed errors.
mod common;

use crossride::calibrate::{PassConfig, PassPlan};
use crossride::rng::Stream;
use crossride::road::{iri_m_per_km, profile_from_csv, Bump, Crossing, Section};
use crossride::vehicle::QuarterCarParams;
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-f64::INFINITY),
        1e-9..1e-3f64
    ]
}

proptest! {
    #![proptest_config(common::seeded(48, 0x7369_6d5f))]

    #[test]
    fn crossing_sections_never_panic(tracks in 0u8..4, approach in any_f64(), gauge in any_f64(),
            width in any_f64(), depth in any_f64(), k in any_f64(), lead in any_f64(), dx in any_f64()) {
        let c = Crossing { tracks, approach_m: approach, gauge_m: gauge, between_tracks_m: 3.0,
            groove_width_m: width, groove_depth_m: depth, panel: Default::default() };
        let s = Section::crossing(c, k, lead);
        if let Ok(spec) = s.spec(dx) {
            if spec.samples < 200_000 {
                let road = s.sample(dx, &mut Stream::new(1, 0)).unwrap();
                prop_assert!(road.window.end <= road.profile.heights_m.len());
                prop_assert!(road.profile.heights_m.iter().all(|h| h.is_finite()));
            }
        }
    }

    #[test]
    fn bump_passes_never_panic(chord in any_f64(), height in any_f64(), speed in any_f64()) {
        let cfg = PassConfig {
            section: Section::bump(Bump { chord_m: chord, height_m: height, lead_m: 5.0 }, 10.0),
            speed_mps: speed,
            fs_hz: 1000.0,
            params: QuarterCarParams::default(),
        };
        if let Ok(plan) = PassPlan::new(&cfg) {
            let a = plan.awz(&mut Stream::new(2, 0));
            prop_assert!(a.is_finite() && a >= 0.0);
        }
    }

    #[test]
    fn csv_text_never_panics(text in "[0-9a-z,.\\-\\n ]{0,200}") {
        if let Ok(p) = profile_from_csv(&text, "x.csv") {
            let _ = iri_m_per_km(&p);
        }
    }
}
