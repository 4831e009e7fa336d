//! Sources that are not the measurement set's own formats: what real
//! loggers record (ROS 2 bags, phone exports, gpsd JSON, u-blox UBX).
//!
//! Each reader is a parser that does no I/O and gives a [`Source`]: the
//! device's three-axis accelerometer samples and the GPS fixes, on the
//! source's own clock, with what it could not read in the damage ledger.
//! [`to_capture`](to_capture::to_capture) turns a [`Source`] into the one [`Capture`]
//! model every command uses.
//!
//! [`Capture`]: super::Capture

pub mod columns;
pub mod files;
pub mod gpsd_json;
pub mod phone;
pub mod ros2;
mod ros2_msgs;
pub mod to_capture;
pub mod ubx;

use super::damage::DamageEntry;
use chrono::{DateTime, Utc};

/// The formats these readers know.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceFormat {
    /// A ROS 2 bag in MCAP (`ros2msg` schemas, CDR messages).
    Ros2Mcap,
    /// A phyphox export (a folder or its zip).
    Phyphox,
    /// A Sensor Logger export (a folder or its zip).
    SensorLogger,
    /// gpsd's JSON reports (`TPV`), one per line.
    GpsdJson,
    /// A u-blox UBX stream (NAV-PVT, HNR-PVT), NMEA lines allowed between.
    Ubx,
}

impl SourceFormat {
    /// The name `info` prints (`ros2-mcap`, `phyphox`, `sensor-logger`, `gpsd-json`, `ubx`).
    pub fn as_str(self) -> &'static str {
        match self {
            SourceFormat::Ros2Mcap => "ros2-mcap",
            SourceFormat::Phyphox => "phyphox",
            SourceFormat::SensorLogger => "sensor-logger",
            SourceFormat::GpsdJson => "gpsd-json",
            SourceFormat::Ubx => "ubx",
        }
    }
}

/// One GPS fix as the source gave it.
#[derive(Clone, Debug, PartialEq)]
pub struct Fix {
    /// Time on the source's clock, s (for a bag its stamp since the bag's
    /// first stamp; for a phone the export's `Time (s)`; for a GPS-only
    /// source the fix's UTC time since its first fix).
    pub t_s: f64,
    /// The fix's UTC time, where the source gives it.
    pub utc: Option<DateTime<Utc>>,
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude, m (above mean sea level where the source says which).
    pub alt_m: Option<f64>,
    /// Ground speed, m/s.
    pub speed_mps: Option<f64>,
    /// Course over ground, degrees from true north.
    pub course_deg: Option<f64>,
    /// A fix the receiver vouches for (a 2D or 3D fix, not dead reckoning
    /// alone or "no fix").
    pub valid: bool,
    /// Where it is in the source (`line 12`, `byte 4032`, `message 17`).
    pub position: String,
}

/// Three-axis accelerometer samples in the device's frame, gravity
/// included (a device at rest reads +9.81 m/s² along "up").
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Accel3 {
    /// Sample times on the source's clock, s, ascending (maybe uneven).
    pub t_s: Vec<f64>,
    /// Samples `[x, y, z]`, m/s².
    pub xyz_mps2: Vec<[f64; 3]>,
    /// The gyroscope's angular velocity at each sample, rad/s, same frame
    /// (empty without one): it tells a device turned in its holder from a
    /// long curve ([`to_capture`]'s vertical).
    pub gyro_radps: Vec<[f64; 3]>,
    /// Where the samples came from (the topic or the file), for messages.
    pub origin: String,
}

/// What a foreign reader gives.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// The format read.
    pub format: SourceFormat,
    /// The file (or folder) read, as given.
    pub file: String,
    /// The UTC time of `t_s = 0`, where the source tells it.
    pub start_utc: Option<DateTime<Utc>>,
    /// The accelerometer, if the source has one.
    pub accel: Option<Accel3>,
    /// The GPS fixes, in source order.
    pub fixes: Vec<Fix>,
    /// NMEA sentences found in the source as they are (a UBX stream with
    /// NMEA between its frames), their `line` the place in the source.
    pub nmea: Vec<super::NmeaLine>,
    /// Everything the reader could not use, with its place and cost
    /// (records, lines or messages skipped).
    pub damage: Vec<DamageEntry>,
    /// What the reader chose and why (the topics used, the axes found).
    pub notes: Vec<String>,
}

impl Source {
    /// An empty source of `format` read from `file`.
    pub fn new(format: SourceFormat, file: &str) -> Source {
        Source {
            format,
            file: file.to_string(),
            start_utc: None,
            accel: None,
            fixes: Vec::new(),
            nmea: Vec::new(),
            damage: Vec::new(),
            notes: Vec::new(),
        }
    }
}
