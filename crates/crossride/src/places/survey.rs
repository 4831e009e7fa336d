//! From a capture and a catalogue to the list of passes with their comfort
//! figures ([`analyze`], [`PassRecord`], [`CaptureSummary`], [`PassConfig`]).
//!
//! Steps: decode and gate the fixes ([`crate::track`]); detect passes
//! ([`super::detect()`]); align each window on the floor accelerometer (the
//! seat's when there is no floor) over a wide search ([`super::align()`]); fit latency and constant shift over the
//! capture ([`super::latency`]); align again in a narrow search about the
//! prediction; apply the model to passes that did not align; weight the
//! whole record (ISO 2631-1 Wk, [`crate::comfort`]; below twice Wk's band
//! limit in the frequency domain up to the Nyquist frequency) and take the
//! metrics over each window. A capture without a seat channel gets its seat
//! figures from [`PassConfig::seat_model`] driven by the measured floor,
//! flagged `seat_from_floor_model`.

use super::align::{align, AlignConfig, Alignment, DistanceFn, Series};
use super::catalog::{Catalog, PlaceKind};
use super::detect::{closest_m, detect, Candidate, DetectConfig, Direction};
use super::latency::{estimate, LatencyModel, PassObs, PlaceGeom, Prediction, Query, Wander};
use super::record::{PassFlag, PassStatus, PlaceType, RejectReason, SeatSource, SpeedSource};
use crate::capture::damage::{totals, DamageEntry, DamageTotals};
use crate::capture::{nmea, Capture, ChannelName};
use crate::comfort::classes::ComfortClass;
use crate::comfort::{fft, metrics, SeatModel, Sos, Weighting};
use crate::track::{GateConfig, GpsFix, Track};
use rayon::prelude::*;
use serde::Serialize;

/// Configuration of the whole pass analysis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PassConfig {
    /// Fix gating.
    pub gate: GateConfig,
    /// Pass detection.
    pub detect: DetectConfig,
    /// Alignment search.
    pub align: AlignConfig,
    /// The seat on its cushion, for the seat figures of a capture that has
    /// only a floor channel (None: such passes are `no_seat_channel`).
    pub seat_model: Option<SeatModel>,
}

/// A value with its 95 % confidence interval (null when not estimable).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Estimate {
    /// Value.
    pub value: Option<f64>,
    /// `[lo, hi]`.
    pub ci95: Option<[f64; 2]>,
}

/// One pass through one place.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PassRecord {
    /// Capture source.
    pub capture: String,
    /// Catalogue id of the place.
    pub place_id: String,
    /// `crossing` or `bump`.
    pub kind: PlaceType,
    /// `forward` (along the road bearing) or `backward`.
    pub direction: Direction,
    /// Logger time of the front wheel entering the window, s.
    pub t_start_s: Option<f64>,
    /// Logger time of the front wheel leaving it, s.
    pub t_end_s: Option<f64>,
    /// Pass speed, km/h.
    pub speed_kmh: Option<f64>,
    /// `rails`, `bump` (edge spacing) or `gps`.
    pub speed_source: SpeedSource,
    /// Mean GPS speed over the window, km/h.
    pub speed_gps_kmh: Option<f64>,
    /// Speed from the alignment (edge spacing), km/h.
    pub speed_align_kmh: Option<f64>,
    /// Seat a_wz (Wk r.m.s. over the window), m/s² (`_mps2`).
    #[serde(rename = "awz_seat")]
    pub awz_seat_mps2: Option<f64>,
    /// Floor a_w (Wk r.m.s.), m/s² (`_mps2`).
    #[serde(rename = "aw_floor")]
    pub aw_floor_mps2: Option<f64>,
    /// Seat VDV over the window, m/s^1.75 (`_m_s175`).
    #[serde(rename = "vdv_seat")]
    pub vdv_seat_m_s175: Option<f64>,
    /// Seat MTVV (1 s running r.m.s.; the window's r.m.s. if shorter), m/s²
    /// (`_mps2`).
    #[serde(rename = "mtvv_seat")]
    pub mtvv_seat_mps2: Option<f64>,
    /// Seat crest factor.
    pub crest_seat: Option<f64>,
    /// ISO 2631-1 reaction class of `awz_seat_mps2` (the paper's crisp bounds).
    pub comfort: Option<ComfortClass>,
    /// `ok` or `rejected`.
    pub status: PassStatus,
    /// Why rejected (null when ok): `u_turn_in_window`, `stopped_in_window`,
    /// `window_outside_gps_track`, `window_outside_record`,
    /// `dropout_in_window`, `gps_gap_and_no_alignment`, `window_too_short`,
    /// `bad_sample_rate`, `metric_not_finite`, `no_seat_channel`
    /// (docs/passes.md).
    pub reason: Option<RejectReason>,
    /// `clipped`, `gps_gap`, `dropout`, `unsteady_speed`, `weak_alignment`,
    /// `speed_uncertain`, `awz_uncertain`, `damaged_input` (the window, or
    /// the GPS-only window when there is no other, overlaps the logger time
    /// of an entry of the capture's damage ledger: samples in it were lost
    /// or are suspect; a lost sample splits the record, so such a pass is
    /// also rejected as a dropout, while a suspect one is measured).
    pub flags: Vec<PassFlag>,
    /// Shift applied to the GPS window, m along the drive (positive: the
    /// GPS placed the window late).
    pub alignment_shift_m: Option<f64>,
    /// Normalised correlation of the alignment (1 = perfect).
    pub alignment_rho: Option<f64>,
    /// GPS-only window start (latency not removed), s.
    pub t_start_gps_s: Option<f64>,
    /// Predicted standard uncertainty of `speed_kmh`, % (see
    /// [`SpeedNoise`]: the speed wanders where nothing marks the window).
    pub speed_sd_pct: Option<f64>,
    /// Predicted standard uncertainty of `awz_seat_mps2` from the window ends'
    /// uncertainty, %.
    pub awz_sd_pct: Option<f64>,
}

