//! The base quarter car plus optional extensions, as data ([`ModelSpec`],
//! [`Extension`]) and as a simulator ([`ModelSpec::simulate`]).
//!
//! `diagnose` names the extension that fits the measured passes best; this
//! module is how every other stage can run that model. A spec is serde-able:
//!
//! ```
//! use crossride::vehicle::extended::{Extension, ModelSpec};
//! let spec: ModelSpec =
//!     serde_json::from_str(r#"{"extension":"wheelbase","wheelbase_m":2.65,"rear_share":0.45}"#)
//!         .unwrap();
//! assert_eq!(spec.extension, Extension::Wheelbase { wheelbase_m: 2.65, rear_share: 0.45 });
//! // Without "vehicle" the paper's Table 2 car is the base.
//! let road = vec![0.0; 2000];
//! let out = spec.simulate(&road, 1e-3, 8.0).unwrap();
//! assert_eq!(out.seat_acc_mps2.len(), 2000);
//! ```
//!
//! | extension | what changes | route |
//! | --- | --- | --- |
//! | `none` | nothing | exact FOH ([`crate::vehicle::Discrete`]) |
//! | `wheelbase` | a rear axle meets the road `wheelbase_m / v` later; seat and floor see `(1 − w)·front + w·rear` | two exact runs superposed (linear) |
//! | `tire_envelope` | the tire's input is the road averaged over `contact_length_m` (fixed footprint) | moving average, then exact |
//! | `gps_latency` | the vehicle is unchanged; windows placed from GPS alone are `latency_s` late | exact |
//! | `damper_asymmetry` | suspension damping `c1·2r/(1+r)` in rebound, `c1·2/(1+r)` in compression | RK4 ([`simulate_rk4`]) |
//! | `wheel_liftoff` | the tire pushes but never pulls; static deflection `static_deflection_m` | RK4 |
//! | `combined` | several of the above at once (`parts`, one of each kind) | the tire's footprint on the road, then the car (RK4 with both nonlinearities when either is in, else exact), then the rear axle's run on the delayed road superposed |
//!
//! The road is given in time (one height per `dt_s` under the front wheel)
//! and the speed is needed where the extension is spatial (wheelbase,
//! contact length).

use super::discrete::Outputs;
use super::model::{
    push_outputs, quarter_car_derivative_damped, simulate_rk4, RoadInput, VehicleModel,
};
use super::quarter_car::QuarterCarParams;
use super::{Discrete, VehicleError};
use serde::{Deserialize, Serialize};

/// RK4 substeps per sample for the nonlinear extensions.
pub const RK4_SUBSTEPS: usize = 2;

/// One extension of the base model with its parameter(s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "extension", rename_all = "snake_case")]
pub enum Extension {
    /// The paper's model as it is.
    None,
    /// A rear axle `wheelbase_m` behind the front one.
    Wheelbase {
        /// Axle distance, m.
        wheelbase_m: f64,
        /// Share of the rear axle's response in the seat and floor signals
        /// (seat position / wheelbase for a body of dynamic index 1).
        rear_share: f64,
    },
    /// A tire that bridges short features: its input is the road averaged
    /// over the contact length.
    TireEnvelope {
        /// Contact patch length, m.
        contact_length_m: f64,
    },
    /// The GPS fix is stamped late by `latency_s` (a timing model of the
    /// capture, not of the car).
    GpsLatency {
        /// Output latency, s.
        latency_s: f64,
    },
    /// Rebound damping `r` times compression damping (mean kept at c1).
    DamperAsymmetry {
        /// Rebound / compression damping ratio.
        rebound_to_compression: f64,
    },
    /// A unilateral tire: its force never goes below zero.
    WheelLiftoff {
        /// Static tire deflection, m (the wheel leaves the road when the
        /// dynamic deflection exceeds it).
        static_deflection_m: f64,
    },
    /// Several extensions at once, one of each kind (a real car has a rear
    /// axle, an enveloping tyre and a late receiver together). Built by
    /// [`Extension::combine`], which never nests one and never keeps `none`.
    Combined {
        /// The parts, in the order they were added.
        parts: Vec<Extension>,
    },
}

