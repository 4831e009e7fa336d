//! [`Info`]: the summary `crossride info` prints (duration, samples, rate,
//! per-channel static level and clipping, dropouts, GPS sentences and fixes,
//! truncation, warnings), as a serializable struct built by [`info`].
use super::damage::{totals, DamageCause, DamageEntry, DamageTotals};
use super::model::{Capture, ChannelName, DefectKind};
use serde::Serialize;
use std::collections::BTreeMap;

/// Summary of one accelerometer channel.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ChannelInfo {
    /// `seat` or `floor`.
    pub name: String,
    /// Median of the series, m/s² (about +9.81 for a sensor pointing up).
    pub static_level_mps2: Option<f64>,
    /// Clipped samples.
    pub clipped: u64,
    /// Sensitivity used, mV/g.
    pub sensitivity_mv_per_g: Option<f64>,
    /// Zero-g output used, V.
    pub zero_g_v: Option<f64>,
}

/// GPS part of the summary.
#[derive(Clone, Debug, Serialize, PartialEq, Default)]
pub struct GpsInfo {
    /// Lines (sentences) recorded.
    pub sentences: usize,
    /// Sentences whose checksum verified, by kind (`RMC`, `GGA`, ...).
    pub by_kind: BTreeMap<String, usize>,
    /// Lines whose checksum is missing or does not match (truncated lines
    /// not included).
    pub bad_checksum: usize,
    /// Lines cut short: no `*` before the end, or fewer than two checksum
    /// digits after it.
    pub truncated: usize,
    /// Sentences dropped by the NMEA layer, by reason.
    pub dropped: BTreeMap<String, usize>,
    /// Fixes (one per epoch).
    pub fixes: usize,
    /// Valid fixes.
    pub valid_fixes: usize,
    /// UTC of the first valid fix (RFC 3339).
    pub first_utc: Option<String>,
    /// UTC of the last valid fix (RFC 3339).
    pub last_utc: Option<String>,
    /// Gaps between valid fixes (missing epochs): `[last before, first after]`.
    pub gaps: Vec<[String; 2]>,
    /// Distance driven along the valid fixes (haversine), m.
    pub distance_m: f64,
}

/// The `info` summary of a capture.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Info {
    /// Where it was read from.
    pub source: String,
    /// `mcap` or `csv`.
    pub format: String,
    /// Time the samples span, s.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples per channel.
    pub samples: usize,
    /// Number of dropouts.
    pub dropouts: usize,
    /// Samples lost in dropouts.
    pub dropped_samples: u64,
    /// Clipped samples, both channels.
    pub clipped: u64,
    /// Whether the file ended early.
    pub truncated: bool,
    /// Logger time of the last sample that survived a truncation, s.
    pub truncated_after_s: Option<f64>,
    /// `logger_start_utc` of the metadata.
    pub logger_start_utc: String,
    /// Per channel.
    pub channels: Vec<ChannelInfo>,
    /// GPS.
    pub gps: GpsInfo,
    /// The damage ledger: every stretch of the file that did not become
    /// samples or sentences, with its cost.
    pub damage: Vec<DamageEntry>,
    /// The ledger added up.
    pub damage_totals: DamageTotals,
    /// Channels of other topics, kept by a conversion to MCAP.
    pub foreign_topics: Vec<ForeignTopic>,
    /// How a source in another format became this capture (its format,
    /// the vertical found, the sample clock, the bandwidth it limits).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<super::foreign::to_capture::Origin>,
    /// Everything a user should know about (corrupt chunks, missing GPS...).
    pub warnings: Vec<String>,
}

/// A topic of an MCAP file that is not the capture's.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ForeignTopic {
    /// Topic.
    pub topic: String,
    /// Schema name, if any.
    pub schema: Option<String>,
    /// Messages.
    pub messages: usize,
}

