//! The capture data model: what one recording of the measurement set holds,
//! independent of the file format it came in.
//!
//! A [`Capture`] keeps the raw voltages exactly as stored (so that conversions
//! between formats are lossless) next to the per-sensor constants that turn them
//! into m/s² ([`Sensor::to_mps2`]), the GPS sentences with their logger stamps,
//! and every [`Defect`] found while reading.

use super::damage::DamageEntry;
use std::collections::BTreeMap;

/// Standard gravity, m/s², used by the documented volts -> m/s² conversion.
pub const G_MPS2: f64 = 9.80665;

/// Which accelerometer a series comes from.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ChannelName {
    /// The seat-pad accelerometer (ISO 2631-1 seat surface).
    Seat,
    /// The floor accelerometer at the seat mounting (sprung mass).
    Floor,
}

impl ChannelName {
    /// The name used in the formats (`seat`, `floor`).
    pub fn as_str(self) -> &'static str {
        match self {
            ChannelName::Seat => "seat",
            ChannelName::Floor => "floor",
        }
    }
}

/// Calibration constants of one accelerometer, from the capture's metadata.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sensor {
    /// Calibrated sensitivity, mV/g.
    pub sensitivity_mv_per_g: f64,
    /// Output at 0 g, volts.
    pub zero_g_v: f64,
    /// Measurement span, ±g; a sample with |a_g| >= range_g is clipped.
    pub range_g: f64,
    /// Axis (`z`).
    pub axis: String,
    /// Mounting location (`seat_surface`, `floor`).
    pub location: String,
    /// Every key of this sensor as written in the source (key -> text),
    /// including unknown ones, so a writer can reproduce the metadata to the
    /// character and keep keys it does not know.
    pub raw: BTreeMap<String, String>,
}

impl Sensor {
    /// A sensor with the given constants, `axis = z`, no source texts.
    pub fn new(sensitivity_mv_per_g: f64, zero_g_v: f64, range_g: f64, location: &str) -> Self {
        Sensor {
            sensitivity_mv_per_g,
            zero_g_v,
            range_g,
            axis: "z".to_string(),
            location: location.to_string(),
            raw: BTreeMap::new(),
        }
    }
}

impl Sensor {
    /// Acceleration in g of a sample `sample_v` in volts.
    pub fn to_g(&self, sample_v: f64) -> f64 {
        (sample_v - self.zero_g_v) / (self.sensitivity_mv_per_g / 1000.0)
    }

    /// Acceleration in m/s² of a sample `sample_v` in volts (gravity included: a sensor
    /// at rest reads +9.81).
    pub fn to_mps2(&self, sample_v: f64) -> f64 {
        self.to_g(sample_v) * G_MPS2
    }

    /// Whether a sample `sample_v` in volts is clipped (|a_g| >= range_g).
    pub fn is_clipped(&self, sample_v: f64) -> bool {
        self.to_g(sample_v).abs() >= self.range_g
    }
}

/// Capture-wide metadata (the CSV header / the `crossride.capture` record).
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Metadata {
    /// `logger_start_utc` exactly as written (RFC 3339 text).
    pub logger_start_utc: String,
    /// Nominal sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Vehicle description, if given.
    pub vehicle: Option<String>,
    /// Driver mass, kg, if given.
    pub driver_mass_kg: Option<f64>,
    /// The car's curb weight, kg, if given (not in the format's list of
    /// keys, which keeps unknown keys: the calibration takes its mass scale
    /// from it, issue #23).
    #[serde(default)]
    pub curb_weight_kg: Option<f64>,
    /// Every other key, kept as written (unknown keys are kept, not refused).
    pub extra: BTreeMap<String, String>,
    /// Text of the known numeric keys as written (`sample_rate_hz`,
    /// `driver_mass_kg`, `curb_weight_kg`), so a writer can reproduce them to the character.
    pub raw: BTreeMap<String, String>,
}

/// One NMEA line as the logger recorded it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NmeaLine {
    /// Logger stamp, seconds since logging started (None for a plain log).
    pub t_s: Option<f64>,
    /// The stamp's text as written, for lossless conversion.
    pub t_text: Option<String>,
    /// The sentence as received, without line terminator.
    pub sentence: String,
    /// 1-based line number in its file, or message index in an MCAP file.
    pub line: usize,
}

/// What went wrong at one place of the input.
#[derive(Clone, Debug, PartialEq)]
pub enum DefectKind {
    /// Samples lost by the logger between `from_s` and `to_s` (logger time).
    Dropout {
        /// Last sample before the gap, s.
        from_s: f64,
        /// First sample after the gap, s.
        to_s: f64,
        /// Samples missing.
        missing: u64,
    },
    /// Samples at or beyond the sensor span.
    Clipped {
        /// Channel.
        channel: ChannelName,
        /// Number of clipped samples in this run.
        count: u64,
        /// Logger time of the first clipped sample of the run, s.
        t_s: f64,
    },
    /// A damaged or unusable NMEA line.
    BadSentence {
        /// Why it was dropped (a short reason key, e.g. `bad_checksum`).
        reason: String,
    },
    /// A gap between valid GPS fixes.
    GpsGap {
        /// Time of the last fix before the gap, s (logger or UTC seconds).
        from_s: f64,
        /// Time of the first fix after the gap, s.
        to_s: f64,
    },
}

