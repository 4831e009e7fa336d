//! Any CSV with a column map, for the loggers no one has written a reader
//! for: which column is the time, the seat and the floor, and in what unit.
//!
//! `t_s=Time,seat=Z1,floor=Z2,unit=g` reads a logger's two vertical
//! channels in g; `unit=V` with `mv_per_g=` and `zero_g_v=` keeps volts as
//! they are, with those constants as the sensors'. The result is a capture
//! like the measurement set's (two channels: every command works on it,
//! `convert` included; one channel: as a phone's).

use super::to_capture::{push_run, uniform, Origin, Timing};
use crate::capture::damage::{DamageCause, DamageEntry, Loss};
use crate::capture::error::{CaptureError, CaptureResult};
use crate::capture::model::{Block, Capture, ChannelName, Metadata, Sensor, G_MPS2};

/// The unit of the time column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds.
    Ns,
}

impl TimeUnit {
    fn seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

/// The unit of the acceleration columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AccelUnit {
    /// m/s², gravity included.
    Mps2,
    /// g (9.80665 m/s²), gravity included.
    G,
    /// Volts of accelerometers with these sensitivities and zero-g outputs.
    Volts {
        /// The seat's sensitivity, mV/g, and output at 0 g, V.
        seat: (f64, f64),
        /// The floor's.
        floor: (f64, f64),
    },
}

/// Which column is what.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnMap {
    /// The time column's header (`t_s=`, `t_ms=`, `t_us=` or `t_ns=`).
    pub time: String,
    /// Its unit.
    pub time_unit: TimeUnit,
    /// The seat channel's header.
    pub seat: Option<String>,
    /// The floor channel's header.
    pub floor: Option<String>,
    /// The unit of both.
    pub unit: AccelUnit,
    /// The sensors' span, ±g (`range_g=`): a sample at or beyond it is
    /// clipped; unknown, [`super::to_capture::UNKNOWN_RANGE_G`].
    pub range_g: Option<f64>,
}

/// The column map from a small JSON file: an object of the same keys as
/// [`parse_column_map`]'s `key=value` pairs, values as strings or numbers
/// (`{"t_s": "Time", "floor": "Z", "unit": "g"}`).
///
/// # Errors
/// Not a JSON object of strings and numbers, or the map's own errors.
pub fn column_map_from_json(text: &str) -> Result<ColumnMap, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v.as_object().ok_or("not a JSON object")?;
    let mut pairs = Vec::with_capacity(obj.len());
    for (k, v) in obj {
        let text = match v {
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Number(n) => n.to_string(),
            _ => return Err(format!("{k}: not a string or a number")),
        };
        if text.contains(',') || text.contains('=') {
            return Err(format!("{k}={text:?}: a column name with a comma or '='"));
        }
        pairs.push(format!("{k}={text}"));
    }
    parse_column_map(&pairs.join(","))
}