/// Whether an NMEA sentence's checksum is present and right.
pub fn checksum_ok(sentence: &str) -> bool {
    let s = sentence.trim_end();
    let Some(body) = s.strip_prefix('$').or_else(|| s.strip_prefix('!')) else {
        return false;
    };
    let Some((data, sum)) = body.rsplit_once('*') else {
        return false;
    };
    let want = data.bytes().fold(0u8, |a, b| a ^ b);
    u8::from_str_radix(sum, 16).ok() == Some(want) && sum.len() == 2
}

/// Whether an NMEA line was cut short (the NMEA layer's `truncated`): a
/// standard sentence with no `*`, or fewer than two characters after it.
/// A proprietary (`$P...`) sentence without a checksum is not cut.
pub fn is_truncated(sentence: &str) -> bool {
    let s = sentence.trim_end();
    let Some(body) = s.strip_prefix('$').or_else(|| s.strip_prefix('!')) else {
        return false;
    };
    match body.rsplit_once('*') {
        None => !body.starts_with('P'),
        Some((_, sum)) => sum.len() < 2,
    }
}

/// Great-circle distance between two points, m (haversine, mean Earth
/// radius 6371008.8 m).
pub fn haversine_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    const R_M: f64 = 6_371_008.8;
    let (p1, p2) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let dp = p2 - p1;
    let dl = (lon2_deg - lon1_deg).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * R_M * a.sqrt().min(1.0).asin()
}

fn rfc3339(t: &chrono::DateTime<chrono::Utc>) -> String {
    t.to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}

fn gps_info(cap: &Capture) -> GpsInfo {
    let report = cap.gps_report();
    let valid: Vec<_> = report.fixes.iter().filter(|f| f.valid).collect();
    let distance_m = valid
        .windows(2)
        .map(|w| haversine_m(w[0].lat_deg, w[0].lon_deg, w[1].lat_deg, w[1].lon_deg))
        .sum();
    GpsInfo {
        sentences: cap.nmea.len(),
        by_kind: report.sentences_by_kind.clone(),
        bad_checksum: cap
            .nmea
            .iter()
            .filter(|l| !checksum_ok(&l.sentence) && !is_truncated(&l.sentence))
            .count(),
        truncated: cap
            .nmea
            .iter()
            .filter(|l| is_truncated(&l.sentence))
            .count(),
        dropped: report
            .dropped_by_reason()
            .into_iter()
            .map(|(r, n)| (r.as_str().to_string(), n))
            .collect(),
        fixes: report.fixes.len(),
        valid_fixes: valid.len(),
        first_utc: valid.first().map(|f| rfc3339(&f.utc)),
        last_utc: valid.last().map(|f| rfc3339(&f.utc)),
        gaps: report
            .gaps
            .iter()
            .map(|g| [rfc3339(&g.after_utc), rfc3339(&g.before_utc)])
            .collect(),
        distance_m,
    }
}

/// The damage ledger as lines for people: each entry with its cause, where
/// it is, when, and what it cost.
pub fn damage_warnings(cap: &Capture) -> Vec<String> {
    cap.damage.iter().map(DamageEntry::human).collect()
}

/// Why a capture has no GPS sentences: for a CSV pair whose
/// `NAME.gps.nmea` is not on disk (the reader takes that as no GPS), name
/// the missing file.
fn no_gps_warning(cap: &Capture) -> String {
    let nmea = format!("{}.gps.nmea", cap.source);
    if cap.format == "csv" && !std::path::Path::new(&nmea).exists() {
        format!("no GPS sentences: {nmea} not found")
    } else {
        "no GPS sentences".into()
    }
}