/// A defect and where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Defect {
    /// File it was found in.
    pub file: String,
    /// Position: line number (CSV/NMEA) or byte offset (MCAP) as text,
    /// e.g. `line 812` or `byte 40213`.
    pub position: String,
    /// What it is.
    pub kind: DefectKind,
}

/// How the numbers of one column of a block were written, so that a writer
/// reproduces the text exactly (the values themselves are kept bit for bit
/// whatever the hint).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NumFormat {
    /// Shortest text that reads back to the same f64 (Rust's `{}`).
    #[default]
    Shortest,
    /// Fixed-point with this many decimals (`{:.N}`), as `3.00012`.
    Fixed(u8),
}

/// A contiguous run of samples on the logger clock.
///
/// Sample `i` is at `t0_s + (first_index + i) / rate` (rate from
/// [`Metadata::sample_rate_hz`]; `first_index` is 0 in every capture read
/// or recorded). Its stamp text is `t0_text` for `i = 0`, else that time
/// written with the decimals of `t0_text` (Shortest when `t0_text` is not
/// plain fixed-point).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Block {
    /// Logger time of the run's sample 0, s (the block's first sample when
    /// `first_index` is 0).
    pub t0_s: f64,
    /// Index in its run of the block's first sample: nonzero only in a
    /// stretch a pass extract kept ([`crate::survey::extract`]). The extract
    /// keeps the run's `t0_s` and this index rather than the stretch's own
    /// start time, so that a segment cut from it is bit for bit the one cut
    /// from the whole run ([`Capture::segment_each_mps2`]).
    pub first_index: usize,
    /// The first sample's stamp as written (CSV text or the JSON number), kept
    /// for lossless conversion; empty when unknown (writers then use 3 decimals).
    pub t0_text: String,
    /// Seat voltages.
    pub seat_v: Vec<f64>,
    /// Floor voltages.
    pub floor_v: Vec<f64>,
    /// How the seat voltages were written.
    pub seat_fmt: NumFormat,
    /// How the floor voltages were written.
    pub floor_fmt: NumFormat,
}

impl Block {
    /// A block of samples starting at `t0_s`, with no source texts (writers use
    /// 3 decimals for stamps and the shortest round-trip text for voltages).
    pub fn new(t0_s: f64, seat_v: Vec<f64>, floor_v: Vec<f64>) -> Self {
        Block {
            t0_s,
            seat_v,
            floor_v,
            ..Default::default()
        }
    }

    /// Number of samples (per channel; a capture of one accelerometer
    /// leaves the other channel's empty).
    pub fn len(&self) -> usize {
        self.seat_v.len().max(self.floor_v.len())
    }

    /// Whether the block holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One recording of the measurement set.
///
/// Samples are stored as consecutive [`Block`]s in time order; a gap between
/// blocks is a dropout (also listed in `defects`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Capture {
    /// Where it was read from (path as given), for messages.
    pub source: String,
    /// `mcap` or `csv`.
    pub format: String,
    /// Capture-wide metadata.
    pub meta: Metadata,
    /// Seat sensor constants.
    pub seat: Option<Sensor>,
    /// Floor sensor constants.
    pub floor: Option<Sensor>,
    /// Sample blocks, in time order.
    pub blocks: Vec<Block>,
    /// GPS lines in file order.
    pub nmea: Vec<NmeaLine>,
    /// What the logger recorded as wrong: dropouts, clipping, damaged
    /// sentences, GPS gaps.
    pub defects: Vec<Defect>,
    /// The damage ledger: every stretch of the file that did not become
    /// samples or sentences ([`super::damage`]).
    pub damage: Vec<DamageEntry>,
    /// Whether the file ended early.
    pub truncated: bool,
    /// Channels of an MCAP file that are not the capture's, kept as they
    /// are so that a conversion to MCAP copies them.
    pub foreign: Vec<ForeignChannel>,
    /// How a source in another format (a ROS 2 bag, a phone export, a
    /// GPS-only log) became this capture; `None` for the measurement set's
    /// own formats.
    pub origin: Option<super::foreign::to_capture::Origin>,
}

/// A channel of an MCAP file that is not one of the capture's, with its
/// schema and messages as written.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ForeignChannel {
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
    /// Schema name, encoding and data (None: schema id 0).
    pub schema: Option<(String, String, Vec<u8>)>,
    /// Messages: sequence, log time, publish time, payload.
    pub messages: Vec<ForeignMessage>,
}

/// One message of a [`ForeignChannel`].
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ForeignMessage {
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// Payload.
    pub data: Vec<u8>,
}

impl Capture {
    /// Total number of samples per channel.
    pub fn samples(&self) -> usize {
        self.blocks.iter().map(Block::len).sum()
    }
}
