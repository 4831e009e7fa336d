//! What the survey holds and lacks: the rejected passes by reason, the
//! places never driven, and every [`Missing`] item that makes a survey
//! partial (exit 3 in the CLI).

use super::record::{Missing, MissingKind, RejectedPass, Survey};
use crate::places::{CaptureSummary, Catalog, PassRecord, Severity};
use std::collections::BTreeMap;

/// Rejected passes and their count by reason.
pub fn rejected(passes: &[PassRecord]) -> (Vec<RejectedPass>, BTreeMap<String, usize>) {
    let mut by = BTreeMap::new();
    let list = passes
        .iter()
        .filter(|p| !p.status.is_ok())
        .map(|p| {
            let reason = p.reason.map_or("unknown", |r| r.as_str()).to_string();
            *by.entry(reason.clone()).or_insert(0) += 1;
            RejectedPass {
                capture: p.capture.clone(),
                place_id: p.place_id.clone(),
                t_start_s: p.t_start_s,
                speed_kmh: p.speed_kmh,
                reason,
            }
        })
        .collect();
    (list, by)
}

/// Catalogue places (crossings and bumps) with no pass at all.
pub fn never_driven(catalog: &Catalog, passes: &[PassRecord]) -> Vec<String> {
    catalog
        .places
        .iter()
        .filter(|pl| !passes.iter().any(|p| p.place_id == pl.id))
        .map(|pl| pl.id.clone())
        .collect()
}

/// What a capture's channels and rate left out (docs/passes.md, "One
/// accelerometer, low rates").
fn channel_whys(s: &crate::places::CaptureSummary) -> Vec<String> {
    use crate::capture::ChannelName;
    use crate::places::SeatSource;
    let mut out = Vec::new();
    match s.seat_source {
        SeatSource::FloorModel => out.push(
            "no seat accelerometer: every seat figure is the paper's seat driven by the measured floor (flagged seat_from_floor_model), and the calibration holds the seat's stiffness and damping".into(),
        ),
        SeatSource::None if s.alignment_channel.is_some() => {
            out.push("no seat accelerometer and no seat model: no seat figure".into())
        }
        _ => {}
    }
    if s.alignment_channel == Some(ChannelName::Seat) {
        out.push(
            "no floor accelerometer: windows aligned on the seat (fewer strong), no floor a_w, and the calibration skips the passes".into(),
        );
    }
    if let Some(hz) = s.bandwidth_limited_hz {
        out.push(format!(
            "sampled below Wk's band: weighted up to {hz} Hz only (flagged bandwidth_limited)"
        ));
    }
    out
}

/// Everything the survey lacks, and why: an unreadable or damaged capture,
/// a place never driven, a severity without a fitted k, no calibration, a
/// crossing without a model, a diagnosis that failed. The survey is
/// complete when this is empty.
pub fn missing(r: &Survey) -> Vec<Missing> {
    let m = |what: MissingKind, which: &str, why: String| Missing {
        what,
        which: which.into(),
        why,
    };
    let mut out = Vec::new();
    for c in &r.captures {
        if let Some(e) = &c.error {
            let why = if c.read {
                format!("no pass could be searched: {e}")
            } else {
                format!("could not be read: {e}")
            };
            out.push(m(MissingKind::Capture, &c.path, why));
        }
        // Damage that cost nothing (a summary replaced by a scan) is in the
        // ledger but leaves the survey complete.
        if let Some(s) = c
            .summary
            .as_ref()
            .filter(|s| s.damage.iter().any(|e| e.costs()))
        {
            out.push(m(MissingKind::Damage, &c.path, damage_why(s)));
        }
        if let Some(s) = &c.summary {
            for why in channel_whys(s) {
                out.push(m(MissingKind::Channel, &c.path, why));
            }
        }
    }
    for id in &r.never_driven {
        let closest = r
            .unreached
            .iter()
            .find(|u| &u.place_id == id)
            .and_then(|u| Some((u.closest_m?, u.capture.as_deref()?)));
        let why = match closest {
            Some((d, c)) => format!(
                "no pass in any capture: the place was never driven (or its GPS track missed it); the closest the drive came is {d:.0} m ({c})"
            ),
            None => "no pass in any capture: the place was never driven (or its GPS track missed it)".into(),
        };
        out.push(m(MissingKind::Place, id, why));
    }
    if let (Some(_), Some(e)) = (&r.calibration.result, &r.calibration.error) {
        out.push(m(MissingKind::Calibration, "k refit", e.clone()));
    }
    match &r.calibration.result {
        Some(cal) => {
            for s in Severity::ALL {
                if !cal.roughness.contains_key(&s) {
                    out.push(m(
                        MissingKind::Severity,
                        s.as_str(),
                        format!("no usable pass over a crossing rated {s}: its k is not fitted"),
                    ));
                }
            }
        }
        None => out.push(m(
            MissingKind::Calibration,
            "vehicle and k",
            r.calibration
                .error
                .clone()
                .unwrap_or_else(|| "not fitted".into()),
        )),
    }
    for c in r.crossings.iter().filter(|c| c.model.is_empty()) {
        out.push(m(MissingKind::Model, &c.id, c.notes.join("; ")));
    }
    if r.diagnosis.failure {
        let why = r.diagnosis.reason.clone().unwrap_or_default();
        out.push(m(MissingKind::Diagnosis, "diagnosis", why));
    }
    out
}

/// Why a damaged capture makes the survey partial: its ledger's totals,
/// the passes it touches, and its first entries.
fn damage_why(s: &CaptureSummary) -> String {
    let mut why = format!(
        "input damaged: {}; {} passes flagged damaged_input",
        s.damage_phrase(),
        s.passes_damaged_input
    );
    const SHOWN: usize = 3;
    for e in s.damage.iter().filter(|e| e.costs()).take(SHOWN) {
        why += &format!("; {}", e.human());
    }
    let n = s.damage.iter().filter(|e| e.costs()).count();
    if n > SHOWN {
        why += &format!(
            "; and {} more (report.json captures[].summary.damage)",
            n - SHOWN
        );
    }
    why
}