/// Parse a map: `t_s=Time,seat=Z,floor=Z2,unit=g|mps2|V,mv_per_g=500,zero_g_v=2.5`
/// (`seat_mv_per_g=`, `floor_zero_g_v=` ... for one channel's own).
///
/// # Errors
/// The key or value that is wrong, and what is expected.
pub fn parse_column_map(spec: &str) -> Result<ColumnMap, String> {
    let mut time = None;
    let (mut seat, mut floor, mut unit, mut range_g) = (None, None, None, None);
    // mV/g and zero-g V: both channels', then each one's own
    let mut consts: [[Option<f64>; 2]; 3] = [[None; 2]; 3];
    for kv in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("{kv:?}: expected key=value"))?;
        let num = |v: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{k}={v:?}: not a number"))
        };
        match k {
            "t_s" => time = Some((v.to_string(), TimeUnit::S)),
            "t_ms" => time = Some((v.to_string(), TimeUnit::Ms)),
            "t_us" => time = Some((v.to_string(), TimeUnit::Us)),
            "t_ns" => time = Some((v.to_string(), TimeUnit::Ns)),
            "seat" => seat = Some(v.to_string()),
            "floor" => floor = Some(v.to_string()),
            "unit" => unit = Some(v.to_ascii_lowercase()),
            "range_g" => range_g = Some(num(v)?).filter(|r| *r > 0.0),
            "mv_per_g" => consts[0][0] = Some(num(v)?),
            "zero_g_v" => consts[0][1] = Some(num(v)?),
            "seat_mv_per_g" => consts[1][0] = Some(num(v)?),
            "seat_zero_g_v" => consts[1][1] = Some(num(v)?),
            "floor_mv_per_g" => consts[2][0] = Some(num(v)?),
            "floor_zero_g_v" => consts[2][1] = Some(num(v)?),
            other => {
                return Err(format!(
                    "{other:?}: unknown key (t_s, t_ms, t_us, t_ns, seat, floor, unit, range_g, [seat_|floor_]mv_per_g, [seat_|floor_]zero_g_v)"
                ))
            }
        }
    }
    let (time, time_unit) = time.ok_or("no time column: give t_s=NAME (or t_ms, t_us, t_ns)")?;
    if seat.is_none() && floor.is_none() {
        return Err("no channel: give seat=NAME and/or floor=NAME".into());
    }
    let unit = match unit.as_deref() {
        None | Some("mps2") | Some("m/s2") | Some("m/s^2") => AccelUnit::Mps2,
        Some("g") => AccelUnit::G,
        Some("v") => {
            let of = |ch: usize, name: &str| -> Result<(f64, f64), String> {
                let mv = consts[ch][0]
                    .or(consts[0][0])
                    .ok_or(format!("unit=V needs mv_per_g= (or {name}_mv_per_g=)"))?;
                let zero = consts[ch][1]
                    .or(consts[0][1])
                    .ok_or(format!("unit=V needs zero_g_v= (or {name}_zero_g_v=)"))?;
                if mv <= 0.0 {
                    return Err(format!("{name}: mv_per_g={mv}: must be positive"));
                }
                Ok((mv, zero))
            };
            AccelUnit::Volts {
                seat: if seat.is_some() {
                    of(1, "seat")?
                } else {
                    (1000.0, 0.0)
                },
                floor: if floor.is_some() {
                    of(2, "floor")?
                } else {
                    (1000.0, 0.0)
                },
            }
        }
        Some(u) => return Err(format!("unit={u:?}: expected mps2, g or V")),
    };
    Ok(ColumnMap {
        time,
        time_unit,
        seat,
        floor,
        unit,
        range_g,
    })
}