impl Extension {
    /// The extensions of `items` together: `none`s dropped, combinations
    /// flattened, a later part replacing an earlier one of the same kind
    /// (at the earlier's place); `none` for nothing, the part itself for
    /// one.
    pub fn combine(items: impl IntoIterator<Item = Extension>) -> Extension {
        let mut parts: Vec<Extension> = Vec::new();
        for e in items {
            let flat = match e {
                Extension::None => Vec::new(),
                Extension::Combined { parts } => parts,
                other => vec![other],
            };
            for x in flat {
                match parts.iter_mut().find(|p| p.name() == x.name()) {
                    Some(p) => *p = x,
                    None => parts.push(x),
                }
            }
        }
        match parts.len() {
            0 => Extension::None,
            1 => parts.pop().unwrap_or(Extension::None),
            _ => Extension::Combined { parts },
        }
    }

    /// The single extensions this one is made of (empty for `none`).
    pub fn parts(&self) -> &[Extension] {
        match self {
            Extension::None => &[],
            Extension::Combined { parts } => parts,
            other => std::slice::from_ref(other),
        }
    }

    /// This extension with `other` added ([`Extension::combine`]).
    pub fn with(&self, other: &Extension) -> Extension {
        Extension::combine([self.clone(), other.clone()])
    }

    /// This extension without its parts of kind `name`.
    pub fn without(&self, name: &str) -> Extension {
        Extension::combine(self.parts().iter().filter(|p| p.name() != name).cloned())
    }

    /// Its linear parts alone (those with a transfer function): the model
    /// a linear fast path can run.
    pub fn linear_part(&self) -> Extension {
        Extension::combine(
            self.parts()
                .iter()
                .filter(|p| super::ext_response::input_response(p, 0.0, 1.0).is_some())
                .cloned(),
        )
    }

    /// Its name as `diagnose` reports it (`none`, `wheelbase`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Extension::None => "none",
            Extension::Wheelbase { .. } => "wheelbase",
            Extension::TireEnvelope { .. } => "tire_envelope",
            Extension::GpsLatency { .. } => "gps_latency",
            Extension::DamperAsymmetry { .. } => "damper_asymmetry",
            Extension::WheelLiftoff { .. } => "wheel_liftoff",
            Extension::Combined { .. } => "combined",
        }
    }
}

fn table2() -> QuarterCarParams {
    QuarterCarParams::default()
}

/// The base model and its extension.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// The base quarter car (default: the paper's Table 2).
    #[serde(default = "table2")]
    pub vehicle: QuarterCarParams,
    /// The extension (JSON: flattened, tag `extension`).
    #[serde(flatten)]
    pub extension: Extension,
}

impl ModelSpec {
    /// The base model alone.
    pub fn base(vehicle: QuarterCarParams) -> ModelSpec {
        ModelSpec {
            vehicle,
            extension: Extension::None,
        }
    }

    /// Simulate over `road_m` (front-wheel road height, one per `dt_s`) at
    /// `speed_mps`, settled on the first height.
    ///
    /// # Errors
    /// [`VehicleError`] for bad parameters, step or road.
    pub fn simulate(
        &self,
        road_m: &[f64],
        dt_s: f64,
        speed_mps: f64,
    ) -> Result<Outputs, VehicleError> {
        let p = &self.vehicle;
        match &self.extension {
            Extension::None | Extension::GpsLatency { .. } => {
                Ok(Discrete::new(p, dt_s)?.run(road_m))
            }
            Extension::Wheelbase {
                wheelbase_m,
                rear_share,
            } => {
                let d = Discrete::new(p, dt_s)?;
                let front = d.run(road_m);
                let lag = wheelbase_m / speed_mps.max(1e-3) / dt_s;
                let rear_road = shifted(road_m, lag);
                let rear = d.run(&rear_road);
                Ok(superpose(front, &rear, *rear_share))
            }
            Extension::TireEnvelope { contact_length_m } => {
                let n = contact_length_m / (speed_mps.max(1e-3) * dt_s);
                Ok(Discrete::new(p, dt_s)?.run(&moving_average(road_m, n)))
            }
            Extension::DamperAsymmetry {
                rebound_to_compression,
            } => {
                let m = AsymmetricDamper::new(p.clone(), *rebound_to_compression);
                simulate_rk4(&m, road_m, dt_s, RK4_SUBSTEPS)
            }
            Extension::WheelLiftoff {
                static_deflection_m,
            } => {
                let m = UnilateralTire {
                    params: p.clone(),
                    static_deflection_m: *static_deflection_m,
                };
                simulate_rk4(&m, road_m, dt_s, RK4_SUBSTEPS)
            }
            Extension::Combined { parts } => self.simulate_parts(parts, road_m, dt_s, speed_mps),
        }
    }