/// Per-capture results.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct CaptureSummary {
    /// Capture source.
    pub capture: String,
    /// GPS output latency.
    pub gps_latency_s: Estimate,
    /// Speed-independent shift (antenna position + catalogue), m.
    pub constant_shift_m: Option<f64>,
    /// The receiver's position wander as the passes show it (null when too
    /// few passes aligned).
    pub gps_wander: Option<Wander>,
    /// The latency model (null when too few passes aligned).
    pub latency_fit: Option<LatencyModel>,
    /// Accepted / refused fixes.
    pub fixes_accepted: usize,
    /// Refused fixes.
    pub fixes_rejected: usize,
    /// GPS gaps.
    pub gps_gaps: usize,
    /// Passes found (ok + rejected).
    pub passes: usize,
    /// The driver's speed wander and the GPS speed noise, as estimated.
    pub speed_noise: Option<SpeedNoise>,
    /// Why no pass could be searched at all, if so.
    pub error: Option<String>,
    /// The capture's damage ledger ([`crate::capture::damage`]), entries
    /// without a logger time included (empty when the capture could not
    /// be read).
    pub damage: Vec<DamageEntry>,
    /// The ledger's totals.
    pub damage_totals: DamageTotals,
    /// Passes flagged `damaged_input`.
    pub passes_damaged_input: usize,
    /// Where the seat figures come from: `measured`, `floor_model` (no
    /// seat channel: the seat model driven by the floor) or `none`.
    pub seat_source: SeatSource,
    /// The channel the windows were aligned on (`floor`, or `seat` when
    /// there is no floor; null without an accelerometer).
    pub alignment_channel: Option<ChannelName>,
    /// The Nyquist frequency, Hz, when it is below Wk's band limit (100
    /// Hz): every figure misses what lies above it (docs/comfort.md).
    pub bandwidth_limited_hz: Option<f64>,
    /// Closest the track came to each catalogue place, m, in catalogue
    /// order (None without a track). Not serialised: [`unreached`] turns it
    /// into the report's list of places no pass reached.
    #[serde(skip)]
    pub closest_m: Vec<Option<f64>>,
    /// The capture's `logger_start_utc`, ms since the Unix epoch: logger
    /// time 0 as UTC on the logger's clock, so that a pass's window has a
    /// date (the Parquet pass table's `t_start_utc`). None when unreadable,
    /// or when a foreign source had no UTC time and the start is a
    /// placeholder. Not serialised: the JSON outputs stay as they were.
    #[serde(skip)]
    pub logger_start_utc_ms: Option<i64>,
}

impl CaptureSummary {
    /// The ledger's totals as one phrase: entries, samples lost, suspect.
    pub fn damage_phrase(&self) -> String {
        let c = self;
        let t = &c.damage_totals;
        let mut lost = format!("{} samples lost", t.samples_lost_exact);
        if t.samples_lost_at_most > 0 {
            lost += &format!(" (and at most {} more)", t.samples_lost_at_most);
        }
        if t.unknown > 0 {
            lost += &format!(", {} entries of unknown cost", t.unknown);
        }
        format!(
            "{} entries, {lost}, {} suspect",
            c.damage.len(),
            t.samples_suspect
        )
    }
}

/// How well a pass's speed and window ends are known where nothing in the
/// floor signal marks them: the car's speed wanders like a random walk of
/// diffusion `wander_m2ps3` (m²/s³) about the driver's target, and each GPS
/// speed has variance `gps_var_m2ps2`. Both are estimated per capture from
/// the GPS speeds around the crossing passes (the driver holds a target
/// there): for a random walk sampled each second with white noise,
/// `E[Δv²] = 2r + D` and `E[(Δ²v)²] = 6r + 2D`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SpeedNoise {
    /// Speed diffusion D, m²/s³.
    pub wander_m2ps3: f64,
    /// GPS speed variance r, m²/s².
    pub gps_var_m2ps2: f64,
    /// Fix triples used (0: the defaults).
    pub triples: usize,
}

impl Default for SpeedNoise {
    /// A driver holding a target within about ±0.15 m/s over 3 s
    /// (D = 2σ²/τ), GPS speed σ 0.05 m/s.
    fn default() -> Self {
        SpeedNoise {
            wander_m2ps3: 0.015,
            gps_var_m2ps2: 0.0025,
            triples: 0,
        }
    }
}

/// Window-edge placement error of the groove fit itself, m.
const EDGE_FLOOR_M: f64 = 0.015;

impl SpeedNoise {
    /// Standard error of a window end extrapolated `h_s` beyond the last
    /// marked point (the integral of a random walk: `D h³/3`), m.
    pub fn extrapolation_sd_m(&self, h_s: f64) -> f64 {
        (self.wander_m2ps3 * h_s.max(0.0).powi(3) / 3.0 + EDGE_FLOOR_M * EDGE_FLOOR_M).sqrt()
    }

