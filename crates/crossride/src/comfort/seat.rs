//! A seat's vertical transmissibility: the seat-plus-occupant mass on the
//! cushion's spring and damper, driven by the floor it is bolted to
//! ([`SeatModel`]). With the floor's acceleration measured, the seat's
//! follows from this one-degree-of-freedom filter alone:
//! `m z̈ₛ = −k (zₛ − z_f) − c (żₛ − ż_f)` gives
//! `H(s) = (c s + k) / (m s² + c s + k)` from floor to seat acceleration,
//! whatever the rest of the car does. That is how a floor-only capture (a
//! phone in a holder, an IMU on the floor) gets a seat a_wz: an estimate
//! resting on the model's seat, and labelled so wherever it appears. ISO
//! 10326-1 calls |H| the seat's transmissibility and the ratio of seat to
//! floor a_w its SEAT value.

use super::sos::{BadRate, Sos};
use super::weighting::{AnalogBiquad, SectionKind};
use rustfft::num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// Seat-plus-occupant mass, cushion stiffness and damping.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SeatModel {
    /// Seat plus occupant mass, kg.
    pub mass_kg: f64,
    /// Cushion stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Cushion damping, N·s/m.
    pub damping_ns_per_m: f64,
}

impl SeatModel {
    /// The analog section `(c s + k) / (m s² + c s + k)`.
    pub fn analog(&self) -> AnalogBiquad {
        let (m, k, c) = (self.mass_kg, self.stiffness_n_per_m, self.damping_ns_per_m);
        AnalogBiquad {
            b: [k, c, 0.0],
            a: [k, c, m],
            kind: SectionKind::LowPass,
        }
    }

    /// Natural frequency √(k/m)/2π, Hz.
    pub fn natural_hz(&self) -> f64 {
        (self.stiffness_n_per_m / self.mass_kg).sqrt() / (2.0 * PI)
    }

    /// H(j2πf), floor to seat acceleration.
    pub fn response(&self, f_hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, 2.0 * PI * f_hz);
        let a = self.analog();
        (a.b[0] + s * a.b[1]) / (a.a[0] + s * a.a[1] + s * s * a.a[2])
    }

    /// The digital filter at `fs_hz` (bilinear, prewarped at the natural
    /// frequency, where the transmissibility peaks).
    ///
    /// # Errors
    /// A rate not above twice the natural frequency.
    pub fn sos(&self, fs_hz: f64) -> Result<Sos, BadRate> {
        Sos::from_analog(&[self.analog()], fs_hz)
    }

    /// The seat's acceleration for a floor acceleration record `floor_mps2`
    /// (gravity in or out: the DC gain is one), the filter started at the
    /// steady state of the first sample.
    ///
    /// # Errors
    /// As [`SeatModel::sos`].
    pub fn seat_from_floor(&self, floor_mps2: &[f64], fs_hz: f64) -> Result<Vec<f64>, BadRate> {
        Ok(self.sos(fs_hz)?.sosfilt_settled(floor_mps2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's seat (Table 2): 110 kg, 8 kN/m, 3 kN·s/m.
    fn paper() -> SeatModel {
        SeatModel {
            mass_kg: 110.0,
            stiffness_n_per_m: 8000.0,
            damping_ns_per_m: 3000.0,
        }
    }

    /// The slow reference: the seat's equation of motion integrated by
    /// fourth-order Runge–Kutta on a fine sub-step, the floor's velocity
    /// and position integrated alongside from its acceleration (linear
    /// between samples). No transfer function is used.
    fn integrate(seat: &SeatModel, floor: &[f64], fs_hz: f64) -> Vec<f64> {
        let (m, k, c) = (seat.mass_kg, seat.stiffness_n_per_m, seat.damping_ns_per_m);
        let sub = 20;
        let h = 1.0 / (fs_hz * sub as f64);
        // state: seat displacement and velocity relative to the floor
        let (mut r, mut rv) = (0.0f64, 0.0f64);
        let mut out = Vec::with_capacity(floor.len());
        for i in 0..floor.len() {
            let a0 = floor[i];
            let a1 = *floor.get(i + 1).unwrap_or(&a0);
            // relative coordinate: m r̈ = −k r − c ṙ − m a_f; seat accel = a_f + r̈
            out.push((-k * r - c * rv) / m);
            for j in 0..sub {
                let af = |u: f64| a0 + (a1 - a0) * (j as f64 + u) / sub as f64;
                let f = |r: f64, v: f64, u: f64| (v, (-k * r - c * v) / m - af(u));
                let (k1r, k1v) = f(r, rv, 0.0);
                let (k2r, k2v) = f(r + 0.5 * h * k1r, rv + 0.5 * h * k1v, 0.5);
                let (k3r, k3v) = f(r + 0.5 * h * k2r, rv + 0.5 * h * k2v, 0.5);
                let (k4r, k4v) = f(r + h * k3r, rv + h * k3v, 1.0);
                r += h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
                rv += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
        out
    }

    #[test]
    fn the_filter_follows_the_integrated_seat() {
        // a broadband floor: a sum of tones from 0.5 to 40 Hz with
        // incommensurate phases, 20 s at 1000 Hz
        let fs = 1000.0;
        let floor: Vec<f64> = (0..20_000)
            .map(|i| {
                let t = i as f64 / fs;
                (1..=40)
                    .map(|j| {
                        let f = 0.5 + j as f64;
                        (2.0 * PI * f * t + 0.7 * j as f64).sin() / f
                    })
                    .sum::<f64>()
            })
            .collect();
        let seat = paper();
        // from rest with the first sample taken out, which the DC gain of
        // one puts back
        let fast: Vec<f64> = seat
            .sos(fs)
            .unwrap()
            .sosfilt(&floor.iter().map(|v| v - floor[0]).collect::<Vec<_>>())
            .iter()
            .map(|v| v + floor[0])
            .collect();
        let slow = integrate(&seat, &floor, fs);
        // after the start-up (both from rest relative to the floor)
        let (a, b) = (&fast[5000..], &slow[5000..]);
        let err = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm = b.iter().map(|y| y * y).sum::<f64>().sqrt();
        assert!(err / norm < 0.01, "relative error {}", err / norm);
    }

    #[test]
    fn transmissibility_peaks_near_the_natural_frequency_and_passes_dc() {
        let seat = paper();
        assert!((seat.response(0.0).norm() - 1.0).abs() < 1e-12);
        let fn_hz = seat.natural_hz();
        assert!((fn_hz - 1.356).abs() < 0.01, "{fn_hz}");
        // amplified about the resonance, attenuated well above it
        assert!(seat.response(fn_hz).norm() > 1.0);
        assert!(seat.response(20.0).norm() < 0.25);
        // the digital filter's response matches the analog one below 30 Hz
        let sos = seat.sos(1000.0).unwrap();
        for f in [0.5, 1.356, 3.0, 10.0, 30.0] {
            let (d, a) = (sos.response(f).norm(), seat.response(f).norm());
            assert!((d / a - 1.0).abs() < 0.01, "{f} Hz: {d} vs {a}");
        }
        assert!(seat.sos(2.0).is_err());
    }
}