/// Summarise a capture.
pub fn info(cap: &Capture) -> Info {
    let mut warnings = damage_warnings(cap);
    let (mut dropouts, mut dropped_samples) = (0, 0);
    let truncated_after_s = cap
        .damage
        .iter()
        .find(|e| e.cause == DamageCause::Truncated)
        .and_then(|_| {
            cap.blocks
                .last()
                .map(|b| b.t0_s + (b.len() as f64 - 1.0) / cap.rate_hz())
        });
    for d in &cap.defects {
        if let DefectKind::Dropout { missing, .. } = &d.kind {
            dropouts += 1;
            dropped_samples += missing;
        }
    }
    let channels: Vec<ChannelInfo> = [ChannelName::Seat, ChannelName::Floor]
        .into_iter()
        .map(|ch| ChannelInfo {
            name: ch.as_str().into(),
            static_level_mps2: cap.static_level_mps2(ch),
            clipped: cap.clipped_count(ch),
            sensitivity_mv_per_g: cap.sensor(ch).map(|s| s.sensitivity_mv_per_g),
            zero_g_v: cap.sensor(ch).map(|s| s.zero_g_v),
        })
        .collect();
    match &cap.origin {
        // a GPS-only source: one line, not one per channel
        Some(o) if o.timing.is_none() => warnings.push(format!(
            "a GPS-only source ({}): no accelerometer; pair it with a capture by --gps",
            o.format
        )),
        _ => {
            for c in &channels {
                match (&cap.origin, c.sensitivity_mv_per_g) {
                    (Some(o), None) => warnings.push(format!(
                        "one accelerometer, taken as the {}: no {} channel (what needs it is not computed)",
                        o.channel, c.name
                    )),
                    (_, None) => {
                        warnings.push(format!("no {} sensor constants in the metadata", c.name))
                    }
                    _ => {}
                }
            }
        }
    }
    if let Some(hz) = cap.origin.as_ref().and_then(|o| o.bandwidth_limited_hz) {
        warnings.push(format!(
            "bandwidth_limited_hz {hz}: the Nyquist frequency is below Wk's 100 Hz band limit, so an a_w from this capture misses the band above {hz} Hz"
        ));
    }
    if cap.nmea.is_empty() {
        warnings.push(no_gps_warning(cap));
    }
    Info {
        source: cap.source.clone(),
        format: cap.format.clone(),
        duration_s: cap.duration_s(),
        sample_rate_hz: cap.meta.sample_rate_hz,
        samples: cap.samples(),
        dropouts,
        dropped_samples,
        clipped: channels.iter().map(|c| c.clipped).sum(),
        truncated: cap.truncated,
        truncated_after_s,
        logger_start_utc: cap.meta.logger_start_utc.clone(),
        channels,
        gps: gps_info(cap),
        damage: cap.damage.clone(),
        damage_totals: totals(&cap.damage),
        foreign_topics: cap
            .foreign
            .iter()
            .map(|f| ForeignTopic {
                topic: f.topic.clone(),
                schema: f.schema.as_ref().map(|s| s.0.clone()),
                messages: f.messages.len(),
            })
            .collect(),
        origin: cap.origin.clone(),
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn haversine_of_one_degree_of_latitude() {
        // one degree of a great circle on the mean sphere: 6371008.8 * pi / 180
        let d = haversine_m(37.0, 30.0, 38.0, 30.0);
        assert!((d - 111_195.08).abs() < 0.01, "{d}");
        assert_eq!(haversine_m(1.0, 2.0, 1.0, 2.0), 0.0);
    }

    #[test]
    fn checksums_of_documented_sentences() {
        // from capture-format.md and the NMEA 0183 XOR rule
        assert!(checksum_ok("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*30"));
        assert!(!checksum_ok("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*31"));
        assert!(!checksum_ok("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A"));
    }

    #[test]
    fn truncated_lines_are_told_from_bad_checksums() {
        assert!(is_truncated("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A"));
        assert!(is_truncated("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*3"));
        assert!(is_truncated("$GPVTG,91.3,T,,M,16"));
        assert!(!is_truncated("$GPVTG,91.3,T,,M,16.2,N,30.0,K,A*31"));
        assert!(!is_truncated("$POLYN,1,2"));
    }
}
