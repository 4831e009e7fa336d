//! The truth vehicle: the paper's quarter car with seat (Eqs. 2–4, Table 2) and
//! the hidden effects, integrated by RK4 with substeps.
//!
//! [`Car`] is, with no effect, exactly the paper's model: seat mass on the
//! quarter sprung mass on the unsprung mass, point-contact linear tire. The
//! effects change the physics, not the output:
//! - `wheelbase`: a pitch-plane half car. The body is two point masses of 274 kg
//!   at the axles (dynamic index 1, so each axle alone is the paper's quarter
//!   car), the seat stands [`SEAT_BEHIND_FRONT_M`] behind the front axle and its
//!   force goes to the axles by the lever rule; the floor accelerometer sees the
//!   body at the seat mounting. The rear wheel runs the same lane L behind.
//! - `tire_envelope`: the tire's road input is the moving average of the lane
//!   profile over the contact length (a fixed-footprint distributed-spring tire).
//! - `damper_asymmetry`: suspension damping c·2r/(1+r) in rebound (extension)
//!   and c·2/(1+r) in compression, the mean of the two equal to c.
//! - `wheel_liftoff`: the tire force is max(0, static + K2·(zr − z2)).
//!
//! States are deviations from static equilibrium; accelerations are computed
//! from the forces at each sample instant, not by differencing.

use super::config::Effects;
use super::plan::Trajectory;
use super::profile::LaneRoad;
use crossride::capture::G_MPS2;

/// Distance of the seat behind the front axle in the half car, m.
pub const SEAT_BEHIND_FRONT_M: f64 = 1.2;

/// The paper's Table 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarParams {
    /// Seat + driver mass, kg.
    pub mse_kg: f64,
    /// Quarter sprung mass, kg.
    pub m1_kg: f64,
    /// Quarter unsprung mass, kg.
    pub m2_kg: f64,
    /// Seat stiffness, N/m.
    pub kse_n_per_m: f64,
    /// Suspension stiffness, N/m.
    pub k1_n_per_m: f64,
    /// Tire stiffness, N/m.
    pub k2_n_per_m: f64,
    /// Seat damping, N s/m.
    pub cse_ns_per_m: f64,
    /// Suspension damping, N s/m.
    pub c1_ns_per_m: f64,
}

/// Table 2 of the paper.
pub const TABLE2: CarParams = CarParams {
    mse_kg: 110.0,
    m1_kg: 274.0,
    m2_kg: 41.1,
    kse_n_per_m: 8000.0,
    k1_n_per_m: 17344.2,
    k2_n_per_m: 178922.0,
    cse_ns_per_m: 3000.0,
    c1_ns_per_m: 1644.0,
};

/// State: zse, vse, z_front, v_front, z2_front, v2_front, then the same for
/// the rear body point and rear wheel (unused without a rear axle).
type State = [f64; 10];

/// The truth vehicle.
#[derive(Clone, Debug)]
pub struct Car {
    /// Table 2 values.
    pub p: CarParams,
    /// Wheelbase, m (None = quarter car).
    pub wheelbase_m: Option<f64>,
    /// Share of the seat force carried by the rear axle (0 for the quarter car).
    pub lambda: f64,
    /// Rebound damping, N s/m.
    pub c_rebound: f64,
    /// Compression damping, N s/m.
    pub c_compression: f64,
    /// Unilateral tire contact.
    pub liftoff: bool,
    /// Static tire force, front, N.
    pub static_front_n: f64,
    /// Static tire force, rear, N.
    pub static_rear_n: f64,
}

/// What the simulation records at each sample.
#[derive(Clone, Debug, Default)]
pub struct Response {
    /// Seat mass acceleration, m/s² (gravity excluded).
    pub seat_mps2: Vec<f64>,
    /// Body acceleration at the seat mounting, m/s².
    pub floor_mps2: Vec<f64>,
    /// Total front tire force, N (only when asked for).
    pub tire_front_n: Vec<f64>,
    /// Total rear tire force, N (half car, when asked for).
    pub tire_rear_n: Vec<f64>,
    /// Front suspension velocity v1 - v2 (rebound > 0), m/s, when asked for.
    pub susp_vel_mps: Vec<f64>,
    /// Whether a tire's total force reached zero (lift-off) or below (the
    /// linear tire pulling) during the step ending at each sample (always).
    pub contact_lost: Vec<bool>,
    /// Lowest total front tire force the integrator met during the step that
    /// ends at each sample (RK4 stages included), N, when asked for.
    pub tire_front_min_n: Vec<f64>,
}

