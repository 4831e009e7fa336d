//! Passes found while a capture is still being recorded ([`LivePasses`]):
//! the same [`analyze`] as `crossride passes`, on the last two minutes of
//! the recording, each pass told once its window is well behind the newest
//! data (the alignment then has the whole window and its ringing).
use super::catalog::Catalog;
use super::survey::{analyze, PassConfig, PassRecord};
use crate::capture::{Block, Capture, NmeaLine};

/// Logger time kept behind the newest data, s: a pass's GPS window, its
/// alignment search and the Wk lead-in fit many times over.
pub const KEEP_S: f64 = 120.0;

/// How far behind the newest data a pass's window must end before it is
/// told, s (the alignment's search and the window's ringing).
pub const SETTLE_S: f64 = 8.0;

/// The passes of a recording in progress.
pub struct LivePasses {
    catalog: Catalog,
    cfg: PassConfig,
    cap: Capture,
    /// (place, direction, whole second of the GPS window's start) of the
    /// passes told.
    told: Vec<(String, String, i64)>,
    newest_s: f64,
}

impl LivePasses {
    /// Passes over `catalog` of a capture described by `header` (its
    /// metadata and sensors; its data are ignored).
    pub fn new(header: &Capture, catalog: Catalog, cfg: PassConfig) -> Self {
        let cap = Capture {
            blocks: Vec::new(),
            nmea: Vec::new(),
            ..header.clone()
        };
        LivePasses {
            catalog,
            cfg,
            cap,
            told: Vec::new(),
            newest_s: f64::NEG_INFINITY,
        }
    }

    /// Add what was recorded, in order.
    pub fn push(&mut self, blocks: Vec<Block>, nmea: Vec<NmeaLine>) {
        let rate = self.cap.meta.sample_rate_hz;
        for b in blocks {
            let end = b.t0_s + b.len() as f64 / rate;
            self.newest_s = self.newest_s.max(end);
            // a block continuing the last one joins it: a pass's window
            // must lie in one block
            match self.cap.blocks.last_mut() {
                Some(last)
                    if (last.t0_s + last.len() as f64 / rate - b.t0_s).abs() < 0.5 / rate =>
                {
                    last.seat_v.extend(b.seat_v);
                    last.floor_v.extend(b.floor_v);
                }
                _ => self.cap.blocks.push(b),
            }
        }
        self.cap.nmea.extend(nmea);
        let keep = self.newest_s - KEEP_S;
        self.cap
            .blocks
            .retain(|b| b.t0_s + b.len() as f64 / rate >= keep);
        if let Some(first) = self.cap.blocks.first_mut() {
            let cut = ((keep - first.t0_s) * rate).floor();
            if cut > 0.0 {
                let n = (cut as usize).min(first.len());
                first.seat_v.drain(..n.min(first.seat_v.len()));
                first.floor_v.drain(..n.min(first.floor_v.len()));
                first.t0_s += n as f64 / rate;
                first.t0_text.clear();
            }
        }
        self.cap.nmea.retain(|l| l.t_s.is_none_or(|t| t >= keep));
    }

    /// The passes completed since the last call: each once, when its window
    /// ends [`SETTLE_S`] before the newest data.
    pub fn poll(&mut self) -> Vec<PassRecord> {
        self.poll_settled(SETTLE_S)
    }

    /// At the end of the recording: every pass not yet told, however near
    /// the end its window lies.
    pub fn poll_last(&mut self) -> Vec<PassRecord> {
        self.poll_settled(0.0)
    }

    fn poll_settled(&mut self, settle_s: f64) -> Vec<PassRecord> {
        if self.cap.blocks.is_empty() || self.cap.nmea.is_empty() {
            return Vec::new();
        }
        let (passes, _) = analyze(&self.cap, &self.catalog, &self.cfg);
        let mut out = Vec::new();
        for p in passes {
            let Some(t_gps) = p.t_start_gps_s.or(p.t_start_s) else {
                continue;
            };
            let end = p.t_end_s.unwrap_or(t_gps + 5.0);
            if end > self.newest_s - settle_s {
                continue;
            }
            // a pass whose window begins before the kept data is the
            // earlier analysis's to tell (or was cut by the window)
            if t_gps < self.newest_s - KEEP_S + 30.0 {
                continue;
            }
            let key = (
                p.place_id.clone(),
                format!("{:?}", p.direction),
                t_gps.round() as i64,
            );
            let seen = self
                .told
                .iter()
                .any(|k| k.0 == key.0 && k.1 == key.1 && (k.2 - key.2).abs() <= 2);
            if !seen {
                self.told.push(key);
                out.push(p);
            }
        }
        out
    }
}

