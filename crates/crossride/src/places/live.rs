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
