//! What the generator writes: the capture (MCAP and/or CSV + NMEA), the
//! catalogue GeoJSON and `NAME.truth.json`.
//!
//! All JSON goes through `serde_json` with sorted keys (its default map) and
//! shortest round-trip float text, so the same field day gives the same bytes.

use super::config::Format;
use super::generate::{Clock, FieldDay};
use super::gps::antenna_pose;
use super::plan::{Partial, Pass};
use super::scenario::{PlaceKind, Scenario, ANTENNA_BEHIND_FRONT_M, BUMP_ROAD_K, LANE_OFFSET_M};
use super::sensors::SensorTruth;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Round to `d` decimals (for readable, stable JSON).
pub fn rd(v: f64, d: i32) -> f64 {
    let s = 10f64.powi(d);
    (v * s).round() / s
}

/// Catalogue GeoJSON (capture-format.md; property names as in the samples).
pub fn catalogue(sc: &Scenario) -> Value {
    let features: Vec<Value> = sc
        .places
        .iter()
        .map(|p| {
            let (e, n) = sc.street.en_at(p.x_catalog_m);
            let (lat, lon) = sc.street.latlon(e, n);
            let bearing = rd(sc.street.heading_at(p.x_catalog_m), 1);
            let props = match &p.kind {
                PlaceKind::Bump { chord_m, height_m, lead_m } => json!({
                    "id": p.id, "name": p.name, "kind": "bump", "road_bearing_deg": bearing,
                    "shape": "arc", "chord_m": chord_m, "height_m": height_m, "lead_m": lead_m,
                }),
                PlaceKind::Crossing(c) => json!({
                    "id": p.id, "name": p.name, "kind": "crossing", "road_bearing_deg": bearing,
                    "tracks": c.tracks, "severity": c.severity.map(|s| s.to_string()),
                    "approach_m": c.approach_m, "gauge_m": c.gauge_m, "between_tracks_m": c.between_tracks_m,
                    "groove_width_m": c.groove_width_m, "groove_depth_m": c.groove_depth_m,
                }),
            };
            json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [rd(lon, 8), rd(lat, 8)]},
                "properties": props,
            })
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

fn sensor_json(s: &SensorTruth) -> Value {
    json!({
        "sensitivity_mv_per_g": s.sensitivity_mv_per_g, "zero_g_v": s.zero_g_v, "range_g": 4.0,
        "noise_g_rms": s.noise_g, "adc_codes": 65536, "lsb_v": s.lsb_v(), "volts_decimals": 6,
    })
}

fn place_json(fd: &FieldDay, i: usize) -> Value {
    let sc = &fd.scenario;
    let p = &sc.places[i];
    let (lo, hi) = p.window_m();
    let (e, n) = sc.street.en_at(p.x_m);
    let (lat, lon) = sc.street.latlon(e, n);
    let mut v = json!({
        "id": p.id, "x_m": p.x_m, "x_catalog_m": p.x_catalog_m, "catalog_error_m": rd(p.x_catalog_m - p.x_m, 6),
        "window_lo_x_m": lo, "window_hi_x_m": hi, "window_len_m": p.window_len_m(),
        "lat_deg": rd(lat, 9), "lon_deg": rd(lon, 9), "road_bearing_deg": rd(sc.street.heading_at(p.x_m), 3),
    });
    let o = v.as_object_mut().expect("object");
    match &p.kind {
        PlaceKind::Bump {
            chord_m,
            height_m,
            lead_m,
        } => {
            o.insert("kind".into(), json!("bump"));
            o.insert("chord_m".into(), json!(chord_m));
            o.insert("height_m".into(), json!(height_m));
            o.insert("lead_m".into(), json!(lead_m));
            o.insert("road_k".into(), json!(BUMP_ROAD_K));
        }
        PlaceKind::Crossing(c) => {
            o.insert("kind".into(), json!("crossing"));
            o.insert("tracks".into(), json!(c.tracks));
            o.insert(
                "severity_catalog".into(),
                json!(c.severity.map(|s| s.to_string())),
            );
            o.insert("severity_true".into(), json!(c.true_severity.to_string()));
            o.insert("k".into(), json!(c.k));
            o.insert("rails_from_window_start_m".into(), json!(c.rails_m()));
            o.insert("grooves_from_window_start_m".into(), json!(c.grooves_m()));
            o.insert("groove_width_m".into(), json!(c.groove_width_m));
            o.insert("groove_depth_m".into(), json!(c.groove_depth_m));
            let (a, b) = c.panel_edges_m();
            o.insert(
                "panel".into(),
                json!({
                    "edges_from_window_start_m": [rd(a, 6), rd(b, 6)],
                    "height_lo_x_m": c.panel_m[0],
                    "height_hi_x_m": c.panel_m[1],
                    "note": "level of the panel against the road at its low-x and high-x edge (vertical steps there), linear between; lane 0 meets the low-x edge first",
                }),
            );
        }
    }
    v
}

