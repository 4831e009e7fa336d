//! `--model SPEC`, shared by `calibrate`, `simulate` and `survey`: which
//! extension of the base vehicle to run.
//!
//! SPEC is one of
//! - `none`, `tire_envelope:LEN_M`, `gps_latency:S`, `damper_asymmetry:R`,
//!   `wheel_liftoff[:STATIC_DEFLECTION_M]` (default: the vehicle's own),
//!   `wheelbase:L_M:REAR_SHARE`, or several of these joined by `+`
//!   (`wheelbase:2.62:0.45+tire_envelope:0.16`: one of each kind, as a
//!   diagnosis with several causes writes them);
//! - inline JSON of an extension (`{"extension":"wheelbase","wheelbase_m":2.65,"rear_share":0.45}`);
//! - a JSON file holding one: a `crossride diagnose --json` output or a
//!   `calibration.json` (their `model`), or a model spec itself.

use super::CliError;
use crossride::vehicle::extended::{Extension, ModelSpec};
use crossride::vehicle::QuarterCarParams;

fn num(name: &str, text: Option<&str>) -> Result<f64, CliError> {
    let t = text.ok_or_else(|| CliError::input(format!("--model {name}: needs a value")))?;
    t.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0)
        .ok_or_else(|| CliError::input(format!("--model {name}: {t:?} is not a positive number")))
}

fn shorthand(spec: &str, vehicle: &QuarterCarParams) -> Result<Extension, CliError> {
    if spec.contains('+') {
        let parts = spec
            .split('+')
            .map(|p| one(p.trim(), vehicle))
            .collect::<Result<Vec<_>, _>>()?;
        let mut names: Vec<&str> = parts.iter().map(Extension::name).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(CliError::input(format!(
                "--model {spec:?}: {} twice (one of each kind)",
                w[0]
            )));
        }
        return Ok(Extension::combine(parts));
    }
    one(spec, vehicle)
}

fn one(spec: &str, vehicle: &QuarterCarParams) -> Result<Extension, CliError> {
    let parts: Vec<&str> = spec.split(':').collect();
    let name = parts[0];
    let (a, b) = (parts.get(1).copied(), parts.get(2).copied());
    let most = match name {
        "none" => 1,
        "wheelbase" => 3,
        _ => 2,
    };
    if parts.len() > most {
        return Err(CliError::input(format!(
            "--model {spec:?}: too many values"
        )));
    }
    let ext = match name {
        "none" => Extension::None,
        "wheelbase" => {
            let share = num("wheelbase rear share", b)?;
            if share >= 1.0 {
                return Err(CliError::input(format!(
                    "--model wheelbase: rear share {share} must be below 1"
                )));
            }
            Extension::Wheelbase {
                wheelbase_m: num("wheelbase", a)?,
                rear_share: share,
            }
        }
        "tire_envelope" => Extension::TireEnvelope {
            contact_length_m: num(name, a)?,
        },
        "gps_latency" => Extension::GpsLatency {
            latency_s: num(name, a)?,
        },
        "damper_asymmetry" => Extension::DamperAsymmetry {
            rebound_to_compression: num(name, a)?,
        },
        "wheel_liftoff" => Extension::WheelLiftoff {
            static_deflection_m: match a {
                Some(_) => num(name, a)?,
                None => vehicle.static_tire_deflection_m(),
            },
        },
        other => {
            return Err(CliError::input(format!(
                "--model {other:?}: unknown (none, wheelbase:L:SHARE, tire_envelope:LEN, gps_latency:S, damper_asymmetry:R, wheel_liftoff[:DEFL], JSON, or a JSON file)"
            )))
        }
    };
    Ok(ext)
}

