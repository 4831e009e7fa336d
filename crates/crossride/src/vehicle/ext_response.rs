//! [`input_response`]: the transfer function that a linear extension puts
//! between the road under the front wheel and the base model's seat and
//! floor, so that the frequency-domain Monte Carlo can run an extended model
//! exactly as [`super::extended::ModelSpec::simulate`] does in time.
//!
//! `wheelbase` superposes the response to the road delayed by `L/dx`
//! samples (linear interpolation between samples, as `extended::shifted`
//! does), `tire_envelope` averages the road over `len/dx` samples (as
//! `extended::moving_average`, fractional ends included). The nonlinear
//! extensions have no transfer function: `None`.

use super::extended::Extension;
use rustfft::num_complex::Complex64;

/// G(e^{jθ}) of `ext` at digital frequency `theta_rad` (per sample), road
/// samples `dx_m` apart; the extended seat (or floor) response is
/// `G · H_base`. `None` for a nonlinear extension.
pub fn input_response(ext: &Extension, theta_rad: f64, dx_m: f64) -> Option<Complex64> {
    match ext {
        Extension::None | Extension::GpsLatency { .. } => Some(Complex64::new(1.0, 0.0)),
        Extension::Wheelbase {
            wheelbase_m,
            rear_share,
        } => {
            // y[i] = (1−f)·x[i−K] + f·x[i−K+1], with lag = K − f.
            let lag = wheelbase_m / dx_m;
            let k = lag.ceil();
            let f = k - lag;
            let z = |d: f64| Complex64::from_polar(1.0, -theta_rad * d);
            let rear = z(k) * (1.0 - f) + z(k - 1.0) * f;
            Some(Complex64::new(1.0 - rear_share, 0.0) + rear * *rear_share)
        }
        Extension::TireEnvelope { contact_length_m } => {
            let n = contact_length_m / dx_m;
            if n <= 1.0 {
                return Some(Complex64::new(1.0, 0.0));
            }
            let m = ((n - 1.0) / 2.0).floor();
            let e = (n - (2.0 * m + 1.0)) / 2.0;
            let sum: f64 = (1..=m as usize)
                .map(|j| 2.0 * (theta_rad * j as f64).cos())
                .sum();
            let ends = 2.0 * e * (theta_rad * (m + 1.0)).cos();
            Some(Complex64::new((1.0 + sum + ends) / n, 0.0))
        }
        Extension::DamperAsymmetry { .. } | Extension::WheelLiftoff { .. } => None,
        // The parts act in series on the road (footprint, then the two
        // axles' delays): their responses multiply.
        Extension::Combined { parts } => parts.iter().try_fold(Complex64::new(1.0, 0.0), |g, x| {
            Some(g * input_response(x, theta_rad, dx_m)?)
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::extended::ModelSpec;
    use crate::vehicle::{Discrete, QuarterCarParams};

    /// Settled response to a sinusoid, measured in time after a long run-in,
    /// against G·H at that frequency.
    fn check(ext: Extension, speed_mps: f64) {
        let dt = 1e-3;
        let dx = speed_mps * dt;
        let p = QuarterCarParams::default();
        let spec = ModelSpec {
            vehicle: p.clone(),
            extension: ext.clone(),
        };
        let d = Discrete::new(&p, dt).unwrap();
        for f_hz in [0.7, 3.0, 11.0, 31.0] {
            let w = std::f64::consts::TAU * f_hz * dt;
            let n = 40_000;
            let road: Vec<f64> = (0..n).map(|i| 0.01 * (w * i as f64).sin()).collect();
            let out = spec.simulate(&road, dt, speed_mps).unwrap();
            let g = input_response(&ext, w, dx).unwrap() * d.seat_response(w) * 0.01;
            // 10 s well inside the run (the footprint holds the last
            // samples at the end): project on sin and cos.
            let (mut s, mut c) = (0.0, 0.0);
            for (i, y) in out
                .seat_acc_mps2
                .iter()
                .enumerate()
                .take(n - 2_000)
                .skip(n - 12_000)
            {
                s += y * (w * i as f64).sin();
                c += y * (w * i as f64).cos();
            }
            let meas = Complex64::new(s, c) * (2.0 / 10_000.0);
            assert!(
                (meas - g).norm() <= 1e-6 * g.norm() + 1e-9,
                "{ext:?} at {f_hz} Hz: time {meas} vs G·H {g}"
            );
        }
    }

    #[test]
    fn wheelbase_matches_the_time_domain_model() {
        let ext = Extension::Wheelbase {
            wheelbase_m: 2.65,
            rear_share: 0.45,
        };
        check(ext.clone(), 30.0 / 3.6);
        check(ext, 47.0 / 3.6);
    }

    #[test]
    fn tire_envelope_matches_the_time_domain_model() {
        check(
            Extension::TireEnvelope {
                contact_length_m: 0.23,
            },
            10.0 / 3.6,
        );
        check(
            Extension::TireEnvelope {
                contact_length_m: 0.31,
            },
            43.0 / 3.6,
        );
    }

    #[test]
    fn a_rear_axle_behind_an_enveloping_tyre_matches_the_time_domain_model() {
        let ext = Extension::combine([
            Extension::Wheelbase {
                wheelbase_m: 2.62,
                rear_share: 0.4,
            },
            Extension::TireEnvelope {
                contact_length_m: 0.16,
            },
        ]);
        assert_eq!(ext.parts().len(), 2);
        check(ext.clone(), 30.0 / 3.6);
        check(ext, 47.0 / 3.6);
    }

    #[test]
    fn nonlinear_extensions_have_none() {
        let e = Extension::DamperAsymmetry {
            rebound_to_compression: 2.0,
        };
        assert!(input_response(&e, 0.1, 0.01).is_none());
        let with_tyre = e.with(&Extension::TireEnvelope {
            contact_length_m: 0.2,
        });
        assert!(input_response(&with_tyre, 0.1, 0.01).is_none());
        assert!(input_response(&with_tyre.linear_part(), 0.1, 0.01).is_some());
    }
}