/// The catalogued place a car at `(lat_deg, lon_deg)` heading `course_deg`
/// comes to next: the nearest whose centre lies within ±90° of the
/// heading, with its distance, m (what a driver lining up a pass needs on
/// the status line). None when nothing lies ahead.
pub fn place_ahead(
    catalog: &Catalog,
    lat_deg: f64,
    lon_deg: f64,
    course_deg: f64,
) -> Option<(&super::Place, f64)> {
    let here = crate::track::LocalFrame::new(lat_deg, lon_deg);
    let (se, sn) = course_deg.to_radians().sin_cos();
    catalog
        .places
        .iter()
        .filter_map(|p| {
            let (e, n) = here.to_en(p.lat_deg, p.lon_deg);
            // ahead: a positive component along the heading
            (e * se + n * sn > 0.0).then(|| (p, e.hypot(n)))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// A survey plan: each place driven in each direction at each speed so
/// many times (the paper repeated every run until three good passes
/// existed per speed), and how far the drive has come
/// (`record --plan 10,20,30,40,50x3`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Coverage {
    /// Target speeds, km/h.
    pub speeds_kmh: Vec<f64>,
    /// Good passes wanted per place, direction and speed.
    pub repeats: usize,
    /// One row per place, direction and speed, in catalogue order.
    pub rows: Vec<CoverageRow>,
}

/// Passes done against wanted at one place, direction and speed.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CoverageRow {
    /// Catalogue id.
    pub place_id: String,
    /// Direction.
    pub direction: super::detect::Direction,
    /// Target speed, km/h.
    pub speed_kmh: f64,
    /// Good (`ok`) passes within half a step of it.
    pub done: usize,
    /// Wanted.
    pub wanted: usize,
}

impl Coverage {
    /// A plan `SPEEDS×REPEATS` (`10,20,30x3`; `x` or `×`) over `catalog`.
    ///
    /// # Errors
    /// A plan that does not read so.
    pub fn new(plan: &str, catalog: &Catalog) -> Result<Self, String> {
        let (speeds, repeats) = plan
            .split_once(['x', '×'])
            .ok_or_else(|| format!("plan {plan:?}: expected SPEEDSxREPEATS, e.g. 10,20,30x3"))?;
        let repeats: usize = repeats
            .trim()
            .parse()
            .map_err(|_| format!("plan {plan:?}: repeats {repeats:?} is not a whole number"))?;
        let mut speeds_kmh = Vec::new();
        for s in speeds.split(',') {
            let v: f64 = s
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v > 0.0)
                .ok_or_else(|| format!("plan {plan:?}: speed {s:?} is not a positive number"))?;
            speeds_kmh.push(v);
        }
        use super::detect::Direction;
        let mut rows = Vec::new();
        for p in &catalog.places {
            for direction in [Direction::Forward, Direction::Backward] {
                for &speed_kmh in &speeds_kmh {
                    rows.push(CoverageRow {
                        place_id: p.id.clone(),
                        direction,
                        speed_kmh,
                        done: 0,
                        wanted: repeats,
                    });
                }
            }
        }
        Ok(Coverage {
            speeds_kmh,
            repeats,
            rows,
        })
    }

    /// Count a pass: a good one at the target speed nearest its own,
    /// within half the gap to the next target (or 5 km/h with one
    /// target). The row it counted in, if any.
    pub fn add(&mut self, p: &PassRecord) -> Option<&CoverageRow> {
        if !p.status.is_ok() {
            return None;
        }
        let v = p.speed_kmh?;
        let mut sorted = self.speeds_kmh.clone();
        sorted.sort_by(f64::total_cmp);
        let (i, target) = sorted
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))?;
        let gap = [
            i.checked_sub(1).map(|j| target - sorted[j]),
            sorted.get(i + 1).map(|n| n - target),
        ]
        .into_iter()
        .flatten()
        .fold(f64::INFINITY, f64::min);
        let half = if gap.is_finite() { gap / 2.0 } else { 5.0 };
        if (v - target).abs() > half {
            return None;
        }
        let row = self.rows.iter_mut().find(|r| {
            r.place_id == p.place_id && r.direction == p.direction && r.speed_kmh == *target
        })?;
        row.done += 1;
        Some(row)
    }

    /// The rows still short of their passes.
    pub fn to_drive(&self) -> Vec<&CoverageRow> {
        self.rows.iter().filter(|r| r.done < r.wanted).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_counts_good_passes_at_the_nearest_speed() {
        let cat = Catalog::read("../../fixtures/fieldday-4min.catalog.geojson").unwrap();
        let mut c = Coverage::new("10,20,30x1", &cat).unwrap();
        assert_eq!(c.rows.len(), cat.places.len() * 2 * 3);
        let cap = crate::capture::read("../../fixtures/fieldday-4min").unwrap();
        let (passes, _) = analyze(&cap, &cat, &PassConfig::default());
        let counted = passes.iter().filter(|p| c.add(p).is_some()).count();
        // every good pass at 5–35 km/h counts once; the 40 and 50 km/h
        // ones are beyond the plan
        let expect = passes
            .iter()
            .filter(|p| p.status.is_ok() && p.speed_kmh.is_some_and(|v| v < 35.0))
            .count();
        assert_eq!(counted, expect);
        assert_eq!(c.rows.iter().map(|r| r.done).sum::<usize>(), counted);
        assert!(c.to_drive().len() < c.rows.len());
        assert!(Coverage::new("10,20", &cat).is_err());
        assert!(Coverage::new("10,-2x3", &cat).is_err());
    }

    #[test]
    fn the_place_ahead_before_each_pass_is_the_place_it_crosses() {
        // the passes are found by analyze (GPS distance and the
        // accelerometers); the place ahead only by position and heading:
        // two seconds before each pass's window the car must be heading for
        // that pass's place, nearer than two seconds of driving plus half
        // a window and a GPS error
        let cat = Catalog::read("../../fixtures/fieldday-4min.catalog.geojson").unwrap();
        let cap = crate::capture::read("../../fixtures/fieldday-4min").unwrap();
        let fixes = crate::capture::nmea::decode_capture(&cap).fixes;
        let (passes, _) = analyze(&cap, &cat, &PassConfig::default());
        let mut checked = 0;
        for p in passes.iter().filter(|p| p.status.is_ok()) {
            let t = p.t_start_gps_s.unwrap() - 2.0;
            let Some(f) = fixes
                .iter()
                .rev()
                .find(|f| f.valid && f.t_s.is_some_and(|s| s <= t))
            else {
                continue;
            };
            let (Some(c), Some(v)) = (f.course_deg, f.speed_mps) else {
                continue;
            };
            let (place, d_m) = place_ahead(&cat, f.lat_deg, f.lon_deg, c).unwrap();
            assert_eq!(place.id, p.place_id, "{t} s");
            let reach_m = v * 3.0 + 6.5 + 10.0;
            assert!(d_m > 0.0 && d_m < reach_m, "{t} s: {d_m} m at {v} m/s");
            checked += 1;
        }
        assert!(checked >= 5, "{checked}");
        // and behind is not ahead: turned round, the same fix looks away
        let f = fixes
            .iter()
            .find(|f| f.valid && f.speed_mps > Some(5.0))
            .unwrap();
        let c = f.course_deg.unwrap();
        let ahead = place_ahead(&cat, f.lat_deg, f.lon_deg, c).map(|x| x.0.id.clone());
        let behind = place_ahead(&cat, f.lat_deg, f.lon_deg, c + 180.0).map(|x| x.0.id.clone());
        assert_ne!(ahead, behind);
    }
}