impl Car {
    /// The truth vehicle with the effects switched on.
    pub fn new(p: CarParams, fx: &Effects) -> Car {
        let lambda = fx.wheelbase_m.map_or(0.0, |l| SEAT_BEHIND_FRONT_M / l);
        let r = fx.damper_ratio.unwrap_or(1.0);
        let static_front_n = (p.m1_kg + p.m2_kg + (1.0 - lambda) * p.mse_kg) * G_MPS2;
        let static_rear_n = (p.m1_kg + p.m2_kg + lambda * p.mse_kg) * G_MPS2;
        Car {
            p,
            wheelbase_m: fx.wheelbase_m,
            lambda,
            c_rebound: p.c1_ns_per_m * 2.0 * r / (1.0 + r),
            c_compression: p.c1_ns_per_m * 2.0 / (1.0 + r),
            liftoff: fx.wheel_liftoff,
            static_front_n,
            static_rear_n,
        }
    }

    /// Suspension force (on the body, downward positive) and dynamic tire force
    /// (on the wheel, upward) of one axle, N: body and wheel heights `z1_m`,
    /// `z2_m` and speeds `v1_mps`, `v2_mps`, road height `zr_m`, static tire
    /// load `f_static_n`.
    #[inline]
    fn axle(
        &self,
        z1_m: f64,
        v1_mps: f64,
        z2_m: f64,
        v2_mps: f64,
        zr_m: f64,
        f_static_n: f64,
    ) -> (f64, f64) {
        let dv = v1_mps - v2_mps;
        let c = if dv > 0.0 {
            self.c_rebound
        } else {
            self.c_compression
        };
        let fs = self.p.k1_n_per_m * (z1_m - z2_m) + c * dv;
        let mut ft = self.p.k2_n_per_m * (zr_m - z2_m);
        if self.liftoff {
            ft = ft.max(-f_static_n);
        }
        (fs, ft)
    }

    /// Time derivative of the state and the dynamic tire forces (front, rear)
    /// over road heights `zr_front_m` and `zr_rear_m`.
    #[inline]
    fn deriv(&self, s: &State, zr_front_m: f64, zr_rear_m: f64) -> (State, f64, f64) {
        let p = &self.p;
        let lam = self.lambda;
        let z_floor = (1.0 - lam) * s[2] + lam * s[6];
        let v_floor = (1.0 - lam) * s[3] + lam * s[7];
        let fse = p.kse_n_per_m * (s[0] - z_floor) + p.cse_ns_per_m * (s[1] - v_floor);
        let (fsf, ftf) = self.axle(s[2], s[3], s[4], s[5], zr_front_m, self.static_front_n);
        let mut d = [0.0; 10];
        d[0] = s[1];
        d[1] = -fse / p.mse_kg;
        d[2] = s[3];
        d[3] = ((1.0 - lam) * fse - fsf) / p.m1_kg;
        d[4] = s[5];
        d[5] = (fsf + ftf) / p.m2_kg;
        let mut ftr = 0.0;
        if self.wheelbase_m.is_some() {
            let (fsr, f) = self.axle(s[6], s[7], s[8], s[9], zr_rear_m, self.static_rear_n);
            ftr = f;
            d[6] = s[7];
            d[7] = (lam * fse - fsr) / p.m1_kg;
            d[8] = s[9];
            d[9] = (fsr + ftr) / p.m2_kg;
        }
        (d, ftf, ftr)
    }