    /// Standard error of a mean GPS speed over `t_s`, m/s: noise averaged
    /// over the fixes that shape it, plus the wander between fixes.
    pub fn gps_mean_sd_mps(&self, t_s: f64) -> f64 {
        let t = t_s.max(0.1);
        (self.gps_var_m2ps2 / (t + 1.0) + self.wander_m2ps3 / (12.0 * t)).sqrt()
    }
}

/// Estimate [`SpeedNoise`] from the fixes within the hold zone of each
/// pass (25 m before to 4 m after the GPS window). Defaults when fewer than
/// 20 fix triples qualify or the estimate is not positive.
fn speed_noise(track: &Track, zones: &[(f64, f64)]) -> SpeedNoise {
    let fx = &track.fixes;
    let (mut s1, mut s2, mut n) = (0.0, 0.0, 0usize);
    for k in 1..fx.len().saturating_sub(1) {
        let (a, b, c) = (&fx[k - 1], &fx[k], &fx[k + 1]);
        let steady = |x: f64, y: f64| (x - y - 1.0).abs() < 0.1;
        if !(steady(b.t_s, a.t_s) && steady(c.t_s, b.t_s)) {
            continue;
        }
        if !zones.iter().any(|&(lo, hi)| a.t_s >= lo && c.t_s <= hi) {
            continue;
        }
        s1 += 0.5 * ((c.speed_mps - b.speed_mps).powi(2) + (b.speed_mps - a.speed_mps).powi(2));
        s2 += (c.speed_mps - 2.0 * b.speed_mps + a.speed_mps).powi(2);
        n += 1;
    }
    if n < 20 {
        return SpeedNoise::default();
    }
    let (v1, v2) = (s1 / n as f64, s2 / n as f64);
    let d = 3.0 * v1 - v2;
    let r = 0.5 * (v1 - d);
    if !(d > 0.0 && r > 0.0) {
        return SpeedNoise::default();
    }
    SpeedNoise {
        wander_m2ps3: d,
        gps_var_m2ps2: r,
        triples: n,
    }
}

impl CaptureSummary {
    /// A summary of `capture` before anything was found: no latency, no
    /// passes, no error.
    pub fn empty(capture: &str) -> Self {
        CaptureSummary {
            capture: capture.into(),
            gps_latency_s: Estimate {
                value: None,
                ci95: None,
            },
            constant_shift_m: None,
            gps_wander: None,
            latency_fit: None,
            fixes_accepted: 0,
            fixes_rejected: 0,
            gps_gaps: 0,
            passes: 0,
            speed_noise: None,
            error: None,
            damage: Vec::new(),
            damage_totals: DamageTotals::default(),
            passes_damaged_input: 0,
            seat_source: SeatSource::None,
            alignment_channel: None,
            bandwidth_limited_hz: None,
            closest_m: Vec::new(),
            logger_start_utc_ms: None,
        }
    }
}

/// The whole result, as `crossride passes --json` prints it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PassReport {
    /// Every pass of every capture.
    pub passes: Vec<PassRecord>,
    /// Every capture.
    pub captures: Vec<CaptureSummary>,
    /// Every catalogue place that no pass reached, with the closest the
    /// drive came to it.
    pub unreached: Vec<Unreached>,
}

impl PassReport {
    /// What makes the result partial, in every front end's words: the
    /// captures whose passes could not be searched (their error), and those
    /// whose damage ledger has an entry that cost data (a ledger entry that
    /// cost nothing, a damaged summary replaced by a scan, is listed in the
    /// ledger but is not a loss).
    pub fn problems(&self) -> (Vec<String>, Vec<String>) {
        let unsearched = self
            .captures
            .iter()
            .filter_map(|c| c.error.as_ref().map(|e| format!("{}: {e}", c.capture)))
            .collect();
        let damaged = self
            .captures
            .iter()
            .filter(|c| c.damage.iter().any(|e| e.costs()))
            .map(|c| {
                format!(
                    "{}: input damaged: {}; {} passes flagged damaged_input",
                    c.capture,
                    c.damage_phrase(),
                    c.passes_damaged_input
                )
            })
            .collect();
        (unsearched, damaged)
    }
}

/// A catalogue place no pass went through.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unreached {
    /// Catalogue id.
    pub place_id: String,
    /// `crossing` or `bump`.
    pub kind: PlaceType,
    /// Smallest distance from the place's point to any capture's GPS
    /// track, m (null when no capture has a track).
    pub closest_m: Option<f64>,
    /// The capture that came closest.
    pub capture: Option<String>,
}

