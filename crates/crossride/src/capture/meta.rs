//! Capture metadata as flat `key=value` text, the common form of the CSV
//! header and the MCAP `crossride.capture` record (`seat.zero_g_v=2.5008`),
//! to and from [`Metadata`] and the two [`Sensor`]s.
use super::damage::quote;
use super::error::CaptureError;
use super::model::{ChannelName, Metadata, Sensor};
use super::numfmt::parse_number;
use std::collections::BTreeMap;

/// Keys of a sensor, in the order the CSV channel line writes them.
pub const SENSOR_KEYS: [&str; 5] = [
    "sensitivity_mv_per_g",
    "zero_g_v",
    "range_g",
    "axis",
    "location",
];

/// Capture-wide keys with a field of their own in [`Metadata`].
pub const META_KEYS: [&str; 6] = [
    "format_version",
    "logger_start_utc",
    "sample_rate_hz",
    "vehicle",
    "driver_mass_kg",
    "curb_weight_kg",
];

fn number(file: &str, key: &str, text: &str) -> Result<f64, CaptureError> {
    parse_number(text.trim().as_bytes(), false)
        .map(|p| p.value)
        .filter(|v| v.is_finite())
        .ok_or_else(|| CaptureError::Metadata {
            file: file.to_string(),
            detail: format!("{key}=\"{}\" is not a number", quote(text, 80)),
        })
}

/// Sample rates a logger of this kind can have, Hz: outside them the
/// metadata is damaged (a rate of 1e-300 Hz would make one sample span
/// longer than the universe).
pub const RATE_RANGE_HZ: (f64, f64) = (1.0, 1e6);

/// Format versions this reader knows.
pub const FORMAT_VERSIONS: [&str; 1] = ["1"];

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn missing(file: &str, key: &str) -> CaptureError {
    CaptureError::Metadata {
        file: file.to_string(),
        detail: format!("required key {key} is missing"),
    }
}

/// Build the metadata and sensors from flat keys. Sensors are absent only
/// when none of their keys is given; a half-given sensor is an error.
pub fn from_map(
    file: &str,
    map: &BTreeMap<String, String>,
) -> Result<(Metadata, Option<Sensor>, Option<Sensor>), CaptureError> {
    let mut meta = Metadata::default();
    let rate_text = map
        .get("sample_rate_hz")
        .ok_or_else(|| missing(file, "sample_rate_hz"))?;
    meta.sample_rate_hz = number(file, "sample_rate_hz", rate_text)?;
    let (lo, hi) = RATE_RANGE_HZ;
    if !(lo..=hi).contains(&meta.sample_rate_hz) {
        return Err(CaptureError::Metadata {
            file: file.to_string(),
            detail: format!(
                "sample_rate_hz={} is not a usable rate ({lo} to {hi} Hz)",
                quote(rate_text, 80)
            ),
        });
    }
    meta.raw.insert("sample_rate_hz".into(), rate_text.clone());
    meta.logger_start_utc = map
        .get("logger_start_utc")
        .ok_or_else(|| missing(file, "logger_start_utc"))?
        .clone();
    if chrono::DateTime::parse_from_rfc3339(meta.logger_start_utc.trim()).is_err() {
        return Err(CaptureError::Metadata {
            file: file.to_string(),
            detail: format!(
                "logger_start_utc=\"{}\" is not an RFC 3339 time",
                quote(&meta.logger_start_utc, 80)
            ),
        });
    }
    meta.vehicle = map.get("vehicle").cloned();
    for (key, field) in [
        ("driver_mass_kg", &mut meta.driver_mass_kg),
        ("curb_weight_kg", &mut meta.curb_weight_kg),
    ] {
        if let Some(t) = map.get(key) {
            *field = Some(number(file, key, t)?);
            meta.raw.insert(key.into(), t.clone());
        }
    }
    if let Some(v) = map.get("format_version") {
        if !FORMAT_VERSIONS.contains(&v.trim()) {
            return Err(CaptureError::Metadata {
                file: file.to_string(),
                detail: format!(
                    "format version \"{}\" is not one this reader knows ({})",
                    quote(v, 80),
                    FORMAT_VERSIONS.join(", ")
                ),
            });
        }
        meta.raw.insert("format_version".into(), v.clone());
    }
    for (k, v) in map {
        let sensor_key = k.starts_with("seat.") || k.starts_with("floor.");
        if !sensor_key && !META_KEYS.contains(&k.as_str()) {
            meta.extra.insert(k.clone(), v.clone());
        }
    }
    let seat = sensor_from_map(file, map, ChannelName::Seat)?;
    let floor = sensor_from_map(file, map, ChannelName::Floor)?;
    Ok((meta, seat, floor))
}

fn sensor_from_map(
    file: &str,
    map: &BTreeMap<String, String>,
    ch: ChannelName,
) -> Result<Option<Sensor>, CaptureError> {
    let prefix = format!("{}.", ch.as_str());
    let raw: BTreeMap<String, String> = map
        .iter()
        .filter_map(|(k, v)| k.strip_prefix(&prefix).map(|k| (k.to_string(), v.clone())))
        .collect();
    if raw.is_empty() {
        return Ok(None);
    }
    let get = |k: &str| -> Result<f64, CaptureError> {
        let key = format!("{prefix}{k}");
        let t = raw.get(k).ok_or_else(|| missing(file, &key))?;
        number(file, &key, t)
    };
    let sensor = Sensor {
        sensitivity_mv_per_g: get("sensitivity_mv_per_g")?,
        zero_g_v: get("zero_g_v")?,
        range_g: get("range_g")?,
        axis: raw.get("axis").cloned().unwrap_or_else(|| "z".into()),
        location: raw
            .get("location")
            .cloned()
            .unwrap_or_else(|| ch.as_str().into()),
        raw,
    };
    if !positive(sensor.sensitivity_mv_per_g) || !positive(sensor.range_g) {
        return Err(CaptureError::Metadata {
            file: file.to_string(),
            detail: format!(
                "{}: sensitivity_mv_per_g={} and range_g={} must be positive",
                ch.as_str(),
                sensor.sensitivity_mv_per_g,
                sensor.range_g
            ),
        });
    }
    Ok(Some(sensor))
}

