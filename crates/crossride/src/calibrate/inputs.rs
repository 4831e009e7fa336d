//! The calibration's inputs: the usable passes of the captures, cut into
//! the record segments the vehicle and roughness fits take ([`collect_inputs`]),
//! and passes read back from a `passes --json` file ([`passes_from_json`]).

use super::error::CalibrateError;
use super::roughness::{CrossingPass, Segment};
use super::vehicle_fit::{BumpPass, SEGMENT_POST_S, SEGMENT_PRE_S};
use crate::capture::Capture;
use crate::comfort::SeatModel;
use crate::places::{
    CaptureSummary, Catalog, Direction, LatencyModel, PassFlag, PassRecord, PassStatus, PlaceKind,
    PlaceType, RejectReason, Severity, SpeedSource,
};
use crate::road::geometry::{Bump, Crossing};
use serde::Deserialize;

/// Seconds of record filtered before a crossing window (Wk settling).
pub const STAT_PRE_S: f64 = 5.0;
/// Seconds of record kept after a crossing window: the panel fit sees the
/// response to the exit step decay.
pub const STAT_POST_S: f64 = 0.5;

/// A capture and the passes found in it.
#[derive(Clone, Copy, Debug)]
pub struct CaptureData<'a> {
    /// The capture.
    pub capture: &'a Capture,
    /// Its passes (from [`crate::places::analyze`]).
    pub passes: &'a [PassRecord],
    /// Its GPS latency model, when the passes were found here (not read
    /// from a file).
    pub latency: Option<&'a LatencyModel>,
}

impl<'a> CaptureData<'a> {
    /// One entry per (capture, its passes) pair, borrowed: passes read
    /// from a file, without their capture's latency model.
    pub fn pairs(caps: &'a [(Capture, Vec<PassRecord>)]) -> Vec<CaptureData<'a>> {
        caps.iter()
            .map(|(c, p)| CaptureData {
                capture: c,
                passes: p,
                latency: None,
            })
            .collect()
    }

    /// One entry per analysed capture (as [`crate::places::analyze`]
    /// returns it), borrowed.
    pub fn analysed(
        caps: &'a [(Capture, Vec<PassRecord>, CaptureSummary)],
    ) -> Vec<CaptureData<'a>> {
        caps.iter()
            .map(|(c, p, s)| CaptureData {
                capture: c,
                passes: p,
                latency: s.latency_fit.as_ref(),
            })
            .collect()
    }
}

fn usable(p: &PassRecord) -> Option<(f64, f64)> {
    if !p.status.is_ok() {
        return None;
    }
    Some((p.t_start_s?, p.speed_kmh? / 3.6)).filter(|(_, v)| *v > 0.5)
}

/// The measured passes, turned into the fitters' inputs.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    /// Bump passes with their record segments.
    pub bumps: Vec<BumpPass>,
    /// Crossing passes with their severity rating.
    pub crossings: Vec<(CrossingPass, Option<Severity>)>,
    /// The record of each crossing pass, in the order of `crossings`.
    pub segments: Vec<Segment>,
    /// Driver mass of the captures, kg (the first that gives one).
    pub driver_mass_kg: Option<f64>,
    /// The car's curb weight from the captures, kg (the first that gives
    /// one).
    pub curb_weight_kg: Option<f64>,
    /// Passes not used, with the reason.
    pub skipped: Vec<String>,
    /// Whether some pass's seat is the seat model driven by the measured
    /// floor (a capture without a seat channel): the seat's parameters
    /// cannot then be fitted.
    pub seat_from_floor: bool,
}

impl Inputs {
    /// The ids of the crossings with passes, sorted, each once.
    pub fn crossing_ids(&self) -> Vec<&str> {
        let mut ids: Vec<&str> = self
            .crossings
            .iter()
            .map(|c| c.0.place_id.as_str())
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }
}