/// The places of `catalog` that no pass (accepted or rejected) reached,
/// in catalogue order, each with the closest approach over `captures`
/// (their [`CaptureSummary::closest_m`]).
pub fn unreached(
    catalog: &Catalog,
    passes: &[PassRecord],
    captures: &[CaptureSummary],
) -> Vec<Unreached> {
    catalog
        .places
        .iter()
        .enumerate()
        .filter(|(_, pl)| !passes.iter().any(|p| p.place_id == pl.id))
        .map(|(i, pl)| {
            let best = captures
                .iter()
                .filter_map(|c| Some((c.closest_m.get(i).copied().flatten()?, &c.capture)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            Unreached {
                place_id: pl.id.clone(),
                kind: pl.place_type(),
                closest_m: best.map(|b| b.0),
                capture: best.map(|b| b.1.clone()),
            }
        })
        .collect()
}

/// A block weighted (the record's own samples stay in the capture); a
/// channel the capture lacks is empty.
struct Signals<'a> {
    t0_s: f64,
    block: &'a crate::capture::Block,
    seat_w: Vec<f64>,
    floor_w: Vec<f64>,
}

/// Where the seat figures come from, given the channels and the model.
fn seat_source(cap: &Capture, model: Option<&SeatModel>) -> SeatSource {
    match (&cap.seat, &cap.floor, model) {
        (Some(_), _, _) => SeatSource::Measured,
        (None, Some(_), Some(_)) => SeatSource::FloorModel,
        _ => SeatSource::None,
    }
}

/// The channel the windows are aligned on: the floor, whose rail hits the
/// seat cushion has not smoothed, else the seat.
fn alignment_channel(cap: &Capture) -> Option<(ChannelName, &crate::capture::Sensor)> {
    match (&cap.floor, &cap.seat) {
        (Some(f), _) => Some((ChannelName::Floor, f)),
        (None, Some(s)) => Some((ChannelName::Seat, s)),
        _ => None,
    }
}

fn signals<'a>(
    cap: &'a Capture,
    rate_hz: f64,
    source: SeatSource,
    model: Option<&SeatModel>,
) -> Vec<Signals<'a>> {
    let wk = Weighting::wk();
    // At a rate that covers Wk's band, the IIR; below it the weighting's
    // own response up to Nyquist (an IIR's bilinear map would fold the band
    // above Nyquist onto the band below); below a quarter of the band limit
    // nothing (the passes are `bad_sample_rate`).
    let sos = Sos::try_design(&wk, rate_hz).ok();
    let by_fft = wk.band_limited_hz(rate_hz).is_some() && rate_hz >= wk.least_rate_hz();
    let seat_filter = model.and_then(|m| m.sos(rate_hz).ok());
    let mps2 = |s: &Option<crate::capture::Sensor>, v: &[f64]| -> Vec<f64> {
        s.as_ref()
            .map_or(Vec::new(), |s| v.iter().map(|&x| s.to_mps2(x)).collect())
    };
    cap.blocks
        .iter()
        .map(|b| {
            let mut fw = mps2(&cap.floor, &b.floor_v);
            let mut sw = match source {
                SeatSource::Measured => mps2(&cap.seat, &b.seat_v),
                SeatSource::FloorModel => match &seat_filter {
                    Some(f) => f.sosfilt_settled(&fw),
                    None => vec![f64::NAN; fw.len()],
                },
                SeatSource::None => Vec::new(),
            };
            if by_fft {
                (sw, fw) = fft::weight_fft_pair(&wk, &sw, &fw, rate_hz);
            } else {
                match &sos {
                    Some(sos) if sw.len() == fw.len() => sos.filter_pair_settled(&mut sw, &mut fw),
                    Some(sos) => {
                        sw = sos.sosfilt_settled(&sw);
                        fw = sos.sosfilt_settled(&fw);
                    }
                    None => {
                        sw.fill(f64::NAN);
                        fw.fill(f64::NAN);
                    }
                }
            }
            Signals {
                t0_s: b.t0_s,
                block: b,
                seat_w: sw,
                floor_w: fw,
            }
        })
        .collect()
}

/// The block holding logger time `t_s`.
fn block_at(sig: &[Signals], t_s: f64, rate_hz: f64) -> Option<usize> {
    sig.iter()
        .position(|b| t_s >= b.t0_s && t_s <= b.t0_s + (b.block.len() as f64 - 1.0) / rate_hz)
}

/// Working state of one pass.
struct Work {
    cand: Candidate,
    v_gps: Option<f64>,
    first: Option<Alignment>,
    final_al: Option<Alignment>,
    shift_m: Option<f64>,
    t_start: Option<f64>,
    t_end: Option<f64>,
    speed: Option<(f64, SpeedSource)>,
    flags: Vec<PassFlag>,
    problem: Option<RejectReason>,
    is_bump: bool,
    dir_en: (f64, f64),
    /// Relative standard uncertainty of the speed, and of the window start
    /// and end along the road (m).
    uncertainty: Option<(f64, f64, f64)>,
}

/// The capture's GPS track: its NMEA decoded, gated and put on the logger
/// clock.
///
/// # Errors
/// [`crate::track::TrackError`] when too few fixes survive or no clock exists.
pub fn track_of(cap: &Capture, gate: &GateConfig) -> Result<Track, crate::track::TrackError> {
    let report = nmea::decode(&cap.nmea);
    let fixes: Vec<GpsFix> = report.fixes.iter().map(GpsFix::from).collect();
    let start = chrono::DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .ok()
        .map(|d| d.with_timezone(&chrono::Utc));
    Track::build(&fixes, gate, start)
}

/// The capture's `logger_start_utc` as ms since the Unix epoch, unless a
/// foreign source gave no UTC time (its start is then a placeholder date).
fn logger_start_ms(cap: &Capture) -> Option<i64> {
    if cap.origin.as_ref().is_some_and(|o| !o.start_utc_known) {
        return None;
    }
    chrono::DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .ok()
        .map(|d| d.timestamp_millis())
}

