//! Quarter car with seat and its extensions.
//!
//! | item | what |
//! | --- | --- |
//! | [`quarter_car`] | [`QuarterCarParams`] (paper Table 2), state space, modes |
//! | [`discrete`] | exact FOH discretisation ([`Discrete`]) and [`simulate`] |
//! | [`extended`] | [`extended::ModelSpec`]: the base model plus one extension (wheelbase, tire envelope, ...), serde-able, simulated |
//! | [`ext_response`] | the transfer function a linear extension adds, for the frequency-domain Monte Carlo |
//! | [`model`] | the [`VehicleModel`] trait, RK4 integration for nonlinear models, wheel lift-off |
//!
//! ```
//! use crossride::vehicle::{simulate, QuarterCarParams};
//! let out = simulate(&QuarterCarParams::default(), &vec![0.0; 500], 0.001).unwrap();
//! assert!(out.seat_acc_mps2.iter().all(|a| *a == 0.0));
//! ```

pub mod discrete;
pub mod ext_response;
pub mod extended;
pub mod model;
pub mod quarter_car;

pub use discrete::{simulate, Discrete, Outputs};
pub use model::{simulate_rk4, LiftOffQuarterCar, VehicleModel};
pub use quarter_car::{Mode, QuarterCarParams};

/// What can go wrong simulating a vehicle.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum VehicleError {
    /// A parameter that is not finite and positive.
    #[error("vehicle parameters must be finite and positive: {0:?}")]
    BadParams(Box<QuarterCarParams>),
    /// A time step that is not finite and positive.
    #[error("time step {dt_s} s is not finite and positive")]
    BadStep {
        /// The step given, s.
        dt_s: f64,
    },
    /// A road height that is not finite.
    #[error("road height at sample {index} is {value}")]
    BadRoad {
        /// Sample index.
        index: usize,
        /// Its value.
        value: f64,
    },
}