/// Collect the usable passes of `data` against `catalog`. A capture
/// without a seat channel gets its seat from `seat` driven by its floor
/// ([`Inputs::seat_from_floor`]); without `seat`, or without a floor
/// channel, its passes are skipped with the reason.
pub fn collect_inputs(data: &[CaptureData], catalog: &Catalog, seat: Option<&SeatModel>) -> Inputs {
    let mut inp = Inputs::default();
    for d in data {
        let fs = d.capture.rate_hz();
        // seat and floor over a span, or why not
        let segment = |a: f64, b: f64| -> Result<(f64, Vec<f64>, Vec<f64>), &'static str> {
            match d.capture.segment_each_mps2(a, b) {
                None => Err("record does not cover it"),
                Some((ts, Some(s), Some(f))) => Ok((ts, s, f)),
                Some((_, _, None)) => {
                    Err("no floor channel: the vehicle and panel fits need the floor's response")
                }
                Some((ts, None, Some(f))) => match seat.map(|m| m.seat_from_floor(&f, fs)) {
                    Some(Ok(s)) => Ok((ts, s, f)),
                    _ => Err("no seat channel and no seat model to estimate it"),
                },
            }
        };
        let estimated = d.capture.seat.is_none();
        inp.driver_mass_kg = inp.driver_mass_kg.or(d.capture.meta.driver_mass_kg);
        inp.curb_weight_kg = inp.curb_weight_kg.or(d.capture.meta.curb_weight_kg);
        for p in d.passes {
            let label = format!("{} {} t={:?}", d.capture.source, p.place_id, p.t_start_s);
            let Some((t0, v)) = usable(p) else {
                inp.skipped.push(format!(
                    "{label}: status {} ({:?}), flags {:?}",
                    p.status, p.reason, p.flags
                ));
                continue;
            };
            let Some(place) = catalog.places.iter().find(|x| x.id == p.place_id) else {
                inp.skipped.push(format!("{label}: not in the catalogue"));
                continue;
            };
            match &place.kind {
                PlaceKind::Bump(b) => {
                    let bump = Bump::from(b);
                    let t_b = t0 + bump.window_m() / v + SEGMENT_POST_S;
                    match segment(t0 - SEGMENT_PRE_S, t_b) {
                        Ok((ts, seat, floor)) => {
                            inp.bumps.push(BumpPass {
                                label: format!("{} t={t0:.3}", p.place_id),
                                bump,
                                speed_mps: v,
                                t_start_s: t0,
                                t0_s: ts,
                                fs_hz: fs,
                                seat_mps2: seat,
                                floor_mps2: floor,
                                lane: format!("{} {:?}", p.place_id, p.direction),
                            });
                            inp.seat_from_floor |= estimated;
                        }
                        Err(why) => inp.skipped.push(format!("{label}: {why}")),
                    }
                }
                PlaceKind::Crossing(c) => {
                    let t1 = p.t_end_s.unwrap_or(f64::NAN);
                    // a capture that ends just after the window still gives it
                    let seg = segment(t0 - STAT_PRE_S, t1 + STAT_POST_S)
                        .or_else(|_| segment(t0 - STAT_PRE_S, t1 + 0.01));
                    match (seg, t1.is_finite()) {
                        (Ok((ts, seat, floor)), true) => {
                            inp.crossings.push((
                                CrossingPass {
                                    place_id: p.place_id.clone(),
                                    crossing: Crossing::from(c),
                                    speed_mps: v,
                                    direction: p.direction,
                                    awz_mps2: p.awz_seat_mps2.unwrap_or(f64::NAN),
                                    stat_mps2: f64::NAN,
                                },
                                c.severity,
                            ));
                            inp.segments.push(Segment {
                                ts_s: ts,
                                window_s: (t0, t1),
                                seat_mps2: seat,
                                floor_mps2: floor,
                                fs_hz: fs,
                            });
                            inp.seat_from_floor |= estimated;
                        }
                        (Err(why), _) => inp.skipped.push(format!("{label}: {why}")),
                        (Ok(_), false) => inp
                            .skipped
                            .push(format!("{label}: record does not cover it")),
                    }
                }
            }
        }
    }
    inp
}

/// One pass as [`passes_from_json`] reads it: the fields the calibration
/// uses, by their names in `crossride passes --json`; every other field is
/// ignored.
#[derive(Deserialize)]
struct PassIn {
    #[serde(default)]
    capture: String,
    place_id: String,
    #[serde(default)]
    kind: Option<PlaceType>,
    #[serde(default)]
    direction: Option<Direction>,
    #[serde(default)]
    t_start_s: Option<f64>,
    #[serde(default)]
    t_end_s: Option<f64>,
    #[serde(default)]
    speed_kmh: Option<f64>,
    #[serde(default)]
    awz_seat: Option<f64>,
    #[serde(default)]
    status: Option<PassStatus>,
    #[serde(default)]
    reason: Option<RejectReason>,
    #[serde(default)]
    flags: Vec<PassFlag>,
    #[serde(default)]
    speed_sd_pct: Option<f64>,
    #[serde(default)]
    awz_sd_pct: Option<f64>,
}

impl From<PassIn> for PassRecord {
    fn from(p: PassIn) -> Self {
        PassRecord {
            capture: p.capture,
            place_id: p.place_id,
            kind: p.kind.unwrap_or(PlaceType::Crossing),
            direction: p.direction.unwrap_or(Direction::Forward),
            t_start_s: p.t_start_s,
            t_end_s: p.t_end_s,
            speed_kmh: p.speed_kmh,
            speed_source: SpeedSource::File,
            speed_gps_kmh: None,
            speed_align_kmh: None,
            awz_seat_mps2: p.awz_seat,
            aw_floor_mps2: None,
            vdv_seat_m_s175: None,
            mtvv_seat_mps2: None,
            crest_seat: None,
            comfort: None,
            status: p.status.unwrap_or(PassStatus::Rejected),
            reason: p.reason,
            flags: p.flags,
            alignment_shift_m: None,
            alignment_rho: None,
            t_start_gps_s: None,
            speed_sd_pct: p.speed_sd_pct,
            awz_sd_pct: p.awz_sd_pct,
        }
    }
}