/// Analyse one capture against the catalogue.
pub fn analyze(
    cap: &Capture,
    catalog: &Catalog,
    cfg: &PassConfig,
) -> (Vec<PassRecord>, CaptureSummary) {
    let mut summary = CaptureSummary::empty(&cap.source);
    // The ledger goes with the summary even when no pass can be searched:
    // the damage may be why.
    summary.damage = cap.damage.clone();
    summary.damage_totals = totals(&cap.damage);
    summary.logger_start_utc_ms = logger_start_ms(cap);
    let track = match track_of(cap, &cfg.gate) {
        Ok(t) => t,
        Err(e) => {
            summary.error = Some(e.to_string());
            return (Vec::new(), summary);
        }
    };
    summary.closest_m = catalog
        .places
        .iter()
        .map(|p| closest_m(&track, p))
        .collect();
    summary.fixes_accepted = track.fixes.len();
    summary.fixes_rejected = track.rejected.len();
    summary.gps_gaps = track.gaps.len();
    let rate = cap.rate_hz();
    let model = cfg.seat_model.as_ref();
    summary.seat_source = seat_source(cap, model);
    summary.bandwidth_limited_hz = Weighting::wk().band_limited_hz(cap.meta.sample_rate_hz);
    let Some(chan) = alignment_channel(cap) else {
        summary.error = Some("the capture has no accelerometer channel".into());
        return (Vec::new(), summary);
    };
    summary.alignment_channel = Some(chan.0);
    let sig = signals(cap, rate, summary.seat_source, model);
    let mut work: Vec<Work> = Vec::new();
    for (i, place) in catalog.places.iter().enumerate() {
        for cand in detect(&track, i, place, &cfg.detect) {
            work.push(Work {
                is_bump: matches!(place.kind, PlaceKind::Bump(_)),
                dir_en: {
                    let (b, sg) = (
                        place.road_bearing_deg.to_radians(),
                        if cand.direction == Direction::Forward {
                            1.0
                        } else {
                            -1.0
                        },
                    );
                    (sg * b.sin(), sg * b.cos())
                },
                v_gps: cand.speed_mps,
                problem: cand.problem,
                cand,
                first: None,
                final_al: None,
                shift_m: None,
                t_start: None,
                t_end: None,
                speed: None,
                flags: Vec::new(),
                uncertainty: None,
            });
        }
    }
    work.sort_by(|a, b| {
        let ta = a.cand.t_start_s.unwrap_or(f64::INFINITY);
        ta.total_cmp(&b.cand.t_start_s.unwrap_or(f64::INFINITY))
    });
    // Wide search: up to 2.5 s of latency, 12 m of constant shift. Passes
    // are independent: align them in parallel.
    work.par_iter_mut()
        .filter(|w| w.problem.is_none())
        .for_each(|w| {
            let (Some(tg), Some(v)) = (w.cand.t_start_s, w.v_gps) else {
                return;
            };
            let place = &catalog.places[w.cand.place];
            w.first = align_in(
                chan,
                &sig,
                rate,
                place,
                v,
                &|t| track.at(t).map(|p| p.s_m),
                tg - 2.5 - 12.0 / v,
                tg + 12.0 / v,
                &cfg.align,
            );
        });
    let zones: Vec<(f64, f64)> = work
        .iter()
        .filter_map(|w| {
            let (a, b, v) = (w.cand.t_start_s?, w.cand.t_end_s?, w.v_gps?);
            Some((a - 25.0 / v, b + 4.0 / v))
        })
        .collect();
    let noise = speed_noise(&track, &zones);
    let geom = geometry(catalog, &track);
    let first = estimate(
        &obs_of(&work, &track, |w| w.first),
        &geom,
        noise.gps_var_m2ps2,
    );
    // Narrow search about the model's prediction (the pass's own wide
    // alignment left out of it).
    if let Some(m) = &first {
        work.par_iter_mut()
            .enumerate()
            .filter(|(_, w)| w.problem.is_none())
            .for_each(|(i, w)| {
                let (Some(pred), Some(v)) = (predict(m, i, w, &track, &geom), w.v_gps) else {
                    return;
                };
                let place = &catalog.places[w.cand.place];
                let d = (NARROW_FLOOR_M + 3.0 * pred.sd_m.max(0.1)) / v;
                let t_pred = pred.t_s;
                let distance = |t: f64| track.at(t + m.odometer_lag()).map(|p| p.s_m);
                let near = |a: &Alignment| !a.weak && (a.t_start_s - t_pred).abs() <= d;
                w.final_al = align_in(
                    chan,
                    &sig,
                    rate,
                    place,
                    v,
                    &distance,
                    t_pred - d,
                    t_pred + d,
                    &cfg.align,
                )
                .filter(|a| !a.weak)
                .or_else(|| {
                    // A narrow search has little background to stand out
                    // of: when it calls the peak weak, the wide search
                    // decides again, now on the latency-corrected drive
                    // distance (the speed's shape through the window).
                    let tg = w.cand.t_start_s?;
                    align_in(
                        chan,
                        &sig,
                        rate,
                        place,
                        v,
                        &distance,
                        tg - 2.5 - 12.0 / v,
                        tg + 12.0 / v,
                        &cfg.align,
                    )
                    .filter(near)
                })
                .or(w.first.filter(near));
            });
    } else {
        work.iter_mut()
            .for_each(|w| w.final_al = w.first.filter(|a| !a.weak));
    }
    let model = estimate(
        &obs_of(&work, &track, |w| w.final_al),
        &geom,
        noise.gps_var_m2ps2,
    )
    .or(first);
    if let Some(m) = &model {
        summary.gps_latency_s = Estimate {
            value: Some(m.latency_s),
            ci95: Some(m.ci95_s),
        };
        summary.constant_shift_m = Some(m.constant_m);
        summary.gps_wander = Some(m.wander);
    }
    summary.speed_noise = Some(noise);
    let mut out = Vec::with_capacity(work.len());
    for (i, mut w) in work.into_iter().enumerate() {
        let place = &catalog.places[w.cand.place];
        let pred = match (&model, &w.final_al) {
            (Some(m), None) => predict(m, i, &w, &track, &geom),
            _ => None,
        };
        place_window(&mut w, &place.kind, pred);
        w.uncertainty = uncertainty(&w, place, &noise, pred);
        out.push(record(
            cap,
            catalog,
            &sig,
            rate,
            &mut w,
            cfg,
            summary.seat_source,
        ));
    }
    summary.latency_fit = model;
    summary.passes = out.len();
    summary.passes_damaged_input = out
        .iter()
        .filter(|p| p.flags.contains(&PassFlag::DamagedInput))
        .count();
    (out, summary)
}

