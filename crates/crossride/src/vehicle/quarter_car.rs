//! The paper's quarter car with seat (Eqs. 2–4, Table 2) as a state-space model.
//!
//! States `x = [z_se, z1, z2, ż_se, ż1, ż2]` (m, m/s) measured from static
//! equilibrium, input the road height `z_r` under a point-contact tire. Gravity
//! is taken out: a car at rest on a level road has x = [z_r, z_r, z_r, 0, 0, 0].

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Standard gravity, m/s².
pub const G_MPS2: f64 = 9.80665;

/// 6×6 state matrix.
pub type Mat6 = SMatrix<f64, 6, 6>;
/// 6-vector.
pub type Vec6 = SVector<f64, 6>;

/// Quarter car with seat, paper Table 2 (defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuarterCarParams {
    /// Seat plus driver mass M_se, kg.
    pub m_se_kg: f64,
    /// Quarter sprung mass M1, kg.
    pub m1_kg: f64,
    /// Quarter unsprung mass M2, kg.
    pub m2_kg: f64,
    /// Seat stiffness K_se, N/m.
    pub k_se_n_per_m: f64,
    /// Suspension stiffness K1, N/m.
    pub k1_n_per_m: f64,
    /// Tire stiffness K2, N/m.
    pub k2_n_per_m: f64,
    /// Seat damping c_se, N·s/m.
    pub c_se_ns_per_m: f64,
    /// Suspension damping c1, N·s/m.
    pub c1_ns_per_m: f64,
}

impl Default for QuarterCarParams {
    fn default() -> Self {
        QuarterCarParams {
            m_se_kg: 110.0,
            m1_kg: 274.0,
            m2_kg: 41.1,
            k_se_n_per_m: 8000.0,
            k1_n_per_m: 17344.2,
            k2_n_per_m: 178922.0,
            c_se_ns_per_m: 3000.0,
            c1_ns_per_m: 1644.0,
        }
    }
}

/// A vibration mode: natural frequency and damping ratio of a complex pole
/// pair (or of a real pole, with ζ ≥ 1 meaning overdamped).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Mode {
    /// Undamped natural frequency |λ|/2π, Hz.
    pub f_hz: f64,
    /// Damping ratio −Re λ / |λ|.
    pub zeta: f64,
}

impl QuarterCarParams {
    /// The seat on its cushion alone, floor to seat: what turns a measured
    /// floor into a seat estimate ([`crate::comfort::SeatModel`]).
    pub fn seat_model(&self) -> crate::comfort::SeatModel {
        crate::comfort::SeatModel {
            mass_kg: self.m_se_kg,
            stiffness_n_per_m: self.k_se_n_per_m,
            damping_ns_per_m: self.c_se_ns_per_m,
        }
    }

    /// Every parameter finite and positive?
    pub fn is_valid(&self) -> bool {
        [
            self.m_se_kg,
            self.m1_kg,
            self.m2_kg,
            self.k_se_n_per_m,
            self.k1_n_per_m,
            self.k2_n_per_m,
            self.c_se_ns_per_m,
            self.c1_ns_per_m,
        ]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
    }

