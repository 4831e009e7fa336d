//! The [`VehicleModel`] trait for models beyond the linear quarter car, and a
//! fixed-step RK4 integrator ([`simulate_rk4`]) for them.
//!
//! A model sees the road through [`RoadInput`], which holds the profile linear
//! between samples (the same hold as the exact discretisation) and can be
//! read at any time, so a rear axle (`t − L/v`) or an enveloping tire (a
//! spatial average) plugs in without a new integrator. Two models implement
//! it here: the paper's linear [`QuarterCarParams`] (so RK4 can be checked
//! against the exact solution) and [`LiftOffQuarterCar`], whose tire cannot
//! pull (force clipped at zero, domain.md §6).

use super::discrete::{check_road, Outputs};
use super::quarter_car::QuarterCarParams;
use super::VehicleError;

/// A road profile read as a function of time.
#[derive(Clone, Copy, Debug)]
pub struct RoadInput<'a> {
    /// Heights, one every `dt_s`, m.
    pub heights_m: &'a [f64],
    /// Sample interval, s.
    pub dt_s: f64,
}

impl RoadInput<'_> {
    /// Height at `t_s`, linear between samples, held at the ends.
    pub fn height_at(&self, t_s: f64) -> f64 {
        let h = self.heights_m;
        if h.is_empty() {
            return 0.0;
        }
        let p = (t_s / self.dt_s).max(0.0);
        let i = p.floor() as usize;
        if i + 1 >= h.len() {
            return h[h.len() - 1];
        }
        let f = p - i as f64;
        h[i] + f * (h[i + 1] - h[i])
    }
}

/// A vehicle the time-stepping integrator can run.
pub trait VehicleModel {
    /// Number of state variables.
    fn states(&self) -> usize;
    /// The state at rest on a level road at height `z_r_m`.
    fn settled(&self, z_r_m: f64) -> Vec<f64>;
    /// ẋ at time `t_s`.
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]);
    /// Append the output sample of state `x` at `t_s` to `out`.
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs);
}

fn quarter_car_derivative(p: &QuarterCarParams, x: &[f64], tire_force_dyn_n: f64, dx: &mut [f64]) {
    let damper_n = p.c1_ns_per_m * (x[4] - x[5]);
    quarter_car_derivative_damped(p, x, damper_n, tire_force_dyn_n, dx);
}

/// The state derivative of the quarter car with seat, its suspension
/// damper giving `damper_n` (linear, or asymmetric in an extension).
pub(crate) fn quarter_car_derivative_damped(
    p: &QuarterCarParams,
    x: &[f64],
    damper_n: f64,
    tire_force_dyn_n: f64,
    dx: &mut [f64],
) {
    let seat = p.k_se_n_per_m * (x[0] - x[1]) + p.c_se_ns_per_m * (x[3] - x[4]);
    let susp = p.k1_n_per_m * (x[1] - x[2]) + damper_n;
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = -seat / p.m_se_kg;
    dx[4] = (seat - susp) / p.m1_kg;
    dx[5] = (susp + tire_force_dyn_n) / p.m2_kg;
}

fn push_quarter_car(
    p: &QuarterCarParams,
    x: &[f64],
    z_r_m: f64,
    tire_force_dyn_n: f64,
    out: &mut Outputs,
) {
    let mut d = [0.0; 6];
    quarter_car_derivative(p, x, tire_force_dyn_n, &mut d);
    push_outputs(p, &d, x, z_r_m, tire_force_dyn_n, out);
}

/// Append one sample of every output: the accelerations from the state
/// derivative `d`, the tire force, the deflections from the state `x`.
pub(crate) fn push_outputs(
    p: &QuarterCarParams,
    d: &[f64; 6],
    x: &[f64],
    z_r_m: f64,
    tire_force_dyn_n: f64,
    out: &mut Outputs,
) {
    out.seat_acc_mps2.push(d[3]);
    out.floor_acc_mps2.push(d[4]);
    out.tire_force_n
        .push(p.static_tire_load_n() + tire_force_dyn_n);
    out.suspension_defl_m.push(x[1] - x[2]);
    out.tire_defl_m.push(z_r_m - x[2]);
}

impl VehicleModel for QuarterCarParams {
    fn states(&self) -> usize {
        6
    }
    fn settled(&self, z_r_m: f64) -> Vec<f64> {
        vec![z_r_m, z_r_m, z_r_m, 0.0, 0.0, 0.0]
    }
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]) {
        let f = self.k2_n_per_m * (road.height_at(t_s) - x[2]);
        quarter_car_derivative(self, x, f, dx);
    }
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs) {
        let z_r_m = road.height_at(t_s);
        push_quarter_car(self, x, z_r_m, self.k2_n_per_m * (z_r_m - x[2]), out);
    }
}

