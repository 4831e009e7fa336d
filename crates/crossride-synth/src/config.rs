//! Generator configuration: hidden effects (`--effect NAME:PARAM`), measurement
//! set options and defaults. [`Config`] is what every other module reads.

use std::fmt;

/// GPS output latency when the `gps_latency` effect is off, s: the RMC
/// sentence's last byte reaches the logger this long after the fix instant.
pub const DEFAULT_GPS_LATENCY_S: f64 = 0.1;

/// The hidden effects, each `None`/`false` when off.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Effects {
    /// Wheelbase of the pitch-plane half car, m.
    pub wheelbase_m: Option<f64>,
    /// Tire contact length of the enveloping (moving-average) tire, m.
    pub tire_envelope_m: Option<f64>,
    /// GPS output latency, s.
    pub gps_latency_s: Option<f64>,
    /// Rebound / compression damping ratio of the suspension dampers.
    pub damper_ratio: Option<f64>,
    /// Unilateral tire contact.
    pub wheel_liftoff: bool,
    /// Largest panel level step at the crossings, m: some crossings' panels
    /// sit raised or settled against the road by up to this much.
    pub level_step_m: Option<f64>,
}

/// A bad `--effect` or option value.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError(pub String);

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConfigError {}

fn param(name: &str, value: Option<&str>, lo: f64, hi: f64) -> Result<f64, ConfigError> {
    let text = value
        .ok_or_else(|| ConfigError(format!("effect {name} needs a parameter: {name}:VALUE")))?;
    let v: f64 = text
        .parse()
        .map_err(|_| ConfigError(format!("effect {name}: parameter {text:?} is not a number")))?;
    if !(lo..=hi).contains(&v) {
        return Err(ConfigError(format!(
            "effect {name}: parameter {v} outside {lo}..={hi}"
        )));
    }
    Ok(v)
}

impl Effects {
    /// Switch on one effect from its `NAME:PARAM` text.
    pub fn add(&mut self, spec: &str) -> Result<(), ConfigError> {
        let (name, value) = match spec.split_once(':') {
            Some((n, v)) => (n, Some(v)),
            None => (spec, None),
        };
        match name {
            "wheelbase" => self.wheelbase_m = Some(param(name, value, 1.0, 5.0)?),
            "tire_envelope" => self.tire_envelope_m = Some(param(name, value, 0.01, 1.0)?),
            "gps_latency" => self.gps_latency_s = Some(param(name, value, 0.0, 5.0)?),
            "damper_asymmetry" => self.damper_ratio = Some(param(name, value, 0.1, 10.0)?),
            "level_step" => self.level_step_m = Some(param(name, value, 0.001, 0.15)?),
            "wheel_liftoff" => {
                if value.is_some_and(|v| !v.is_empty()) {
                    return Err(ConfigError("effect wheel_liftoff takes no parameter".into()));
                }
                self.wheel_liftoff = true
            }
            other => {
                return Err(ConfigError(format!(
                    "unknown effect {other:?} (known: wheelbase, tire_envelope, gps_latency, damper_asymmetry, wheel_liftoff, level_step)"
                )))
            }
        }
        Ok(())
    }

    /// The receiver output latency in force, s.
    pub fn latency_s(&self) -> f64 {
        self.gps_latency_s.unwrap_or(DEFAULT_GPS_LATENCY_S)
    }
}

/// Which capture files to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// One `.mcap` file.
    Mcap,
    /// `.accel.csv` + `.gps.nmea`.
    Csv,
    /// Both.
    Both,
}

impl Format {
    /// Parse `mcap`, `csv` or `both`.
    pub fn parse(s: &str) -> Result<Format, ConfigError> {
        match s {
            "mcap" => Ok(Format::Mcap),
            "csv" => Ok(Format::Csv),
            "both" => Ok(Format::Both),
            _ => Err(ConfigError(format!(
                "format {s:?}: expected mcap, csv or both"
            ))),
        }
    }
}

/// A time span on the logger clock, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Start, s.
    pub t_s: f64,
    /// Duration, s.
    pub dur_s: f64,
}

impl Span {
    /// Parse `T:DUR` (seconds).
    pub fn parse(s: &str) -> Result<Span, ConfigError> {
        let bad = || ConfigError(format!("span {s:?}: expected T_S:DUR_S, e.g. 120.5:0.2"));
        let (a, b) = s.split_once(':').ok_or_else(bad)?;
        let t_s: f64 = a.parse().map_err(|_| bad())?;
        let dur_s: f64 = b.parse().map_err(|_| bad())?;
        if !(t_s >= 0.0 && dur_s > 0.0 && t_s.is_finite() && dur_s.is_finite()) {
            return Err(bad());
        }
        Ok(Span { t_s, dur_s })
    }
}

