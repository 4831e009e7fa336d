//! Exact discretisation of the linear quarter car, the road held linear
//! between samples (first-order hold), and the time-domain simulation.
//!
//! With the profile linear over a step T, `x[k+1] = Φ x[k] + Γ0 u[k] + Γ1 u[k+1]`
//! where `Φ = e^{AT}`, `F1 = ∫₀ᵀ e^{As} ds B`, `F2 = ∫₀ᵀ e^{A(T−τ)} B τ dτ`,
//! `Γ1 = F2/T`, `Γ0 = F1 − Γ1`; all three come from one matrix exponential of
//! the block matrix `[[A, B, 0], [0, 0, 1], [0, 0, 0]]·T` (scipy's `cont2discrete`
//! method `"foh"` realises the same map). [`Discrete::seat_response`] is the
//! exact transfer function of that recursion, used by the Monte Carlo fast path.

use super::quarter_car::{Mat6, QuarterCarParams, Vec6};
use super::VehicleError;
use nalgebra::SMatrix;
use rustfft::num_complex::Complex64;
use serde::Serialize;

/// The discretised model at one time step.
#[derive(Clone, Debug, PartialEq)]
pub struct Discrete {
    /// Time step, s.
    pub dt_s: f64,
    /// State transition e^{AT}.
    pub phi: Mat6,
    /// Input weight of `u[k]`.
    pub gamma0: Vec6,
    /// Input weight of `u[k+1]`.
    pub gamma1: Vec6,
    /// Output row of the seat acceleration (z̈_se = c·x).
    pub c_seat: Vec6,
    /// Output row of the floor (sprung mass) acceleration.
    pub c_floor: Vec6,
    /// The parameters it came from.
    pub params: QuarterCarParams,
}

/// Time histories of one simulation, one value per road sample.
#[derive(Clone, Debug, PartialEq, Default, Serialize)]
pub struct Outputs {
    /// Seat vertical acceleration z̈_se, m/s² (gravity excluded).
    pub seat_acc_mps2: Vec<f64>,
    /// Floor (sprung mass) vertical acceleration z̈1, m/s².
    pub floor_acc_mps2: Vec<f64>,
    /// Tire force, static load included, N (negative means the linear model
    /// pulls the road: a real wheel would have left it).
    pub tire_force_n: Vec<f64>,
    /// Suspension deflection z1 − z2, m.
    pub suspension_defl_m: Vec<f64>,
    /// Dynamic tire compression z_r − z2, m (beyond −static deflection the
    /// wheel lifts off).
    pub tire_defl_m: Vec<f64>,
}

impl Outputs {
    pub(crate) fn with_capacity(n: usize) -> Outputs {
        Outputs {
            seat_acc_mps2: Vec::with_capacity(n),
            floor_acc_mps2: Vec::with_capacity(n),
            tire_force_n: Vec::with_capacity(n),
            suspension_defl_m: Vec::with_capacity(n),
            tire_defl_m: Vec::with_capacity(n),
        }
    }

    /// One sample of the car at rest on level road (height 0), whose
    /// static tire load is `static_tire_load_n`.
    pub fn at_rest(static_tire_load_n: f64) -> Outputs {
        Outputs {
            seat_acc_mps2: vec![0.0],
            floor_acc_mps2: vec![0.0],
            tire_force_n: vec![static_tire_load_n],
            suspension_defl_m: vec![0.0],
            tire_defl_m: vec![0.0],
        }
    }

    /// These outputs behind `n` samples of `rest`'s first sample: a run
    /// that began where the road left level, put back on the record's
    /// clock.
    pub fn after_rest(self, n: usize, rest: &Outputs) -> Outputs {
        let pre = |r: &[f64], v: Vec<f64>| {
            let mut p = vec![r[0]; n];
            p.extend(v);
            p
        };
        Outputs {
            seat_acc_mps2: pre(&rest.seat_acc_mps2, self.seat_acc_mps2),
            floor_acc_mps2: pre(&rest.floor_acc_mps2, self.floor_acc_mps2),
            tire_force_n: pre(&rest.tire_force_n, self.tire_force_n),
            suspension_defl_m: pre(&rest.suspension_defl_m, self.suspension_defl_m),
            tire_defl_m: pre(&rest.tire_defl_m, self.tire_defl_m),
        }
    }