/// The extension in a JSON value: its `model` key (diagnosis,
/// calibration), or the value itself (a model spec or an extension).
fn from_json(v: &serde_json::Value, origin: &str) -> Result<Extension, CliError> {
    let inner = v.get("model").unwrap_or(v);
    if inner.is_null() {
        return Ok(Extension::None);
    }
    serde_json::from_value::<ModelSpec>(inner.clone())
        .map(|m| m.extension)
        .or_else(|_| serde_json::from_value::<Extension>(inner.clone()))
        .map_err(|e| CliError::input(format!("--model {origin}: not a model: {e}")))
}

/// Parse `--model SPEC`; `vehicle` gives defaults (lift-off deflection).
///
/// # Errors
/// [`CliError`] (exit 2) naming the spec or the file.
pub fn parse_model(spec: &str, vehicle: &QuarterCarParams) -> Result<Extension, CliError> {
    let t = spec.trim();
    if t.starts_with('{') {
        let v: serde_json::Value = serde_json::from_str(t)
            .map_err(|e| CliError::input(format!("--model: inline JSON: {e}")))?;
        return from_json(&v, "inline JSON");
    }
    if std::path::Path::new(t).is_file() {
        let text =
            crossride::safe_io::read_text(t).map_err(|e| CliError::input(format!("{t}: {e}")))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            CliError::input(format!("{t}: line {} column {}: {e}", e.line(), e.column()))
        })?;
        return from_json(&v, t);
    }
    shorthand(t, vehicle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shorthand_json_and_files_agree() {
        let p = QuarterCarParams::default();
        let want = Extension::Wheelbase {
            wheelbase_m: 2.65,
            rear_share: 0.45,
        };
        assert_eq!(parse_model("wheelbase:2.65:0.45", &p).unwrap(), want);
        let json = r#"{"extension":"wheelbase","wheelbase_m":2.65,"rear_share":0.45}"#;
        assert_eq!(parse_model(json, &p).unwrap(), want);
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("diag.json");
        std::fs::write(&f, format!(r#"{{"cause":"wheelbase","model":{json}}}"#)).unwrap();
        assert_eq!(parse_model(f.to_str().unwrap(), &p).unwrap(), want);
        match parse_model("wheel_liftoff", &p).unwrap() {
            Extension::WheelLiftoff {
                static_deflection_m,
            } => assert!((static_deflection_m - p.static_tire_deflection_m()).abs() < 1e-15),
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn plus_joins_extensions_as_a_diagnosis_writes_them() {
        let p = QuarterCarParams::default();
        let got = parse_model("wheelbase:2.62:0.45 + tire_envelope:0.16", &p).unwrap();
        let want = Extension::combine([
            Extension::Wheelbase {
                wheelbase_m: 2.62,
                rear_share: 0.45,
            },
            Extension::TireEnvelope {
                contact_length_m: 0.16,
            },
        ]);
        assert_eq!(got, want);
        assert_eq!(got.parts().len(), 2);
        // the JSON a diagnosis writes reads back to the same model
        let json = serde_json::to_string(&ModelSpec {
            vehicle: p.clone(),
            extension: got.clone(),
        })
        .unwrap();
        assert_eq!(parse_model(&json, &p).unwrap(), got);
        assert_eq!(
            parse_model("none+gps_latency:0.5", &p).unwrap(),
            Extension::GpsLatency { latency_s: 0.5 }
        );
    }

    #[test]
    fn bad_specs_are_refused_with_the_reason() {
        let p = QuarterCarParams::default();
        for (s, needle) in [
            ("wheelbase:2.6", "rear share"),
            ("wheelbase:2.6:1.5", "below 1"),
            ("tire_envelope:-1", "positive"),
            ("gravity:3", "unknown"),
            ("gps_latency:0.5:1", "too many"),
            ("tire_envelope:0.2+tire_envelope:0.1", "twice"),
            ("wheelbase:2.6:0.4+warp:1", "unknown"),
            ("{\"extension\":\"warp\"}", "not a model"),
        ] {
            let e = parse_model(s, &p).unwrap_err();
            assert!(e.message.contains(needle), "{s}: {}", e.message);
            assert_eq!(e.code, 2);
        }
    }
}
