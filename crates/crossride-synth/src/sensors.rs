//! The accelerometers and the logger: per-sensor constants, gravity, noise,
//! clipping at ±4 g, 16-bit quantisation, 100-sample blocks and dropouts.
//!
//! [`SensorSet`] draws each sensor's calibrated sensitivity (500 ± 15 mV/g, one
//! decimal as a calibration sheet gives it) and zero-g output (2.5 ± 0.01 V, four
//! decimals). The ADC spans exactly ±4 g of each sensor: 65536 codes, code 0 at
//! −4 g and code 65535 at +4 g (LSB = 8 g / 65535, 61 µV at 500 mV/g). Volts
//! are written with 6 decimals; a clipped sample is rounded away from zero so
//! that the documented conversion reads |a_g| >= 4 from the text.

use super::config::Span;
use crossride::capture::{Block, NumFormat, Sensor, G_MPS2};
use crossride::rng::Stream;
use std::collections::BTreeMap;

/// Stream of the sensor constants.
const STREAM_SENSORS: u64 = 2;
/// Streams of the seat and floor sensor noise.
const STREAM_NOISE: [u64; 2] = [21, 22];
/// Span of the sensors, ±g.
pub const RANGE_G: f64 = 4.0;
/// ADC codes.
pub const ADC_CODES: f64 = 65536.0;
/// Samples per logger block.
pub const BLOCK_LEN: usize = 100;

/// One accelerometer's true constants.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorTruth {
    /// Sensitivity, mV/g.
    pub sensitivity_mv_per_g: f64,
    /// Zero-g output, V.
    pub zero_g_v: f64,
    /// Noise, g RMS.
    pub noise_g: f64,
}

impl SensorTruth {
    /// Volts per ADC code.
    pub fn lsb_v(&self) -> f64 {
        2.0 * RANGE_G * self.sensitivity_mv_per_g / 1000.0 / (ADC_CODES - 1.0)
    }

    /// The capture model's sensor record, with the texts a writer reproduces.
    pub fn to_sensor(&self, location: &str) -> Sensor {
        let mut raw = BTreeMap::new();
        raw.insert(
            "sensitivity_mv_per_g".to_string(),
            format!("{:.1}", self.sensitivity_mv_per_g),
        );
        raw.insert("zero_g_v".to_string(), format!("{:.4}", self.zero_g_v));
        raw.insert("range_g".to_string(), "4".to_string());
        Sensor {
            sensitivity_mv_per_g: self.sensitivity_mv_per_g,
            zero_g_v: self.zero_g_v,
            range_g: RANGE_G,
            axis: "z".to_string(),
            location: location.to_string(),
            raw,
        }
    }

    /// The logged voltage of a true acceleration `a_mps2` (gravity excluded)
    /// with noise `noise` (a standard normal draw).
    pub fn volts(&self, a_mps2: f64, noise: f64) -> f64 {
        let a_g = (1.0 + a_mps2 / G_MPS2 + self.noise_g * noise).clamp(-RANGE_G, RANGE_G);
        let code = ((a_g + RANGE_G) / (2.0 * RANGE_G) * (ADC_CODES - 1.0)).round();
        let s = self.sensitivity_mv_per_g / 1000.0;
        let v = self.zero_g_v + s * (code / (ADC_CODES - 1.0) * 2.0 * RANGE_G - RANGE_G);
        let micro = v * 1e6;
        let text_v = if code <= 0.0 {
            micro.floor()
        } else if code >= ADC_CODES - 1.0 {
            micro.ceil()
        } else {
            micro.round()
        } / 1e6;
        if code <= 0.0 || code >= ADC_CODES - 1.0 {
            // Make sure the documented conversion of the written text clips.
            let g = (text_v - self.zero_g_v) / s;
            if g.abs() < RANGE_G {
                return text_v + g.signum() * 1e-6;
            }
        }
        text_v
    }
}

/// Both sensors.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSet {
    /// Seat pad sensor.
    pub seat: SensorTruth,
    /// Floor sensor.
    pub floor: SensorTruth,
}

impl SensorSet {
    /// Draw the constants of a seed.
    pub fn draw(seed: u64, noise_g: f64) -> SensorSet {
        let mut rng = Stream::new(seed, STREAM_SENSORS);
        let mut one = || SensorTruth {
            sensitivity_mv_per_g: (rng.uniform_in(485.0, 515.0) * 10.0).round() / 10.0,
            zero_g_v: ((2.5 + rng.uniform_in(-0.01, 0.01)) * 1e4).round() / 1e4,
            noise_g,
        };
        let seat = one();
        let floor = one();
        SensorSet { seat, floor }
    }
}

/// Turn the true accelerations into logged blocks, leaving out the dropouts.
pub fn log_blocks(
    seed: u64,
    sensors: &SensorSet,
    seat_mps2: &[f64],
    floor_mps2: &[f64],
    dropouts: &[Span],
) -> Vec<Block> {
    let mut ns = Stream::new(seed, STREAM_NOISE[0]);
    let mut nf = Stream::new(seed, STREAM_NOISE[1]);
    let n = seat_mps2.len();
    let lost = |i: usize| {
        let t = i as f64 / 1000.0;
        dropouts.iter().any(|d| t >= d.t_s && t < d.t_s + d.dur_s)
    };
    let mut blocks: Vec<Block> = Vec::with_capacity(n / BLOCK_LEN + 1);
    let mut open = false;
    for i in 0..n {
        // Noise is drawn for every sample, lost or not, so that a dropout does not
        // shift the noise of the samples after it.
        let (zs, zf) = (ns.normal(), nf.normal());
        if lost(i) {
            open = false;
            continue;
        }
        if !open || i % BLOCK_LEN == 0 {
            blocks.push(Block {
                t0_s: i as f64 / 1000.0,
                first_index: 0,
                t0_text: format!("{:.3}", i as f64 / 1000.0),
                seat_v: Vec::with_capacity(BLOCK_LEN),
                floor_v: Vec::with_capacity(BLOCK_LEN),
                seat_fmt: NumFormat::Fixed(6),
                floor_fmt: NumFormat::Fixed(6),
            });
            open = true;
        }
        let b = blocks.last_mut().expect("a block is open");
        b.seat_v.push(sensors.seat.volts(seat_mps2[i], zs));
        b.floor_v.push(sensors.floor.volts(floor_mps2[i], zf));
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipped_samples_read_as_clipped_and_others_do_not() {
        let s = SensorTruth {
            sensitivity_mv_per_g: 497.3,
            zero_g_v: 2.5013,
            noise_g: 0.0,
        };
        let sensor = s.to_sensor("seat_surface");
        for a_g in [5.0, 3.0 + 1.0, -6.0, -5.0] {
            let v = s.volts((a_g - 1.0) * G_MPS2, 0.0);
            let text: f64 = format!("{v:.6}").parse().unwrap();
            assert!(sensor.is_clipped(text), "{a_g} g -> {v}");
        }
        let v = s.volts(2.99 * G_MPS2, 0.0);
        assert!(!sensor.is_clipped(v));
        // At rest: +1 g within one LSB.
        let v = s.volts(0.0, 0.0);
        assert!((sensor.to_g(v) - 1.0).abs() < 8.0 / 65535.0);
    }
}