#[allow(clippy::too_many_arguments)]
fn align_in(
    (channel, sensor): (ChannelName, &crate::capture::Sensor),
    sig: &[Signals],
    rate_hz: f64,
    place: &super::catalog::Place,
    v_mps: f64,
    distance: DistanceFn,
    lo_s: f64,
    hi_s: f64,
    cfg: &AlignConfig,
) -> Option<Alignment> {
    let b = block_at(sig, 0.5 * (lo_s + hi_s), rate_hz).or_else(|| block_at(sig, hi_s, rate_hz))?;
    let blk = sig[b].block;
    // Convert only the stretch the search needs: search, window, ringing.
    let span = place.window_m() / (0.9 * v_mps) + 2.0;
    let i0 = ((lo_s - 2.0 - blk.t0_s) * rate_hz).floor().max(0.0) as usize;
    let v = match channel {
        ChannelName::Floor => &blk.floor_v,
        ChannelName::Seat => &blk.seat_v,
    };
    let i1 = (((hi_s + span - blk.t0_s) * rate_hz).ceil().max(0.0) as usize).min(v.len());
    if i1 <= i0 {
        return None;
    }
    // The seat's own record when there is no floor: the cushion has
    // smoothed the rail edges (its derivative, which has the floor's
    // shape above the seat's resonance, is lost in the sensor's noise
    // there: tried on the bundled day, every window came out weak).
    let x: Vec<f64> = v[i0..i1].iter().map(|&u| sensor.to_mps2(u)).collect();
    let s = Series {
        t0_s: blk.t0_s + i0 as f64 / rate_hz,
        rate_hz,
        x: &x,
    };
    align(&s, place, v_mps, Some(distance), lo_s, hi_s, cfg)
}

/// Half-width of the narrow search beyond three standard errors of the
/// prediction, m: about a groove spacing, so the search still sees which
/// groove is which.
const NARROW_FLOOR_M: f64 = 0.3;

/// Each place's centre, bearing and window in the track's frame.
fn geometry(catalog: &Catalog, track: &Track) -> Vec<PlaceGeom> {
    catalog
        .places
        .iter()
        .map(|p| PlaceGeom {
            centre_en: track.frame.to_en(p.lat_deg, p.lon_deg),
            bearing_deg: p.road_bearing_deg,
            window_m: p.window_m(),
        })
        .collect()
}

/// The stretch of the track (between GPS gaps) a logger time falls in.
fn segment(track: &Track, t_s: f64) -> usize {
    track.gaps.iter().filter(|g| g.to_s <= t_s).count()
}

/// The strongly aligned passes as the latency model's observations.
fn obs_of(work: &[Work], track: &Track, get: impl Fn(&Work) -> Option<Alignment>) -> Vec<PassObs> {
    work.iter()
        .enumerate()
        .filter_map(|(id, w)| {
            let a = get(w).filter(|a| !a.weak)?;
            let v = if w.is_bump { w.v_gps? } else { a.speed_mps };
            Some(PassObs {
                id,
                t_s: a.t_start_s,
                t_gps_s: w.cand.t_start_s?,
                speed_mps: v,
                place: w.cand.place,
                forward: w.cand.direction == Direction::Forward,
                u_en: w.dir_en,
                odometer_m: track.at(a.t_start_s)?.s_m,
                segment: segment(track, a.t_start_s),
            })
        })
        .collect()
}

/// Where the model puts pass `id`'s window start.
fn predict(
    m: &LatencyModel,
    id: usize,
    w: &Work,
    track: &Track,
    geom: &[PlaceGeom],
) -> Option<Prediction> {
    let t_gps_s = w.cand.t_start_s?;
    m.predict_start(
        &Query {
            id,
            place: w.cand.place,
            forward: w.cand.direction == Direction::Forward,
            u_en: w.dir_en,
            t_gps_s,
            speed_mps: w.v_gps?,
            segment: segment(track, t_gps_s),
        },
        track,
        geom,
    )
}

/// Final window start and speed: the alignment when strong, else the
/// latency model's prediction, else GPS alone.
fn place_window(w: &mut Work, kind: &PlaceKind, pred: Option<Prediction>) {
    let (Some(tg), Some(vg)) = (w.cand.t_start_s, w.v_gps) else {
        return;
    };
    if let Some(a) = w.final_al {
        // A bump's shape fixes its speed only to about 1 %: keep the GPS's.
        let (v, src) = match kind {
            PlaceKind::Crossing(_) => (a.speed_mps, SpeedSource::Rails),
            PlaceKind::Bump(_) => (vg, SpeedSource::Gps),
        };
        w.t_start = Some(a.t_start_s);
        w.t_end = Some(a.t_end_s);
        w.speed = Some((v, src));
        w.shift_m = Some(v * (tg - a.t_start_s));
        return;
    }
    w.flags.push(PassFlag::WeakAlignment);
    let shift = pred.map_or(0.0, |p| vg * (tg - p.t_s));
    w.t_start = Some(tg - shift / vg);
    w.t_end = w.cand.t_end_s.map(|t| t - shift / vg);
    w.speed = Some((vg, SpeedSource::Gps));
    w.shift_m = Some(shift);
}