    /// The combined route: the road under the tire's footprint, the car
    /// (nonlinear where a part makes it so), the rear axle on the delayed
    /// road. Each part alone takes the same steps as its own route above
    /// (tested in `combined_parts_alone_are_their_own_routes`).
    fn simulate_parts(
        &self,
        parts: &[Extension],
        road_m: &[f64],
        dt_s: f64,
        speed_mps: f64,
    ) -> Result<Outputs, VehicleError> {
        let p = &self.vehicle;
        let v = speed_mps.max(1e-3);
        let (mut ratio, mut deflection, mut footprint, mut axle) = (None, None, None, None);
        for x in parts {
            match x {
                Extension::DamperAsymmetry {
                    rebound_to_compression,
                } => ratio = Some(*rebound_to_compression),
                Extension::WheelLiftoff {
                    static_deflection_m,
                } => deflection = Some(*static_deflection_m),
                Extension::TireEnvelope { contact_length_m } => footprint = Some(*contact_length_m),
                Extension::Wheelbase {
                    wheelbase_m,
                    rear_share,
                } => axle = Some((*wheelbase_m, *rear_share)),
                Extension::None | Extension::GpsLatency { .. } | Extension::Combined { .. } => {}
            }
        }
        let road: Vec<f64> = match footprint {
            Some(len) => moving_average(road_m, len / (v * dt_s)),
            None => road_m.to_vec(),
        };
        let run = |road: &[f64]| -> Result<Outputs, VehicleError> {
            match (ratio, deflection) {
                (None, None) => Ok(Discrete::new(p, dt_s)?.run(road)),
                (Some(r), None) => simulate_rk4(
                    &AsymmetricDamper::new(p.clone(), r),
                    road,
                    dt_s,
                    RK4_SUBSTEPS,
                ),
                (r, Some(s)) => {
                    let m = LiftoffDamper {
                        damper: AsymmetricDamper::new(p.clone(), r.unwrap_or(1.0)),
                        static_deflection_m: s,
                    };
                    simulate_rk4(&m, road, dt_s, RK4_SUBSTEPS)
                }
            }
        };
        let front = run(&road)?;
        match axle {
            Some((l, w)) => {
                let rear = run(&shifted(&road, l / v / dt_s))?;
                Ok(superpose(front, &rear, w))
            }
            None => Ok(front),
        }
    }
}

/// `x` delayed by `lag` samples (fractional, linear), the first value held.
pub fn shifted(x: &[f64], lag: f64) -> Vec<f64> {
    let Some(&x0) = x.first() else {
        return Vec::new();
    };
    (0..x.len())
        .map(|i| {
            let p = i as f64 - lag;
            if p <= 0.0 {
                return x0;
            }
            crate::stats::interpolate_at(x, p)
        })
        .collect()
}

/// Centred moving average over a footprint of `n` samples: weight 1 on the
/// `2m + 1` middle samples and `e` on the two next ones, `2m + 1 + 2e = n`
/// (so the footprint length varies continuously with `n`); the ends are
/// held. `n ≤ 1` returns the input.
pub fn moving_average(x: &[f64], n: f64) -> Vec<f64> {
    if n <= 1.0 || x.is_empty() {
        return x.to_vec();
    }
    let m = ((n - 1.0) / 2.0).floor() as isize;
    let e = (n - (2 * m + 1) as f64) / 2.0;
    let len = x.len() as isize;
    let at = |i: isize| x[i.clamp(0, len - 1) as usize];
    let mut s: f64 = (-m..=m).map(at).sum();
    let mut out = Vec::with_capacity(x.len());
    for i in 0..len {
        if i > 0 {
            s += at(i + m) - at(i - m - 1);
        }
        out.push((s + e * (at(i - m - 1) + at(i + m + 1))) / n);
    }
    out
}

fn superpose(mut front: Outputs, rear: &Outputs, w: f64) -> Outputs {
    for (a, b) in front.seat_acc_mps2.iter_mut().zip(&rear.seat_acc_mps2) {
        *a = (1.0 - w) * *a + w * b;
    }
    for (a, b) in front.floor_acc_mps2.iter_mut().zip(&rear.floor_acc_mps2) {
        *a = (1.0 - w) * *a + w * b;
    }
    front
}