    /// Drive the trajectory over the lanes (lane 0 when facing +x, lane 1
    /// otherwise), `substeps` RK4 steps per sample.
    pub fn simulate(
        &self,
        traj: &Trajectory,
        lanes: &[LaneRoad; 2],
        substeps: usize,
        record_extra: bool,
    ) -> Response {
        let n = traj.x_m.len();
        let mut out = Response {
            seat_mps2: Vec::with_capacity(n),
            floor_mps2: Vec::with_capacity(n),
            ..Response::default()
        };
        let lb = self.wheelbase_m.unwrap_or(0.0);
        let mut s: State = [0.0; 10];
        let h = 1.0 / (traj.rate_hz * substeps as f64);
        // Facing +1 drives lane 0, -1 lane 1; turning round, the wheels move
        // across from one lane to the other and the rear axle swings round.
        let road = |x: f64, facing: f32| -> (f64, f64) {
            let f = facing as f64;
            let xr = x - f * lb;
            if facing == 1.0 || facing == -1.0 {
                let lane = &lanes[usize::from(facing < 0.0)];
                return (lane.height(x), lane.height(xr));
            }
            let w1 = (1.0 - f) / 2.0;
            let h = |x: f64| (1.0 - w1) * lanes[0].height(x) + w1 * lanes[1].height(x);
            (h(x), h(xr))
        };
        for i in 0..n {
            let mut step_min = f64::INFINITY;
            let mut rear_min = f64::INFINITY;
            if i > 0 {
                let (x0, x1, dir) = (traj.x_m[i - 1], traj.x_m[i], traj.facing[i - 1]);
                let dx = (x1 - x0) / substeps as f64;
                let mut r0 = road(x0, dir);
                for k in 0..substeps {
                    let xa = x0 + dx * k as f64;
                    let rm = road(xa + 0.5 * dx, dir);
                    let r1 = road(xa + dx, dir);
                    let (next, f_min, g_min) = self.rk4(&s, h, r0, rm, r1);
                    s = next;
                    step_min = step_min.min(f_min);
                    rear_min = rear_min.min(g_min);
                    r0 = r1;
                }
            }
            let (d, ftf, ftr) = self.deriv(
                &s,
                road(traj.x_m[i], traj.facing[i]).0,
                road(traj.x_m[i], traj.facing[i]).1,
            );
            out.seat_mps2.push(d[1]);
            let rear_lost =
                self.wheelbase_m.is_some() && self.static_rear_n + rear_min.min(ftr) <= 0.0;
            out.contact_lost
                .push(self.static_front_n + step_min.min(ftf) <= 0.0 || rear_lost);
            out.floor_mps2
                .push((1.0 - self.lambda) * d[3] + self.lambda * d[7]);
            if record_extra {
                out.tire_front_n.push(self.static_front_n + ftf);
                out.tire_rear_n.push(self.static_rear_n + ftr);
                out.susp_vel_mps.push(s[3] - s[5]);
                out.tire_front_min_n
                    .push(self.static_front_n + step_min.min(ftf));
            }
        }
        out
    }

    #[inline]
    fn rk4(
        &self,
        s: &State,
        h_s: f64,
        r0: (f64, f64),
        rm: (f64, f64),
        r1: (f64, f64),
    ) -> (State, f64, f64) {
        let add = |a: &State, k: &State, dt_s: f64| -> State {
            let mut o = *a;
            for j in 0..10 {
                o[j] += dt_s * k[j];
            }
            o
        };
        let (k1, f1, g1) = self.deriv(s, r0.0, r0.1);
        let (k2, f2, g2) = self.deriv(&add(s, &k1, h_s / 2.0), rm.0, rm.1);
        let (k3, f3, g3) = self.deriv(&add(s, &k2, h_s / 2.0), rm.0, rm.1);
        let (k4, f4, g4) = self.deriv(&add(s, &k3, h_s), r1.0, r1.1);
        let mut o = *s;
        for j in 0..10 {
            o[j] += h_s / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        (o, f1.min(f2).min(f3).min(f4), g1.min(g2).min(g3).min(g4))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_deflection_is_23_mm() {
        let car = Car::new(TABLE2, &Effects::default());
        let d_mm = car.static_front_n / TABLE2.k2_n_per_m * 1000.0;
        assert!((d_mm - 23.3).abs() < 0.1, "{d_mm}");
    }

    #[test]
    fn asymmetric_damping_keeps_the_mean() {
        let fx = Effects {
            damper_ratio: Some(3.0),
            ..Effects::default()
        };
        let car = Car::new(TABLE2, &fx);
        assert!((car.c_rebound / car.c_compression - 3.0).abs() < 1e-12);
        assert!(((car.c_rebound + car.c_compression) / 2.0 - TABLE2.c1_ns_per_m).abs() < 1e-9);
    }
}