fn heading_kind(fd: &FieldDay, place: usize, dir: i8) -> (f64, &'static str) {
    let place = &fd.scenario.places[place];
    let h = (fd.scenario.street.heading_at(place.x_m) + if dir < 0 { 180.0 } else { 0.0 })
        .rem_euclid(360.0);
    let kind = match place.kind {
        PlaceKind::Bump { .. } => "bump",
        PlaceKind::Crossing(_) => "crossing",
    };
    (rd(h, 3), kind)
}

fn partial_json(fd: &FieldDay, p: &Partial) -> Value {
    let (heading, kind) = heading_kind(fd, p.place, p.dir);
    let off = fd.t_offset_s;
    json!({
        "place_id": fd.scenario.places[p.place].id, "kind": kind, "traverse": p.traverse,
        "direction": if p.dir > 0 { "forward" } else { "reverse" }, "street_dir": p.dir, "heading_deg": heading,
        "t_entry_s": p.t_entry_s.map(|t| rd(t - off, 6)), "t_exit_s": p.t_exit_s.map(|t| rd(t - off, 6)),
        "reason": p.reason,
    })
}

/// Complete passes and partial ones on the logger clock: a pass whose window
/// began before logging did becomes partial, one entirely before is dropped.
fn logged_passes(fd: &FieldDay) -> (Vec<Value>, Vec<Value>) {
    let off = fd.t_offset_s;
    let mut partial: Vec<Partial> = fd
        .partial
        .iter()
        .filter(|p| p.t_exit_s.or(p.t_entry_s).is_some_and(|t| t >= off))
        .map(|p| Partial {
            t_entry_s: p.t_entry_s.filter(|&t| t >= off),
            ..p.clone()
        })
        .collect();
    let mut whole = Vec::new();
    for p in fd.passes.iter().filter(|p| p.t_exit_s >= off) {
        if p.t_entry_s >= off {
            whole.push(pass_json(fd, p));
        } else {
            partial.push(Partial {
                place: p.place,
                traverse: p.traverse,
                dir: p.dir,
                t_entry_s: None,
                t_exit_s: Some(p.t_exit_s),
                reason: "logging_started_inside",
            });
        }
    }
    partial.sort_by(|a, b| {
        a.t_entry_s
            .or(a.t_exit_s)
            .unwrap_or(0.0)
            .total_cmp(&b.t_entry_s.or(b.t_exit_s).unwrap_or(0.0))
    });
    (whole, partial.iter().map(|p| partial_json(fd, p)).collect())
}

/// Milliseconds of the window in which a tire had no load (with
/// `wheel_liftoff`) or the linear tire pulled (without), front or rear.
fn contact_lost_ms(fd: &FieldDay, p: &Pass) -> usize {
    let a = (p.t_entry_s * 1000.0).round() as usize;
    let b = ((p.t_exit_s * 1000.0).round() as usize).min(fd.response.contact_lost.len());
    fd.response.contact_lost[a.min(b)..b]
        .iter()
        .filter(|&&x| x)
        .count()
}