/// The paper's quarter car whose wheel may leave the road: the tire pushes
/// (K2·compression, static load included) but never pulls.
#[derive(Clone, Debug, PartialEq)]
pub struct LiftOffQuarterCar {
    /// The linear model's parameters.
    pub params: QuarterCarParams,
}

impl LiftOffQuarterCar {
    fn tire_force_dyn_n(&self, z_r_m: f64, z2_m: f64) -> f64 {
        let p = &self.params;
        (p.k2_n_per_m * (z_r_m - z2_m)).max(-p.static_tire_load_n())
    }
}

impl VehicleModel for LiftOffQuarterCar {
    fn states(&self) -> usize {
        6
    }
    fn settled(&self, z_r_m: f64) -> Vec<f64> {
        self.params.settled(z_r_m)
    }
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]) {
        let f = self.tire_force_dyn_n(road.height_at(t_s), x[2]);
        quarter_car_derivative(&self.params, x, f, dx);
    }
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs) {
        let z_r_m = road.height_at(t_s);
        push_quarter_car(
            &self.params,
            x,
            z_r_m,
            self.tire_force_dyn_n(z_r_m, x[2]),
            out,
        );
    }
}

/// Integrate `model` over `road_heights_m` (one every `dt_s`) with classical
/// RK4, `substeps` steps per sample, starting settled on the first height.
///
/// # Errors
/// [`VehicleError`] for a bad step or a non-finite height.
pub fn simulate_rk4<M: VehicleModel + ?Sized>(
    model: &M,
    road_heights_m: &[f64],
    dt_s: f64,
    substeps: usize,
) -> Result<Outputs, VehicleError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(VehicleError::BadStep { dt_s });
    }
    check_road(road_heights_m)?;
    let road = RoadInput {
        heights_m: road_heights_m,
        dt_s,
    };
    let mut out = Outputs::with_capacity(road_heights_m.len());
    let Some(&u0) = road_heights_m.first() else {
        return Ok(out);
    };
    let n = model.states();
    let mut x = model.settled(u0);
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let sub = substeps.max(1);
    let h_s = dt_s / sub as f64;
    model.push_outputs(0.0, &x, &road, &mut out);
    for step in 1..road_heights_m.len() {
        for s in 0..sub {
            let t_s = (step - 1) as f64 * dt_s + s as f64 * h_s;
            model.derivative(t_s, &x, &road, &mut k1);
            axpy(&x, &k1, h_s / 2.0, &mut tmp);
            model.derivative(t_s + h_s / 2.0, &tmp, &road, &mut k2);
            axpy(&x, &k2, h_s / 2.0, &mut tmp);
            model.derivative(t_s + h_s / 2.0, &tmp, &road, &mut k3);
            axpy(&x, &k3, h_s, &mut tmp);
            model.derivative(t_s + h_s, &tmp, &road, &mut k4);
            for i in 0..n {
                x[i] += h_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        model.push_outputs(step as f64 * dt_s, &x, &road, &mut out);
    }
    Ok(out)
}

fn axpy(x: &[f64], d: &[f64], h_s: f64, out: &mut [f64]) {
    for ((o, a), b) in out.iter_mut().zip(x).zip(d) {
        *o = a + h_s * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn road_input_is_linear_between_samples() {
        let r = RoadInput {
            heights_m: &[0.0, 1.0, 3.0],
            dt_s: 0.5,
        };
        assert!((r.height_at(0.25) - 0.5).abs() < 1e-12);
        assert!((r.height_at(0.75) - 2.0).abs() < 1e-12);
        assert_eq!(r.height_at(9.0), 3.0);
    }

    #[test]
    fn lift_off_never_pulls_and_equals_linear_when_in_contact() {
        let p = QuarterCarParams::default();
        let lift = LiftOffQuarterCar { params: p.clone() };
        // A gentle 2 mm bump: the wheel stays down, both models agree.
        let small: Vec<f64> = (0..3000)
            .map(|i| if (500..600).contains(&i) { 0.002 } else { 0.0 })
            .collect();
        let a = simulate_rk4(&p, &small, 1e-3, 4).unwrap();
        let b = simulate_rk4(&lift, &small, 1e-3, 4).unwrap();
        assert_eq!(a.seat_acc_mps2, b.seat_acc_mps2);
        // A 10 cm step down: the linear tire pulls, the lift-off tire does not.
        let drop: Vec<f64> = (0..3000)
            .map(|i| if i < 500 { 0.0 } else { -0.1 })
            .collect();
        let a = simulate_rk4(&p, &drop, 1e-3, 4).unwrap();
        let b = simulate_rk4(&lift, &drop, 1e-3, 4).unwrap();
        assert!(a.tire_force_n.iter().any(|f| *f < -100.0));
        assert!(b.tire_force_n.iter().all(|f| *f >= -1e-9));
    }
}