/// Where the window's ends and speed rest on extrapolation: relative
/// speed uncertainty and the start's and end's uncertainty along the road.
/// Aligned crossings: the rails mark the middle, the ends lie the approach
/// length beyond them. Bumps: the template places the start (about 5 cm),
/// the speed is the GPS's. Otherwise the latency model's residual.
fn uncertainty(
    w: &Work,
    place: &super::catalog::Place,
    noise: &SpeedNoise,
    pred: Option<Prediction>,
) -> Option<(f64, f64, f64)> {
    let (v, src) = w.speed?;
    let len = place.window_m();
    let gps_rel = noise.gps_mean_sd_mps(len / v) / v;
    if w.final_al.is_none() {
        let sd = pred.map_or(3.0, |p| p.sd_m.max(EDGE_FLOOR_M));
        return Some((gps_rel, sd, (sd * sd + (len * gps_rel).powi(2)).sqrt()));
    }
    if src == SpeedSource::Rails {
        let rails = place.rails_m();
        let (first, last) = (rails.first()?, rails.last()?);
        let fit = w.final_al.map_or([0.0, 0.0], |a| a.fit_sd_m);
        let s0 = noise.extrapolation_sd_m(first / v).hypot(fit[0]);
        let s1 = noise.extrapolation_sd_m((len - last) / v).hypot(fit[1]);
        return Some((s0.hypot(s1) / len, s0, s1));
    }
    let s0 = 0.05;
    Some((gps_rel, s0, s0.hypot(len * gps_rel)))
}

fn record(
    cap: &Capture,
    catalog: &Catalog,
    sig: &[Signals],
    rate_hz: f64,
    w: &mut Work,
    cfg: &PassConfig,
    seat: SeatSource,
) -> PassRecord {
    let place = &catalog.places[w.cand.place];
    let mut r = PassRecord {
        capture: cap.source.clone(),
        place_id: place.id.clone(),
        kind: place.place_type(),
        direction: w.cand.direction,
        t_start_s: None,
        t_end_s: None,
        speed_kmh: None,
        speed_source: SpeedSource::Gps,
        speed_gps_kmh: w.v_gps.map(|v| v * 3.6),
        speed_align_kmh: w.final_al.map(|a| a.speed_mps * 3.6),
        awz_seat_mps2: None,
        aw_floor_mps2: None,
        vdv_seat_m_s175: None,
        mtvv_seat_mps2: None,
        crest_seat: None,
        comfort: None,
        status: PassStatus::Ok,
        reason: w.problem,
        flags: Vec::new(),
        alignment_shift_m: w.shift_m,
        alignment_rho: w.final_al.or(w.first).map(|a| a.rho),
        t_start_gps_s: w.cand.t_start_s,
        speed_sd_pct: None,
        awz_sd_pct: None,
    };
    if w.cand.gps_gap {
        w.flags.push(PassFlag::GpsGap);
    }
    if let Some((lo, hi)) = w.cand.speed_range_mps {
        if hi - lo > cfg.detect.unsteady_rel * 0.5 * (hi + lo) {
            w.flags.push(PassFlag::UnsteadySpeed);
        }
    }
    if let (Some(t0), Some(t1), Some((v, src))) = (w.t_start, w.t_end, w.speed) {
        r.t_start_s = Some(t0);
        r.t_end_s = Some(t1);
        r.speed_kmh = Some(v * 3.6);
        r.speed_source = src;
        if let Some((rel, _, _)) = w.uncertainty {
            r.speed_sd_pct = Some(100.0 * rel);
            if 3.0 * rel > SPEED_TARGET {
                w.flags.push(PassFlag::SpeedUncertain);
            }
        }
        if r.reason.is_none() && seat == SeatSource::None {
            // one accelerometer (a phone, an IMU, a mapped CSV of the
            // floor) and no seat model to carry it to the seat: a_wz is
            // the seat's
            r.reason = Some(RejectReason::NoSeatChannel);
        }
        if r.reason.is_none() && !usable_rate(cap) {
            r.reason = Some(RejectReason::BadSampleRate);
        }
        if r.reason.is_none() {
            measure(cap, &mut r, w, sig, rate_hz, t0, t1);
        }
        if r.awz_seat_mps2.is_some() && seat == SeatSource::FloorModel {
            w.flags.push(PassFlag::SeatFromFloorModel);
        }
        if r.awz_seat_mps2.is_some()
            && Weighting::wk()
                .band_limited_hz(cap.meta.sample_rate_hz)
                .is_some()
        {
            w.flags.push(PassFlag::BandwidthLimited);
        }
    }
    // Flag only: a window that lost samples is already rejected where the
    // loss split the record (`dropout_in_window`); a suspect stretch was
    // read and is measured, but the pass says it rests on it.
    let window = match (r.t_start_s, r.t_end_s) {
        (Some(a), Some(b)) => Some((a, b)),
        _ => w.cand.t_start_s.zip(w.cand.t_end_s),
    };
    if let Some((a, b)) = window {
        if cap.damage.iter().any(|e| e.overlaps(a.min(b), a.max(b))) {
            w.flags.push(PassFlag::DamagedInput);
        }
    }
    if r.reason.is_some() {
        r.status = PassStatus::Rejected;
    }
    r.flags = std::mem::take(&mut w.flags);
    r
}