fn pass_json(fd: &FieldDay, p: &Pass) -> Value {
    let place = &fd.scenario.places[p.place];
    let off = fd.t_offset_s;
    let overlaps = |spans: &[super::config::Span], pad: f64| {
        spans
            .iter()
            .any(|s| s.t_s < p.t_exit_s - off + pad && s.t_s + s.dur_s > p.t_entry_s - off - pad)
    };
    let heading = (fd.scenario.street.heading_at(place.x_m) + if p.dir < 0 { 180.0 } else { 0.0 })
        .rem_euclid(360.0);
    let kind = match place.kind {
        PlaceKind::Bump { .. } => "bump",
        PlaceKind::Crossing(_) => "crossing",
    };
    let mut v = json!({
        "place_id": place.id, "kind": kind, "traverse": p.traverse,
        "direction": if p.dir > 0 { "forward" } else { "reverse" }, "street_dir": p.dir,
        "heading_deg": heading,
        "t_entry_s": rd(p.t_entry_s - off, 6), "t_exit_s": rd(p.t_exit_s - off, 6),
        "overlaps_dropout": overlaps(&fd.cfg.dropouts, 0.0),
        "overlaps_gps_outage": overlaps(&fd.cfg.gps_outages, 1.0),
        "stopped_inside": p.speed_min_mps < 0.1,
        "tire_contact_lost_ms": contact_lost_ms(fd, p),
        "speed_kmh": rd(p.speed_mps * 3.6, 6), "speed_min_kmh": rd(p.speed_min_mps * 3.6, 4),
        "speed_max_kmh": rd(p.speed_max_mps * 3.6, 4), "target_kmh": rd(p.target_mps * 3.6, 6),
    });
    if let Some(l) = fd.car.wheelbase_m {
        let (lo, hi) = place.window_m();
        let d = p.dir as f64;
        let (x_in, x_out) = if p.dir > 0 { (lo, hi) } else { (hi, lo) };
        let o = v.as_object_mut().expect("object");
        let rear_in = fd.traj.time_at_x(p.t_entry_s, x_in + d * l);
        let rear_out = fd.traj.time_at_x(p.t_exit_s, x_out + d * l);
        o.insert(
            "rear_t_entry_s".into(),
            json!(rear_in.map(|t| rd(t - off, 6))),
        );
        o.insert(
            "rear_t_exit_s".into(),
            json!(rear_out.map(|t| rd(t - off, 6))),
        );
    }
    v
}

/// Where a power cut left the MCAP file.
#[derive(Clone, Debug, PartialEq)]
pub struct PowerCut {
    /// The cut asked for, logger s.
    pub requested_s: f64,
    /// File length after the cut, bytes.
    pub byte_offset: u64,
    /// Chunks kept whole.
    pub complete_chunks: usize,
    /// End of the last chunk that survived whole, logger s (None: none did).
    pub last_complete_chunk_end_s: Option<f64>,
    /// Stamp of the first `/accel` message lost with the chunk in memory, logger s
    /// (None: none was lost).
    pub first_lost_accel_s: Option<f64>,
    /// Samples in the kept chunks (writer's truth, not a reader's).
    pub samples_kept: usize,
    /// Last sample in the kept chunks, logger s (writer's truth).
    pub last_sample_readable_s: Option<f64>,
}

