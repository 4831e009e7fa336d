//! One field day, end to end: scenario, road, drive, truth vehicle, sensors,
//! GPS. [`generate`] returns a [`FieldDay`]: the capture in memory and all the
//! truth that made it.

use super::car::{Car, CarParams, Response, TABLE2};
use super::config::Config;
use super::gps::Receiver;
use super::plan::{Partial, Pass, Trajectory};
use super::profile::{build_lanes, LaneRoad};
use super::scenario::Scenario;
use super::sensors::{log_blocks, SensorSet};
use crossride::capture::{Capture, Metadata};
use crossride::rng::Stream;

/// Stream of the clock draws.
const STREAM_CLOCK: u64 = 3;
/// The survey date (RMC `ddmmyy`, ISO).
pub const DATE_DDMMYY: &str = "140624";
/// The survey date, ISO.
pub const DATE_ISO: &str = "2024-06-14";

/// The logger's clock against UTC.
#[derive(Clone, Debug, PartialEq)]
pub struct Clock {
    /// True UTC at logger t = 0, seconds since the day's midnight.
    pub utc0_s: f64,
    /// Error of the `logger_start_utc` header, s (header = truth + error).
    pub header_error_s: f64,
    /// First valid GPS fix after power-up, logger s.
    pub first_fix_s: f64,
}

impl Clock {
    fn draw(seed: u64) -> Clock {
        let mut rng = Stream::new(seed, STREAM_CLOCK);
        let utc0_s = ((8.0 * 3600.0 + rng.uniform_in(0.0, 3600.0)) * 1e6).round() / 1e6;
        let header_error_s = (rng.uniform_in(-2.0, 2.0) * 1000.0).round() / 1000.0;
        let first_fix_s = rng.uniform_in(3.0, 6.0);
        Clock {
            utc0_s,
            header_error_s,
            first_fix_s,
        }
    }

    /// RFC 3339 text of a time of day `t_s` on the survey date, `decimals`
    /// digits.
    pub fn utc_text(t_s: f64, decimals: usize) -> String {
        let scale = 10f64.powi(decimals as i32);
        let total = (t_s * scale).round() as i64;
        let (whole, frac) = (
            total.div_euclid(scale as i64),
            total.rem_euclid(scale as i64),
        );
        let (h, m, sec) = (whole / 3600, whole / 60 % 60, whole % 60);
        format!("{DATE_ISO}T{h:02}:{m:02}:{sec:02}.{frac:0decimals$}Z")
    }

    /// The header's text.
    pub fn header_text(&self) -> String {
        Clock::utc_text(self.utc0_s + self.header_error_s, 3)
    }
}

/// A generated field day.
// Some fields are only read by the tests that include these modules.
#[allow(dead_code)]
pub struct FieldDay {
    /// The configuration.
    pub cfg: Config,
    /// The scenario.
    pub scenario: Scenario,
    /// The truth vehicle.
    pub car: Car,
    /// The lanes' surfaces (as the tire sees them: enveloped when that effect is on).
    pub lanes: [LaneRoad; 2],
    /// The drive.
    pub traj: Trajectory,
    /// True passes, on the car's clock (logger clock + `t_offset_s`).
    pub passes: Vec<Pass>,
    /// Partial passes, same clock.
    pub partial: Vec<Partial>,
    /// The logger clock starts this long after the car's, s.
    pub t_offset_s: f64,
    /// True accelerations.
    pub response: Response,
    /// Sensor constants.
    pub sensors: SensorSet,
    /// Clock truth.
    pub clock: Clock,
    /// The capture as the measurement set writes it.
    pub capture: Capture,
}

/// Generate a field day. `record_extra` keeps tire forces and suspension
/// velocities (tests).
pub fn generate(cfg: &Config, record_extra: bool) -> FieldDay {
    let mut scenario = Scenario::new(cfg.seed, cfg.catalog_error_m);
    if let Some(h) = cfg.effects.level_step_m {
        scenario.set_level_steps(cfg.seed, h);
    }
    let mut lanes = build_lanes(&scenario, cfg.seed);
    if let Some(len) = cfg.effects.tire_envelope_m {
        lanes = [lanes[0].enveloped(len), lanes[1].enveloped(len)];
    }
    let off = (cfg.late_start_s * 1000.0).round() as usize;
    let t_offset_s = off as f64 / 1000.0;
    let traj = Trajectory::drive(
        &scenario,
        cfg.seed,
        cfg.samples() + off,
        cfg.drive_order,
        cfg.stop_on,
        cfg.uturn_in,
    );
    let (passes, partial) = traj.passes(&scenario);
    let m = cfg.masses;
    let (driver_kg, curb_weight_kg) = m.metadata(cfg.masses_recorded);
    let p = CarParams {
        mse_kg: m.mse_kg,
        m1_kg: m.m1_kg,
        m2_kg: m.m2_kg,
        ..TABLE2
    };
    let car = Car::new(p, &cfg.effects);
    let response = car.simulate(&traj, &lanes, cfg.substeps, record_extra);
    let sensors = SensorSet::draw(cfg.seed, cfg.sensor_noise_g);
    let clock = Clock::draw(cfg.seed);
    let blocks = log_blocks(
        cfg.seed,
        &sensors,
        &response.seat_mps2[off..],
        &response.floor_mps2[off..],
        &cfg.dropouts,
    );
    let rx = Receiver {
        street: &scenario.street,
        traj: &traj,
        utc0_s: clock.utc0_s - t_offset_s,
        t_offset_s,
        date_ddmmyy: DATE_DDMMYY.to_string(),
        latency_s: cfg.effects.latency_s(),
        first_fix_s: clock.first_fix_s,
    };
    let nmea = rx.lines(cfg);
    let capture = Capture {
        source: String::new(),
        format: String::new(),
        meta: Metadata {
            logger_start_utc: clock.header_text(),
            sample_rate_hz: 1000.0,
            vehicle: Some("C-segment passenger car".to_string()),
            driver_mass_kg: Some(driver_kg),
            curb_weight_kg,
            ..Metadata::default()
        },
        seat: Some(sensors.seat.to_sensor("seat_surface")),
        floor: Some(sensors.floor.to_sensor("floor")),
        blocks,
        nmea,
        ..Capture::default()
    };
    FieldDay {
        cfg: cfg.clone(),
        scenario,
        car,
        lanes,
        traj,
        passes,
        partial,
        t_offset_s,
        response,
        sensors,
        clock,
        capture,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_text_carries_over() {
        assert_eq!(
            Clock::utc_text(8.0 * 3600.0 + 59.9996, 3),
            "2024-06-14T08:01:00.000Z"
        );
        assert_eq!(Clock::utc_text(3661.25, 3), "2024-06-14T01:01:01.250Z");
    }
}