/// Read `text` (comma, semicolon or tab separated, a header row, `#`
/// comments) with `map` as a capture.
///
/// # Errors
/// [`CaptureError::Malformed`] when a mapped column is not in the header
/// or no row reads.
pub fn read_mapped_csv(text: &str, file: &str, map: &ColumnMap) -> CaptureResult<Capture> {
    let malformed = |line: usize, detail: String| CaptureError::Malformed {
        file: file.to_string(),
        line,
        detail,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (hline, head) = lines
        .next()
        .ok_or_else(|| malformed(1, "no header row".into()))?;
    let sep = [',', ';', '\t']
        .into_iter()
        .max_by_key(|c| head.matches(*c).count())
        .unwrap_or(',');
    let cols: Vec<String> = head
        .split(sep)
        .map(|c| c.trim().trim_matches('"').to_string())
        .collect();
    let find = |name: &str| {
        cols.iter().position(|c| c == name).ok_or_else(|| {
            malformed(
                hline + 1,
                format!("no column {name:?} in the header (it has {cols:?})"),
            )
        })
    };
    let it = find(&map.time)?;
    let is = map.seat.as_deref().map(find).transpose()?;
    let ifl = map.floor.as_deref().map(find).transpose()?;
    let mut damage: Vec<DamageEntry> = Vec::new();
    let (mut t, mut seat, mut floor) = (Vec::new(), Vec::new(), Vec::new());
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(sep).collect();
        let get = |k: usize| -> Option<f64> {
            cells
                .get(k)?
                .trim()
                .trim_matches('"')
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
        };
        let row = (
            get(it),
            is.map(get).unwrap_or(Some(0.0)),
            ifl.map(get).unwrap_or(Some(0.0)),
        );
        let (Some(ts), Some(s), Some(f)) = row else {
            let n = (i + 1) as u64;
            match damage.last_mut() {
                Some(d) if d.lines.is_some_and(|[_, b]| b + 1 == n) => {
                    d.lines = d.lines.map(|[a, _]| [a, n]);
                    d.samples_lost = Loss::Exact(d.samples_lost.exact().unwrap_or(0) + 1);
                }
                _ => {
                    let mut d = DamageEntry::new(DamageCause::BadValue, file, line);
                    d.lines = Some([n, n]);
                    d.samples_lost = Loss::Exact(1);
                    damage.push(d);
                }
            }
            continue;
        };
        t.push(ts * map.time_unit.seconds());
        seat.push(s);
        floor.push(f);
    }
    if t.len() < 2 {
        return Err(malformed(
            hline + 2,
            "fewer than two rows read as numbers".into(),
        ));
    }
    let t0 = t[0];
    for v in &mut t {
        *v -= t0;
    }
    // volts as they are, with the constants given; g and m/s² as g about
    // 0 V at 1000 mV/g
    let (sc, fc, per_v) = match map.unit {
        AccelUnit::Volts { seat, floor } => (seat, floor, 1.0),
        AccelUnit::G => ((1000.0, 0.0), (1000.0, 0.0), 1.0),
        AccelUnit::Mps2 => ((1000.0, 0.0), (1000.0, 0.0), G_MPS2),
    };
    // (volts and g as read, bit for bit; m/s² divided into g)
    let to_v = |v: f64| if per_v == 1.0 { v } else { v / per_v };
    // a logger's clock is even: a step of more than 1.5 periods is a lost
    // sample (a dropout, as in the measurement set's CSV), never filled
    let (timing, mut seat_runs) = uniform(&t, &seat, None, 1.5);
    let (_, mut floor_runs) = uniform(&t, &floor, None, 1.5);
    let rate = timing.rate_hz;
    // an even clock (every step within a millionth of a period of it)
    // keeps its values as read, not interpolated: a logger's volts then
    // convert bit for bit
    let even = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d <= 1.5 / rate)
        .all(|d| (d * rate - 1.0).abs() < 1e-6);
    if even {
        let runs = |v: &[f64]| {
            let mut out = Vec::new();
            let mut start = 0;
            for i in 1..=t.len() {
                if i == t.len() || t[i] - t[i - 1] > 1.5 / rate {
                    out.push((t[start], v[start..i].to_vec()));
                    start = i;
                }
            }
            out
        };
        seat_runs = runs(&seat);
        floor_runs = runs(&floor);
    }
    let mut cap = Capture {
        source: file.to_string(),
        format: "csv-mapped".into(),
        meta: Metadata {
            logger_start_utc: "2000-01-01T00:00:00.000Z".into(),
            sample_rate_hz: rate,
            ..Metadata::default()
        },
        damage,
        ..Capture::default()
    };
    let sensor = |(mv, zero): (f64, f64), loc: &str| {
        Sensor::new(
            mv,
            zero,
            map.range_g.unwrap_or(super::to_capture::UNKNOWN_RANGE_G),
            loc,
        )
    };
    cap.seat = map.seat.as_ref().map(|_| sensor(sc, "seat_surface"));
    cap.floor = map.floor.as_ref().map(|_| sensor(fc, "floor"));
    for ((t0_s, s), (_, f)) in seat_runs.into_iter().zip(floor_runs) {
        let conv = |x: Vec<f64>, on: bool| {
            if on {
                x.into_iter().map(to_v).collect()
            } else {
                Vec::new()
            }
        };
        let b = Block::new(
            t0_s,
            conv(s, map.seat.is_some()),
            conv(f, map.floor.is_some()),
        );
        push_run(&mut cap, file, b, rate);
    }
    let channel = match (&map.seat, &map.floor) {
        (Some(_), Some(_)) => "seat and floor",
        (Some(_), None) => ChannelName::Seat.as_str(),
        _ => ChannelName::Floor.as_str(),
    };
    cap.origin = Some(Origin {
        format: "csv-mapped".into(),
        channel: channel.into(),
        timing: Some(Timing {
            method: if even {
                "an even clock already: the values taken as read".into()
            } else {
                timing.method.clone()
            },
            ..timing
        }),
        bandwidth_limited_hz: crate::comfort::Weighting::wk().band_limited_hz(rate),
        notes: vec![format!(
            "columns: time {:?}, seat {:?}, floor {:?}, unit {:?}; no UTC start in a generic CSV: pair a GPS source with --gps",
            map.time, map.seat, map.floor, map.unit
        )],
        ..Origin::default()
    });
    Ok(cap)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::model::DefectKind;

    #[test]
    fn a_json_map_file_is_the_inline_map() {
        let inline = parse_column_map("t_ms=Time,floor=Z,unit=g,range_g=8").unwrap();
        let file =
            column_map_from_json(r#"{"t_ms": "Time", "floor": "Z", "unit": "g", "range_g": 8}"#)
                .unwrap();
        assert_eq!(inline, file);
        assert!(column_map_from_json("[1]").is_err());
        assert!(column_map_from_json(r#"{"floor": ["Z"]}"#).is_err());
        assert!(column_map_from_json(r#"{"floor": "a,b"}"#).is_err());
    }

    #[test]
    fn a_map_parses_and_says_what_is_wrong() {
        let m = parse_column_map("t_ms=Time,seat=Z1,floor=Z2,unit=V,mv_per_g=500,zero_g_v=2.5")
            .unwrap();
        assert_eq!(m.time_unit, TimeUnit::Ms);
        assert_eq!(
            m.unit,
            AccelUnit::Volts {
                seat: (500.0, 2.5),
                floor: (500.0, 2.5)
            }
        );
        let m = parse_column_map(
            "t_s=T,seat=A,floor=B,unit=V,mv_per_g=500,zero_g_v=2.5,floor_mv_per_g=490",
        )
        .unwrap();
        assert_eq!(
            m.unit,
            AccelUnit::Volts {
                seat: (500.0, 2.5),
                floor: (490.0, 2.5)
            }
        );
        assert!(parse_column_map("seat=Z").unwrap_err().contains("no time"));
        assert!(parse_column_map("t_s=T")
            .unwrap_err()
            .contains("no channel"));
        assert!(parse_column_map("t_s=T,seat=Z,unit=V")
            .unwrap_err()
            .contains("mv_per_g"));
        assert!(parse_column_map("t_s=T,sat=Z")
            .unwrap_err()
            .contains("unknown key"));
    }

    #[test]
    fn two_channels_in_g_become_a_capture_with_both_and_a_bad_row_is_counted() {
        // ten rows at 1 kHz, the third (line 5) not a number
        let mut text =
            String::from("# a logger\nTime;Z1;Z2\n0.000;1.0;1.0\n0.001;1.1;0.9\n0.002;x;1.0\n");
        for k in 3..10 {
            text.push_str(&format!("0.00{k};1.0;1.0\n"));
        }
        let text = text.as_str();
        let m = parse_column_map("t_s=Time,seat=Z1,floor=Z2,unit=g").unwrap();
        let cap = read_mapped_csv(text, "l.csv", &m).unwrap();
        assert_eq!(cap.meta.sample_rate_hz, 1000.0);
        let seat = cap.channel_mps2(ChannelName::Seat);
        // the bad row is a ledger entry and a dropout: never filled in
        assert_eq!(cap.damage.len(), 1);
        assert_eq!(cap.damage[0].lines, Some([5, 5]));
        assert_eq!(cap.blocks.len(), 2);
        assert!(matches!(
            cap.defects[0].kind,
            DefectKind::Dropout { missing: 1, .. }
        ));
        assert!((seat[1] - 1.1 * G_MPS2).abs() < 1e-9);
        assert!((cap.channel_mps2(ChannelName::Floor)[1] - 0.9 * G_MPS2).abs() < 1e-9);
        let e = read_mapped_csv(text, "l.csv", &parse_column_map("t_s=T,seat=Z1").unwrap())
            .unwrap_err();
        assert!(e.to_string().contains("no column \"T\""), "{e}");
    }
}