/// Everything one field day depends on.
#[derive(Clone, Debug)]
pub struct Config {
    /// Seed of every random stream.
    pub seed: u64,
    /// Hidden effects.
    pub effects: Effects,
    /// Length of the capture, minutes.
    pub minutes: f64,
    /// White noise of each accelerometer, g RMS.
    pub sensor_noise_g: f64,
    /// Logger dropouts (samples removed).
    pub dropouts: Vec<Span>,
    /// GPS outages (receiver reports no fix).
    pub gps_outages: Vec<Span>,
    /// Fraction of NMEA lines damaged (bad checksum or cut off).
    pub damaged_fraction: f64,
    /// Power cut: the MCAP file is cut off this long into the capture, s.
    pub power_cut_s: Option<f64>,
    /// Standard deviation of the catalogue's position error along the road, m.
    pub catalog_error_m: f64,
    /// RK4 substeps per 1 ms sample.
    pub substeps: usize,
    /// Logging starts this long after the car's day began, s (the car may be
    /// inside a window when it does).
    pub late_start_s: f64,
    /// Place index where the driver stops (front axle at its centre) on the
    /// first traverse.
    pub stop_on: Option<usize>,
    /// Place index where the first traverse ends with a U-turn.
    pub uturn_in: Option<usize>,
    /// The receiver's position error.
    pub wander: Wander,
    /// In which order the driver takes the speeds.
    pub drive_order: DriveOrder,
    /// Where the receiver's speeds come from.
    pub gps_speed: GpsSpeed,
    /// The car's masses.
    pub masses: Masses,
    /// Whether the metadata records them ([`Masses::recorded`]): with
    /// Table 2's masses it does not matter, the metadata names the paper's
    /// 80 kg driver either way and no curb weight.
    pub masses_recorded: bool,
}

/// The truth car's three masses, kg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Masses {
    /// Seat and driver.
    pub mse_kg: f64,
    /// Quarter body (sprung).
    pub m1_kg: f64,
    /// Wheel (unsprung).
    pub m2_kg: f64,
}

impl Masses {
    /// The paper's Table 2.
    pub const TABLE2: Masses = Masses {
        mse_kg: 110.0,
        m1_kg: 274.0,
        m2_kg: 41.1,
    };

    /// Parse `MSE:M1:M2` (kg, each within 0.5–2× Table 2's).
    pub fn parse(s: &str) -> Result<Masses, ConfigError> {
        let bad = || {
            ConfigError(format!(
                "--masses {s:?}: expected MSE:M1:M2 in kg, each within half to twice the paper's 110:274:41.1"
            ))
        };
        let v: Vec<f64> = s
            .split(':')
            .map(|x| x.trim().parse::<f64>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?;
        let [mse_kg, m1_kg, m2_kg] = v[..] else {
            return Err(bad());
        };
        let t = Masses::TABLE2;
        for (m, r) in [(mse_kg, t.mse_kg), (m1_kg, t.m1_kg), (m2_kg, t.m2_kg)] {
            if !(m.is_finite() && (0.5 * r..=2.0 * r).contains(&m)) {
                return Err(bad());
            }
        }
        Ok(Masses {
            mse_kg,
            m1_kg,
            m2_kg,
        })
    }

    /// What the capture's metadata says of the car, `(driver_mass_kg,
    /// curb_weight_kg)`: Table 2's car (the paper's 80 kg driver on a
    /// 30 kg seat, no curb weight: the bundled days' metadata) unless
    /// `recorded` and the masses are not Table 2's. A weighed car records
    /// its driver (the seat's 30 kg off M_se) and its curb weight, four
    /// quarter cars of body and wheel.
    pub fn metadata(&self, recorded: bool) -> (f64, Option<f64>) {
        if recorded && *self != Masses::TABLE2 {
            (
                self.mse_kg - SEAT_FRAME_KG,
                Some(4.0 * (self.m1_kg + self.m2_kg)),
            )
        } else {
            (80.0, None)
        }
    }
}

/// The seat without its driver, kg (Table 2's 110 less domain.md's 80 kg
/// driver).
pub const SEAT_FRAME_KG: f64 = 30.0;

/// Where the receiver's reported speed over ground comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpsSpeed {
    /// Doppler: the true speed with white noise (σ 0.05 m/s), free of the
    /// position wander.
    Doppler,
    /// The chord from the previous reported position over 1 s: the
    /// position wander is in the speeds.
    Positions,
}