/// `NAME.truth.json`.
pub fn truth(fd: &FieldDay, name: &str, files: &[String], cut: Option<&PowerCut>) -> Value {
    let cfg = &fd.cfg;
    let fx = &cfg.effects;
    let car = &fd.car;
    let p = &car.p;
    let sc = &fd.scenario;
    let mut sev = serde_json::Map::new();
    for s in ['L', 'M', 'H'] {
        let ks: Vec<f64> = sc
            .places
            .iter()
            .filter_map(|pl| match &pl.kind {
                PlaceKind::Crossing(c) if c.true_severity == s => Some(c.k),
                _ => None,
            })
            .collect();
        let mean = if ks.is_empty() {
            Value::Null
        } else {
            json!(rd(ks.iter().sum::<f64>() / ks.len() as f64, 6))
        };
        sev.insert(s.to_string(), json!({"nominal_k": super::scenario::severity_k(s), "mean_k": mean, "crossings": ks.len()}));
    }
    let effects_on: Vec<String> = [
        fx.wheelbase_m.map(|v| format!("wheelbase:{v}")),
        fx.tire_envelope_m.map(|v| format!("tire_envelope:{v}")),
        fx.gps_latency_s.map(|v| format!("gps_latency:{v}")),
        fx.damper_ratio.map(|v| format!("damper_asymmetry:{v}")),
        fx.wheel_liftoff.then(|| "wheel_liftoff".to_string()),
        fx.level_step_m.map(|v| format!("level_step:{v}")),
    ]
    .into_iter()
    .flatten()
    .collect();
    let n = fd.capture.samples();
    let last_pose = antenna_pose(&fd.traj, (fd.traj.x_m.len() - 1) as f64 / 1000.0);
    let (passes, partial) = logged_passes(fd);
    let mut v = json!({
        "format": "crossride-synth truth v1",
        "name": name,
        "seed": cfg.seed,
        "minutes": cfg.minutes,
        "samples": n,
        "files": files,
        "effects": {
            "on": effects_on,
            "wheelbase_m": fx.wheelbase_m, "tire_envelope_m": fx.tire_envelope_m,
            "gps_latency_s": fx.gps_latency_s, "damper_asymmetry_ratio": fx.damper_ratio,
            "wheel_liftoff": fx.wheel_liftoff,
            "level_step_m": fx.level_step_m,
        },
        "vehicle": {
            "model": if car.wheelbase_m.is_some() { "half_car_with_seat" } else { "quarter_car_with_seat" },
            "mse_kg": p.mse_kg, "m1_kg": p.m1_kg, "m2_kg": p.m2_kg,
            "kse_n_per_m": p.kse_n_per_m, "k1_n_per_m": p.k1_n_per_m, "k2_n_per_m": p.k2_n_per_m,
            "cse_ns_per_m": p.cse_ns_per_m, "c1_ns_per_m": p.c1_ns_per_m,
            "c1_rebound_ns_per_m": car.c_rebound, "c1_compression_ns_per_m": car.c_compression,
            "wheelbase_m": car.wheelbase_m,
            "seat_behind_front_axle_m": car.wheelbase_m.map(|_| super::car::SEAT_BEHIND_FRONT_M),
            "rear_share_of_seat_force": car.lambda,
            "static_tire_force_front_n": car.static_front_n, "static_tire_force_rear_n": car.wheelbase_m.map(|_| car.static_rear_n),
            "tire_contact": if let Some(l) = fx.tire_envelope_m { format!("moving average over {l} m") } else { "point".to_string() },
            "tire_liftoff": fx.wheel_liftoff,
            "integrator": format!("RK4, {} substeps per 1 ms sample", cfg.substeps),
            "driver_mass_kg": cfg.masses.metadata(cfg.masses_recorded).0,
        },
        "sensors": {"seat": sensor_json(&fd.sensors.seat), "floor": sensor_json(&fd.sensors.floor), "sample_rate_hz": 1000.0},
        "clock": {
            "utc_at_logger_zero": Clock::utc_text(fd.clock.utc0_s, 6),
            "logger_start_utc_header": fd.clock.header_text(),
            "header_error_s": fd.clock.header_error_s,
        },
        "gps": {
            "latency_s": fx.latency_s(),
            "latency_definition": "logger stamp of the RMC sentence minus the fix's UTC instant on the logger clock (GGA and VTG follow at 9600 baud)",
            "stamp_jitter_s": 0.002, "baud": 9600,
            "first_fix_s": rd(fd.clock.first_fix_s, 6),
            "position_error": format!("Gauss-Markov per axis, sd {} m, tau {} s", cfg.wander.sd_m, cfg.wander.tau_s),
            "wander_sd_m": cfg.wander.sd_m, "wander_tau_s": cfg.wander.tau_s,
            "drive_order": cfg.drive_order.name(),
            "speed_source": match cfg.gps_speed { crate::config::GpsSpeed::Doppler => "doppler", crate::config::GpsSpeed::Positions => "positions" },
            "speed_sd_mps": 0.05,
            "antenna_behind_front_axle_m": ANTENNA_BEHIND_FRONT_M,
            "lane_offset_right_m": LANE_OFFSET_M,
            "outages": cfg.gps_outages.iter().map(|s| json!({"t_s": s.t_s, "dur_s": s.dur_s})).collect::<Vec<_>>(),
            "damaged_fraction": cfg.damaged_fraction,
            "final_antenna_x_m": rd(last_pose.0, 3),
        },
        "road": {
            "profile": "ISO 8608 paper Eq. 6, n0 = 0.1 cycles/m, terms up to the grid's Nyquist",
            "grid_dx_m": super::profile::DX_M,
            "plain_fft_points": 1u64 << 19,
            "plain_k_by_gap": sc.plain_k,
            "bump_road_k": BUMP_ROAD_K,
            "crossing_surface": "own Eq. 6 profile per lane, period = window length (dn = 1/window), true k; the road on each side graded over 10 m (half-cosine) to meet its level, so the approaches are flush; a panel level step only where panel_m says",
            "lanes": "lane 0 driven with increasing street x (forward), lane 1 in reverse; rails and bumps span both",
            "street_length_m": sc.street.length_m,
        },
        "severity_k": Value::Object(sev),
        "places": (0..sc.places.len()).map(|i| place_json(fd, i)).collect::<Vec<_>>(),
        "passes": passes,
        "partial_passes": partial,
        "logger": {
            "dropouts": cfg.dropouts.iter().map(|s| json!({"t_s": s.t_s, "dur_s": s.dur_s})).collect::<Vec<_>>(),
            "power_cut_s": cfg.power_cut_s,
            "late_start_s": fd.t_offset_s,
            "stop_on": cfg.stop_on.map(|p| sc.places[p].id.clone()),
            "uturn_in": cfg.uturn_in.map(|p| sc.places[p].id.clone()),
            "power_cut": cut.map(|c| json!({
                "requested_s": c.requested_s, "mcap_bytes_kept": c.byte_offset,
                "complete_chunks": c.complete_chunks,
                "last_complete_chunk_end_s": c.last_complete_chunk_end_s.map(|t| rd(t, 6)),
                "first_lost_accel_s": c.first_lost_accel_s.map(|t| rd(t, 6)),
                "samples_kept": c.samples_kept,
                "last_sample_readable_s": c.last_sample_readable_s.map(|t| rd(t, 6)),
                "note": "the MCAP file only; the CSV pair is written whole",
            })),
        },
    });
    // only where the metadata has it, so Table 2's days keep their truth
    if let Some(kg) = cfg.masses.metadata(cfg.masses_recorded).1 {
        v["vehicle"]["curb_weight_kg_in_metadata"] = json!(kg);
    }
    v
}

/// Pretty JSON text with a final newline.
pub fn json_text(v: &Value) -> String {
    let mut s = serde_json::to_string_pretty(v).expect("json");
    s.push('\n');
    s
}

/// The files of a capture named `name` in `dir` for a format.
pub fn capture_files(dir: &Path, name: &str, format: Format) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if matches!(format, Format::Mcap | Format::Both) {
        v.push(dir.join(format!("{name}.mcap")));
    }
    if matches!(format, Format::Csv | Format::Both) {
        v.push(dir.join(format!("{name}.accel.csv")));
        v.push(dir.join(format!("{name}.gps.nmea")));
    }
    v
}