/// Whether the capture's own sample rate can carry comfort figures: finite,
/// positive (not the stand-in [`Capture::rate_hz`] puts in place of a bad
/// one), and one Wk can be realised at. Otherwise every pass that would be
/// measured is rejected as `bad_sample_rate`.
fn usable_rate(cap: &Capture) -> bool {
    // The design refuses a rate that is not finite or not above 2·f1 of
    // Wk; below a quarter of f2 too little of Wk's band is left.
    let (fs, wk) = (cap.meta.sample_rate_hz, Weighting::wk());
    Sos::try_design(&wk, fs).is_ok() && fs >= wk.least_rate_hz()
}

/// Comfort metrics over `[t0, t1]`, or the reason they cannot be taken.
fn measure(
    cap: &Capture,
    r: &mut PassRecord,
    w: &mut Work,
    sig: &[Signals],
    rate_hz: f64,
    t0_s: f64,
    t1_s: f64,
) {
    let (b0, b1) = (block_at(sig, t0_s, rate_hz), block_at(sig, t1_s, rate_hz));
    let b = match (b0, b1) {
        (Some(a), Some(b)) if a == b => a,
        (Some(_), Some(_)) => {
            w.flags.push(PassFlag::Dropout);
            r.reason = Some(RejectReason::DropoutInWindow);
            return;
        }
        _ => {
            r.reason = Some(RejectReason::WindowOutsideRecord);
            return;
        }
    };
    if w.cand.gps_gap && w.final_al.is_none() {
        r.reason = Some(RejectReason::GpsGapAndNoAlignment);
        return;
    }
    let s = &sig[b];
    let i0 = ((t0_s - s.t0_s) * rate_hz).round() as usize;
    let i1 = (((t1_s - s.t0_s) * rate_hz).round() as usize).min(s.block.len());
    if i1 <= i0 + 1 {
        r.reason = Some(RejectReason::WindowTooShort);
        return;
    }
    let (blk, seat, floor) = (s.block, &cap.seat, &cap.floor);
    let clipped = |sensor: &Option<crate::capture::Sensor>, v: &[f64]| {
        sensor.as_ref().is_some_and(|c| {
            v.get(i0..i1)
                .is_some_and(|v| v.iter().any(|&x| c.is_clipped(x)))
        })
    };
    if clipped(seat, &blk.seat_v) || clipped(floor, &blk.floor_v) {
        w.flags.push(PassFlag::Clipped);
    }
    let seat = &s.seat_w[i0..i1];
    let awz = metrics::rms(seat);
    // no floor channel: no floor figure (NaN would reject the pass)
    let aw_floor = s.floor_w.get(i0..i1).map(metrics::rms);
    let (vdv, mtvv) = (metrics::vdv(seat, rate_hz), metrics::mtvv(seat, rate_hz));
    let crest = metrics::crest_factor(seat);
    // A NaN or infinite sample makes the r.m.s. NaN, while MTVV and the
    // crest factor (maxima, ratios) may hide it: no figure of the pass is
    // kept if any is not finite.
    if ![awz, aw_floor.unwrap_or(0.0), vdv, mtvv, crest]
        .iter()
        .all(|v| v.is_finite())
    {
        r.reason = Some(RejectReason::MetricNotFinite);
        return;
    }
    r.awz_seat_mps2 = Some(awz);
    r.aw_floor_mps2 = aw_floor;
    r.vdv_seat_m_s175 = Some(vdv);
    r.mtvv_seat_mps2 = Some(mtvv);
    r.crest_seat = Some(crest);
    r.comfort = ComfortClass::of(awz);
    if let (Some((_, s0, s1)), Some((v, _))) = (w.uncertainty, w.speed) {
        let rel = awz_edge_sd(&s.seat_w, rate_hz, i0, i1, s0 / v, s1 / v);
        r.awz_sd_pct = Some(100.0 * rel);
        if 3.0 * rel > AWZ_TARGET {
            w.flags.push(PassFlag::AwzUncertain);
        }
    }
}

/// Relative speed error the issue allows (1 %): a pass whose 3σ exceeds it
/// is flagged `speed_uncertain`.
const SPEED_TARGET: f64 = 0.01;
/// Relative a_wz error the issue allows (1 %): `awz_uncertain` beyond 3σ.
const AWZ_TARGET: f64 = 0.01;

/// Relative standard uncertainty of the window r.m.s. of `x[i0..i1]` when
/// its start and end are uncertain by `sd0_s`, `sd1_s`: per end, the larger
/// relative change of the r.m.s. when that end moves by ±σ (a finite
/// difference, so that an end sitting where the signal happens to equal the
/// r.m.s. is not taken as insensitive).
fn awz_edge_sd(x: &[f64], rate_hz: f64, i0: usize, i1: usize, sd0_s: f64, sd1_s: f64) -> f64 {
    let r = |a: usize, b: usize| {
        let s = &x[a.min(x.len())..b.clamp(a.min(x.len()), x.len())];
        (s.iter().map(|v| v * v).sum::<f64>() / s.len().max(1) as f64).sqrt()
    };
    let r0 = r(i0, i1);
    if r0 <= 0.0 {
        return 0.0;
    }
    let step = |sd: f64| (sd * rate_hz).round() as usize;
    let (h0, h1) = (step(sd0_s), step(sd1_s));
    let rel = |v: f64| (v / r0 - 1.0).abs();
    let d0 = rel(r(i0.saturating_sub(h0), i1)).max(rel(r(i0 + h0, i1)));
    let d1 = rel(r(i0, i1.saturating_sub(h1))).max(rel(r(i0, i1 + h1)));
    d0.hypot(d1)
}