    /// Append one sample from the linear model's state and road height.
    pub(crate) fn push_linear(
        &mut self,
        p: &QuarterCarParams,
        c: (&Vec6, &Vec6),
        x: &Vec6,
        z_r_m: f64,
    ) {
        self.seat_acc_mps2.push(c.0.dot(x));
        self.floor_acc_mps2.push(c.1.dot(x));
        self.tire_force_n
            .push(p.static_tire_load_n() + p.k2_n_per_m * (z_r_m - x[2]));
        self.suspension_defl_m.push(x[1] - x[2]);
        self.tire_defl_m.push(z_r_m - x[2]);
    }
}

impl Discrete {
    /// Discretise `params` at step `dt_s`.
    ///
    /// # Errors
    /// [`VehicleError`] for non-positive parameters or step.
    pub fn new(params: &QuarterCarParams, dt_s: f64) -> Result<Discrete, VehicleError> {
        if !params.is_valid() {
            return Err(VehicleError::BadParams(Box::new(params.clone())));
        }
        if !(dt_s.is_finite() && dt_s > 0.0 && dt_s < 10.0) {
            return Err(VehicleError::BadStep { dt_s });
        }
        let (a, b) = params.state_space();
        let mut m = SMatrix::<f64, 8, 8>::zeros();
        m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(a * dt_s));
        m.fixed_view_mut::<6, 1>(0, 6).copy_from(&(b * dt_s));
        m[(6, 7)] = 1.0;
        let e = m.exp();
        let phi: Mat6 = e.fixed_view::<6, 6>(0, 0).into();
        let f1: Vec6 = e.fixed_view::<6, 1>(0, 6).into();
        // With the scaling above, block (0,7) is F2/T.
        let gamma1: Vec6 = e.fixed_view::<6, 1>(0, 7).into();
        let c_seat: Vec6 = a.row(3).transpose();
        let c_floor: Vec6 = a.row(4).transpose();
        Ok(Discrete {
            dt_s,
            phi,
            gamma0: f1 - gamma1,
            gamma1,
            c_seat,
            c_floor,
            params: params.clone(),
        })
    }

    /// The state at rest on road height `z_r_m` (static equilibrium).
    pub fn settled_state(z_r_m: f64) -> Vec6 {
        Vec6::new(z_r_m, z_r_m, z_r_m, 0.0, 0.0, 0.0)
    }

    /// Run over `road_m` (one height per step), starting settled on `road_m[0]`.
    pub fn run(&self, road_m: &[f64]) -> Outputs {
        let mut out = Outputs::with_capacity(road_m.len());
        let Some(&u0) = road_m.first() else {
            return out;
        };
        let mut x = Self::settled_state(u0);
        let c = (&self.c_seat, &self.c_floor);
        out.push_linear(&self.params, c, &x, u0);
        for w in road_m.windows(2) {
            x = self.phi * x + self.gamma0 * w[0] + self.gamma1 * w[1];
            out.push_linear(&self.params, c, &x, w[1]);
        }
        out
    }

    /// [`Discrete::run`], the level road (height 0) before the first
    /// nonzero height not recursed: the car rests on it, the state stays
    /// zero, and the outputs there are the rest outputs. The same outputs
    /// as the whole run (up to the sign of a zero); a record that begins
    /// seconds ahead of a crossing costs what the crossing does.
    pub fn run_from_rest(&self, road_m: &[f64]) -> Outputs {
        let start = level_lead(road_m);
        if start == 0 {
            return self.run(road_m);
        }
        self.run(&road_m[start..])
            .after_rest(start, &self.run(&[0.0]))
    }

    /// Seat and floor acceleration of [`Discrete::run`] alone, the same
    /// values: the fits need no other output, and pushing all five per
    /// sample was a twentieth of a survey.
    pub fn run_accelerations(&self, road_m: &[f64]) -> [Vec<f64>; 2] {
        let mut seat = Vec::with_capacity(road_m.len());
        let mut floor = Vec::with_capacity(road_m.len());
        let Some(&u0) = road_m.first() else {
            return [seat, floor];
        };
        let mut x = Self::settled_state(u0);
        seat.push(self.c_seat.dot(&x));
        floor.push(self.c_floor.dot(&x));
        for w in road_m.windows(2) {
            x = self.phi * x + self.gamma0 * w[0] + self.gamma1 * w[1];
            seat.push(self.c_seat.dot(&x));
            floor.push(self.c_floor.dot(&x));
        }
        [seat, floor]
    }

    /// Seat and floor acceleration of [`Discrete::run_from_rest`] alone.
    pub fn run_from_rest_accelerations(&self, road_m: &[f64]) -> [Vec<f64>; 2] {
        let start = level_lead(road_m);
        if start == 0 {
            return self.run_accelerations(road_m);
        }
        let rest = self.run_accelerations(&[0.0]);
        let tail = self.run_accelerations(&road_m[start..]);
        [0, 1].map(|c| {
            let mut v = vec![rest[c][0]; start];
            v.extend_from_slice(&tail[c]);
            v
        })
    }

    /// Seat acceleration only, into `out` (no allocation beyond `out`).
    pub fn run_seat(&self, road_m: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let Some(&u0) = road_m.first() else {
            return;
        };
        let mut x = Self::settled_state(u0);
        out.push(self.c_seat.dot(&x));
        for w in road_m.windows(2) {
            x = self.phi * x + self.gamma0 * w[0] + self.gamma1 * w[1];
            out.push(self.c_seat.dot(&x));
        }
    }

    /// Transfer function road height → seat acceleration of the recursion at
    /// z = e^{jθ}: H(z) = c (zI − Φ)⁻¹ (Γ0 + z Γ1), (m/s²)/m.
    pub fn seat_response(&self, theta_rad: f64) -> Complex64 {
        self.responses(theta_rad)[0]
    }

    /// Transfer functions road height → seat and → floor acceleration of
    /// the recursion at z = e^{jθ}, (m/s²)/m.
    pub fn responses(&self, theta_rad: f64) -> [Complex64; 2] {
        let z = Complex64::from_polar(1.0, theta_rad);
        let mut m =
            SMatrix::<Complex64, 6, 6>::from_fn(|i, j| Complex64::new(-self.phi[(i, j)], 0.0));
        for i in 0..6 {
            m[(i, i)] += z;
        }
        let rhs = SMatrix::<Complex64, 6, 1>::from_fn(|i, _| {
            Complex64::new(self.gamma0[i], 0.0) + z * self.gamma1[i]
        });
        match m.lu().solve(&rhs) {
            Some(x) => [
                (0..6).map(|i| x[i] * self.c_seat[i]).sum(),
                (0..6).map(|i| x[i] * self.c_floor[i]).sum(),
            ],
            None => [Complex64::new(f64::NAN, f64::NAN); 2],
        }
    }
}