impl GpsSpeed {
    /// Parse `doppler` or `positions`.
    pub fn parse(s: &str) -> Result<GpsSpeed, ConfigError> {
        match s {
            "doppler" => Ok(GpsSpeed::Doppler),
            "positions" => Ok(GpsSpeed::Positions),
            _ => Err(ConfigError(format!(
                "--gps-speed {s:?}: expected doppler or positions"
            ))),
        }
    }
}

/// The receiver's position error: a first-order Gauss–Markov process per
/// horizontal axis (altitude twice the size).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wander {
    /// Standard deviation per axis, m.
    pub sd_m: f64,
    /// Time constant, s.
    pub tau_s: f64,
}

impl Wander {
    /// A consumer receiver's: 1.5 m, 30 s.
    pub const DEFAULT: Wander = Wander {
        sd_m: 1.5,
        tau_s: 30.0,
    };

    /// Parse `SD_M:TAU_S`.
    pub fn parse(s: &str) -> Result<Wander, ConfigError> {
        let bad = || {
            ConfigError(format!("--gps-wander {s:?}: expected SD_M:TAU_S with 0 <= SD_M <= 20 and 0.5 <= TAU_S <= 3600, e.g. 1.5:30"))
        };
        let (a, b) = s.split_once(':').ok_or_else(bad)?;
        let sd_m: f64 = a.parse().map_err(|_| bad())?;
        let tau_s: f64 = b.parse().map_err(|_| bad())?;
        if !((0.0..=20.0).contains(&sd_m) && (0.5..=3600.0).contains(&tau_s)) {
            return Err(bad());
        }
        Ok(Wander { sd_m, tau_s })
    }
}

/// The order in which the driver takes the target speeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveOrder {
    /// Each traverse mixes speeds: every place gets every speed over the day,
    /// the places of one traverse at different ones.
    Mixed,
    /// One speed at a time, as a survey crew often drives: every place at
    /// one speed along the street, the next speed on the way back, and so on
    /// through the speeds.
    OneSpeed,
}

impl DriveOrder {
    /// Parse `mixed` or `one-speed`.
    pub fn parse(s: &str) -> Result<DriveOrder, ConfigError> {
        match s {
            "mixed" => Ok(DriveOrder::Mixed),
            "one-speed" => Ok(DriveOrder::OneSpeed),
            _ => Err(ConfigError(format!(
                "--drive-order {s:?}: expected mixed or one-speed"
            ))),
        }
    }

    /// The name `parse` reads.
    pub fn name(self) -> &'static str {
        match self {
            DriveOrder::Mixed => "mixed",
            DriveOrder::OneSpeed => "one-speed",
        }
    }
}

impl Config {
    /// The defaults for a seed.
    pub fn new(seed: u64) -> Config {
        Config {
            seed,
            effects: Effects::default(),
            minutes: 60.0,
            sensor_noise_g: 0.003,
            dropouts: Vec::new(),
            gps_outages: Vec::new(),
            damaged_fraction: 0.0,
            power_cut_s: None,
            catalog_error_m: 0.0,
            substeps: 4,
            late_start_s: 0.0,
            stop_on: None,
            uturn_in: None,
            wander: Wander::DEFAULT,
            drive_order: DriveOrder::Mixed,
            gps_speed: GpsSpeed::Doppler,
            masses: Masses::TABLE2,
            masses_recorded: true,
        }
    }

    /// Number of 1 ms samples in the capture.
    pub fn samples(&self) -> usize {
        (self.minutes * 60_000.0).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effects_parse_and_refuse() {
        let mut e = Effects::default();
        e.add("wheelbase:2.65").unwrap();
        e.add("wheel_liftoff").unwrap();
        assert_eq!(e.wheelbase_m, Some(2.65));
        assert!(e.wheel_liftoff);
        assert!(e.add("wheelbase").is_err());
        assert!(e.add("wheelbase:x").is_err());
        assert!(e.add("warp:1").is_err());
        assert!(Span::parse("10:-1").is_err());
        assert_eq!(
            Wander::parse("0.3:60").unwrap(),
            Wander {
                sd_m: 0.3,
                tau_s: 60.0
            }
        );
        assert!(Wander::parse("1:0").is_err());
        assert!(Wander::parse("-1:30").is_err());
        assert_eq!(
            DriveOrder::parse("one-speed").unwrap(),
            DriveOrder::OneSpeed
        );
        assert!(DriveOrder::parse("fast").is_err());
    }
}