/// Passes read back from a passes JSON (`crossride passes --json`: an object
/// with a `passes` array, or the array itself). Only the fields the
/// calibration uses are read: `capture` (default empty), `place_id`
/// (required), `kind` (default `crossing`), `direction` (default
/// `forward`), `t_start_s`, `t_end_s`, `speed_kmh`, `awz_seat`, `status`
/// (default `rejected`), `reason`, `flags`, `speed_sd_pct`, `awz_sd_pct`;
/// a value outside its closed set (an unknown status, reason or flag) is an error.
/// The speed source of a pass read back is `file`.
///
/// # Errors
/// [`CalibrateError::File`] naming the file and the pass index.
pub fn passes_from_json(text: &str, file: &str) -> Result<Vec<PassRecord>, CalibrateError> {
    let err = |message: String| CalibrateError::File {
        path: file.into(),
        message,
    };
    let v: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| err(format!("line {} column {}: {e}", e.line(), e.column())))?;
    let arr = v
        .get("passes")
        .unwrap_or(&v)
        .as_array()
        .ok_or_else(|| err("no `passes` array".into()))?;
    arr.iter()
        .enumerate()
        .map(|(i, p)| {
            PassIn::deserialize(p)
                .map(PassRecord::from)
                .map_err(|e| err(format!("pass {i}: {e}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::places::{analyze, PassConfig};

    fn fieldday_4min() -> (Capture, Catalog) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let cap = crate::capture::read(dir.join("fieldday-4min").to_str().unwrap()).unwrap();
        let cat =
            Catalog::read(dir.join("fieldday-4min.catalog.geojson").to_str().unwrap()).unwrap();
        (cap, cat)
    }

    #[test]
    fn every_pass_is_an_input_or_skipped_with_its_reason() {
        let (cap, cat) = fieldday_4min();
        let (passes, _) = analyze(&cap, &cat, &PassConfig::default());
        let inp = collect_inputs(
            &[CaptureData {
                capture: &cap,
                passes: &passes,
                latency: None,
            }],
            &cat,
            None,
        );
        assert!(!inp.bumps.is_empty() && !inp.crossings.is_empty());
        assert_eq!(
            inp.bumps.len() + inp.crossings.len() + inp.skipped.len(),
            passes.len()
        );
        assert_eq!(inp.crossings.len(), inp.segments.len());
        let ok = passes.iter().filter(|p| p.status.is_ok()).count();
        assert!(inp.bumps.len() + inp.crossings.len() <= ok);
        for s in &inp.skipped {
            assert!(
                s.contains("status") || s.contains("record does not cover it"),
                "{s}"
            );
        }
        // A crossing's segment starts STAT_PRE_S before its window (or at
        // the record's start) and covers the window.
        for ((c, _), seg) in inp.crossings.iter().zip(&inp.segments) {
            let t0 = seg.ts_s;
            let end = t0 + seg.seat_mps2.len() as f64 / seg.fs_hz;
            assert!(
                t0 <= seg.window_s.0 - STAT_PRE_S + 1e-9 || t0 <= 1e-9,
                "{}",
                c.place_id
            );
            assert!(end >= seg.window_s.1, "{}", c.place_id);
            assert!(
                c.stat_mps2.is_nan(),
                "the statistic is the roughness stage's"
            );
        }
    }

    #[test]
    fn passes_read_back_from_json_in_both_forms() {
        let obj = r#"{"passes":[{"place_id":"C1","status":"ok","t_start_s":1.5,"speed_kmh":30}]}"#;
        let p = passes_from_json(obj, "p.json").unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].kind, PlaceType::Crossing);
        assert_eq!(p[0].speed_source, SpeedSource::File);
        assert_eq!(p[0].t_start_s, Some(1.5));
        let arr = r#"[{"place_id":"B1","kind":"bump"}]"#;
        let p = passes_from_json(arr, "p.json").unwrap();
        assert_eq!(p[0].status, PassStatus::Rejected, "no status: not usable");
        let bad = r#"[{"place_id":"C1"},{"place_id":"C2","reason":"no_such_reason"}]"#;
        let e = passes_from_json(bad, "p.json").unwrap_err().to_string();
        assert!(e.contains("p.json") && e.contains("pass 1"), "{e}");
        let e = passes_from_json(r#"{"x":1}"#, "q.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("q.json") && e.contains("no `passes` array"),
            "{e}"
        );
        let e = passes_from_json("[{", "r.json").unwrap_err().to_string();
        assert!(e.contains("r.json") && e.contains("line 1"), "{e}");
    }
}