/// Simulate the paper's linear quarter car over `road_heights_m`, one height
/// every `dt_s`, starting settled (static equilibrium at rest on the first
/// height, so a constant road gives exactly zero response).
///
/// # Errors
/// [`VehicleError`] for bad parameters, step, or a non-finite height.
pub fn simulate(
    params: &QuarterCarParams,
    road_heights_m: &[f64],
    dt_s: f64,
) -> Result<Outputs, VehicleError> {
    check_road(road_heights_m)?;
    Ok(Discrete::new(params, dt_s)?.run(road_heights_m))
}

/// How many samples of level road (height 0) lead up to the first that is
/// not, less one (the car is at rest until there): 0 when the road starts
/// off level or never leaves it.
pub fn level_lead(road_m: &[f64]) -> usize {
    road_m
        .iter()
        .position(|h| *h != 0.0)
        .unwrap_or(0)
        .saturating_sub(1)
}

pub(crate) fn check_road(road_m: &[f64]) -> Result<(), VehicleError> {
    match road_m.iter().position(|h| !h.is_finite()) {
        Some(index) => Err(VehicleError::BadRoad {
            index,
            value: road_m[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_accelerations_alone_are_the_whole_runs() {
        let d = Discrete::new(&QuarterCarParams::default(), 1e-3).unwrap();
        let mut road = vec![0.0; 300];
        road.extend((0..700).map(|i| 0.02 * (i as f64 * 0.05).sin()));
        for r in [&road[..], &road[280..], &road[..1], &[][..]] {
            let whole = d.run(r);
            assert_eq!(
                d.run_accelerations(r),
                [whole.seat_acc_mps2, whole.floor_acc_mps2]
            );
            let rest = d.run_from_rest(r);
            assert_eq!(
                d.run_from_rest_accelerations(r),
                [rest.seat_acc_mps2, rest.floor_acc_mps2]
            );
        }
    }

    #[test]
    fn flat_road_gives_exactly_zero_response() {
        let out = simulate(&QuarterCarParams::default(), &vec![0.037; 3000], 1e-3).unwrap();
        for a in out.seat_acc_mps2.iter().chain(&out.floor_acc_mps2) {
            assert!(a.abs() < 1e-12);
        }
        let load = QuarterCarParams::default().static_tire_load_n();
        assert!(out.tire_force_n.iter().all(|f| (f - load).abs() < 1e-8));
    }

    #[test]
    fn dc_gain_is_one_in_displacement() {
        // A step in road height: the car ends up displaced by the step, at rest.
        let mut road = vec![0.0; 20_000];
        road[100..].iter_mut().for_each(|h| *h = 0.01);
        let d = Discrete::new(&QuarterCarParams::default(), 1e-3).unwrap();
        let out = d.run(&road);
        assert!(out.suspension_defl_m.last().unwrap().abs() < 1e-9);
        assert!(out.seat_acc_mps2.last().unwrap().abs() < 1e-9);
        // Acceleration transfer at DC is zero.
        assert!(d.seat_response(0.0).norm() < 1e-9);
    }

    #[test]
    fn a_run_from_rest_is_the_whole_run() {
        // level road, then a bump and a step: the fast path skips the level
        // stretch, the slow one recurses through it
        let mut road = vec![0.0; 6000];
        for (i, h) in road.iter_mut().enumerate().skip(4000) {
            *h = if i < 4300 {
                0.02 * ((i - 4000) as f64 / 300.0)
            } else {
                -0.015
            };
        }
        let d = Discrete::new(&QuarterCarParams::default(), 1e-3).unwrap();
        let (fast, slow) = (d.run_from_rest(&road), d.run(&road));
        for (a, b) in [
            (&fast.seat_acc_mps2, &slow.seat_acc_mps2),
            (&fast.floor_acc_mps2, &slow.floor_acc_mps2),
            (&fast.tire_force_n, &slow.tire_force_n),
            (&fast.suspension_defl_m, &slow.suspension_defl_m),
            (&fast.tire_defl_m, &slow.tire_defl_m),
        ] {
            assert_eq!(a.len(), b.len());
            // equal as numbers (a zero may differ in sign)
            assert!(a.iter().zip(b).all(|(x, y)| x == y), "outputs differ");
        }
        assert!(
            slow.seat_acc_mps2[4100].abs() > 0.01,
            "the road moves the car"
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = QuarterCarParams::default();
        assert!(matches!(
            simulate(&p, &[0.0; 4], 0.0),
            Err(VehicleError::BadStep { .. })
        ));
        assert!(matches!(
            simulate(&p, &[0.0, f64::NAN], 1e-3),
            Err(VehicleError::BadRoad { index: 1, .. })
        ));
        let mut q = p.clone();
        q.m2_kg = -1.0;
        assert!(simulate(&q, &[0.0; 4], 1e-3).is_err());
    }
}