/// Quarter car with rebound/compression damping.
#[derive(Clone, Debug, PartialEq)]
pub struct AsymmetricDamper {
    /// The linear model (its c1 is the mean damping).
    pub params: QuarterCarParams,
    /// Damping in rebound (extension, ż1 > ż2), N·s/m.
    pub c_rebound_ns_per_m: f64,
    /// Damping in compression, N·s/m.
    pub c_compression_ns_per_m: f64,
}

impl AsymmetricDamper {
    /// Rebound `r` times compression, their mean equal to `params.c1`.
    pub fn new(params: QuarterCarParams, r: f64) -> AsymmetricDamper {
        let c = params.c1_ns_per_m;
        AsymmetricDamper {
            c_rebound_ns_per_m: c * 2.0 * r / (1.0 + r),
            c_compression_ns_per_m: c * 2.0 / (1.0 + r),
            params,
        }
    }

    fn derivative_with(&self, x: &[f64], tire_force_dyn_n: f64, dx: &mut [f64]) {
        let p = &self.params;
        let rel_v = x[4] - x[5];
        let c = if rel_v > 0.0 {
            self.c_rebound_ns_per_m
        } else {
            self.c_compression_ns_per_m
        };
        quarter_car_derivative_damped(p, x, c * rel_v, tire_force_dyn_n, dx);
    }
}

impl VehicleModel for AsymmetricDamper {
    fn states(&self) -> usize {
        6
    }
    fn settled(&self, z_r_m: f64) -> Vec<f64> {
        vec![z_r_m, z_r_m, z_r_m, 0.0, 0.0, 0.0]
    }
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]) {
        let f = self.params.k2_n_per_m * (road.height_at(t_s) - x[2]);
        self.derivative_with(x, f, dx);
    }
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs) {
        let z_r_m = road.height_at(t_s);
        let f = self.params.k2_n_per_m * (z_r_m - x[2]);
        let mut d = [0.0; 6];
        self.derivative_with(x, f, &mut d);
        push_outputs(&self.params, &d, x, z_r_m, f, out);
    }
}

/// Quarter car whose tire cannot pull, with a given static deflection.
#[derive(Clone, Debug, PartialEq)]
pub struct UnilateralTire {
    /// The linear model.
    pub params: QuarterCarParams,
    /// Static tire deflection, m.
    pub static_deflection_m: f64,
}

impl UnilateralTire {
    fn force_dyn(&self, z_r_m: f64, z2_m: f64) -> f64 {
        let k2 = self.params.k2_n_per_m;
        (k2 * (z_r_m - z2_m)).max(-k2 * self.static_deflection_m)
    }
    fn linear(&self) -> AsymmetricDamper {
        AsymmetricDamper::new(self.params.clone(), 1.0)
    }
}

impl VehicleModel for UnilateralTire {
    fn states(&self) -> usize {
        6
    }
    fn settled(&self, z_r_m: f64) -> Vec<f64> {
        vec![z_r_m, z_r_m, z_r_m, 0.0, 0.0, 0.0]
    }
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]) {
        let f = self.force_dyn(road.height_at(t_s), x[2]);
        self.linear().derivative_with(x, f, dx);
    }
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs) {
        let z_r_m = road.height_at(t_s);
        let f = self.force_dyn(z_r_m, x[2]);
        let mut d = [0.0; 6];
        self.linear().derivative_with(x, f, &mut d);
        push_outputs(&self.params, &d, x, z_r_m, f, out);
    }
}

/// Quarter car whose tire cannot pull and whose damper is asymmetric: the
/// two nonlinear extensions at once (with a symmetric damper it is
/// [`UnilateralTire`] step for step).
#[derive(Clone, Debug, PartialEq)]
pub struct LiftoffDamper {
    /// The damper (its params are the car's).
    pub damper: AsymmetricDamper,
    /// Static tire deflection, m.
    pub static_deflection_m: f64,
}

impl LiftoffDamper {
    fn force_dyn(&self, z_r_m: f64, z2_m: f64) -> f64 {
        let k2 = self.damper.params.k2_n_per_m;
        (k2 * (z_r_m - z2_m)).max(-k2 * self.static_deflection_m)
    }
}

