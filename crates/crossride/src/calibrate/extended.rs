//! Monte Carlo a_wz with an extended vehicle model ([`Extension`]): the
//! route every stage takes once `diagnose` (or the user, with `--model`) has
//! chosen an extension, so that tables, `simulate` and the survey's model
//! curves use the same model.
//!
//! [`model_values`] picks the route: the linear extensions (`wheelbase`,
//! `tire_envelope`; `gps_latency` leaves the vehicle as it is) run on the
//! frequency-domain fast path ([`PassPlan::with_extension`]), the nonlinear
//! ones (`damper_asymmetry`, `wheel_liftoff`) in time
//! ([`time_domain_values`]: the same profiles, [`PRE_ROLL_S`] of the same
//! periodic road first so the start does not count, RK4). The tests check
//! the two routes against each other on the linear extensions.

use super::montecarlo::{plan_values, McError, PassConfig, PassPlan, ReferencePlan};
use crate::rng::Stream;
use crate::vehicle::extended::{Extension, ModelSpec};
use rayon::prelude::*;

/// Seconds of the same periodic road driven before the section on the
/// time-domain route. The slowest free mode of the paper's car decays as
/// e^{−ζωt} with ζω ≈ 1.8 s⁻¹ (docs/sim.md), so 5 s leave e^{−9}.
pub const PRE_ROLL_S: f64 = 5.0;

/// a_wz of `runs` runs of `cfg` with its vehicle extended by `ext`, run i
/// from `Stream::new(seed, i)` (the same profiles on either route).
///
/// # Errors
/// [`McError`] for unusable geometry, speed or vehicle.
pub fn model_values(
    cfg: &PassConfig,
    ext: &Extension,
    runs: usize,
    seed: u64,
) -> Result<Vec<f64>, McError> {
    match PassPlan::with_extension(cfg, ext) {
        Ok(plan) => Ok(plan_values(&plan, runs, seed)),
        Err(McError::Nonlinear { .. }) => time_domain_values(cfg, ext, runs, seed),
        Err(e) => Err(e),
    }
}

/// The time-domain route of [`model_values`], for any extension.
///
/// # Errors
/// [`McError`] for unusable geometry, speed or vehicle.
pub fn time_domain_values(
    cfg: &PassConfig,
    ext: &Extension,
    runs: usize,
    seed: u64,
) -> Result<Vec<f64>, McError> {
    let plan = ReferencePlan::new(cfg)?;
    let pre = (PRE_ROLL_S * cfg.fs_hz).round() as usize;
    let model = ModelSpec {
        vehicle: cfg.params.clone(),
        extension: ext.clone(),
    };
    let dt_s = 1.0 / cfg.fs_hz;
    let w = plan.window();
    (0..runs as u64)
        .into_par_iter()
        .map(|r| {
            let road = plan.road(&mut Stream::new(seed, r), pre);
            let mut seat = model.simulate(&road, dt_s, cfg.speed_mps)?.seat_acc_mps2;
            plan.wk().filter_in_place(&mut seat);
            let win = &seat[pre + w.start..pre + w.end];
            Ok((win.iter().map(|v| v * v).sum::<f64>() / win.len().max(1) as f64).sqrt())
        })
        .collect()
}

/// Is `ext` linear (a fast path and exact k scaling exist)?
pub fn is_linear(ext: &Extension) -> bool {
    crate::vehicle::ext_response::input_response(ext, 0.0, 1.0).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::roughness::section;
    use crate::road::geometry::Crossing;
    use crate::vehicle::QuarterCarParams;

    fn cfg(speed_kmh: f64) -> PassConfig {
        PassConfig {
            section: section(&Crossing::paper(2), 6.0),
            speed_mps: speed_kmh / 3.6,
            fs_hz: 1000.0,
            params: QuarterCarParams::default(),
        }
    }

    fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x / y - 1.0).abs() < tol, "{what} run {i}: {x} vs {y}");
        }
    }

    #[test]
    fn the_fast_path_of_a_linear_extension_equals_the_time_domain_model() {
        let exts = [
            Extension::Wheelbase {
                wheelbase_m: 2.65,
                rear_share: 0.45,
            },
            Extension::TireEnvelope {
                contact_length_m: 0.25,
            },
        ];
        for ext in exts {
            for kmh in [20.0, 43.0] {
                let fast = model_values(&cfg(kmh), &ext, 3, 5).unwrap();
                let slow = time_domain_values(&cfg(kmh), &ext, 3, 5).unwrap();
                close(&fast, &slow, 2e-3, &format!("{ext:?} {kmh} km/h"));
            }
        }
    }

    #[test]
    fn the_extensions_change_the_answer_and_none_does_not() {
        let c = cfg(40.0);
        let base = model_values(&c, &Extension::None, 4, 2).unwrap();
        let plain = crate::calibrate::montecarlo::monte_carlo_values(&c, 4, 2).unwrap();
        assert_eq!(base, plain);
        let wb = model_values(
            &c,
            &Extension::Wheelbase {
                wheelbase_m: 2.6,
                rear_share: 0.45,
            },
            4,
            2,
        )
        .unwrap();
        assert!(wb
            .iter()
            .zip(&base)
            .all(|(a, b)| (a / b - 1.0).abs() > 0.01));
    }

    #[test]
    fn a_symmetric_damper_on_the_rk4_route_is_the_base_model() {
        let c = cfg(30.0);
        let base = model_values(&c, &Extension::None, 3, 8).unwrap();
        let sym = model_values(
            &c,
            &Extension::DamperAsymmetry {
                rebound_to_compression: 1.0,
            },
            3,
            8,
        )
        .unwrap();
        close(&sym, &base, 2e-3, "ratio 1");
        let asym = model_values(
            &c,
            &Extension::DamperAsymmetry {
                rebound_to_compression: 3.0,
            },
            3,
            8,
        )
        .unwrap();
        assert!(asym
            .iter()
            .zip(&base)
            .any(|(a, b)| (a / b - 1.0).abs() > 0.01));
    }
}
