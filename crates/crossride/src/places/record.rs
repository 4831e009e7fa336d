//! The closed sets of a pass record ([`super::PassRecord`]): status, place
//! type, speed source, flags and reject reasons, as enums that serialise to the names the
//! JSON and CSV outputs have always used (`docs/passes.md`).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Implement `as_str`, `Display` (the name) and comparison with the name as
/// text (`status == "ok"`) for a unit enum whose serde names are snake_case.
macro_rules! named {
    ($t:ty { $($v:ident => $s:literal),+ $(,)? }) => {
        impl $t {
            /// Every value, in declaration order.
            pub const ALL: &'static [$t] = &[$(<$t>::$v),+];

            /// The name as written in the JSON and CSV outputs.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $(<$t>::$v => $s),+
                }
            }

            /// The value of a name, if it is one.
            pub fn from_name(s: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| v.as_str() == s)
            }
        }

        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl PartialEq<str> for $t {
            fn eq(&self, other: &str) -> bool {
                self.as_str() == other
            }
        }

        impl PartialEq<&str> for $t {
            fn eq(&self, other: &&str) -> bool {
                self.as_str() == *other
            }
        }
    };
}

// The survey's own closed sets (survey::record) use it too.
pub(crate) use named;

/// Why a pass was not measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// The car turned back inside the window.
    UTurnInWindow,
    /// The car stood still inside the window.
    StoppedInWindow,
    /// The window runs past the GPS track's ends.
    WindowOutsideGpsTrack,
    /// The window runs past the accelerometer record's ends.
    WindowOutsideRecord,
    /// Samples are missing inside the window.
    DropoutInWindow,
    /// A GPS gap at the window and no rail hit to place it.
    GpsGapAndNoAlignment,
    /// Too few samples in the window to weight.
    WindowTooShort,
    /// The capture's sample rate is not finite, not positive, or too low
    /// for the Wk weighting.
    BadSampleRate,
    /// A comfort figure came out NaN or infinite.
    MetricNotFinite,
    /// The capture has no seat accelerometer (one device on the floor):
    /// the seat's a_wz cannot be measured.
    NoSeatChannel,
}

named!(RejectReason {
    UTurnInWindow => "u_turn_in_window",
    StoppedInWindow => "stopped_in_window",
    WindowOutsideGpsTrack => "window_outside_gps_track",
    WindowOutsideRecord => "window_outside_record",
    DropoutInWindow => "dropout_in_window",
    GpsGapAndNoAlignment => "gps_gap_and_no_alignment",
    WindowTooShort => "window_too_short",
    BadSampleRate => "bad_sample_rate",
    MetricNotFinite => "metric_not_finite",
    NoSeatChannel => "no_seat_channel",
});

/// Whether a pass was measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassStatus {
    /// Measured: the comfort figures are set.
    Ok,
    /// Not measured; `reason` says why.
    Rejected,
}

named!(PassStatus { Ok => "ok", Rejected => "rejected" });

impl PassStatus {
    /// `true` for [`PassStatus::Ok`].
    pub const fn is_ok(self) -> bool {
        matches!(self, PassStatus::Ok)
    }
}

/// The type of a catalogue place, without its geometry (that is
/// [`super::PlaceKind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaceType {
    /// A railroad crossing.
    Crossing,
    /// A speed bump.
    Bump,
}

named!(PlaceType { Crossing => "crossing", Bump => "bump" });

/// Where a pass's speed comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedSource {
    /// The rails' spacing in the aligned floor signal (crossings).
    Rails,
    /// The bump's edge spacing.
    Bump,
    /// The mean GPS speed over the window.
    Gps,
    /// Read back from a passes file ([`crate::calibrate::calibration::passes_from_json`]
    /// does not read the source); never written by the passes stage.
    File,
}

named!(SpeedSource { Rails => "rails", Bump => "bump", Gps => "gps", File => "file" });

/// A remark on a pass (see `docs/passes.md` for each).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassFlag {
    /// A sample of the window is at the sensor's range limit.
    Clipped,
    /// The GPS track has a gap over the window.
    GpsGap,
    /// The record is split inside the window (samples lost).
    Dropout,
    /// The GPS speed varied over the window more than the detection allows.
    UnsteadySpeed,
    /// The window did not align on the floor signal: placed by the latency
    /// model or the GPS alone.
    WeakAlignment,
    /// The speed's 3σ uncertainty exceeds 1 %.
    SpeedUncertain,
    /// The a_wz's 3σ uncertainty from the window ends exceeds 1 %.
    AwzUncertain,
    /// The window overlaps an entry of the capture's damage ledger.
    DamagedInput,
    /// The capture has no seat accelerometer: the seat figures are the
    /// seat model's response to the measured floor, not a measurement.
    SeatFromFloorModel,
    /// The capture's Nyquist frequency is below Wk's band limit: the
    /// weighting was applied up to it only (the summary's
    /// `bandwidth_limited_hz`).
    BandwidthLimited,
}

named!(PassFlag {
    Clipped => "clipped",
    GpsGap => "gps_gap",
    Dropout => "dropout",
    UnsteadySpeed => "unsteady_speed",
    WeakAlignment => "weak_alignment",
    SpeedUncertain => "speed_uncertain",
    AwzUncertain => "awz_uncertain",
    DamagedInput => "damaged_input",
    SeatFromFloorModel => "seat_from_floor_model",
    BandwidthLimited => "bandwidth_limited",
});

/// Where a capture's seat figures come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SeatSource {
    /// The seat accelerometer.
    Measured,
    /// The seat model driven by the measured floor (no seat channel).
    FloorModel,
    /// Neither: no seat channel and no seat model given.
    None,
}

named!(SeatSource { Measured => "measured", FloorModel => "floor_model", None => "none" });

/// The flags' names joined by `sep` (`clipped;dropout`), as the CSV and
/// the text listing write them.
pub fn join_flags(flags: &[PassFlag], sep: &str) -> String {
    flags
        .iter()
        .map(|f| f.as_str())
        .collect::<Vec<_>>()
        .join(sep)
}

/// The name, quoted, as a list of names was always printed (`["clipped"]`)
/// in the messages that list a pass's flags.
impl fmt::Debug for PassFlag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_serde_names() {
        fn check<T: Serialize + for<'de> Deserialize<'de> + PartialEq + fmt::Debug + Copy>(
            all: &[T],
            name: fn(T) -> &'static str,
        ) {
            for &v in all {
                let json = serde_json::to_string(&v).unwrap();
                assert_eq!(json, format!("\"{}\"", name(v)));
                assert_eq!(serde_json::from_str::<T>(&json).unwrap(), v);
            }
        }
        check(PassStatus::ALL, PassStatus::as_str);
        check(PlaceType::ALL, PlaceType::as_str);
        check(SpeedSource::ALL, SpeedSource::as_str);
        check(PassFlag::ALL, PassFlag::as_str);
        check(SeatSource::ALL, SeatSource::as_str);
        assert_eq!(
            format!("{:?}", [PassFlag::GpsGap, PassFlag::Clipped]),
            r#"["gps_gap", "clipped"]"#
        );
        assert_eq!(
            PassFlag::from_name("damaged_input"),
            Some(PassFlag::DamagedInput)
        );
        assert_eq!(PassStatus::from_name("maybe"), None);
        assert!(PassStatus::Ok == "ok" && PlaceType::Bump != "crossing");
    }
}