impl VehicleModel for LiftoffDamper {
    fn states(&self) -> usize {
        6
    }
    fn settled(&self, z_r_m: f64) -> Vec<f64> {
        vec![z_r_m, z_r_m, z_r_m, 0.0, 0.0, 0.0]
    }
    fn derivative(&self, t_s: f64, x: &[f64], road: &RoadInput, dx: &mut [f64]) {
        let f = self.force_dyn(road.height_at(t_s), x[2]);
        self.damper.derivative_with(x, f, dx);
    }
    fn push_outputs(&self, t_s: f64, x: &[f64], road: &RoadInput, out: &mut Outputs) {
        let z_r_m = road.height_at(t_s);
        let f = self.force_dyn(z_r_m, x[2]);
        let mut d = [0.0; 6];
        self.damper.derivative_with(x, f, &mut d);
        push_outputs(&self.damper.params, &d, x, z_r_m, f, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bump_road(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 1e-3 - 0.5;
                if (0.0..0.3).contains(&t) {
                    0.07 * (std::f64::consts::PI * t / 0.3).sin()
                } else {
                    0.0
                }
            })
            .collect()
    }

    #[test]
    fn json_round_trip_and_shape() {
        let s = ModelSpec {
            vehicle: QuarterCarParams::default(),
            extension: Extension::TireEnvelope {
                contact_length_m: 0.2,
            },
        };
        let t = serde_json::to_string(&s).unwrap();
        assert!(t.contains(r#""extension":"tire_envelope""#), "{t}");
        assert!(t.contains(r#""contact_length_m":0.2"#), "{t}");
        let back: ModelSpec = serde_json::from_str(&t).unwrap();
        assert_eq!(back, s);
        let none: ModelSpec = serde_json::from_str(r#"{"extension":"none"}"#).unwrap();
        assert_eq!(none.extension, Extension::None);
    }

    #[test]
    fn neutral_parameters_give_the_base_model() {
        let road = bump_road(3000);
        let base = ModelSpec::base(QuarterCarParams::default())
            .simulate(&road, 1e-3, 10.0)
            .unwrap();
        for ext in [
            Extension::Wheelbase {
                wheelbase_m: 2.6,
                rear_share: 0.0,
            },
            Extension::TireEnvelope {
                contact_length_m: 0.0,
            },
            Extension::DamperAsymmetry {
                rebound_to_compression: 1.0,
            },
            Extension::WheelLiftoff {
                static_deflection_m: 1.0,
            },
        ] {
            let o = ModelSpec {
                vehicle: QuarterCarParams::default(),
                extension: ext.clone(),
            }
            .simulate(&road, 1e-3, 10.0)
            .unwrap();
            let peak = base
                .seat_acc_mps2
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            let err = o
                .seat_acc_mps2
                .iter()
                .zip(&base.seat_acc_mps2)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err < 1e-4 * peak, "{ext:?}: {err} vs peak {peak}");
        }
    }

    #[test]
    fn rear_axle_repeats_the_response_l_over_v_later() {
        // With rear_share 1 the output is the front response delayed by L/v.
        let road = bump_road(4000);
        let p = QuarterCarParams::default();
        let front = ModelSpec::base(p.clone())
            .simulate(&road, 1e-3, 10.0)
            .unwrap();
        let rear = ModelSpec {
            vehicle: p,
            extension: Extension::Wheelbase {
                wheelbase_m: 2.5,
                rear_share: 1.0,
            },
        }
        .simulate(&road, 1e-3, 10.0)
        .unwrap();
        // 2.5 m at 10 m/s = 250 samples.
        for i in 300..3500 {
            assert!((rear.floor_acc_mps2[i] - front.floor_acc_mps2[i - 250]).abs() < 1e-9);
        }
    }

    #[test]
    fn moving_average_keeps_the_mean_and_has_the_footprint() {
        let mut x = vec![0.0; 200];
        x[100] = 1.0;
        let y = moving_average(&x, 21.0);
        let s: f64 = y.iter().sum();
        assert!((s - 1.0).abs() < 1e-12, "{s}");
        assert!((y[100] - 1.0 / 21.0).abs() < 1e-12);
        assert!(y[89].abs() < 1e-12 && y[111].abs() < 1e-12);
    }

    #[test]
    fn asymmetric_damper_keeps_the_mean_damping() {
        let a = AsymmetricDamper::new(QuarterCarParams::default(), 3.0);
        assert!((a.c_rebound_ns_per_m / a.c_compression_ns_per_m - 3.0).abs() < 1e-12);
        let mean = 0.5 * (a.c_rebound_ns_per_m + a.c_compression_ns_per_m);
        assert!((mean - 1644.0).abs() < 1e-9);
    }

    fn sim(ext: &Extension, road: &[f64], speed_mps: f64) -> Outputs {
        ModelSpec {
            vehicle: QuarterCarParams::default(),
            extension: ext.clone(),
        }
        .simulate(road, 1e-3, speed_mps)
        .unwrap()
    }

    fn singles() -> [Extension; 5] {
        [
            Extension::Wheelbase {
                wheelbase_m: 2.6,
                rear_share: 0.4,
            },
            Extension::TireEnvelope {
                contact_length_m: 0.2,
            },
            Extension::GpsLatency { latency_s: 0.5 },
            Extension::DamperAsymmetry {
                rebound_to_compression: 3.0,
            },
            Extension::WheelLiftoff {
                static_deflection_m: 0.02,
            },
        ]
    }

    #[test]
    fn combine_flattens_drops_none_and_keeps_one_of_each_kind() {
        let [wb, te, gl, da, _] = singles();
        assert_eq!(Extension::combine([]), Extension::None);
        assert_eq!(Extension::combine([Extension::None, te.clone()]), te);
        let two = wb.with(&te);
        assert_eq!(two.parts(), [wb.clone(), te.clone()]);
        let longer = Extension::TireEnvelope {
            contact_length_m: 0.3,
        };
        let three = Extension::combine([two.clone(), gl.clone(), longer.clone()]);
        assert_eq!(three.parts(), [wb.clone(), longer, gl.clone()]);
        assert_eq!(three.without("tire_envelope").parts(), [wb.clone(), gl]);
        assert_eq!(da.with(&te).linear_part(), te);
        let back: Extension =
            serde_json::from_str(&serde_json::to_string(&three).unwrap()).unwrap();
        assert_eq!(back, three);
    }

    #[test]
    fn combined_parts_alone_are_their_own_routes() {
        // A combination of one, built by hand (combine() would unwrap it),
        // takes its part's own route: bit for bit.
        let road = bump_road(3000);
        for x in singles() {
            let alone = sim(&x, &road, 9.0);
            let one = Extension::Combined {
                parts: vec![x.clone()],
            };
            assert_eq!(sim(&one, &road, 9.0), alone, "{x:?}");
        }
    }

    #[test]
    fn both_nonlinearities_reduce_to_each_alone() {
        let road = bump_road(3000);
        let damper = Extension::DamperAsymmetry {
            rebound_to_compression: 2.5,
        };
        // a tire that can never leave the road (a deflection far beyond
        // the bump) leaves the damper alone
        let held = Extension::WheelLiftoff {
            static_deflection_m: 10.0,
        };
        assert_eq!(
            sim(&damper.with(&held), &road, 9.0),
            sim(&damper, &road, 9.0)
        );
        // a symmetric damper leaves the lift-off alone
        let lift = Extension::WheelLiftoff {
            static_deflection_m: 0.01,
        };
        let sym = Extension::DamperAsymmetry {
            rebound_to_compression: 1.0,
        };
        assert_eq!(sim(&sym.with(&lift), &road, 9.0), sim(&lift, &road, 9.0));
        // and both together differ from either
        let both = sim(&damper.with(&lift), &road, 9.0);
        assert_ne!(both, sim(&lift, &road, 9.0));
        assert_ne!(both, sim(&damper, &road, 9.0));
    }

    #[test]
    fn a_rear_axle_repeats_a_nonlinear_car_l_over_v_later() {
        let road = bump_road(4000);
        let damper = Extension::DamperAsymmetry {
            rebound_to_compression: 3.0,
        };
        let front = sim(&damper, &road, 10.0);
        let rear = sim(
            &damper.with(&Extension::Wheelbase {
                wheelbase_m: 2.5,
                rear_share: 1.0,
            }),
            &road,
            10.0,
        );
        for i in 300..3500 {
            assert!((rear.seat_acc_mps2[i] - front.seat_acc_mps2[i - 250]).abs() < 1e-9);
        }
    }
}