/// The text of a number field: the source text when it still reads as the
/// field's value, else the shortest text.
fn num_text(raw: Option<&String>, v: f64) -> String {
    match raw {
        Some(t) if parse_number(t.trim().as_bytes(), false).map(|p| p.value) == Some(v) => {
            t.clone()
        }
        _ => format!("{v}"),
    }
}

/// A sensor as ordered `(key, text)` pairs: the known keys first, then the
/// unknown ones. `with_default_axis` writes `axis=z` too (CSV does; MCAP,
/// whose documented keys have no axis, writes it only when it is not `z`).
pub fn sensor_pairs(s: &Sensor, with_default_axis: bool) -> Vec<(String, String)> {
    let mut out = vec![
        (
            "sensitivity_mv_per_g".to_string(),
            num_text(s.raw.get("sensitivity_mv_per_g"), s.sensitivity_mv_per_g),
        ),
        (
            "zero_g_v".to_string(),
            num_text(s.raw.get("zero_g_v"), s.zero_g_v),
        ),
        (
            "range_g".to_string(),
            num_text(s.raw.get("range_g"), s.range_g),
        ),
    ];
    if with_default_axis || s.axis != "z" {
        out.push(("axis".into(), s.axis.clone()));
    }
    out.push(("location".into(), s.location.clone()));
    for (k, v) in &s.raw {
        if !SENSOR_KEYS.contains(&k.as_str()) {
            out.push((k.clone(), v.clone()));
        }
    }
    out
}

/// Capture-wide keys as ordered `(key, text)` pairs (without the version).
pub fn meta_pairs(m: &Metadata) -> Vec<(String, String)> {
    let mut out = vec![
        ("logger_start_utc".to_string(), m.logger_start_utc.clone()),
        (
            "sample_rate_hz".to_string(),
            num_text(m.raw.get("sample_rate_hz"), m.sample_rate_hz),
        ),
    ];
    if let Some(v) = &m.vehicle {
        out.push(("vehicle".into(), v.clone()));
    }
    for (key, kg) in [
        ("driver_mass_kg", m.driver_mass_kg),
        ("curb_weight_kg", m.curb_weight_kg),
    ] {
        if let Some(kg) = kg {
            out.push((key.into(), num_text(m.raw.get(key), kg)));
        }
    }
    for (k, v) in &m.extra {
        out.push((k.clone(), v.clone()));
    }
    out
}

/// The sample rate as written (the number text of `sample_rate_hz`).
pub fn rate_text(m: &Metadata) -> String {
    num_text(m.raw.get("sample_rate_hz"), m.sample_rate_hz)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn builds_sensors_and_keeps_unknown_keys() {
        let m = map(&[
            ("logger_start_utc", "2021-06-14T09:30:00.000Z"),
            ("sample_rate_hz", "1000"),
            ("seat.sensitivity_mv_per_g", "497.6"),
            ("seat.zero_g_v", "2.5008"),
            ("seat.range_g", "4"),
            ("seat.serial", "A7"),
            ("operator", "kk"),
        ]);
        let (meta, seat, floor) = from_map("f", &m).unwrap();
        let seat = seat.unwrap();
        assert!(floor.is_none());
        assert_eq!(meta.extra.get("operator").unwrap(), "kk");
        assert_eq!(seat.sensitivity_mv_per_g, 497.6);
        // 1 g above zero: zero_g + 0.4976 V
        assert!((seat.to_mps2(2.5008 + 0.4976) - 9.80665).abs() < 1e-12);
        let pairs = sensor_pairs(&seat, true);
        assert_eq!(
            pairs.last().unwrap(),
            &("serial".to_string(), "A7".to_string())
        );
    }

    #[test]
    fn missing_and_bad_keys_are_errors() {
        let m = map(&[("logger_start_utc", "x")]);
        assert!(from_map("f", &m)
            .unwrap_err()
            .to_string()
            .contains("sample_rate_hz"));
        let m = map(&[
            ("logger_start_utc", "2021-06-14T09:30:00Z"),
            ("sample_rate_hz", "1000"),
            ("floor.zero_g_v", "2.5"),
        ]);
        let e = from_map("f", &m).unwrap_err().to_string();
        assert!(e.contains("floor.sensitivity_mv_per_g"), "{e}");
    }

    #[test]
    fn the_cars_weights_are_read_and_written_back_as_written() {
        let m = map(&[
            ("logger_start_utc", "2021-06-14T09:30:00Z"),
            ("sample_rate_hz", "1000"),
            ("driver_mass_kg", "70"),
            ("curb_weight_kg", "1420.0"),
        ]);
        let (meta, _, _) = from_map("f", &m).unwrap();
        assert_eq!(meta.curb_weight_kg, Some(1420.0));
        assert!(meta.extra.is_empty(), "{:?}", meta.extra);
        let pairs = meta_pairs(&meta);
        assert!(pairs.contains(&("curb_weight_kg".into(), "1420.0".into())));
        assert!(pairs.contains(&("driver_mass_kg".into(), "70".into())));
        let mut bad = m.clone();
        bad.insert("curb_weight_kg".into(), "heavy".into());
        let e = from_map("day.mcap", &bad).unwrap_err().to_string();
        assert!(
            e.contains("curb_weight_kg") && e.contains("day.mcap"),
            "{e}"
        );
    }
}
