//! International Roughness Index (ASTM E1926) with Sayers' algorithm.
//!
//! The Golden Car (k1 = 653, k2 = 63.3, c = 6 s⁻¹, μ = 0.15 per unit sprung
//! mass) runs at 80 km/h over the profile's slope, smoothed by a 250 mm moving
//! average; the state-transition matrices [`golden_car_matrices`] are the exact
//! discretisation (matrix exponential) for the profile's spacing, which for
//! 0.25 m reproduces the matrices Sayers printed. [`iri_m_per_km`] is the
//! average rectified suspension slope |ż_s − ż_u|/v in m/km.

use super::profile::RoadProfile;
use super::RoadError;
use nalgebra::{Matrix4, Vector4};

/// IRI simulation speed, m/s (80 km/h).
pub const IRI_SPEED_MPS: f64 = 80.0 / 3.6;

/// Golden Car state matrix A and input vector B (states z_s, ż_s, z_u, ż_u).
pub fn golden_car() -> (Matrix4<f64>, Vector4<f64>) {
    let (k1, k2, c, mu) = (653.0, 63.3, 6.0, 0.15);
    let a = Matrix4::new(
        0.0,
        1.0,
        0.0,
        0.0,
        -k2,
        -c,
        k2,
        c,
        0.0,
        0.0,
        0.0,
        1.0,
        k2 / mu,
        c / mu,
        -(k1 + k2) / mu,
        -c / mu,
    );
    (a, Vector4::new(0.0, 0.0, 0.0, k1 / mu))
}

/// Sayers' ST and PR for a profile spacing `dx_m`: ST = e^{A·dt},
/// PR = A⁻¹(ST − I)B with dt = dx / (80 km/h).
pub fn golden_car_matrices(dx_m: f64) -> (Matrix4<f64>, Vector4<f64>) {
    let (a, b) = golden_car();
    let st = (a * (dx_m / IRI_SPEED_MPS)).exp();
    let ainv = a.try_inverse().unwrap_or_else(Matrix4::zeros);
    let pr = ainv * (st - Matrix4::identity()) * b;
    (st, pr)
}

/// IRI of `profile` in m/km.
///
/// # Errors
/// [`RoadError::TooShort`] when the profile spans less than 1 m or fewer than 4
/// samples; [`RoadError::BadProfile`] for a spacing that is not positive.
pub fn iri_m_per_km(profile: &RoadProfile) -> Result<f64, RoadError> {
    let dx = profile.dx_m;
    let y = &profile.heights_m;
    if !(dx.is_finite() && dx > 0.0) {
        return Err(RoadError::BadProfile {
            k: f64::NAN,
            length_m: profile.length_m(),
            dx_m: dx,
            why: "spacing must be positive".into(),
        });
    }
    let base = ((0.25 / dx).round() as usize).max(1);
    if y.len() < base + 4 || profile.length_m() < 1.0 {
        return Err(RoadError::TooShort {
            samples: y.len(),
            needed: (base + 4).max((1.0 / dx).ceil() as usize),
        });
    }
    let (st, pr) = golden_car_matrices(dx);
    // Initial state: the average slope over the first 11 m (E1926 §8).
    let a = ((11.0 / dx).round() as usize).clamp(1, y.len() - 1);
    let s0 = (y[a] - y[0]) / (a as f64 * dx);
    let mut z = Vector4::new(s0, 0.0, s0, 0.0);
    let mut sum = 0.0;
    let steps = y.len() - base;
    for i in 0..steps {
        let slope = (y[i + base] - y[i]) / (base as f64 * dx);
        z = st * z + pr * slope;
        sum += (z[0] - z[2]).abs();
    }
    Ok(sum / steps as f64 * 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_reproduce_sayers_for_a_quarter_metre() {
        // domain.md §7, printed to 7 significant digits.
        let s: [[f64; 4]; 4] = [
            [0.9966071, 0.01091514, -0.002083274, 0.0003190145],
            [-0.5563044, 0.9438768, -0.8324718, 0.05064701],
            [0.02153176, 0.002126763, 0.7508714, 0.008221888],
            [3.335013, 0.3376467, -39.12762, 0.4347564],
        ];
        let p: [f64; 4] = [0.005476107, 1.388776, 0.2275968, 35.79262];
        let (st, pr) = golden_car_matrices(0.25);
        for i in 0..4 {
            for j in 0..4 {
                let tol = 2e-6 * s[i][j].abs().max(1e-3);
                assert!(
                    (st[(i, j)] - s[i][j]).abs() < tol,
                    "S[{i}][{j}] {}",
                    st[(i, j)]
                );
            }
            // P[0] is a small difference of large terms; Sayers' printed value
            // differs from the exact one by 1.8e-5 relative, the rest by < 1e-6.
            let tol = if i == 0 { 3e-5 } else { 2e-6 };
            assert!((pr[i] / p[i] - 1.0).abs() < tol, "P[{i}] {}", pr[i]);
        }
    }

    #[test]
    fn a_flat_or_inclined_road_has_zero_iri() {
        let p = RoadProfile {
            dx_m: 0.1,
            heights_m: (0..2000).map(|i| 0.01 * i as f64 * 0.1).collect(),
        };
        assert!(iri_m_per_km(&p).unwrap().abs() < 1e-9);
    }
}