    /// Continuous state matrix A and input vector B (ẋ = A x + B z_r).
    pub fn state_space(&self) -> (Mat6, Vec6) {
        let (ms, m1, m2) = (self.m_se_kg, self.m1_kg, self.m2_kg);
        let (ks, k1, k2) = (self.k_se_n_per_m, self.k1_n_per_m, self.k2_n_per_m);
        let (cs, c1) = (self.c_se_ns_per_m, self.c1_ns_per_m);
        let mut a = Mat6::zeros();
        a[(0, 3)] = 1.0;
        a[(1, 4)] = 1.0;
        a[(2, 5)] = 1.0;
        let rows = [
            [-ks / ms, ks / ms, 0.0, -cs / ms, cs / ms, 0.0],
            [
                ks / m1,
                -(ks + k1) / m1,
                k1 / m1,
                cs / m1,
                -(cs + c1) / m1,
                c1 / m1,
            ],
            [0.0, k1 / m2, -(k1 + k2) / m2, 0.0, c1 / m2, -c1 / m2],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                a[(3 + r, c)] = *v;
            }
        }
        let mut b = Vec6::zeros();
        b[5] = k2 / m2;
        (a, b)
    }

    /// Static tire load (whole quarter car plus seat and driver on the tire), N.
    pub fn static_tire_load_n(&self) -> f64 {
        (self.m_se_kg + self.m1_kg + self.m2_kg) * G_MPS2
    }

    /// Static tire deflection, m (23 mm with Table 2).
    pub fn static_tire_deflection_m(&self) -> f64 {
        self.static_tire_load_n() / self.k2_n_per_m
    }

    /// Modes of the full model, lowest frequency first (complex pairs once).
    pub fn modes(&self) -> Vec<Mode> {
        modes_of(&self.state_space().0)
    }

    /// Modes of the vehicle alone (seat mass rigidly added to the body, as the
    /// Golden Car scaling in domain.md §3 quotes them).
    pub fn vehicle_modes(&self) -> Vec<Mode> {
        let m1 = self.m1_kg + self.m_se_kg;
        let (m2, k1, k2, c1) = (
            self.m2_kg,
            self.k1_n_per_m,
            self.k2_n_per_m,
            self.c1_ns_per_m,
        );
        let a = nalgebra::Matrix4::new(
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            -k1 / m1,
            k1 / m1,
            -c1 / m1,
            c1 / m1,
            k1 / m2,
            -(k1 + k2) / m2,
            c1 / m2,
            -c1 / m2,
        );
        modes_from(a.complex_eigenvalues().iter())
    }
}

fn modes_of(a: &Mat6) -> Vec<Mode> {
    modes_from(a.complex_eigenvalues().iter())
}

fn modes_from<'a>(eig: impl Iterator<Item = &'a nalgebra::Complex<f64>>) -> Vec<Mode> {
    let mut out: Vec<Mode> = eig
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let w = l.norm();
            Mode {
                f_hz: w / std::f64::consts::TAU,
                zeta: -l.re / w,
            }
        })
        .collect();
    out.sort_by(|x, y| x.f_hz.total_cmp(&y.f_hz));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_tire_deflection_is_23_mm() {
        let d = QuarterCarParams::default().static_tire_deflection_m();
        assert!((d - 0.0233).abs() < 0.0005, "{d}");
    }

    #[test]
    fn vehicle_modes_match_domain_md() {
        // domain.md §3: about 1.0 Hz body (ζ ≈ 0.31) and 10.7 Hz wheel hop (ζ ≈ 0.30).
        let m = QuarterCarParams::default().vehicle_modes();
        let pairs: Vec<&Mode> = m.iter().filter(|m| m.zeta < 1.0).collect();
        assert_eq!(pairs.len(), 2, "{m:?}");
        assert!((pairs[0].f_hz - 1.0).abs() < 0.08, "{m:?}");
        assert!((pairs[0].zeta - 0.31).abs() < 0.03, "{m:?}");
        assert!((pairs[1].f_hz - 10.7).abs() < 0.3, "{m:?}");
        assert!((pairs[1].zeta - 0.30).abs() < 0.03, "{m:?}");
    }

    #[test]
    fn seat_alone_is_overdamped_at_1_36_hz() {
        // Independent: a seat on a rigid floor, ω = √(K/M), ζ = c/(2√(KM)).
        let p = QuarterCarParams::default();
        let w = (p.k_se_n_per_m / p.m_se_kg).sqrt();
        let zeta = p.c_se_ns_per_m / (2.0 * (p.k_se_n_per_m * p.m_se_kg).sqrt());
        assert!((w / std::f64::consts::TAU - 1.36).abs() < 0.01);
        assert!((zeta - 1.6).abs() < 0.02);
    }
}
