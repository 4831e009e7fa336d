//! What every cause is judged on: its name ([`CauseName`]), its grid of
//! model extensions ([`Column`], one equal to the base model) and the score
//! of every column on every event ([`CauseTable`]). The causes build tables;
//! the selection fits and judges them, the same way for every cause.

use super::events::Score;
use crate::vehicle::extended::Extension;
use serde::{Deserialize, Serialize};

/// The name of a candidate cause, as `diagnose --json` writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CauseName {
    /// A rear axle: the wheelbase and the rear share of the load.
    Wheelbase,
    /// The tyre's contact length bridging the grooves.
    TireEnvelope,
    /// GPS latency misplacing the window.
    GpsLatency,
    /// A damper harder in rebound than in compression.
    DamperAsymmetry,
    /// The wheel leaving the road.
    WheelLiftoff,
    /// A crossing panel above or below the road.
    LevelStep,
}

impl CauseName {
    /// Every cause, in the order they are tried.
    pub const ALL: [CauseName; 6] = [
        CauseName::Wheelbase,
        CauseName::TireEnvelope,
        CauseName::GpsLatency,
        CauseName::DamperAsymmetry,
        CauseName::WheelLiftoff,
        CauseName::LevelStep,
    ];

    /// The name (`gps_latency`).
    pub const fn as_str(self) -> &'static str {
        match self {
            CauseName::Wheelbase => "wheelbase",
            CauseName::TireEnvelope => "tire_envelope",
            CauseName::GpsLatency => "gps_latency",
            CauseName::DamperAsymmetry => "damper_asymmetry",
            CauseName::WheelLiftoff => "wheel_liftoff",
            CauseName::LevelStep => "level_step",
        }
    }
}

impl std::fmt::Display for CauseName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

impl PartialEq<&str> for CauseName {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// One extension on a cause's grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// The reported parameter's value.
    pub value: f64,
    /// The model it means.
    pub extension: Extension,
}

/// A cause's columns scored on every event.
#[derive(Clone, Debug)]
pub struct CauseTable {
    /// Cause name.
    pub cause: CauseName,
    /// Name of the reported parameter, with unit.
    pub param_name: &'static str,
    /// The grid.
    pub columns: Vec<Column>,
    /// The column equal to the base model.
    pub neutral: usize,
    /// Per event: the score of every column (None: not applicable).
    pub scores: Vec<Option<Vec<Score>>>,
}
